"""An OpenStreetMap area -> a scenekit scene: buildings, roads and a ground plane.

The local frame is East-North-Up around the bbox centre (recorded in ``scene.json`` as
``geo_origin``), x east, y north, z up [m], ground at z = 0. Object names:
``building_<way id>`` / ``building_r<relation id>`` (walls) and ``..._roof`` (roof),
``road_<way id>``, ``ground_000``. Materials come from tags through the naming rules
(:mod:`scenekit.osm.materials`), each with its provenance.
"""

from __future__ import annotations

import collections
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from shapely.geometry import MultiPolygon, Polygon

from scenekit.errors import ConfigError
from scenekit.materials.itu import DEFAULT_FREQUENCY_HZ, load_itu_table
from scenekit.materials.rules import load_naming_rules
from scenekit.osm.buildings import (
    Faces,
    HeightOptions,
    Vertices,
    building_meshes,
    heights,
    roof_fits,
)
from scenekit.osm.footprints import MIN_AREA_M2, Footprint, footprint
from scenekit.osm.geo import BBox, EnuFrame
from scenekit.osm.materials import GroundKind, MaterialChoice, OsmMaterials
from scenekit.osm.reader import OsmData, read_osm
from scenekit.osm.roads import (
    RoadMode,
    is_area,
    ribbon,
    ribbon_mesh,
    road_width,
    skip_reason,
)
from scenekit.scene.model import GeoOrigin, Scene, SceneObject
from scenekit.scene.scenedir import MESH_DIR

GROUND_NAME = "ground_000"
REPORT_JSON = "osm_report.json"
FOOTPRINT_PNG = "footprints.png"

Mesh = tuple[Vertices, Faces]


@dataclass(frozen=True)
class OsmOptions:
    """How to turn a map into a scene (heights [m], frequency [Hz], ground, roads)."""

    frequency_hz: float = DEFAULT_FREQUENCY_HZ
    heights: HeightOptions = field(default_factory=HeightOptions)
    ground: GroundKind = "medium_dry"
    ground_from_user: bool = False
    roads: RoadMode = "all"
    min_area_m2: float = MIN_AREA_M2
    ground_margin_m: float = 10.0
    """How far the ground extends beyond the bbox and every kept building [m]."""
    rules: Sequence[Path] = ()
    """Extra naming-rule files, tried before the defaults."""


@dataclass
class OsmReport:
    """What was built and what was skipped, with the counts the CLI prints."""

    map_path: str
    bbox: BBox
    origin: GeoOrigin
    frequency_hz: float
    buildings: int = 0
    roads: int = 0
    footprint_area_m2: float = 0.0
    height_sources: collections.Counter[str] = field(default_factory=collections.Counter)
    roof_shapes: collections.Counter[str] = field(default_factory=collections.Counter)
    roof_fallbacks: int = 0
    road_widths: collections.Counter[str] = field(default_factory=collections.Counter)
    materials: collections.Counter[str] = field(default_factory=collections.Counter)
    skipped: collections.Counter[str] = field(default_factory=collections.Counter)
    in_file: collections.Counter[str] = field(default_factory=collections.Counter)
    extent_m: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    """Ground extent (xmin, ymin, xmax, ymax) [m]."""

    def as_dict(self) -> dict[str, Any]:
        """Plain data for ``osm_report.json`` and ``--json``."""
        return {
            "map": self.map_path,
            "bbox": [self.bbox.south, self.bbox.west, self.bbox.north, self.bbox.east],
            "origin": self.origin.model_dump(),
            "frequency_hz": self.frequency_hz,
            "buildings": self.buildings,
            "roads": self.roads,
            "footprint_area_m2": round(self.footprint_area_m2, 3),
            "height_sources": dict(sorted(self.height_sources.items())),
            "roof_shapes": dict(sorted(self.roof_shapes.items())),
            "roof_fallbacks": self.roof_fallbacks,
            "road_widths": dict(sorted(self.road_widths.items())),
            "materials": dict(sorted(self.materials.items())),
            "skipped": dict(sorted(self.skipped.items())),
            "in_file": dict(sorted(self.in_file.items())),
            "extent_m": list(self.extent_m),
        }


@dataclass
class OsmScene:
    """A built scene, its meshes and the 2-D geometry behind them (for plots and tests)."""

    scene: Scene
    meshes: dict[str, Mesh]
    footprints: list[Footprint]
    roads: dict[str, MultiPolygon]
    area: Polygon
    """The bbox in the local frame [m]."""
    report: OsmReport


def _obj(name: str, choice: MaterialChoice) -> SceneObject:
    return SceneObject(
        name=name,
        mesh=f"{MESH_DIR}/{name}.ply",
        category=choice.category,
        material=choice.spec,
        provenance=choice.provenance,
    )


def _local_area(frame: EnuFrame, bbox: BBox) -> Polygon:
    lat = np.array([bbox.south, bbox.south, bbox.north, bbox.north])
    lon = np.array([bbox.west, bbox.east, bbox.east, bbox.west])
    return Polygon(frame.to_local(lat, lon))


def _empty_error(path: Path, bbox: BBox, data: OsmData) -> ConfigError:
    where = (
        f"; the file covers {data.file_bounds.as_text()}"
        if data.file_bounds is not None
        else "; the file has no nodes"
    )
    skipped = {k: v for k, v in data.skipped.items() if not k.endswith("outside_bbox")}
    why = (
        f" ({', '.join(f'{k} {v}' for k, v in sorted(skipped.items()))} skipped)" if skipped else ""
    )
    return ConfigError(
        f"bbox {bbox.as_text()} holds no usable buildings or roads{why}{where}",
        path=path,
        hint="check --bbox (SOUTH,WEST,NORTH,EAST in degrees)",
    )


def build_osm_scene(
    map_path: Path,
    bbox: BBox | None = None,
    options: OsmOptions | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> OsmScene:
    """Read ``map_path`` and build the scene of ``bbox`` (default: the whole file).

    Raises ConfigError for an empty bbox (nothing usable inside), SceneFormatError for a
    malformed map. Degenerate and self-intersecting footprints are skipped and counted in
    ``report.skipped``.
    """
    opts = options or OsmOptions()
    map_path = Path(map_path)
    data = read_osm(map_path, bbox)
    if bbox is None:
        if data.file_bounds is None:
            raise ConfigError(f"{map_path} holds no nodes", path=map_path)
        bbox = data.file_bounds
    bbox.check_local()
    lat0, lon0 = bbox.centre
    frame = EnuFrame(lat0, lon0, 0.0)
    origin = GeoOrigin(lat_deg=lat0, lon_deg=lon0, height_m=0.0)
    table = load_itu_table()
    rules = load_naming_rules(list(opts.rules), table=table)
    mats = OsmMaterials(
        rules, table, opts.frequency_hz, ground=opts.ground, ground_from_user=opts.ground_from_user
    )
    report = OsmReport(
        map_path=str(map_path), bbox=bbox, origin=origin, frequency_hz=opts.frequency_hz
    )
    report.skipped.update(data.skipped)
    report.in_file.update(data.in_file)
    area = _local_area(frame, bbox)

    objects: list[SceneObject] = []
    meshes: dict[str, Mesh] = {}
    footprints: list[Footprint] = []
    total = len(data.buildings) + len(data.roads)
    done = 0
    for b in data.buildings:
        done += 1
        fp = footprint(b, frame, min_area_m2=opts.min_area_m2)
        if isinstance(fp, str):
            report.skipped[f"building_{fp}"] += 1
            continue
        parts = list(fp.geometry.geoms)
        h = heights(b.tags, opts.heights)
        if not roof_fits(parts, h.roof_shape):
            h = heights(b.tags, opts.heights, flat=True)
        if h.roof_requested not in ("", "flat") and h.roof_shape != h.roof_requested:
            report.roof_fallbacks += 1
        walls, roof = building_meshes(parts, h, b.tags)
        wall_mat, roof_mat = mats.walls(b.tags), mats.roof(b.tags)
        objects.append(_obj(b.name, wall_mat))
        objects.append(_obj(f"{b.name}_roof", roof_mat))
        meshes[b.name] = walls
        meshes[f"{b.name}_roof"] = roof
        footprints.append(fp)
        report.buildings += 1
        report.footprint_area_m2 += fp.area_m2
        report.height_sources[h.source] += 1
        report.roof_shapes[h.roof_shape] += 1
        report.materials[f"wall:{wall_mat.spec.itu_type}"] += 1
        report.materials[f"roof:{roof_mat.spec.itu_type}"] += 1
        if progress is not None and done % 50 == 0:
            progress(done, total)

    road_geoms: dict[str, MultiPolygon] = {}
    for r in data.roads:
        done += 1
        reason = skip_reason(r.tags, opts.roads)
        if reason is not None:
            report.skipped[reason] += 1
            continue
        width = road_width(r.tags)
        xy = frame.to_local(r.coords[:, 1], r.coords[:, 0])
        as_area = is_area(r.tags, xy)
        surface = ribbon(xy, width.width_m, area, as_area=as_area)
        if surface is None:
            report.skipped["road_degenerate" if as_area else "road_outside_bbox"] += 1
            continue
        choice = mats.road(r.tags)
        mesh = ribbon_mesh(surface)
        if len(mesh[1]) == 0:
            report.skipped["road_degenerate"] += 1
            continue
        objects.append(_obj(r.name, choice))
        meshes[r.name] = mesh
        road_geoms[r.name] = surface
        report.roads += 1
        report.road_widths["area" if as_area else width.source] += 1
        report.materials[f"road:{choice.spec.itu_type}"] += 1
        if progress is not None and done % 50 == 0:
            progress(done, total)

    if not footprints and not road_geoms:
        raise _empty_error(map_path, bbox, data)

    xmin, ymin, xmax, ymax = area.bounds
    for fp in footprints:
        bx0, by0, bx1, by1 = fp.geometry.bounds
        xmin, ymin, xmax, ymax = min(xmin, bx0), min(ymin, by0), max(xmax, bx1), max(ymax, by1)
    m = opts.ground_margin_m
    extent = (xmin - m, ymin - m, xmax + m, ymax + m)
    report.extent_m = (
        round(extent[0], 3),
        round(extent[1], 3),
        round(extent[2], 3),
        round(extent[3], 3),
    )
    gv = np.array(
        [
            [extent[0], extent[1], 0],
            [extent[2], extent[1], 0],
            [extent[2], extent[3], 0],
            [extent[0], extent[3], 0],
        ],
        dtype=np.float32,
    )
    gf = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)
    ground = mats.ground()
    objects.insert(0, _obj(GROUND_NAME, ground))
    meshes[GROUND_NAME] = (gv, gf)
    report.materials[f"ground:{ground.spec.itu_type}"] += 1
    if progress is not None:
        progress(total, total)

    scene = Scene(
        generator="scenekit osm",
        source=f"OpenStreetMap {map_path.name} bbox {bbox.as_text()}",
        geo_origin=origin,
        objects=tuple(objects),
    )
    return OsmScene(scene, meshes, footprints, road_geoms, area, report)


def write_osm_scene(
    result: OsmScene,
    out: Path,
    *,
    overwrite: bool = False,
    png: bool = True,
    progress: Callable[[], None] | None = None,
) -> list[Path]:
    """Write the scene dir (atomically), then ``osm_report.json`` and ``footprints.png``.

    Returns the paths written besides the scene dir's own files.
    """
    from scenekit.atomic import write_bytes_atomic, write_text_atomic
    from scenekit.osm.plot import footprint_png_bytes
    from scenekit.scene.scenedir import write_scene_dir

    picture = footprint_png_bytes(result) if png else None  # before anything is written
    write_scene_dir(result.scene, dict(result.meshes), out, overwrite=overwrite, progress=progress)
    out = Path(out)
    extra = [out / REPORT_JSON]
    write_text_atomic(out / REPORT_JSON, json.dumps(result.report.as_dict(), indent=2) + "\n")
    if picture is not None:
        write_bytes_atomic(out / FOOTPRINT_PNG, picture)
        extra.append(out / FOOTPRINT_PNG)
    return extra
