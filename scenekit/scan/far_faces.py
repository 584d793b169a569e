"""A wall's other face: the plane a plausible thickness behind a face, seen from beyond it.

The iterative RANSAC search takes the largest planes first and stops when what is left looks
like clutter. A partition's room side, seen only from inside a small room (a level LiDAR, a
tour that enters the room once), is often still unexplained then, and the wall is measured
from one face: its thickness becomes the 20 cm default and the material rules cannot tell a
10 cm drywall partition from a concrete wall.

:func:`far_faces` looks for those faces where a wall's geometry says they must be: for every
vertical plane found, among the points not yet on a plane, with a normal parallel to it,
between 3 cm and ``max_wall_thickness_m`` behind it (on the side away from the sensor
positions that saw the plane there) and seen from that far side. The densest offset is a
plane of its own when it holds enough points. Nothing is moved: the planes found go through
the same face and wall tests as every other plane.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from scenekit.scan.config import StructureConfig
from scenekit.scan.geometry import F64

__all__ = ["far_faces"]

Plane = tuple[F64, float, npt.NDArray[np.int64]]
MIN_GAP_M = 0.03  # the thinnest wall two faces can bound [m]
BIN_M = 0.01  # offset histogram bin [m]
U_BIN_M = 0.5  # along-wall bins for "which side saw the plane here" [m]


def _viewer_side(plane_pts: F64, plane_views: F64, n: F64, u_axis: F64) -> tuple[float, F64]:
    """(first bin's u, per U_BIN_M bin: +1/-1 the side the plane was seen from, 0 unseen)."""
    u = plane_pts @ u_axis
    u0 = float(u.min())
    bins = np.floor((u - u0) / U_BIN_M).astype(np.int64)
    side = np.zeros(int(bins.max()) + 1)
    np.add.at(side, bins, np.sign((plane_views - plane_pts) @ n))
    return u0, np.sign(side)


def _densest_offset(d: F64, half_width: float) -> tuple[float, int]:
    """(centre [m], count) of the ``2 * half_width`` window holding the most of ``d``."""
    edges = np.arange(float(d.min()), float(d.max()) + 2 * BIN_M, BIN_M)
    counts, _ = np.histogram(d, bins=edges)
    k = max(1, round(half_width / BIN_M))
    window = np.convolve(counts, np.ones(2 * k + 1, dtype=np.int64), mode="same")
    best = int(np.argmax(window))
    return float(edges[best] + 0.5 * BIN_M), int(window[best])


def far_faces(
    points: F64,
    normals: F64,
    remaining: npt.NDArray[np.int64],
    planes: list[Plane],
    view_origins: F64,
    cfg: StructureConfig,
) -> tuple[list[Plane], npt.NDArray[np.int64]]:
    """Planes of the far faces of ``planes``' vertical walls, and the points still left.

    ``points``/``normals``/``view_origins`` (N,3) [m] for the whole cloud; ``remaining`` the
    indices on no plane yet. A far face needs ``cfg.min_plane_points // 3`` points within
    ``cfg.ransac_distance_m`` of one offset.
    """
    sin_v = np.sin(np.radians(cfg.vertical_tol_deg))
    cos_ok = np.cos(np.radians(cfg.normal_tol_deg))
    need = max(10, cfg.min_plane_points // 3)
    found: list[Plane] = []
    left = remaining
    for n, off, idx in planes:
        if abs(n[2]) >= sin_v or len(left) < need:
            continue
        u_axis = np.array([-n[1], n[0], 0.0])
        u0, seen_from = _viewer_side(points[idx], view_origins[idx], n, u_axis)
        p = points[left]
        d = p @ n - off
        u_bin = np.floor((p @ u_axis - u0) / U_BIN_M).astype(np.int64)
        in_range = (u_bin >= 0) & (u_bin < len(seen_from))
        plane_side = np.where(in_range, seen_from[np.clip(u_bin, 0, len(seen_from) - 1)], 0.0)
        own_side = np.sign((view_origins[left] - p) @ n)
        cand = (
            (np.abs(d) >= MIN_GAP_M)
            & (np.abs(d) <= cfg.max_wall_thickness_m)
            & (np.abs(normals[left] @ n) > cos_ok)
            & (plane_side != 0)
            & (np.sign(d) == -plane_side)  # behind the plane, seen from its viewers
            & (own_side == np.sign(d))  # and seen from beyond it
        )
        taken = np.zeros(len(left), dtype=bool)
        for side in (1.0, -1.0):
            sel = cand & (np.sign(d) == side)
            if int(sel.sum()) < need:
                continue
            centre, count = _densest_offset(d[sel], cfg.ransac_distance_m)
            if count < need:
                continue
            members = sel & (np.abs(d - centre) <= cfg.ransac_distance_m)
            idx_new = left[members]
            found.append((n.copy(), float(np.median(points[idx_new] @ n)), idx_new))
            taken |= members
        left = left[~taken]
    return found, left
