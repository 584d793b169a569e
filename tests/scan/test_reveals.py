"""A wall seen from one side takes its thickness from its openings' jambs (hand-made points)."""

from __future__ import annotations

import numpy as np

from scenekit.scan.config import StructureConfig
from scenekit.scan.geometry import Rect
from scenekit.scan.reveals import reveal_depth, seen_side
from scenekit.scan.structure import WallModel, _thicken_from_reveals

THICK = 0.28  # the true wall: seen face on x = 5, far face on x = 5.28, viewers at x < 5
WINDOW = Rect(3.0, 3.8, 0.9, 2.1)  # (u = y, z) [m]
DOOR = Rect(1.0, 1.9, 0.0, 2.05)


def _jamb(y: float, depth: float, z0: float, z1: float) -> np.ndarray:
    """Returns on an opening's side at ``y``, from the seen face ``depth`` [m] into the wall."""
    x, z = np.meshgrid(np.arange(0.0, depth + 1e-9, 0.02), np.arange(z0 + 0.05, z1 - 0.05, 0.05))
    return np.column_stack([5.0 + x.ravel(), np.full(x.size, y), z.ravel()])


def _wall(jambs: list[np.ndarray]) -> np.ndarray:
    """The seen face (y 0-5, z 0-2.5, openings cut out) plus ``jambs``, with 3 mm of noise."""
    y, z = np.meshgrid(np.arange(0.0, 5.0, 0.04), np.arange(0.0, 2.5, 0.04))
    y, z = y.ravel(), z.ravel()
    cut = np.zeros(y.size, dtype=bool)
    for r in (WINDOW, DOOR):
        cut |= (y > r.u0) & (y < r.u1) & (z > r.z0) & (z < r.z1)
    face = np.column_stack([np.full(int((~cut).sum()), 5.0), y[~cut], z[~cut]])
    pts = np.vstack([face, *jambs])
    return pts + np.random.default_rng(0).normal(0.0, 0.003, pts.shape)


def _one_sided() -> WallModel:
    """The wall as its seen face makes it: default 0.2 m, its centre 0.1 m behind the face
    (its normal +x, away from the viewers: u runs along +y)."""
    return WallModel(
        normal=np.array([1.0, 0.0, 0.0]),
        offset=5.0 + 0.1,
        u0=0.0,
        u1=5.0,
        thickness=0.2,
        both_faces=False,
        openings=[("window", WINDOW), ("door", DOOR)],
    )


def _thicken(w: WallModel, pts: np.ndarray) -> None:
    """What reconstruction does to a wall seen from one side: find that side, then thicken."""
    _thicken_from_reveals(
        w, seen_side(w.normal, w.offset, w.thickness, pts), pts, StructureConfig()
    )


def test_the_shell_is_as_thick_as_its_deepest_jamb() -> None:
    # the window's pane stands mid-wall and hides the outer half of its jambs; the doorway's
    # jambs run through the whole wall
    pts = _wall(
        [
            _jamb(WINDOW.u0, 0.14, WINDOW.z0, WINDOW.z1),
            _jamb(WINDOW.u1, 0.14, WINDOW.z0, WINDOW.z1),
            _jamb(DOOR.u0, THICK, DOOR.z0, DOOR.z1),
            _jamb(DOOR.u1, 0.2, DOOR.z0, DOOR.z1),  # seen at a grazing angle: in part
        ]
    )
    w = _one_sided()
    _thicken(w, pts)
    assert w.thickness_from_reveals
    assert abs(w.thickness - THICK) < 0.015, w.thickness
    # the seen face stays where it was seen; the centre moves behind it
    assert abs(w.offset - (5.0 + 0.5 * w.thickness)) < 1e-9


def test_shallow_reveals_leave_the_default() -> None:
    # the jambs seen only up to a pane 12 cm in: a lower bound under the default says nothing
    pts = _wall([_jamb(r, 0.12, WINDOW.z0, WINDOW.z1) for r in (WINDOW.u0, WINDOW.u1)])
    w = _one_sided()
    _thicken(w, pts)
    assert not w.thickness_from_reveals and w.thickness == 0.2 and w.offset == 5.1


def test_something_behind_an_opening_is_not_the_wall() -> None:
    # returns up to 0.42 m in at a jamb (a post just outside): deeper than a wall can be
    deep = _jamb(DOOR.u0, 0.42, DOOR.z0, DOOR.z1)
    pts = _wall([deep, _jamb(WINDOW.u0, 0.24, WINDOW.z0, WINDOW.z1)])
    cfg = StructureConfig()
    assert cfg.max_wall_thickness_m < 0.4
    n = np.array([1.0, 0.0, 0.0])
    assert seen_side(n, 5.1, 0.2, pts) == -1.0  # the face at 5.1 - 0.1 m
    depth = reveal_depth(n, 5.0, -1.0, np.array([0.0, 1.0, 0.0]), [WINDOW, DOOR], pts, cfg)
    assert depth is not None and abs(depth - 0.24) < 0.015, depth


def test_a_jamb_with_few_returns_is_not_measured() -> None:
    sparse = _jamb(DOOR.u0, THICK, DOOR.z0, DOOR.z1)[::70]
    assert len(sparse[sparse[:, 0] > 5.03]) < 10
    w = _one_sided()
    _thicken(w, _wall([sparse]))
    assert not w.thickness_from_reveals and w.thickness == 0.2
