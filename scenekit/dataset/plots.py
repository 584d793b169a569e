"""Top-down radio-map heatmaps [dB] with the floor-plan outline and device markers (matplotlib).

No Sionna here: the caller passes the map arrays, scene triangles and device positions. PNGs
are written atomically.
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit.atomic import write_bytes_atomic

__all__ = ["floor_plan_segments", "heatmap_axes", "save_heatmap_png"]

Mesh = tuple[npt.NDArray[np.floating], npt.NDArray[np.integer]]


def floor_plan_segments(meshes: Mapping[str, Mesh], z_m: float) -> npt.NDArray[np.float64]:
    """Where the plane ``z = z_m`` cuts the scene's triangles: segments ``[n, 2, 2]`` (x, y) [m]."""
    out: list[npt.NDArray[np.float64]] = []
    for v, f in meshes.values():
        if len(f) == 0:
            continue
        tri = np.asarray(v, dtype=np.float64)[np.asarray(f)]  # [m, 3, 3]
        d = tri[:, :, 2] - z_m
        crosses = (d.min(axis=1) < 0) & (d.max(axis=1) > 0)
        tri, d = tri[crosses], d[crosses]
        if not len(tri):
            continue
        pts = []
        for i, j in ((0, 1), (1, 2), (2, 0)):
            di, dj = d[:, i], d[:, j]
            edge = (di * dj) < 0
            t = np.where(edge, di / np.where(edge, di - dj, 1.0), np.nan)
            p = tri[:, i, :2] + t[:, None] * (tri[:, j, :2] - tri[:, i, :2])
            pts.append(p)
        p = np.stack(pts, axis=1)  # [m, 3 edges, 2]
        for row in p:
            ok = row[~np.isnan(row[:, 0])]
            if len(ok) >= 2:
                out.append(ok[:2])
    return np.asarray(out).reshape(-1, 2, 2)


def _extent(cell_centers: npt.NDArray[np.floating]) -> tuple[list[float], bool, bool]:
    x = cell_centers[..., 0]
    y = cell_centers[..., 1]
    dx = float(abs(x[0, 1] - x[0, 0])) if x.shape[1] > 1 else 1.0
    dy = float(abs(y[1, 0] - y[0, 0])) if y.shape[0] > 1 else 1.0
    flip_x = x.shape[1] > 1 and x[0, 1] < x[0, 0]
    flip_y = y.shape[0] > 1 and y[1, 0] < y[0, 0]
    ext = [
        float(x.min()) - dx / 2,
        float(x.max()) + dx / 2,
        float(y.min()) - dy / 2,
        float(y.max()) + dy / 2,
    ]
    return ext, bool(flip_x), bool(flip_y)


def heatmap_axes(
    ax: Any,
    values_db: npt.NDArray[np.floating] | None,
    cell_centers: npt.NDArray[np.floating] | None,
    segments: npt.NDArray[np.floating],
    tx_xy: npt.NDArray[np.floating],
    rx_xy: npt.NDArray[np.floating] | None = None,
    *,
    dynamic_range_db: float = 100.0,
    label: str = "path gain [dB]",
) -> Any:
    """Draw a heatmap (if given), the outline, tx (red triangles) and rx (dots) on ``ax``."""
    from matplotlib.collections import LineCollection

    image = None
    if values_db is not None and cell_centers is not None:
        img = np.where(np.isfinite(values_db), values_db, np.nan).astype(np.float64)
        ext, fx, fy = _extent(cell_centers)
        if fx:
            img = img[:, ::-1]
        if fy:
            img = img[::-1, :]
        finite = img[np.isfinite(img)]
        vmax = float(finite.max()) if finite.size else 0.0
        vmin = max(float(finite.min()), vmax - dynamic_range_db) if finite.size else -1.0
        image = ax.imshow(
            img,
            origin="lower",
            extent=ext,
            cmap="viridis",
            vmin=vmin,
            vmax=vmax,
            interpolation="nearest",
        )
        ax.figure.colorbar(image, ax=ax, label=label, shrink=0.85)
    if len(segments):
        ax.add_collection(LineCollection(list(segments), colors="white", linewidths=0.8))
        ax.add_collection(LineCollection(list(segments), colors="black", linewidths=0.4))
    if rx_xy is not None and len(rx_xy):
        ax.scatter(
            rx_xy[:, 0], rx_xy[:, 1], s=6, c="tab:orange", edgecolors="none", label="rx", zorder=3
        )
    if len(tx_xy):
        ax.scatter(
            tx_xy[:, 0],
            tx_xy[:, 1],
            s=60,
            marker="^",
            c="red",
            edgecolors="white",
            label="tx",
            zorder=4,
        )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    if image is None and len(segments):
        ax.autoscale()
    return image


def save_heatmap_png(
    path: Path,
    values_db: npt.NDArray[np.floating],
    cell_centers: npt.NDArray[np.floating],
    segments: npt.NDArray[np.floating],
    tx_xy: npt.NDArray[np.floating],
    rx_xy: npt.NDArray[np.floating] | None,
    title: str,
    *,
    label: str = "path gain [dB]",
    dpi: int = 110,
) -> Path:
    """Write one top-down heatmap PNG atomically; returns ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 6.0))
    try:
        heatmap_axes(ax, values_db, cell_centers, segments, tx_xy, rx_xy, label=label)
        ax.set_title(title)
        handles, _ = ax.get_legend_handles_labels()
        if handles:
            ax.legend(loc="upper right", fontsize=8)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    finally:
        plt.close(fig)
    write_bytes_atomic(path, buf.getvalue())
    return path
