"""The ``scenekit reconstruct`` pipeline: bundle -> poses -> global cloud -> structure -> scene dir."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from scenekit.errors import ScenekitError
from scenekit.scan.align import (
    Alignment,
    GlobalCloud,
    align_bundle,
    map_points,
    range_gate,
    registered_alignment,
)
from scenekit.scan.bundle import Bundle, read_bundle
from scenekit.scan.config import CleanConfig, ReconstructConfig, StructureConfig
from scenekit.scan.empty_rays import empty_rays
from scenekit.scan.evidence import object_evidence, wall_intensity
from scenekit.scan.geometry import F64, I64, transform_points
from scenekit.scan.plausibility import PlausibilityFinding, check_structure
from scenekit.scan.structure import Structure, extract_structure, ransac_plane

__all__ = ["ReconstructResult", "clean_cloud", "reconstruct", "remove_dynamic", "voxel_average"]

ProgressFactory = Callable[[str], AbstractContextManager[Callable[[int, int], None]]]


@contextmanager
def _no_progress(_: str) -> Iterator[Callable[[int, int], None]]:
    yield lambda done, total: None


@dataclass
class ReconstructResult:
    """What ``reconstruct`` made: the structure, poses, cloud, timings and (optional) report."""

    structure: Structure
    alignment: Alignment
    cloud: F64
    timings_s: dict[str, float] = field(default_factory=dict)
    report: dict[str, Any] = field(default_factory=dict)
    plausibility: list[PlausibilityFinding] = field(default_factory=list)
    """Failed plausibility checks (``scenekit.scan.plausibility``); errors stop ``run``."""


def voxel_average(points: F64, voxel: float, extra: F64 | None = None) -> tuple[F64, F64 | None]:
    """Average ``points`` (and per-point ``extra`` rows) per voxel [m]; deterministic order."""
    keys = np.floor(points / voxel).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    m = len(counts)

    def _avg(a: F64) -> F64:
        out = np.zeros((m, a.shape[1]))
        for j in range(a.shape[1]):
            out[:, j] = np.bincount(inverse, weights=a[:, j], minlength=m)
        result: F64 = out / counts[:, None]
        return result

    return _avg(points), None if extra is None else _avg(extra)


def floor_levelling(points: F64, cfg: StructureConfig) -> F64 | None:
    """The small rotation (4x4, about the cloud centre) making the floor plane exactly level.

    Static gravity levelling is off by (horizontal accelerometer bias) / g, a few tenths of a
    degree; the floor of a building is level to far better than that. None when no floor
    plane within ``cfg.level_max_deg`` of horizontal is found in the lower half of the cloud.
    """
    from scenekit.o3d import import_open3d

    o3d = import_open3d()
    low = points[points[:, 2] < np.median(points[:, 2])]
    if len(low) < 100:
        return None
    o3d.utility.random.seed(cfg.seed)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(low))
    model, inliers = ransac_plane(cloud, cfg.ransac_distance_m, cfg.ransac_iterations)
    n = model[:3].copy()
    n = n / np.linalg.norm(n)
    if n[2] < 0:
        n = -n
    # refine by least squares on the inliers
    sel = low[inliers]
    centred = sel - sel.mean(axis=0)
    n_ls = np.linalg.svd(centred, full_matrices=False)[2][2]
    n = n_ls if n_ls[2] > 0 else -n_ls
    angle = float(np.arccos(np.clip(n[2], -1.0, 1.0)))
    if angle > np.radians(cfg.level_max_deg) or angle < 1e-9:
        return None
    axis = np.cross(n, [0.0, 0.0, 1.0])
    axis = axis / np.linalg.norm(axis)
    from scenekit.scan.geometry import exp_so3

    out = np.eye(4)
    out[:3, :3] = exp_so3(axis * angle)
    centre = points.mean(axis=0)
    out[:3, 3] = centre - out[:3, :3] @ centre
    return out


def clean_cloud(cloud: GlobalCloud, cfg: CleanConfig) -> tuple[F64, F64]:
    """Voxel-average, then statistical outlier removal; returns (points, view origins) [m]."""
    from scenekit.o3d import import_open3d

    o3d = import_open3d()
    origins = cloud.origins[cloud.scan_id]
    pts, org = voxel_average(cloud.points, cfg.voxel_m, origins)
    assert org is not None
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    _, keep = pcd.remove_statistical_outlier(
        nb_neighbors=cfg.sor_neighbours, std_ratio=cfg.sor_std_ratio
    )
    idx = np.asarray(keep, dtype=np.int64)
    return pts[idx], org[idx]


def remove_dynamic(cloud: GlobalCloud, cfg: CleanConfig) -> tuple[GlobalCloud, int]:
    """Drop points on moving objects (``scenekit.scan.dynamic``); returns (cloud, removed)."""
    from scenekit.scan.dynamic import dynamic_points

    votes = dynamic_points(
        cloud.points,
        cloud.origins,
        cloud.scan_id,
        voxel_m=cfg.dynamic_voxel_m,
        min_votes=cfg.dynamic_min_votes,
        free_ratio=cfg.dynamic_free_ratio,
        margin_m=cfg.dynamic_margin_m,
        max_rays=cfg.dynamic_max_rays,
    )
    keep = ~votes.dynamic
    out = GlobalCloud(
        points=cloud.points[keep],
        origins=cloud.origins,
        scan_id=cloud.scan_id[keep],
        intensity=None if cloud.intensity is None else cloud.intensity[keep],
    )
    return out, int(votes.dynamic.sum())


def _load_gt_objects(folder: Path) -> dict[str, tuple[str, F64, I64]]:
    from scenekit.scene.mesh_io import read_mesh
    from scenekit.scene.scenedir import read_scene_dir

    scene = read_scene_dir(folder)
    out: dict[str, tuple[str, F64, I64]] = {}
    for obj in scene.objects:
        v, f = read_mesh(folder / obj.mesh)
        out[obj.name] = (obj.category or "other", v.astype(np.float64), f)
    return out


def evaluate(
    bundle: Bundle,
    result: ReconstructResult,
    out_png: Path | None,
    *,
    seed: int = 0,
) -> dict[str, Any]:
    """Metrics vs ``ground_truth/`` (when present) and the plan PNG."""
    from scenekit.scan.evaluate import (
        ate_rmse,
        class_areas,
        cloud_metrics,
        plot_plan,
        rpe,
        sample_objects,
    )
    from scenekit.scene.mesh_io import read_mesh

    rep: dict[str, Any] = {}
    est = result.alignment.poses
    objs = result.structure.objects
    align_t = np.eye(4)
    gt_objs: dict[str, tuple[str, F64, I64]] | None = None
    gt_traj: F64 | None = None
    if bundle.ground_truth is not None:
        gt = bundle.ground_truth.matrices()
        ate, align_t = ate_rmse(est[:, :3, 3], gt[:, :3, 3])
        odo = np.stack([_odo_pose(bundle, float(t)) for t in result.alignment.t])
        ate_odo, _ = ate_rmse(odo[:, :3, 3], gt[:, :3, 3])
        rpe_t, rpe_r = rpe(est, gt)
        ate6, _ = ate_rmse(est[:, :3, 3], gt[:, :3, 3], dof=6)
        rep["trajectory"] = {
            "ate_rmse_m": ate,
            "alignment": "4-DoF (yaw + translation; roll/pitch are levelled by gravity)",
            "ate_rmse_umeyama_6dof_m": ate6,
            "ate_rmse_odometry_m": ate_odo,
            "rpe_trans_m": rpe_t,
            "rpe_rot_deg": rpe_r,
            "scans": len(est),
        }
        gt_traj = gt[:, :3, 3]
    gt_scene = bundle.gt_dir / "scene"
    aligned = {k: (c, transform_points(align_t, v), f) for k, (c, v, f) in objs.items()}
    if (gt_scene / "scene.json").is_file():
        gt_objs = _load_gt_objects(gt_scene)
        structure = {"wall", "floor", "ceiling", "window", "door"}
        pred = sample_objects(aligned, structure, 0.02, seed)
        ref = sample_objects(gt_objs, structure, 0.02, seed)
        if len(pred) and len(ref):
            rep["structure_vs_gt_scene"] = cloud_metrics(pred, ref)
        a_pred, a_gt = class_areas(aligned), class_areas(gt_objs)
        rep["class_area_m2"] = {
            c: {"reconstructed": a_pred.get(c, 0.0), "ground_truth": a_gt.get(c, 0.0)}
            for c in sorted(set(a_pred) | set(a_gt))
        }
        counts: dict[str, dict[str, int]] = {}
        for src, d in (("reconstructed", aligned), ("ground_truth", gt_objs)):
            for c, _, _ in d.values():
                counts.setdefault(c, {"reconstructed": 0, "ground_truth": 0})[src] += 1
        rep["object_counts"] = counts
    gt_mesh = bundle.gt_dir / "mesh.ply"
    if gt_mesh.is_file() and gt_objs:
        from scipy.spatial import cKDTree

        from scenekit.scan.geometry import sample_mesh

        v, f = read_mesh(gt_mesh)
        v64 = v.astype(np.float64)
        # the building only (its objects' box + 0.3 m), not the outdoor ground
        allv = np.concatenate([ov for _, ov, _ in gt_objs.values()])
        lo, hi = allv.min(axis=0) - 0.3, allv.max(axis=0) + 0.3
        centre = v64[f].mean(axis=1)
        inside = np.all((centre > lo) & (centre < hi), axis=1)
        ref = sample_mesh(v64, f[inside], 0.03, seed)
        ref = ref[np.all((ref > lo) & (ref < hi), axis=1)]
        cloud = transform_points(align_t, result.cloud)
        cloud = cloud[np.all((cloud > lo) & (cloud < hi), axis=1)]
        # only the GT surface the scans could see: GT points within 15 cm of the cloud
        d = cKDTree(cloud).query(ref, workers=-1)[0]
        seen = ref[d < 0.15]
        if len(seen) and len(cloud):
            rep["cloud_vs_gt_mesh"] = cloud_metrics(cloud, seen)
    building = bundle.gt_dir / "building.json"
    if building.is_file():
        from scenekit.scan.evaluate import room_ceiling_errors

        truth = json.loads(building.read_text(encoding="utf-8"))
        rep["openings"] = opening_metrics(truth, result.structure, align_t)
        if truth.get("rooms"):
            rep["room_ceilings"] = room_ceiling_errors(truth, objs, align_t)
    if out_png is not None:
        plot_plan(
            out_png,
            aligned,
            transform_points(align_t, est[:, :3, 3]),
            cloud=transform_points(align_t, result.cloud),
            gt_objects=gt_objs,
            gt_trajectory=gt_traj,
        )
        rep["plan_png"] = str(out_png)
    return rep


def opening_metrics(
    building: dict[str, Any], structure: Structure, align_t: F64, tol_m: float = 0.1
) -> dict[str, Any]:
    """Match found openings to ground-truth ones (same kind, overlapping by half at least).

    Returns precision, recall, the worst corner error [m] of the matched openings and the
    share of them with every corner within ``tol_m`` [m].
    """
    from scenekit.scan.evaluate import found_openings, gt_openings, match_openings

    gt = [(kind, corners) for kind, _, corners in gt_openings(building)]
    found = found_openings(structure.walls, align_t)
    errors = [e for e in match_openings(gt, found) if e is not None]
    tp = len(errors)
    return {
        "ground_truth": len(gt),
        "found": len(found),
        "matched": tp,
        "precision": tp / len(found) if found else 1.0,
        "recall": tp / len(gt) if gt else 1.0,
        "max_extent_error_m": max(errors) if errors else None,
        "corners_ok": sum(e <= tol_m for e in errors) / tp if tp else None,
        "tolerance_m": tol_m,
    }


def _odo_pose(bundle: Bundle, t: float) -> F64:
    from scenekit.scan.align import interpolate_pose

    return interpolate_pose(bundle.odometry, t)


def reconstruct(
    bundle_path: Path,
    out: Path,
    cfg: ReconstructConfig | None = None,
    *,
    report: bool = False,
    overwrite: bool = False,
    progress: ProgressFactory | None = None,
    threads: int | None = None,
) -> ReconstructResult:
    """Run every stage and write the scene dir ``out`` (+ ``trajectory.csv``, report files).

    ``trajectory.csv`` and, with ``report``, ``report.json`` and ``plan.png`` are written
    into ``out`` next to ``scene.xml`` after the scene dir itself is in place. ``threads``
    caps Open3D's worker threads (None: all cores); the output bytes do not depend on it.
    """
    from scenekit.o3d import open3d_threads

    with open3d_threads(threads):
        return _reconstruct(
            bundle_path, out, cfg, report=report, overwrite=overwrite, progress=progress
        )


def _reconstruct(
    bundle_path: Path,
    out: Path,
    cfg: ReconstructConfig | None,
    *,
    report: bool,
    overwrite: bool,
    progress: ProgressFactory | None,
) -> ReconstructResult:
    from scenekit.atomic import write_text_atomic
    from scenekit.errors import OutputExistsError
    from scenekit.scan.export import write_named_scene

    cfg = cfg or ReconstructConfig()
    prog = progress or _no_progress
    out = Path(out)
    if out.exists() and any(out.iterdir()) and not overwrite:
        raise OutputExistsError(f"{out} already exists", hint="pass --force to replace it")
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    bundle = read_bundle(Path(bundle_path))
    with prog("read scans") as upd:
        scans = []
        for k in range(len(bundle.scans)):
            scans.append(bundle.scan(k))
            upd(k + 1, len(bundle.scans))
    timings["read"] = time.perf_counter() - t0
    t = time.perf_counter()
    if bundle.registered:  # E57 / LAS: the poses are the registration, no sweeps to filter
        alignment = registered_alignment(bundle)
    else:
        with prog("align (UKF + scan-to-map)") as upd:
            alignment = align_bundle(bundle, cfg.align, scans=scans, progress=upd)
    timings["align"] = time.perf_counter() - t
    # where the scans were taken from: a spinning LiDAR's or a terrestrial scanner's own
    # positions; a registered cloud or an airborne tile has no sensor position to use
    has_views = bundle.capture in ("spinning_lidar", "terrestrial_scanner")
    t = time.perf_counter()
    with prog("map + clean") as upd:
        gcloud = map_points(bundle, alignment, cfg.align, scans)
        n_dynamic = 0
        if cfg.clean.remove_dynamic:
            gcloud, n_dynamic = remove_dynamic(gcloud, cfg.clean)
        upd(1, 2)
        pts, origins = clean_cloud(gcloud, cfg.clean)
        upd(2, 2)
        if cfg.structure.level_to_floor:
            lev = floor_levelling(pts, cfg.structure)
            if lev is not None:
                alignment.poses = lev @ alignment.poses
                pts = transform_points(lev, pts)
                origins = transform_points(lev, origins)
                gcloud.points = transform_points(lev, gcloud.points)
                gcloud.origins = transform_points(lev, gcloud.origins)
    timings["map_clean"] = time.perf_counter() - t
    t = time.perf_counter()
    with prog("structure") as upd:
        rng = np.random.default_rng(cfg.structure.seed)
        n_rays = min(len(gcloud.points), 400_000)
        sel = np.sort(rng.choice(len(gcloud.points), size=n_rays, replace=False))
        plane_pts, plane_org = voxel_average(pts, cfg.structure.plane_voxel_m, origins)
        assert plane_org is not None
        ray_o = gcloud.origins[gcloud.scan_id[sel]]
        ray_p = gcloud.points[sel]
        # organised scans also tell which rays came back empty (windows to open land)
        empty = (
            empty_rays(
                bundle.meta.get("sensor", {}),
                alignment.sensor_poses(),
                scans,
                max_rays=n_rays // 2,
                seed=cfg.structure.seed,
            )
            if has_views and not bundle.registered
            else None
        )
        n_empty = 0 if empty is None else len(empty[0])
        try:
            structure = extract_structure(
                plane_pts,
                cfg.structure,
                view_origins=plane_org if has_views else None,
                ray_origins=ray_o if has_views else None,
                ray_points=ray_p if has_views else None,
                empty_rays=empty,
                path=gcloud.origins if has_views and not bundle.registered else None,
            )
        except ScenekitError as exc:
            _no_storey(bundle, pts, cfg, exc)
            raise
        upd(1, 1)
    timings["structure"] = time.perf_counter() - t
    t = time.perf_counter()
    objects = _fit_budget(structure.objects, cfg.triangle_budget)
    structure.objects = objects
    with prog("export scene dir") as upd:
        done = [0]

        def step() -> None:
            done[0] += 1
            upd(done[0], len(objects))

        band = None
        if gcloud.intensity is not None:
            band = wall_intensity(
                structure.wall_names,
                gcloud.points[sel],
                gcloud.origins[gcloud.scan_id[sel]],
                gcloud.intensity[sel],
                structure.floor_z,
                structure.ceiling_z,
            )
        evidence = object_evidence(structure, band)
        write_named_scene(
            objects,
            out,
            evidence=evidence,
            frequency_hz=cfg.frequency_hz,
            overwrite=overwrite,
            source=str(bundle_path),
            progress=step,
        )
        alignment.write_csv(out / "trajectory.csv")
    timings["export"] = time.perf_counter() - t
    sensor_path = alignment.sensor_poses()[:, :3, 3] if has_views else np.zeros((0, 3))
    findings = check_structure(
        structure,
        sensor_path,
        len(pts),
        cfg.plausibility,
        capture=bundle.capture,
        cloud=pts,
    )
    result = ReconstructResult(
        structure=structure,
        alignment=alignment,
        cloud=pts,
        timings_s=timings,
        plausibility=findings,
    )
    n_in = int(sum(len(s.points) for s in scans))
    triangles = int(sum(len(f) for _, _, f in objects.values()))
    total = sum(timings.values())
    gate = range_gate(bundle.capture, cfg.align)
    result.report = {
        "capture": bundle.capture,
        "path": _path_taken(bundle, has_views),
        "range_gate_m": [gate[0], gate[1] if np.isfinite(gate[1]) else None],
        "odometry": "odometry.csv" if bundle.has_odometry else "none (registration alone)",
        "points_in": n_in,
        "points_mapped": len(gcloud.points),
        "points_dynamic_removed": n_dynamic,
        "points_clean": len(pts),
        "triangles": triangles,
        "objects": len(objects),
        "timings_s": timings,
        "total_s": total,
        "points_per_s": n_in / total if total > 0 else 0.0,
        "registration_s": alignment.seconds_in_registration,
        "prediction": alignment.prediction,
        "registration_skipped": alignment.updated.count(False),
        "clutter_meshes": structure.clutter_meshes,
        "manhattan": structure.manhattan,
        "floor_z_m": structure.floor_z,
        "ceiling_z_m": structure.ceiling_z,
        "ceiling_inferred": structure.ceiling_inferred,
        "empty_rays": n_empty,
        "rooms": [
            {
                "ceiling": name,
                "area_m2": round(r.area_m2, 2),
                "ceiling_z_m": round(r.ceiling_z, 3),
                "inferred": r.inferred,
                "coverage": round(r.coverage, 3),
            }
            for name, r in structure.rooms
        ],
        "plausibility": [f.to_json() for f in findings],
        "walls": [
            {
                "length_m": w.length(),
                "thickness_m": w.thickness,
                "both_faces": w.both_faces,
                "thickness_from_reveals": w.thickness_from_reveals,
                "exterior": w.exterior,
            }
            for w in structure.walls
        ],
        "evidence": {name: e.model_dump(exclude_none=True) for name, e in evidence.items()},
    }
    if report:
        t = time.perf_counter()
        with prog("evaluate") as upd:
            result.report["evaluation"] = evaluate(bundle, result, out / "plan.png")
            upd(1, 1)
        timings["evaluate"] = time.perf_counter() - t
        write_text_atomic(out / "report.json", json.dumps(jsonable(result.report), indent=1) + "\n")
    return result


def _path_taken(bundle: Bundle, has_views: bool) -> str:
    """One sentence for the report: which reconstruction path this bundle took."""
    if bundle.registered:
        views = (
            "scanner positions orient surfaces and openings"
            if has_views
            else "no sensor positions, so no ray evidence for openings"
        )
        return (
            f"registered ({bundle.capture}): poses taken as they are, no per-scan filter; {views}"
        )
    if not bundle.has_odometry:
        return "spinning LiDAR without odometry: UKF with registration alone"
    return "spinning LiDAR: UKF (odometry/IMU prediction) + scan-to-map registration"


def _no_storey(bundle: Bundle, pts: F64, cfg: ReconstructConfig, exc: ScenekitError) -> None:
    """Raise RC010 as a :class:`PlausibilityError` when structure extraction failed on a cloud
    that has no storey structure (the real cause, rather than the missing plane)."""
    from scenekit.errors import PlausibilityError
    from scenekit.scan.plausibility import CHECKS, no_storey_reason

    if "RC010" in cfg.plausibility.ignore:
        return
    why = no_storey_reason(bundle.capture, pts, cfg.plausibility)
    if why is None:
        return
    check = CHECKS["RC010"]
    finding = PlausibilityFinding("RC010", check.level, check.title, why)
    raise PlausibilityError(
        f"{finding.line()} (structure extraction stopped: {exc.message})",
        [finding.to_json()],
        path=bundle.root,
    ) from None


def _fit_budget(
    objects: dict[str, tuple[str, F64, I64]], budget: int
) -> dict[str, tuple[str, F64, I64]]:
    """Planar primitives are already minimal; over budget, drop the smallest furniture boxes."""
    total = sum(len(f) for _, _, f in objects.values())
    if total <= budget:
        return objects
    from scenekit.scan.geometry import mesh_area

    furniture = sorted(
        (k for k, (c, _, _) in objects.items() if c == "furniture"),
        key=lambda k: mesh_area(objects[k][1], objects[k][2]),
    )
    kept = dict(objects)
    for k in furniture:
        if total <= budget:
            break
        total -= len(kept.pop(k)[2])
    return kept


def jsonable(x: Any) -> Any:
    """Plain JSON types (numpy scalars to Python, floats rounded to 6 digits)."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float):
        return round(x, 6)
    return x
