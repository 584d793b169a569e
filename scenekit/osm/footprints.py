"""Footprints in the local frame: OSM rings -> valid shapely polygons, or a skip reason.

A footprint is skipped (and counted) when it is degenerate (fewer than 3 distinct corners,
or an area below ``min_area_m2``) or self-intersecting (a bow-tie way, a ring that touches
itself, holes crossing the outline): Sionna would trace it, but the result is nonsense.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import shapely
from shapely.geometry import LinearRing, MultiPolygon, Polygon
from shapely.geometry.polygon import orient

from scenekit.osm.geo import EnuFrame
from scenekit.osm.reader import LonLat, OsmBuilding

MIN_AREA_M2 = 1.0
"""Footprints smaller than this [m^2] are degenerate."""

SkipReason = Literal["degenerate", "self_intersecting"]


@dataclass(frozen=True)
class Footprint:
    """A building's footprint in the local frame [m]: one or more polygons with holes."""

    building: OsmBuilding
    geometry: MultiPolygon
    """Outer rings counter-clockwise, holes clockwise (seen from above)."""

    @property
    def area_m2(self) -> float:
        """Footprint area (holes excluded) [m^2]."""
        return float(self.geometry.area)


def _local_ring(frame: EnuFrame, ring: LonLat) -> list[tuple[float, float]]:
    xy = frame.to_local(ring[:, 1], ring[:, 0])
    pts = [(float(x), float(y)) for x, y in xy]
    out: list[tuple[float, float]] = []
    for p in pts:  # drop repeated nodes (OSM ways sometimes repeat one)
        if not out or abs(p[0] - out[-1][0]) > 1e-6 or abs(p[1] - out[-1][1]) > 1e-6:
            out.append(p)
    if len(out) > 1 and out[0] == out[-1]:
        out.pop()
    return out


def footprint(
    building: OsmBuilding, frame: EnuFrame, *, min_area_m2: float = MIN_AREA_M2
) -> Footprint | SkipReason:
    """The footprint of ``building`` in ``frame``, or why it is skipped."""
    polygons: list[Polygon] = []
    for part in building.polygons:
        outer = _local_ring(frame, part.outer)
        if len(outer) < 3:
            return "degenerate"
        holes = [h for h in (_local_ring(frame, r) for r in part.holes) if len(h) >= 3]
        ring = LinearRing(outer)
        if shapely.convex_hull(ring).area < min_area_m2:
            return "degenerate"  # collinear or tiny, whatever the order of its corners
        if not ring.is_simple:
            return "self_intersecting"  # a bow-tie or a ring that touches itself
        poly = Polygon(outer, holes)
        if not poly.is_valid:
            return "self_intersecting"  # holes crossing the outline or each other
        if poly.area < min_area_m2:
            return "degenerate"
        polygons.append(orient(poly, sign=1.0))
    if not polygons:
        return "degenerate"
    multi = MultiPolygon(polygons)
    if len(polygons) > 1 and not multi.is_valid:
        return "self_intersecting"  # the outer rings of one relation overlap
    return Footprint(building, multi)


def ring_area_deg(ring: LonLat) -> float:
    """Shoelace area of a (lon, lat) ring [deg^2] (for quick sanity checks only)."""
    x, y = ring[:, 0], ring[:, 1]
    return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
