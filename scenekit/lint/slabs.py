"""Planar faces of meshes, and the face pairs that make a wall be crossed twice (SK411).

Sionna RT applies a material's ``thickness`` as a slab at every surface a ray crosses, so a
wall modelled as a closed solid (two opposite faces ``d`` apart) with ``thickness = d``
attenuates like ``2 d``. Finding such walls needs no triangle-against-triangle test:

* per mesh, the triangles are clustered into **planes**: same quantised normal direction
  (bins of about 1 degree), same side, plane offsets within :data:`MERGE_M`. A side is the
  triangle's winding, made outward for a mesh wound inside out (negative signed volume). Each
  plane keeps its area, exact unit normal, centroid, and bounding rectangle in an in-plane
  basis that depends only on the direction bin (so parallel planes share it). This runs
  once over all the triangles of a batch of meshes (a handful of numpy sorts and reductions);
* per scene, the planes of every shape are sorted by (direction bin, offset), and each plane
  looks up by binary search only the planes ``(1 +- TOL) d`` further along its normal.

A pair counts when the two faces are opposite-facing (antiparallel normals), the separation
matches both thicknesses, the faces are at least as wide as they are apart, and their
rectangles overlap by half of the larger face. Within one shape the two faces must face away
from each other, bounding material (a slab), not face each other across a gap (a slit in a
building outline: two exterior walls). Between two shapes both must be sheets, flat along the
normal: two solids whose faces happen to be ``d`` apart (two buildings, the leaves of a cavity
wall) are two walls, each crossed once.

A plane set is one ``(P, 14)`` float64 array (columns below), so caching and gathering the
planes of thousands of meshes costs one slice or one concatenation each.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
Planes = F64
"""``(P, 14)``: key, side, normal (3), offset, centroid (3), area, rect (umin umax vmin vmax).

``normal`` is the canonical unit normal and ``side * normal`` the face's outward normal."""

KEY, SIDE, NORMAL, OFFSET, CENTROID, AREA, RECT = (
    0,
    1,
    slice(2, 5),
    5,
    slice(6, 9),
    9,
    slice(10, 14),
)
COLUMNS = 14

Q = 64
"""Normal quantisation: each component of the unit normal is rounded to 1/Q (about 1 deg)."""
TOL = 0.25
"""A face pair is a finding when ``|separation - thickness| <= TOL * thickness``."""
MERGE_M = 5e-4
"""Triangles whose plane offsets differ by less than this [m] share one plane."""
ABS_M = 1e-4
"""Absolute slack on separations [m] (float32 vertex coordinates far from the origin)."""
MIN_OVERLAP = 0.5
"""The rectangles of two faces must overlap by this fraction of the larger face's area."""
MAX_CANDIDATES = 2_000_000
"""At most this many plane pairs are examined per scene (bounds the work on hostile scenes)."""
_SIDE_EPS = 1e-6

EMPTY: Planes = np.zeros((0, COLUMNS))


@dataclass(frozen=True)
class Pair:
    """Two faces that a ray crosses both of, each applying the whole thickness."""

    a: int  # shape index; a <= b, and a == b for the two sides of one closed solid
    b: int
    separation: float  # [m]
    overlap: float  # overlapping rectangle area [m^2]


def _dot(a: F64, b: F64) -> F64:
    out: F64 = np.einsum("ij,ij->i", a, b)
    return out


def _canonical(n: F64) -> tuple[F64, F64, I64]:
    """Canonical normals (first clearly non-zero component positive), sides and bin keys."""
    side, key = _canonical_soa(n[:, 0], n[:, 1], n[:, 2])
    return n * side[:, None], side, key


def _basis(key: I64) -> tuple[F64, F64]:
    """An orthonormal in-plane basis (u, v) per direction bin, as ``(P, 3)`` arrays."""
    u, v = _basis_soa(key)
    return np.stack(u, axis=1), np.stack(v, axis=1)


def _canonical_soa(nx: F64, ny: F64, nz: F64) -> tuple[F64, I64]:
    """Sides and bin keys of unit normals given as three component arrays."""
    side = np.where(
        np.abs(nx) > _SIDE_EPS,
        np.sign(nx),
        np.where(np.abs(ny) > _SIDE_EPS, np.sign(ny), np.where(nz < 0, -1.0, 1.0)),
    )
    w = 2 * Q + 1
    qs = [np.rint(c * side * Q).astype(np.int64) + Q for c in (nx, ny, nz)]
    return side, (qs[0] * w + qs[1]) * w + qs[2]


def _basis_soa(key: I64) -> tuple[list[F64], list[F64]]:
    """An orthonormal in-plane basis per direction bin, a function of the key only (so two
    parallel planes share it): ``u = d x e`` with ``e`` the axis least along the bin's
    direction ``d``, and ``v = d x u``; as component arrays ``[ux, uy, uz], [vx, vy, vz]``."""
    w = 2 * Q + 1
    q = [(key // (w * w)) - Q, (key // w) % w - Q, key % w - Q]
    norm = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).astype(np.float64)
    norm[norm == 0] = 1.0
    d0, d1, d2 = (c / norm for c in q)
    a0, a1, a2 = np.abs(d0), np.abs(d1), np.abs(d2)
    m0 = (a0 <= a1) & (a0 <= a2)  # e = x (ties go to the first axis)
    m1 = ~m0 & (a1 <= a2)  # e = y; otherwise e = z
    ux = np.where(m0, 0.0, np.where(m1, -d2, d1))
    uy = np.where(m0, d2, np.where(m1, 0.0, -d0))
    uz = np.where(m0, -d1, np.where(m1, d0, 0.0))
    un = np.sqrt(ux * ux + uy * uy + uz * uz)
    ux, uy, uz = ux / un, uy / un, uz / un
    return [ux, uy, uz], [d1 * uz - d2 * uy, d2 * ux - d0 * uz, d0 * uy - d1 * ux]


def batch_planes(meshes: Sequence[tuple[npt.ArrayLike, npt.ArrayLike]]) -> list[Planes]:
    """The planes of each ``(vertices [N, 3], triangles [M, 3])`` mesh, in one vectorised pass.

    Triangles must index existing vertices and vertices must be finite (SK408 and SK410 are
    checked first); zero-area triangles are ignored. A mesh whose signed volume (about its
    vertex centroid, so open shells have one too) is negative is wound inside out: its sides
    are flipped so that ``side * normal`` points out of the solid. A flat sheet keeps its
    winding.
    """
    n = len(meshes)
    if not n:
        return []
    verts = [np.asarray(v).reshape(-1, 3) for v, _ in meshes]
    tris = [np.asarray(t).reshape(-1, 3) for _, t in meshes]
    vcount = np.array([len(v) for v in verts], np.int64)
    tcount = np.array([len(t) for t in tris], np.int64)
    if int(tcount.sum()) == 0:
        return [EMPTY] * n
    vert = np.concatenate(verts).astype(np.float64).T.copy()  # (3, N): one array per axis
    tri = np.concatenate(tris).astype(np.int64).T.copy()  # (3, M)
    tri += np.repeat(np.cumsum(vcount) - vcount, tcount)
    mesh = np.repeat(np.arange(n), tcount)
    owner = np.repeat(np.arange(n), vcount)
    centre = [np.bincount(owner, c, n) / np.maximum(vcount, 1) for c in vert]
    p = [[c[t] for c in vert] for t in tri]  # p[corner][axis], each (M,)
    e1 = [p[1][k] - p[0][k] for k in range(3)]
    e2 = [p[2][k] - p[0][k] for k in range(3)]
    cx = e1[1] * e2[2] - e1[2] * e2[1]
    cy = e1[2] * e2[0] - e1[0] * e2[2]
    cz = e1[0] * e2[1] - e1[1] * e2[0]
    dbl = np.sqrt(cx * cx + cy * cy + cz * cz)
    ok = dbl > 0
    if not ok.all():
        p = [[c[ok] for c in corner] for corner in p]
        cx, cy, cz, dbl, mesh = cx[ok], cy[ok], cz[ok], dbl[ok], mesh[ok]
        if len(dbl) == 0:
            return [EMPTY] * n
    nx, ny, nz = cx / dbl, cy / dbl, cz / dbl
    side, key = _canonical_soa(nx, ny, nz)
    ncx, ncy, ncz = nx * side, ny * side, nz * side  # canonical normal
    volume = np.bincount(
        mesh,
        (p[0][0] - centre[0][mesh]) * cx
        + (p[0][1] - centre[1][mesh]) * cy
        + (p[0][2] - centre[2][mesh]) * cz,
        n,
    )
    area_m = np.bincount(mesh, dbl, n)
    inside_out = volume / 6.0 < -1e-6 * (area_m / 2.0) ** 1.5
    side *= np.where(inside_out[mesh], -1.0, 1.0)
    area_t = 0.5 * dbl
    off = ncx * p[0][0] + ncy * p[0][1] + ncz * p[0][2]
    u, v = _basis_soa(key)
    sums = np.empty((8, len(dbl)))
    sums[0] = area_t
    sums[1], sums[2], sums[3] = ncx * area_t, ncy * area_t, ncz * area_t
    third = area_t / 3.0
    for k in range(3):
        sums[4 + k] = (p[0][k] + p[1][k] + p[2][k]) * third
    sums[7] = off * area_t
    ext = np.empty((4, len(dbl)))
    for row, axis in ((0, u), (2, v)):
        a, b, c = (q[0] * axis[0] + q[1] * axis[1] + q[2] * axis[2] for q in p)
        ext[row] = np.minimum(np.minimum(a, b), c)
        ext[row + 1] = -np.maximum(np.maximum(a, b), c)  # negated: one minimum.reduceat
    group = mesh * (2 * (2 * Q + 1) ** 3) + key * 2 + (side > 0)
    order = np.lexsort((off, group))
    group, off_s = group[order], off[order]
    brk = np.ones(len(order), bool)
    brk[1:] = (group[1:] != group[:-1]) | (np.diff(off_s) > MERGE_M)
    starts = np.flatnonzero(brk)
    first = order[starts]
    total = np.add.reduceat(sums[:, order], starts, axis=1)
    lo = np.minimum.reduceat(ext[:, order], starts, axis=1)
    area = total[0]
    normal = total[1:4]
    out = np.empty((len(starts), COLUMNS))
    out[:, KEY] = key[first]
    out[:, SIDE] = side[first]
    out[:, AREA] = area
    out[:, NORMAL] = (normal / np.sqrt((normal * normal).sum(axis=0))).T
    out[:, CENTROID] = (total[4:7] / area).T
    out[:, OFFSET] = total[7] / area
    out[:, RECT] = np.stack([lo[0], -lo[1], lo[2], -lo[3]], axis=1)
    bounds = np.searchsorted(mesh[first], np.arange(n + 1)).tolist()
    return [out[bounds[i] : bounds[i + 1]] for i in range(n)]


def transform(planes: Planes, m: F64) -> Planes:
    """``planes`` under the affine ``to_world`` matrix ``m`` (4 x 4).

    Normals, offsets, centroids and areas are exact; each rectangle becomes the bounding
    rectangle of its transformed corners (exact for axis-aligned rotations, larger otherwise).
    A singular matrix flattens the shape: it has no planes left.
    """
    if len(planes) == 0:
        return planes
    a, t = m[:3, :3], m[:3, 3]
    det = float(np.linalg.det(a))
    if not np.isfinite(det) or abs(det) < 1e-12:
        return EMPTY
    inv_t = np.linalg.inv(a).T
    u, v = _basis(planes[:, KEY].astype(np.int64))
    r = planes[:, RECT]
    c = planes[:, CENTROID]
    cu, cv = _dot(c, u), _dot(c, v)
    corners = np.stack(
        [
            c + u * (r[:, i, None] - cu[:, None]) + v * (r[:, j, None] - cv[:, None])
            for i, j in ((0, 2), (0, 3), (1, 2), (1, 3))
        ]
    )  # (4, P, 3)
    n2 = (planes[:, NORMAL] * planes[:, SIDE, None]) @ inv_t.T
    scale = np.linalg.norm(n2, axis=1)
    nc, side, key = _canonical(n2 / scale[:, None])
    cen = c @ a.T + t
    world = corners @ a.T + t
    u2, v2 = _basis(key)
    pu = np.einsum("kpi,pi->kp", world, u2)
    pv = np.einsum("kpi,pi->kp", world, v2)
    out = np.empty_like(planes)
    out[:, KEY] = key
    out[:, SIDE] = side
    out[:, NORMAL] = nc
    out[:, OFFSET] = _dot(nc, cen)
    out[:, CENTROID] = cen
    out[:, AREA] = planes[:, AREA] * abs(det) * scale
    out[:, RECT] = np.stack([pu.min(0), pu.max(0), pv.min(0), pv.max(0)], axis=1)
    return out


def _extent(points: F64, n: F64) -> float:
    """How far ``points`` spread along the unit vector ``n`` [m]."""
    along = points @ n
    return float(along.max() - along.min()) if len(along) else 0.0


def find_pairs(
    shapes: Sequence[Planes], thickness: Sequence[float], *, tol: float = TOL
) -> list[Pair]:
    """Face pairs, within one shape or between two, that a ray crosses both of.

    ``thickness[i]`` is the material thickness [m] of ``shapes[i]`` (0: not checked). Returns
    one :class:`Pair` (the one with the largest overlap) per shape, or pair of shapes.
    """
    sizes = [len(p) for p in shapes]
    if sum(sizes) < 2:
        return []
    table = np.concatenate(shapes)
    owner = np.repeat(np.arange(len(shapes)), sizes)
    d = np.repeat(np.asarray(thickness, np.float64), sizes)
    use = np.flatnonzero(d > 0)
    if len(use) < 2:
        return []
    table, owner, d = table[use], owner[use], d[use]
    group = np.unique(table[:, KEY], return_inverse=True)[1].reshape(-1)
    offset = table[:, OFFSET]
    span = 2.0 * float(np.abs(offset).max()) + 2.0 * float(d.max()) + 1.0
    comb = group * span + offset
    order = np.argsort(comb, kind="stable")
    comb, table, owner, d = comb[order], table[order], owner[order], d[order]
    offset, side, area, rect = table[:, OFFSET], table[:, SIDE], table[:, AREA], table[:, RECT]
    lo = np.searchsorted(comb, comb + d * (1 - tol) - ABS_M, "left")
    hi = np.searchsorted(comb, comb + d * (1 + tol) + ABS_M, "right")
    lo = np.maximum(lo, np.arange(len(comb)) + 1)
    count = np.maximum(hi - lo, 0)
    if int(count.sum()) > MAX_CANDIDATES:
        count = np.where(np.cumsum(count) <= MAX_CANDIDATES, count, 0)
    total = int(count.sum())
    if total == 0:
        return []
    ii = np.repeat(np.arange(len(comb)), count)
    jj = np.repeat(lo, count) + (np.arange(total) - np.repeat(np.cumsum(count) - count, count))
    sep = offset[jj] - offset[ii]
    du = np.minimum(rect[ii, 1], rect[jj, 1]) - np.maximum(rect[ii, 0], rect[jj, 0])
    dv = np.minimum(rect[ii, 3], rect[jj, 3]) - np.maximum(rect[ii, 2], rect[jj, 2])
    overlap = np.maximum(du, 0) * np.maximum(dv, 0)
    same = owner[ii] == owner[jj]
    good = (
        (side[ii] != side[jj])
        & (~same | (side[jj] > 0))  # one shape: the upper face looks up, the lower down
        & (np.abs(sep - d[jj]) <= tol * d[jj] + ABS_M)
        & (np.abs(sep - d[ii]) <= tol * d[ii] + ABS_M)
        & (np.minimum(area[ii], area[jj]) >= sep * sep)
        & (overlap >= MIN_OVERLAP * np.maximum(area[ii], area[jj]))
    )
    keep = np.flatnonzero(good)
    if len(keep) == 0:
        return []
    ii, jj, sep, overlap = ii[keep], jj[keep], sep[keep], overlap[keep]
    thin = np.ones(len(ii), bool)
    for k in np.flatnonzero(owner[ii] != owner[jj]).tolist():
        n = table[ii[k], NORMAL]
        limit = sep[k] * tol + ABS_M  # a sheet: flat along the normal
        thin[k] = all(
            _extent(shapes[int(owner[x])][:, CENTROID], n) <= limit for x in (ii[k], jj[k])
        )
    ii, jj, sep, overlap = ii[thin], jj[thin], sep[thin], overlap[thin]
    oa, ob = np.minimum(owner[ii], owner[jj]), np.maximum(owner[ii], owner[jj])
    best = np.lexsort((-overlap, ob, oa))
    oa, ob, sep, overlap = oa[best], ob[best], sep[best], overlap[best]
    first = np.ones(len(oa), bool)
    first[1:] = (oa[1:] != oa[:-1]) | (ob[1:] != ob[:-1])
    return [
        Pair(int(x), int(y), float(s), float(o))
        for x, y, s, o in zip(oa[first], ob[first], sep[first], overlap[first], strict=True)
    ]


def _cube() -> tuple[F64, I64]:
    """Mitsuba's ``cube``: [-1, 1]^3 as 12 outward-wound triangles."""
    v = np.array([[x, y, z] for x in (-1.0, 1.0) for y in (-1.0, 1.0) for z in (-1.0, 1.0)])
    faces = []
    for axis in range(3):
        o = [k for k in range(3) if k != axis]
        for sign in (-1.0, 1.0):
            idx = [i for i in range(8) if v[i, axis] == sign]
            quad = sorted(idx, key=lambda i: float(np.arctan2(v[i, o[1]], v[i, o[0]])))
            for tri in ((quad[0], quad[1], quad[2]), (quad[0], quad[2], quad[3])):
                p = v[list(tri)]
                n = np.cross(p[1] - p[0], p[2] - p[0])
                faces.append(list(tri) if n[axis] * sign > 0 else [tri[0], tri[2], tri[1]])
    return v, np.array(faces, np.int64)


CUBE = _cube()
"""Mitsuba's ``cube`` primitive (vertices, triangles)."""
RECTANGLE = (
    np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float64),
    np.array([[0, 1, 2], [0, 2, 3]], np.int64),
)
"""Mitsuba's ``rectangle`` primitive: [-1, 1]^2 at z = 0, normal +z."""
PRIMITIVE_PLANES: dict[str, Planes] = dict(
    zip(("cube", "rectangle"), batch_planes([CUBE, RECTANGLE]), strict=True)
)
"""The planes of the primitives in their own coordinates (apply ``to_world`` with
:func:`transform`)."""
