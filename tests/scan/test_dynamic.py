"""Removal of points on moving objects: a box moves through a room between scans."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from scenekit.scan.align import GlobalCloud
from scenekit.scan.config import CleanConfig
from scenekit.scan.dynamic import dynamic_points
from scenekit.scan.reconstruct import remove_dynamic

F64 = npt.NDArray[np.float64]


def _moving_box_scans(
    n_scans: int = 16, seed: int = 0
) -> tuple[F64, F64, npt.NDArray[np.int64], npt.NDArray[np.bool_]]:
    """An 8 x 6 x 3 m room, a sensor at 1 m walking along y = 1.5 m, a 0.6 x 0.6 x 0.8 m box
    moving the other way along y = 4 m; 32 beams over +-30 deg, 0.5 deg azimuth, 1 cm noise.

    Returns (points, sensor origins, scan id, on-box mask) in the world frame [m].
    """
    rng = np.random.default_rng(seed)
    lo, hi = np.zeros(3), np.array([8.0, 6.0, 3.0])
    half = np.array([0.3, 0.3, 0.4])
    el, az = np.meshgrid(
        np.radians(np.linspace(-30, 30, 32)), np.radians(np.arange(0, 360, 0.5)), indexing="ij"
    )
    d = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], -1).reshape(-1, 3)
    pts, ids, onbox, org = [], [], [], []
    for k in range(n_scans):
        s = k / (n_scans - 1)
        o = np.array([1 + 6 * s, 1.5, 1.0])
        c = np.array([7 - 6 * s, 4.0, 0.4])
        with np.errstate(divide="ignore", invalid="ignore"):
            t_room = np.where(d > 0, (hi - o) / d, (lo - o) / d)
            t_room = np.where(np.isfinite(t_room), t_room, np.inf).min(axis=1)
            t1, t2 = (c - half - o) / d, (c + half - o) / d
            tmin = np.nanmax(np.minimum(t1, t2), axis=1)
            tmax = np.nanmin(np.maximum(t1, t2), axis=1)
        hit = (tmax >= tmin) & (tmin > 0) & (tmin < t_room)
        t = np.where(hit, tmin, t_room) + rng.normal(0, 0.01, len(d))
        pts.append(o + d * t[:, None])
        ids.append(np.full(len(d), k))
        onbox.append(hit)
        org.append(o)
    return np.concatenate(pts), np.array(org), np.concatenate(ids), np.concatenate(onbox)


def test_moving_box_removed_walls_kept() -> None:
    p, o, sid, box = _moving_box_scans()
    votes = dynamic_points(p, o, sid, voxel_m=0.1, min_votes=2)
    dyn = votes.dynamic
    above_floor_voxel = box & (p[:, 2] > 0.1)
    # the box's lowest 10 cm shares voxels with the floor (seen by every scan): kept
    assert dyn[above_floor_voxel].mean() >= 0.99
    assert dyn[box].mean() >= 0.85
    walls = ~box & (p[:, 2] > 0.1) & (p[:, 2] < 2.9)
    assert 1.0 - dyn[walls].mean() >= 0.99
    assert 1.0 - dyn[~box].mean() >= 0.99


def test_remove_dynamic_on_global_cloud() -> None:
    p, o, sid, box = _moving_box_scans(n_scans=8)
    cloud = GlobalCloud(points=p, origins=o, scan_id=sid.astype(np.int32))
    out, removed = remove_dynamic(cloud, CleanConfig(remove_dynamic=True))
    assert removed == len(p) - len(out.points) > 0.8 * box.sum()
    assert len(out.scan_id) == len(out.points)
    # one scan only: nothing to compare with, nothing removed
    one = GlobalCloud(
        points=p[sid == 0], origins=o[:1], scan_id=np.zeros((sid == 0).sum(), np.int32)
    )
    assert remove_dynamic(one, CleanConfig())[1] == 0
