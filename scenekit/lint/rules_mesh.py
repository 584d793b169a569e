"""SK4xx: shapes Sionna RT can trace, mesh files it can read, and walls it crosses twice.

Mesh headers are always read; mesh bodies (for NaN, non-triangle, degenerate and
out-of-range checks, and the face planes of SK411) only with ``check_mesh_data`` (the
default). Binary PLY bodies are read with numpy views; OBJ and ``.serialized`` go through
:mod:`scenekit.scene.mesh_io`. The planes of all meshes read for one file are computed in
one vectorised batch (:mod:`scenekit.lint.slabs`) and cached with the mesh's problems.
"""

from __future__ import annotations

import functools
import math
import os
import stat
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt
from lxml import etree

from scenekit.lint import slabs
from scenekit.lint.context import Context, Material, Shape, find_prop
from scenekit.lint.fixes import DEFAULT_THICKNESS_M, halve_thickness_fix
from scenekit.scene import ply

MESH_TYPES = ("ply", "obj", "serialized")
PRIMITIVES = ("cube", "rectangle", "merge", "ellipsoidsmesh")
ANALYTIC = (
    "sphere",
    "disk",
    "cylinder",
    "bsplinecurve",
    "linearcurve",
    "sdfgrid",
    "instance",
    "shapegroup",
    "ellipsoids",
)


@dataclass
class MeshInfo:
    """What one mesh file gave: its problems, and (bodies read, mesh sound) its planes."""

    problems: list[tuple[str, str]]
    planes: slabs.Planes | None = None
    pending: tuple[npt.NDArray[np.floating], npt.NDArray[np.int64]] | None = field(
        default=None, repr=False
    )  # vertices and triangles until the batch computes the planes


def check(ctx: Context) -> None:
    """Run every SK4xx rule."""
    meshes: list[tuple[Shape, MeshInfo | None]] = []
    for shape in ctx.shapes:
        t = shape.type
        if t in MESH_TYPES:
            meshes.append((shape, _check_mesh_shape(ctx, shape)))
        elif t in PRIMITIVES:
            meshes.append((shape, None))
            continue
        elif t in ANALYTIC:
            ctx.report(
                "SK403",
                shape.elem,
                f'shape type "{t}" is analytic; Sionna RT traces triangle meshes only '
                "(export it as a ply mesh)",
                attr="type",
            )
        elif not ctx.unresolved(t):
            ctx.report(
                "SK404",
                shape.elem,
                f'"{t}" is not a Mitsuba shape type (use ply, obj, serialized, cube or rectangle)',
                attr="type",
            )
    if _wants_planes(ctx):
        _check_crossed_twice(ctx, meshes)


# -- SK411: walls crossed twice ---------------------------------------------------------


def _wants_planes(ctx: Context) -> bool:
    return ctx.settings.check_mesh_data and ctx.wants("SK411")


class _Unreadable(Exception):
    """A value the linter cannot evaluate (a $parameter, garbage): skip the shape."""


def _floats(ctx: Context, elem: etree._Element, attr: str) -> list[float]:
    raw = ctx.value(elem, attr)
    if raw is None or ctx.unresolved(raw):
        raise _Unreadable
    try:
        values = [float(v) for v in raw.replace(",", " ").split()]
    except ValueError:
        raise _Unreadable from None
    if not values or not all(math.isfinite(v) for v in values):
        raise _Unreadable
    return values


def _xyz(ctx: Context, op: etree._Element, default: float, attr: str = "value") -> list[float]:
    if op.get(attr) is not None:
        v = _floats(ctx, op, attr)
        if len(v) == 1:
            return v * 3
        if len(v) != 3:
            raise _Unreadable
        return v
    return [_floats(ctx, op, k)[0] if op.get(k) is not None else default for k in "xyz"]


def _to_world(ctx: Context, shape: etree._Element) -> npt.NDArray[np.float64] | None:
    """The shape's ``to_world`` matrix (None: identity), composed as Mitsuba does."""
    for child in shape:
        if child.tag != "transform" or child.get("name") not in ("to_world", "toWorld"):
            continue
        m = np.eye(4)
        for op in child:
            if not isinstance(op.tag, str):
                continue
            step = np.eye(4)
            if op.tag == "translate":
                step[:3, 3] = _xyz(ctx, op, 0.0)
            elif op.tag == "scale":
                step[:3, :3] = np.diag(_xyz(ctx, op, 1.0))
            elif op.tag == "rotate":
                axis = np.array(_xyz(ctx, op, 0.0))
                angle = math.radians(_floats(ctx, op, "angle")[0])
                norm = float(np.linalg.norm(axis))
                if norm == 0:
                    raise _Unreadable
                x, y, z = axis / norm
                c, s = math.cos(angle), math.sin(angle)
                k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
                step[:3, :3] = c * np.eye(3) + s * k + (1 - c) * np.outer([x, y, z], [x, y, z])
            elif op.tag == "matrix":
                v = _floats(ctx, op, "value")
                if len(v) == 16:
                    step = np.array(v).reshape(4, 4)
                elif len(v) == 9:
                    step[:3, :3] = np.array(v).reshape(3, 3)
                else:
                    raise _Unreadable
            elif op.tag == "lookat":
                origin = np.array(_xyz(ctx, op, 0.0, "origin"))
                target = np.array(_xyz(ctx, op, 0.0, "target"))
                up = np.array(_xyz(ctx, op, 0.0, "up")) if op.get("up") else np.array([0, 1.0, 0])
                d = target - origin
                left = np.cross(up, d)
                if np.linalg.norm(d) == 0 or np.linalg.norm(left) == 0:
                    raise _Unreadable
                d /= np.linalg.norm(d)
                left /= np.linalg.norm(left)
                step[:3, 0], step[:3, 1], step[:3, 2] = left, np.cross(d, left), d
                step[:3, 3] = origin
            else:
                raise _Unreadable
            m = step @ m
        return m
    return None


def _thickness(ctx: Context, mat: Material | None) -> tuple[float, etree._Element | None] | None:
    """The slab thickness [m] Sionna gives ``mat``, and the element that sets it."""
    if mat is None or not mat.is_radio or (not mat.legacy and mat.type not in _SLABS):
        return None
    elem = find_prop(mat.elem, "thickness", ("float",) if mat.legacy else ("float", "integer"))
    if elem is None:
        return float(DEFAULT_THICKNESS_M), None
    try:
        d = _floats(ctx, elem, "value")
    except _Unreadable:
        return None
    return (d[0], elem) if len(d) == 1 and d[0] > 0 else None


_SLABS = ("itu-radio-material", "radio-material")


def _metres(x: float) -> str:
    return f"{x:.2f}" if x >= 0.05 else f"{x:.2g}"


def _check_crossed_twice(ctx: Context, meshes: list[tuple[Shape, MeshInfo | None]]) -> None:
    """SK411: opposite faces about one thickness apart, each applying the whole slab."""
    todo: dict[int, tuple[MeshInfo, tuple[npt.NDArray[np.floating], npt.NDArray[np.int64]]]] = {}
    for _, mi in meshes:
        if mi is not None and mi.pending is not None:
            todo[id(mi)] = (mi, mi.pending)
    if todo:
        batch = slabs.batch_planes([arrays for _, arrays in todo.values()])
        for (mi, _), computed in zip(todo.values(), batch, strict=True):
            mi.planes, mi.pending = computed, None
    shapes: list[Shape] = []
    planes: list[slabs.Planes] = []
    found: list[tuple[float, etree._Element | None]] = []
    by_material: dict[int, tuple[float, etree._Element | None] | None] = {}
    for shape, info in meshes:
        mat = shape.material
        key = id(mat.elem) if mat is not None else 0
        if key not in by_material:
            by_material[key] = _thickness(ctx, mat)
        slab = by_material[key]
        local = slabs.PRIMITIVE_PLANES.get(shape.type) if info is None else info.planes
        if slab is None or local is None or len(local) == 0:
            continue
        try:
            m = _to_world(ctx, shape.elem)
        except _Unreadable:
            continue
        world = local if m is None else slabs.transform(local, m)
        shapes.append(shape)
        planes.append(world)
        found.append(slab)
    pairs = slabs.find_pairs(planes, [t for t, _ in found])
    if not pairs:
        return
    flagged = {id(shapes[k].elem) for p in pairs for k in (p.a, p.b)}
    for p in pairs:
        sa, sb = shapes[p.a], shapes[p.b]
        d, d_elem = found[p.a]
        mat = sa.material
        assert mat is not None
        head = (
            f"wall crossed twice: transmission counts 2 x thickness (faces "
            f"{_metres(p.separation)} m apart, thickness {_metres(d)} m)"
        )
        if p.a == p.b:
            what = f'the opposite faces of "{sa.id}" each apply the whole slab of "{mat.id}"'
        else:
            what = f'"{sa.id}" and "{sb.id}" are the two faces of one wall and each applies a slab'
        fix = None
        if not ctx.has_includes and sb.material is not None and sb.material.elem is mat.elem:
            users = [
                s for s in ctx.shapes if s.material is not None and s.material.elem is mat.elem
            ]
            if all(id(s.elem) in flagged for s in users):
                fix = halve_thickness_fix(ctx, mat, d, d_elem)
        ctx.report(
            "SK411",
            sa.elem,
            f"{head}: {what}; model one surface on the centre plane, or give each face half "
            "the thickness",
            attr="id",
            fix=fix,
        )


@functools.lru_cache(maxsize=1024)
def _realdir(folder: str) -> str:
    """``realpath`` of a folder, once per folder (symlinked ``meshes/`` included)."""
    return os.path.realpath(folder)


def _really_inside(path: Path, root: Path) -> bool:
    """Whether ``path`` stays inside ``root`` once symlinks are followed (the folder it is in
    is resolved once per folder; the file itself only when it is a link)."""
    real_root = _realdir(str(root))
    target = (
        os.path.realpath(path)
        if os.path.islink(path)
        else os.path.join(_realdir(os.path.dirname(path)), os.path.basename(path))
    )
    # both are absolute, normalised real paths: a prefix test is exact (and 5x commonpath)
    return target == real_root or target.startswith(real_root.rstrip(os.sep) + os.sep)


def inside(ctx: Context, path: Path, raw: str | None = None) -> bool:
    """Whether ``path`` lies inside the lint root (default: the scene folder).

    A relative ``raw`` path must stay inside lexically (no leading ``..`` after
    normalisation) and once symlinks are followed (a linked mesh or ``meshes/`` pointing
    outside is refused, as ``convert`` refuses it). Folders the user allowed
    (``--allow-outside``, ``allow-outside`` in the config) count as inside.
    """
    for allowed in ctx.settings.allow_outside:
        if _really_inside(path, allowed):
            return True
    if raw is not None and ctx.settings.root is None and not os.path.isabs(raw):
        norm = os.path.normpath(raw.replace("\\", "/"))
        if norm == ".." or norm.startswith("../"):
            return False
        return _really_inside(path, ctx.scene_dir)
    root = (ctx.settings.root or ctx.scene_dir).resolve()
    try:
        path.resolve().relative_to(root)
    except (ValueError, OSError):
        return False
    return True


def _check_mesh_shape(ctx: Context, shape: Shape) -> MeshInfo | None:
    fe = find_prop(shape.elem, "filename")
    label = shape.id or f"<shape type={shape.type}>"
    if fe is None:
        ctx.report(
            "SK401", shape.elem, f'{shape.type} shape "{label}" has no <string name="filename">'
        )
        return None
    raw = ctx.value(fe)
    if raw is None or ctx.unresolved(raw):
        return None
    rel = Path(raw)
    full = ctx.resolve(rel)
    if rel.is_absolute() or not inside(ctx, full, raw):
        ctx.report(
            "SK402",
            fe,
            f'mesh path "{raw}" leaves the scene folder; keep meshes inside it (e.g. meshes/, '
            "scenekit convert --copy-external does it), or allow that folder with --allow-outside",
            attr="value",
        )
        if not os.path.isfile(full):  # checked, never read: the file is not the scene's to open
            ctx.report("SK401", fe, f'mesh file "{raw}" not found', attr="value")
        return None
    try:
        st = os.stat(full)
    except OSError:
        st = None
    if st is None or not stat.S_ISREG(st.st_mode):
        ctx.report("SK401", fe, f'mesh file "{raw}" not found', attr="value")
        return None
    info = _mesh_info(ctx, full, shape.type, st)
    for code, msg in info.problems:
        ctx.report(code, fe, f'"{raw}": {msg}', attr="value")
    return info


_cache: dict[tuple[str, float, int, bool, bool], MeshInfo] = {}


def _mesh_info(ctx: Context, path: Path, shape_type: str, st: os.stat_result) -> MeshInfo:
    deep = ctx.settings.check_mesh_data
    planes = _wants_planes(ctx)
    key = (str(path), st.st_mtime, st.st_size, deep, planes)
    found = _cache.get(key)
    if found is None:
        found = _analyse(path, shape_type, deep, planes)
        if len(_cache) > 100_000:
            _cache.clear()
        _cache[key] = found
    return found


def _analyse(path: Path, shape_type: str, deep: bool, planes: bool) -> MeshInfo:
    if shape_type != "ply":
        return _analyse_other(path, deep, planes)
    try:
        with path.open("rb") as fh:
            data = fh.read() if deep else fh.read(ply.MAX_HEADER)
    except OSError as exc:
        return MeshInfo([("SK405", f"cannot read mesh: {exc.strerror}")])
    try:
        header = ply.read_header(data)
    except ply.PlyError as exc:
        return MeshInfo([("SK405", str(exc))])
    vert, face = header.element("vertex"), header.element("face")
    nv = vert.count if vert else 0
    nf = face.count if face else 0
    if nv == 0 or nf == 0:
        return MeshInfo([("SK406", f"mesh is empty ({nv} vertices, {nf} faces)")])
    if not deep:
        return MeshInfo([])
    try:
        body = ply.read_body(data, header)
    except ply.PlyError as exc:
        return MeshInfo([("SK405", str(exc))])
    return _body_info(body.vertices, body.triangles, body.face_sizes, planes)


_UNSOUND = frozenset({"SK405", "SK406", "SK407", "SK408", "SK410"})
"""A mesh with any of these has no planes: Sionna would not load it (or not as written)."""


def _body_info(
    vertices: npt.NDArray[np.floating],
    tris: npt.NDArray[np.int64],
    sizes: np.ndarray | None,
    planes: bool,
) -> MeshInfo:
    problems = _body_problems(vertices, tris, sizes)
    if not planes or any(code in _UNSOUND for code, _ in problems):
        return MeshInfo(problems)
    return MeshInfo(problems, pending=(vertices, tris))


def _body_problems(
    vertices: np.ndarray, tris: np.ndarray, sizes: np.ndarray | None
) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    if sizes is not None:
        bad = np.flatnonzero(sizes != 3)
        out.append(
            (
                "SK407",
                f"{len(bad)} of {len(sizes)} faces are not triangles (face {int(bad[0])} has "
                f"{int(sizes[bad[0]])} vertices); triangulate on export",
            )
        )
    finite = np.isfinite(vertices).all(axis=1)
    if not finite.all():
        first = int(np.flatnonzero(~finite)[0])
        out.append(
            (
                "SK408",
                f"{int((~finite).sum())} vertices are NaN or infinite (first: vertex {first})",
            )
        )
    if len(tris):
        n = len(vertices)
        oob = (tris < 0) | (tris >= n)
        if oob.any():
            rows = np.flatnonzero(oob.any(axis=1))
            out.append(
                (
                    "SK410",
                    f"{len(rows)} faces refer to vertices that do not exist (face {int(rows[0])}; "
                    f"the mesh has {n} vertices)",
                )
            )
            tris = tris[~oob.any(axis=1)]
        if finite.all() and len(tris):
            a = vertices[tris[:, 0]]
            u = vertices[tris[:, 1]] - a
            v = vertices[tris[:, 2]] - a
            cx = u[:, 1] * v[:, 2] - u[:, 2] * v[:, 1]
            cy = u[:, 2] * v[:, 0] - u[:, 0] * v[:, 2]
            cz = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
            zero = np.flatnonzero((cx == 0) & (cy == 0) & (cz == 0))
            if len(zero):
                out.append(
                    (
                        "SK409",
                        f"{len(zero)} of {len(tris)} triangles have zero area (first: face "
                        f"{int(zero[0])})",
                    )
                )
    return out


def _analyse_other(path: Path, deep: bool, planes: bool) -> MeshInfo:
    from scenekit.errors import MeshError
    from scenekit.scene.mesh_io import read_mesh

    suffix = path.suffix.lower()
    if suffix not in (".obj", ".serialized"):
        return MeshInfo([("SK405", f"unsupported mesh suffix {suffix!r} for this shape type")])
    if not deep:
        return MeshInfo([])
    try:
        vertices, faces = read_mesh(path)
    except MeshError as exc:
        msg = exc.message
        if "no vertices" in msg or "no triangles" in msg:
            return MeshInfo([("SK406", msg)])
        if "NaN" in msg:
            return MeshInfo([("SK408", msg)])
        if "out of range" in msg:
            return MeshInfo([("SK410", msg)])
        return MeshInfo([("SK405", msg)])
    return _body_info(vertices.astype(np.float64), faces, None, planes)
