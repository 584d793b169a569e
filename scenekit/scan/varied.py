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
from dataclasses import replace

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


def make_varied_building(seed: int) -> Building:
    """One storey of the varied family, drawn from ``seed`` (see the module doc)."""
    rng = np.random.default_rng([int(seed), 13])
    bld = _Builder()
    b = bld.b
    wing = seed % 4 != 3
    south = seed % 4 in (1, 3)
    double = seed % 2 == 0
    dropped = seed % 4 != 2
    column_room = seed % 3 != 1

    cw = _r(rng, 2.1, 2.4) if wing else _r(rng, 1.8, 2.4)
    n_north = int(rng.integers(2, 4))
    widths = [_r(rng, 3.4, 4.6) for _ in range(n_north)]
    xs = [0.0]
    for w in widths:
        xs.append(round(xs[-1] + w, 4))
    length = xs[-1]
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
    leaves = list(DOOR_LEAVES[seed % 3 :] + DOOR_LEAVES[: seed % 3])

    # corridor
    corridor = _Space("corridor", (0.0, 0.0), (1.0, 0.0), length, cw, hc)
    bld.room("corridor", "corridor", corridor.polygon(), hc)
    way: list[XY] = [(0.8, cw / 2)]
    detours: list[tuple[float, list[XY]]] = []
    spaces: list[tuple[_Space, bool]] = []

    # north rooms
    for i in range(n_north):
        x0, x1 = xs[i], xs[i + 1]
        w = x1 - x0
        room = _Space(f"room_n{i}", (x0, cw), (1.0, 0.0), w, dn, heights[i])
        kind = "double" if heights[i] >= 5.0 else "room"
        bld.room(room.name, kind, room.polygon(), heights[i])
        door_w = _r(rng, 0.9, 1.0)
        du = _r(rng, 0.75 + door_w / 2, w - 0.75 - door_w / 2)
        ends = (t_ext / 2 if i == 0 else 0.0, t_ext / 2 if i == n_north - 1 else 0.0)
        bld.wall(
            (x0, cw),
            (1.0, 0.0),
            w,
            t_cn,
            False,
            mat_cn,
            max(hc, heights[i]),
            [_door(du, door_w, "open")],
            ends,
        )
        bld.wall(
            (x0, cw + dn),
            (1.0, 0.0),
            w,
            t_ext,
            True,
            "concrete",
            heights[i],
            _windows(rng, w, heights[i], 1 + int(w > 3.8), tall=kind == "double"),
            ends,
        )
        xd = x0 + du
        detours.append(
            (xd, [(xd, cw / 2), (xd, cw + 0.9), room.centre, (xd, cw + 0.9), (xd, cw / 2)])
        )
        spaces.append((room, False))
    for i in range(1, n_north):
        mat, t = _partition(rng)
        ops = []
        if rng.random() < 0.8 or i == 1:
            ops.append(
                _door(
                    _r(rng, 1.3, dn - 1.3),
                    _r(rng, 0.85, 0.95),
                    leaves.pop(0) if leaves else "flush",
                )
            )
        bld.wall(
            (xs[i], cw),
            (0.0, 1.0),
            dn,
            t,
            False,
            mat,
            max(heights[i - 1], heights[i]),
            ops,
            (t_cn / 2, t_ext / 2),
        )

    # south side: rooms or an exterior corridor wall
    if south:
        n_south = int(rng.integers(1, 3))
        cuts = [0.0, round(length * float(rng.uniform(0.4, 0.6)), 2), length][
            :: 1 if n_south == 2 else 2
        ]
        mat_cs, t_cs = _partition(rng)
        hs = [_r(rng, 2.7, 3.6) for _ in range(n_south)]
        for j in range(n_south):
            x0, x1 = cuts[j], cuts[j + 1]
            w = x1 - x0
            room = _Space(
                f"room_s{j}",
                (x0, -ds),
                (1.0, 0.0),
                w,
                ds,
                max(hs[j], hc + 0.3) if dropped else hs[j],
            )
            bld.room(room.name, "room", room.polygon(), room.h)
            door_w = _r(rng, 0.9, 1.0)
            du = _r(rng, 0.75 + door_w / 2, w - 0.75 - door_w / 2)
            ends = (t_ext / 2 if j == 0 else 0.0, t_ext / 2 if j == n_south - 1 else 0.0)
            bld.wall(
                (x0, 0.0),
                (1.0, 0.0),
                w,
                t_cs,
                False,
                mat_cs,
                max(hc, room.h),
                [_door(du, door_w, "open")],
                ends,
            )
            bld.wall(
                (x0, -ds),
                (1.0, 0.0),
                w,
                t_ext,
                True,
                "concrete",
                room.h,
                _windows(rng, w, room.h, 1 + int(w > 4.5)),
                ends,
            )
            xd = x0 + du
            detours.append((xd, [(xd, cw / 2), (xd, -0.9), room.centre, (xd, -0.9), (xd, cw / 2)]))
            spaces.append((room, False))
            if j == 0:
                bld.wall(
                    (x0, -ds),
                    (0.0, 1.0),
                    ds,
                    t_ext,
                    True,
                    "concrete",
                    room.h,
                    _windows(rng, ds, room.h, 1),
                    (t_ext / 2, t_cs / 2),
                )
            else:
                mat_p, t_p = _partition(rng)
                bld.wall(
                    (x0, -ds),
                    (0.0, 1.0),
                    ds,
                    t_p,
                    False,
                    mat_p,
                    max(room.h, spaces[-2][0].h),
                    [],
                    (t_ext / 2, t_cs / 2),
                )
        h_last = spaces[-1][0].h
        bld.wall(
            (length, -ds),
            (0.0, 1.0),
            ds,
            t_ext,
            True,
            "concrete",
            h_last,
            _windows(rng, ds, h_last, 1),
            (t_ext / 2, t_cs / 2),
        )
        t_south = t_cs
    else:
        bld.wall(
            (0.0, 0.0),
            (1.0, 0.0),
            length,
            t_ext,
            True,
            "concrete",
            hc,
            _windows(rng, length, hc, max(1, int(length // 4))),
            (t_ext / 2, t_ext / 2),
        )
        t_south = t_ext

    # west end: corridor end wall (a closed exterior door) and the first north room's wall
    west_leaf = leaves.pop(0) if leaves else DOOR_LEAVES[seed % 3]
    bld.wall(
        (0.0, 0.0),
        (0.0, 1.0),
        cw,
        t_ext,
        True,
        "concrete",
        hc,
        [_door(cw / 2, 1.0, west_leaf, 2.1)],
        (t_south / 2, 0.0),
    )
    bld.wall(
        (0.0, cw),
        (0.0, 1.0),
        dn,
        t_ext,
        True,
        "concrete",
        heights[0],
        _windows(rng, dn, heights[0], 1),
        (0.0, t_ext / 2),
    )
    bld.wall(
        (length, cw),
        (0.0, 1.0),
        dn,
        t_ext,
        True,
        "concrete",
        heights[-1],
        _windows(rng, dn, heights[-1], 1),
        (0.0, t_ext / 2),
    )

    detours.sort(key=lambda d: d[0])
    for _, pts in detours:
        way += pts
    b.features += ["multi_room", "per_room_ceilings", "open_doorways_with_lintels"]
    if dropped:
        b.features.append("dropped_corridor_ceiling")
    if double:
        b.features.append("double_height_room")
    if south:
        b.features.append("rooms_both_sides")

    theta = 0.0
    if wing:
        sign = 1.0 if rng.random() < 0.5 else -1.0
        theta = sign * math.radians(_r(rng, 15.0, 35.0, 1.0))
        u = _unit(theta)
        v = (-u[1], u[0])
        dw = _r(rng, 4.0, 5.0)
        gap = round(dw / 2 * abs(math.sin(theta)) + 1.8, 3)
        q = (length + gap, cw / 2)
        n_wing = int(rng.integers(1, 3))
        lws = [_r(rng, 3.6, 4.8) for _ in range(n_wing)]
        hw = [_r(rng, 2.7, 3.6) for _ in range(n_wing)]
        if dropped:
            hw = [max(h, hc + 0.3) for h in hw]
        # the corridor's east end: a doorway into the link
        bld.wall(
            (length, 0.0),
            (0.0, 1.0),
            cw,
            t_ext,
            False,
            "concrete",
            hc,
            [_door(cw / 2, 1.0, "open")],
            (t_south / 2, 0.0),
        )
        tan = math.tan(theta)
        x_n, x_s = q[0] - cw / 2 * tan, q[0] + cw / 2 * tan
        link = [(length, 0.0), (x_s, 0.0), (x_n, cw), (length, cw)]
        bld.room("link", "link", link, hc)
        bld.wall(
            (length, cw),
            (1.0, 0.0),
            x_n - length,
            t_ext,
            True,
            "concrete",
            hc,
            (),
            (t_ext / 2, 0.0),
        )
        bld.wall(
            (length, 0.0),
            (1.0, 0.0),
            x_s - length,
            t_ext,
            True,
            "concrete",
            hc,
            (),
            (t_ext / 2, 0.0),
        )
        t_w = _r(rng, 0.20, 0.30, 0.01)
        corner = _add(q, (-dw / 2, v))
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
        wing_rooms: list[_Space] = []
        for j in range(n_wing):
            room = _Space(f"wing_{j}", _add(corner, (a, u)), u, lws[j], dw, hw[j])
            bld.room(room.name, "room", room.polygon(), hw[j])
            ends = (t_w / 2 if j == 0 else 0.0, t_w / 2 if j == n_wing - 1 else 0.0)
            for side in (0.0, dw):  # the wing's two long exterior walls, one window each
                windows = _windows(rng, lws[j], hw[j], 1)
                bld.wall(room.at(0, side), u, lws[j], t_w, True, "concrete", hw[j], windows, ends)
            wing_rooms.append(room)
            spaces.append((room, False))
            a += lws[j]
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
        way += [
            (length - 0.9, cw / 2),
            (length + 0.9, cw / 2),
            _add(q, (-0.7, u)),
            _add(q, (1.0, u)),
            wing_rooms[0].centre,
        ]
        if n_wing == 2:
            mat, t = _partition(rng)
            vp = _r(rng, 1.0, dw - 1.0)
            bld.wall(
                _add(corner, (lws[0], u)),
                v,
                dw,
                t,
                False,
                mat,
                max(hw),
                [_door(vp, 0.95, "open")],
                (t_w / 2, t_w / 2),
            )
            door = _add(corner, (lws[0], u), (vp, v))
            way += [_add(door, (-0.8, u)), _add(door, (0.8, u)), wing_rooms[1].centre]
        b.features.append(f"non_manhattan_wing_{abs(math.degrees(theta)):.0f}deg")
    else:
        bld.wall(
            (length, 0.0),
            (0.0, 1.0),
            cw,
            t_ext,
            True,
            "concrete",
            hc,
            _windows(rng, cw, hc, 1),
            (t_south / 2, 0.0),
        )
        way.append((length - 0.8, cw / 2))

    # furniture, clear of the tour (the tour is fixed first)
    path = _sample_path(way)
    biggest = max(range(len(spaces)), key=lambda k: spaces[k][0].w * spaces[k][0].d)
    kinds: list[str] = []
    for k, (room, _) in enumerate(spaces):
        kinds += _furnish(bld, rng, room, path, column_room and k == biggest)
    b.waypoints = way

    sides = _facades(bld, rng, seed)
    open_n, facing = _window_sides(b, sides)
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
    allxy = np.array([p for r in b.rooms for p in r.polygon])
    b.footprint = (
        float(allxy[:, 0].min()),
        float(allxy[:, 1].min()),
        float(allxy[:, 0].max()),
        float(allxy[:, 1].max()),
    )
    b.height = max(r.ceiling_z for r in b.rooms)
    return b
