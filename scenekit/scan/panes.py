"""A window's extent from its pane: the flat returns inside the wall's slab.

Visibility voting finds a window where most rays crossing a cell pass it. A pane set into
the wall returns some of the rays (glass at near-normal incidence, its frame), and where
few rays reach (high up, far away) a cell then does not read open: a window's head or one
side was found 10-50 cm short. The pane's own returns do not need many rays: they lie
inside the slab, at one depth, and stop where the window does. :func:`grown_to_pane` grows
an opening found by voting to the pane seen in it, never shrinks it, and never past the
wall's face: a curtain or a blind hanging in a window's niche is flat too, and reaches
below the sill, where the face of the wall under the window was seen.
"""

from __future__ import annotations

import numpy as np

from scenekit.scan.geometry import F64, FACE_CLEAR_M, Rect

__all__ = ["grown_to_pane"]

PANE_BAND_M = 0.02  # a pane is flat: its returns within this of its median depth [m]
MIN_PANE = 20  # pane returns needed inside the opening to trust its depth
STOP = 2  # face returns beyond an edge that stop its growth (one may be a stray)
MAX_GAP_M = 0.15  # a pane's returns leave no gap wider than this along it [m]
INSET = 0.1  # look for the pane's edges this share of the opening away from its sides


def _run_end(values: F64, faces: F64, start: float, side: int, limit: float) -> float:
    """How far past ``start`` [m] the pane's ``values`` [m] run on, towards ``side`` (+1/-1),
    with no gap over ``MAX_GAP_M``, not past ``limit`` nor the ``STOP``-th of the wall face's
    returns ``faces`` [m] beyond ``start``; ``start`` when none lie beyond it."""
    ahead = np.sort(side * (faces - start))
    ahead = ahead[ahead > 0]
    if len(ahead) >= STOP:
        stop = start + side * float(ahead[STOP - 1])
        limit = min(limit, stop) if side > 0 else max(limit, stop)
    if side > 0:
        beyond = np.sort(values[(values > start) & (values <= limit)])
        steps = np.diff(np.concatenate([[start], beyond]))
    else:
        beyond = np.sort(values[(values < start) & (values >= limit)])[::-1]
        steps = -np.diff(np.concatenate([[start], beyond]))
    if not len(beyond):
        return start
    cut = np.nonzero(steps > MAX_GAP_M)[0]
    run = beyond[: cut[0]] if len(cut) else beyond
    return float(run[-1]) if len(run) else start


def grown_to_pane(rect: Rect, u: F64, z: F64, depth: F64, thickness: float, bounds: Rect) -> Rect:
    """``rect`` (wall u, z) [m] grown to the pane seen in it, within ``bounds``.

    ``u``, ``z``, ``depth`` are the returns in the wall's slab [m] (``depth`` from its centre
    plane), ``thickness`` its thickness [m]. The pane is the flat layer of the returns
    inside the slab in the middle of ``rect``; ``rect`` is unchanged when there is none.
    """
    inner = np.abs(depth) < 0.5 * thickness - FACE_CLEAR_M
    du, dz = INSET * (rect.u1 - rect.u0), INSET * (rect.z1 - rect.z0)
    cols = (u > rect.u0 + du) & (u < rect.u1 - du)
    rows = (z > rect.z0 + dz) & (z < rect.z1 - dz)
    core = inner & cols & rows
    if int(core.sum()) < MIN_PANE:
        return rect
    pane = inner & (np.abs(depth - float(np.median(depth[core]))) < PANE_BAND_M)
    if int((pane & core).sum()) < MIN_PANE:
        return rect
    face = np.abs(np.abs(depth) - 0.5 * thickness) < FACE_CLEAR_M
    across, along = pane & rows, pane & cols
    return Rect(
        _run_end(u[across], u[face & rows], rect.u0, -1, bounds.u0),
        _run_end(u[across], u[face & rows], rect.u1, +1, bounds.u1),
        _run_end(z[along], z[face & cols], rect.z0, -1, bounds.z0),
        _run_end(z[along], z[face & cols], rect.z1, +1, bounds.z1),
    )
