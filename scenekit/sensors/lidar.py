"""The one simulated spinning LiDAR (Open3D ray casting) and SMART's voxel encoding of its points.

Both the synthetic scanner (:mod:`scenekit.scan.simulate`) and the receiver LiDAR of the
multimodal twin (:func:`scan`) use this model:

* :func:`beam_pattern`: the ring x azimuth ray directions in the sensor frame;
* :func:`cast_rays`: first hits through up to ``max_layers`` transparent surfaces (a glass
  surface lets a ray through with probability ``glass_transmission``), against the scene's
  triangle meshes (one Open3D ``RaycastingScene``, built once) plus axis-aligned boxes
  (obstacles; intersected analytically per scan, so moving them costs nothing);
* :func:`select_returns`: what a driver reports: Gaussian range noise, random dropout, no
  return beyond ``max_range_m``, closer than ``min_range_m``, at grazing incidence or into
  the open. Rays without a return are *missing points*, as in a real unorganised cloud;
  the kept rays' (ring, azimuth index) tell a reader which slots came back empty;
* :func:`return_intensity`: reflectivity times the incidence cosine, with noise.

Everything is in the scene frame [m]; see :mod:`scenekit.sensors.pose` for the heading frame.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from scenekit.errors import ConfigError
from scenekit.o3d import import_open3d
from scenekit.sensors.config import LidarConfig, VoxelConfig
from scenekit.sensors.pose import mount_position, rot_z

__all__ = [
    "Box",
    "LidarScan",
    "LidarTargets",
    "RayCast",
    "ReturnModel",
    "beam_directions",
    "beam_pattern",
    "cast_rays",
    "return_intensity",
    "scan",
    "select_returns",
    "voxel_cell",
    "voxel_grid",
]

F64 = npt.NDArray[np.float64]
Mesh = tuple[npt.NDArray[Any], npt.NDArray[Any]]
Point = Sequence[float] | npt.NDArray[np.float64]

VOXEL_EMPTY, VOXEL_OCCUPIED, VOXEL_TX, VOXEL_RX = 0, 1, -1, -2
STEP_M = 1e-3
"""Step past a transparent surface before the next cast [m]."""
MAX_LAYERS = 4
"""Casts per ray: a ray may cross ``MAX_LAYERS - 1`` transparent surfaces."""
MIN_COSINE = 0.05
"""No return when the incidence cosine is at or below this (grazing) [-]."""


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


def beam_pattern(
    beams: int, columns: int, fov_deg: tuple[float, float]
) -> tuple[F64, npt.NDArray[np.int64]]:
    """Unit ray directions [beams * columns, 3] in the sensor frame and their (ring, column).

    Rings are evenly spread over ``fov_deg`` (lowest, highest) [deg], ring 0 lowest (one
    ring: the middle); columns start at the sensor's x axis and turn counter-clockwise.
    Ray ``k`` is ring ``k // columns``, column ``k % columns``.
    """
    lo, hi = fov_deg
    elev = np.radians(np.linspace(lo, hi, beams) if beams > 1 else np.array([(lo + hi) / 2]))
    az = np.linspace(0, 2 * np.pi, columns, endpoint=False)
    e, a = np.meshgrid(elev, az, indexing="ij")  # [beam, column]
    dirs = np.stack([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)], axis=-1)
    ring, col = np.meshgrid(np.arange(beams), np.arange(columns), indexing="ij")
    return dirs.reshape(-1, 3), np.stack([ring.ravel(), col.ravel()], axis=1)


def beam_directions(cfg: LidarConfig, heading: float) -> tuple[F64, npt.NDArray[np.int64]]:
    """Unit directions [beams * columns, 3] in the scene frame and their (ring, column)."""
    local, rc = beam_pattern(cfg.beams, cfg.columns, cfg.vertical_fov_deg)
    dirs: F64 = local @ rot_z(heading).T
    return dirs, rc


def _ray_boxes(o: F64, d: F64, boxes: Sequence[Box]) -> tuple[F64, npt.NDArray[np.int64], F64]:
    """Nearest entry distance [m] (inf: miss), box index (-1) and unit normal per ray (slab method)."""
    n = len(o)
    best = np.full(n, np.inf)
    which = np.full(n, -1, dtype=np.int64)
    normal = np.zeros((n, 3))
    if not boxes:
        return best, which, normal
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        for k, b in enumerate(boxes):
            t1 = (b.lo[None, :] - o) * inv
            t2 = (b.hi[None, :] - o) * inv
            near = np.where(np.isnan(t1), -np.inf, np.minimum(t1, t2))
            tmin = np.nanmax(np.minimum(t1, t2), axis=1)
            tmax = np.nanmin(np.maximum(t1, t2), axis=1)
            t = np.where(tmin > 0, tmin, tmax)
            hit = (tmax >= np.maximum(tmin, 0.0)) & (t > 0) & (t < best)
            best = np.where(hit, t, best)
            which = np.where(hit, k, which)
            axis = np.argmax(near, axis=1)
            nrm = np.zeros((n, 3))
            nrm[np.arange(n), axis] = 1.0
            normal = np.where(hit[:, None], nrm, normal)
    return best, which, normal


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
        t, idx, _ = self.cast_normals(o, d)
        return t, idx

    def cast_normals(self, o: F64, d: F64) -> tuple[F64, npt.NDArray[np.int64], F64]:
        """First mesh hit per ray: distance [m] (inf: miss), mesh index (-1), triangle normal."""
        o3d = import_open3d()
        if not self.names or len(o) == 0:
            return (
                np.full(len(o), np.inf),
                np.full(len(o), -1, dtype=np.int64),
                np.zeros((len(o), 3)),
            )
        rays = o3d.core.Tensor(np.concatenate([o, d], axis=1).astype(np.float32))
        ans = self._scene.cast_rays(rays)
        t = ans["t_hit"].numpy().astype(np.float64)
        gid = ans["geometry_ids"].numpy().astype(np.int64)
        nrm = ans["primitive_normals"].numpy().astype(np.float64)
        lut = np.full(max(self._gid_to_index) + 2, -1, dtype=np.int64)
        for g, k in self._gid_to_index.items():
            lut[g] = k
        idx = np.where(np.isfinite(t), lut[np.clip(gid, 0, len(lut) - 1)], -1)
        return np.where(idx >= 0, t, np.inf), idx, nrm

    def distance(self, points: npt.NDArray[Any]) -> F64:
        """Unsigned distance [m] from each point to the nearest mesh surface."""
        o3d = import_open3d()
        q = o3d.core.Tensor(np.asarray(points, dtype=np.float32).reshape(-1, 3))
        return np.asarray(self._scene.compute_distance(q).numpy(), dtype=np.float64)


@dataclass(frozen=True)
class RayCast:
    """Per-ray outcome of :func:`cast_rays` (before noise and dropout).

    ``range_m`` [n] distance along the ray to the surface that stopped it [m] (inf: it
    left the scene); ``target`` [n] mesh index, or ``len(targets.names) + box index`` for a
    box (-1: none); ``cosine`` [n] |cos| of the incidence angle on that surface.
    """

    range_m: F64
    target: npt.NDArray[np.int64]
    cosine: F64


def cast_rays(
    targets: LidarTargets,
    origins: F64,
    dirs: F64,
    rng: np.random.Generator,
    *,
    glass_transmission: float,
    boxes: Sequence[Box] = (),
    max_layers: int = MAX_LAYERS,
    step_m: float = STEP_M,
) -> RayCast:
    """Cast rays from ``origins`` [n, 3] m along unit ``dirs`` [n, 3] into meshes and boxes.

    A ray hitting a transparent surface (``targets.transparent``, a transparent box) goes
    on with probability ``glass_transmission`` (one draw per live ray and cast), restarting
    ``step_m`` [m] past it, for at most ``max_layers`` casts.
    """
    n = len(dirs)
    n_mesh = len(targets.names)
    box_tr = np.array([b.transparent for b in boxes], dtype=bool)
    origin = np.array(origins, dtype=np.float64, copy=True)
    dist = np.zeros(n)
    hit = np.full(n, -1, dtype=np.int64)
    cosine = np.zeros(n)
    active = np.arange(n)
    for _ in range(max_layers):
        o, d = origin[active], dirs[active]
        t_m, i_m, n_m = targets.cast_normals(o, d)
        t_b, i_b, n_b = _ray_boxes(o, d, boxes)
        use_box = t_b < t_m
        th = np.where(use_box, t_b, t_m)
        nrm = np.where(use_box[:, None], n_b, n_m)
        ok = np.isfinite(th)
        dist[active] += np.where(ok, th, np.inf)
        g = np.where(use_box, n_mesh + i_b, i_m)
        hit[active] = np.where(ok, g, -1)
        cosine[active] = np.abs((nrm * d).sum(axis=1))
        transparent = np.where(
            use_box,
            box_tr[np.clip(i_b, 0, None)] if len(boxes) else False,
            targets.transparent[np.clip(i_m, 0, None)] if n_mesh else False,
        )
        through = ok & transparent & (rng.random(len(active)) < glass_transmission)
        if not through.any():
            break
        nxt = active[through]
        origin[nxt] = origin[nxt] + dirs[nxt] * (th[through, None] + step_m)
        dist[nxt] += step_m
        active = nxt
    return RayCast(range_m=dist, target=hit, cosine=cosine)


class ReturnModel(Protocol):
    """What :func:`select_returns` reads from a LiDAR config (:class:`LidarConfig`, the
    synthetic scanner's ``SimConfig``): ranges [m] and noise."""

    @property
    def range_noise_m(self) -> float: ...
    @property
    def dropout(self) -> float: ...
    @property
    def max_range_m(self) -> float: ...
    @property
    def min_range_m(self) -> float: ...


def select_returns(
    rays: RayCast,
    rng: np.random.Generator,
    cfg: ReturnModel,
    *,
    min_cosine: float = MIN_COSINE,
) -> tuple[npt.NDArray[np.bool_], F64]:
    """The rays that return a point, and every ray's noisy range [m].

    Range noise (1 sigma ``cfg.range_noise_m`` [m]) is drawn for every ray, then dropout
    (``cfg.dropout``); a ray returns when it hit something in ``[cfg.min_range_m,
    cfg.max_range_m)`` [m], at an incidence cosine above ``min_cosine``, and was not
    dropped. The others are missing points.
    """
    n = len(rays.range_m)
    noisy: F64 = rays.range_m + rng.normal(0.0, cfg.range_noise_m, n)
    keep = (
        (rays.target >= 0)
        & (rays.range_m < cfg.max_range_m)
        & (rays.cosine > min_cosine)
        & (rng.random(n) >= cfg.dropout)
    )
    if cfg.min_range_m > 0:
        keep &= rays.range_m >= cfg.min_range_m
    return keep, noisy


def return_intensity(
    reflectivity: F64, rays: RayCast, keep: npt.NDArray[np.bool_], rng: np.random.Generator
) -> F64:
    """Intensity in [0, 1] of the kept returns: target ``reflectivity`` x (0.3 + 0.7 cos) + noise."""
    raw = reflectivity[rays.target[keep]] * (0.3 + 0.7 * rays.cosine[keep])
    out: F64 = np.clip(raw + rng.normal(0, 0.02, int(keep.sum())), 0.0, 1.0)
    return out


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
    rays = cast_rays(
        targets,
        np.broadcast_to(origin, (n, 3)),
        dirs,
        rng,
        glass_transmission=cfg.glass_transmission,
        boxes=boxes,
    )
    keep, noisy = select_returns(rays, rng, cfg)
    r = noisy[keep]
    pts = origin[None, :] + dirs[keep] * r[:, None]
    return LidarScan(
        points=pts.astype(np.float32),
        range_m=r.astype(np.float32),
        ring=rc[keep, 0].astype(np.int16),
        column=rc[keep, 1].astype(np.int16),
        target=rays.target[keep].astype(np.int32),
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
