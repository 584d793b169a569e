"""A parametric ground-truth building: rooms along a corridor, walls, windows, doors, furniture.

Two views of the same building:

* ``solids``: closed boxes with a surface material, the geometry the synthetic LiDAR hits
  (walls with thickness, glass panes, floor and ceiling slabs, furniture, outdoor ground);
* ``objects``: the radio scene, as scenekit names it: thin quads on wall centre planes
  (``wall_000``), floor and ceiling quads, glass ``window_000`` and wooden ``door_000`` quads
  filling the openings (doors modelled closed), ``furniture_000`` boxes.

Z is up, metres. Doorways are open in the solids (the robot walks through them).

:func:`make_building` is the default (``office``) family; :mod:`scenekit.scan.varied`
builds the ``varied`` family into the same dataclasses, using the optional fields (wall
material and top, door leaves, rooms with their own ceilings, oriented obstacles, the true
materials of non-wall objects). Fields left at their defaults keep the office family's
output unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from scenekit.scan.geometry import (
    F64,
    I64,
    Rect,
    box_mesh,
    merge_meshes,
    quad_mesh,
    wall_quad,
    wall_rectangles,
)

__all__ = [
    "Building",
    "Opening",
    "Room",
    "Solid",
    "Truth",
    "Wall",
    "make_building",
    "wall_material",
]

SURFACE_MATERIALS = ("concrete", "plaster", "glass", "wood", "furniture", "ground")


@dataclass(frozen=True)
class Opening:
    """A window or door in a wall, in the wall's (u, z) frame [m]."""

    kind: str  # "window" | "door"
    rect: Rect
    leaf: str = ""
    """Doors of the varied family: "open" (a doorway, no leaf), "flush" / "recessed" (a
    closed wooden leaf flush with a wall face / set back from both), "glass" (a closed
    glass leaf); "" for the office family (doorways open, door quads in the radio scene)."""
    outside: str = ""
    """Windows of the varied family: "open" (open land: nothing within LiDAR range behind
    it) or "facade" (a neighbouring building behind it); "" for the office family."""


@dataclass(frozen=True)
class Wall:
    """A straight vertical wall: centre line from ``origin`` along ``direction`` for ``length`` [m]."""

    origin: tuple[float, float]
    direction: tuple[float, float]
    length: float
    thickness: float
    exterior: bool
    openings: tuple[Opening, ...] = ()
    material: str = ""
    """Surface material (``SURFACE_MATERIALS``); "": :func:`wall_material`'s default."""
    z1: float | None = None
    """Top of the wall [m]; None: the building's height."""

    def point(self, u: float) -> F64:
        """The centre-line point at ``u`` [m] along the wall (z = 0)."""
        o = np.array([*self.origin, 0.0])
        d = np.array([*self.direction, 0.0])
        result: F64 = o + u * d
        return result


@dataclass(frozen=True)
class Solid:
    """A closed triangle mesh the LiDAR can hit, with its surface material."""

    material: str
    vertices: F64
    faces: I64


@dataclass(frozen=True)
class Room:
    """A room (or corridor) of the varied family: wall-centre-line polygon [m], ceiling [m]."""

    name: str
    polygon: tuple[tuple[float, float], ...]  # counter-clockwise (x, y) [m]
    ceiling_z: float
    kind: str  # "room" | "corridor" | "link" | "double"


@dataclass(frozen=True)
class Truth:
    """The true material of a radio object where the naming rules would guess otherwise."""

    itu: str  # ITU-R P.2040 material name
    thickness_m: float
    detail: str


@dataclass
class Building:
    """The ground truth: LiDAR solids, named radio objects, walls, free-space obstacles."""

    height: float
    footprint: tuple[float, float, float, float]  # xmin, ymin, xmax, ymax of wall centre lines
    walls: list[Wall]
    solids: list[Solid] = field(default_factory=list)
    objects: dict[str, tuple[str, F64, I64]] = field(
        default_factory=dict
    )  # name -> (category, v, f)
    obstacles: list[tuple[float, float, float, float]] = field(default_factory=list)  # 2-D boxes
    waypoints: list[tuple[float, float]] = field(default_factory=list)
    rooms: list[Room] = field(default_factory=list)
    obstacle_polygons: list[F64] = field(default_factory=list)  # convex (K,2) footprints [m]
    truth: dict[str, Truth] = field(default_factory=dict)  # object name -> true material
    features: list[str] = field(default_factory=list)  # what this building contains

    def solid_mesh(self) -> tuple[F64, I64]:
        """All solids as one mesh (for evaluation)."""
        return merge_meshes([(s.vertices, s.faces) for s in self.solids])

    def structure_objects(self) -> dict[str, tuple[str, F64, I64]]:
        """Radio objects of the structure classes (wall, floor, ceiling, window, door)."""
        return {k: v for k, v in self.objects.items() if v[0] != "furniture"}


def _wall_box(wall: Wall, rect: Rect, extend: float) -> tuple[F64, I64]:
    """Box of a wall piece (thickness across, ``extend`` past both ends)."""
    d = np.array([*wall.direction, 0.0])
    n = np.array([-d[1], d[0], 0.0])
    u0 = rect.u0 - (extend if rect.u0 <= 1e-9 else 0.0)
    u1 = rect.u1 + (extend if rect.u1 >= wall.length - 1e-9 else 0.0)
    o = wall.point(0.0)
    corners = []
    for u in (u0, u1):
        for s in (-0.5, 0.5):
            corners.append(o + u * d + s * wall.thickness * n)
    lo = np.min(corners, axis=0)
    hi = np.max(corners, axis=0)
    return box_mesh((lo[0], lo[1], rect.z0), (hi[0], hi[1], rect.z1))


def wall_material(wall: Wall) -> str:
    """The surface material of a generated wall: its own, else exterior concrete, interior plaster."""
    if wall.material:
        return wall.material
    return "concrete" if wall.exterior else "plaster"


def make_building(
    rooms: int = 3, height: float = 2.6, furniture: bool = True, partition_m: float = 0.12
) -> Building:
    """Rooms (4 m x 5 m) north of a 2 m corridor; a doorway from the corridor into each room.

    Exterior walls are 0.2 m concrete, the corridor wall 0.12 m plaster, the partitions
    between rooms ``partition_m`` [m]. Each room has a window in the north wall, the
    corridor one in the south wall.
    """
    if not 1 <= rooms <= 8:
        raise ValueError("rooms must be 1..8")
    length = 4.0 * rooms
    depth = 7.0
    corridor = 2.0
    h = height
    win = (0.9, 2.1)
    door_h = 2.1
    walls: list[Wall] = [
        Wall(
            (0.0, 0.0),
            (1.0, 0.0),
            length,
            0.2,
            True,
            (Opening("window", Rect(length / 2 - 1.0, length / 2 + 1.0, 1.0, 2.0)),),
        ),
        Wall(
            (0.0, depth),
            (1.0, 0.0),
            length,
            0.2,
            True,
            tuple(Opening("window", Rect(4 * i + 1.0, 4 * i + 3.0, *win)) for i in range(rooms)),
        ),
        Wall((0.0, 0.0), (0.0, 1.0), depth, 0.2, True),
        Wall((length, 0.0), (0.0, 1.0), depth, 0.2, True),
        Wall(
            (0.0, corridor),
            (1.0, 0.0),
            length,
            0.12,
            False,
            tuple(
                Opening("door", Rect(4 * i + 1.5, 4 * i + 2.4, 0.0, door_h)) for i in range(rooms)
            ),
        ),
    ]
    for i in range(1, rooms):
        walls.append(Wall((4.0 * i, corridor), (0.0, 1.0), depth - corridor, partition_m, False))
    b = Building(height=h, footprint=(0.0, 0.0, length, depth), walls=walls)

    # floor/ceiling slabs, outdoor ground (0.5 m below the floor: a raised ground floor)
    b.solids.append(
        Solid("concrete", *box_mesh((-0.1, -0.1, -0.2), (length + 0.1, depth + 0.1, 0.0)))
    )
    b.solids.append(
        Solid("plaster", *box_mesh((-0.1, -0.1, h), (length + 0.1, depth + 0.1, h + 0.2)))
    )
    b.solids.append(
        Solid("ground", *box_mesh((-30.0, -30.0, -0.7), (length + 30.0, depth + 30.0, -0.5)))
    )
    # neighbouring facades, so rays leaving through a window come back from somewhere
    for lo, hi in (
        ((-10.0, depth + 8.0, -0.5), (length + 10.0, depth + 8.5, 12.0)),
        ((-10.0, -8.5, -0.5), (length + 10.0, -8.0, 12.0)),
        ((-9.0, -8.0, -0.5), (-8.5, depth + 8.0, 12.0)),
        ((length + 8.5, -8.0, -0.5), (length + 9.0, depth + 8.0, 12.0)),
    ):
        b.solids.append(Solid("concrete", *box_mesh(lo, hi)))
    b.objects["floor_000"] = (
        "floor",
        *quad_mesh(np.array([[0, 0, 0], [length, 0, 0], [length, depth, 0], [0, depth, 0]], float)),
    )
    b.objects["ceiling_000"] = (
        "ceiling",
        *quad_mesh(np.array([[0, 0, h], [0, depth, h], [length, depth, h], [length, 0, h]], float)),
    )
    n_win = n_door = 0
    for k, wall in enumerate(walls):
        # interior walls stop at the faces of the walls they meet; exterior ones overlap corners
        pieces = wall_rectangles(0.0, wall.length, 0.0, h, [o.rect for o in wall.openings])
        material = wall_material(wall)
        extend = 0.1 if wall.exterior else -0.06
        for rect in pieces:
            b.solids.append(Solid(material, *_wall_box(wall, rect, extend)))
        quads = [
            quad_mesh(wall_quad(wall.point(0.0), np.array([*wall.direction, 0.0]), r))
            for r in pieces
        ]
        b.objects[f"wall_{k:03d}"] = ("wall", *merge_meshes(quads))
        for op in wall.openings:
            corners = wall_quad(wall.point(0.0), np.array([*wall.direction, 0.0]), op.rect)
            if op.kind == "window":
                glass = Wall(wall.origin, wall.direction, wall.length, 0.01, wall.exterior)
                b.solids.append(Solid("glass", *_wall_box(glass, op.rect, 0.0)))
                b.objects[f"window_{n_win:03d}"] = ("window", *quad_mesh(corners))
                n_win += 1
            else:
                b.objects[f"door_{n_door:03d}"] = ("door", *quad_mesh(corners))
                n_door += 1
        # free-space obstacles: wall footprint minus doorways (2-D boxes)
        d = np.array(wall.direction)
        nrm = np.array([-d[1], d[0]])
        doors = [o.rect for o in wall.openings if o.kind == "door"]
        spans = wall_rectangles(
            0.0, wall.length, 0.0, 1.0, [Rect(r.u0, r.u1, 0.0, 1.0) for r in doors]
        )
        for r in spans:
            if r.z0 > 0.0:
                continue
            p0 = np.array(wall.origin) + r.u0 * d - 0.5 * wall.thickness * nrm
            p1 = np.array(wall.origin) + r.u1 * d + 0.5 * wall.thickness * nrm
            b.obstacles.append(
                (min(p0[0], p1[0]), min(p0[1], p1[1]), max(p0[0], p1[0]), max(p0[1], p1[1]))
            )
    if furniture:
        layouts = [
            [((0.8, 4.6, 0.0), (2.0, 5.6, 0.75)), ((3.3, 5.4, 0.0), (3.85, 6.85, 1.8))],
            [((4.5, 5.9, 0.0), (5.7, 6.7, 0.75)), ((7.35, 2.9, 0.0), (7.9, 4.5, 2.0))],
            [((9.4, 4.3, 0.0), (10.9, 5.1, 0.75)), ((11.1, 2.25, 0.0), (11.8, 3.0, 1.0))],
        ]
        n = 0
        for i in range(rooms):
            for lo, hi in layouts[i % 3]:
                dx = 4.0 * (i - i % 3)
                lo2 = (lo[0] + dx, lo[1], lo[2])
                hi2 = (hi[0] + dx, hi[1], hi[2])
                v, f = box_mesh(lo2, hi2)
                b.solids.append(Solid("furniture", v, f))
                b.objects[f"furniture_{n:03d}"] = ("furniture", v, f)
                b.obstacles.append((lo2[0], lo2[1], hi2[0], hi2[1]))
                n += 1
    # a tour: along the corridor, into each room through its doorway and back out
    way: list[tuple[float, float]] = [(0.8, 1.0)]
    for i in range(rooms):
        door_x = 4 * i + 1.95
        way += [(door_x, 1.0), (door_x, 3.3), (door_x + 0.6, 3.8), (door_x, 3.3), (door_x, 1.0)]
    way.append((length - 0.8, 1.0))
    b.waypoints = way
    return b
