"""Rooms from the floor plan, and each room's own ceiling.

A storey is rarely one ceiling height: a corridor's dropped ceiling, a double-height hall, a
meeting room a step higher. The floor points are rasterised on a grid in the building's frame,
the walls drawn across it as barriers (doorways included: a doorway is an opening in a wall,
not a gap between walls), and the connected free cells are the rooms. Each room takes the
horizontal plane that covers most of it above its sensor path and its walls' observed tops;
a room whose ceiling was never seen (a level LiDAR) gets an inferred one, marked with why.
Every cell of the building's rectangle then joins its nearest room, so the ceilings tile the
plan without slits.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from scenekit.scan.geometry import F64, I64, merge_meshes, quad_mesh

__all__ = ["RoomModel", "RoomPlan", "room_plan"]

MIN_ROOM_M2 = 1.5
"""Smaller free components (a shelf's footprint, a niche) join their neighbours [m^2]."""
TILE_REACH_M = 1.5
"""Cells this close to a room join it (walls, holes, furniture shadows); farther ones are
outside the building and get no ceiling [m]."""
MIN_COVERAGE = 0.08
"""A horizontal plane is a room's ceiling when it covers at least this share of the room."""
MIN_SPARSE_POINTS = 20
"""Returns in one flat level above a room's walls that make it the room's ceiling."""
STOREY_MAX_M = 4.0
"""A ceiling higher than this over the floor is a hall's or an atrium's: a device under it
raises its own room's ceiling only, not the storey's [m]."""
MAX_DEVICE_HEIGHT_M = 10.0
"""A device higher than this over the floor is on another storey (or outdoors): it says
nothing about this storey's ceilings [m]."""


@dataclass
class RoomModel:
    """One room of the plan: its cells and its ceiling."""

    label: int
    area_m2: float
    ceiling_z: float
    inferred: str | None  # why the ceiling is inferred (None: observed)
    coverage: float  # share of the room's cells the chosen ceiling plane covers
    sensor_z: float | None  # highest sensor position inside the room [m]
    wall_top_z: float | None  # highest wall return bounding the room [m]
    raised_by_device: bool = False  # the inferred ceiling was raised over a mounted device


@dataclass
class RoomPlan:
    """Rooms on a grid in the building frame (``axes`` rotates world xy into it)."""

    axes: F64  # (2, 2)
    lo: F64  # grid origin in the building frame [m]
    cell_m: float
    labels: npt.NDArray[np.int64]  # (nx, ny): room label of every cell (0: outside the plan)
    rooms: list[RoomModel]

    def label_at(self, xy: F64) -> npt.NDArray[np.int64]:
        """Room labels at world points ``xy`` (N, 2); 0 outside the grid."""
        ij = np.floor(((xy @ self.axes.T) - self.lo) / self.cell_m).astype(np.int64)
        ok = (
            (ij >= 0).all(axis=1)
            & (ij[:, 0] < self.labels.shape[0])
            & (ij[:, 1] < self.labels.shape[1])
        )
        out = np.zeros(len(xy), dtype=np.int64)
        out[ok] = self.labels[ij[ok, 0], ij[ok, 1]]
        return out

    def ceiling_at(self, xy: F64, default: float) -> F64:
        """The ceiling height over world points ``xy`` (N, 2) [m]; ``default`` outside rooms."""
        by_label = np.full(int(self.labels.max()) + 1, default, dtype=np.float64)
        for r in self.rooms:
            by_label[r.label] = r.ceiling_z
        return by_label[self.label_at(xy)]

    def room_ceiling_at(self, xy: F64) -> F64:
        """The ceiling height of the room over each point [m]; NaN outside every room."""
        return self.ceiling_at(xy, float("nan"))

    @property
    def distinct(self) -> bool:
        """Whether the rooms' ceilings differ (by more than 5 cm)."""
        zs = [r.ceiling_z for r in self.rooms]
        return bool(zs) and max(zs) - min(zs) > 0.05

    def ceiling_meshes(self) -> list[tuple[RoomModel, F64, I64]]:
        """One downward-facing mesh per room at its height: a quad per run of cells in a row."""
        out = []
        for room in self.rooms:
            quads = []
            for i in range(self.labels.shape[0]):
                row = self.labels[i] == room.label
                if not row.any():
                    continue
                edges = np.flatnonzero(np.diff(np.concatenate([[0], row.astype(np.int8), [0]])))
                for j0, j1 in zip(edges[::2], edges[1::2], strict=True):
                    x0, x1 = self.lo[0] + i * self.cell_m, self.lo[0] + (i + 1) * self.cell_m
                    y0, y1 = self.lo[1] + j0 * self.cell_m, self.lo[1] + j1 * self.cell_m
                    local = np.array([[x0, y1], [x1, y1], [x1, y0], [x0, y0]])  # faces down
                    world = local @ self.axes
                    quads.append(quad_mesh(np.column_stack([world, np.full(4, room.ceiling_z)])))
            if quads:
                out.append((room, *merge_meshes(quads)))
        return out


def _observed_top(z: F64, k: int = 20) -> float | None:
    """How high a room's walls were seen [m]: the ``k``-th highest wall return (a handful
    of stray points cannot raise it; the few rays that reach a tall room's upper walls do)."""
    if len(z) < 3 * k:
        return None
    return float(np.partition(z, len(z) - k)[len(z) - k])


def _sparse_ceiling(points: F64, n_cells: int, gap_m: float = 0.05) -> tuple[float, float] | None:
    """(coverage proxy, height) of the densest flat level among a room's returns above its
    walls' observed tops: a ceiling seen by a few rays, too sparse for a plane fit."""
    if len(points) < MIN_SPARSE_POINTS:
        return None
    z = np.sort(points[:, 2])
    parts = np.split(z, np.flatnonzero(np.diff(z) > gap_m) + 1)
    level = max(parts, key=len)
    if len(level) < MIN_SPARSE_POINTS or float(level[-1] - level[0]) > 0.15:
        return None
    return min(1.0, len(level) / max(n_cells, 1)), float(np.median(level))


def _wall_cells(
    walls: Sequence[tuple[F64, F64, float, float, float]],
    axes: F64,
    lo: F64,
    shape: tuple[int, int],
    cell_m: float,
) -> npt.NDArray[np.bool_]:
    """Cells a wall (origin, direction, u0, u1, thickness) passes through."""
    block = np.zeros(shape, dtype=bool)
    for origin, direction, u0, u1, thickness in walls:
        n = max(2, int(np.ceil((u1 - u0) / (0.25 * cell_m))) + 1)
        us = np.linspace(u0, u1, n)
        normal = np.array([direction[1], -direction[0]])
        half = max(0.5 * thickness, 0.5 * cell_m)
        for s in np.linspace(-half, half, max(2, int(np.ceil(2 * half / (0.5 * cell_m))) + 1)):
            pts = origin[None, :2] + us[:, None] * direction[None, :2] + s * normal[None, :]
            ij = np.floor(((pts @ axes.T) - lo) / cell_m).astype(np.int64)
            ok = (ij >= 0).all(axis=1) & (ij[:, 0] < shape[0]) & (ij[:, 1] < shape[1])
            block[ij[ok, 0], ij[ok, 1]] = True
    return block


def room_plan(
    floor_xy: F64,
    walls: Sequence[tuple[F64, F64, float, float, float]],
    axes: F64,
    rect_lo: F64,
    rect_hi: F64,
    horizontal: Sequence[tuple[float, F64]],
    vertical_points: F64,
    sensors: F64 | None,
    floor_z: float,
    cloud: F64,
    default_ceiling: tuple[float, str | None],
    *,
    lowest_above_sensor_m: float,
    storey_prior_m: float,
    vertical_views: F64 | None = None,
    devices: F64 | None = None,
    device_clearance_m: float = 0.3,
    cell_m: float = 0.2,
) -> RoomPlan:
    """Segment the plan into rooms and give each its ceiling.

    ``floor_xy`` are floor returns (N, 2) [m]; ``walls`` the reconstructed walls; ``axes`` /
    ``rect_lo`` / ``rect_hi`` the building frame and its rectangle; ``horizontal`` the
    horizontal planes as (z [m], points (M, 3)); ``vertical_points`` wall returns (K, 3),
    ``vertical_views`` the sensor position that saw each (K, 3): a return counts for the
    room it lies in only when it was seen from inside that room (a partition's far side,
    up to a double-height room's ceiling, is no wall top of the corridor's);
    ``sensors`` the sensor positions (S, 3); ``cloud`` every return (N, 3), for ceilings too
    sparse for a plane fit (a double-height room seen from below); ``default_ceiling`` the
    storey-wide estimate
    (height, why inferred) a room falls back to when it has no evidence of its own;
    ``devices`` (D, 3) are devices known to hang in the building (access points): an
    inferred ceiling over one is raised to ``device_clearance_m`` above it [m], and the
    other inferred rooms to the highest such height within :data:`STOREY_MAX_M`.
    """
    from scipy import ndimage

    shape = tuple(int(x) for x in np.maximum(np.ceil((rect_hi - rect_lo) / cell_m), 1))
    nx, ny = shape[0], shape[1]
    occ = np.zeros((nx, ny), dtype=bool)

    def grid_cells(points_xy: F64) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.bool_]]:
        """Grid indices (N, 2) of world points ``points_xy`` (N, 2), and which are on it."""
        g = np.floor(((points_xy @ axes.T) - rect_lo) / cell_m).astype(np.int64)
        return g, (g >= 0).all(axis=1) & (g[:, 0] < nx) & (g[:, 1] < ny)

    ij, ok = grid_cells(floor_xy)
    occ[ij[ok, 0], ij[ok, 1]] = True
    occ = ndimage.binary_closing(occ, iterations=3, border_value=0)  # furniture shadows
    occ = ndimage.binary_fill_holes(occ)
    block = _wall_cells(walls, axes, rect_lo, (nx, ny), cell_m)
    free = occ & ~block
    # returns within a cell of a wall are the wall's: the top ring of a level LiDAR draws a
    # flat band round a room on its walls, which is no ceiling
    at_wall = ndimage.binary_dilation(block, iterations=1)
    labels, count = ndimage.label(free)  # 4-connected: walls close rooms, doorways included
    cell_area = cell_m * cell_m
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    keep = [k for k in range(1, count + 1) if sizes[k] * cell_area >= MIN_ROOM_M2]
    remap = np.zeros(count + 1, dtype=np.int64)
    for new, k in enumerate(keep, start=1):
        remap[k] = new
    labels = remap[labels]
    if not keep:
        labels = np.where(occ, 1, 0).astype(np.int64)
        keep = [1]
    # wall cells and small holes join their nearest room, so ceilings meet over the walls;
    # what lies farther from every room (outside the exterior walls) gets no ceiling
    dist, (ii, jj) = ndimage.distance_transform_edt(labels == 0, return_indices=True)
    labels = np.where(dist * cell_m <= TILE_REACH_M, labels[ii, jj], 0)

    def cells_of(points_xy: F64) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.bool_]]:
        g, inside = grid_cells(points_xy)
        lab = np.zeros(len(points_xy), dtype=np.int64)
        lab[inside] = labels[g[inside, 0], g[inside, 1]]
        return lab, inside

    plane_cells: list[tuple[float, npt.NDArray[np.int64]]] = []  # (z, room label per cell)
    for z, pts in horizontal:
        if z <= floor_z + 0.5 or len(pts) == 0:
            continue
        g, inside = grid_cells(pts[:, :2])
        flat = np.unique(g[inside, 0] * ny + g[inside, 1])
        flat = flat[~at_wall.ravel()[flat]]
        plane_cells.append((z, labels.ravel()[flat]))
    wall_lab, _ = (
        cells_of(vertical_points[:, :2]) if len(vertical_points) else (np.zeros(0, np.int64), None)
    )
    if vertical_views is not None and len(vertical_points):
        seen_from, _ = cells_of(vertical_views[:, :2])
        wall_lab = np.where(seen_from == wall_lab, wall_lab, 0)
    high = cloud[cloud[:, 2] > floor_z + 2.1]
    if len(high):
        g, inside = grid_cells(high[:, :2])
        clear = np.ones(len(high), dtype=bool)
        clear[inside] = ~at_wall[g[inside, 0], g[inside, 1]]
        high = high[clear]
    high_lab = cells_of(high[:, :2])[0] if len(high) else np.zeros(0, np.int64)
    sensor_lab = cells_of(sensors[:, :2])[0] if sensors is not None and len(sensors) else None
    dev = np.zeros((0, 3)) if devices is None else np.asarray(devices, dtype=np.float64)
    dev = dev[(dev[:, 2] > floor_z) & (dev[:, 2] < floor_z + MAX_DEVICE_HEIGHT_M)]
    dev_lab = cells_of(dev[:, :2])[0] if len(dev) else np.zeros(0, np.int64)
    # the highest device in the plan under a storey's height tells the rooms nobody saw
    in_storey = (dev_lab > 0) & (dev[:, 2] + device_clearance_m <= floor_z + STOREY_MAX_M)
    storey_dev = float(dev[in_storey, 2].max()) if in_storey.any() else None
    rooms: list[RoomModel] = []
    base_z, base_why = default_ceiling
    for label in range(1, len(keep) + 1):
        n_cells = int((labels == label).sum())
        s_z = (
            float(sensors[sensor_lab == label, 2].max())
            if sensors is not None and sensor_lab is not None and (sensor_lab == label).any()
            else None
        )
        near = wall_lab == label
        w_top = _observed_top(vertical_points[near, 2])
        lowest = floor_z + 0.5
        if s_z is not None:
            lowest = max(lowest, s_z + lowest_above_sensor_m)
        if w_top is not None:
            lowest = max(lowest, w_top - 0.15)
        best: tuple[float, float] | None = None  # (coverage, z)
        for z, labs in plane_cells:
            if z < lowest:
                continue
            cover = float((labs == label).sum()) / max(n_cells, 1)
            if cover >= MIN_COVERAGE and (best is None or cover > best[0]):
                best = (cover, z)
        if best is None:
            best = _sparse_ceiling(high[(high_lab == label) & (high[:, 2] >= lowest)], n_cells)
        if best is not None:
            rooms.append(RoomModel(label, n_cells * cell_area, best[1], None, best[0], s_z, w_top))
            continue
        z = max(base_z, floor_z + storey_prior_m) if base_why is not None else base_z
        parts = []
        if w_top is not None and w_top > z:
            z = w_top
            parts.append(f"the room's highest wall return {w_top:.2f} m")
        if s_z is not None and s_z + lowest_above_sensor_m > z:
            z = s_z + lowest_above_sensor_m
            parts.append(f"sensor at {s_z:.2f} m")
        d_z = float(dev[dev_lab == label, 2].max()) if (dev_lab == label).any() else None
        raised = False
        if d_z is not None and d_z + device_clearance_m > z:
            raised = True
            z = d_z + device_clearance_m
            parts.append(f"a transmitter at {d_z:.2f} m")
        elif storey_dev is not None and storey_dev + device_clearance_m > z:
            # the storey's height: a room nobody saw is more likely as tall as the one
            # whose access point says how tall it is than the generic prior
            raised = True
            z = storey_dev + device_clearance_m
            parts.append(f"a transmitter at {storey_dev:.2f} m in another room")
        why = base_why or "no ceiling plane seen over this room"
        if parts:
            why = f"no ceiling plane seen over this room; put at {z:.2f} m from " + ", ".join(parts)
        if s_z is None:  # no ceiling seen and never walked into: floor seen outside, no room
            labels[labels == label] = 0
            continue
        rooms.append(RoomModel(label, n_cells * cell_area, z, why, 0.0, s_z, w_top, raised))
    return RoomPlan(axes=axes, lo=rect_lo, cell_m=cell_m, labels=labels, rooms=rooms)
