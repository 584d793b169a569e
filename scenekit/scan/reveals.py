"""A wall's thickness from the reveals of its openings, when only one of its faces was seen.

The building's shell is seen from inside only, so there is no second face to measure it
against, and it used to get ``default_wall_thickness_m`` whatever it was (0.2 m for shells
of 0.2-0.3 m: 10 cm of concrete is about 9 dB at 3.5 GHz). Its windows and doorways show
its depth: an opening's jambs run from the seen face through the wall, and the LiDAR sees
the jamb on the far side of the opening through it. :func:`reveal_depth` measures, for each
jamb of each opening, how deep into the wall its returns reach (the 98th percentile of
their depth behind the seen face), and takes the deepest jamb.

That depth is a lower bound: a window's frame or pane may hide the outer part of its jambs
(the pane in the middle of a 0.26 m wall stops them at 0.14 m), and a jamb seen at a
grazing angle is seen only in part. So a reveal only ever makes a wall *thicker* than the
default; shallower reveals leave the default. On the 225 one-sided walls with openings of
the 40 runs of ``bench/generalise.py --quick``, the deepest jamb was within 3 cm of the
true thickness on 80 % of them (the default on 40 %), and never more than 4 cm over it.
"""

from __future__ import annotations

import numpy as np

from scenekit.scan.config import StructureConfig
from scenekit.scan.geometry import F64, FACE_CLEAR_M, Rect

__all__ = ["reveal_depth", "seen_side"]

EDGE_M = 0.06  # a jamb's returns lie within this of the opening's edge, along the wall [m]
INSET_M = 0.1  # ... and this far inside its bottom and top (away from the sill, the lintel) [m]
MIN_RETURNS = 10  # returns a jamb needs behind the seen face to be measured


def seen_side(normal: F64, offset: float, thickness: float, points: F64) -> float:
    """+1.0 when the wall's face at ``offset + thickness/2`` (along ``normal``) is the one
    with more returns on it, else -1.0 (``points`` (N,3) [m])."""
    d = points @ normal - offset
    plus = int(np.sum(np.abs(d - 0.5 * thickness) < FACE_CLEAR_M))
    minus = int(np.sum(np.abs(d + 0.5 * thickness) < FACE_CLEAR_M))
    return 1.0 if plus >= minus else -1.0


def reveal_depth(
    normal: F64,
    face: float,
    side: float,
    direction: F64,
    openings: list[Rect],
    points: F64,
    cfg: StructureConfig,
) -> float | None:
    """How deep the openings' jambs reach behind the wall's seen face [m]: the deepest of
    the jambs with ``MIN_RETURNS`` returns or more, each the 98th percentile of their depth;
    None when none was measured. A jamb's returns lie within ``EDGE_M`` of the opening's
    edge, ``INSET_M`` inside its bottom and top, and over ``FACE_CLEAR_M`` behind the seen face.

    The seen face is the plane ``normal . p = face``, its viewers on the ``side`` (+1/-1) of
    it that ``normal`` points to; ``openings`` are the wall's windows and open doorways in
    its (u along ``direction``, z) frame [m]; ``points`` (N,3) the cleaned cloud [m]. Jambs
    deeper than ``cfg.max_wall_thickness_m`` are left out (something behind the opening,
    not the wall).
    """
    depth = side * (face - points @ normal)  # 0 on the seen face, positive into the wall
    limit = cfg.max_wall_thickness_m
    slab = (depth > FACE_CLEAR_M) & (depth < limit + 0.1)
    if not slab.any():
        return None
    u = points[slab] @ direction
    z = points[slab, 2]
    depth = depth[slab]
    best: float | None = None
    for r in openings:
        rows = (z > r.z0 + INSET_M) & (z < r.z1 - INSET_M)
        for edge in (r.u0, r.u1):
            jamb = rows & (np.abs(u - edge) < EDGE_M)
            if int(jamb.sum()) < MIN_RETURNS:
                continue
            reach = float(np.percentile(depth[jamb], 98))
            if reach <= limit and (best is None or reach > best):
                best = reach
    return best
