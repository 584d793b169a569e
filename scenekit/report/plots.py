"""Report plots from a channel dataset: CIR/PDP stems and the best-beam label map (matplotlib).

Each function returns PNG bytes; nothing here imports Sionna.
"""

from __future__ import annotations

import io
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["beam_map_png", "pdp_png"]


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _png(fig: Any, dpi: int = 100) -> bytes:
    """PNG bytes of ``fig`` at ``dpi``, without a Software tag (same drawing, same bytes)."""
    buf = io.BytesIO()
    # no Software tag: the bytes depend on the inputs and the drawing, not on the install
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight", metadata={"Software": None})
    return buf.getvalue()


def _spread(n: int, k: int) -> list[int]:
    """``k`` indices spread evenly over ``range(n)``."""
    if n <= k:
        return list(range(n))
    return sorted({round(float(x)) for x in np.linspace(0, n - 1, k)})


def _mark_transmitters(
    ax: Any,
    tx: Iterable[tuple[str, Sequence[float]]],
    *,
    size: float,
    offset_pt: float,
    fontsize: float,
    label_colour: str,
    zorder: float,
) -> None:
    """Draw each ``(name, position [m])`` as a red triangle at its x, y, labelled ``offset_pt``
    points up and right; the label sits one ``zorder`` above its marker."""
    for name, p in tx:
        ax.scatter([p[0]], [p[1]], s=size, marker="^", c="red", edgecolors="white", zorder=zorder)
        ax.annotate(
            name,
            (p[0], p[1]),
            xytext=(offset_pt, offset_pt),
            textcoords="offset points",
            fontsize=fontsize,
            color=label_colour,
            zorder=zorder + 1,
        )


def pdp_png(run_dir: Path, n_receivers: int = 4) -> bytes | None:
    """Power-delay profiles: path power [dB] vs delay [ns] of a few samples (stems).

    Power is the mean of ``|a|^2`` over antenna pairs. None when the run has no samples.
    """
    import scenekit.dataset

    with scenekit.dataset.open(run_dir) as ds:
        if not len(ds):
            return None
        picks = _spread(len(ds), n_receivers)
        samples = [ds[i] for i in picks]
    plt = _plt()
    fig, axes = plt.subplots(len(samples), 1, figsize=(6.4, 1.6 * len(samples) + 0.6), sharex=True)
    axes = np.atleast_1d(axes)
    try:
        for ax, s in zip(axes, samples, strict=True):
            valid = np.asarray(s["valid"], dtype=bool)
            a = np.asarray(s["a"])
            p = np.mean(np.abs(a) ** 2, axis=(0, 1))[valid]
            tau = np.asarray(s["tau"], dtype=np.float64)[valid] * 1e9
            row = s.row
            label = (
                f"rx {row['rx_index']} ({row['rx_set']}) / {row['tx_name']}: "
                f"{'LoS' if row['los'] else 'NLoS'}, {row['path_gain_db']:.1f} dB"
            )
            if len(p):
                db = 10 * np.log10(np.maximum(p, 1e-30))
                base = float(db.min()) - 5
                ax.vlines(tau, base, db, lw=1.0)
                ax.plot(tau, db, "o", ms=2.5)
                ax.set_ylim(base, float(db.max()) + 3)
            ax.set_title(label, fontsize=8, loc="left")
            ax.set_ylabel("[dB]", fontsize=8)
            ax.grid(alpha=0.3)
        axes[-1].set_xlabel("delay [ns]")
        fig.suptitle("power-delay profiles (path power vs delay)", fontsize=9)
        return _png(fig)
    finally:
        plt.close(fig)


def beam_map_png(run_dir: Path, plan: npt.NDArray[np.float64] | None = None) -> bytes | None:
    """Top-down map of the best transmit beam per receiver (first transmitter).

    ``plan`` is optional floor-plan segments ``[n, 2, 2]`` [m]. None without beam labels.
    """
    import scenekit.dataset

    with scenekit.dataset.open(run_dir) as ds:
        rows = [r for r in ds.rows if int(r["tx_index"]) == 0 and int(r["best_beam"]) >= 0]
    if not rows:
        return None
    xy = np.array([[float(r["rx_x_m"]), float(r["rx_y_m"])] for r in rows])
    beam = np.array([int(r["best_beam"]) for r in rows])
    tx = (float(rows[0]["tx_x_m"]), float(rows[0]["tx_y_m"]))
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    try:
        if plan is not None and len(plan):
            for seg in plan:
                ax.plot(seg[:, 0], seg[:, 1], color="0.5", lw=0.8)
        n_beams = int(beam.max()) + 1
        cmap = plt.get_cmap("tab20", max(n_beams, 2))
        sc = ax.scatter(xy[:, 0], xy[:, 1], c=beam, cmap=cmap, vmin=-0.5, vmax=n_beams - 0.5, s=34)
        ax.scatter([tx[0]], [tx[1]], marker="*", c="gold", edgecolors="k", s=160, zorder=5)
        fig.colorbar(sc, ax=ax, label="best beam index", ticks=range(n_beams))
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"best-beam labels ({rows[0]['tx_name']})", fontsize=9)
        return _png(fig)
    finally:
        plt.close(fig)
