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
import numpy.typing as npt
from scipy import ndimage

from scenekit.scan.config import StructureConfig
from scenekit.scan.geometry import F64, FACE_CLEAR_M, Rect

__all__ = ["closed_doors"]

MIN_WIDTH_M = 0.6
MAX_WIDTH_M = 1.5
SIDE_M = 0.4  # the wall face is looked for this far beside a leaf [m]
MIN_BESIDE = 20  # face returns needed there
MAX_HEIGHT_M = 2.6  # taller: a pane in a tall window, not a door leaf [m]
LEAF_BAND_M = 0.025  # a leaf is flat: its returns within this of their median depth [m]
LEAF_SHARE = 0.3  # ... at least this share of the region's returns


def _face_depth(depth: F64, model: float, reach_m: float = 0.06, bin_m: float = 0.01) -> float:
    """Where a wall face's returns are [m, along the normal from the centre plane]: the
    median of those within 1.5 bins of the densest ``bin_m`` bin within ``reach_m`` of the
    ``model`` depth (half the wall's thickness, signed); ``model`` when fewer than 30 are
    there.

    A leaf must lie inside the slab between the faces the scan saw, not the model's: a
    centre plane 1.8 cm off the middle of its faces put one face's returns into the model
    slab, and the leaf's region ran on along the wall.
    """
    near = depth[np.abs(depth - model) <= reach_m]
    if len(near) < 30:
        return model
    counts, edges = np.histogram(
        near, bins=np.arange(model - reach_m, model + reach_m + 1e-9, bin_m)
    )
    k = int(np.argmax(counts))
    peak = 0.5 * (edges[k] + edges[k + 1])
    return float(np.median(near[np.abs(near - peak) <= 1.5 * bin_m]))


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
    seen_side: float | None = None,
) -> list[Rect]:
    """Door rectangles (wall u, z) [m] of leaves recessed into a wall.

    The wall is ``normal . p = offset`` (centre plane), ``span`` (u0, u1) along
    ``direction``, ``thickness`` [m]; ``cloud`` (N,3) the returns [m]; ``taken`` the openings
    already found (a doorway's reveal is not a door); ``seen_side`` (+1/-1 along ``normal``)
    the side of its one face seen, for a wall seen from one side only (None: both seen).
    """
    depth = cloud @ normal - offset
    u = cloud @ direction
    along = (u > span[0]) & (u < span[1]) & (cloud[:, 2] > floor_z + 0.05)
    back, front = (_face_depth(depth[along], s * 0.5 * thickness) for s in (-1.0, 1.0))
    if front - back < 2 * FACE_CLEAR_M + 0.01:
        return []
    inside = (depth > back + FACE_CLEAR_M) & (depth < front - FACE_CLEAR_M)
    sel = inside & along & (cloud[:, 2] < top_z)
    if int(sel.sum()) < 30:
        return []
    g = cfg.grid_m
    pu, pz, pd = u[sel], cloud[sel, 2], depth[sel]
    nu = max(1, int(np.ceil((span[1] - span[0]) / g)))
    nz = max(1, int(np.ceil((top_z - floor_z) / g)))
    iu = np.clip(((pu - span[0]) / g).astype(np.int64), 0, nu - 1)
    iz = np.clip(((pz - floor_z) / g).astype(np.int64), 0, nz - 1)
    counts = np.bincount(iu * nz + iz, minlength=nu * nz).reshape(nu, nz)
    on_face = ((depth <= back + FACE_CLEAR_M) & (depth >= back - 0.05)) | (
        (depth >= front - FACE_CLEAR_M) & (depth <= front + 0.05)
    )
    out: list[Rect] = []
    # regions of the cells with a return, then of those with two: a leaf seen high up at a
    # grazing angle has cells of one return, and so has a row of a face's stray returns in
    # the slab, which joins the leaf beside it into a region too wide for a door
    slab, every = (pu, pz, pd, iu, iz), (u, cloud[:, 2], depth, on_face)
    for min_returns in (1, 2):
        occ = ndimage.binary_closing(counts >= min_returns, structure=np.ones((3, 3)))
        labels, _ = ndimage.label(occ)
        found = _leaves(labels, span, floor_z, top_z, g, cfg, slab, every, seen_side)
        out += [
            r for r in found if not any(min(r.u1, t.u1) - max(r.u0, t.u0) > 0 for t in taken + out)
        ]
    return out


def _leaves(
    labels: npt.NDArray[np.int32],
    span: tuple[float, float],
    floor_z: float,
    top_z: float,
    g: float,
    cfg: StructureConfig,
    slab: tuple[F64, F64, F64, npt.NDArray[np.int64], npt.NDArray[np.int64]],
    every: tuple[F64, F64, F64, npt.NDArray[np.bool_]],
    seen_side: float | None,
) -> list[Rect]:
    """The door-shaped regions of ``labels`` (the wall's (u, z) grid of cell size ``g``):
    ``slab`` the (u, z, depth, cell u, cell z) of the returns in the slab, ``every`` the
    (u, z, depth, on a face) of all returns [m]; ``seen_side`` as in :func:`closed_doors`."""
    pu, pz, pd, iu, iz = slab
    u, z, depth, on_face = every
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
        flat = np.abs(pd - np.median(pd[member])) < LEAF_BAND_M
        leaf = member & flat
        if leaf.sum() < LEAF_SHARE * member.sum():  # not flat: a reveal, clutter
            continue
        lo, hi = np.percentile(pu[leaf], [1, 99])
        if not MIN_WIDTH_M <= hi - lo <= MAX_WIDTH_M:
            continue
        # its top from every return on it across its width: high up, seen at a grazing
        # angle through the doorway, a leaf has cells of one return, outside the region
        top = float(np.percentile(pz[flat & (pu >= lo) & (pu <= hi)], 99.5))
        if not cfg.door_min_height_m <= top - floor_z <= MAX_HEIGHT_M:
            continue
        # set back from the wall face beside it (a leaf is recessed; a misplaced wall's own
        # face is not): face returns left or right of it, nearer the viewers
        d_leaf = float(np.median(pd[leaf]))
        beside = (
            on_face
            & (((u > lo - SIDE_M) & (u < lo)) | ((u > hi) & (u < hi + SIDE_M)))
            & (z > floor_z + 0.1)
            & (z < top)
        )
        if seen_side is not None:
            # seen from one side, the face beside it is that side's: its centre is a guess
            # (a thickness from the reveals put a leaf hung mid-wall 1 cm behind it)
            beside &= np.sign(depth) == seen_side
        elif abs(d_leaf) > 0.005:  # off-centre: the face on the leaf's side (centred: either)
            beside &= np.sign(depth) == np.sign(d_leaf)
        if int(beside.sum()) < MIN_BESIDE:
            continue
        # the wall face above the leaf bounds its top: halfway to its lowest return there
        inset = 0.1 * (hi - lo)
        above = on_face & (u > lo + inset) & (u < hi - inset) & (z > top) & (z < top + 0.5)
        if above.any():
            top = 0.5 * (top + float(z[above].min()))
        out.append(Rect(float(lo), float(hi), floor_z, float(min(top_z, top))))
    return out
