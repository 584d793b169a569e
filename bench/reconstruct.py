"""Benchmark ``scenekit reconstruct`` on a synthetic multi-room bundle, against KISS-ICP.

Simulates a 3-room building (2 % odometry scale error, 1 deg/m heading drift, a biased
noisy IMU; about 1 million points by default), reconstructs it with ``--report`` and runs
KISS-ICP (``pip install kiss-icp``) on the same scans in the same run. Prints one JSON
object: ATE RMSE (Umeyama-aligned, both methods, and raw odometry), structure F-score at
2 / 5 cm vs the GT scene, opening counts, triangles, per-stage timings, points per second
and the share of time spent inside registration calls.

Run: ``python bench/reconstruct.py`` (``--quick`` for a 16-beam 0.5 Hz bundle,
``--no-kiss`` to skip KISS-ICP, ``--keep DIR`` to keep the bundle and scene dir).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from scenekit.scan.bundle import read_bundle
from scenekit.scan.evaluate import ate_rmse
from scenekit.scan.reconstruct import jsonable, reconstruct
from scenekit.scan.simulate import SimConfig, simulate_bundle


def run_kiss_icp(bundle_dir: Path, voxel: float | None) -> dict[str, Any]:
    """KISS-ICP odometry over the bundle's scans; ATE of its base trajectory vs GT."""
    try:
        from kiss_icp.config import KISSConfig
        from kiss_icp.kiss_icp import KissICP
    except ImportError:
        return {"skipped": "pip install kiss-icp"}
    b = read_bundle(bundle_dir)
    assert b.ground_truth is not None
    cfg = KISSConfig()
    cfg.data.deskew = False
    cfg.data.max_range = 25.0
    cfg.data.min_range = 0.3
    cfg.mapping.voxel_size = voxel if voxel is not None else cfg.data.max_range / 100.0
    kiss = KissICP(cfg)
    t_bs = b.lidar_to_base.matrix()
    poses = []
    t0 = time.perf_counter()
    n_points = 0
    for k in range(len(b.scans)):
        pts = b.scan(k).points.astype(np.float64)
        n_points += len(pts)
        kiss.register_frame(pts, np.zeros(len(pts)))
        poses.append(np.asarray(kiss.last_pose) @ np.linalg.inv(t_bs))
    seconds = time.perf_counter() - t0
    est = np.stack(poses)
    gt = b.ground_truth.matrices()[:, :3, 3]
    ate, _ = ate_rmse(est[:, :3, 3], gt)
    ate6, _ = ate_rmse(est[:, :3, 3], gt, dof=6)
    return {
        "voxel_m": cfg.mapping.voxel_size,
        "ate_rmse_m": ate,
        "ate_rmse_umeyama_6dof_m": ate6,
        "seconds": seconds,
        "points_per_s": n_points / seconds,
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print one JSON object on stdout."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="16 beams, 0.5 Hz (about 220k points)")
    ap.add_argument("--no-kiss", action="store_true")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--keep", type=Path, default=None, help="keep bundle/ and scene/ here")
    args = ap.parse_args(argv)
    if args.quick:
        sim = SimConfig(rooms=3, scan_rate_hz=0.5, beams=16, azimuth_steps=360, seed=args.seed)
    else:
        sim = SimConfig(rooms=3, scan_rate_hz=1.0, beams=32, azimuth_steps=400, seed=args.seed)
    work = Path(tempfile.mkdtemp(prefix="scenekit-bench-")) if args.keep is None else args.keep
    work.mkdir(parents=True, exist_ok=True)
    bundle, scene = work / "bundle", work / "scene"
    try:
        t = time.perf_counter()
        summary = simulate_bundle(bundle, sim, overwrite=True)
        sim_s = time.perf_counter() - t
        result = reconstruct(bundle, scene, report=True, overwrite=True)
        rep = result.report
        ev = rep["evaluation"]
        out: dict[str, Any] = {
            "bundle": {**summary, "simulate_s": sim_s, "config": sim.model_dump()},
            "ate_rmse_m": ev["trajectory"]["ate_rmse_m"],
            "ate_rmse_umeyama_6dof_m": ev["trajectory"]["ate_rmse_umeyama_6dof_m"],
            "ate_rmse_odometry_m": ev["trajectory"]["ate_rmse_odometry_m"],
            "openings": ev.get("openings"),
            "structure": ev.get("structure_vs_gt_scene"),
            "cloud_vs_gt_mesh": ev.get("cloud_vs_gt_mesh"),
            "object_counts": ev.get("object_counts"),
            "class_area_m2": ev.get("class_area_m2"),
            "triangles": rep["triangles"],
            "points_in": rep["points_in"],
            "timings_s": rep["timings_s"],
            "reconstruct_s_without_evaluation": rep["total_s"],
            "points_per_s": rep["points_per_s"],
            "registration_share": rep["registration_s"] / rep["total_s"],
        }
        if not args.no_kiss:
            out["kiss_icp_same_scans"] = run_kiss_icp(bundle, None)
            # KISS-ICP is built for ~10 Hz scans (constant-velocity prior): compare both on
            # a 10 Hz bundle of the same tour as well, so it is not judged off its design point
            fast = sim.model_copy(update={"scan_rate_hz": 10.0, "beams": 16, "azimuth_steps": 256})
            fast_bundle, fast_scene = work / "bundle_10hz", work / "scene_10hz"
            simulate_bundle(fast_bundle, fast, overwrite=True)
            fast_rep = reconstruct(fast_bundle, fast_scene, report=True, overwrite=True).report
            fast_ev = fast_rep["evaluation"]
            out["at_10hz"] = {
                "scans": fast_ev["trajectory"]["scans"],
                "points_in": fast_rep["points_in"],
                "scenekit_ate_rmse_m": fast_ev["trajectory"]["ate_rmse_m"],
                "scenekit_ate_rmse_umeyama_6dof_m": fast_ev["trajectory"][
                    "ate_rmse_umeyama_6dof_m"
                ],
                "scenekit_s": fast_rep["total_s"],
                "scenekit_fscore@5cm": fast_ev["structure_vs_gt_scene"]["fscore@5cm"],
                "kiss_icp": run_kiss_icp(fast_bundle, None),
                "kiss_icp_voxel_0.1": run_kiss_icp(fast_bundle, 0.1),
            }
            kiss = out["at_10hz"]["kiss_icp"]
            if "ate_rmse_m" in kiss:
                out["at_10hz"]["ate_ratio_scenekit_over_kiss"] = (
                    out["at_10hz"]["scenekit_ate_rmse_m"] / kiss["ate_rmse_m"]
                )
        sys.stdout.write(json.dumps(jsonable(out), indent=1) + "\n")
    finally:
        if args.keep is None:
            shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
