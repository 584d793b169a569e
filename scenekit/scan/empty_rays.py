"""Rays that were cast and came back empty: the evidence for windows with nothing behind them.

A spinning LiDAR fires a fixed pattern (rings x azimuth steps) every turn. Where a ray
returns nothing (glass with open land or sky behind it, an open door to the outside), a
driver simply has no point; in an *organised* scan (``bundle.toml`` ``[sensor] organised =
true``, each point carrying its ``ring`` and ``azimuth_index``) the missing ones can be
listed. Each becomes a ray from the sensor to ``max_range_m`` along its beam: to the opening
test it is a ray that crossed the wall plane and ended beyond it, which is what a window
with nothing behind it looks like, and what visibility voting on returns alone never sees.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from scenekit.scan.bundle import Scan
from scenekit.scan.geometry import F64

__all__ = ["empty_rays"]


def empty_rays(
    sensor: dict[str, Any],
    sensor_poses: F64,
    scans: Sequence[Scan],
    *,
    max_rays: int,
    seed: int = 0,
) -> tuple[F64, F64] | None:
    """(origins, far ends) [m] of up to ``max_rays`` rays without a return, world frame.

    ``sensor`` is the bundle's ``[sensor]`` table (beams, azimuth_steps, fov_down_deg,
    fov_up_deg, max_range_m, organised); ``sensor_poses`` (K, 4, 4) sensor -> world, one per
    scan. None when the scans are not organised (no way to tell a missing ray).
    """
    from scenekit.sensors.lidar import beam_pattern

    if not sensor.get("organised"):
        return None
    try:
        beams = int(sensor["beams"])
        steps = int(sensor["azimuth_steps"])
        fov = (float(sensor["fov_down_deg"]), float(sensor["fov_up_deg"]))
        reach = float(sensor.get("max_range_m", 30.0))
    except (KeyError, TypeError, ValueError):
        return None
    if beams < 1 or steps < 1 or beams * steps > 4_000_000 or not np.isfinite(reach):
        return None
    dirs, _ = beam_pattern(beams, steps, fov)
    total = beams * steps
    origins: list[F64] = []
    ends: list[F64] = []
    for k, scan in enumerate(scans):
        if scan.ring is None or scan.azimuth_index is None:
            return None
        flat = scan.ring.astype(np.int64) * steps + scan.azimuth_index.astype(np.int64)
        hit = np.zeros(total, dtype=bool)
        hit[flat[(flat >= 0) & (flat < total)]] = True
        missing = np.flatnonzero(~hit)
        if len(missing) == 0:
            continue
        r, t = sensor_poses[k, :3, :3], sensor_poses[k, :3, 3]
        world = dirs[missing] @ r.T
        origins.append(np.broadcast_to(t, world.shape))
        ends.append(t + reach * world)
    if not origins:
        return None
    o = np.concatenate(origins)
    e = np.concatenate(ends)
    if len(o) > max_rays:
        keep = np.sort(np.random.default_rng(seed).choice(len(o), size=max_rays, replace=False))
        o, e = o[keep], e[keep]
    return np.ascontiguousarray(o), np.ascontiguousarray(e)
