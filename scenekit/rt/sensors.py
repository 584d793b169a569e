"""Sensor capture of ``simulate``: cameras (Sionna RT's Mitsuba renderer), LiDAR and voxels.

At every receiver sample (of the selected receiver sets) the dynamic obstacles are moved to
the sample's time, then each camera is rendered headless on the CPU and the LiDAR is cast
against the scene meshes and the obstacle boxes; its points are also encoded as SMART's
voxel grid. Outputs in RUN_DIR::

    sensors.h5                        lidar points (ragged, by offsets), voxel grids, camera
                                      intrinsics/extrinsics, obstacle states per sample
    images/cameras/<cam>/rx<i>.png    one PNG per camera and receiver sample
    scenario.json                     obstacles, transmitters, first/last receiver, samples

and extra manifest columns (see :data:`SENSOR_COLUMNS` and ``camera_<name>*``).
"""

from __future__ import annotations

import io
import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit.atomic import write_bytes_atomic
from scenekit.dataset.h5 import Field, atomic_h5, set_attrs, write_fields
from scenekit.errors import ConfigError
from scenekit.rt.backend import import_mitsuba, import_sionna_rt
from scenekit.rt.config import SimulationConfig, Vec3
from scenekit.rt.obstacles import Obstacles, ObstacleState, write_scenario_json
from scenekit.rt.sim_compute import Receivers
from scenekit.rt.sim_scene import scene_meshes
from scenekit.scene.model import Scene
from scenekit.sensors.config import (
    CameraConfig,
    LidarConfig,
    SensorsConfig,
    VoxelConfig,
    obstacles_of,
    sensors_of,
)
from scenekit.sensors.lidar import Box, LidarScan, LidarTargets, scan, voxel_grid
from scenekit.sensors.pose import extrinsics, headings, mount_position, sionna_angles

__all__ = [
    "CAMERA_DIR",
    "SENSORS_H5",
    "SENSOR_COLUMNS",
    "CameraShot",
    "SensorCapture",
    "camera_columns",
    "capture",
    "render_camera",
]

SENSORS_H5 = "sensors.h5"
CAMERA_DIR = "images/cameras"
SENSOR_COLUMNS: tuple[str, ...] = ("sensor_row", "heading_rad", "lidar_points")
"""``sensor_row``: row in ``sensors.h5`` (-1: no sensors for this receiver); ``heading_rad``;
``lidar_points``: returns of the sample's scan (0 without LiDAR)."""

Progress = Callable[[str, int, int], None]


def camera_columns(name: str) -> tuple[str, str, str]:
    """Manifest columns of camera ``name``: PNG path, intrinsics K (9), extrinsics E (16)."""
    return f"camera_{name}", f"camera_{name}_K", f"camera_{name}_E"


@dataclass(frozen=True)
class CameraShot:
    """A rendered camera image: uint8 RGB [h, w, 3], K [3, 3] px, E [4, 4] (world -> camera)."""

    image: npt.NDArray[np.uint8]
    intrinsics: npt.NDArray[np.float64]
    extrinsics: npt.NDArray[np.float64]
    position: npt.NDArray[np.float64]
    angles_rad: npt.NDArray[np.float64]


def render_camera(
    scene: Any, cam: CameraConfig, rx: Sequence[float] | npt.NDArray[np.float64], heading: float
) -> CameraShot:
    """Render ``cam`` mounted on a receiver at ``rx`` [m] facing ``heading`` [rad].

    Devices are hidden; the image is sRGB uint8 without alpha.
    """
    rt = import_sionna_rt()
    mi = import_mitsuba()
    pos = mount_position(np.asarray(rx, dtype=np.float64), heading, cam.offset_m)
    ang = sionna_angles(heading, cam.yaw_deg, cam.pitch_deg, cam.roll_deg)
    camera = rt.Camera(position=[float(x) for x in pos], orientation=[float(x) for x in ang])
    bmp = scene.render(
        camera=camera,
        resolution=(int(cam.resolution[0]), int(cam.resolution[1])),
        num_samples=int(cam.samples_per_pixel),
        fov=float(cam.horizontal_fov_deg),
        return_bitmap=True,
        show_devices=False,
    )
    rgb = bmp.convert(
        pixel_format=mi.Bitmap.PixelFormat.RGB,
        component_format=mi.Struct.Type.UInt8,
        srgb_gamma=True,
    )
    img = np.array(rgb, dtype=np.uint8).reshape(cam.resolution[1], cam.resolution[0], 3)
    return CameraShot(img, cam.intrinsics(), extrinsics(pos, ang), pos, ang)


def _png_bytes(img: npt.NDArray[np.uint8]) -> bytes:
    from PIL import Image  # matplotlib's dependency

    buf = io.BytesIO()
    Image.fromarray(img, mode="RGB").save(buf, format="PNG", optimize=False)
    return buf.getvalue()


def _cat(parts: Sequence[npt.NDArray[Any]], dtype: Any, tail: tuple[int, ...] = ()) -> Any:
    """Concatenate per-sample arrays (an empty [0, *tail] array when there are none)."""
    return np.concatenate(parts).astype(dtype) if parts else np.zeros((0, *tail), dtype=dtype)


def _flat(a: npt.NDArray[np.float64]) -> str:
    return ";".join(repr(round(float(x), 9)) for x in a.ravel())


@dataclass
class SensorCapture:
    """What :func:`capture` produced: manifest columns per receiver, files, cost [s].

    ``timings`` maps a modality (``lidar``, ``voxels``, ``camera_<name>``) to its wall time
    per sample [s]; ``lidar_setup`` is the one-off Open3D scene build.
    """

    columns: tuple[str, ...]
    per_rx: dict[int, dict[str, Any]]
    files: list[Path] = field(default_factory=list)
    images: list[Path] = field(default_factory=list)
    timings: dict[str, list[float]] = field(default_factory=dict)
    n_samples: int = 0

    @property
    def seconds(self) -> dict[str, float]:
        """Total wall time per modality [s]."""
        return {k: float(sum(v)) for k, v in self.timings.items()}

    def extend_rows(self, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
        """Manifest rows with the sensor columns added (``sensor_row`` -1 where none)."""
        empty: dict[str, Any] = {c: "" for c in self.columns}
        empty.update({"sensor_row": -1, "heading_rad": float("nan"), "lidar_points": 0})
        return [{**r, **self.per_rx.get(int(r["rx_index"]), empty)} for r in rows]


def _selected(sensors: SensorsConfig, rx: Receivers) -> npt.NDArray[np.int64]:
    if sensors.receiver_sets is None:
        return np.arange(len(rx), dtype=np.int64)
    unknown = sorted(set(sensors.receiver_sets) - set(rx.sets))
    if unknown:
        raise ConfigError(
            f"sensors.receiver_sets: no receiver set {unknown[0]!r}; have {sorted(set(rx.sets))}"
        )
    keep = set(sensors.receiver_sets)
    return np.array([i for i, s in enumerate(rx.sets) if s in keep], dtype=np.int64)


def _transparent_objects(model: Scene, materials: Sequence[str]) -> list[str]:
    want = {m.lower() for m in materials}
    out = []
    for o in model.objects:
        spec = o.material
        names = {(o.material_name or "").lower()}
        if spec is not None and spec.itu_type:
            names.add(spec.itu_type.lower())
        if names & want:
            out.append(o.name)
    return out


@dataclass(frozen=True)
class _Rig:
    """What every sample of a capture shares: the run dir, the scene, the receivers and their
    headings [rad], the enabled sensors, the LiDAR targets and the transmitters [m]."""

    out: Path
    scene: Any
    rx: Receivers
    head: npt.NDArray[np.float64]
    cameras: list[CameraConfig]
    lidar: LidarConfig | None
    vox: VoxelConfig | None
    targets: LidarTargets | None
    tx_pos: list[Vec3]
    obstacles: Obstacles | None


@dataclass
class _Samples:
    """Per-sample outputs gathered over a capture, in sensor-row order, and wall times [s]."""

    pts: list[npt.NDArray[np.float32]] = field(default_factory=list)
    rng_m: list[npt.NDArray[np.float32]] = field(default_factory=list)
    rings: list[npt.NDArray[np.int16]] = field(default_factory=list)
    cols: list[npt.NDArray[np.int16]] = field(default_factory=list)
    tgts: list[npt.NDArray[np.int32]] = field(default_factory=list)
    origins: list[npt.NDArray[np.float64]] = field(default_factory=list)
    grids: list[npt.NDArray[np.int8]] = field(default_factory=list)
    ext: dict[str, list[npt.NDArray[np.float64]]] = field(default_factory=dict)
    pngs: dict[str, list[str]] = field(default_factory=dict)
    ob_center: list[npt.NDArray[np.float64]] = field(default_factory=list)
    ob_vel: list[npt.NDArray[np.float64]] = field(default_factory=list)
    images: list[Path] = field(default_factory=list)
    timings: dict[str, list[float]] = field(default_factory=dict)

    def add_scan(self, sc: LidarScan) -> None:
        """Keep one sample's LiDAR returns."""
        self.pts.append(sc.points)
        self.rng_m.append(sc.range_m)
        self.rings.append(sc.ring)
        self.cols.append(sc.column)
        self.tgts.append(sc.target)
        self.origins.append(sc.origin)


def _enabled_lidar(sensors: SensorsConfig) -> tuple[LidarConfig | None, VoxelConfig | None]:
    """The LiDAR and the voxel grid when enabled (voxels only with a LiDAR)."""
    lidar = sensors.lidar if sensors.lidar is not None and sensors.lidar.enabled else None
    vox = sensors.voxels if lidar is not None and sensors.voxels is not None else None
    if vox is not None and not vox.enabled:
        vox = None
    return lidar, vox


def _lidar_targets(
    scene: Any,
    model: Scene,
    lidar: LidarConfig,
    obstacle_names: list[str],
    timings: dict[str, list[float]],
) -> LidarTargets:
    """The scene meshes (obstacles left out) as LiDAR targets; times the build [s]."""
    t0 = time.perf_counter()
    meshes = {k: v for k, v in scene_meshes(scene).items() if k not in set(obstacle_names)}
    targets = LidarTargets(meshes, _transparent_objects(model, lidar.transparent_materials))
    timings["lidar_setup"] = [time.perf_counter() - t0]
    return targets


def _sensor_columns(sensors: SensorsConfig) -> list[str]:
    """Manifest columns: :data:`SENSOR_COLUMNS`, then three per camera."""
    columns = list(SENSOR_COLUMNS)
    for c in sensors.cameras:
        columns += camera_columns(c.name)
    return columns


def _scan_lidar(
    rig: _Rig,
    lidar: LidarConfig,
    targets: LidarTargets,
    i: int,
    states: list[ObstacleState],
    got: _Samples,
) -> int:
    """Cast the LiDAR (and voxelise its points) at receiver ``i``; returns the point count."""
    t0 = time.perf_counter()
    transparent = {m.lower() for m in lidar.transparent_materials}
    boxes = [
        Box.from_center(s.name, s.center, s.size, s.material.lower() in transparent) for s in states
    ]
    sc = scan(targets, lidar, rig.rx.positions[i], float(rig.head[i]), boxes, sample_index=i)
    got.timings.setdefault("lidar", []).append(time.perf_counter() - t0)
    got.add_scan(sc)
    if rig.vox is not None:
        t0 = time.perf_counter()
        grid = voxel_grid(sc.points, rig.rx.positions[i], rig.tx_pos, rig.vox, float(rig.head[i]))
        got.grids.append(grid)
        got.timings.setdefault("voxels", []).append(time.perf_counter() - t0)
    return len(sc.points)


def _shoot_camera(rig: _Rig, c: CameraConfig, i: int, got: _Samples) -> dict[str, str]:
    """Render camera ``c`` at receiver ``i`` and write its PNG; returns its manifest columns."""
    t0 = time.perf_counter()
    shot = render_camera(rig.scene, c, rig.rx.positions[i], float(rig.head[i]))
    rel = f"{CAMERA_DIR}/{c.name}/rx{i:06d}.png"
    write_bytes_atomic(rig.out / rel, _png_bytes(shot.image))
    got.timings.setdefault(f"camera_{c.name}", []).append(time.perf_counter() - t0)
    got.images.append(rig.out / rel)
    got.ext[c.name].append(shot.extrinsics)
    got.pngs[c.name].append(rel)
    k_col, e_col = camera_columns(c.name)[1:]
    return {f"camera_{c.name}": rel, k_col: _flat(shot.intrinsics), e_col: _flat(shot.extrinsics)}


def _capture_sample(rig: _Rig, row: int, i: int, got: _Samples) -> dict[str, Any]:
    """Place the obstacles at receiver ``i``'s time, then scan and render; its manifest columns."""
    states: list[ObstacleState] = (
        rig.obstacles.place(float(rig.rx.times[i])) if rig.obstacles is not None else []
    )
    got.ob_center.append(np.array([s.center for s in states]).reshape(-1, 3))
    got.ob_vel.append(np.array([s.velocity for s in states]).reshape(-1, 3))
    extra: dict[str, Any] = {
        "sensor_row": row,
        "heading_rad": float(rig.head[i]),
        "lidar_points": 0,
    }
    if rig.lidar is not None and rig.targets is not None:
        extra["lidar_points"] = _scan_lidar(rig, rig.lidar, rig.targets, i, states, got)
    for c in rig.cameras:
        extra.update(_shoot_camera(rig, c, i, got))
    return extra


def _sample_fields(
    sel: npt.NDArray[np.int64],
    head: npt.NDArray[np.float64],
    obstacle_names: list[str],
    got: _Samples,
) -> list[Field]:
    """Receiver index and heading per sensor row, obstacle names and states per sample."""
    return [
        Field("rx/index", sel, "1", "global receiver index of each sensor row", ("sample",)),
        Field("rx/heading", head[sel], "rad", "receiver heading (about z from +x)", ("sample",)),
        Field(
            "obstacles/names",
            np.array(obstacle_names or [""])[: len(obstacle_names)],
            "1",
            "obstacle names",
            ("obstacle",),
        ),
        Field(
            "obstacles/center",
            np.stack(got.ob_center) if got.ob_center else np.zeros((0, 0, 3)),
            "m",
            "obstacle box centre at the sample time",
            ("sample", "obstacle", "xyz"),
        ),
        Field(
            "obstacles/velocity",
            np.stack(got.ob_vel) if got.ob_vel else np.zeros((0, 0, 3)),
            "m/s",
            "obstacle velocity at the sample time",
            ("sample", "obstacle", "xyz"),
        ),
    ]


def _lidar_fields(got: _Samples, targets: LidarTargets, obstacle_names: list[str]) -> list[Field]:
    """The LiDAR returns of every sample (ragged, by offsets), target names and origins."""
    counts = np.array([len(p) for p in got.pts], dtype=np.int64)
    return [
        Field(
            "lidar/offsets",
            np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
            "1",
            "points of sample s are rows offsets[s]:offsets[s+1]",
            ("sample_edge",),
        ),
        Field(
            "lidar/points",
            _cat(got.pts, np.float32, (3,)).reshape(-1, 3),
            "m",
            "LiDAR return in the scene frame",
            ("point", "xyz"),
        ),
        Field("lidar/range", _cat(got.rng_m, np.float32), "m", "measured range", ("point",)),
        Field("lidar/ring", _cat(got.rings, np.int16), "1", "beam index (0 lowest)", ("point",)),
        Field(
            "lidar/column", _cat(got.cols, np.int16), "1", "azimuth step from heading", ("point",)
        ),
        Field(
            "lidar/target",
            _cat(got.tgts, np.int32),
            "1",
            "index into lidar/target_names of the surface hit",
            ("point",),
        ),
        Field(
            "lidar/target_names",
            np.array(targets.names + obstacle_names),
            "1",
            "scene meshes, then obstacles",
            ("target",),
        ),
        Field(
            "lidar/origin",
            np.stack(got.origins) if got.origins else np.zeros((0, 3)),
            "m",
            "LiDAR position",
            ("sample", "xyz"),
        ),
    ]


def _voxel_field(grids: list[npt.NDArray[np.int8]], vox: VoxelConfig) -> Field:
    """SMART voxel grids, one per sample."""
    return Field(
        "voxels/grid",
        np.stack(grids).astype(np.int8) if grids else np.zeros((0, *vox.cells), np.int8),
        "1",
        "SMART voxels: 1 occupied, 0 empty, -1 tx cell, -2 rx cell",
        ("sample", "x", "y", "z"),
    )


def _camera_fields(c: CameraConfig, got: _Samples) -> list[Field]:
    """Camera ``c``'s intrinsics [px], extrinsics per sample and PNG paths."""
    return [
        Field(
            f"cameras/{c.name}/intrinsics",
            c.intrinsics(),
            "px",
            "pinhole matrix K (OpenCV: u right, v down)",
            ("row", "col"),
        ),
        Field(
            f"cameras/{c.name}/extrinsics",
            np.stack(got.ext[c.name]) if got.ext[c.name] else np.zeros((0, 4, 4)),
            "m",
            "world -> camera 4x4 (OpenCV: x right, y down, z forward)",
            ("sample", "row", "col"),
        ),
        Field(
            f"cameras/{c.name}/png",
            np.array(got.pngs[c.name] or [""])[: len(got.pngs[c.name])],
            "1",
            "PNG path relative to the run dir",
            ("sample",),
        ),
    ]


def _write_sensors_h5(
    out: Path, sensors: SensorsConfig, fields: list[Field], compression_level: int
) -> Path:
    """Write ``sensors.h5`` (fields, the sensors config, each camera's settings); its path."""
    dest = out / SENSORS_H5
    with atomic_h5(dest) as h5:
        set_attrs(
            h5,
            {
                "sensors_json": json.dumps(sensors.model_dump(mode="json"), sort_keys=True),
                "renderer": "sionna.rt Scene.render (Mitsuba path tracer)",
            },
        )
        write_fields(h5, fields, compression_level)
        for c in sensors.cameras:
            set_attrs(
                h5[f"cameras/{c.name}"],
                {
                    "resolution": np.array(c.resolution),
                    "samples_per_pixel": int(c.samples_per_pixel),
                    "horizontal_fov_deg": float(c.horizontal_fov_deg),
                    "offset_m": np.array(c.offset_m),
                    "yaw_deg": c.yaw_deg,
                    "pitch_deg": c.pitch_deg,
                    "roll_deg": c.roll_deg,
                },
            )
    return dest


def capture(
    out: Path,
    scene: Any,
    cfg: SimulationConfig,
    model: Scene,
    rx: Receivers,
    obstacles: Obstacles | None,
    *,
    progress: Progress | None = None,
) -> SensorCapture:
    """Capture every sensor at every selected receiver sample and write the outputs to ``out``.

    Also writes ``scenario.json`` (even without sensors, when the run has obstacles).
    """
    out = Path(out)
    sensors = sensors_of(cfg)
    files = [
        write_scenario_json(out, cfg, obstacles_of(cfg), rx.positions, rx.times),
    ]
    if sensors is None or not sensors.any_enabled:
        return SensorCapture(columns=(), per_rx={}, files=files)
    sel = _selected(sensors, rx)
    head = headings(rx.positions, rx.velocities, rx.sets, sensors.heading_deg)
    lidar, vox = _enabled_lidar(sensors)
    obstacle_names = obstacles.names if obstacles is not None else []
    got = _Samples(
        ext={c.name: [] for c in sensors.cameras}, pngs={c.name: [] for c in sensors.cameras}
    )
    targets = None
    if lidar is not None:
        targets = _lidar_targets(scene, model, lidar, obstacle_names, got.timings)
    tx_pos = [t.position_m for t in cfg.transmitters]
    rig = _Rig(out, scene, rx, head, sensors.cameras, lidar, vox, targets, tx_pos, obstacles)
    columns = _sensor_columns(sensors)
    per_rx: dict[int, dict[str, Any]] = {}
    for row, i in enumerate(sel):
        per_rx[int(i)] = _capture_sample(rig, row, int(i), got)
        if progress is not None:
            progress("sensors", row + 1, len(sel))
    fields = _sample_fields(sel, head, obstacle_names, got)
    if lidar is not None and targets is not None:
        fields += _lidar_fields(got, targets, obstacle_names)
        if vox is not None:
            fields.append(_voxel_field(got.grids, vox))
    for c in sensors.cameras:
        fields += _camera_fields(c, got)
    files.append(_write_sensors_h5(out, sensors, fields, cfg.output.compression_level))
    return SensorCapture(
        columns=tuple(columns),
        per_rx=per_rx,
        files=files,
        images=got.images,
        timings=got.timings,
        n_samples=len(sel),
    )
