"""A simulated spinning LiDAR (Open3D ray casting) and SMART's voxel encoding of its points.

The targets are the scene's triangle meshes (one Open3D ``RaycastingScene``, built once)
plus axis-aligned boxes (obstacles; intersected analytically per scan, so moving them costs
nothing). Beams that hit a *transparent* target (glass) pass through it with a probability.
Everything is in the scene frame [m]; see :mod:`scenekit.sensors.pose` for the heading frame.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit.errors import ConfigError
from scenekit.rt.sensors_config import LidarConfig, VoxelConfig
from scenekit.scan.o3d import import_open3d
from scenekit.sensors.pose import mount_position, rot_z

__all__ = [
    "Box",
    "LidarScan",
    "LidarTargets",
    "beam_directions",
    "scan",
    "voxel_cell",
    "voxel_grid",
]

F64 = npt.NDArray[np.float64]
Mesh = tuple[npt.NDArray[Any], npt.NDArray[Any]]
Point = Sequence[float] | npt.NDArray[np.float64]

VOXEL_EMPTY, VOXEL_OCCUPIED, VOXEL_TX, VOXEL_RX = 0, 1, -1, -2
_EPS_M = 1e-4  # step past a transparent surface [m]
_MAX_LAYERS = 16  # transparent surfaces a beam may cross


@dataclass(frozen=True)
class Box:
    """An axis-aligned box target: corners ``lo``/``hi`` [m], a name and transparency."""

    name: str
    lo: F64
    hi: F64
    transparent: bool = False

    @classmethod
    def from_center(cls, name: str, center: Point, size: Point, transparent: bool = False) -> Box:
        """A box from its centre and (l, w, h) [m]."""
        c = np.asarray(center, dtype=np.float64)
        h = np.asarray(size, dtype=np.float64) / 2
        return cls(name, c - h, c + h, transparent)


@dataclass(frozen=True)
class LidarScan:
    """One LiDAR revolution: returns in the scene frame.

    ``points`` [K, 3] m, ``range_m`` [K] m (noisy), ``ring`` [K] beam index (0 = lowest),
    ``column`` [K] azimuth step (0 = heading, counter-clockwise), ``target`` [K] index into
    :attr:`LidarTargets.names` + box names (meshes first), ``origin`` [3] m.
    """

    points: npt.NDArray[np.float32]
    range_m: npt.NDArray[np.float32]
    ring: npt.NDArray[np.int16]
    column: npt.NDArray[np.int16]
    target: npt.NDArray[np.int32]
    origin: F64


def beam_directions(cfg: LidarConfig, heading: float) -> tuple[F64, npt.NDArray[np.int64]]:
    """Unit directions [beams * columns, 3] in the scene frame and their (ring, column)."""
    lo, hi = cfg.vertical_fov_deg
    elev = np.radians(
        np.linspace(lo, hi, cfg.beams) if cfg.beams > 1 else np.array([(lo + hi) / 2])
    )
    az = np.radians(np.arange(cfg.columns) * 360.0 / cfg.columns)
    e, a = np.meshgrid(elev, az, indexing="ij")  # [beam, column]
    local = np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], axis=-1)
    dirs = local.reshape(-1, 3) @ rot_z(heading).T
    ring, col = np.meshgrid(np.arange(cfg.beams), np.arange(cfg.columns), indexing="ij")
    return dirs, np.stack([ring.ravel(), col.ravel()], axis=1)


def _ray_boxes(o: F64, d: F64, boxes: Sequence[Box]) -> tuple[F64, npt.NDArray[np.int64]]:
    """Nearest entry distance [m] (inf: miss) and box index (-1) per ray (slab method)."""
    n = len(o)
    best = np.full(n, np.inf)
    which = np.full(n, -1, dtype=np.int64)
    if not boxes:
        return best, which
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        for k, b in enumerate(boxes):
            t1 = (b.lo[None, :] - o) * inv
            t2 = (b.hi[None, :] - o) * inv
            tmin = np.nanmax(np.minimum(t1, t2), axis=1)
            tmax = np.nanmin(np.maximum(t1, t2), axis=1)
            t = np.where(tmin > 0, tmin, tmax)
            hit = (tmax >= np.maximum(tmin, 0.0)) & (t > 0) & (t < best)
            best = np.where(hit, t, best)
            which = np.where(hit, k, which)
    return best, which


class LidarTargets:
    """The static scene meshes, ready for ray casting.

    ``meshes`` maps object name -> (vertices [N, 3] m, faces [M, 3]); names in
    ``transparent`` (e.g. objects made of glass) let beams through with a probability.
    """

    def __init__(self, meshes: Mapping[str, Mesh], transparent: Sequence[str] = ()) -> None:
        o3d = import_open3d()
        self.names: list[str] = []
        self._scene: Any = o3d.t.geometry.RaycastingScene()
        self._gid_to_index: dict[int, int] = {}
        for name, (v, f) in meshes.items():
            if len(f) == 0:
                continue
            gid = int(
                self._scene.add_triangles(
                    o3d.core.Tensor(np.asarray(v, dtype=np.float32)),
                    o3d.core.Tensor(np.asarray(f, dtype=np.uint32)),
                )
            )
            self._gid_to_index[gid] = len(self.names)
            self.names.append(name)
        self.transparent = np.array([n in set(transparent) for n in self.names], dtype=bool)

    def cast(self, o: F64, d: F64) -> tuple[F64, npt.NDArray[np.int64]]:
        """First mesh hit per ray: distance [m] (inf: miss) and mesh index (-1)."""
        o3d = import_open3d()
        if not self.names or len(o) == 0:
            return np.full(len(o), np.inf), np.full(len(o), -1, dtype=np.int64)
        rays = o3d.core.Tensor(np.concatenate([o, d], axis=1).astype(np.float32))
        ans = self._scene.cast_rays(rays)
        t = ans["t_hit"].numpy().astype(np.float64)
        gid = ans["geometry_ids"].numpy().astype(np.int64)
        lut = np.full(max(self._gid_to_index) + 2, -1, dtype=np.int64)
        for g, k in self._gid_to_index.items():
            lut[g] = k
        idx = np.where(np.isfinite(t), lut[np.clip(gid, 0, len(lut) - 1)], -1)
        return np.where(idx >= 0, t, np.inf), idx

    def distance(self, points: npt.NDArray[Any]) -> F64:
        """Unsigned distance [m] from each point to the nearest mesh surface."""
        o3d = import_open3d()
        q = o3d.core.Tensor(np.asarray(points, dtype=np.float32).reshape(-1, 3))
        return np.asarray(self._scene.compute_distance(q).numpy(), dtype=np.float64)


def scan(
    targets: LidarTargets,
    cfg: LidarConfig,
    rx: Point,
    heading: float,
    boxes: Sequence[Box] = (),
    sample_index: int = 0,
) -> LidarScan:
    """One revolution from the LiDAR mounted on a receiver at ``rx`` [m] facing ``heading`` [rad].

    Noise, dropout and glass transmission draw from ``default_rng([cfg.seed, sample_index])``.
    """
    rng = np.random.default_rng([cfg.seed, int(sample_index)])
    origin = mount_position(np.asarray(rx, dtype=np.float64), heading, cfg.offset_m)
    dirs, rc = beam_directions(cfg, heading)
    n = len(dirs)
    n_mesh = len(targets.names)
    box_transparent = np.array([b.transparent for b in boxes], dtype=bool)
    total = np.zeros(n)
    final_t = np.full(n, np.inf)
    final_obj = np.full(n, -1, dtype=np.int64)
    alive = np.arange(n)
    for _ in range(_MAX_LAYERS):
        if len(alive) == 0:
            break
        o = origin[None, :] + dirs[alive] * total[alive, None]
        t_m, i_m = targets.cast(o, dirs[alive])
        t_b, i_b = _ray_boxes(o, dirs[alive], boxes)
        use_box = t_b < t_m
        t = np.where(use_box, t_b, t_m)
        obj = np.where(use_box, n_mesh + i_b, i_m)
        hit = np.isfinite(t) & (total[alive] + t <= cfg.max_range_m)
        trans = np.zeros(len(alive), dtype=bool)
        if hit.any():
            mesh_tr = (~use_box) & (i_m >= 0) & targets.transparent[np.clip(i_m, 0, None)]
            box_tr = (
                use_box
                & (i_b >= 0)
                & (box_transparent[np.clip(i_b, 0, None)] if len(boxes) else False)
            )
            trans = hit & (mesh_tr | box_tr) & (rng.random(len(alive)) < cfg.glass_transmission)
        stop = hit & ~trans
        final_t[alive[stop]] = total[alive[stop]] + t[stop]
        final_obj[alive[stop]] = obj[stop]
        total[alive[trans]] += t[trans] + _EPS_M
        alive = alive[trans]
    keep = np.isfinite(final_t) & (final_t >= cfg.min_range_m) & (final_t <= cfg.max_range_m)
    keep &= rng.random(n) >= cfg.dropout
    r = final_t[keep] + (
        rng.normal(0.0, cfg.range_noise_m, int(keep.sum())) if cfg.range_noise_m > 0 else 0.0
    )
    pts = origin[None, :] + dirs[keep] * r[:, None]
    return LidarScan(
        points=pts.astype(np.float32),
        range_m=r.astype(np.float32),
        ring=rc[keep, 0].astype(np.int16),
        column=rc[keep, 1].astype(np.int16),
        target=final_obj[keep].astype(np.int32),
        origin=origin,
    )


def _grid_origin(cfg: VoxelConfig, rx: F64) -> F64:
    nx, ny, nz = cfg.cells
    sx, sy, sz = cfg.cell_size_m
    z0 = (cfg.z_min_m - float(rx[2])) if cfg.z_min_m is not None else -nz * sz / 2
    return np.array([-nx * sx / 2, -ny * sy / 2, z0])


def _to_local(p: F64, rx: F64, cfg: VoxelConfig, heading: float) -> F64:
    local = np.asarray(p, dtype=np.float64).reshape(-1, 3) - rx[None, :]
    if cfg.frame == "heading":
        local = local @ rot_z(heading)  # rows: R^T p
    return local


def voxel_cell(
    point: Point, rx: Point, cfg: VoxelConfig, heading: float = 0.0
) -> tuple[int, int, int] | None:
    """Grid cell (ix, iy, iz) of a scene point [m], or None outside the grid."""
    rx_ = np.asarray(rx, dtype=np.float64)
    local = _to_local(np.asarray(point, dtype=np.float64), rx_, cfg, heading)[0]
    idx = np.floor((local - _grid_origin(cfg, rx_)) / np.asarray(cfg.cell_size_m)).astype(int)
    if np.any(idx < 0) or np.any(idx >= np.asarray(cfg.cells)):
        return None
    return int(idx[0]), int(idx[1]), int(idx[2])


def voxel_grid(
    points: npt.NDArray[Any],
    rx: Point,
    tx: Sequence[Point],
    cfg: VoxelConfig,
    heading: float = 0.0,
) -> npt.NDArray[np.int8]:
    """SMART's voxel encoding: int8 [nx, ny, nz], 1 occupied, 0 empty, -1 tx cell, -2 rx cell.

    Points farther than ``cfg.radius_m`` [m] from ``rx`` are ignored; transmitters outside
    the grid leave no mark; the receiver mark is written last (it wins over a tx mark).
    """
    rx_ = np.asarray(rx, dtype=np.float64)
    if not math.isfinite(float(rx_.sum())):
        raise ConfigError("voxel grid: the receiver position is not finite")
    grid = np.zeros(cfg.cells, dtype=np.int8)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    near = np.linalg.norm(pts - rx_[None, :], axis=1) <= cfg.radius_m
    local = _to_local(pts[near], rx_, cfg, heading)
    idx = np.floor((local - _grid_origin(cfg, rx_)) / np.asarray(cfg.cell_size_m)).astype(np.int64)
    inside = np.all((idx >= 0) & (idx < np.asarray(cfg.cells)), axis=1)
    idx = idx[inside]
    grid[idx[:, 0], idx[:, 1], idx[:, 2]] = VOXEL_OCCUPIED
    for t in tx:
        cell = voxel_cell(t, rx_, cfg, heading)
        if cell is not None:
            grid[cell] = VOXEL_TX
    cell = voxel_cell(rx_, rx_, cfg, heading)
    if cell is not None:
        grid[cell] = VOXEL_RX
    return grid
