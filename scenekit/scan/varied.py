"""The ``varied`` building family: storeys the office family never shows the reconstruction.

:func:`make_varied_building` draws one storey from a seed (``numpy`` generator, same seed,
same building) into the :class:`~scenekit.scan.building.Building` the scanner ray-casts:

* a corridor along x with 2-3 rooms north of it and, in some seeds, 1-2 rooms south;
  every room its own ceiling (2.6-4.0 m), the corridor's dropped to 2.4-2.6 m in most
  seeds, one double-height room (5.2-6.0 m) in even seeds;
* in most seeds a wing rotated 15-35 deg off the main block, reached through a link from
  the corridor's east end: its walls are oriented boxes, not axis-aligned;
* exterior walls 20-30 cm concrete; partitions and corridor walls drawn as 10-15 cm
  drywall (ITU plasterboard) or 20-30 cm concrete, the truth written to the GT scene;
* windows (glass panes) in exterior walls, each side of the building facing either
  neighbouring facades 6-12 m away or open land (nothing within LiDAR range);
* open doorways with lintels into every room (the tour walks through them), closed doors
  flush with a wall face or recessed, glass doors (in partitions and the corridor end);
* tables and desks (four legs and a top), shelves (sides, back, boards) and a concrete
  column, placed clear of the tour.

Z is up, metres; walls are centre lines with a thickness, openings in the wall's (u, z).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from scenekit.scan.building import Building, Opening, Room, Solid, Truth, Wall
from scenekit.scan.geometry import (
    F64,
    I64,
    Rect,
    box_mesh,
    merge_meshes,
    oriented_box,
    polygon_distance,
    prism_mesh,
    quad_mesh,
    wall_quad,
    wall_rectangles,
)

__all__ = ["DOOR_LEAVES", "make_varied_building"]

DOOR_LEAVES = ("flush", "recessed", "glass")
"""Closed door kinds; open doorways have leaf ``open``."""
LEAF_M = 0.04  # wooden leaf thickness [m]
PANE_M = 0.01  # glass thickness [m]
PATH_CLEARANCE_M = 0.45  # furniture footprint to the tour [m]

XY = tuple[float, float]


def _r(rng: np.random.Generator, lo: float, hi: float, step: float = 0.05) -> float:
    """A uniform draw in [lo, hi] rounded to ``step``."""
    return round(round(float(rng.uniform(lo, hi)) / step) * step, 4)


def _unit(angle: float) -> XY:
    return (round(math.cos(angle), 12), round(math.sin(angle), 12))


def _add(p: XY, *terms: tuple[float, XY]) -> XY:
    x, y = p
    for s, d in terms:
        x += s * d[0]
        y += s * d[1]
    return (x, y)


class _Builder:
    """Accumulates walls, rooms, solids and radio objects of one building."""

    def __init__(self) -> None:
        self.b = Building(height=0.0, footprint=(0.0, 0.0, 0.0, 0.0), walls=[])
        self.n_window = 0
        self.n_door = 0
        self.n_furniture = 0
        self.closed_doors: list[XY] = []  # centres of closed doors (keep furniture away)
        self.leaves: set[str] = set()

    def wall(
        self,
        origin: XY,
        direction: XY,
        length: float,
        thickness: float,
        exterior: bool,
        material: str,
        z1: float,
        openings: Sequence[Opening] = (),
        ext: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        """Add a wall: solids (pieces around the openings, panes, leaves), radio quads, obstacles."""
        b = self.b
        w = Wall(origin, direction, length, thickness, exterior, tuple(openings), material, z1)
        k = len(b.walls)
        b.walls.append(w)
        half = thickness / 2
        pieces = wall_rectangles(0.0, length, 0.0, z1, [o.rect for o in openings])
        for r in pieces:
            u0 = r.u0 - (ext[0] if r.u0 <= 1e-9 else 0.0)
            u1 = r.u1 + (ext[1] if r.u1 >= length - 1e-9 else 0.0)
            b.solids.append(
                Solid(
                    material,
                    *oriented_box(origin, direction, (u0, u1), (-half, half), (r.z0, r.z1)),
                )
            )
        o3 = np.array([*origin, 0.0])
        d3 = np.array([*direction, 0.0])
        b.objects[f"wall_{k:03d}"] = (
            "wall",
            *merge_meshes([quad_mesh(wall_quad(o3, d3, r)) for r in pieces]),
        )
        for op in openings:
            r = op.rect
            corners = wall_quad(o3, d3, r)
            span = ((r.u0, r.u1), (r.z0, r.z1))
            if op.kind == "window":
                b.solids.append(
                    Solid(
                        "glass",
                        *oriented_box(
                            origin, direction, span[0], (-PANE_M / 2, PANE_M / 2), span[1]
                        ),
                    )
                )
                b.objects[f"window_{self.n_window:03d}"] = ("window", *quad_mesh(corners))
                self.n_window += 1
                continue
            self.leaves.add(op.leaf)
            if op.leaf == "open":
                continue
            if op.leaf == "glass":
                v_span, mat = (-PANE_M / 2, PANE_M / 2), "glass"
                truth = Truth("glass", PANE_M, "closed glass door")
            elif op.leaf == "flush":
                v_span, mat = (half - LEAF_M, half), "wood"
                truth = Truth("wood", LEAF_M, "closed wooden door, flush with the wall face")
            else:
                v_span, mat = (-LEAF_M / 2, LEAF_M / 2), "wood"
                truth = Truth(
                    "wood", LEAF_M, f"closed wooden door, recessed {half - LEAF_M / 2:.2f} m"
                )
            b.solids.append(Solid(mat, *oriented_box(origin, direction, span[0], v_span, span[1])))
            name = f"door_{self.n_door:03d}"
            b.objects[name] = ("door", *quad_mesh(corners))
            b.truth[name] = truth
            self.n_door += 1
            self.closed_doors.append(_add(origin, ((r.u0 + r.u1) / 2, direction)))
        # free space: the wall's footprint minus its open doorways
        gaps = [
            Rect(o.rect.u0, o.rect.u1, 0.0, 1.0)
            for o in openings
            if o.kind == "door" and o.leaf == "open"
        ]
        for r in wall_rectangles(0.0, length, 0.0, 1.0, gaps):
            if r.z0 > 0.0:
                continue
            u0 = r.u0 - (ext[0] if r.u0 <= 1e-9 else 0.0)
            u1 = r.u1 + (ext[1] if r.u1 >= length - 1e-9 else 0.0)
            b.obstacle_polygons.append(_footprint(origin, direction, (u0, u1), (-half, half)))

    def room(self, name: str, kind: str, polygon: Sequence[XY], ceiling: float) -> None:
        """A room: floor and ceiling slabs (LiDAR), floor and ceiling quads (radio)."""
        b = self.b
        k = len(b.rooms)
        b.rooms.append(Room(name, tuple(polygon), ceiling, kind))
        poly = np.array(polygon, dtype=np.float64)
        b.solids.append(Solid("concrete", *prism_mesh(poly, -0.2, 0.0)))
        b.solids.append(Solid("plaster", *prism_mesh(poly, ceiling, ceiling + 0.2)))
        floor = np.column_stack([poly, np.zeros(len(poly))])
        ceil = np.column_stack([poly[::-1], np.full(len(poly), ceiling)])
        b.objects[f"floor_{k:03d}"] = ("floor", *quad_mesh(floor))
        b.objects[f"ceiling_{k:03d}"] = ("ceiling", *quad_mesh(ceil))

    def furniture(
        self, parts: list[tuple[F64, I64]], material: str, footprint: F64, truth: Truth | None
    ) -> None:
        """One furniture object made of boxes ``parts``."""
        for v, f in parts:
            self.b.solids.append(Solid(material, v, f))
        name = f"furniture_{self.n_furniture:03d}"
        self.b.objects[name] = ("furniture", *merge_meshes(parts))
        if truth is not None:
            self.b.truth[name] = truth
        self.b.obstacle_polygons.append(footprint)
        self.n_furniture += 1


def _footprint(origin: XY, direction: XY, u: tuple[float, float], v: tuple[float, float]) -> F64:
    """Corners (4,2) counter-clockwise of a (u, v) rectangle in a frame [m]."""
    d = np.array(direction)
    n = np.array([-d[1], d[0]])
    o = np.array(origin)
    return np.array(
        [o + a * d + c * n for a, c in ((u[0], v[0]), (u[1], v[0]), (u[1], v[1]), (u[0], v[1]))]
    )


def _partition(rng: np.random.Generator) -> tuple[str, float]:
    """An interior wall: drywall 10-15 cm (plaster surface) or concrete 20-30 cm."""
    if rng.random() < 0.55:
        return "plaster", _r(rng, 0.10, 0.15, 0.01)
    return "concrete", _r(rng, 0.20, 0.30, 0.01)


def _windows(
    rng: np.random.Generator, length: float, z1: float, count: int, tall: bool = False
) -> list[Opening]:
    """``count`` windows spread along a wall of ``length`` [m] (sill 0.85-1.0 m)."""
    out: list[Opening] = []
    if length < 2.0:
        return out
    slot = length / count
    for i in range(count):
        w = min(_r(rng, 1.0, 1.6), slot - 0.8)
        if w < 0.6:
            continue
        c = slot * (i + 0.5) + _r(rng, -0.15, 0.15)
        sill = _r(rng, 0.85, 1.0)
        head = min(_r(rng, 2.05, 2.3), z1 - 0.3) if not tall else min(4.0, z1 - 0.6)
        out.append(Opening("window", Rect(round(c - w / 2, 4), round(c + w / 2, 4), sill, head)))
    return out


def _door(u_centre: float, width: float, leaf: str, height: float = 2.05) -> Opening:
    return Opening(
        "door",
        Rect(round(u_centre - width / 2, 4), round(u_centre + width / 2, 4), 0.0, height),
        leaf,
    )


class _Space:
    """A rectangular room in its own frame: ``origin`` corner, ``direction`` of u, W x D [m]."""

    def __init__(self, name: str, origin: XY, direction: XY, w: float, d: float, h: float) -> None:
        self.name, self.origin, self.direction = name, origin, direction
        self.w, self.d, self.h = w, d, h

    def at(self, u: float, v: float) -> XY:
        """World (x, y) of room coordinates (u, v) [m]."""
        n = (-self.direction[1], self.direction[0])
        return _add(self.origin, (u, self.direction), (v, n))

    def polygon(self) -> list[XY]:
        return [self.at(0, 0), self.at(self.w, 0), self.at(self.w, self.d), self.at(0, self.d)]

    @property
    def centre(self) -> XY:
        return self.at(self.w / 2, self.d / 2)


def _sample_path(way: Sequence[XY], step: float = 0.05) -> F64:
    pts = [np.array(way[0])]
    for a, b in itertools.pairwise(way):
        a_, b_ = np.array(a), np.array(b)
        n = max(1, int(np.ceil(np.linalg.norm(b_ - a_) / step)))
        pts += [a_ + (b_ - a_) * t for t in np.linspace(0, 1, n + 1)[1:]]
    return np.array(pts)


def _furnish(
    bld: _Builder, rng: np.random.Generator, room: _Space, path: F64, column: bool
) -> list[str]:
    """Tables/desks, a shelf and maybe a column in ``room``, clear of ``path``; what was placed."""
    placed: list[str] = []
    taken: list[F64] = []
    margin = 0.2  # from the wall centre lines (half the thickest wall + 5 cm)

    def ok(fp: F64) -> bool:
        if polygon_distance(path, fp).min() < PATH_CLEARANCE_M:
            return False
        if any(polygon_distance(fp, t).min() < 0.25 for t in taken):
            return False
        return not any(polygon_distance(np.array([c]), fp)[0] < 0.8 for c in bld.closed_doors)

    def try_place(kind: str) -> bool:
        for _ in range(60):
            if kind in ("table", "desk"):
                lu, lv = (_r(rng, 1.0, 1.6), _r(rng, 0.7, 0.9)) if kind == "table" else (1.2, 0.6)
                if rng.random() < 0.5:
                    lu, lv = lv, lu
                top = _r(rng, 0.72, 0.76, 0.01)
            elif kind == "shelf":
                lu, lv, top = _r(rng, 0.8, 1.2), _r(rng, 0.3, 0.4), _r(rng, 1.6, 2.0)
            else:
                side = _r(rng, 0.35, 0.5)
                lu, lv, top = side, side, room.h
            if room.w - 2 * margin < lu + 0.1 or room.d - 2 * margin < lv + 0.1:
                return False
            u0 = float(rng.uniform(margin, room.w - margin - lu))
            v0 = float(rng.uniform(margin, room.d - margin - lv))
            if kind == "shelf":  # against one of the four walls
                side_i = int(rng.integers(4))
                if side_i == 0:
                    v0 = margin
                elif side_i == 1:
                    v0 = room.d - margin - lv
                elif side_i == 2:
                    lu, lv = lv, lu
                    u0, v0 = margin, float(rng.uniform(margin, room.d - margin - lv))
                else:
                    lu, lv = lv, lu
                    u0, v0 = room.w - margin - lu, float(rng.uniform(margin, room.d - margin - lv))
            if kind == "column":
                u0 = float(rng.uniform(0.8, max(0.81, room.w - 0.8 - lu)))
                v0 = float(rng.uniform(0.8, max(0.81, room.d - 0.8 - lv)))
            u0, v0 = round(u0, 3), round(v0, 3)
            us, vs = (u0, u0 + lu), (v0, v0 + lv)
            fp = _footprint(room.origin, room.direction, us, vs)
            if not ok(fp):
                continue
            taken.append(fp)
            parts = _parts(room, kind, us, vs, top)
            truth = Truth("concrete", lu, "concrete column") if kind == "column" else None
            bld.furniture(parts, "concrete" if kind == "column" else "furniture", fp, truth)
            placed.append(kind)
            return True
        return False

    if column:
        try_place("column")
    try_place("table" if rng.random() < 0.6 else "desk")
    if rng.random() < 0.7:
        try_place("shelf")
    if rng.random() < 0.35:
        try_place("desk")
    return placed


def _parts(
    room: _Space, kind: str, us: tuple[float, float], vs: tuple[float, float], top: float
) -> list[tuple[F64, I64]]:
    """The boxes of one piece of furniture in room coordinates."""

    def box(
        u: tuple[float, float], v: tuple[float, float], z: tuple[float, float]
    ) -> tuple[F64, I64]:
        return oriented_box(room.origin, room.direction, u, v, z)

    if kind in ("table", "desk"):
        leg, inset = 0.05, 0.05
        parts = [box(us, vs, (top - 0.04, top))]
        for a in (us[0] + inset, us[1] - inset - leg):
            for c in (vs[0] + inset, vs[1] - inset - leg):
                parts.append(box((a, a + leg), (c, c + leg), (0.0, top - 0.04)))
        return parts
    if kind == "shelf":
        t = 0.02
        long_u = us[1] - us[0] >= vs[1] - vs[0]
        parts = []
        if long_u:  # sides at the u ends, back at the wall side (v0 or v1: the nearer wall)
            parts += [
                box((us[0], us[0] + t), vs, (0.0, top)),
                box((us[1] - t, us[1]), vs, (0.0, top)),
            ]
            back = (vs[0], vs[0] + 0.01) if vs[0] < room.d / 2 else (vs[1] - 0.01, vs[1])
            parts.append(box(us, back, (0.0, top)))
            for z in np.linspace(0.05, top - t, 5):
                parts.append(box((us[0] + t, us[1] - t), vs, (float(z), float(z) + t)))
        else:
            parts += [
                box(us, (vs[0], vs[0] + t), (0.0, top)),
                box(us, (vs[1] - t, vs[1]), (0.0, top)),
            ]
            back = (us[0], us[0] + 0.01) if us[0] < room.w / 2 else (us[1] - 0.01, us[1])
            parts.append(box(back, vs, (0.0, top)))
            for z in np.linspace(0.05, top - t, 5):
                parts.append(box(us, (vs[0] + t, vs[1] - t), (float(z), float(z) + t)))
        return parts
    return [box(us, vs, (0.0, top))]


def _facades(bld: _Builder, rng: np.random.Generator, seed: int) -> dict[str, bool]:
    """Neighbouring facades on some sides (N, S, E, W), open land on the others."""
    lo = np.min([s.vertices.min(axis=0) for s in bld.b.solids], axis=0)
    hi = np.max([s.vertices.max(axis=0) for s in bld.b.solids], axis=0)
    sides = {k: bool(rng.random() < 0.5) for k in ("N", "S", "E", "W")}
    if all(sides.values()):
        sides[("N", "S", "E", "W")[seed % 4]] = False
    if not any(sides.values()):
        sides[("S", "N", "W", "E")[seed % 4]] = True
    for side, present in sides.items():
        if not present:
            continue
        d = _r(rng, 6.0, 12.0)
        if side == "N":
            box_lo, box_hi = (lo[0] - 2, hi[1] + d, -0.5), (hi[0] + 2, hi[1] + d + 0.5, 10.0)
        elif side == "S":
            box_lo, box_hi = (lo[0] - 2, lo[1] - d - 0.5, -0.5), (hi[0] + 2, lo[1] - d, 10.0)
        elif side == "E":
            box_lo, box_hi = (hi[0] + d, lo[1] - 2, -0.5), (hi[0] + d + 0.5, hi[1] + 2, 10.0)
        else:
            box_lo, box_hi = (lo[0] - d - 0.5, lo[1] - 2, -0.5), (lo[0] - d, hi[1] + 2, 10.0)
        bld.b.solids.append(Solid("concrete", *box_mesh(box_lo, box_hi)))
    bld.b.solids.append(
        Solid("ground", *box_mesh((lo[0] - 40, lo[1] - 40, -0.7), (hi[0] + 40, hi[1] + 40, -0.5)))
    )
    return sides


def _window_sides(b: Building, sides: dict[str, bool]) -> tuple[int, int]:
    """Mark each window ``outside`` open / facade by its outward normal; return both counts."""
    xs = [p[0] for r in b.rooms for p in r.polygon]
    ys = [p[1] for r in b.rooms for p in r.polygon]
    centre = np.array([(min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2])
    open_n = facing = 0
    for k, w in enumerate(b.walls):
        marked: list[Opening] = []
        for o in w.openings:
            if o.kind != "window":
                marked.append(o)
                continue
            d = np.array(w.direction)
            n = np.array([-d[1], d[0]])
            mid = np.array(w.origin) + d * (o.rect.u0 + o.rect.u1) / 2
            if (mid - centre) @ n < 0:
                n = -n
            side = (
                ("E" if n[0] > 0 else "W") if abs(n[0]) >= abs(n[1]) else ("N" if n[1] > 0 else "S")
            )
            if sides[side]:
                facing += 1
            else:
                open_n += 1
            marked.append(replace(o, outside="facade" if sides[side] else "open"))
        b.walls[k] = replace(w, openings=tuple(marked))
    return open_n, facing


@dataclass
class _Storey:
    """The seed's layout draws, plus the tour and rooms the building parts add to it."""

    seed: int
    wing: bool  # a rotated wing off the corridor's east end
    south: bool  # rooms south of the corridor too
    double: bool  # one double-height north room
    dropped: bool  # corridor ceiling dropped below the rooms'
    column_room: bool  # a concrete column in the biggest room
    cw: float  # corridor width [m]
    xs: list[float]  # x of the north rooms' partitions, 0 to the corridor length [m]
    dn: float  # north room depth [m]
    ds: float  # south room depth [m]
    t_ext: float  # exterior wall thickness [m]
    heights: list[float]  # north room ceilings [m]
    hc: float  # corridor ceiling [m]
    mat_cn: str  # corridor north wall material
    t_cn: float  # corridor north wall thickness [m]
    leaves: list[str]  # closed door leaves still to hand out, in order
    way: list[XY] = field(default_factory=list)  # the tour [m]
    detours: list[tuple[float, list[XY]]] = field(default_factory=list)  # (x, into a room)
    spaces: list[tuple[_Space, bool]] = field(default_factory=list)  # rooms to furnish
    t_south: float = 0.0  # corridor south wall thickness [m]

    @property
    def length(self) -> float:
        """Corridor length along x [m]."""
        return self.xs[-1]

    @property
    def n_north(self) -> int:
        return len(self.heights)


@dataclass(frozen=True)
class _Wing:
    """The rotated wing's frame and draws: ``u`` along it, ``v`` across [m]."""

    theta: float  # rotation off the main block [rad]
    u: XY
    v: XY
    dw: float  # wing depth (across) [m]
    q: XY  # the link's end on the corridor axis [m]
    lws: list[float]  # wing room lengths (along) [m]
    hw: list[float]  # wing room ceilings [m]
    t_w: float  # wing wall thickness [m]

    @property
    def corner(self) -> XY:
        """The wing's entry wall origin [m]."""
        return _add(self.q, (-self.dw / 2, self.v))


def _draw_storey(rng: np.random.Generator, seed: int) -> _Storey:
    """The seed's flags and the main block's sizes, heights and corridor wall."""
    wing = seed % 4 != 3
    dropped = seed % 4 != 2
    double = seed % 2 == 0
    cw = _r(rng, 2.1, 2.4) if wing else _r(rng, 1.8, 2.4)
    n_north = int(rng.integers(2, 4))
    widths = [_r(rng, 3.4, 4.6) for _ in range(n_north)]
    xs = [0.0]
    for w in widths:
        xs.append(round(xs[-1] + w, 4))
    dn = _r(rng, 4.2, 5.5)
    ds = _r(rng, 3.6, 5.0)
    t_ext = _r(rng, 0.20, 0.30, 0.01)
    heights = [_r(rng, 2.7, 4.0) for _ in range(n_north)]
    hc = _r(rng, 2.4, 2.6) if dropped else min(heights)
    if dropped:
        heights = [max(h, hc + 0.3) for h in heights]
    if double:
        heights[int(rng.integers(n_north))] = _r(rng, 5.2, 6.0)
    mat_cn, t_cn = _partition(rng)
    return _Storey(
        seed=seed,
        wing=wing,
        south=seed % 4 in (1, 3),
        double=double,
        dropped=dropped,
        column_room=seed % 3 != 1,
        cw=cw,
        xs=xs,
        dn=dn,
        ds=ds,
        t_ext=t_ext,
        heights=heights,
        hc=hc,
        mat_cn=mat_cn,
        t_cn=t_cn,
        leaves=list(DOOR_LEAVES[seed % 3 :] + DOOR_LEAVES[: seed % 3]),
    )


def _corridor(bld: _Builder, st: _Storey) -> None:
    """The corridor's slabs; the tour starts at its west end."""
    corridor = _Space("corridor", (0.0, 0.0), (1.0, 0.0), st.length, st.cw, st.hc)
    bld.room("corridor", "corridor", corridor.polygon(), st.hc)
    st.way.append((0.8, st.cw / 2))


def _north_room(bld: _Builder, rng: np.random.Generator, st: _Storey, i: int) -> None:
    """North room ``i``: slabs, its corridor wall (open doorway), its exterior wall (windows)."""
    x0, x1 = st.xs[i], st.xs[i + 1]
    w = x1 - x0
    cw, h = st.cw, st.heights[i]
    room = _Space(f"room_n{i}", (x0, cw), (1.0, 0.0), w, st.dn, h)
    kind = "double" if h >= 5.0 else "room"
    bld.room(room.name, kind, room.polygon(), h)
    door_w = _r(rng, 0.9, 1.0)
    du = _r(rng, 0.75 + door_w / 2, w - 0.75 - door_w / 2)
    ends = (st.t_ext / 2 if i == 0 else 0.0, st.t_ext / 2 if i == st.n_north - 1 else 0.0)
    bld.wall(
        (x0, cw),
        (1.0, 0.0),
        w,
        st.t_cn,
        False,
        st.mat_cn,
        max(st.hc, h),
        [_door(du, door_w, "open")],
        ends,
    )
    bld.wall(
        (x0, cw + st.dn),
        (1.0, 0.0),
        w,
        st.t_ext,
        True,
        "concrete",
        h,
        _windows(rng, w, h, 1 + int(w > 3.8), tall=kind == "double"),
        ends,
    )
    xd = x0 + du
    st.detours.append(
        (xd, [(xd, cw / 2), (xd, cw + 0.9), room.centre, (xd, cw + 0.9), (xd, cw / 2)])
    )
    st.spaces.append((room, False))


def _north_partitions(bld: _Builder, rng: np.random.Generator, st: _Storey) -> None:
    """The walls between north rooms, most with a closed (or glass) door."""
    for i in range(1, st.n_north):
        mat, t = _partition(rng)
        ops = []
        if rng.random() < 0.8 or i == 1:
            ops.append(
                _door(
                    _r(rng, 1.3, st.dn - 1.3),
                    _r(rng, 0.85, 0.95),
                    st.leaves.pop(0) if st.leaves else "flush",
                )
            )
        bld.wall(
            (st.xs[i], st.cw),
            (0.0, 1.0),
            st.dn,
            t,
            False,
            mat,
            max(st.heights[i - 1], st.heights[i]),
            ops,
            (st.t_cn / 2, st.t_ext / 2),
        )


def _south_room(
    bld: _Builder,
    rng: np.random.Generator,
    st: _Storey,
    j: int,
    cuts: list[float],
    heights: list[float],
    corridor_wall: tuple[str, float],
) -> None:
    """South room ``j`` between ``cuts[j]`` and ``cuts[j + 1]``: slabs, corridor and outer walls."""
    mat_cs, t_cs = corridor_wall
    n_south = len(cuts) - 1
    x0, x1 = cuts[j], cuts[j + 1]
    w = x1 - x0
    room = _Space(
        f"room_s{j}",
        (x0, -st.ds),
        (1.0, 0.0),
        w,
        st.ds,
        max(heights[j], st.hc + 0.3) if st.dropped else heights[j],
    )
    bld.room(room.name, "room", room.polygon(), room.h)
    door_w = _r(rng, 0.9, 1.0)
    du = _r(rng, 0.75 + door_w / 2, w - 0.75 - door_w / 2)
    ends = (st.t_ext / 2 if j == 0 else 0.0, st.t_ext / 2 if j == n_south - 1 else 0.0)
    bld.wall(
        (x0, 0.0),
        (1.0, 0.0),
        w,
        t_cs,
        False,
        mat_cs,
        max(st.hc, room.h),
        [_door(du, door_w, "open")],
        ends,
    )
    bld.wall(
        (x0, -st.ds),
        (1.0, 0.0),
        w,
        st.t_ext,
        True,
        "concrete",
        room.h,
        _windows(rng, w, room.h, 1 + int(w > 4.5)),
        ends,
    )
    xd = x0 + du
    cw = st.cw
    st.detours.append((xd, [(xd, cw / 2), (xd, -0.9), room.centre, (xd, -0.9), (xd, cw / 2)]))
    st.spaces.append((room, False))
    _south_room_west_wall(bld, rng, st, j, x0, t_cs)


def _south_room_west_wall(
    bld: _Builder, rng: np.random.Generator, st: _Storey, j: int, x0: float, t_cs: float
) -> None:
    """The west wall of the south room just added: exterior (a window) or a partition."""
    room = st.spaces[-1][0]
    if j == 0:
        bld.wall(
            (x0, -st.ds),
            (0.0, 1.0),
            st.ds,
            st.t_ext,
            True,
            "concrete",
            room.h,
            _windows(rng, st.ds, room.h, 1),
            (st.t_ext / 2, t_cs / 2),
        )
        return
    mat_p, t_p = _partition(rng)
    bld.wall(
        (x0, -st.ds),
        (0.0, 1.0),
        st.ds,
        t_p,
        False,
        mat_p,
        max(room.h, st.spaces[-2][0].h),
        [],
        (st.t_ext / 2, t_cs / 2),
    )


def _south_rooms(bld: _Builder, rng: np.random.Generator, st: _Storey) -> None:
    """1-2 rooms south of the corridor and their east exterior wall."""
    n_south = int(rng.integers(1, 3))
    cuts = [0.0, round(st.length * float(rng.uniform(0.4, 0.6)), 2), st.length][
        :: 1 if n_south == 2 else 2
    ]
    mat_cs, t_cs = _partition(rng)
    hs = [_r(rng, 2.7, 3.6) for _ in range(n_south)]
    for j in range(n_south):
        _south_room(bld, rng, st, j, cuts, hs, (mat_cs, t_cs))
    h_last = st.spaces[-1][0].h
    bld.wall(
        (st.length, -st.ds),
        (0.0, 1.0),
        st.ds,
        st.t_ext,
        True,
        "concrete",
        h_last,
        _windows(rng, st.ds, h_last, 1),
        (st.t_ext / 2, t_cs / 2),
    )
    st.t_south = t_cs


def _south_exterior_wall(bld: _Builder, rng: np.random.Generator, st: _Storey) -> None:
    """No south rooms: the corridor's south wall is exterior, with windows."""
    bld.wall(
        (0.0, 0.0),
        (1.0, 0.0),
        st.length,
        st.t_ext,
        True,
        "concrete",
        st.hc,
        _windows(rng, st.length, st.hc, max(1, int(st.length // 4))),
        (st.t_ext / 2, st.t_ext / 2),
    )
    st.t_south = st.t_ext


def _end_walls(bld: _Builder, rng: np.random.Generator, st: _Storey) -> None:
    """The corridor's west end (a closed exterior door) and the north rooms' west and east walls."""
    west_leaf = st.leaves.pop(0) if st.leaves else DOOR_LEAVES[st.seed % 3]
    bld.wall(
        (0.0, 0.0),
        (0.0, 1.0),
        st.cw,
        st.t_ext,
        True,
        "concrete",
        st.hc,
        [_door(st.cw / 2, 1.0, west_leaf, 2.1)],
        (st.t_south / 2, 0.0),
    )
    for x, h in ((0.0, st.heights[0]), (st.length, st.heights[-1])):
        bld.wall(
            (x, st.cw),
            (0.0, 1.0),
            st.dn,
            st.t_ext,
            True,
            "concrete",
            h,
            _windows(rng, st.dn, h, 1),
            (0.0, st.t_ext / 2),
        )


def _tour_the_rooms(b: Building, st: _Storey) -> None:
    """Append the room detours to the tour west to east; the main block's features."""
    st.detours.sort(key=lambda d: d[0])
    for _, pts in st.detours:
        st.way += pts
    b.features += ["multi_room", "per_room_ceilings", "open_doorways_with_lintels"]
    if st.dropped:
        b.features.append("dropped_corridor_ceiling")
    if st.double:
        b.features.append("double_height_room")
    if st.south:
        b.features.append("rooms_both_sides")


def _draw_wing(rng: np.random.Generator, st: _Storey) -> _Wing:
    """The wing's rotation (15-35 deg either way), depth, 1-2 rooms and wall thickness."""
    sign = 1.0 if rng.random() < 0.5 else -1.0
    theta = sign * math.radians(_r(rng, 15.0, 35.0, 1.0))
    u = _unit(theta)
    dw = _r(rng, 4.0, 5.0)
    gap = round(dw / 2 * abs(math.sin(theta)) + 1.8, 3)
    n_wing = int(rng.integers(1, 3))
    lws = [_r(rng, 3.6, 4.8) for _ in range(n_wing)]
    hw = [_r(rng, 2.7, 3.6) for _ in range(n_wing)]
    if st.dropped:
        hw = [max(h, st.hc + 0.3) for h in hw]
    t_w = _r(rng, 0.20, 0.30, 0.01)
    return _Wing(theta, u, (-u[1], u[0]), dw, (st.length + gap, st.cw / 2), lws, hw, t_w)


def _link(bld: _Builder, st: _Storey, wg: _Wing) -> None:
    """The corridor's east end (an open doorway) and the link to the wing, cut at its angle."""
    bld.wall(
        (st.length, 0.0),
        (0.0, 1.0),
        st.cw,
        st.t_ext,
        False,
        "concrete",
        st.hc,
        [_door(st.cw / 2, 1.0, "open")],
        (st.t_south / 2, 0.0),
    )
    tan = math.tan(wg.theta)
    x_n, x_s = wg.q[0] - st.cw / 2 * tan, wg.q[0] + st.cw / 2 * tan
    link = [(st.length, 0.0), (x_s, 0.0), (x_n, st.cw), (st.length, st.cw)]
    bld.room("link", "link", link, st.hc)
    for y, x_end in ((st.cw, x_n), (0.0, x_s)):
        bld.wall(
            (st.length, y),
            (1.0, 0.0),
            x_end - st.length,
            st.t_ext,
            True,
            "concrete",
            st.hc,
            (),
            (st.t_ext / 2, 0.0),
        )


def _wing_rooms(bld: _Builder, rng: np.random.Generator, st: _Storey, wg: _Wing) -> list[_Space]:
    """The wing's entry wall (open doorway), its rooms (a window each long side), its end wall."""
    u, v, dw, t_w, hw = wg.u, wg.v, wg.dw, wg.t_w, wg.hw
    corner = wg.corner
    bld.wall(
        corner,
        v,
        dw,
        t_w,
        True,
        "concrete",
        hw[0],
        [_door(dw / 2, 1.0, "open")],
        (t_w / 2, t_w / 2),
    )
    a = 0.0
    rooms: list[_Space] = []
    n_wing = len(wg.lws)
    for j, lw in enumerate(wg.lws):
        room = _Space(f"wing_{j}", _add(corner, (a, u)), u, lw, dw, hw[j])
        bld.room(room.name, "room", room.polygon(), hw[j])
        ends = (t_w / 2 if j == 0 else 0.0, t_w / 2 if j == n_wing - 1 else 0.0)
        for side in (0.0, dw):  # the wing's two long exterior walls, one window each
            windows = _windows(rng, lw, hw[j], 1)
            bld.wall(room.at(0, side), u, lw, t_w, True, "concrete", hw[j], windows, ends)
        rooms.append(room)
        st.spaces.append((room, False))
        a += lw
    bld.wall(
        _add(corner, (a, u)),
        v,
        dw,
        t_w,
        True,
        "concrete",
        hw[-1],
        _windows(rng, dw, hw[-1], 1),
        (t_w / 2, t_w / 2),
    )
    return rooms


def _tour_the_wing(
    bld: _Builder, rng: np.random.Generator, st: _Storey, wg: _Wing, rooms: list[_Space]
) -> None:
    """The tour through the link into the wing; a second wing room behind a partition."""
    u, v, q = wg.u, wg.v, wg.q
    st.way += [
        (st.length - 0.9, st.cw / 2),
        (st.length + 0.9, st.cw / 2),
        _add(q, (-0.7, u)),
        _add(q, (1.0, u)),
        rooms[0].centre,
    ]
    if len(rooms) != 2:
        return
    mat, t = _partition(rng)
    vp = _r(rng, 1.0, wg.dw - 1.0)
    bld.wall(
        _add(wg.corner, (wg.lws[0], u)),
        v,
        wg.dw,
        t,
        False,
        mat,
        max(wg.hw),
        [_door(vp, 0.95, "open")],
        (wg.t_w / 2, wg.t_w / 2),
    )
    door = _add(wg.corner, (wg.lws[0], u), (vp, v))
    st.way += [_add(door, (-0.8, u)), _add(door, (0.8, u)), rooms[1].centre]


def _wing(bld: _Builder, rng: np.random.Generator, st: _Storey) -> None:
    """A wing rotated off the main block, reached through a link from the corridor's east end."""
    wg = _draw_wing(rng, st)
    _link(bld, st, wg)
    rooms = _wing_rooms(bld, rng, st, wg)
    _tour_the_wing(bld, rng, st, wg, rooms)
    bld.b.features.append(f"non_manhattan_wing_{abs(math.degrees(wg.theta)):.0f}deg")


def _east_exterior_wall(bld: _Builder, rng: np.random.Generator, st: _Storey) -> None:
    """No wing: the corridor's east end is exterior (a window); the tour turns there."""
    bld.wall(
        (st.length, 0.0),
        (0.0, 1.0),
        st.cw,
        st.t_ext,
        True,
        "concrete",
        st.hc,
        _windows(rng, st.cw, st.hc, 1),
        (st.t_south / 2, 0.0),
    )
    st.way.append((st.length - 0.8, st.cw / 2))


def _furnish_rooms(bld: _Builder, rng: np.random.Generator, st: _Storey) -> list[str]:
    """Furniture in every room, clear of the (already fixed) tour; the kinds placed."""
    path = _sample_path(st.way)
    spaces = st.spaces
    biggest = max(range(len(spaces)), key=lambda k: spaces[k][0].w * spaces[k][0].d)
    kinds: list[str] = []
    for k, (room, _) in enumerate(spaces):
        kinds += _furnish(bld, rng, room, path, st.column_room and k == biggest)
    return kinds


def _scene_features(
    bld: _Builder, kinds: list[str], sides: dict[str, bool], open_n: int, facing: int
) -> None:
    """Features of partitions, windows, doors, furniture and facades, in that order."""
    b = bld.b
    mats = {w.material for w in b.walls if not w.exterior}
    if "plaster" in mats:
        b.features.append("drywall_partitions")
    if "concrete" in mats:
        b.features.append("concrete_partitions")
    if open_n:
        b.features.append("windows_to_open_land")
    if facing:
        b.features.append("windows_facing_facades")
    b.features += [f"door_{leaf}" for leaf in DOOR_LEAVES if leaf in bld.leaves]
    for kind, label in (
        ("table", "tables"),
        ("desk", "desks"),
        ("shelf", "shelves"),
        ("column", "column"),
    ):
        if kind in kinds:
            b.features.append(label)
    b.features.append(
        "facades_" + "".join(k for k, v in sides.items() if v)
        if any(sides.values())
        else "no_facades"
    )


def _set_extent(b: Building) -> None:
    """The building's footprint (x0, y0, x1, y1) over its rooms and its highest ceiling [m]."""
    allxy = np.array([p for r in b.rooms for p in r.polygon])
    b.footprint = (
        float(allxy[:, 0].min()),
        float(allxy[:, 1].min()),
        float(allxy[:, 0].max()),
        float(allxy[:, 1].max()),
    )
    b.height = max(r.ceiling_z for r in b.rooms)


def make_varied_building(seed: int) -> Building:
    """One storey of the varied family, drawn from ``seed`` (see the module doc).

    The parts are built in a fixed order: every one draws from the same generator.
    """
    rng = np.random.default_rng([int(seed), 13])
    bld = _Builder()
    st = _draw_storey(rng, seed)
    _corridor(bld, st)
    for i in range(st.n_north):
        _north_room(bld, rng, st, i)
    _north_partitions(bld, rng, st)
    if st.south:
        _south_rooms(bld, rng, st)
    else:
        _south_exterior_wall(bld, rng, st)
    _end_walls(bld, rng, st)
    _tour_the_rooms(bld.b, st)
    if st.wing:
        _wing(bld, rng, st)
    else:
        _east_exterior_wall(bld, rng, st)
    kinds = _furnish_rooms(bld, rng, st)
    bld.b.waypoints = st.way
    sides = _facades(bld, rng, seed)
    open_n, facing = _window_sides(bld.b, sides)
    _scene_features(bld, kinds, sides, open_n, facing)
    _set_extent(bld.b)
    return bld.b
