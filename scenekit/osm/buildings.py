"""Building heights (tag precedence), roof shapes and the extruded prism meshes.

Height precedence (the first that parses wins, and the report counts each):

1. ``height`` [m]: the total height, roof included (``"12"``, ``"12.5 m"``, ``"40 ft"``).
2. ``building:levels`` x ``storey_height_m``: the walls; a pitched roof goes on top.
3. ``default_height_m``: the walls; a pitched roof goes on top.

The base is ``min_height`` [m], else ``building:min_level`` x ``storey_height_m``, else 0.
A pitched roof is ``roof:height`` [m] high, else ``roof:levels`` x ``storey_height_m``,
else ``default_roof_height_m``; it takes at most half of a tagged ``height`` (the walls
get the rest), and at most the wall height when it sits on top of levels or the default.

Roofs: ``flat`` (default and fallback), ``gabled`` and ``hipped`` on four-cornered
footprints without holes, ``pyramidal`` on convex footprints without holes. Any other
``roof:shape`` (dome, gambrel, ...) or a footprint that does not fit becomes flat, and is
counted as a roof fallback.

Meshes: each building gives two objects, ``building_<id>`` (the vertical walls, gable
ends included, normals outwards; courtyard walls face the courtyard) and
``building_<id>_roof`` (the roof, normals up). There is no bottom face: it would lie in
the ground plane (``ground_000``), which closes the prism.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry import Polygon

HeightSource = Literal["height", "levels", "default"]
RoofShape = Literal["flat", "gabled", "hipped", "pyramidal"]
PITCHED: tuple[RoofShape, ...] = ("gabled", "hipped", "pyramidal")

Vertices = NDArray[np.float32]
Faces = NDArray[np.int64]

_LENGTH = re.compile(
    r"^\s*([0-9]+(?:[.,][0-9]+)?)\s*(m|meters?|metres?|ft|feet|')?\s*$", re.IGNORECASE
)
_NUMBER = re.compile(r"^\s*([0-9]+(?:[.,][0-9]+)?)")
FEET_M = 0.3048
MAX_HEIGHT_M = 1000.0
"""Heights above this [m] are treated as typing errors (the next source is used)."""


@dataclass(frozen=True)
class HeightOptions:
    """Height settings [m]."""

    storey_height_m: float = 3.0
    default_height_m: float = 10.0
    default_roof_height_m: float = 3.0


@dataclass(frozen=True)
class Heights:
    """Where a building's walls start and end and its roof top [m], and what decided."""

    base_m: float
    wall_top_m: float
    roof_top_m: float
    source: HeightSource
    roof_shape: RoofShape
    roof_requested: str
    """The ``roof:shape`` tag as written ('' when absent)."""


def parse_length_m(text: str | None) -> float | None:
    """``"12"``, ``"12.5 m"``, ``"12,5"``, ``"40 ft"`` -> metres; None if not a length."""
    if text is None:
        return None
    m = _LENGTH.match(text)
    if not m:
        return None
    value = float(m.group(1).replace(",", "."))
    unit = (m.group(2) or "m").lower()
    if unit in ("ft", "feet", "'"):
        value *= FEET_M
    return value if 0.0 < value <= MAX_HEIGHT_M else None


def parse_count(text: str | None) -> float | None:
    """``"4"``, ``"4.5"``, ``"4;5"`` (first value) -> a level count; None if not one."""
    if text is None:
        return None
    m = _NUMBER.match(text)
    if not m:
        return None
    value = float(m.group(1).replace(",", "."))
    return value if 0.0 < value <= 300.0 else None


def _roof_shape(tags: Mapping[str, str]) -> tuple[RoofShape, str]:
    raw = tags.get("roof:shape", "").strip().lower()
    if raw in ("gabled", "hipped", "pyramidal"):
        return raw, raw  # type: ignore[return-value]
    return "flat", raw


def heights(tags: Mapping[str, str], opts: HeightOptions, *, flat: bool = False) -> Heights:
    """Heights [m] of one building from its tags (see the module docstring).

    ``flat`` forces a flat roof (used when the requested shape does not fit the footprint).
    """
    storey = opts.storey_height_m
    base = parse_length_m(tags.get("min_height"))
    if base is None:
        min_level = parse_count(tags.get("building:min_level"))
        base = min_level * storey if min_level is not None else 0.0
    shape, raw = _roof_shape(tags)
    if flat:
        shape = "flat"
    roof_h = 0.0
    if shape in PITCHED:
        roof_h = parse_length_m(tags.get("roof:height")) or 0.0
        if not roof_h:
            roof_levels = parse_count(tags.get("roof:levels"))
            roof_h = roof_levels * storey if roof_levels else opts.default_roof_height_m
    total = parse_length_m(tags.get("height"))
    if total is not None and total > base:
        roof_h = min(roof_h, 0.5 * (total - base))
        return Heights(base, total - roof_h, total, "height", shape, raw)
    levels = parse_count(tags.get("building:levels"))
    source: HeightSource
    if levels is not None and levels * storey > base:
        top, source = levels * storey, "levels"
    else:
        top, source = max(opts.default_height_m, base + storey), "default"
    roof_h = min(roof_h, top - base)
    return Heights(base, top, top + roof_h, source, shape, raw)


# -- meshes -----------------------------------------------------------------------------------


def triangulate(poly: Polygon) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Constrained Delaunay triangles of ``poly`` (holes kept out), counter-clockwise.

    Returns the corner coordinates ``[K, 2]`` [m] and triangles ``[M, 3]`` indexing them.
    """
    index: dict[tuple[float, float], int] = {}
    tris: list[tuple[int, int, int]] = []
    for tri in shapely.constrained_delaunay_triangles(poly).geoms:
        c = list(tri.exterior.coords)[:3]
        ids = []
        for p in c:
            key = (float(p[0]), float(p[1]))
            ids.append(index.setdefault(key, len(index)))
        (x0, y0), (x1, y1), (x2, y2) = c[0][:2], c[1][:2], c[2][:2]
        cross = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)
        if abs(cross) < 1e-9:
            continue
        tris.append((ids[0], ids[1], ids[2]) if cross > 0 else (ids[0], ids[2], ids[1]))
    xy = np.array(list(index), dtype=np.float64).reshape(-1, 2)
    return xy, np.array(tris, dtype=np.int64).reshape(-1, 3)


class MeshBuilder:
    """Accumulates triangles; vertices [m] are float64 until :meth:`arrays`."""

    def __init__(self) -> None:
        self.vertices: list[NDArray[np.float64]] = []
        self.faces: list[NDArray[np.int64]] = []
        self.count = 0

    def add(self, vertices: NDArray[np.float64], faces: NDArray[np.int64]) -> None:
        self.vertices.append(np.asarray(vertices, dtype=np.float64).reshape(-1, 3))
        self.faces.append(np.asarray(faces, dtype=np.int64).reshape(-1, 3) + self.count)
        self.count += len(self.vertices[-1])

    def arrays(self) -> tuple[Vertices, Faces]:
        """float32 vertices and int64 faces, zero-area triangles removed."""
        v = np.concatenate(self.vertices).astype(np.float32)
        f = np.concatenate(self.faces)
        a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
        area2 = np.linalg.norm(np.cross(b - a, c - a), axis=1)
        return v, f[area2 > 1e-6]


def _walls(builder: MeshBuilder, ring: NDArray[np.float64], z0: float, z1: float) -> None:
    """Vertical quads along a ring (its last point not repeated), facing right of travel."""
    n = len(ring)
    bottom = np.column_stack([ring, np.full(n, z0)])
    top = np.column_stack([ring, np.full(n, z1)])
    i = np.arange(n)
    j = (i + 1) % n
    faces = np.concatenate([np.column_stack([i, j, n + j]), np.column_stack([i, n + j, n + i])])
    builder.add(np.concatenate([bottom, top]), faces)


def _ring(coords: object) -> NDArray[np.float64]:
    return np.asarray(coords, dtype=np.float64)[:-1, :2]


def _quad_corners(poly: Polygon) -> NDArray[np.float64] | None:
    """The four corners (counter-clockwise) of a convex four-cornered footprint, else None."""
    if poly.interiors:
        return None
    simple = poly.simplify(0.05)
    if not isinstance(simple, Polygon) or len(simple.exterior.coords) != 5:
        return None
    if simple.convex_hull.area > simple.area * 1.001:
        return None
    corners = _ring(simple.exterior.coords)
    x, y = corners[:, 0], corners[:, 1]
    signed = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    return corners if signed > 0 else corners[::-1].copy()


def roof_fits(poly_parts: list[Polygon], shape: RoofShape) -> bool:
    """Whether ``shape`` can be built on every part of the footprint."""
    if shape == "flat":
        return True
    if shape == "pyramidal":
        return all(not p.interiors and p.convex_hull.area <= p.area * 1.001 for p in poly_parts)
    return all(_quad_corners(p) is not None for p in poly_parts)


def _pitched_roof(
    walls: MeshBuilder,
    roof: MeshBuilder,
    poly: Polygon,
    shape: RoofShape,
    z1: float,
    z2: float,
    across: bool,
) -> bool:
    """Add a gabled, hipped or pyramidal roof over ``poly``; False if it does not fit."""
    if shape == "pyramidal":
        if poly.interiors or poly.convex_hull.area > poly.area * 1.001:
            return False
        ring = _ring(poly.exterior.coords)
        apex = np.array([[*np.asarray(poly.centroid.coords[0])[:2], z2]])
        n = len(ring)
        v = np.concatenate([np.column_stack([ring, np.full(n, z1)]), apex])
        i = np.arange(n)
        roof.add(v, np.column_stack([i, (i + 1) % n, np.full(n, n)]))
        return True
    p = _quad_corners(poly)
    if p is None:
        return False
    e = [np.linalg.norm(p[(k + 1) % 4] - p[k]) for k in range(4)]
    long_first = e[0] + e[2] >= e[1] + e[3]
    if long_first == across:
        p = np.roll(p, -1, axis=0)  # make edges 0 and 2 the ones parallel to the ridge
        e = e[1:] + e[:1]
    r0 = 0.5 * (p[3] + p[0])  # ridge ends: midpoints of the short edges 3 and 1
    r1 = 0.5 * (p[1] + p[2])
    if shape == "hipped":
        ridge = r1 - r0
        length = float(np.linalg.norm(ridge))
        inset = min(0.25 * (e[1] + e[3]), 0.45 * length)  # about 45-degree hips
        r0, r1 = r0 + ridge / length * inset, r1 - ridge / length * inset
    low = np.column_stack([p, np.full(4, z1)])
    high = np.array([[*r0, z2], [*r1, z2]])
    v = np.concatenate([low, high])  # 0..3 eaves corners, 4 = r0, 5 = r1
    slopes = np.array([[0, 1, 5], [0, 5, 4], [2, 3, 4], [2, 4, 5]])
    ends = np.array([[1, 2, 5], [3, 0, 4]])
    roof.add(v, slopes)
    (roof if shape == "hipped" else walls).add(v, ends)
    return True


def building_meshes(
    poly_parts: list[Polygon], h: Heights, tags: Mapping[str, str]
) -> tuple[tuple[Vertices, Faces], tuple[Vertices, Faces]]:
    """(walls, roof) meshes [m] for the footprint polygons of one building.

    Polygons must be oriented (outer counter-clockwise, holes clockwise); a pitched
    ``h.roof_shape`` must fit them (:func:`roof_fits`), else it is built flat.
    """
    walls, roof = MeshBuilder(), MeshBuilder()
    across = tags.get("roof:orientation", "").strip().lower() == "across"
    for poly in poly_parts:
        _walls(walls, _ring(poly.exterior.coords), h.base_m, h.wall_top_m)
        for hole in poly.interiors:
            _walls(walls, _ring(hole.coords), h.base_m, h.wall_top_m)
        done = False
        if h.roof_shape in PITCHED and h.roof_top_m > h.wall_top_m + 1e-3:
            done = _pitched_roof(
                walls, roof, poly, h.roof_shape, h.wall_top_m, h.roof_top_m, across
            )
        if not done:
            xy, tri = triangulate(poly)
            roof.add(np.column_stack([xy, np.full(len(xy), h.wall_top_m)]), tri)
    return walls.arrays(), roof.arrays()


def roof_area_xy(vertices: Vertices, faces: Faces) -> float:
    """Area of a mesh's projection on the ground [m^2] (sum over triangles)."""
    v = vertices.astype(np.float64)
    a, b, c = v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]
    u, w = b - a, c - a
    return float(0.5 * np.abs(u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0]).sum())
