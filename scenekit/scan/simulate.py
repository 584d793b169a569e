"""The synthetic scanner: a walking robot with a spinning LiDAR, legged odometry and an IMU.

It ray-casts a ground-truth :class:`~scenekit.scan.building.Building` (``family``
``office``: :func:`~scenekit.scan.building.make_building`; ``varied``:
:func:`~scenekit.scan.varied.make_varied_building`) with the one LiDAR model of
:mod:`scenekit.sensors.lidar` along a tour that keeps clear of walls and furniture, and
writes a scan bundle with ``ground_truth/`` (poses, solid mesh, the named GT scene dir,
``building.json`` with walls, openings and, for the varied family, rooms). Every random
draw of the scan comes from one ``numpy`` generator seeded by ``SimConfig.seed``.

Scans are instantaneous unless ``sweep_s`` > 0. Noise model: Gaussian range noise, random
dropouts, no return beyond ``max_range_m``, closer than ``min_range_m`` or at grazing
incidence, glass transmitting a ray with ``glass_transmission`` probability, intensity from
a per-material reflectivity times the incidence cosine. Rays without a return are missing
points; with ``ring_index`` each point keeps its ring and azimuth index.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation

from scenekit.errors import ConfigError
from scenekit.scan.building import Building, make_building
from scenekit.scan.bundle import Extrinsics, ImuData, PoseSeries, Scan, write_bundle
from scenekit.scan.geometry import F64, log_so3, polygon_distance
from scenekit.scene.model import Provenance, Scene

__all__ = [
    "GRAVITY",
    "SimConfig",
    "Trajectory",
    "effective_config",
    "ground_truth_scene",
    "lidar_extrinsics",
    "make_family_building",
    "make_trajectory",
    "simulate_bundle",
]

GRAVITY = np.array([0.0, 0.0, -9.81])  # [m/s^2], world frame, Z up
REFLECTIVITY = {
    "concrete": 0.45,
    "plaster": 0.7,
    "glass": 0.08,
    "wood": 0.5,
    "furniture": 0.35,
    "ground": 0.25,
}


class SimConfig(BaseModel):
    """Everything the synthetic scanner draws on (units in brackets)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    seed: int = 0
    rooms: int = Field(3, ge=1, le=8, description="rooms along the corridor")
    furniture: bool = True
    partition_m: float = Field(
        0.12, ge=0.05, le=0.5, description="thickness of the walls between rooms [m]"
    )
    speed_m_s: float = Field(0.6, gt=0, description="walking speed [m/s]")
    yaw_rate_deg_s: float = Field(60.0, gt=0, description="turn-in-place rate [deg/s]")
    scan_rate_hz: float = Field(1.0, gt=0, le=20, description="scans per second [Hz]")
    max_scans: int | None = Field(None, ge=2, description="stop after this many scans")
    imu_rate_hz: float = Field(100.0, gt=0, le=1000)
    odom_rate_hz: float = Field(20.0, gt=0, le=200)
    beams: int = Field(16, ge=2, le=128, description="LiDAR rings")
    azimuth_steps: int = Field(360, ge=16, le=4096, description="points per ring per turn")
    fov_up_deg: float = 45.0
    fov_down_deg: float = -45.0
    max_range_m: float = Field(30.0, gt=0)
    sweep_s: float = Field(
        0.0, ge=0, le=0.5, description="time of one revolution [s]; 0: instantaneous scans"
    )
    range_noise_m: float = Field(0.01, ge=0, description="1-sigma range noise [m]")
    dropout: float = Field(0.02, ge=0, le=1, description="random dropout probability")
    glass_transmission: float = Field(0.7, ge=0, le=1)
    base_height_m: float = Field(0.45, gt=0)
    lidar_mount: tuple[float, float, float] = (0.1, 0.0, 0.45)  # lidar in base frame [m]
    gait_tilt_deg: float = Field(1.5, ge=0, description="roll/pitch sway amplitude [deg]")
    gait_hz: float = Field(1.8, gt=0)
    odom_scale_error: float = Field(0.02, description="odometry distance scale error [-]")
    odom_yaw_drift_deg_per_m: float = Field(1.0, description="odometry heading drift [deg/m]")
    gyro_noise: float = Field(0.002, ge=0, description="per-sample gyro noise [rad/s]")
    gyro_bias: float = Field(0.004, ge=0, description="gyro bias 1-sigma [rad/s]")
    accel_noise: float = Field(0.03, ge=0, description="per-sample accel noise [m/s^2]")
    accel_bias: float = Field(0.05, ge=0, description="accel bias 1-sigma [m/s^2]")
    clearance_m: float = Field(0.3, gt=0, description="minimum distance to obstacles [m]")
    dtype: str = Field("float32", pattern="^(float32|float16)$")
    family: Literal["office", "varied"] = Field(
        "office", description="building family: office (rooms along a corridor) or varied"
    )
    mount: Literal["config", "level", "tilted"] = Field(
        "config",
        description="config: lidar_mount + lidar_tilt_deg; level / tilted: the sensor at a "
        "seeded 0.4-0.8 m, level or pitched up by tilted_deg",
    )
    lidar_tilt_deg: float = Field(0.0, ge=-60, le=60, description="sensor pitch up [deg]")
    tilted_deg: float = Field(20.0, ge=0, le=60, description="pitch up of mount tilted [deg]")
    min_range_m: float = Field(0.0, ge=0, description="no return closer than this [m]")
    ring_index: bool | None = Field(
        None, description="store ring + azimuth_index per point; None: for the varied family"
    )


ADDED_FIELDS = {
    "family": "office",
    "mount": "config",
    "lidar_tilt_deg": 0.0,
    "tilted_deg": 20.0,
    "min_range_m": 0.0,
    "ring_index": None,
}
"""Fields added with the varied family; left at these values they are not written to
``simulate.json``, so office-family bundles keep their bytes."""

VARIED_PRESET: dict[str, Any] = {
    "beams": 16,
    "fov_up_deg": 15.0,
    "fov_down_deg": -15.0,
    "azimuth_steps": 720,
    "min_range_m": 0.3,
    "base_height_m": 0.35,
}
"""A VLP-16-like sensor for the varied family (fields the config does not set)."""


def effective_config(cfg: SimConfig) -> SimConfig:
    """``cfg`` with the family's presets and the mount resolved (what is simulated)."""
    update: dict[str, Any] = {}
    if cfg.family == "varied":
        update.update({k: v for k, v in VARIED_PRESET.items() if k not in cfg.model_fields_set})
    if cfg.mount != "config":
        base = update.get("base_height_m", cfg.base_height_m)
        height = 0.4 + 0.4 * float(np.random.default_rng([cfg.seed, 7]).random())
        update["lidar_mount"] = (0.1, 0.0, round(height - base, 3))
        update["lidar_tilt_deg"] = cfg.tilted_deg if cfg.mount == "tilted" else 0.0
    return cfg.model_copy(update=update) if update else cfg


def lidar_extrinsics(cfg: SimConfig) -> Extrinsics:
    """Sensor -> base: ``lidar_mount`` [m], pitched up by ``lidar_tilt_deg`` [deg]."""
    if cfg.lidar_tilt_deg == 0.0:
        return Extrinsics(translation=cfg.lidar_mount)
    q = Rotation.from_euler("y", -cfg.lidar_tilt_deg, degrees=True).as_quat()
    return Extrinsics(
        translation=cfg.lidar_mount,
        rotation_xyzw=(float(q[0]), float(q[1]), float(q[2]), float(q[3])),
    )


def make_family_building(cfg: SimConfig) -> Building:
    """The ground-truth building of ``cfg.family`` (varied: seeded by ``cfg.seed``)."""
    if cfg.family == "varied":
        from scenekit.scan.varied import make_varied_building

        return make_varied_building(cfg.seed)
    return make_building(cfg.rooms, furniture=cfg.furniture, partition_m=cfg.partition_m)


@dataclass
class Trajectory:
    """Base poses at the IMU rate: ``t`` [s], ``p`` [m] (N,3), ``r`` (N,3,3) base -> world."""

    t: F64
    p: F64
    r: F64

    def at(self, t: F64) -> F64:
        """(K,4,4) base -> world poses at times ``t`` [s] (linear / slerp between samples)."""
        from scipy.spatial.transform import Slerp

        t = np.clip(t, self.t[0], self.t[-1])
        out = np.tile(np.eye(4), (len(t), 1, 1))
        out[:, :3, :3] = Slerp(self.t, Rotation.from_matrix(self.r))(t).as_matrix()
        out[:, :3, 3] = np.stack([np.interp(t, self.t, self.p[:, j]) for j in range(3)], axis=1)
        return out

    def poses(self, idx: np.ndarray) -> PoseSeries:
        """The poses at sample indices ``idx``."""
        return PoseSeries(
            t=self.t[idx], xyz=self.p[idx], quat_xyzw=Rotation.from_matrix(self.r[idx]).as_quat()
        )


def _keyframes(b: Building, cfg: SimConfig) -> tuple[list[float], list[tuple[float, float, float]]]:
    """(time, x, y, yaw) keyframes: turn in place, then walk, segment after segment."""
    way = b.waypoints
    t = 2.0  # stand still first (gravity levelling)
    x, y = way[0]
    yaw = float(np.arctan2(way[1][1] - y, way[1][0] - x))
    times = [0.0, t]
    keys = [(x, y, yaw), (x, y, yaw)]
    rate = np.radians(cfg.yaw_rate_deg_s)
    for nx, ny in way[1:]:
        dist = float(np.hypot(nx - x, ny - y))
        if dist < 1e-9:
            continue
        heading = float(np.arctan2(ny - y, nx - x))
        dyaw = float((heading - yaw + np.pi) % (2 * np.pi) - np.pi)
        if abs(dyaw) > 1e-6:
            t += abs(dyaw) / rate + 0.2
            yaw += dyaw
            times.append(t)
            keys.append((x, y, yaw))
        t += dist / cfg.speed_m_s
        x, y = nx, ny
        times.append(t)
        keys.append((x, y, yaw))
    times.append(t + 1.0)
    keys.append((x, y, yaw))
    return times, keys


def make_trajectory(b: Building, cfg: SimConfig) -> Trajectory:
    """A smooth walking trajectory through ``b.waypoints`` with gait sway (IMU-rate samples)."""
    times, keys = _keyframes(b, cfg)
    dt = 1.0 / cfg.imu_rate_hz
    t = np.arange(0.0, times[-1], dt)
    k = np.array(keys)
    sigma = 0.15 * cfg.imu_rate_hz
    xy_yaw = np.stack(
        [gaussian_filter1d(np.interp(t, times, k[:, j]), sigma, mode="nearest") for j in range(3)],
        axis=1,
    )
    moving = np.clip(np.hypot(*np.gradient(xy_yaw[:, :2], dt, axis=0).T) / cfg.speed_m_s, 0, 1)
    phase = 2 * np.pi * cfg.gait_hz * t
    amp = np.radians(cfg.gait_tilt_deg) * moving
    roll = amp * np.sin(phase)
    pitch = 0.6 * amp * np.sin(2 * phase + 0.5)
    z = cfg.base_height_m + 0.01 * moving * np.sin(2 * phase)
    p = np.stack([xy_yaw[:, 0], xy_yaw[:, 1], z], axis=1)
    r = Rotation.from_euler("ZYX", np.stack([xy_yaw[:, 2], pitch, roll], axis=1)).as_matrix()
    traj = Trajectory(t=t, p=p, r=r)
    _check_clearance(b, traj, cfg.clearance_m)
    return traj


def _check_clearance(b: Building, traj: Trajectory, margin: float) -> None:
    """Raise ConfigError when the path comes closer than ``margin`` [m] to a wall or furniture."""
    xy = traj.p[:, :2]
    for x0, y0, x1, y1 in b.obstacles:
        dx = np.maximum(np.maximum(x0 - xy[:, 0], xy[:, 0] - x1), 0)
        dy = np.maximum(np.maximum(y0 - xy[:, 1], xy[:, 1] - y1), 0)
        d = np.hypot(dx, dy)
        if d.min() < margin:
            i = int(d.argmin())
            raise ConfigError(
                f"trajectory passes {d[i]:.2f} m from an obstacle at t={traj.t[i]:.1f} s "
                f"(needs {margin} m)"
            )
    for poly in b.obstacle_polygons:
        d = polygon_distance(xy, poly)
        if d.min() < margin:
            i = int(d.argmin())
            raise ConfigError(
                f"trajectory passes {d[i]:.2f} m from an obstacle at t={traj.t[i]:.1f} s "
                f"(needs {margin} m)"
            )


def _imu(traj: Trajectory, cfg: SimConfig, rng: np.random.Generator) -> ImuData:
    """Gyro = body rate between samples, accel = specific force, with biases and noise."""
    dt = float(traj.t[1] - traj.t[0])
    n = len(traj.t)
    rel = np.einsum("nji,njk->nik", traj.r[:-1], traj.r[1:])
    gyro = np.vstack([log_so3(rel) / dt, np.zeros((1, 3))])
    acc = np.zeros((n, 3))
    acc[1:-1] = (traj.p[2:] - 2 * traj.p[1:-1] + traj.p[:-2]) / dt**2
    f_world = acc - GRAVITY
    accel = np.einsum("nji,nj->ni", traj.r, f_world)
    bg = rng.normal(0.0, cfg.gyro_bias, 3)
    ba = rng.normal(0.0, cfg.accel_bias, 3)
    walk_g = np.cumsum(rng.normal(0.0, cfg.gyro_bias * 0.01 * np.sqrt(dt), (n, 3)), axis=0)
    gyro = gyro + bg + walk_g + rng.normal(0.0, cfg.gyro_noise, (n, 3))
    accel = accel + ba + rng.normal(0.0, cfg.accel_noise, (n, 3))
    return ImuData(t=traj.t.copy(), gyro=gyro, accel=accel)


def _odometry(traj: Trajectory, cfg: SimConfig, rng: np.random.Generator) -> PoseSeries:
    """Planar legged odometry: scaled distance, drifting heading; true z, roll and pitch."""
    step = max(1, round(cfg.imu_rate_hz / cfg.odom_rate_hz))
    idx = np.arange(0, len(traj.t), step)
    if idx[-1] != len(traj.t) - 1:
        idx = np.append(idx, len(traj.t) - 1)
    ypr = Rotation.from_matrix(traj.r[idx]).as_euler("ZYX")
    yaw_true = np.unwrap(ypr[:, 0])
    p = traj.p[idx]
    yaw_o = np.empty(len(idx))
    xy_o = np.empty((len(idx), 2))
    yaw_o[0], xy_o[0] = yaw_true[0], p[0, :2]
    drift = np.radians(cfg.odom_yaw_drift_deg_per_m)
    for k in range(1, len(idx)):
        c, s = np.cos(yaw_true[k - 1]), np.sin(yaw_true[k - 1])
        d = p[k, :2] - p[k - 1, :2]
        body = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
        dist = float(np.hypot(*body))
        body = body * (1 + cfg.odom_scale_error) + rng.normal(0, 0.002, 2) * dist
        dyaw = yaw_true[k] - yaw_true[k - 1] + drift * dist + rng.normal(0, 0.001)
        c, s = np.cos(yaw_o[k - 1]), np.sin(yaw_o[k - 1])
        xy_o[k] = xy_o[k - 1] + np.array([c * body[0] - s * body[1], s * body[0] + c * body[1]])
        yaw_o[k] = yaw_o[k - 1] + dyaw
    quat = Rotation.from_euler("ZYX", np.stack([yaw_o, ypr[:, 1], ypr[:, 2]], axis=1)).as_quat()
    return PoseSeries(t=traj.t[idx], xyz=np.column_stack([xy_o, p[:, 2]]), quat_xyzw=quat)


class _Lidar:
    """The building's solids as LiDAR targets, scanned with :mod:`scenekit.sensors.lidar`."""

    def __init__(self, b: Building, cfg: SimConfig) -> None:
        from scenekit.sensors.lidar import LidarTargets, beam_pattern

        names = [f"solid_{k:05d}" for k in range(len(b.solids))]
        self.targets = LidarTargets(
            {n: (s.vertices, s.faces) for n, s in zip(names, b.solids, strict=True)},
            transparent=[n for n, s in zip(names, b.solids, strict=True) if s.material == "glass"],
        )
        self.refl = np.array([REFLECTIVITY[s.material] for s in b.solids])
        self.dirs, self.ring_col = beam_pattern(
            cfg.beams, cfg.azimuth_steps, (cfg.fov_down_deg, cfg.fov_up_deg)
        )
        self.cfg = cfg

    def scan(
        self, t_ws: F64, rng: np.random.Generator, times: F64 | None = None, ring: bool = False
    ) -> Scan:
        """One scan, points in the sensor frame at their firing time.

        ``t_ws`` is the sensor -> world pose (4x4), or one pose per azimuth column
        (A,4,4) for a sweeping scan whose column times [s] are ``times``. ``ring`` keeps
        each point's ring and azimuth index (rays without a return are missing points).
        """
        from scenekit.sensors.lidar import cast_rays, return_intensity, select_returns

        cfg = self.cfg
        n = len(self.dirs)
        if t_ws.ndim == 3:
            col = np.arange(n) % cfg.azimuth_steps
            d_world = np.einsum("nij,nj->ni", t_ws[col, :3, :3], self.dirs)
            origin = t_ws[col, :3, 3].copy()
        else:
            d_world = self.dirs @ t_ws[:3, :3].T
            origin = np.broadcast_to(t_ws[:3, 3], (n, 3)).copy()
        rays = cast_rays(
            self.targets, origin, d_world, rng, glass_transmission=cfg.glass_transmission
        )
        keep, noisy = select_returns(rays, rng, cfg)
        pts = self.dirs[keep] * noisy[keep, None]
        intensity = return_intensity(self.refl, rays, keep, rng)
        ptime = None
        if times is not None:
            ptime = times[np.arange(n) % cfg.azimuth_steps][keep].astype(np.float32)
        return Scan(
            points=pts.astype(np.float32),
            intensity=intensity.astype(np.float32),
            time=ptime,
            ring=self.ring_col[keep, 0].astype(np.int16) if ring else None,
            azimuth_index=self.ring_col[keep, 1].astype(np.int16) if ring else None,
        )


ITU_OF_SURFACE = {"concrete": "concrete", "plaster": "plasterboard"}
"""The ITU material of each generated wall surface (``building.wall_material``)."""


def ground_truth_scene(b: Building) -> Scene:
    """The named GT scene: naming-rule materials, then each wall's true material and thickness.

    The walls' truth (exterior concrete, interior plaster, their thickness) is written as a
    ``source`` decision, so a twin's evidence-based materials are compared with the truth,
    not with the same rules applied twice. Other objects with a known truth
    (``Building.truth``: glass doors, concrete columns) are written the same way.
    """
    from scenekit.scan.building import wall_material
    from scenekit.scan.export import named_scene

    scene = named_scene(b.objects, generator="scenekit scan simulate")
    truth = {f"wall_{k:03d}": w for k, w in enumerate(b.walls)}
    objects = []
    for obj in scene.objects:
        w = truth.get(obj.name)
        t = b.truth.get(obj.name)
        if w is not None and obj.material is not None:
            itu = ITU_OF_SURFACE[wall_material(w)]
            side = "exterior" if w.exterior else "interior"
            obj = obj.model_copy(
                update={
                    "material": obj.material.model_copy(
                        update={"itu_type": itu, "thickness_m": w.thickness}
                    ),
                    "provenance": Provenance(
                        decided_by="source",
                        rule="ground-truth",
                        detail=f"scan simulate's building: {side} wall, {itu} {w.thickness:g} m",
                    ),
                    "material_name": None,
                }
            )
        elif t is not None and obj.material is not None:
            obj = obj.model_copy(
                update={
                    "material": obj.material.model_copy(
                        update={"itu_type": t.itu, "thickness_m": t.thickness_m}
                    ),
                    "provenance": Provenance(
                        decided_by="source",
                        rule="ground-truth",
                        detail=f"scan simulate's building: {t.detail}, {t.itu} {t.thickness_m:g} m",
                    ),
                    "material_name": None,
                }
            )
        objects.append(obj)
    return scene.model_copy(update={"objects": tuple(objects)})


def building_doc(b: Building) -> dict[str, Any]:
    """``ground_truth/building.json``: walls with openings; for the varied family also each
    wall's material and top, door leaves, rooms with their ceilings, and the features."""
    from scenekit.scan.building import wall_material

    walls = []
    for w in b.walls:
        doc: dict[str, Any] = {
            "origin": list(w.origin),
            "direction": list(w.direction),
            "length": w.length,
            "thickness": w.thickness,
            "exterior": w.exterior,
            "openings": [],
        }
        for o in w.openings:
            op: dict[str, Any] = {
                "kind": o.kind,
                "u0": o.rect.u0,
                "u1": o.rect.u1,
                "z0": o.rect.z0,
                "z1": o.rect.z1,
            }
            if o.leaf:
                op["leaf"] = o.leaf
            if o.outside:
                op["outside"] = o.outside
            doc["openings"].append(op)
        if w.material or w.z1 is not None:
            doc["material"] = wall_material(w)
            doc["itu"] = ITU_OF_SURFACE[wall_material(w)]
            doc["z1"] = b.height if w.z1 is None else w.z1
        walls.append(doc)
    out: dict[str, Any] = {"height": b.height, "footprint": list(b.footprint), "walls": walls}
    if b.rooms:
        out["rooms"] = [
            {
                "name": r.name,
                "kind": r.kind,
                "polygon": [list(p) for p in r.polygon],
                "floor_z": 0.0,
                "ceiling_z": r.ceiling_z,
            }
            for r in b.rooms
        ]
    if b.features:
        out["features"] = list(b.features)
    return out


def simulate_bundle(
    out: Path,
    cfg: SimConfig,
    *,
    overwrite: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, float]:
    """Simulate a tour of ``cfg.family``'s building and write the bundle to ``out``.

    Returns a summary (scans, points, duration [s], path length [m]).
    """
    from scenekit.scan.export import scene_meshes
    from scenekit.scene.mesh_io import write_ply
    from scenekit.scene.scenedir import write_scene_dir

    cfg = effective_config(cfg)
    ring = cfg.ring_index if cfg.ring_index is not None else cfg.family == "varied"
    rng = np.random.default_rng(cfg.seed)
    b = make_family_building(cfg)
    traj = make_trajectory(b, cfg)
    imu = _imu(traj, cfg, rng)
    odom = _odometry(traj, cfg, rng)
    step = max(1, round(cfg.imu_rate_hz / cfg.scan_rate_hz))
    scan_idx = np.arange(round(1.0 * cfg.imu_rate_hz), len(traj.t) - 1, step)
    if cfg.max_scans is not None:
        scan_idx = scan_idx[: cfg.max_scans]
    last = int(scan_idx[-1]) + 2 + int(np.ceil(cfg.sweep_s * cfg.imu_rate_hz))
    imu = ImuData(t=imu.t[:last], gyro=imu.gyro[:last], accel=imu.accel[:last])
    keep_odom = odom.t <= traj.t[min(last, len(traj.t) - 1)] + 1e-9
    odom = PoseSeries(
        t=odom.t[keep_odom], xyz=odom.xyz[keep_odom], quat_xyzw=odom.quat_xyzw[keep_odom]
    )
    lidar = _Lidar(b, cfg)
    t_bs = lidar_extrinsics(cfg).matrix()
    scans: list[tuple[float, Scan]] = []
    for j, i in enumerate(scan_idx):
        if cfg.sweep_s > 0:
            tau = cfg.sweep_s * np.arange(cfg.azimuth_steps) / cfg.azimuth_steps
            t_wb = traj.at(traj.t[i] + tau)
            scans.append((float(traj.t[i]), lidar.scan(t_wb @ t_bs, rng, times=tau, ring=ring)))
        else:
            t_wb = np.eye(4)
            t_wb[:3, :3], t_wb[:3, 3] = traj.r[i], traj.p[i]
            scans.append((float(traj.t[i]), lidar.scan(t_wb @ t_bs, rng, ring=ring)))
        if progress is not None:
            progress(j + 1, len(scan_idx))
    gt = traj.poses(scan_idx)

    def extra(stage: Path) -> None:
        gtd = stage / "ground_truth"
        gtd.mkdir(exist_ok=True)
        v, f = b.solid_mesh()
        write_ply(gtd / "mesh.ply", v.astype(np.float32), f, atomic=False)
        write_scene_dir(ground_truth_scene(b), scene_meshes(b.objects), gtd / "scene")
        doc = building_doc(b)
        (gtd / "building.json").write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
        exclude = {k for k, v in ADDED_FIELDS.items() if getattr(cfg, k) == v}
        (gtd / "simulate.json").write_text(
            cfg.model_dump_json(indent=1, exclude=exclude) + "\n", encoding="utf-8"
        )

    sensor = {
        "type": "spinning_lidar",
        "beams": cfg.beams,
        "azimuth_steps": cfg.azimuth_steps,
        "fov_up_deg": cfg.fov_up_deg,
        "fov_down_deg": cfg.fov_down_deg,
        "max_range_m": cfg.max_range_m,
    }
    if cfg.min_range_m > 0:
        sensor["min_range_m"] = cfg.min_range_m
    if ring:
        sensor["organised"] = True  # scans carry ring + azimuth_index per point
    write_bundle(
        out,
        scans,
        odom,
        imu=imu,
        lidar_to_base=lidar_extrinsics(cfg),
        ground_truth=gt,
        sensor=sensor,
        dtype=cfg.dtype,
        extra=extra,
        overwrite=overwrite,
        generator="scenekit scan simulate",
    )
    length = float(np.linalg.norm(np.diff(traj.p[: last - 1, :2], axis=0), axis=1).sum())
    return {
        "scans": float(len(scans)),
        "points": float(sum(len(s.points) for _, s in scans)),
        "duration_s": float(traj.t[scan_idx[-1]] - traj.t[scan_idx[0]]),
        "path_m": length,
    }
