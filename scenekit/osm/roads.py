"""Roads: ``highway`` ways -> flat ribbons a few centimetres above the ground.

A closed way with ``area=yes`` (a pedestrian square) is the polygon itself.
Width [m]: the ``width`` tag (``"7"``, ``"7 m"``, ``"20 ft"``), else ``lanes`` x
``LANE_WIDTH_M``, else the class default in ``CLASS_WIDTH_M``. Each ribbon is the way
buffered by half its width (flat ends, mitred joins), clipped to the scene area and
triangulated; it lies at ``ROAD_Z_M`` above the ground so its faces never coincide with
``ground_000``. Ways that are not surfaces outdoors (tunnels, ``layer`` < 0, indoor,
platforms, corridors, proposed or under construction) are skipped and counted.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np
from shapely.geometry import LineString, MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.geometry.polygon import orient

from scenekit.osm.buildings import (
    Faces,
    MeshBuilder,
    Vertices,
    parse_count,
    parse_length_m,
    triangulate,
)

ROAD_Z_M = 0.05
"""Height of road ribbons above the ground plane [m]."""
LANE_WIDTH_M = 3.25
"""Width of one lane [m] when only ``lanes`` is tagged."""
MAX_WIDTH_M = 60.0
CLASS_WIDTH_M: dict[str, float] = {
    "motorway": 14.0,
    "trunk": 12.0,
    "primary": 10.0,
    "secondary": 8.0,
    "tertiary": 7.0,
    "motorway_link": 6.0,
    "trunk_link": 6.0,
    "primary_link": 6.0,
    "secondary_link": 6.0,
    "tertiary_link": 6.0,
    "residential": 6.0,
    "unclassified": 6.0,
    "living_street": 5.0,
    "road": 6.0,
    "service": 4.0,
    "busway": 4.0,
    "pedestrian": 5.0,
    "track": 3.0,
    "cycleway": 2.0,
    "footway": 2.0,
    "bridleway": 2.0,
    "steps": 2.0,
    "path": 1.5,
    "trail": 1.5,
}
"""Default width [m] per ``highway`` class; other classes get ``DEFAULT_WIDTH_M``."""
DEFAULT_WIDTH_M = 4.0
SKIP_CLASSES = frozenset(
    {
        "proposed",
        "construction",
        "abandoned",
        "razed",
        "platform",
        "corridor",
        "elevator",
        "bus_stop",
        "crossing",
        "street_lamp",
        "traffic_signals",
        "raceway",
    }
)
VEHICLE_CLASSES = frozenset(
    k
    for k in CLASS_WIDTH_M
    if k
    not in {"pedestrian", "track", "cycleway", "footway", "bridleway", "steps", "path", "trail"}
)
"""Classes kept by ``roads="vehicle"``."""

RoadMode = Literal["all", "vehicle", "none"]


@dataclass(frozen=True)
class RoadWidth:
    """A road's width [m] and which tag (``width``, ``lanes`` or ``class``) decided it."""

    width_m: float
    source: Literal["width", "lanes", "class"]


def road_width(tags: Mapping[str, str]) -> RoadWidth:
    """Width of a ``highway`` way from its tags (see the module docstring)."""
    w = parse_length_m(tags.get("width"))
    if w is not None and w <= MAX_WIDTH_M:
        return RoadWidth(w, "width")
    lanes = parse_count(tags.get("lanes"))
    if lanes is not None and lanes <= 16:
        return RoadWidth(lanes * LANE_WIDTH_M, "lanes")
    return RoadWidth(CLASS_WIDTH_M.get(tags.get("highway", ""), DEFAULT_WIDTH_M), "class")


def skip_reason(tags: Mapping[str, str], mode: RoadMode) -> str | None:
    """Why a ``highway`` way is not a road surface here, or None to keep it."""
    cls = tags.get("highway", "")
    if mode == "none":
        return "road_not_requested"
    if cls in SKIP_CLASSES:
        return "road_not_a_surface"
    if tags.get("tunnel", "no") not in ("no", "") or tags.get("indoor", "no") not in ("no", ""):
        return "road_underground_or_indoor"
    layer = parse_layer(tags.get("layer"))
    if layer is not None and layer < 0:
        return "road_underground_or_indoor"
    if mode == "vehicle" and cls not in VEHICLE_CLASSES:
        return "road_not_requested"
    return None


def parse_layer(text: str | None) -> int | None:
    """The ``layer`` tag as an integer, or None."""
    if text is None:
        return None
    try:
        return int(text.strip())
    except ValueError:
        return None


def is_area(tags: Mapping[str, str], xy: np.ndarray) -> bool:
    """Whether a ``highway`` way is a paved area (``area=yes`` on a closed way: a square)."""
    closed = len(xy) >= 4 and bool(np.allclose(xy[0], xy[-1]))
    return closed and tags.get("area") == "yes"


def ribbon(
    xy: np.ndarray, width_m: float, area: Polygon, *, as_area: bool = False
) -> MultiPolygon | None:
    """The road surface, clipped to ``area``: polyline ``xy`` [m] buffered by ``width_m``/2,
    or with ``as_area`` the polygon ``xy`` itself (None if empty or self-intersecting)."""
    surface: BaseGeometry
    if as_area:
        poly = Polygon(xy)
        if not poly.is_valid or poly.area < 1e-2:
            return None
        surface = poly
    else:
        line = LineString(xy)
        if line.length < 1e-3:
            return None
        surface = line.buffer(0.5 * width_m, cap_style="flat", join_style="mitre", mitre_limit=2.0)
    surface = surface.intersection(area)
    parts = [
        g for g in getattr(surface, "geoms", [surface]) if isinstance(g, Polygon) and g.area > 1e-2
    ]
    if not parts:
        return None
    return MultiPolygon([orient(p, sign=1.0) for p in parts])


def ribbon_mesh(surface: MultiPolygon, z_m: float = ROAD_Z_M) -> tuple[Vertices, Faces]:
    """Triangles of a road surface at height ``z_m`` [m], normals up."""
    builder = MeshBuilder()
    for poly in surface.geoms:
        pxy, tri = triangulate(poly)
        builder.add(np.column_stack([pxy, np.full(len(pxy), z_m)]), tri)
    return builder.arrays()
