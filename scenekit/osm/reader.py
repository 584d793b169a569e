"""Read buildings and highways from an OpenStreetMap file (XML ``.osm`` or ``.osm.pbf``).

Parsing is done by pyosmium (libosmium). Building *ways* are taken from their node
locations directly (so a bow-tie way reaches the footprint checks and is counted as
self-intersecting rather than vanishing); building *multipolygon relations* go through
libosmium's area assembler, which joins the member ways into outer rings with holes
(courtyards). Objects cut by the edge of the extract (missing nodes or members) are
skipped and counted.
"""

from __future__ import annotations

import collections
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import NDArray

from scenekit.errors import ConfigError, SceneFormatError
from scenekit.osm.geo import BBox

if TYPE_CHECKING:
    import osmium

MAP_SUFFIXES = (".osm", ".osm.pbf", ".pbf", ".osm.bz2", ".osm.gz", ".o5m", ".opl")
"""File name endings pyosmium can read."""

LonLat = NDArray[np.float64]
"""``[N, 2]`` array of (lon, lat) [deg]."""


@dataclass(frozen=True)
class LonLatPolygon:
    """One outer ring and its holes, each a closed ``[N, 2]`` (lon, lat) [deg] array."""

    outer: LonLat
    holes: tuple[LonLat, ...] = ()


@dataclass(frozen=True)
class OsmBuilding:
    """A building way or multipolygon relation: its id, tags and rings."""

    osm_type: Literal["way", "relation"]
    osm_id: int
    tags: Mapping[str, str]
    polygons: tuple[LonLatPolygon, ...]

    @property
    def name(self) -> str:
        """Scene object name: ``building_<way id>`` or ``building_r<relation id>``."""
        return f"building_{self.osm_id}" if self.osm_type == "way" else f"building_r{self.osm_id}"


@dataclass(frozen=True)
class OsmRoad:
    """A ``highway`` way: its id, tags and (lon, lat) [deg] polyline."""

    osm_id: int
    tags: Mapping[str, str]
    coords: LonLat

    @property
    def name(self) -> str:
        """Scene object name ``road_<way id>``."""
        return f"road_{self.osm_id}"


@dataclass
class OsmData:
    """What :func:`read_osm` found inside the bbox, and what it skipped (counts)."""

    buildings: list[OsmBuilding] = field(default_factory=list)
    roads: list[OsmRoad] = field(default_factory=list)
    skipped: collections.Counter[str] = field(default_factory=collections.Counter)
    """Reasons -> number of objects skipped while reading (e.g. ``building_incomplete``)."""
    in_file: collections.Counter[str] = field(default_factory=collections.Counter)
    """Totals in the whole file: ``building_way``, ``building_relation``, ``highway``."""
    file_bounds: BBox | None = None
    """The extent of the file's nodes [deg], for error messages."""


def _check_path(path: Path) -> None:
    if not path.exists():
        raise ConfigError(f"map file {path} not found")
    if not path.is_file():
        raise ConfigError(f"map file {path} is not a file")
    if not any(path.name.lower().endswith(s) for s in MAP_SUFFIXES):
        raise ConfigError(
            f"map file {path} has an unknown extension",
            hint="use an OpenStreetMap .osm (XML) or .osm.pbf file",
        )


def _is_building(tags: Mapping[str, str]) -> bool:
    value = tags.get("building")
    return value is not None and value != "no"


def _ring_array(nodes: Iterable[osmium.osm.NodeRef]) -> LonLat | None:
    """(lon, lat) of a ring's nodes; None if any node has no location."""
    pts: list[tuple[float, float]] = []
    for n in nodes:
        loc = n.location
        if not loc.valid():
            return None
        pts.append((loc.lon, loc.lat))
    return np.asarray(pts, dtype=np.float64).reshape(-1, 2)


def _centre_inside(bbox: BBox | None, ring: LonLat) -> bool:
    if bbox is None:
        return True
    c = ring[:-1].mean(axis=0) if len(ring) > 1 else ring.mean(axis=0)
    return bool(bbox.contains(np.array([c[1]]), np.array([c[0]]))[0])


def read_osm(path: Path, bbox: BBox | None = None) -> OsmData:
    """Buildings whose footprint centre lies in ``bbox``, and highways that reach into it.

    ``bbox=None`` keeps everything in the file.
    Malformed files raise a one-line :class:`SceneFormatError`. Relations and ways with
    nodes or members missing from the file are counted in ``skipped`` and left out.
    """
    import osmium

    path = Path(path)
    _check_path(path)
    data = OsmData()
    lat_min, lat_max, lon_min, lon_max = 90.0, -90.0, 180.0, -180.0
    done_relations: set[int] = set()
    outer_of: dict[int, int] = {}  # way id -> building relation that uses it as an outer ring
    members_of: dict[int, list[int]] = {}  # building relation -> its member ways
    complete_ways: set[int] = set()  # ways with every node location in the file
    try:
        processor = (
            osmium.FileProcessor(str(path))
            .with_locations()
            .with_areas(osmium.filter.KeyFilter("building"))
        )
        for obj in processor:
            if isinstance(obj, osmium.osm.Node):
                loc = obj.location
                if loc.valid():
                    lat_min, lat_max = min(lat_min, loc.lat), max(lat_max, loc.lat)
                    lon_min, lon_max = min(lon_min, loc.lon), max(lon_max, loc.lon)
            elif isinstance(obj, osmium.osm.Way):
                if all(n.location.valid() for n in obj.nodes):
                    complete_ways.add(int(obj.id))
                tags = dict(obj.tags)
                if _is_building(tags):
                    data.in_file["building_way"] += 1
                    _add_building_way(data, bbox, obj, tags)
                elif "highway" in tags:
                    data.in_file["highway"] += 1
                    _add_road(data, bbox, obj, tags)
            elif isinstance(obj, osmium.osm.Relation):
                tags = dict(obj.tags)
                if _is_building(tags) and tags.get("type") == "multipolygon":
                    data.in_file["building_relation"] += 1
                    ways = members_of.setdefault(int(obj.id), [])
                    for m in obj.members:
                        if m.type == "w":
                            ways.append(int(m.ref))
                            if m.role in ("outer", ""):
                                outer_of[int(m.ref)] = int(obj.id)
            elif isinstance(obj, osmium.osm.Area) and not obj.from_way():
                tags = dict(obj.tags)
                # (the assembler drops type=multipolygon from the tags)
                if _is_building(tags) and _add_building_area(data, bbox, obj, tags):
                    done_relations.add(obj.orig_id())
    except (RuntimeError, ValueError, osmium.InvalidLocationError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise SceneFormatError(
            f"cannot read OpenStreetMap data: {first}",
            path=path,
            hint="check that the file is a complete .osm (XML) or .osm.pbf export",
        ) from None
    # A building way that is also an outer ring of an assembled building relation is the
    # same building tagged twice: keep the relation (it has the courtyards).
    kept = [
        b
        for b in data.buildings
        if not (b.osm_type == "way" and outer_of.get(b.osm_id, -1) in done_relations)
    ]
    if len(kept) < len(data.buildings):
        data.skipped["building_duplicate_of_relation"] += len(data.buildings) - len(kept)
    data.buildings = kept
    for rel_id, ways in members_of.items():
        if rel_id in done_relations:
            continue
        if ways and all(w in complete_ways for w in ways):
            data.skipped["building_relation_invalid"] += 1  # rings do not close, or cross
        else:
            data.skipped["building_relation_incomplete"] += 1  # members cut off by the extract
    if lat_min <= lat_max and lon_min < lon_max and lat_min < lat_max:
        try:
            data.file_bounds = BBox(lat_min, lon_min, lat_max, lon_max)
        except ConfigError:
            data.file_bounds = None
    return data


def _add_building_way(
    data: OsmData, bbox: BBox | None, way: osmium.osm.Way, tags: dict[str, str]
) -> None:
    if not way.is_closed():
        data.skipped["building_unclosed"] += 1
        return
    ring = _ring_array(way.nodes)
    if ring is None:
        data.skipped["building_incomplete"] += 1
        return
    if not _centre_inside(bbox, ring):
        data.skipped["building_outside_bbox"] += 1
        return
    osm_id = int(way.id)
    data.buildings.append(OsmBuilding("way", osm_id, tags, (LonLatPolygon(ring),)))


def _add_building_area(
    data: OsmData, bbox: BBox | None, area: osmium.osm.Area, tags: dict[str, str]
) -> bool:
    """Add an assembled relation; False when libosmium could not assemble its rings."""
    polygons: list[LonLatPolygon] = []
    for outer in area.outer_rings():
        ring = _ring_array(outer)
        if ring is None:
            continue
        holes = [_ring_array(inner) for inner in area.inner_rings(outer)]
        polygons.append(LonLatPolygon(ring, tuple(h for h in holes if h is not None)))
    if not polygons:  # libosmium gives an empty area when the rings do not assemble
        return False
    biggest = max(polygons, key=lambda p: len(p.outer))
    if not _centre_inside(bbox, biggest.outer):
        data.skipped["building_outside_bbox"] += 1
        return True
    osm_id = int(area.orig_id())
    data.buildings.append(OsmBuilding("relation", osm_id, tags, tuple(polygons)))
    return True


def _add_road(data: OsmData, bbox: BBox | None, way: osmium.osm.Way, tags: dict[str, str]) -> None:
    pts: list[tuple[float, float]] = []
    for n in way.nodes:
        if n.location.valid():
            pts.append((n.location.lon, n.location.lat))
    if len(pts) < 2:
        data.skipped["road_incomplete"] += 1
        return
    coords = np.asarray(pts, dtype=np.float64)
    if bbox is not None and not bool(bbox.contains(coords[:, 1], coords[:, 0]).any()):
        # a long way may cross the box with no node inside: keep it if its extent overlaps
        lo, hi = coords.min(axis=0), coords.max(axis=0)
        if hi[0] < bbox.west or lo[0] > bbox.east or hi[1] < bbox.south or lo[1] > bbox.north:
            data.skipped["road_outside_bbox"] += 1
            return
    osm_id = int(way.id)
    data.roads.append(OsmRoad(osm_id, tags, coords))
