"""A window found short by voting grows to the pane seen in it (hand-made points)."""

from __future__ import annotations

import numpy as np

from scenekit.scan.geometry import Rect
from scenekit.scan.panes import grown_to_pane

THICK = 0.26
WINDOW = Rect(2.0, 3.2, 0.95, 2.25)  # (u, z) [m]
NEXT = Rect(3.5, 4.7, 0.95, 2.25)  # the next window, past a 0.3 m pier
BOUNDS = Rect(0.05, 7.95, 0.15, 3.0)


def _returns(panes: list[Rect], step: float = 0.05) -> tuple[np.ndarray, ...]:
    """(u, z, depth) of a wall's seen face (depth +0.13, openings cut out) and of the panes
    set mid-wall (depth 0) in ``panes``, sparse as high up and far away, with 5 mm noise."""
    rng = np.random.default_rng(1)
    u, z = np.meshgrid(np.arange(0.0, 8.0, step), np.arange(0.0, 3.0, step))
    u, z = u.ravel(), z.ravel()
    inside = np.zeros(u.size, dtype=bool)
    for r in panes:
        inside |= (u > r.u0) & (u < r.u1) & (z > r.z0) & (z < r.z1)
    depth = np.where(inside, 0.0, 0.5 * THICK)
    keep = rng.random(u.size) < 0.5  # the pane returns every other ray
    depth = depth + rng.normal(0.0, 0.005, u.size)
    return u[keep], z[keep], depth[keep]


def test_a_window_found_short_grows_to_its_pane() -> None:
    u, z, d = _returns([WINDOW, NEXT])
    short = Rect(2.3, 3.2, 0.95, 1.8)  # its head 45 cm low, one side 30 cm short
    r = grown_to_pane(short, u, z, d, THICK, BOUNDS)
    assert abs(r.u0 - WINDOW.u0) < 0.06 and abs(r.z1 - WINDOW.z1) < 0.06, r
    assert r.u1 < NEXT.u0  # not across the pier into the next window
    assert r.z0 == short.z0  # never shrunk


def test_without_a_pane_the_window_stays() -> None:
    u, z, d = _returns([])
    short = Rect(2.3, 3.2, 0.95, 1.8)
    assert grown_to_pane(short, u, z, d, THICK, BOUNDS) == short


def test_a_curtain_does_not_take_the_window_below_its_sill() -> None:
    # a curtain in an open window's niche, flat 5 cm behind the seen face, hangs on to 0.4 m;
    # under the sill the wall's face was seen, so the window stops at the sill
    u, z, d = _returns([WINDOW])
    open_ = np.abs(d) > 0.03  # no glass: an open window, its curtain drawn
    u, z, d = u[open_], z[open_], d[open_]
    rng = np.random.default_rng(2)
    cu, cz = rng.uniform(WINDOW.u0, WINDOW.u1, 400), rng.uniform(0.4, WINDOW.z1, 400)
    u, z = np.concatenate([u, cu]), np.concatenate([z, cz])
    d = np.concatenate([d, np.full(cu.size, 0.08) + rng.normal(0.0, 0.004, cu.size)])
    found = Rect(2.2, 3.0, 1.2, 2.1)  # found by voting, inside the window
    r = grown_to_pane(found, u, z, d, THICK, BOUNDS)
    assert r.z0 > WINDOW.z0 - 0.06, r
