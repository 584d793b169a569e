"""Evaluation against ground truth: ATE/RPE (Umeyama), Chamfer, F-score, class areas, plan PNG."""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from scenekit.scan.geometry import F64, I64, mesh_area, sample_mesh, transform_points

__all__ = [
    "ate_rmse",
    "class_areas",
    "cloud_metrics",
    "fscore_at",
    "gt_openings",
    "match_openings",
    "opening_iou",
    "opening_scores",
    "plot_plan",
    "room_ceiling_errors",
    "rpe",
    "umeyama",
    "wall_material_agreement",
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


DISTANCE_CAP_M = 2.0
"""Largest point-to-surface distance the cloud metrics count [m]."""


def cloud_metrics(
    pred: F64, ref: F64, thresholds: tuple[float, ...] = (0.02, 0.05)
) -> dict[str, float]:
    """Accuracy (pred->ref), completeness (ref->pred), Chamfer [m], F-scores, Hausdorff 95 %.

    Distances are capped at :data:`DISTANCE_CAP_M` (a wall missing entirely counts that
    much): unbounded neighbour queries take minutes when a twin and its truth are metres
    apart in places, and a bounded one gives the same F-scores.
    """
    from scipy.spatial import cKDTree

    cap = DISTANCE_CAP_M
    d_pr = np.minimum(cKDTree(ref).query(pred, distance_upper_bound=cap, workers=-1)[0], cap)
    d_rp = np.minimum(cKDTree(pred).query(ref, distance_upper_bound=cap, workers=-1)[0], cap)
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


def _in_triangles(xy: F64, tri: F64) -> tuple[np.ndarray, F64]:
    """For (N,2) points and (T,3,3) triangles: covered mask and the z [m] of the highest cover."""
    z = np.full(len(xy), -np.inf)
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    for k in range(len(tri)):
        v0, v1 = b[k, :2] - a[k, :2], c[k, :2] - a[k, :2]
        den = v0[0] * v1[1] - v0[1] * v1[0]
        if abs(den) < 1e-12:
            continue
        p = xy - a[k, :2]
        s = (p[:, 0] * v1[1] - p[:, 1] * v1[0]) / den
        t = (v0[0] * p[:, 1] - v0[1] * p[:, 0]) / den
        inside = (s >= 0) & (t >= 0) & (s + t <= 1)
        zk = a[k, 2] + s * (b[k, 2] - a[k, 2]) + t * (c[k, 2] - a[k, 2])
        z = np.where(inside & (zk > z), zk, z)
    return np.isfinite(z), z


def room_ceiling_errors(
    building: Mapping[str, Any],
    objects: Mapping[str, tuple[str, F64, I64]],
    align_t: F64 | None = None,
    grid_m: float = 0.25,
) -> dict[str, Any]:
    """Per-room ceiling height of a reconstruction vs ``building.json``'s ``rooms`` [m].

    Each room's polygon (shrunk 0.3 m) is sampled on a ``grid_m`` [m] grid; a sample's
    estimate is the highest reconstructed ``ceiling`` triangle above it (after ``align_t``).
    A room's estimate is the median over its covered samples; ``error_m`` = estimate - truth.
    Rooms no ceiling covers get ``None``. Summary: ``median_abs_m``, ``max_abs_m``, ``covered``.
    """
    t = np.eye(4) if align_t is None else align_t
    tris = [transform_points(t, v)[f] for c, v, f in objects.values() if c == "ceiling" and len(f)]
    tri = np.concatenate(tris) if tris else np.zeros((0, 3, 3))
    rows: list[dict[str, Any]] = []
    for room in building.get("rooms", []):
        poly = np.asarray(room["polygon"], dtype=np.float64)
        centre = poly.mean(axis=0)
        shrunk = centre + (poly - centre) * np.maximum(
            0.0, 1.0 - 0.3 / np.maximum(np.linalg.norm(poly - centre, axis=1, keepdims=True), 1e-9)
        )
        lo, hi = shrunk.min(axis=0), shrunk.max(axis=0)
        gx, gy = np.meshgrid(
            np.arange(lo[0], hi[0] + 1e-9, grid_m), np.arange(lo[1], hi[1] + 1e-9, grid_m)
        )
        pts = np.column_stack([gx.ravel(), gy.ravel()])
        ring = np.vstack([shrunk, shrunk[:1]])
        inside = np.ones(len(pts), dtype=bool)
        for a, b in itertools.pairwise(ring):
            cross = (b[0] - a[0]) * (pts[:, 1] - a[1]) - (b[1] - a[1]) * (pts[:, 0] - a[0])
            inside &= cross >= -1e-9
        pts = pts[inside] if inside.any() else centre[None, :]
        covered, z = _in_triangles(pts, tri) if len(tri) else (np.zeros(len(pts), bool), pts[:, 0])
        truth = float(room["ceiling_z"]) - float(room.get("floor_z", 0.0))
        est = float(np.median(z[covered])) if covered.any() else None
        rows.append(
            {
                "room": room["name"],
                "kind": room.get("kind", "room"),
                "truth_m": truth,
                "estimate_m": est,
                "error_m": None if est is None else est - truth,
                "covered": float(covered.mean()),
            }
        )
    errs = [abs(r["error_m"]) for r in rows if r["error_m"] is not None]
    return {
        "rooms": rows,
        "median_abs_m": float(np.median(errs)) if errs else None,
        "max_abs_m": float(max(errs)) if errs else None,
        "covered": (len(errs) / len(rows)) if rows else None,
    }


def gt_openings(building: Mapping[str, Any]) -> list[tuple[str, str, F64]]:
    """(kind, leaf, corners (2,3) [m]) of every opening in ``building.json``."""
    out: list[tuple[str, str, F64]] = []
    for w in building["walls"]:
        o = np.array([*w["origin"], 0.0])
        d = np.array([*w["direction"], 0.0])
        for op in w["openings"]:
            a = o + op["u0"] * d + np.array([0, 0, op["z0"]])
            b = o + op["u1"] * d + np.array([0, 0, op["z1"]])
            out.append((op["kind"], str(op.get("leaf", "")), np.stack([a, b])))
    return out


def found_openings(walls: Iterable[Any], align_t: F64 | None = None) -> list[tuple[str, F64]]:
    """(kind, corners (2,3) [m]) of every opening of reconstructed ``walls`` (their
    ``origin``, ``direction`` and ``openings``), moved by ``align_t`` into the truth's frame."""
    t = np.eye(4) if align_t is None else align_t
    out: list[tuple[str, F64]] = []
    for wall in walls:
        for kind, r in wall.openings:
            a = wall.origin + r.u0 * wall.direction + np.array([0, 0, r.z0])
            b = wall.origin + r.u1 * wall.direction + np.array([0, 0, r.z1])
            out.append((kind, transform_points(t, np.stack([a, b]))))
    return out


def opening_iou(truth: F64, found: F64, plane_tol_m: float = 0.3) -> float:
    """Overlap (intersection over union, 0-1) of two openings (corners (2,3) [m]) in the
    truth's wall plane; 0 when the found one lies over ``plane_tol_m`` [m] off that plane."""
    a, b = truth[0], truth[1]
    d = (b - a)[:2]
    length = float(np.linalg.norm(d))
    if length < 1e-9:
        return 0.0
    d = d / length
    n = np.array([-d[1], d[0]])
    centre = found.mean(axis=0)[:2] - a[:2]
    if abs(float(centre @ n)) > plane_tol_m:
        return 0.0
    fu = sorted(float((c[:2] - a[:2]) @ d) for c in found)
    fz = sorted(float(c[2]) for c in found)
    tz = sorted((float(a[2]), float(b[2])))
    iu = max(0.0, min(length, fu[1]) - max(0.0, fu[0]))
    iz = max(0.0, min(tz[1], fz[1]) - max(tz[0], fz[0]))
    inter = iu * iz
    union = length * (tz[1] - tz[0]) + (fu[1] - fu[0]) * (fz[1] - fz[0]) - inter
    return inter / union if union > 0 else 0.0


def match_openings(
    truth: list[tuple[str, F64]], found: list[tuple[str, F64]], min_iou: float = 0.5
) -> list[float | None]:
    """Greedy one-to-one matching, truth in order: per true opening (kind, corners (2,3) [m])
    the worst corner error [m] (any coordinate) of the found opening of its kind that
    overlaps it most, at ``min_iou`` at least (:func:`opening_iou`), or None."""
    used: set[int] = set()
    out: list[float | None] = []
    for kind, g in truth:
        best: tuple[float, int] | None = None
        for j, (fk, f) in enumerate(found):
            if j in used or fk != kind:
                continue
            iou = opening_iou(g, f)
            if iou >= min_iou and (best is None or iou > best[0]):
                best = (iou, j)
        if best is None:
            out.append(None)
            continue
        f = found[best[1]][1]
        out.append(float(np.abs(np.sort(f, axis=0) - np.sort(g, axis=0)).max()))
        used.add(best[1])
    return out


def opening_scores(
    building: Mapping[str, Any], found: list[tuple[str, F64]], tol_m: float = 0.1
) -> dict[str, Any]:
    """Per kind (window, door) precision and recall of ``found`` (kind, corners (2,3) [m]),
    and the share of matched openings with every corner within ``tol_m`` [m].

    A found opening matches a true one of the same kind that it overlaps by half at least
    (intersection over union in the wall plane, as ``reconstruct``'s ``opening_metrics``);
    how well its corners sit is ``corners_ok``. Door recall is also given per leaf (open,
    flush, recessed, glass).
    """
    gt = gt_openings(building)
    errors = match_openings([(k, g) for k, _, g in gt], found)
    out: dict[str, Any] = {"tolerance_m": tol_m}
    for kind in ("window", "door"):
        n_gt = sum(1 for k, _, _ in gt if k == kind)
        n_found = sum(1 for k, _ in found if k == kind)
        errs = [e for (k, _, _), e in zip(gt, errors, strict=True) if k == kind and e is not None]
        out[kind] = {
            "ground_truth": n_gt,
            "found": n_found,
            "matched": len(errs),
            "recall": len(errs) / n_gt if n_gt else None,
            "precision": len(errs) / n_found if n_found else None,
            "corners_ok": float(np.mean([e <= tol_m for e in errs])) if errs else None,
        }
    leaves: dict[str, list[bool]] = {}
    for (k, leaf, _), e in zip(gt, errors, strict=True):
        if k == "door":
            leaves.setdefault(leaf or "closed", []).append(e is not None)
    out["door_recall_by_leaf"] = {k: float(np.mean(v)) for k, v in sorted(leaves.items())}
    return out


def wall_material_agreement(
    building: Mapping[str, Any],
    walls: list[tuple[str | None, F64]],
    align_t: F64 | None = None,
    tol_m: float = 0.15,
) -> dict[str, Any]:
    """Area-weighted share of reconstructed walls whose ITU material is their true wall's.

    ``walls`` are (ITU type, vertices [m]) of the twin's wall objects; each is matched to
    the true wall (``building.json``: ``itu``, else exterior concrete / interior
    plasterboard) whose centre line it lies on (parallel within 11 deg, within ``tol_m``).
    Also gives the area-weighted ``confusion`` {true: {assigned: m^2}} and, per matched twin
    wall, ``matches`` (its index in ``walls``, true material, area [m^2], index of the true
    wall in ``building["walls"]``).
    """
    t = np.eye(4) if align_t is None else align_t
    agree = total = unmatched = 0.0
    confusion: dict[str, dict[str, float]] = {}
    matches: list[tuple[int, str, float, int]] = []
    for k, (itu, v) in enumerate(walls):
        if len(v) < 3:
            continue
        xyz = transform_points(t, v)
        xy = xyz[:, :2]
        c = xy.mean(axis=0)
        d = np.linalg.svd(xy - c, full_matrices=False)[2][0]
        s = (xy - c) @ d
        area = float(np.ptp(s) * np.ptp(xyz[:, 2]))
        best: tuple[float, Mapping[str, Any], int] | None = None
        for gi, w in enumerate(building["walls"]):
            o, wd = np.array(w["origin"]), np.array(w["direction"])
            if abs(float(d @ wd)) < 0.98:
                continue
            rel = c - o
            off = abs(float(rel[0] * wd[1] - rel[1] * wd[0]))
            u = float(rel @ wd)
            if off < tol_m and -0.3 <= u <= w["length"] + 0.3 and (best is None or off < best[0]):
                best = (off, w, gi)
        if best is None:
            unmatched += area
            continue
        w = best[1]
        truth = w.get("itu") or ("concrete" if w["exterior"] else "plasterboard")
        total += area
        agree += area if itu == truth else 0.0
        row = confusion.setdefault(truth, {})
        row[str(itu)] = row.get(str(itu), 0.0) + area
        matches.append((k, truth, area, best[2]))
    return {
        "agreement": agree / total if total else None,
        "matched_area_m2": total,
        "unmatched_area_m2": unmatched,
        "confusion": confusion,
        "matches": matches,
    }


def fscore_at(pred: F64, ref: F64, threshold_m: float = 0.05) -> dict[str, float]:
    """Precision, recall and F-score of ``pred`` vs ``ref`` (N,3) within ``threshold_m`` [m].

    The same numbers as :func:`cloud_metrics`' ``fscore@`` entries, from neighbour queries
    bounded by the threshold (fast when the clouds are far apart in places).
    """
    from scipy.spatial import cKDTree

    d_pr = cKDTree(ref).query(pred, distance_upper_bound=threshold_m, workers=-1)[0]
    d_rp = cKDTree(pred).query(ref, distance_upper_bound=threshold_m, workers=-1)[0]
    prec = float((d_pr < threshold_m).mean())
    rec = float((d_rp < threshold_m).mean())
    f = 2 * prec * rec / (prec + rec) if prec + rec > 0 else 0.0
    return {"precision": prec, "recall": rec, "fscore": f}
