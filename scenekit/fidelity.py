"""Twin fidelity: compare a digital twin's channel dataset with the ground truth's, sample by sample.

Both runs must come from the same simulate config (same transmitters, receivers, codebook),
one on the twin scene and one on the ground-truth scene. Samples are paired by
``sample_id``; positions are checked to agree. Metrics (``FidelityResult.metrics``):

* ``path_gain_db``: error twin - GT [dB] over samples where both have a path: ``rmse``,
  ``p95_abs`` (95th percentile of the absolute error), ``mean`` (bias), ``mae``, ``max_abs``;
  samples with a path in only one run are counted (``path_only_twin``, ``path_only_gt``).
* ``delay_spread_ns``: the same statistics of the RMS delay-spread error [ns].
* ``los``: share of samples whose LoS flag agrees, and the confusion counts.
* ``beams``: ``top1`` (twin best beam = GT best beam), ``top_k`` (GT best beam among the
  twin's top k), and ``loss_db`` (GT gain of the GT best beam minus the GT gain of the beam
  the twin would pick [dB]: what training on the twin costs at beam selection).

Only numpy, h5py (through :mod:`scenekit.dataset`) and matplotlib (for the PNGs).
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit.errors import SceneFormatError

__all__ = ["FidelityResult", "compare_runs", "plot_error_map", "plot_scatter", "write_fidelity"]

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
POSITION_TOL_M = 1e-3


@dataclass
class FidelityResult:
    """Per-sample arrays (twin ``_twin`` / ground truth ``_gt``) and the summary ``metrics``.

    ``rx_position``/``tx_position`` [m] are ``[n, 3]``, ``path_gain_*`` [dB] (-inf: no path),
    ``delay_spread_*`` [ns] (nan: no path), ``los_*`` bool, ``best_beam_*`` (-1: none),
    ``top_beams_twin`` ``[n, k]`` (-1 padded), ``beam_loss_db`` [dB] (nan: no beams).
    """

    sample_id: I64
    tx_index: I64
    rx_position: F64
    tx_position: F64
    path_gain_twin: F64
    path_gain_gt: F64
    delay_spread_twin: F64
    delay_spread_gt: F64
    los_twin: npt.NDArray[np.bool_]
    los_gt: npt.NDArray[np.bool_]
    best_beam_twin: I64
    best_beam_gt: I64
    top_beams_twin: I64
    beam_loss_db: F64
    metrics: dict[str, Any] = field(default_factory=dict)


def _stats(err: F64) -> dict[str, float | int | None]:
    """rmse, p95_abs, median_abs, mean, mae, max_abs of the finite entries of ``err`` (None
    when empty). The median is what a typical sample sees: a few links that one scene reaches
    by a single depth-limited path and the other not at all weigh heavily in the RMSE."""
    e = err[np.isfinite(err)]
    keys = ("rmse", "p95_abs", "median_abs", "mean", "mae", "max_abs")
    if not len(e):
        return {"n": 0, **{k: None for k in keys}}
    a = np.abs(e)
    return {
        "n": len(e),
        "rmse": float(np.sqrt(np.mean(e**2))),
        "p95_abs": float(np.percentile(a, 95)),
        "median_abs": float(np.median(a)),
        "mean": float(np.mean(e)),
        "mae": float(np.mean(a)),
        "max_abs": float(np.max(a)),
    }


def _col(rows: list[dict[str, Any]], key: str) -> F64:
    out = np.empty(len(rows))
    for i, r in enumerate(rows):
        v = r.get(key)
        try:
            out[i] = float(v) if v not in (None, "") else math.nan
        except (TypeError, ValueError):
            out[i] = math.nan
    return out


def _beam_gains(ds: Any, rows: list[dict[str, Any]]) -> F64 | None:
    """``beams/gain_db`` [dB] per row ``[n, beam]`` read shard by shard; None without codebook."""
    import h5py

    out: list[F64] = []
    by_shard: dict[str, Any] = {}
    try:
        for r in rows:
            rel = str(r["shard"])
            if rel not in by_shard:
                h5 = h5py.File(ds.path_of(rel), "r")
                by_shard[rel] = h5["beams/gain_db"][()] if "beams/gain_db" in h5 else None
                h5.close()
            g = by_shard[rel]
            if g is None:
                return None
            out.append(np.asarray(g[int(r["shard_rx"]), int(r["tx_index"])], dtype=np.float64))
    except (OSError, KeyError):
        return None
    return np.stack(out) if out else None


def _top(rows: list[dict[str, Any]], k: int) -> I64:
    out = np.full((len(rows), k), -1, dtype=np.int64)
    for i, r in enumerate(rows):
        parts = [p for p in str(r.get("top_k_beams", "")).split(";") if p.strip()]
        for j, p in enumerate(parts[:k]):
            out[i, j] = int(p)
    return out


def compare_runs(twin: Path | str, ground_truth: Path | str, *, top_k: int = 3) -> FidelityResult:
    """Pair the samples of run dirs ``twin`` and ``ground_truth`` and compute the metrics.

    Raises :class:`SceneFormatError` when the runs do not hold the same samples (another
    config) or a run is incomplete.
    """
    import scenekit.dataset

    with (
        scenekit.dataset.open(twin) as dt,
        scenekit.dataset.open(ground_truth) as dg,
    ):
        rt_rows = sorted(dt.rows, key=lambda r: int(r["sample_id"]))
        rg_rows = sorted(dg.rows, key=lambda r: int(r["sample_id"]))
        ids_t = np.array([int(r["sample_id"]) for r in rt_rows], dtype=np.int64)
        ids_g = np.array([int(r["sample_id"]) for r in rg_rows], dtype=np.int64)
        if len(ids_t) != len(ids_g) or not np.array_equal(ids_t, ids_g):
            raise SceneFormatError(
                f"the twin run has {len(ids_t)} samples and the ground-truth run {len(ids_g)}, "
                "with different sample ids",
                path=Path(twin),
                hint="simulate both scenes with the same config",
            )
        pos_t = np.stack([_col(rt_rows, k) for k in ("rx_x_m", "rx_y_m", "rx_z_m")], axis=1)
        pos_g = np.stack([_col(rg_rows, k) for k in ("rx_x_m", "rx_y_m", "rx_z_m")], axis=1)
        tx_t = np.stack([_col(rt_rows, k) for k in ("tx_x_m", "tx_y_m", "tx_z_m")], axis=1)
        tx_g = np.stack([_col(rg_rows, k) for k in ("tx_x_m", "tx_y_m", "tx_z_m")], axis=1)
        if len(pos_t) and (
            np.abs(pos_t - pos_g).max() > POSITION_TOL_M
            or np.abs(tx_t - tx_g).max() > POSITION_TOL_M
        ):
            raise SceneFormatError(
                "the twin and ground-truth runs place their devices differently",
                path=Path(twin),
                hint="simulate both scenes with the same config",
            )
        gains_g = _beam_gains(dg, rg_rows)
    pg_t, pg_g = _col(rt_rows, "path_gain_db"), _col(rg_rows, "path_gain_db")
    ds_t, ds_g = _col(rt_rows, "rms_delay_spread_ns"), _col(rg_rows, "rms_delay_spread_ns")
    los_t = np.array([bool(int(r["los"])) for r in rt_rows], dtype=bool)
    los_g = np.array([bool(int(r["los"])) for r in rg_rows], dtype=bool)
    bb_t = np.array([int(r["best_beam"]) for r in rt_rows], dtype=np.int64)
    bb_g = np.array([int(r["best_beam"]) for r in rg_rows], dtype=np.int64)
    top_t = _top(rt_rows, top_k)
    loss = np.full(len(rt_rows), math.nan)
    if gains_g is not None and len(gains_g):
        ok = (bb_t >= 0) & (bb_g >= 0)
        idx = np.arange(len(bb_t))
        loss[ok] = gains_g[idx[ok], bb_g[ok]] - gains_g[idx[ok], bb_t[ok]]
    res = FidelityResult(
        sample_id=ids_t,
        tx_index=np.array([int(r["tx_index"]) for r in rt_rows], dtype=np.int64),
        rx_position=pos_t,
        tx_position=tx_t,
        path_gain_twin=pg_t,
        path_gain_gt=pg_g,
        delay_spread_twin=ds_t,
        delay_spread_gt=ds_g,
        los_twin=los_t,
        los_gt=los_g,
        best_beam_twin=bb_t,
        best_beam_gt=bb_g,
        top_beams_twin=top_t,
        beam_loss_db=loss,
    )
    res.metrics = _metrics(res, top_k)
    return res


def _metrics(r: FidelityResult, top_k: int) -> dict[str, Any]:
    fin_t, fin_g = np.isfinite(r.path_gain_twin), np.isfinite(r.path_gain_gt)
    both = fin_t & fin_g
    pg_err = np.where(both, r.path_gain_twin - r.path_gain_gt, np.nan)
    ds_err = r.delay_spread_twin - r.delay_spread_gt
    has_beams = (r.best_beam_gt >= 0) & (r.best_beam_twin >= 0)
    n_beam = int(has_beams.sum())
    top1 = (
        float(np.mean(r.best_beam_twin[has_beams] == r.best_beam_gt[has_beams])) if n_beam else None
    )
    in_top = (r.top_beams_twin == r.best_beam_gt[:, None]).any(axis=1)
    topk = float(np.mean(in_top[has_beams])) if n_beam else None
    loss = r.beam_loss_db[np.isfinite(r.beam_loss_db)]
    n = len(r.sample_id)
    return {
        "samples": n,
        "path_gain_db": {
            **_stats(pg_err),
            "path_only_twin": int((fin_t & ~fin_g).sum()),
            "path_only_gt": int((fin_g & ~fin_t).sum()),
            "no_path_both": int((~fin_t & ~fin_g).sum()),
        },
        "delay_spread_ns": _stats(ds_err),
        "los": {
            "agreement": float(np.mean(r.los_twin == r.los_gt)) if n else None,
            "both_los": int((r.los_twin & r.los_gt).sum()),
            "both_nlos": int((~r.los_twin & ~r.los_gt).sum()),
            "los_only_twin": int((r.los_twin & ~r.los_gt).sum()),
            "los_only_gt": int((~r.los_twin & r.los_gt).sum()),
        },
        "beams": {
            "samples": n_beam,
            "top1": top1,
            "top_k": topk,
            "k": top_k,
            "loss_db_mean": float(np.mean(loss)) if len(loss) else None,
            "loss_db_p95": float(np.percentile(loss, 95)) if len(loss) else None,
        },
    }


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    return buf.getvalue()


def plot_scatter(r: FidelityResult) -> bytes:
    """PNG: twin vs GT path gain [dB] per sample, LoS agreement coloured, with y = x."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    both = np.isfinite(r.path_gain_twin) & np.isfinite(r.path_gain_gt)
    fig, ax = plt.subplots(figsize=(4.8, 4.4))
    try:
        agree = r.los_twin == r.los_gt
        for mask, label, colour in (
            (both & agree & r.los_gt, "LoS (agree)", "tab:blue"),
            (both & agree & ~r.los_gt, "NLoS (agree)", "tab:green"),
            (both & ~agree, "LoS differs", "tab:red"),
        ):
            if mask.any():
                ax.scatter(
                    r.path_gain_gt[mask], r.path_gain_twin[mask], s=14, c=colour, label=label
                )
        if both.any():
            lo = float(min(r.path_gain_gt[both].min(), r.path_gain_twin[both].min())) - 3
            hi = float(max(r.path_gain_gt[both].max(), r.path_gain_twin[both].max())) + 3
            ax.plot([lo, hi], [lo, hi], "k--", lw=0.8)
            ax.set_xlim(lo, hi)
            ax.set_ylim(lo, hi)
        rmse = r.metrics.get("path_gain_db", {}).get("rmse")
        title = "path gain: twin vs ground truth"
        if rmse is not None:
            title += f" (RMSE {rmse:.2f} dB)"
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("ground truth [dB]")
        ax.set_ylabel("twin [dB]")
        ax.set_aspect("equal")
        ax.legend(fontsize=7, loc="lower right")
        ax.grid(alpha=0.3)
        return _png(fig)
    finally:
        plt.close(fig)


def plot_error_map(r: FidelityResult, plan: F64 | None = None) -> bytes:
    """PNG: top-down map of the per-receiver RMS path-gain error [dB] over transmitters.

    ``plan`` is optional floor-plan segments ``[n, 2, 2]`` [m] drawn underneath.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    err = r.path_gain_twin - r.path_gain_gt
    keys = np.round(r.rx_position[:, :2], 4)
    uniq, inv = np.unique(keys, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    val = np.full(len(uniq), np.nan)
    for i in range(len(uniq)):
        e = err[inv == i]
        e = e[np.isfinite(e)]
        if len(e):
            val[i] = float(np.sign(e.mean()) * np.sqrt(np.mean(e**2)))
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    try:
        if plan is not None and len(plan):
            for seg in plan:
                ax.plot(seg[:, 0], seg[:, 1], color="0.5", lw=0.8)
        lim = float(np.nanmax(np.abs(val))) if np.isfinite(val).any() else 1.0
        lim = max(lim, 1.0)
        ok = np.isfinite(val)
        sc = ax.scatter(
            uniq[ok, 0], uniq[ok, 1], c=val[ok], cmap="coolwarm", vmin=-lim, vmax=lim, s=30
        )
        if (~ok).any():
            ax.scatter(
                uniq[~ok, 0], uniq[~ok, 1], marker="x", c="k", s=20, label="path in one run only"
            )
            ax.legend(fontsize=7, loc="upper right")
        tx = np.unique(np.round(r.tx_position, 4), axis=0)
        ax.scatter(tx[:, 0], tx[:, 1], marker="*", c="gold", edgecolors="k", s=160, zorder=5)
        fig.colorbar(sc, ax=ax, label="twin - GT path gain [dB] (signed RMS)")
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title("path-gain error per receiver", fontsize=9)
        return _png(fig)
    finally:
        plt.close(fig)


def _plan_of(scene_dir: Path, z_m: float) -> F64 | None:
    from scenekit.dataset.plots import floor_plan_segments
    from scenekit.scene.mesh_io import read_mesh
    from scenekit.scene.scenedir import read_scene_dir

    try:
        scene = read_scene_dir(scene_dir)
        meshes = {o.name: read_mesh(scene_dir / o.mesh) for o in scene.objects}
    except Exception:  # a plan is decoration: never fail the report for it
        return None
    return floor_plan_segments(meshes, z_m)


def write_fidelity(r: FidelityResult, out: Path, *, plan_scene: Path | None = None) -> None:
    """Write ``fidelity.json``, ``samples.csv``, ``scatter.png`` and ``error_map.png`` to ``out``.

    ``plan_scene`` (a scene dir) adds its floor plan, cut at the median receiver height, to
    the error map.
    """
    from scenekit.atomic import write_bytes_atomic, write_text_atomic

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plan = None
    if plan_scene is not None and len(r.rx_position):
        plan = _plan_of(plan_scene, float(np.median(r.rx_position[:, 2])))
    write_bytes_atomic(out / "scatter.png", plot_scatter(r))
    write_bytes_atomic(out / "error_map.png", plot_error_map(r, plan))
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        [
            "sample_id",
            "tx_index",
            "rx_x_m",
            "rx_y_m",
            "rx_z_m",
            "path_gain_twin_db",
            "path_gain_gt_db",
            "delay_spread_twin_ns",
            "delay_spread_gt_ns",
            "los_twin",
            "los_gt",
            "best_beam_twin",
            "best_beam_gt",
            "beam_loss_db",
        ]
    )
    for i in range(len(r.sample_id)):
        w.writerow(
            [
                int(r.sample_id[i]),
                int(r.tx_index[i]),
                *(f"{x:.4f}" for x in r.rx_position[i]),
                f"{r.path_gain_twin[i]:.4f}",
                f"{r.path_gain_gt[i]:.4f}",
                f"{r.delay_spread_twin[i]:.4f}",
                f"{r.delay_spread_gt[i]:.4f}",
                int(r.los_twin[i]),
                int(r.los_gt[i]),
                int(r.best_beam_twin[i]),
                int(r.best_beam_gt[i]),
                f"{r.beam_loss_db[i]:.4f}",
            ]
        )
    write_text_atomic(out / "samples.csv", buf.getvalue())
    doc = {
        "metrics": r.metrics,
        "files": {"scatter": "scatter.png", "error_map": "error_map.png", "samples": "samples.csv"},
    }
    write_text_atomic(out / "fidelity.json", json.dumps(doc, indent=1) + "\n")
