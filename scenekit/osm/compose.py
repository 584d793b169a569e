"""Place an indoor scene dir inside an outdoor one (``scenekit compose``).

The outdoor scene must carry ``geo_origin`` (``scenekit osm`` writes it). The indoor scene
is rotated so that its +y axis points to ``heading_deg`` (compass bearing, clockwise from
north; 0 = indoor +y is north and +x is east), lifted by ``height_m`` and moved to the
east/north of (``lat_deg``, ``lon_deg``) in the outdoor frame. With
``replace_building=True`` the OSM building whose footprint contains that point
(``building_<id>`` and ``building_<id>_roof``) is removed. Indoor objects keep their names
unless an outdoor object has the same name; those get ``prefix`` (then ``_2``, ``_3``...).
One ``scene.json`` results, with the outdoor ``geo_origin``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from scenekit.errors import ConfigError
from scenekit.osm.geo import EnuFrame
from scenekit.scene.mesh_io import Faces, Vertices, read_mesh
from scenekit.scene.model import Scene, SceneObject
from scenekit.scene.scenedir import MESH_DIR, MeshSource, read_scene_dir, write_scene_dir

_ROOF = re.compile(r"^(building_r?\d+)_roof$")


@dataclass(frozen=True)
class Placement:
    """Where the indoor scene goes: (lat, lon) [deg], heading [deg], height [m]."""

    lat_deg: float
    lon_deg: float
    heading_deg: float = 0.0
    height_m: float = 0.0


def parse_placement(text: str) -> Placement:
    """``"LAT,LON,HEADING[,HEIGHT]"`` -> Placement (ConfigError when malformed)."""
    parts = text.split(",")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) not in (3, 4) or not all(math.isfinite(v) for v in values):
        raise ConfigError(
            f"--at {text!r} is not LAT,LON,HEADING[,HEIGHT]",
            hint="degrees, degrees, degrees clockwise from north, metres; e.g. 60.17,24.94,30",
        )
    lat, lon = values[0], values[1]
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise ConfigError(f"--at {text!r}: latitude/longitude out of range")
    return Placement(lat, lon, values[2], values[3] if len(values) == 4 else 0.0)


@dataclass
class ComposeReport:
    """What composing did: where the indoor origin landed [m], removals and renames."""

    offset_m: tuple[float, float, float]
    heading_deg: float
    removed: list[str] = field(default_factory=list)
    renamed: dict[str, str] = field(default_factory=dict)
    indoor_objects: int = 0
    outdoor_objects: int = 0


def _point_in_triangles(vertices: Vertices, faces: Faces, x: float, y: float) -> bool:
    v = vertices[:, :2].astype(np.float64)
    a, b, c = v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]
    p = np.array([x, y])

    def side(p1: NDArray[np.float64], p2: NDArray[np.float64]) -> NDArray[np.float64]:
        d: NDArray[np.float64] = (p2[:, 0] - p1[:, 0]) * (p[1] - p1[:, 1]) - (
            p2[:, 1] - p1[:, 1]
        ) * (p[0] - p1[:, 0])
        return d

    s1, s2, s3 = side(a, b), side(b, c), side(c, a)
    inside = ((s1 >= 0) & (s2 >= 0) & (s3 >= 0)) | ((s1 <= 0) & (s2 <= 0) & (s3 <= 0))
    return bool(inside.any())


def buildings_at(scene: Scene, folder: Path, x: float, y: float) -> list[str]:
    """Names of the OSM buildings (walls object) whose roof covers (x, y) [m]."""
    found: list[str] = []
    for obj in scene.objects:
        m = _ROOF.match(obj.name)
        if m is None:
            continue
        v, f = read_mesh(folder / obj.mesh)
        lo, hi = v[:, :2].min(axis=0), v[:, :2].max(axis=0)
        if not (lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1]):
            continue
        if _point_in_triangles(v, f, x, y):
            found.append(m.group(1))
    return found


def _transformer(
    path: Path, cos_h: float, sin_h: float, offset: tuple[float, float, float]
) -> Callable[[], tuple[Vertices, Faces]]:
    def load() -> tuple[Vertices, Faces]:
        v, f = read_mesh(path)
        v64 = v.astype(np.float64)
        out = np.empty_like(v64)
        out[:, 0] = v64[:, 0] * cos_h + v64[:, 1] * sin_h + offset[0]
        out[:, 1] = -v64[:, 0] * sin_h + v64[:, 1] * cos_h + offset[1]
        out[:, 2] = v64[:, 2] + offset[2]
        return out.astype(np.float32), f

    return load


def compose_scenes(
    outdoor_dir: Path,
    indoor_dir: Path,
    at: Placement,
    out: Path,
    *,
    replace_building: bool = False,
    prefix: str = "indoor_",
    overwrite: bool = False,
    progress: Callable[[], None] | None = None,
) -> ComposeReport:
    """Write ``out``: the outdoor scene with the indoor one placed ``at`` (see module doc)."""
    outdoor_dir, indoor_dir = Path(outdoor_dir), Path(indoor_dir)
    outdoor = read_scene_dir(outdoor_dir)
    indoor = read_scene_dir(indoor_dir)
    if outdoor.geo_origin is None:
        raise ConfigError(
            f"outdoor scene {outdoor_dir} has no geo_origin, so --at cannot be placed",
            path=outdoor_dir / "scene.json",
            hint="build it with `scenekit osm`",
        )
    o = outdoor.geo_origin
    frame = EnuFrame(o.lat_deg, o.lon_deg, o.height_m)
    east, north = (
        float(c) for c in frame.to_local(np.array([at.lat_deg]), np.array([at.lon_deg]))[0]
    )
    offset = (east, north, at.height_m)
    report = ComposeReport(offset_m=offset, heading_deg=at.heading_deg)

    removed: set[str] = set()
    if replace_building:
        hits = buildings_at(outdoor, outdoor_dir, east, north)
        if not hits:
            raise ConfigError(
                f"no OSM building footprint of {outdoor_dir} contains {at.lat_deg},{at.lon_deg} "
                f"(east {east:.1f} m, north {north:.1f} m)",
                hint="check --at, or leave out --replace-building",
            )
        for name in hits:
            removed.update({name, f"{name}_roof"})
    kept = [obj for obj in outdoor.objects if obj.name not in removed]
    report.removed = sorted(removed & {obj.name for obj in outdoor.objects})

    taken = {obj.name for obj in kept}
    meshes: dict[str, MeshSource] = {obj.name: outdoor_dir / obj.mesh for obj in kept}
    h = math.radians(at.heading_deg)
    cos_h, sin_h = math.cos(h), math.sin(h)
    objects: list[SceneObject] = list(kept)
    for obj in indoor.objects:
        name = obj.name
        if name in taken:
            base = f"{prefix}{name}"
            name, i = base, 2
            while name in taken:
                name, i = f"{base}_{i}", i + 1
            report.renamed[obj.name] = name
        taken.add(name)
        objects.append(obj.model_copy(update={"name": name, "mesh": f"{MESH_DIR}/{name}.ply"}))
        meshes[name] = _transformer(indoor_dir / obj.mesh, cos_h, sin_h, offset)
    report.indoor_objects = len(indoor.objects)
    report.outdoor_objects = len(kept)
    scene = Scene(
        generator="scenekit compose",
        source=(
            f"{outdoor.source or outdoor_dir.name} + {indoor.source or indoor_dir.name} at "
            f"{at.lat_deg},{at.lon_deg} heading {at.heading_deg:g} deg height {at.height_m:g} m"
        ),
        geo_origin=outdoor.geo_origin,
        objects=tuple(objects),
    )
    write_scene_dir(scene, meshes, out, overwrite=overwrite, progress=progress)
    return report
