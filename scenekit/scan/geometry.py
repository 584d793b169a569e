"""Small geometry helpers: rigid transforms, SO(3) maps, rectangles, quads and boxes as triangles."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]

FACE_CLEAR_M = 0.03
"""A wall face's returns lie within this of its plane [m]: a return deeper inside the
wall's slab is not on the face (a reveal, a pane, a recessed leaf)."""

__all__ = [
    "FACE_CLEAR_M",
    "Rect",
    "box_mesh",
    "exp_so3",
    "log_so3",
    "merge_meshes",
    "mesh_area",
    "oriented_box",
    "polygon_distance",
    "prism_mesh",
    "quad_mesh",
    "sample_mesh",
    "skew",
    "transform_points",
    "wall_rectangles",
]


def skew(w: F64) -> F64:
    """Skew-symmetric matrices of (..., 3) vectors, shape (..., 3, 3)."""
    w = np.asarray(w, dtype=np.float64)
    out = np.zeros((*w.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -w[..., 2], w[..., 1]
    out[..., 1, 0], out[..., 1, 2] = w[..., 2], -w[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -w[..., 1], w[..., 0]
    return out


def exp_so3(w: F64) -> F64:
    """Rodrigues: rotation vectors [rad] (..., 3) -> rotation matrices (..., 3, 3)."""
    w = np.asarray(w, dtype=np.float64)
    theta = np.linalg.norm(w, axis=-1)[..., None, None]
    k = skew(w)
    small = theta < 1e-8
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    eye = np.broadcast_to(np.eye(3), k.shape)
    result: F64 = eye + a * k + b * (k @ k)
    return result


def log_so3(r: F64) -> F64:
    """Rotation matrices (..., 3, 3) -> rotation vectors [rad] (..., 3)."""
    from scipy.spatial.transform import Rotation

    r = np.asarray(r, dtype=np.float64)
    flat = r.reshape(-1, 3, 3)
    out: F64 = Rotation.from_matrix(flat).as_rotvec().reshape(*r.shape[:-2], 3)
    return out


def transform_points(t: F64, points: npt.NDArray[np.floating]) -> F64:
    """Apply a 4x4 transform: ``p' = R p + t`` for (N,3) points [m]."""
    pts = np.asarray(points, dtype=np.float64)
    result: F64 = pts @ t[:3, :3].T + t[:3, 3]
    return result


@dataclass(frozen=True)
class Rect:
    """An axis rectangle in a wall's (u, z) plane [m]: u along the wall, z up."""

    u0: float
    u1: float
    z0: float
    z1: float

    @property
    def area(self) -> float:
        """Area [m^2]."""
        return max(0.0, self.u1 - self.u0) * max(0.0, self.z1 - self.z0)


def wall_rectangles(
    u0: float, u1: float, z0: float, z1: float, openings: Sequence[Rect]
) -> list[Rect]:
    """Cover the wall rectangle minus the openings with few rectangles (columns between them)."""
    ops = sorted(
        (Rect(max(o.u0, u0), min(o.u1, u1), max(o.z0, z0), min(o.z1, z1)) for o in openings),
        key=lambda o: o.u0,
    )
    ops = [o for o in ops if o.u1 > o.u0 and o.z1 > o.z0]
    out: list[Rect] = []
    cursor = u0
    for o in ops:
        if o.u0 > cursor:
            out.append(Rect(cursor, o.u0, z0, z1))
        if o.z0 > z0:
            out.append(Rect(o.u0, o.u1, z0, o.z0))
        if o.z1 < z1:
            out.append(Rect(o.u0, o.u1, o.z1, z1))
        cursor = max(cursor, o.u1)
    if cursor < u1:
        out.append(Rect(cursor, u1, z0, z1))
    return [r for r in out if r.area > 1e-6]


def quad_mesh(corners: F64) -> tuple[F64, I64]:
    """A planar quad from 4 corners in order -> (vertices (4,3), faces (2,3))."""
    v = np.asarray(corners, dtype=np.float64).reshape(4, 3)
    return v, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)


def wall_quad(origin: F64, direction: F64, rect: Rect) -> F64:
    """Corners of ``rect`` on a vertical wall through ``origin`` running along ``direction``."""
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    o = np.asarray(origin, dtype=np.float64)
    up = np.array([0.0, 0.0, 1.0])
    return np.array(
        [
            o + rect.u0 * d + rect.z0 * up,
            o + rect.u1 * d + rect.z0 * up,
            o + rect.u1 * d + rect.z1 * up,
            o + rect.u0 * d + rect.z1 * up,
        ]
    )


def box_mesh(lo: Sequence[float], hi: Sequence[float], yaw: float = 0.0) -> tuple[F64, I64]:
    """A closed box (8 vertices, 12 outward triangles) between ``lo`` and ``hi`` [m], turned by ``yaw``."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    v = np.array(
        [
            [x0, y0, z0],
            [x1, y0, z0],
            [x1, y1, z0],
            [x0, y1, z0],
            [x0, y0, z1],
            [x1, y0, z1],
            [x1, y1, z1],
            [x0, y1, z1],
        ],
        dtype=np.float64,
    )
    if yaw:
        c, s = np.cos(yaw), np.sin(yaw)
        centre = v.mean(axis=0)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        v = (v - centre) @ rot.T + centre
    f = np.array(
        [
            [0, 2, 1],
            [0, 3, 2],
            [4, 5, 6],
            [4, 6, 7],
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7],
        ],
        dtype=np.int64,
    )
    return v, f


def merge_meshes(parts: Sequence[tuple[F64, I64]]) -> tuple[F64, I64]:
    """Concatenate meshes into one (vertices, faces)."""
    if not parts:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    verts: list[F64] = []
    faces: list[I64] = []
    offset = 0
    for v, f in parts:
        verts.append(np.asarray(v, dtype=np.float64))
        faces.append(np.asarray(f, dtype=np.int64) + offset)
        offset += len(v)
    return np.concatenate(verts), np.concatenate(faces)


def mesh_area(vertices: F64, faces: I64) -> float:
    """Total triangle area [m^2]."""
    if len(faces) == 0:
        return 0.0
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    return float(0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum())


def sample_mesh(vertices: F64, faces: I64, spacing: float, seed: int = 0) -> F64:
    """Points [m] sampled uniformly on the triangles, about one per ``spacing``^2 [m^2]."""
    if len(faces) == 0:
        return np.zeros((0, 3))
    rng = np.random.default_rng(seed)
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    areas = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    n = max(1, int(areas.sum() / spacing**2))
    idx = rng.choice(len(faces), size=n, p=areas / areas.sum())
    r1 = np.sqrt(rng.random(n))[:, None]
    r2 = rng.random(n)[:, None]
    pts: F64 = (1 - r1) * a[idx] + r1 * (1 - r2) * b[idx] + r1 * r2 * c[idx]
    return pts


def oriented_box(
    origin: Sequence[float],
    direction: Sequence[float],
    u: tuple[float, float],
    v: tuple[float, float],
    z: tuple[float, float],
) -> tuple[F64, I64]:
    """A closed box spanning ``u`` along unit ``direction`` (x, y), ``v`` across it, ``z`` up [m].

    ``origin`` is the (x, y) of u = v = 0; v grows to the left of ``direction``. Faces and
    vertex order as :func:`box_mesh` (outward triangles).
    """
    v_local, f = box_mesh((u[0], v[0], z[0]), (u[1], v[1], z[1]))
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    rot = np.array([[d[0], -d[1], 0.0], [d[1], d[0], 0.0], [0.0, 0.0, 1.0]])
    out: F64 = v_local @ rot.T + np.array([origin[0], origin[1], 0.0])
    return out, f


def prism_mesh(polygon: F64, z0: float, z1: float) -> tuple[F64, I64]:
    """A closed prism over a convex counter-clockwise (K,2) ``polygon`` [m], from ``z0`` to ``z1``."""
    p = np.asarray(polygon, dtype=np.float64)
    k = len(p)
    v = np.vstack([np.column_stack([p, np.full(k, z0)]), np.column_stack([p, np.full(k, z1)])])
    faces: list[list[int]] = []
    for i in range(1, k - 1):
        faces.append([0, i + 1, i])  # bottom, facing down
        faces.append([k, k + i, k + i + 1])  # top, facing up
    for i in range(k):
        j = (i + 1) % k
        faces.append([i, j, k + j])
        faces.append([i, k + j, k + i])
    return v, np.array(faces, dtype=np.int64)


def polygon_distance(points: F64, polygon: F64) -> F64:
    """Distance [m] from (N,2) ``points`` to a convex (K,2) ``polygon`` (0 inside)."""
    pts = np.asarray(points, dtype=np.float64)
    poly = np.asarray(polygon, dtype=np.float64)
    k = len(poly)
    best = np.full(len(pts), np.inf)
    inside = np.ones(len(pts), dtype=bool)
    area = 0.5 * float(
        np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1])
    )
    sign = 1.0 if area >= 0 else -1.0
    for i in range(k):
        a, b = poly[i], poly[(i + 1) % k]
        ab = b - a
        t = np.clip(((pts - a) @ ab) / max(float(ab @ ab), 1e-18), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(pts - (a + t[:, None] * ab), axis=1))
        cross = ab[0] * (pts[:, 1] - a[1]) - ab[1] * (pts[:, 0] - a[0])
        inside &= sign * cross >= 0
    out: F64 = np.where(inside, 0.0, best)
    return out
