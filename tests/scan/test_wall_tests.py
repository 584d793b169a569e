"""Wall and clutter decisions on hand-made point sets: what a ray crossed, where a partition
ends, which boxes are one object."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from scenekit.scan.closed_doors import closed_doors
from scenekit.scan.config import StructureConfig
from scenekit.scan.footprint import column_bottoms, seen_through
from scenekit.scan.structure import (
    WallModel,
    _close_corners,
    _Face,
    _merge_doorways,
    _merge_parts,
    _split_at_shell,
    _walls_from_faces,
)


def _partition() -> tuple[np.ndarray, np.ndarray]:
    """Points of a wall face on x = 5 (normal -x, towards a sensor at x = 2), y 0-4, z 0-2.5,
    with an open doorway (y 1.5-2.5, up to 2.05 m) and a window (y 3.0-3.8, z 0.9-2.1)."""
    y, z = np.meshgrid(np.arange(0.0, 4.0, 0.05), np.arange(0.0, 2.5, 0.05))
    y, z = y.ravel(), z.ravel()
    door = (y > 1.5) & (y < 2.5) & (z < 2.05)
    window = (y > 3.0) & (y < 3.8) & (z > 0.9) & (z < 2.1)
    keep = ~door & ~window
    pts = np.column_stack([np.full(keep.sum(), 5.0), y[keep], z[keep]])
    return pts, np.array([-1.0, 0.0, 0.0])


def _face_bounds() -> list[tuple[np.ndarray, float, float, float, float, float, np.ndarray]]:
    pts, n = _partition()
    u = pts @ np.array([-n[1], n[0], 0.0])
    u0, u1 = float(u.min()), float(u.max())
    return [(n, float(n @ pts[0]), u0, u1, 0.0, 2.5, column_bottoms(pts, n, u0))]


def _far_wall(y0: float, y1: float) -> np.ndarray:
    """Points on a wall at x = 9 behind the partition, seen from (2, 2, 0.6) or (2, 3.4, 1.5)."""
    y, z = np.meshgrid(np.linspace(y0, y1, 20), np.linspace(0.2, 1.4, 10))
    return np.column_stack([np.full(y.size, 9.0), y.ravel(), z.ravel()])


def test_a_room_seen_through_its_doorway_is_inside() -> None:
    # the far wall seen through the doorway only: the rays pass under the lintel, where the
    # partition has no point down to the floor, so the far wall is the next room's, not outdoors
    far = _far_wall(1.8, 2.2)
    views = np.tile([2.0, 2.0, 0.6], (len(far), 1))
    assert not seen_through(far, views, _face_bounds())


def test_a_facade_seen_through_a_window_is_outside() -> None:
    # the same far wall seen through the window: the partition stands below its sill, so the
    # rays crossed a wall (glass returns nothing) and the far wall lies outside the building
    far = _far_wall(3.3, 3.5)
    far[:, 2] = np.linspace(1.2, 1.8, len(far))
    views = np.tile([2.0, 3.4, 1.5], (len(far), 1))
    assert seen_through(far, views, _face_bounds())


def _floor(x0: float, x1: float, y0: float, y1: float) -> np.ndarray:
    x, y = np.meshgrid(np.arange(x0, x1, 0.1), np.arange(y0, y1, 0.1))
    return np.column_stack([x.ravel(), y.ravel()])


def _corridor_wall() -> WallModel:
    """The corridor's north wall on y = 2.4 from x = 0 to 9.4, seen from both sides: normal
    -y (towards the corridor), offset -2.4, 15 cm thick."""
    return WallModel(
        normal=np.array([0.0, -1.0, 0.0]), offset=-2.4, u0=0.0, u1=9.4, thickness=0.15,
        both_faces=True,
    )  # fmt: skip


def test_a_partition_running_on_as_the_shell_is_split() -> None:
    # floor south of the wall all along (corridor, then a link); north of it rooms up to
    # x = 7.2, outdoors beyond: the last 2.2 m are the building's shell, a wall of their own
    floor = np.vstack([_floor(0.0, 9.4, 0.0, 2.3), _floor(0.0, 7.2, 2.5, 7.0)])
    cfg = StructureConfig()
    walls = _split_at_shell([_corridor_wall()], cKDTree(floor), cfg)
    assert len(walls) == 2
    inner, shell = sorted(walls, key=lambda w: w.u0)
    assert inner.both_faces and inner.thickness == 0.15
    assert abs(inner.u1 - 7.2) <= 0.3 and inner.u0 == 0.0
    assert not shell.both_faces and shell.thickness == cfg.default_wall_thickness_m
    assert shell.u0 == inner.u1 and shell.u1 == 9.4
    # the face the corridor saw stays where it was (y = 2.325); the unseen one moves out
    assert abs((-shell.offset - 0.5 * shell.thickness) - 2.325) < 1e-9


def test_a_thick_wall_running_on_as_the_shell_stays_one_wall() -> None:
    # a 26 cm wall between corridor and rooms that bounds the building further on is one
    # structural wall: its measured thickness holds for the part seen from one side too
    floor = np.vstack([_floor(0.0, 9.4, 0.0, 2.3), _floor(0.0, 7.2, 2.5, 7.0)])
    wall = _corridor_wall()
    wall.thickness = 0.26
    walls = _split_at_shell([wall], cKDTree(floor), StructureConfig())
    assert len(walls) == 1 and walls[0].thickness == 0.26 and walls[0].u1 == 9.4


def test_a_partition_behind_furniture_is_not_split() -> None:
    # a desk hides 0.8 m of floor on one side, mid-wall: still one partition
    floor = np.vstack(
        [_floor(0.0, 9.4, 0.0, 2.3), _floor(0.0, 4.0, 2.5, 7.0), _floor(4.8, 9.4, 2.5, 7.0)]
    )
    walls = _split_at_shell([_corridor_wall()], cKDTree(floor), StructureConfig())
    assert len(walls) == 1 and walls[0].both_faces and walls[0].u1 == 9.4


def test_a_table_seen_in_two_parts_is_one_object() -> None:
    # a level LiDAR under a table top: the legs' block, and beside it the part of the top its
    # beams reached; together one compact box, so one object
    legs = (np.array([0.0, 0.0]), np.array([0.45, 0.8]), 0.0, 0.74)
    top = (np.array([0.47, 0.0]), np.array([0.85, 0.8]), 0.70, 0.74)
    (lo, hi, z0, z1), *rest = _merge_parts([legs, top])
    assert not rest
    assert np.allclose(lo, [0.0, 0.0]) and np.allclose(hi, [0.85, 0.8]) and (z0, z1) == (0.0, 0.74)


def test_desks_in_an_l_stay_two_objects() -> None:
    # two desks meeting at a corner touch, but their bounding box is half empty
    a = (np.array([0.0, 0.0]), np.array([1.6, 0.8]), 0.0, 0.74)
    b = (np.array([1.6, 0.0]), np.array([2.4, 1.6]), 0.0, 0.74)
    assert len(_merge_parts([a, b])) == 2


def _window_scan(sky_from: float) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """Returns and empty rays of a sensor at x = 2 facing a 20 cm wall on x = 5 (y 0-6, up to
    2.8 m) with a window at y 2-3, z 1.0-2.2: rays through it return from land beyond (x = 12)
    below ``sky_from`` [m] where they cross, and come back empty (sky) above."""
    origins = np.array([[2.0, y, 0.6] for y in np.linspace(1.0, 4.0, 7)])
    y, z = np.meshgrid(np.arange(0.0, 6.0, 0.04), np.arange(0.0, 2.8, 0.04))
    y, z = y.ravel(), z.ravel()
    glass = (y > 2.0) & (y < 3.0) & (z > 1.0) & (z < 2.2)
    face = np.column_stack([np.full(y.size, 4.9), y, z])
    pts, orig, empty_o, empty_p = [], [], [], []
    for o in origins:
        pts.append(face[~glass])
        orig.append(np.tile(o, ((~glass).sum(), 1)))
        cross = face[glass] + [0.1, 0.0, 0.0]
        far = o + (cross - o) * ((12.0 - o[0]) / (cross[:, :1] - o[0]))
        land = cross[:, 2] < sky_from
        pts.append(far[land])
        orig.append(np.tile(o, (land.sum(), 1)))
        empty_o.append(np.tile(o, ((~land).sum(), 1)))
        empty_p.append(far[~land])
    return np.vstack(pts), np.vstack(orig), (np.vstack(empty_o), np.vstack(empty_p))


def test_a_window_head_reaches_as_high_as_the_sky_seen_through_it() -> None:
    from scenekit.scan.structure import _openings

    wall = WallModel(
        normal=np.array([-1.0, 0.0, 0.0]), offset=-5.0, u0=-6.0, u1=0.0, thickness=0.2,
        both_faces=True,
    )  # fmt: skip
    heads = {}
    for sky_from in (1.8, 9.0):  # sky above 1.8 m through the glass; land all the way up
        cloud, origins, empty = _window_scan(sky_from)
        found = _openings(wall, cloud, origins, 0.0, 2.8, StructureConfig(), empty)
        windows = [r for kind, r in found if kind == "window"]
        assert len(windows) == 1, found
        heads[sky_from] = windows[0].z1
    # land seen all the way up: the head is the glass's top, halfway to the wall above it
    assert abs(heads[9.0] - 2.2) <= 0.06
    # sky above 1.8 m: the empty rays open the cells up to the head, which stays there
    # (it used to be put halfway between the highest returning ray and the wall: 2.0 m)
    assert abs(heads[1.8] - 2.2) <= 0.06


def _room(west_from: float, south_from: float) -> list[WallModel]:
    """A 6 x 4 m room's 20 cm shell (centre lines x = 0, x = 6, y = 0, y = 4) whose west wall
    starts ``west_from`` [m] north of the south-west corner and whose south wall starts
    ``south_from`` [m] east of it (their directions run north and east: u = y and u = x)."""

    def wall(n: tuple[float, float], offset: float, u0: float, u1: float) -> WallModel:
        return WallModel(
            normal=np.array([n[0], n[1], 0.0]), offset=offset, u0=u0, u1=u1, thickness=0.2,
            both_faces=False,
        )  # fmt: skip

    return [
        wall((1.0, 0.0), 0.0, west_from, 4.0),  # west, direction +y
        wall((0.0, -1.0), 0.0, south_from, 6.0),  # south, direction +x
        wall((0.0, 1.0), 4.0, -6.0, 0.0),  # north, direction -x
        wall((-1.0, 0.0), -6.0, -4.0, 0.0),  # east, direction -y
    ]


def _room_floor() -> cKDTree:
    """The room's floor as a scan sees it: none in the south-west corner (2.5 x 2 m)."""
    floor = _floor(0.3, 5.7, 0.3, 3.7)
    return cKDTree(floor[~((floor[:, 0] < 2.5) & (floor[:, 1] < 2.0))])


def test_a_shell_corner_cut_short_is_closed() -> None:
    # the south-west corner went unseen: the west wall stops 1.2 m short of it, the south
    # wall 2 m; both are the shell (floor on one side only), so both reach the corner
    walls = _room(1.2, 2.0)
    assert _close_corners(walls, _room_floor(), 2.5) >= 1
    west, south = walls[0], walls[1]
    assert abs(west.u0) < 1e-6 and abs(south.u0) < 1e-6
    assert west.u1 == 4.0 and south.u1 == 6.0


def test_a_shell_gap_beyond_reach_stays_open() -> None:
    walls = _room(1.2, 3.0)  # the south wall 3 m short: more than the 2.5 m reach
    assert _close_corners(walls, _room_floor(), 2.5) == 0
    assert walls[1].u0 == 3.0


def test_a_partition_short_of_the_shell_keeps_its_doorway() -> None:
    # an interior wall (floor on both sides) ending 0.9 m before the south wall: the gap is a
    # doorway at the room's corner, not an unseen corner
    walls = _room(0.0, 0.0)
    partition = WallModel(
        normal=np.array([1.0, 0.0, 0.0]), offset=3.0, u0=1.0, u1=4.0, thickness=0.12,
        both_faces=True,
    )  # fmt: skip
    floor = cKDTree(_floor(0.3, 5.7, 0.3, 3.7))
    assert _close_corners([*walls, partition], floor, 2.5) == 0
    assert partition.u0 == 1.0


def _side(y: float, x0: float, x1: float, normal_y: float, tilt_deg: float) -> _Face:
    """One side of a wall along x at y [m], seen over x0-x1, its normal fitted ``tilt_deg``
    off (as RANSAC on a few thousand points can)."""
    x, z = np.meshgrid(np.arange(x0, x1, 0.05), np.arange(0.1, 2.5, 0.1))
    pts = np.column_stack([x.ravel(), np.full(x.size, y), z.ravel()])
    a = np.radians(90.0 + tilt_deg) if normal_y > 0 else np.radians(-90.0 + tilt_deg)
    n = np.array([np.cos(a), np.sin(a), 0.0])
    u = pts @ np.array([-n[1], n[0], 0.0])
    return _Face(
        n, float(np.median(pts @ n)), float(u.min()), float(u.max()), 0.1, 2.4, len(pts), pts
    )


def test_a_partition_seen_from_one_room_is_measured_where_both_sides_are_seen() -> None:
    # a 0.14 m plasterboard partition along y = 2.3: its corridor side seen all along its
    # 7.7 m, its room side in the far room only (x 4.2-7.7); the corridor side's normal
    # fitted 0.5 deg off. Side against side over the whole wall, the two sides' middles
    # 2.1 m apart along it, that tilt adds 2.1 m * tan(0.5 deg) = 1.8 cm
    corridor = _side(2.23, 0.0, 7.7, -1.0, 0.5)
    room = _side(2.37, 4.2, 7.7, 1.0, 0.0)
    (wall,) = _walls_from_faces([corridor, room], StructureConfig())
    assert wall.both_faces and abs(wall.thickness - 0.14) < 0.005


def test_a_part_seen_from_one_side_keeps_a_measured_partition_thin() -> None:
    # a 0.15 m partition on y = 2.3 (centre), measured over x 0-5; its last 2.5 m, past a
    # doorway, seen from the corridor side only (face at y = 2.225, normal -y): a default
    # 0.2 m slab behind that face. Joined, the wall is 0.15 m, its centre where it was
    cfg = StructureConfig()
    measured = WallModel(np.array([0.0, 1.0, 0.0]), 2.3, 0.0, 5.0, 0.15, True)
    t = cfg.default_wall_thickness_m
    one_side = WallModel(np.array([0.0, -1.0, 0.0]), -(2.225 + 0.5 * t), -8.5, -6.0, t, False)
    (wall,) = _merge_doorways([measured, one_side], cfg)
    assert wall.both_faces and wall.thickness == 0.15
    assert abs(wall.origin[1] - 2.3) < 1e-9 and wall.length() == 8.5


def test_a_recessed_leaf_is_found_between_the_faces_the_scan_saw() -> None:
    # a wall measured 0.255 m whose faces were seen at x = -0.145 and +0.109 (its centre
    # plane x = 0 is 1.8 cm off their middle), a door leaf recessed into it at y 1.0-1.9,
    # and a row of stray returns 3.2 cm inside the front face beside the leaf, one per cell.
    # Half the model thickness either side, the front face's own returns lie in the slab
    rng = np.random.default_rng(3)
    y, z = np.meshgrid(np.arange(0.0, 4.7, 0.04), np.arange(0.02, 2.5, 0.04))
    y, z = y.ravel(), z.ravel()
    door = (y > 1.0) & (y < 1.9) & (z < 2.05)
    back = np.column_stack([np.full(y.size, -0.145), y, z])
    front = np.column_stack([np.full((~door).sum(), 0.109), y[~door], z[~door]])
    leaf = np.column_stack([np.full(door.sum(), -0.02), y[door], z[door]])
    cloud = np.concatenate([back, front, leaf])
    cloud[:, 0] += rng.normal(0.0, 0.006, len(cloud))
    stray_y = np.arange(1.95, 2.9, 0.1)
    stray = np.column_stack([np.full(stray_y.size, 0.077), stray_y, np.full(stray_y.size, 1.2)])
    cloud = np.concatenate([cloud, stray])
    n, d = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    found = closed_doors(n, 0.0, d, (0.0, 4.7), 0.255, cloud, 0.0, 2.5, StructureConfig(), [])
    assert len(found) == 1
    (r,) = found
    assert abs(r.u0 - 1.0) < 0.1 and abs(r.u1 - 1.9) < 0.1 and r.z1 > 1.9


def test_a_leaf_mid_wall_is_found_in_a_wall_seen_from_one_side() -> None:
    # the shell seen from inside only: its face at x = 0.116 (viewers at x > 0), its centre
    # plane x = 0 put half a reveal-measured 0.232 m behind it, and a door leaf hung 13 cm
    # into the wall, 1.4 cm behind that guessed centre. The face beside the leaf is the seen
    # one; the far face, never seen, cannot be
    rng = np.random.default_rng(5)
    y, z = np.meshgrid(np.arange(0.0, 4.7, 0.04), np.arange(0.02, 2.5, 0.04))
    y, z = y.ravel(), z.ravel()
    door = (y > 1.0) & (y < 1.9) & (z < 2.05)
    front = np.column_stack([np.full((~door).sum(), 0.116), y[~door], z[~door]])
    leaf = np.column_stack([np.full(door.sum(), -0.014), y[door], z[door]])
    cloud = np.concatenate([front, leaf])
    cloud[:, 0] += rng.normal(0.0, 0.006, len(cloud))
    n, d = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    args = (n, 0.0, d, (0.0, 4.7), 0.232, cloud, 0.0, 2.5, StructureConfig(), [])
    (r,) = closed_doors(*args, seen_side=1.0)
    assert abs(r.u0 - 1.0) < 0.1 and abs(r.u1 - 1.9) < 0.1 and r.z1 > 1.9
    assert closed_doors(*args) == []  # taken for a wall seen from both sides, it is not a leaf
