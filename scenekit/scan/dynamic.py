"""Removal of points on moving objects: free-space carving with visibility votes on a voxel grid.

A point ``p`` of scan ``i`` lies on something that moved when other scans looked *through*
its place: the rays from their sensor origins pass through ``p``'s voxel and end clearly
beyond it. Every voxel holding points counts

- ``occupied`` = the number of distinct scans with a return inside it, and
- ``free`` = the number of distinct scans *with no return inside it* whose ray crosses it
  and ends at least ``margin_m`` further on and more than one voxel off the surface it ends
  on (along that surface's normal, so a ray grazing a floor does not free the floor).

A voxel is dynamic when ``free >= min_votes`` and ``free >= free_ratio * occupied``: a static
wall is hit by nearly every scan that sees it (large ``occupied``), a box that was there for
one or two scans and was looked through by many others is not. Rays are sampled every
``step_m`` along their length (vectorised numpy), so the cost is bounded by
``max_rays * (mean range / step_m)`` samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from scenekit.scan.geometry import F64

__all__ = ["DynamicVotes", "dynamic_points"]

_CHUNK_SAMPLES = 4_000_000


@dataclass
class DynamicVotes:
    """Result of :func:`dynamic_points`: the mask and the vote counts behind it."""

    dynamic: npt.NDArray[np.bool_]  # (N,) True = on a moving object
    voxels: int  # voxels holding points
    dynamic_voxels: int  # voxels judged dynamic
    rays: int  # rays traced
    samples: int  # ray samples looked up in the grid


def dynamic_points(
    points: F64,
    origins: F64,
    scan_id: npt.NDArray[np.integer],
    *,
    voxel_m: float = 0.1,
    min_votes: int = 2,
    free_ratio: float = 2.0,
    margin_m: float = 0.25,
    step_m: float | None = None,
    max_rays: int = 300_000,
    seed: int = 0,
) -> DynamicVotes:
    """Flag points whose voxel other scans saw through (moving objects).

    Args:
        points: (N, 3) points in the world frame [m].
        origins: (S, 3) sensor position of each scan in the world frame [m].
        scan_id: (N,) scan index of each point (into ``origins``).
        voxel_m: voxel edge of the vote grid [m].
        min_votes: least number of other scans that must see through a voxel.
        free_ratio: free votes needed per occupied vote (distinct scans each).
        margin_m: a ray frees a voxel only if it ends at least this much further [m].
        step_m: sampling step along each ray [m]; default ``voxel_m / 2``.
        max_rays: at most this many rays are traced (a seeded random subset) [count].
        seed: seed of the ray subset.

    Returns:
        :class:`DynamicVotes`; ``dynamic`` is the per-point mask.
    """
    n = len(points)
    n_scans = len(origins)
    if n == 0 or n_scans < 2:
        return DynamicVotes(np.zeros(n, dtype=bool), 0, 0, 0, 0)
    step = float(step_m) if step_m is not None else voxel_m / 2.0
    sid = np.asarray(scan_id, dtype=np.int64)
    keys = np.floor(points / voxel_m).astype(np.int64)
    lo = keys.min(axis=0)
    size = keys.max(axis=0) - lo + 1

    def encode(k: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
        c = k - lo
        out: npt.NDArray[np.int64] = c[:, 0] + size[0] * (c[:, 1] + size[1] * c[:, 2])
        return out

    occ_keys, point_vox = np.unique(encode(keys), return_inverse=True)
    point_vox = point_vox.reshape(-1)
    m = len(occ_keys)
    occ_pairs = np.unique(point_vox * n_scans + sid)
    occupied = np.bincount(occ_pairs // n_scans, minlength=m)

    rng = np.random.default_rng(seed)
    rays = np.arange(n) if n <= max_rays else np.sort(rng.choice(n, max_rays, replace=False))
    o_all = origins[sid[rays]]
    vec = points[rays] - o_all
    rng_m = np.linalg.norm(vec, axis=1)
    n_steps = np.maximum(np.floor((rng_m - margin_m) / step).astype(np.int64), 0)
    unit = vec / np.maximum(rng_m, 1e-12)[:, None]
    normal = _normals(points[rays], 2.5 * voxel_m)
    free_pairs: list[npt.NDArray[np.int64]] = []
    samples = 0
    cum = np.cumsum(n_steps)
    start = 0
    while start < len(rays):
        base = cum[start - 1] if start else 0
        stop = int(np.searchsorted(cum, base + _CHUNK_SAMPLES, side="right"))
        stop = max(stop, start + 1)
        ns = n_steps[start:stop]
        total = int(ns.sum())
        if total:
            ray = np.repeat(np.arange(start, stop), ns)
            first = np.repeat(np.cumsum(ns) - ns, ns)
            t = (np.arange(total) - first + 1) * step
            pos = o_all[ray] + unit[ray] * t[:, None]
            k = np.floor(pos / voxel_m).astype(np.int64)
            # "clearly beyond": off the surface the ray ends on, along its normal (a ray
            # grazing a floor or wall does not free the voxels of that same surface)
            off = np.abs(np.einsum("ij,ij->i", normal[ray], points[rays[ray]] - pos))
            inside = np.all((k >= lo) & (k < lo + size), axis=1) & (off > voxel_m)
            code = encode(k[inside])
            idx = np.minimum(np.searchsorted(occ_keys, code), m - 1)
            hit = occ_keys[idx] == code
            scans_hit = sid[rays[ray[inside][hit]]]
            free_pairs.append(np.unique(idx[hit] * n_scans + scans_hit))
            samples += total
        start = stop
    if free_pairs:
        pairs = np.unique(np.concatenate(free_pairs))
        # a scan with a return in the voxel votes occupied only (glass, edges of openings)
        pairs = pairs[~np.isin(pairs, occ_pairs, assume_unique=True)]
        free = np.bincount(pairs // n_scans, minlength=m)
    else:
        free = np.zeros(m, dtype=np.int64)
    dyn_vox = (free >= min_votes) & (free >= free_ratio * occupied)
    return DynamicVotes(
        dynamic=dyn_vox[point_vox],
        voxels=m,
        dynamic_voxels=int(dyn_vox.sum()),
        rays=len(rays),
        samples=samples,
    )


def _normals(points: F64, radius_m: float) -> F64:
    """Unit surface normals (unoriented) of ``points`` from their neighbours within ``radius_m``."""
    from scenekit.o3d import import_open3d

    o3d = import_open3d()
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=radius_m, max_nn=24))
    out: F64 = np.asarray(pcd.normals, dtype=np.float64)
    return out
