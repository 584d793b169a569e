"""SK4xx: shapes Sionna RT can trace, and mesh files it can read.

Mesh headers are always read; mesh bodies (for NaN, non-triangle, degenerate and
out-of-range checks) only with ``check_mesh_data`` (the default). Binary PLY bodies are
read with numpy views; OBJ and ``.serialized`` go through :mod:`scenekit.scene.mesh_io`.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import numpy as np

from scenekit.lint.context import Context, Shape, find_prop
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


def check(ctx: Context) -> None:
    """Run every SK4xx rule."""
    for shape in ctx.shapes:
        t = shape.type
        if t in MESH_TYPES:
            _check_mesh_shape(ctx, shape)
        elif t in PRIMITIVES:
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


def inside(ctx: Context, path: Path, raw: str | None = None) -> bool:
    """Whether ``path`` lies inside the lint root (default: the scene folder).

    A relative ``raw`` path that stays inside lexically (no leading ``..`` after
    normalisation) is accepted without touching the file system.
    """
    if raw is not None and ctx.settings.root is None and not os.path.isabs(raw):
        norm = os.path.normpath(raw.replace("\\", "/"))
        return norm != ".." and not norm.startswith("../")
    root = (ctx.settings.root or ctx.scene_dir).resolve()
    try:
        path.resolve().relative_to(root)
    except (ValueError, OSError):
        return False
    return True


def _check_mesh_shape(ctx: Context, shape: Shape) -> None:
    fe = find_prop(shape.elem, "filename")
    label = shape.id or f"<shape type={shape.type}>"
    if fe is None:
        ctx.report(
            "SK401", shape.elem, f'{shape.type} shape "{label}" has no <string name="filename">'
        )
        return
    raw = ctx.value(fe)
    if raw is None or ctx.unresolved(raw):
        return
    rel = Path(raw)
    full = rel if rel.is_absolute() else ctx.scene_dir / rel
    if rel.is_absolute() or not inside(ctx, full, raw):
        ctx.report(
            "SK402",
            fe,
            f'mesh path "{raw}" leaves the scene folder; keep meshes inside it (e.g. meshes/)',
            attr="value",
        )
        return
    try:
        st = os.stat(full)
    except OSError:
        st = None
    if st is None or not stat.S_ISREG(st.st_mode):
        ctx.report("SK401", fe, f'mesh file "{raw}" not found', attr="value")
        return
    problems = _mesh_problems(ctx, full, shape.type, st)
    for code, msg in problems:
        ctx.report(code, fe, f'"{raw}": {msg}', attr="value")


_cache: dict[tuple[str, float, int, bool], list[tuple[str, str]]] = {}


def _mesh_problems(
    ctx: Context, path: Path, shape_type: str, st: os.stat_result
) -> list[tuple[str, str]]:
    deep = ctx.settings.check_mesh_data
    key = (str(path), st.st_mtime, st.st_size, deep)
    found = _cache.get(key)
    if found is None:
        found = _analyse(path, shape_type, deep)
        if len(_cache) > 100_000:
            _cache.clear()
        _cache[key] = found
    return found


def _analyse(path: Path, shape_type: str, deep: bool) -> list[tuple[str, str]]:
    if shape_type != "ply":
        return _analyse_other(path, deep)
    try:
        with path.open("rb") as fh:
            data = fh.read() if deep else fh.read(ply.MAX_HEADER)
    except OSError as exc:
        return [("SK405", f"cannot read mesh: {exc.strerror}")]
    try:
        header = ply.read_header(data)
    except ply.PlyError as exc:
        return [("SK405", str(exc))]
    vert, face = header.element("vertex"), header.element("face")
    nv = vert.count if vert else 0
    nf = face.count if face else 0
    if nv == 0 or nf == 0:
        return [("SK406", f"mesh is empty ({nv} vertices, {nf} faces)")]
    if not deep:
        return []
    try:
        body = ply.read_body(data, header)
    except ply.PlyError as exc:
        return [("SK405", str(exc))]
    return _body_problems(body.vertices, body.triangles, body.face_sizes)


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


def _analyse_other(path: Path, deep: bool) -> list[tuple[str, str]]:
    from scenekit.errors import MeshError
    from scenekit.scene.mesh_io import read_mesh

    suffix = path.suffix.lower()
    if suffix not in (".obj", ".serialized"):
        return [("SK405", f"unsupported mesh suffix {suffix!r} for this shape type")]
    if not deep:
        return []
    try:
        vertices, faces = read_mesh(path)
    except MeshError as exc:
        msg = exc.message
        if "no vertices" in msg or "no triangles" in msg:
            return [("SK406", msg)]
        if "NaN" in msg:
            return [("SK408", msg)]
        if "out of range" in msg:
            return [("SK410", msg)]
        return [("SK405", msg)]
    return _body_problems(vertices.astype(np.float64), faces, None)
