"""The run's radio maps for the report: heatmaps [dB] over the plan, twin | ground truth | difference.

Read from ``channels.h5`` (``radio_maps/<name>``, :class:`scenekit.dataset.reader.RadioMap`):
one PNG per (map, transmitter). Horizontal planar maps are drawn as images over the floor
plan; other maps (tilted planes, mesh surfaces) as coloured cell centres. Nothing here
imports Sionna.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit.report.plots import _mark_transmitters, _plt, _png

__all__ = ["DYNAMIC_RANGE_DB", "MapFigure", "MapStats", "radio_map_figures"]

F64 = npt.NDArray[np.float64]
DYNAMIC_RANGE_DB = 80.0
"""Colour range of the path-gain panels below the strongest cell [dB]."""


@dataclass(frozen=True)
class MapStats:
    """Twin - GT path gain over the cells where both received energy [dB]."""

    cells: int
    rmse_db: float | None
    mean_db: float | None
    cells_one_run_only: int


@dataclass(frozen=True)
class MapFigure:
    """One figure: map ``name``, transmitter ``tx``, PNG bytes, and the twin-vs-GT stats."""

    name: str
    tx: str
    png: bytes
    stats: MapStats | None


def _db(path_gain: npt.NDArray[Any]) -> F64:
    with np.errstate(divide="ignore", invalid="ignore"):
        out = 10 * np.log10(np.asarray(path_gain, dtype=np.float64))
    return np.where(np.isfinite(out), out, np.nan)


def _horizontal_planar(attrs: dict[str, Any], centers: npt.NDArray[Any]) -> bool:
    orient = np.asarray(attrs.get("orientation_rad", (0.0, 0.0, 0.0)), dtype=np.float64)
    return (
        str(attrs.get("kind", "planar")) == "planar"
        and centers.ndim == 3
        and bool(np.all(np.abs(orient[1:]) < 1e-6))
    )


def _extent(centers: npt.NDArray[Any]) -> tuple[list[float], bool, bool]:
    """imshow extent [m] of a planar grid of cell centres ``[y, x, 3]`` and its flips."""
    x, y = centers[..., 0], centers[..., 1]
    dx = float(abs(x[0, 1] - x[0, 0])) if x.shape[1] > 1 else 1.0
    dy = float(abs(y[1, 0] - y[0, 0])) if y.shape[0] > 1 else 1.0
    fx = bool(x.shape[1] > 1 and x[0, 1] < x[0, 0])
    fy = bool(y.shape[0] > 1 and y[1, 0] < y[0, 0])
    ext = [
        float(x.min()) - dx / 2,
        float(x.max()) + dx / 2,
        float(y.min()) - dy / 2,
        float(y.max()) + dy / 2,
    ]
    return ext, fx, fy


def _panel(
    ax: Any,
    values: F64,
    centers: npt.NDArray[Any],
    planar: bool,
    *,
    cmap: str,
    vmin: float,
    vmax: float,
) -> Any:
    if planar:
        img = values
        ext, fx, fy = _extent(centers)
        if fx:
            img = img[:, ::-1]
        if fy:
            img = img[::-1, :]
        return ax.imshow(
            img,
            origin="lower",
            extent=ext,
            cmap=cmap,
            vmin=vmin,
            vmax=vmax,
            interpolation="nearest",
        )
    xy = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    v = values.reshape(-1)
    ok = np.isfinite(v)
    return ax.scatter(
        xy[ok, 0],
        xy[ok, 1],
        c=v[ok],
        cmap=cmap,
        vmin=vmin,
        vmax=vmax,
        s=8,
        marker="s",
        edgecolors="none",
    )


def _overlay(
    ax: Any,
    segments: F64 | None,
    tx: Sequence[tuple[str, tuple[float, float, float]]],
    rx_xy: F64 | None,
) -> None:
    from matplotlib.collections import LineCollection

    if segments is not None and len(segments):
        ax.add_collection(LineCollection(list(segments), colors="white", linewidths=1.0))
        ax.add_collection(LineCollection(list(segments), colors="black", linewidths=0.5))
    if rx_xy is not None and len(rx_xy):
        ax.scatter(rx_xy[:, 0], rx_xy[:, 1], s=5, c="tab:orange", edgecolors="none", zorder=3)
    _mark_transmitters(ax, tx, size=70, offset_pt=4, fontsize=7, label_colour="white", zorder=4)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]", fontsize=8)
    ax.set_ylabel("y [m]", fontsize=8)
    ax.tick_params(labelsize=7)


def _limits(centers: npt.NDArray[Any], planar: bool) -> tuple[float, float, float, float]:
    """x0, x1, y0, y1 [m] of the map: the cells' outer edges (planar) or centres' range."""
    if planar:
        ext, _, _ = _extent(centers)
        return (ext[0], ext[1], ext[2], ext[3])
    xy = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    lo, hi = np.nanmin(xy, axis=0), np.nanmax(xy, axis=0)
    pad = 0.02 * float(max(hi[0] - lo[0], hi[1] - lo[1], 1.0))
    return (float(lo[0]) - pad, float(hi[0]) + pad, float(lo[1]) - pad, float(hi[1]) + pad)


def _clip(ax: Any, lims: tuple[float, float, float, float]) -> None:
    """Every panel shows the map's area, whatever the plan outline spans."""
    ax.set_xlim(lims[0], lims[1])
    ax.set_ylim(lims[2], lims[3])


def _colorbar(fig: Any, ax: Any, mappable: Any, label: str) -> None:
    """A colour bar as tall as the (equal-aspect) map, right of it."""
    from mpl_toolkits.axes_grid1 import make_axes_locatable

    cax = make_axes_locatable(ax).append_axes("right", size="4%", pad=0.08)
    fig.colorbar(mappable, cax=cax, label=label)


def _stats(twin_db: F64, gt_db: F64) -> MapStats:
    both = np.isfinite(twin_db) & np.isfinite(gt_db)
    one = np.isfinite(twin_db) ^ np.isfinite(gt_db)
    d = (twin_db - gt_db)[both]
    return MapStats(
        cells=int(both.sum()),
        rmse_db=float(np.sqrt(np.mean(d**2))) if len(d) else None,
        mean_db=float(np.mean(d)) if len(d) else None,
        cells_one_run_only=int(one.sum()),
    )


def _figure(
    name: str,
    tx_name: str,
    z_m: float,
    twin_db: F64,
    gt_db: F64 | None,
    centers: npt.NDArray[Any],
    planar: bool,
    *,
    plan_twin: F64 | None,
    plan_gt: F64 | None,
    tx: Sequence[tuple[str, tuple[float, float, float]]],
    rx_xy: F64 | None,
    frequency_hz: float,
) -> MapFigure:
    plt = _plt()
    panels = 1 if gt_db is None else 3
    lims = _limits(centers, planar)
    aspect = (lims[3] - lims[2]) / max(lims[1] - lims[0], 1e-9)
    height = min(max(2.6, 5.4 * 0.62 * aspect + 1.2), 6.0)  # [in]: the maps fill the figure
    fig, axes = plt.subplots(1, panels, figsize=(5.4 * panels, height), squeeze=False)
    fig.subplots_adjust(wspace=0.45)
    axes = axes[0]
    stats = None
    try:
        stack = [twin_db] if gt_db is None else [twin_db, gt_db]
        finite = np.concatenate([a[np.isfinite(a)] for a in stack])
        vmax = float(finite.max()) if finite.size else 0.0
        vmin = max(float(finite.min()), vmax - DYNAMIC_RANGE_DB) if finite.size else -1.0
        im = _panel(axes[0], twin_db, centers, planar, cmap="viridis", vmin=vmin, vmax=vmax)
        _overlay(axes[0], plan_twin, tx, rx_xy)
        _clip(axes[0], lims)
        axes[0].set_title("twin", fontsize=9)
        _colorbar(fig, axes[0], im, "path gain [dB]")
        if gt_db is not None:
            im = _panel(axes[1], gt_db, centers, planar, cmap="viridis", vmin=vmin, vmax=vmax)
            _overlay(axes[1], plan_gt, tx, rx_xy)
            _clip(axes[1], lims)
            axes[1].set_title("ground truth", fontsize=9)
            _colorbar(fig, axes[1], im, "path gain [dB]")
            diff = twin_db - gt_db
            stats = _stats(twin_db, gt_db)
            fin = np.abs(diff[np.isfinite(diff)])
            lim = max(1.0, float(np.ceil(np.percentile(fin, 98)))) if fin.size else 1.0
            im = _panel(axes[2], diff, centers, planar, cmap="RdBu_r", vmin=-lim, vmax=lim)
            _overlay(axes[2], plan_gt, tx, rx_xy)
            _clip(axes[2], lims)
            axes[2].set_facecolor("0.85")
            rms = f"RMS {stats.rmse_db:.2f} dB" if stats.rmse_db is not None else "no common cell"
            axes[2].set_title(f"twin - ground truth ({rms})", fontsize=9)
            _colorbar(fig, axes[2], im, "difference [dB]")
        fig.suptitle(
            f"radio map {name}: path gain from {tx_name} at z = {z_m:g} m, "
            f"{frequency_hz / 1e9:g} GHz",
            fontsize=10,
        )
        return MapFigure(name, tx_name, _png(fig, dpi=110), stats)
    finally:
        plt.close(fig)


def radio_map_figures(
    dataset: Path,
    gt_dataset: Path | None = None,
    *,
    transmitters: Sequence[tuple[str, tuple[float, float, float]]] = (),
    plan_twin: F64 | None = None,
    plan_gt: F64 | None = None,
    frequency_hz: float = 0.0,
) -> list[MapFigure]:
    """One figure per (radio map, transmitter) of run ``dataset`` [+ the GT run's same map].

    ``transmitters`` are ``(name, position [m])`` in the config's order (the maps' tx axis);
    ``plan_*`` floor-plan segments ``[n, 2, 2]`` [m]. An unreadable run gives no figures.
    """
    import scenekit.dataset

    out: list[MapFigure] = []
    try:
        with scenekit.dataset.open(dataset) as ds:
            maps = [ds.radio_map(n) for n in ds.radio_map_names()]
            rx_xy = np.array(
                sorted({(float(r["rx_x_m"]), float(r["rx_y_m"])) for r in ds.rows}),
                dtype=np.float64,
            ).reshape(-1, 2)
    except Exception:  # decoration: never fail the report for it
        return out
    gt_maps: dict[str, Any] = {}
    if gt_dataset is not None and (gt_dataset / "manifest.csv").is_file():
        try:
            with scenekit.dataset.open(gt_dataset) as dg:
                gt_maps = {n: dg.radio_map(n) for n in dg.radio_map_names()}
        except Exception:
            gt_maps = {}
    for m in maps:
        centers = np.asarray(m.cell_centers)
        planar = _horizontal_planar(m.attrs, centers)
        twin_db = _db(m.path_gain)
        gt = gt_maps.get(m.name)
        gt_db = (
            _db(gt.path_gain)
            if gt is not None and gt.path_gain.shape == m.path_gain.shape
            else None
        )
        z = float(np.asarray(m.attrs.get("center_m", (0, 0, np.nan)), dtype=np.float64)[2])
        if not np.isfinite(z):
            z = float(np.nanmedian(centers.reshape(-1, 3)[:, 2]))
        for t in range(twin_db.shape[0]):
            name, pos = transmitters[t] if t < len(transmitters) else (f"tx{t}", (np.nan,) * 3)
            out.append(
                _figure(
                    m.name,
                    name,
                    z,
                    twin_db[t],
                    None if gt_db is None else gt_db[t],
                    centers,
                    planar,
                    plan_twin=plan_twin,
                    plan_gt=plan_gt,
                    tx=[(name, pos)] if np.isfinite(pos[0]) else [],
                    rx_xy=rx_xy,
                    frequency_hz=frequency_hz,
                )
            )
    return out
