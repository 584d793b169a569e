"""Evaluation against ground truth: ATE/RPE (Umeyama), Chamfer, F-score, class areas, plan PNG."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from scenekit.scan.geometry import F64, I64, mesh_area, sample_mesh, transform_points

__all__ = [
    "ate_rmse",
    "class_areas",
    "cloud_metrics",
    "plot_plan",
    "rpe",
    "umeyama",
]


def umeyama(src: F64, dst: F64, with_scale: bool = False) -> F64:
    """The similarity (rigid unless ``with_scale``) 4x4 best mapping ``src`` (N,3) onto ``dst``."""
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    xs, xd = src - mu_s, dst - mu_d
    cov = xd.T @ xs / len(src)
    u, d, vt = np.linalg.svd(cov)
    s = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s[2, 2] = -1
    r = u @ s @ vt
    scale = float(np.trace(np.diag(d) @ s) / xs.var(axis=0).sum()) if with_scale else 1.0
    out = np.eye(4)
    out[:3, :3] = scale * r
    out[:3, 3] = mu_d - scale * r @ mu_s
    return out


def align_yaw(src: F64, dst: F64) -> F64:
    """The 4-DoF transform (yaw about Z + translation) best mapping ``src`` onto ``dst`` (N,3).

    The right alignment for gravity-levelled estimates: roll and pitch are observable, so
    only yaw and position are free (a full Umeyama fit of a near-planar path may tilt it).
    """
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    a, b = src[:, :2] - mu_s[:2], dst[:, :2] - mu_d[:2]
    yaw = np.arctan2((a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum(), (a * b).sum())
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.eye(4)
    out[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out[:3, 3] = mu_d - out[:3, :3] @ mu_s
    return out


def ate_rmse(est: F64, gt: F64, *, dof: int = 4) -> tuple[float, F64]:
    """ATE RMSE [m] of positions ``est`` vs ``gt`` (N,3) after alignment; and the alignment.

    ``dof=4``: yaw + translation (:func:`align_yaw`, for gravity-levelled trajectories);
    ``dof=6``: rigid Umeyama.
    """
    t = align_yaw(est, gt) if dof == 4 else umeyama(est, gt)
    err = transform_points(t, est) - gt
    return float(np.sqrt((err**2).sum(axis=1).mean())), t


def rpe(est_poses: F64, gt_poses: F64) -> tuple[float, float]:
    """RPE between consecutive poses (N,4,4): RMSE translation [m] and rotation [deg]."""
    from scipy.spatial.transform import Rotation

    de = np.linalg.inv(est_poses[:-1]) @ est_poses[1:]
    dg = np.linalg.inv(gt_poses[:-1]) @ gt_poses[1:]
    e = np.linalg.inv(dg) @ de
    tr = np.linalg.norm(e[:, :3, 3], axis=1)
    rot = np.degrees(np.linalg.norm(Rotation.from_matrix(e[:, :3, :3]).as_rotvec(), axis=1))
    return float(np.sqrt((tr**2).mean())), float(np.sqrt((rot**2).mean()))


def cloud_metrics(
    pred: F64, ref: F64, thresholds: tuple[float, ...] = (0.02, 0.05)
) -> dict[str, float]:
    """Accuracy (pred->ref), completeness (ref->pred), Chamfer [m], F-scores, Hausdorff 95 %."""
    from scipy.spatial import cKDTree

    d_pr = cKDTree(ref).query(pred, workers=-1)[0]
    d_rp = cKDTree(pred).query(ref, workers=-1)[0]
    out = {
        "accuracy_m": float(d_pr.mean()),
        "completeness_m": float(d_rp.mean()),
        "chamfer_m": float(0.5 * (d_pr.mean() + d_rp.mean())),
        "hausdorff95_m": float(max(np.percentile(d_pr, 95), np.percentile(d_rp, 95))),
    }
    for th in thresholds:
        prec = float((d_pr < th).mean())
        rec = float((d_rp < th).mean())
        out[f"precision@{th * 100:g}cm"] = prec
        out[f"recall@{th * 100:g}cm"] = rec
        out[f"fscore@{th * 100:g}cm"] = 2 * prec * rec / (prec + rec) if prec + rec > 0 else 0.0
    return out


def class_areas(objects: Mapping[str, tuple[str, F64, I64]]) -> dict[str, float]:
    """Total area [m^2] per category."""
    out: dict[str, float] = {}
    for cat, v, f in objects.values():
        out[cat] = out.get(cat, 0.0) + mesh_area(v, f)
    return out


def sample_objects(
    objects: Mapping[str, tuple[str, F64, I64]], categories: set[str], spacing: float, seed: int = 0
) -> F64:
    """Points [m] sampled on the objects of the given categories."""
    parts = [
        sample_mesh(v, f, spacing, seed) for cat, v, f in objects.values() if cat in categories
    ]
    parts = [p for p in parts if len(p)]
    return np.concatenate(parts) if parts else np.zeros((0, 3))


COLOURS = {
    "wall": "tab:gray",
    "window": "tab:cyan",
    "door": "tab:brown",
    "furniture": "tab:orange",
}


def plot_plan(
    path: Path,
    objects: Mapping[str, tuple[str, F64, I64]],
    trajectory: F64,
    *,
    cloud: F64 | None = None,
    gt_objects: Mapping[str, tuple[str, F64, I64]] | None = None,
    gt_trajectory: F64 | None = None,
    title: str = "",
) -> None:
    """A top-down PNG: cloud (light), GT walls (thin black), objects by class, trajectories."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from scenekit.atomic import atomic_open

    fig, ax = plt.subplots(figsize=(8, 6), dpi=110)
    if objects:
        allv = np.concatenate([v for _, v, _ in objects.values()])
        lo, hi = allv[:, :2].min(axis=0) - 1.0, allv[:, :2].max(axis=0) + 1.0
        if cloud is not None:
            cloud = cloud[np.all((cloud[:, :2] > lo) & (cloud[:, :2] < hi), axis=1)]
    if cloud is not None and len(cloud):
        rng = np.random.default_rng(0)
        sel = rng.choice(len(cloud), size=min(len(cloud), 60000), replace=False)
        ax.scatter(cloud[sel, 0], cloud[sel, 1], s=0.2, c="0.8", linewidths=0, rasterized=True)

    def _draw(objs: Mapping[str, tuple[str, F64, I64]], gt: bool) -> None:
        for cat, v, _ in objs.values():
            if cat in ("floor", "ceiling"):
                continue
            if cat == "furniture":
                lo, hi = v[:, :2].min(axis=0), v[:, :2].max(axis=0)
                xs = [lo[0], hi[0], hi[0], lo[0], lo[0]]
                ys = [lo[1], lo[1], hi[1], hi[1], lo[1]]
            else:
                d = v[:, :2] - v[:, :2].mean(axis=0)
                axis = np.linalg.svd(d, full_matrices=False)[2][0]
                s = d @ axis
                a, b = v[s.argmin(), :2], v[s.argmax(), :2]
                xs, ys = [a[0], b[0]], [a[1], b[1]]
            if gt:
                ax.plot(xs, ys, color="k", lw=0.6, ls="--")
            else:
                ax.plot(
                    xs,
                    ys,
                    color=COLOURS.get(cat, "tab:purple"),
                    lw=2.2 if cat != "furniture" else 1.2,
                )

    if gt_objects is not None:
        _draw(gt_objects, True)
    _draw(objects, False)
    if gt_trajectory is not None:
        ax.plot(gt_trajectory[:, 0], gt_trajectory[:, 1], "k:", lw=1, label="ground truth")
    ax.plot(trajectory[:, 0], trajectory[:, 1], "r.-", lw=1, ms=3, label="estimated")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper right", fontsize=7)
    ax.set_title(
        title or "plan (walls grey, windows cyan, doors brown, furniture orange)", fontsize=9
    )
    fig.tight_layout()
    with atomic_open(path) as fh:
        fig.savefig(fh, format="png")
    plt.close(fig)


def summarise(values: Mapping[str, Any]) -> dict[str, Any]:
    """Round floats for JSON reports."""
    return {k: round(v, 5) if isinstance(v, float) else v for k, v in values.items()}
