"""The building's footprint: where its floor was seen, connected to where the sensor went.

Walls are searched for inside the building, so that outdoor returns seen through windows
(a facade across the street) do not become walls. A bounding box of the floor points with
their extreme percentiles cut cannot say that for a storey that is not a rectangle: a wing
set at an angle, or a room at the end of a tour whose floor a tilted-up LiDAR hardly sees,
falls in the cut tail and its walls were dropped as "outside".

:class:`Footprint` is the floor's occupancy on a ``cell_m`` grid, closed over small gaps
(furniture shadows), keeping only the parts connected to a cell the sensor stood over, and
grown by ``margin_m`` (a wall stands at the edge of the floor seen in front of it).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from scenekit.scan.geometry import F64

__all__ = ["Footprint", "column_bottoms", "seen_through"]


class Footprint:
    """Occupancy mask of the building's floor in the XY plane [m]."""

    def __init__(
        self,
        floor_xy: F64,
        sensor_xy: F64 | None,
        *,
        cell_m: float = 0.25,
        bridge_m: float = 0.5,
        margin_m: float = 0.75,
    ) -> None:
        """Rasterise ``floor_xy`` (N,2), bridge gaps up to ``bridge_m``, keep the parts under
        ``sensor_xy`` (K,2; None or empty: keep all), grow by ``margin_m`` [m]."""
        pad = int(np.ceil((bridge_m + margin_m) / cell_m)) + 1
        self.cell = cell_m
        self.lo = floor_xy.min(axis=0) - pad * cell_m
        shape = tuple(int(x) for x in np.ceil((floor_xy.max(axis=0) - self.lo) / cell_m) + pad + 1)
        occ = np.zeros(shape, dtype=bool)
        occ[tuple(self._cells(floor_xy).T)] = True
        bridge = int(np.ceil(bridge_m / cell_m))
        joined = ndimage.binary_dilation(occ, iterations=bridge) if bridge else occ
        labels, count = ndimage.label(joined)
        keep = np.ones(count + 1, dtype=bool)
        if sensor_xy is not None and len(sensor_xy):
            cells = self._cells(sensor_xy)
            ok = np.all((cells >= 0) & (cells < np.array(shape)), axis=1)
            under = np.unique(labels[tuple(cells[ok].T)])
            under = under[under > 0]
            if len(under):
                keep[:] = False
                keep[under] = True
        keep[0] = False
        mask = keep[labels] & occ
        grow = int(np.ceil(margin_m / cell_m))
        self.mask = ndimage.binary_dilation(mask, iterations=grow) if grow else mask

    def _cells(self, xy: F64) -> npt.NDArray[np.int64]:
        cells: npt.NDArray[np.int64] = np.floor(
            (np.asarray(xy, dtype=np.float64) - self.lo) / self.cell
        ).astype(np.int64)
        return cells

    def contains(self, xy: F64) -> npt.NDArray[np.bool_]:
        """Whether each point of ``xy`` (N,2) [m] lies on the footprint."""
        cells = self._cells(np.atleast_2d(xy))
        ok = np.all((cells >= 0) & (cells < np.array(self.mask.shape)), axis=1)
        out = np.zeros(len(cells), dtype=bool)
        out[ok] = self.mask[tuple(cells[ok].T)]
        return out


_COLUMN_M = 0.25  # width of the columns a face's lowest point is taken in [m]


def _column(u: F64, u0: float) -> npt.NDArray[np.int64]:
    """The ``_COLUMN_M`` column from ``u0`` that each ``u`` [m] along a face falls in."""
    cols: npt.NDArray[np.int64] = np.clip(np.floor((u - u0) / _COLUMN_M), 0, None).astype(np.int64)
    return cols


def column_bottoms(points: F64, normal: F64, u0: float) -> F64:
    """The lowest point [m] of a wall face's ``points`` (M,3) in each ``_COLUMN_M`` column
    along ``u = (-n_y, n_x, 0)`` from ``u0``; ``inf`` where a column holds no point.

    A doorway is a column empty down to the floor (its lowest point is the lintel, or none);
    under a window the wall below the sill was seen.
    """
    cols = _column(points @ np.array([-normal[1], normal[0], 0.0]), u0)
    out = np.full(int(cols.max()) + 1 if len(cols) else 0, np.inf)
    np.minimum.at(out, cols, points[:, 2])
    return out


def seen_through(
    points: F64,
    views: F64,
    faces: list[tuple[F64, float, float, float, float, float, F64]],
    *,
    sample: int = 200,
    clear_m: float = 0.05,
    below_m: float = 0.1,
) -> bool:
    """Whether most rays from ``views`` to ``points`` (M,3) [m] cross one of ``faces`` first.

    ``faces`` are accepted wall faces as (unit horizontal normal, offset, u0, u1, z0, z1,
    bottoms): the plane ``n . p = offset`` bounded along ``u = (-n_y, n_x, 0)`` and in z, and
    its :func:`column_bottoms`. A surface seen through such a face (through a window: a
    facade across the street) lies outside the building; one seen directly is inside, however
    little floor was seen in front of it. A ray crossing within ``clear_m`` of its end does
    not count (the surface is that face), nor one crossing more than ``below_m`` under the
    lowest point of its column: it went through a doorway, into the next room.
    """
    if not faces or not len(points):
        return False
    step = max(1, len(points) // sample)
    p, o = points[::step], views[::step]
    crossed = np.zeros(len(p), dtype=bool)
    for n, off, u0, u1, z0, z1, bottoms in faces:
        s_o = o @ n - off
        s_p = p @ n - off
        hit = (np.sign(s_o) != np.sign(s_p)) & (np.abs(s_p) > clear_m)
        if not hit.any():
            continue
        t = s_o[hit] / (s_o[hit] - s_p[hit])
        x = o[hit] + t[:, None] * (p[hit] - o[hit])
        u = x @ np.array([-n[1], n[0], 0.0])
        inside = (u >= u0) & (u <= u1) & (x[:, 2] >= z0) & (x[:, 2] <= z1)
        col = np.minimum(_column(u, u0), max(len(bottoms) - 1, 0))
        solid = x[:, 2] >= (bottoms[col] if len(bottoms) else np.inf) - below_m
        crossed[np.flatnonzero(hit)[inside & solid]] = True
    return bool(crossed.mean() > 0.5)
