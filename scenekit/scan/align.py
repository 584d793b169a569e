"""Pose alignment: UKF prediction (IMU or odometry) + scan-to-map registration updates.

The global frame is the odometry frame levelled by gravity: the first pose takes its
position and yaw from odometry and its roll/pitch from the accelerometer averaged while the
robot stands still before the first scan. A bundle without odometry (and without IMU) is
aligned by registration alone: the prediction is constant velocity (the last registered
motion, scaled to the time step). Pre-registered captures (``Bundle.registered``: E57, LAS)
are not filtered at all: :func:`registered_alignment` takes their poses as they are.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation, Slerp

from scenekit.scan.bundle import Bundle, BundleError, PoseSeries, Scan, pose_csv_text
from scenekit.scan.config import AlignConfig
from scenekit.scan.geometry import F64, transform_points
from scenekit.scan.register import make_cloud, register
from scenekit.scan.ukf import PoseUKF, UkfNoise

__all__ = [
    "Alignment",
    "GlobalCloud",
    "align_bundle",
    "interpolate_pose",
    "map_points",
    "range_gate",
    "registered_alignment",
]


@dataclass
class Alignment:
    """Estimated base -> world poses at the scan times, and registration diagnostics."""

    t: F64
    poses: F64  # (N,4,4) base -> world
    lidar_to_base: F64
    fitness: list[float] = field(default_factory=list)
    rmse: list[float] = field(default_factory=list)
    updated: list[bool] = field(default_factory=list)
    measured: list[F64] = field(default_factory=list)  # registration base poses (4x4)
    predicted: list[F64] = field(default_factory=list)  # UKF predictions before each update
    prediction: str = "odometry"
    seconds_in_registration: float = 0.0

    def sensor_poses(self) -> F64:
        """(N,4,4) sensor -> world."""
        out: F64 = self.poses @ self.lidar_to_base
        return out

    def series(self) -> PoseSeries:
        """Poses as a :class:`PoseSeries` (for ``trajectory.csv``)."""
        return PoseSeries(
            t=self.t,
            xyz=self.poses[:, :3, 3],
            quat_xyzw=Rotation.from_matrix(self.poses[:, :3, :3]).as_quat(),
        )

    def write_csv(self, path: Path) -> None:
        """Write ``trajectory.csv`` (timestamp,x,y,z,qx,qy,qz,qw) atomically."""
        from scenekit.atomic import write_text_atomic

        write_text_atomic(path, pose_csv_text(self.series()))


def interpolate_pose(series: PoseSeries, t: float) -> F64:
    """The pose of ``series`` at time ``t`` [s] (linear position, slerp orientation)."""
    ts = series.t
    t = float(np.clip(t, ts[0], ts[-1]))
    i = int(np.clip(np.searchsorted(ts, t) - 1, 0, len(ts) - 2)) if len(ts) > 1 else 0
    out = np.eye(4)
    if len(ts) == 1:
        out[:3, :3] = Rotation.from_quat(series.quat_xyzw[0]).as_matrix()
        out[:3, 3] = series.xyz[0]
        return out
    a = (t - ts[i]) / (ts[i + 1] - ts[i])
    slerp = Slerp(ts[i : i + 2], Rotation.from_quat(series.quat_xyzw[i : i + 2]))
    out[:3, :3] = slerp([t]).as_matrix()[0]
    out[:3, 3] = (1 - a) * series.xyz[i] + a * series.xyz[i + 1]
    return out


class _LocalMap:
    """The map built so far: voxel points with normals oriented towards the sensors that saw them.

    Each voxel keeps its first observation (point, oriented normal, GICP covariance), so the
    map never needs its neighbourhoods estimated again. ``target(c)`` keeps only map points
    within ``map_radius_m`` whose surface faces ``c`` (back-face culling): the far face of a
    thin wall cannot attract a scan taken on its near side, which plain nearest-neighbour
    ICP would otherwise do (a bias of up to the wall thickness).
    """

    def __init__(self, cfg: AlignConfig) -> None:
        self.cfg = cfg
        self.points = np.zeros((0, 3))
        self.normals = np.zeros((0, 3))
        self.covs = np.zeros((0, 3, 3))
        self.keys = np.zeros(0, dtype=np.int64)  # sorted voxel keys

    def _keys(self, pts: F64) -> npt.NDArray[np.int64]:
        k = np.floor(pts / self.cfg.map_voxel_m).astype(np.int64) + (1 << 20)
        result: npt.NDArray[np.int64] = (k[:, 0] << 42) | (k[:, 1] << 21) | k[:, 2]
        return result

    def add(self, scan: _Prepared, t_ws: F64) -> None:
        """Insert a registered scan (sensor -> world ``t_ws``): new voxels only."""
        r = t_ws[:3, :3]
        world = transform_points(t_ws, scan.points)
        keys = self._keys(world)
        _, first = np.unique(keys, return_index=True)
        if len(self.keys):
            pos = np.minimum(np.searchsorted(self.keys, keys[first]), len(self.keys) - 1)
            new = first[self.keys[pos] != keys[first]]
        else:
            new = first
        self.points = np.concatenate([self.points, world[new]])
        self.normals = np.concatenate([self.normals, scan.normals[new] @ r.T])
        self.covs = np.concatenate([self.covs, r @ scan.covs[new] @ r.T])
        self.keys = np.sort(np.concatenate([self.keys, keys[new]]))  # membership only

    def target(self, centre: F64) -> Any:
        """Map points near ``centre`` [m] facing it, as an Open3D cloud with normals and covariances."""
        from scenekit.o3d import import_open3d

        o3d = import_open3d()
        rel = centre - self.points
        dist = np.linalg.norm(rel, axis=1)
        near = dist < self.cfg.map_radius_m
        facing = (rel * self.normals).sum(axis=1) > -0.05 * dist
        sel = np.nonzero(near & facing if self.cfg.backface_culling else near)[0]
        cloud = make_cloud(self.points[sel])
        cloud.normals = o3d.utility.Vector3dVector(self.normals[sel])
        cloud.covariances = o3d.utility.Matrix3dVector(self.covs[sel])
        return cloud


@dataclass
class _Prepared:
    """A scan ready for registration: voxel points, oriented normals, GICP covariances (sensor frame)."""

    points: F64
    normals: F64
    covs: F64

    def cloud(self) -> Any:
        from scenekit.o3d import import_open3d

        o3d = import_open3d()
        c = make_cloud(self.points)
        c.normals = o3d.utility.Vector3dVector(self.normals)
        c.covariances = o3d.utility.Matrix3dVector(self.covs)
        return c


def _prepare(pts: npt.NDArray[np.float32], voxel: float) -> _Prepared:
    """Voxel-downsample, estimate covariances once; normals point towards the sensor."""
    from scenekit.o3d import import_open3d

    o3d = import_open3d()
    cloud = make_cloud(pts, voxel)
    cloud.estimate_covariances(o3d.geometry.KDTreeSearchParamKNN(20))
    p = np.asarray(cloud.points)
    _, vecs = np.linalg.eigh(np.asarray(cloud.covariances))
    normals = vecs[:, :, 0]
    flip = (normals * p).sum(axis=1) > 0  # the sensor is at the origin
    normals[flip] *= -1
    covs = np.einsum("nij,j,nkj->nik", vecs, np.array([1e-3, 1.0, 1.0]), vecs)
    return _Prepared(points=p, normals=normals, covs=covs)


class OdometryInterpolator:
    """Base motion between two times from the odometry (for de-skew): linear + slerp."""

    def __init__(self, odometry: PoseSeries) -> None:
        self.t = odometry.t
        self.xyz = odometry.xyz
        self.slerp = (
            Slerp(odometry.t, Rotation.from_quat(odometry.quat_xyzw)) if len(odometry) > 1 else None
        )
        self.q0 = Rotation.from_quat(odometry.quat_xyzw[0])

    def poses(self, t: F64) -> F64:
        """(K,4,4) odometry poses at times ``t`` [s] (clamped to the covered span)."""
        t = np.clip(np.asarray(t, dtype=np.float64), self.t[0], self.t[-1])
        out = np.tile(np.eye(4), (len(t), 1, 1))
        rot = self.slerp(t) if self.slerp is not None else self.q0
        out[:, :3, :3] = rot.as_matrix()
        out[:, :3, 3] = np.stack([np.interp(t, self.t, self.xyz[:, j]) for j in range(3)], axis=1)
        return out

    def relative(self, t0: float, taus: F64) -> F64:
        """(K,4,4) base motion from ``t0`` to ``t0 + taus`` [s], in the base frame at ``t0``."""
        p = self.poses(np.concatenate([[t0], t0 + taus]))
        result: F64 = np.linalg.inv(p[0]) @ p[1:]
        return result


def deskew(
    points: npt.NDArray[np.float32],
    ptime: npt.NDArray[np.float32],
    t0: float,
    motion: OdometryInterpolator,
    t_bs: F64,
) -> npt.NDArray[np.float32]:
    """Express points fired at ``t0 + ptime`` [s] in the sensor frame at ``t0`` (motion from odometry)."""
    taus, inverse = np.unique(ptime, return_inverse=True)
    if taus.size == 1 and taus[0] == 0:
        return points
    rel = np.linalg.inv(t_bs) @ motion.relative(t0, taus.astype(np.float64)) @ t_bs
    r = rel[inverse.reshape(-1)]
    out = np.einsum("nij,nj->ni", r[:, :3, :3], points.astype(np.float64)) + r[:, :3, 3]
    result: npt.NDArray[np.float32] = out.astype(np.float32)
    return result


def range_gate(capture: str, cfg: AlignConfig) -> tuple[float, float]:
    """(min, max) range [m] from the sensor that a capture kind keeps.

    ``spinning_lidar``: ``align.min_range_m``..``align.max_range_m``; ``terrestrial_scanner``:
    0..``align.terrestrial_max_range_m``; ``registered_cloud`` / ``airborne``: no gate (their
    points are in world coordinates, not around a sensor).
    """
    if capture == "terrestrial_scanner":
        return 0.0, cfg.terrestrial_max_range_m
    if capture in ("registered_cloud", "airborne"):
        return 0.0, float("inf")
    return cfg.min_range_m, cfg.max_range_m


def _in_gate(r: npt.NDArray[Any], capture: str, gate: tuple[float, float]) -> npt.NDArray[np.bool_]:
    """Points a gate keeps: spinning LiDARs drop returns at the sensor (r = 0: no return)."""
    lo, hi = gate
    keep: npt.NDArray[np.bool_] = (
        (r > lo) & (r < hi) if capture == "spinning_lidar" else (r >= lo) & (r <= hi)
    )
    return keep


def _gate_error(bundle: Bundle, k: int, scan: Scan, kept: int, cfg: AlignConfig) -> BundleError:
    """The error for a scan the range gate (nearly) empties: the setting and the likely cause."""
    lo, hi = range_gate(bundle.capture, cfg)
    r = np.linalg.norm(scan.points.astype(np.float64), axis=1)
    near, far = float(r.min(initial=np.inf)), float(r.max(initial=0.0))
    if len(r) < 10:
        return BundleError(
            f"scan {bundle.scans[k].index} has only {len(r)} points; reconstruct needs at "
            "least 10 a scan",
            path=bundle.root / bundle.scans[k].file,
            hint="drop the scan from scans.csv or merge it with its neighbours",
        )
    if near >= hi:
        cause = (
            f"every return is beyond it (nearest {near:.1f} m): the points look like world "
            "coordinates of a registered cloud, not a sweep around the sensor; import LAS/E57 "
            "with `scenekit scan import` (it records capture), set capture = "
            '"registered_cloud" in bundle.toml, or raise align.max_range_m'
        )
    elif far <= lo:
        cause = (
            f"every return is closer (farthest {far:.2f} m): are the units millimetres? "
            "lower align.min_range_m"
        )
    else:
        cause = "widen align.min_range_m/align.max_range_m or drop the scan"
    return BundleError(
        f"scan {bundle.scans[k].index} has {kept} of {len(r)} points within the range gate "
        f"align.min_range_m..align.max_range_m = {lo:g}..{hi:g} m ({bundle.capture}); {cause}",
        path=bundle.root / bundle.scans[k].file,
    )


def _crop(
    scan: Scan,
    cfg: AlignConfig,
    t0: float = 0.0,
    motion: OdometryInterpolator | None = None,
    t_bs: F64 | None = None,
    gate: tuple[float, float] | None = None,
    capture: str = "spinning_lidar",
) -> npt.NDArray[np.float32]:
    """In-range points [m] of a scan, de-skewed when it has per-point times and ``cfg.deskew``."""
    r = np.linalg.norm(scan.points, axis=1)
    if gate is None:
        sel = (r > cfg.min_range_m) & (r < cfg.max_range_m)
    else:
        sel = _in_gate(r, capture, gate)
    pts: npt.NDArray[np.float32] = scan.points[sel]
    if cfg.deskew and scan.time is not None and motion is not None and t_bs is not None:
        pts = deskew(pts, scan.time[sel], t0, motion, t_bs)
    return pts


def _initial_orientation(
    bundle: Bundle, t0: float, cfg: AlignConfig, use_imu: bool
) -> tuple[F64, F64]:
    """Initial base -> world rotation (gravity-levelled when IMU) and gyro bias estimate."""
    odo = interpolate_pose(bundle.odometry, t0)
    if not use_imu or bundle.imu is None:
        return odo[:3, :3], np.zeros(3)
    imu = bundle.imu
    r_bi = bundle.imu_to_base.matrix()[:3, :3]
    sel = (imu.t <= t0) & (imu.t >= t0 - cfg.static_s)
    if sel.sum() < 5:
        sel = np.arange(len(imu.t)) < min(len(imu.t), 20)
    f = (imu.accel[sel] @ r_bi.T).mean(axis=0)
    gyro_bias = (imu.gyro[sel] @ r_bi.T).mean(axis=0)
    roll = float(np.arctan2(f[1], f[2]))
    pitch = float(np.arctan2(-f[0], np.hypot(f[1], f[2])))
    yaw = float(Rotation.from_matrix(odo[:3, :3]).as_euler("ZYX")[0])
    r0: F64 = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix()
    return r0, gyro_bias


def align_bundle(
    bundle: Bundle,
    cfg: AlignConfig,
    *,
    scans: list[Scan] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Alignment:
    """Estimate the base pose of every scan (UKF + scan-to-map registration)."""
    from scenekit.o3d import import_open3d

    o3d = import_open3d()
    n = len(bundle.scans)
    times = np.array([s.timestamp for s in bundle.scans])
    mode = cfg.prediction
    if mode == "auto":
        if bundle.has_odometry:
            mode = "imu_odometry" if bundle.imu is not None else "odometry"
        else:
            mode = "imu" if bundle.imu is not None else "constant_velocity"
    if mode in ("imu", "imu_odometry") and bundle.imu is None:
        raise BundleError(f"prediction = {mode!r} but the bundle has no imu.csv", path=bundle.root)
    if mode in ("odometry", "imu_odometry") and not bundle.has_odometry:
        raise BundleError(
            f"prediction = {mode!r} but the bundle has no odometry.csv",
            path=bundle.root,
            hint='use align.prediction = "auto" (registration alone, constant velocity)',
        )
    use_imu = mode in ("imu", "imu_odometry")
    constant_velocity = mode == "constant_velocity"
    t_bs = bundle.lidar_to_base.matrix()
    t_sb = np.linalg.inv(t_bs)
    r_bi = bundle.imu_to_base.matrix()[:3, :3]
    r0, bg0 = _initial_orientation(bundle, times[0], cfg, use_imu)
    p0 = interpolate_pose(bundle.odometry, times[0])[:3, 3]
    ukf = PoseUKF(p=p0.copy(), v=np.zeros(3), r=r0, bg=bg0.copy(), noise=UkfNoise())
    sig_rot = np.radians(cfg.meas_sigma_rot_deg)
    poses = np.zeros((n, 4, 4))
    label: str = "imu" if use_imu else mode
    if not bundle.has_odometry:
        label += " (no odometry: LiDAR registration alone)"
    out = Alignment(t=times, poses=poses, lidar_to_base=t_bs, prediction=label)
    local_map = _LocalMap(cfg)
    motion = OdometryInterpolator(bundle.odometry)
    prev_odo = interpolate_pose(bundle.odometry, times[0])
    reg_time = 0.0
    for k in range(n):
        scan = scans[k] if scans is not None else bundle.scan(k)
        pts = _crop(scan, cfg, float(times[k]), motion, t_bs)
        if len(pts) < 10:
            raise _gate_error(bundle, k, scan, len(pts), cfg)
        prepared = _prepare(pts, cfg.scan_voxel_m)
        if k > 0:
            if constant_velocity:
                delta = _constant_velocity(poses, times, k)
            else:
                odo = interpolate_pose(bundle.odometry, times[k])
                delta = np.linalg.inv(prev_odo) @ odo
                prev_odo = odo
            if use_imu and bundle.imu is not None:
                imu = bundle.imu
                lo, hi = times[k - 1], times[k]
                idx = np.nonzero((imu.t >= lo - 1e-9) & (imu.t < hi - 1e-9))[0]
                if idx.size == 0:
                    raise BundleError(
                        f"no IMU samples between scans {bundle.scans[k - 1].index} and {bundle.scans[k].index}",
                        path=bundle.root / "imu.csv",
                    )
                stamps = np.append(imu.t[idx], hi)
                stamps[0] = lo
                dts = np.diff(stamps)
                if mode == "imu":
                    ukf.predict_imu(dts, imu.gyro[idx] @ r_bi.T, imu.accel[idx] @ r_bi.T)
                else:
                    ukf.predict_gyro_odometry(dts, imu.gyro[idx] @ r_bi.T, delta)
            else:
                ukf.predict_odometry(delta, float(times[k] - times[k - 1]))
            out.predicted.append(ukf.pose())
            init = ukf.pose() @ t_bs
            target = local_map.target(init[:3, 3])
            t_reg = time.perf_counter()
            res = register(
                prepared.cloud(),
                target,
                init,
                voxel=cfg.scan_voxel_m,
                method=cfg.method,
                max_iterations=cfg.max_iterations,
                factors=cfg.corr_factors,
            )
            reg_time += time.perf_counter() - t_reg
            out.fitness.append(res.fitness)
            out.rmse.append(res.rmse)
            ok = res.fitness >= cfg.min_fitness and np.isfinite(res.transform).all()
            out.updated.append(bool(ok))
            if ok:
                meas = res.transform @ t_sb
                out.measured.append(meas)
                ukf.update_pose(meas[:3, 3], meas[:3, :3], cfg.meas_sigma_pos_m, sig_rot)
        poses[k] = ukf.pose()
        local_map.add(prepared, poses[k] @ t_bs)
        if progress is not None:
            progress(k + 1, n)
    out.seconds_in_registration = reg_time
    del o3d
    return out


def _constant_velocity(poses: F64, times: F64, k: int) -> F64:
    """Base motion predicted for scan ``k``: the motion from scan k-2 to k-1, scaled to the step."""
    if k < 2:
        return np.eye(4)
    last = np.linalg.inv(poses[k - 2]) @ poses[k - 1]
    dt_prev = float(times[k - 1] - times[k - 2])
    scale = float(times[k] - times[k - 1]) / dt_prev if dt_prev > 0 else 1.0
    out = np.eye(4)
    out[:3, :3] = Rotation.from_rotvec(
        Rotation.from_matrix(last[:3, :3]).as_rotvec() * scale
    ).as_matrix()
    out[:3, 3] = last[:3, 3] * scale
    return out


def registered_alignment(bundle: Bundle) -> Alignment:
    """Poses of a pre-registered capture as they are (odometry at the scan times, no filter)."""
    times = np.array([s.timestamp for s in bundle.scans])
    poses = np.stack([interpolate_pose(bundle.odometry, float(t)) for t in times])
    return Alignment(
        t=times,
        poses=poses,
        lidar_to_base=bundle.lidar_to_base.matrix(),
        updated=[True] * max(len(times) - 1, 0),
        prediction=f"none: {bundle.capture} poses taken as registered",
    )


@dataclass
class GlobalCloud:
    """Every point in the world frame, with the sensor origin and scan of each."""

    points: F64  # (N,3) [m]
    origins: F64  # (S,3) sensor positions per scan [m]
    scan_id: npt.NDArray[np.int32]  # (N,)
    intensity: npt.NDArray[np.float32] | None = None


def map_points(
    bundle: Bundle, alignment: Alignment, cfg: AlignConfig, scans: list[Scan] | None = None
) -> GlobalCloud:
    """``p_global = R p_local + t`` for every in-range point of every scan."""
    sensor = alignment.sensor_poses()
    motion = OdometryInterpolator(bundle.odometry)
    t_bs = alignment.lidar_to_base
    pts: list[F64] = []
    ids: list[npt.NDArray[np.int32]] = []
    inten: list[npt.NDArray[np.float32]] = []
    have_i = True
    gate = range_gate(bundle.capture, cfg)
    for k in range(len(bundle.scans)):
        scan = scans[k] if scans is not None else bundle.scan(k)
        r = np.linalg.norm(scan.points, axis=1)
        sel = _in_gate(r, bundle.capture, gate)
        if int(sel.sum()) < 10 and bundle.registered:
            raise _gate_error(bundle, k, scan, int(sel.sum()), cfg)
        local = _crop(scan, cfg, float(alignment.t[k]), motion, t_bs, gate, bundle.capture)
        pts.append(transform_points(sensor[k], local))
        ids.append(np.full(int(sel.sum()), k, dtype=np.int32))
        if scan.intensity is None:
            have_i = False
        else:
            inten.append(scan.intensity[sel])
    return GlobalCloud(
        points=np.concatenate(pts),
        origins=sensor[:, :3, 3].copy(),
        scan_id=np.concatenate(ids),
        intensity=np.concatenate(inten) if have_i and inten else None,
    )
