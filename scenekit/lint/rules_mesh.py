"""SK4xx: shapes Sionna RT can trace, mesh files it can read, and walls it crosses twice.

Mesh headers are always read; mesh bodies (for NaN, non-triangle, degenerate and
out-of-range checks, and the face planes of SK411) only with ``check_mesh_data`` (the
default). Finding and reading the files is :mod:`scenekit.lint.meshfiles`. The planes of
all meshes read for one file are computed in one vectorised batch
(:mod:`scenekit.lint.slabs`) and cached with the mesh's problems.
"""

from __future__ import annotations

import math
import os

import numpy as np
import numpy.typing as npt
from lxml import etree

from scenekit.lint import meshfiles, slabs
from scenekit.lint.context import Context, Material, Shape, find_prop
from scenekit.lint.fixes import DEFAULT_THICKNESS_M, halve_thickness_fix
from scenekit.lint.meshfiles import MeshInfo, inside
from scenekit.scene.mitsuba_xml import lookat_4x4, rotation_3x3

__all__ = ["check", "inside"]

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
    meshes: list[tuple[Shape, MeshInfo | None]] = []
    run = meshfiles.Run(ctx)
    for shape in ctx.shapes:
        t = shape.type
        if t in MESH_TYPES:
            meshes.append((shape, _check_mesh_shape(ctx, shape, run)))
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
    if meshfiles.wants_planes(ctx):
        _check_crossed_twice(ctx, meshes)


# -- SK411: walls crossed twice ---------------------------------------------------------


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
                step[:3, :3] = rotation_3x3(axis / norm, angle)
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
                step = lookat_4x4(origin, d, left)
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


def _check_mesh_shape(ctx: Context, shape: Shape, run: meshfiles.Run) -> MeshInfo | None:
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
    target = meshfiles.locate(ctx, raw, run)
    if not target.inside:
        ctx.report(
            "SK402",
            fe,
            f'mesh path "{raw}" leaves the scene folder; keep meshes inside it (e.g. meshes/, '
            "scenekit convert --copy-external does it), or allow that folder with --allow-outside",
            attr="value",
        )
        if not os.path.isfile(target.path):  # checked, never read: not the scene's to open
            ctx.report("SK401", fe, f'mesh file "{raw}" not found', attr="value")
        return None
    if not target.regular:
        ctx.report("SK401", fe, f'mesh file "{raw}" not found', attr="value")
        return None
    info = meshfiles.mesh_info(ctx, target, shape.type, run)
    for code, msg in info.problems:
        ctx.report(code, fe, f'"{raw}": {msg}', attr="value")
    return info
