"""Spread of the reconstruction test metrics over simulation seeds (what the test margins rest on).

``tests/scan/test_reconstruct.py`` checks one small one-room bundle (seed 3). This script
simulates the same configuration with other seeds, reconstructs each, and prints per seed and
as min / median / max: ATE RMSE [m], structure F-score at 5 cm, the worst relative area error of
walls/floor/ceiling, opening precision and recall, and the worst opening-corner error [m] (the
quantity ``test_openings_found_by_visibility_within_10cm`` bounds). The test thresholds should
sit outside the worst value seen here, with margin.

``--vary ransac`` keeps the test's own bundle (seed 3) and varies the RANSAC/ray-subsample
seed instead (``structure.seed``): the spread of one building under small numeric changes,
which is what a test on that one bundle must tolerate.

Run: ``python bench/spread.py`` (``--seeds 10``, ``--vary ransac``, ``--threads N``).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from scenekit.scan.config import ReconstructConfig
from scenekit.scan.reconstruct import ReconstructResult, reconstruct
from scenekit.scan.simulate import SimConfig, simulate_bundle


def worst_corner_error(bundle: Path, result: ReconstructResult) -> float:
    """Largest distance [m] (max-norm over corners) from a true opening to the nearest found one."""
    doc = json.loads((bundle / "ground_truth" / "building.json").read_text())
    found = [
        (wall.origin + r.u0 * wall.direction, wall.origin + r.u1 * wall.direction, r)
        for wall in result.structure.walls
        for _, r in wall.openings
    ]
    worst = 0.0
    for w in doc["walls"]:
        o, d = np.array(w["origin"]), np.array(w["direction"])
        for op in w["openings"]:
            a = np.array([*(o + op["u0"] * d), op["z0"]])
            b = np.array([*(o + op["u1"] * d), op["z1"]])
            best = min(
                (
                    float(
                        np.abs(
                            np.sort([[*fa[:2], r.z0], [*fb[:2], r.z1]], axis=0)
                            - np.sort([a, b], axis=0)
                        ).max()
                    )
                    for fa, fb, r in found
                ),
                default=float("inf"),
            )
            worst = max(worst, best)
    return worst


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--vary", choices=["bundle", "ransac"], default="bundle")
    args = ap.parse_args()
    keys = ["ate_m", "f5", "area_err", "open_p", "open_r", "corner_m"]
    rows: list[list[float]] = []
    print(f"{'seed':>4s} " + " ".join(f"{k:>9s}" for k in keys))
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.seeds):
            bundle_seed = seed if args.vary == "bundle" else 3
            bundle = Path(tmp) / f"b{bundle_seed}"
            if not bundle.exists():
                sim = SimConfig(rooms=1, scan_rate_hz=1.0, beams=32, azimuth_steps=180)
                simulate_bundle(bundle, sim.model_copy(update={"seed": bundle_seed}))
            cfg = ReconstructConfig()
            if args.vary == "ransac":
                structure = cfg.structure.model_copy(update={"seed": seed})
                cfg = cfg.model_copy(update={"structure": structure})
            res = reconstruct(
                bundle, Path(tmp) / f"s{seed}", cfg, report=True, threads=args.threads
            )
            ev = res.report["evaluation"]
            areas = ev["class_area_m2"]
            area_err = max(
                abs(areas[c]["reconstructed"] - areas[c]["ground_truth"]) / areas[c]["ground_truth"]
                for c in ("wall", "floor", "ceiling")
            )
            row = [
                ev["trajectory"]["ate_rmse_m"],
                ev["structure_vs_gt_scene"]["fscore@5cm"],
                area_err,
                ev["openings"]["precision"],
                ev["openings"]["recall"],
                worst_corner_error(bundle, res),
            ]
            rows.append(row)
            print(f"{seed:4d} " + " ".join(f"{v:9.4f}" for v in row), flush=True)
    a = np.array(rows)
    for name, fn in (("min", np.min), ("med", np.median), ("max", np.max)):
        print(f"{name:>4s} " + " ".join(f"{v:9.4f}" for v in fn(a, axis=0)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
