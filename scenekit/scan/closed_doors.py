"""Closed doors: a door-sized leaf set back into the wall, seen from the side it is recessed on.

No ray passes a closed door, so visibility voting cannot find it; its geometry can. A leaf
hung in the middle of the wall (a recessed door), or flush with the far face (a flush door
seen from the other room), lies *inside* the wall's slab: its returns are neither on a face
plane nor on a jamb (a jamb's returns span the depth at one ``u``; a leaf's spread along the
wall at one depth). :func:`closed_doors` rasterises those returns on the wall's (u, z) grid
and keeps the regions shaped like a door: standing on the floor, ``door_min_height_m`` tall,
0.6-1.5 m wide, mostly filled, at one depth.

A door flush with the face it is seen from has no such signature; it stays wall (the LiDAR
intensity of wood and concrete differ by less than the noise of an uncalibrated sensor).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from scenekit.scan.config import StructureConfig
from scenekit.scan.geometry import F64, Rect

__all__ = ["closed_doors"]

MIN_WIDTH_M = 0.6
MAX_WIDTH_M = 1.5
SIDE_M = 0.4  # the wall face is looked for this far beside a leaf [m]
MIN_BESIDE = 20  # face returns needed there
MAX_HEIGHT_M = 2.6  # taller: a pane in a tall window, not a door leaf [m]
FACE_CLEAR_M = 0.03  # a leaf return lies this far inside the face planes at least [m]
LEAF_BAND_M = 0.025  # a leaf is flat: its returns within this of their median depth [m]
LEAF_SHARE = 0.3  # ... at least this share of the region's returns


def closed_doors(
    normal: F64,
    offset: float,
    direction: F64,
    span: tuple[float, float],
    thickness: float,
    cloud: F64,
    floor_z: float,
    top_z: float,
    cfg: StructureConfig,
    taken: list[Rect],
) -> list[Rect]:
    """Door rectangles (wall u, z) [m] of leaves recessed into a wall.

    The wall is ``normal . p = offset`` (centre plane), ``span`` (u0, u1) along
    ``direction``, ``thickness`` [m]; ``cloud`` (N,3) the returns [m]; ``taken`` the openings
    already found (a doorway's reveal is not a door).
    """
    inner = 0.5 * thickness - FACE_CLEAR_M
    if inner <= 0.005:
        return []
    depth = cloud @ normal - offset
    u = cloud @ direction
    sel = (
        (np.abs(depth) < inner)
        & (u > span[0])
        & (u < span[1])
        & (cloud[:, 2] > floor_z + 0.05)
        & (cloud[:, 2] < top_z)
    )
    if int(sel.sum()) < 30:
        return []
    g = cfg.grid_m
    pu, pz, pd = u[sel], cloud[sel, 2], depth[sel]
    nu = max(1, int(np.ceil((span[1] - span[0]) / g)))
    nz = max(1, int(np.ceil((top_z - floor_z) / g)))
    iu = np.clip(((pu - span[0]) / g).astype(np.int64), 0, nu - 1)
    iz = np.clip(((pz - floor_z) / g).astype(np.int64), 0, nz - 1)
    occ = np.zeros((nu, nz), dtype=bool)
    occ[iu, iz] = True
    occ = ndimage.binary_closing(occ, structure=np.ones((3, 3)))
    labels, _ = ndimage.label(occ)
    on_face = (np.abs(depth) >= inner) & (np.abs(depth) <= inner + FACE_CLEAR_M + 0.05)
    out: list[Rect] = []
    for k, sl in enumerate(ndimage.find_objects(labels), start=1):
        if sl is None:
            continue
        su, sz = sl
        u0, u1 = span[0] + su.start * g, span[0] + su.stop * g
        z0, z1 = floor_z + sz.start * g, floor_z + sz.stop * g
        width = u1 - u0
        if not MIN_WIDTH_M <= width <= MAX_WIDTH_M:
            continue
        if z0 > floor_z + cfg.door_max_sill_m + g or z1 - floor_z < cfg.door_min_height_m:
            continue
        if float((labels[sl] == k).mean()) < 0.6:
            continue
        member = labels[iu, iz] == k
        leaf = member & (np.abs(pd - np.median(pd[member])) < LEAF_BAND_M)
        if leaf.sum() < LEAF_SHARE * member.sum():  # not flat: a reveal, clutter
            continue
        lo, hi = np.percentile(pu[leaf], [1, 99])
        if not MIN_WIDTH_M <= hi - lo <= MAX_WIDTH_M:
            continue
        top = float(np.percentile(pz[leaf], 99.5))
        if not cfg.door_min_height_m <= top - floor_z <= MAX_HEIGHT_M:
            continue
        # set back from the wall face beside it (a leaf is recessed; a misplaced wall's own
        # face is not): face returns left or right of it, nearer the viewers
        d_leaf = float(np.median(pd[leaf]))
        beside = (
            on_face
            & (((u > lo - SIDE_M) & (u < lo)) | ((u > hi) & (u < hi + SIDE_M)))
            & (cloud[:, 2] > floor_z + 0.1)
            & (cloud[:, 2] < top)
        )
        if abs(d_leaf) > 0.005:  # off-centre: the face on the leaf's side (a centred leaf: either)
            beside &= np.sign(depth) == np.sign(d_leaf)
        if int(beside.sum()) < MIN_BESIDE:
            continue
        # the wall face above the leaf bounds its top: halfway to its lowest return there
        inset = 0.1 * (hi - lo)
        above = (
            on_face
            & (u > lo + inset)
            & (u < hi - inset)
            & (cloud[:, 2] > top)
            & (cloud[:, 2] < top + 0.5)
        )
        if above.any():
            top = 0.5 * (top + float(cloud[above, 2].min()))
        rect = Rect(float(lo), float(hi), floor_z, float(min(top_z, top)))
        if any(min(rect.u1, t.u1) - max(rect.u0, t.u0) > 0 for t in taken):
            continue
        out.append(rect)
    return out
