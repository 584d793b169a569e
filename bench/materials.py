"""Materials from evidence vs the truth: wall-material confusion matrix and the RF cost.

For N seeds of ``scan synth``'s building family (1-3 rooms, no furniture, partition
thickness drawn in 8-15 cm, exterior walls 20 cm concrete, interior walls plaster), reconstructs each bundle and
matches every reconstructed wall to its true wall (parallel centre lines within 15 cm). Prints,
weighted by wall area: the confusion matrix true material x assigned material, the agreement,
and the share of window area that is glass.

With ``--rf``, also the path-gain cost of the materials alone: the ground-truth geometry is
simulated (3.5 GHz, one AP in the corridor, receivers on a 1 m grid at 1.5 m) with (a) its
true materials, (b) names only (every wall the default rule's 20 cm concrete, what scenekit
did before evidence), (c) the twin's assigned materials carried over to the matched true
walls; RMSE of (b) and (c) against (a).

Run: ``python bench/materials.py`` (``--seeds 6``, ``--rf``).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from scenekit.materials.assign import assign_materials
from scenekit.materials.itu import load_itu_table
from scenekit.materials.rules import load_naming_rules
from scenekit.scan.reconstruct import reconstruct
from scenekit.scan.simulate import SimConfig, simulate_bundle
from scenekit.scene.mesh_io import read_mesh
from scenekit.scene.scenedir import mesh_sources, read_scene_dir, write_scene_dir

sys.path.insert(0, str(Path(__file__).resolve().parent))
from generalise import with_wall_materials  # a sibling bench script

TRUE_ITU = {True: "concrete", False: "plasterboard"}


def _segment(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre and unit direction of a vertical wall quad set (2-D)."""
    xy = v[:, :2]
    c = xy.mean(axis=0)
    _, _, vt = np.linalg.svd(xy - c, full_matrices=False)
    return c, vt[0]


def match_walls(scene_dir: Path, building: dict[str, Any]) -> dict[str, int]:
    """Reconstructed wall name -> index of the true wall it lies on (parallel, within 15 cm)."""
    out: dict[str, int] = {}
    scene = read_scene_dir(scene_dir)
    for obj in scene.objects:
        if obj.category != "wall":
            continue
        v, _ = read_mesh(scene_dir / obj.mesh)
        c, d = _segment(v)
        best = None
        for k, w in enumerate(building["walls"]):
            o, wd = np.array(w["origin"]), np.array(w["direction"])
            if abs(float(np.dot(d, wd))) < 0.98:
                continue
            rel = c - o
            off = abs(float(rel[0] * wd[1] - rel[1] * wd[0]))
            u = float(rel @ wd)
            if off < 0.15 and -0.3 <= u <= w["length"] + 0.3 and (best is None or off < best[0]):
                best = (off, k)
        if best is not None:
            out[obj.name] = best[1]
    return out


def _area(scene_dir: Path, mesh: str) -> float:
    v, f = read_mesh(scene_dir / mesh)
    a = v[f[:, 1]] - v[f[:, 0]]
    b = v[f[:, 2]] - v[f[:, 0]]
    return float(0.5 * np.linalg.norm(np.cross(a, b), axis=1).sum())


def _sim_config(rooms: int) -> dict[str, Any]:
    length = 4.0 * rooms
    return {
        "frequency_hz": 3.5e9,
        "transmitters": [{"name": "ap", "position_m": [length / 2, 1.0, 2.2]}],
        "receivers": [
            {
                "kind": "grid",
                "name": "ues",
                "center_m": [length / 2, 3.5, 1.5],
                "size_m": [length - 1.0, 6.0],
                "spacing_m": [1.0, 1.0],
            }
        ],
        "solver": {"max_depth": 3, "samples_per_src": 100000, "seed": 1},
        "output": {"images": False, "video": False},
    }


def rf_rmse(
    tmp: Path, bundle: Path, recon: Path, match: dict[str, int], rooms: int
) -> tuple[float, float]:
    """Path-gain RMSE [dB] vs the truth of (names only, twin's materials) on the GT geometry."""
    from scenekit.fidelity import compare_runs
    from scenekit.rt.simulate import simulate

    gt = bundle / "ground_truth" / "scene"
    cfg = _sim_config(rooms)
    table = load_itu_table()
    truth = read_scene_dir(gt)
    bare = tuple(o.model_copy(update={"evidence": None, "provenance": None}) for o in truth.objects)
    names_only = assign_materials(
        truth.model_copy(update={"objects": bare}),
        load_naming_rules(table=table),
        table,
        3.5e9,
        force=True,
    ).scene
    write_scene_dir(names_only, mesh_sources(names_only, gt), tmp / "names")
    twin_scene = read_scene_dir(recon)
    carried: dict[str, tuple[str, float]] = {}
    for name, k in match.items():
        m = twin_scene.object(name).material
        if m is not None and m.itu_type is not None:
            carried[f"wall_{k:03d}"] = (m.itu_type, m.thickness_m)
    with_wall_materials(gt, tmp / "twinmat", carried)
    runs = {}
    for label, scene in (("truth", gt), ("names", tmp / "names"), ("twinmat", tmp / "twinmat")):
        simulate(scene, cfg, tmp / f"run_{label}")
        runs[label] = tmp / f"run_{label}"
    out = []
    for label in ("names", "twinmat"):
        metrics = compare_runs(runs[label], runs["truth"]).metrics
        out.append(float(metrics["path_gain_db"]["rmse"]))
    return out[0], out[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--rf", action="store_true", help="also simulate the RF cost (slower)")
    args = ap.parse_args()
    confusion: dict[tuple[str, str], float] = defaultdict(float)
    glass = [0.0, 0.0]
    rf: list[tuple[float, float]] = []
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        for seed in range(args.seeds):
            rng = np.random.default_rng(1000 + seed)
            rooms = 1 + seed % 3
            cfg = SimConfig(
                rooms=rooms,
                seed=seed,
                partition_m=round(float(rng.uniform(0.08, 0.15)), 3),
                furniture=False,  # receivers at 1.5 m would sit inside cabinets
            )
            bundle = tmp / f"b{seed}"
            simulate_bundle(bundle, cfg)
            recon = tmp / f"s{seed}"
            reconstruct(bundle, recon)
            building = json.loads((bundle / "ground_truth" / "building.json").read_text())
            match = match_walls(recon, building)
            scene = read_scene_dir(recon)
            for obj in scene.objects:
                if obj.material is None:
                    continue
                if obj.category == "window":
                    a = _area(recon, obj.mesh)
                    glass[1] += a
                    glass[0] += a if obj.material.itu_type == "glass" else 0.0
                if obj.category != "wall" or obj.name not in match:
                    continue
                truth = TRUE_ITU[bool(building["walls"][match[obj.name]]["exterior"])]
                confusion[(truth, obj.material.itu_type or "?")] += _area(recon, obj.mesh)
            line = f"seed {seed}: {rooms} room(s), partitions {cfg.partition_m:.3f} m, {len(match)} walls matched"
            if args.rf:
                rf.append(rf_rmse(tmp / f"rf{seed}", bundle, recon, match, rooms))
                line += (
                    f", path-gain RMSE names-only {rf[-1][0]:.2f} dB, evidence {rf[-1][1]:.2f} dB"
                )
            print(line, flush=True)
    truths = sorted({t for t, _ in confusion})
    assigned = sorted({a for _, a in confusion})
    print("\nwall area [m^2]: true material (rows) x assigned material (columns)")
    print(f"{'':14s}" + "".join(f"{a:>14s}" for a in assigned))
    for t in truths:
        print(f"{t:14s}" + "".join(f"{confusion[(t, a)]:14.1f}" for a in assigned))
    total = sum(confusion.values())
    agree = sum(v for (t, a), v in confusion.items() if t == a)
    print(f"\nwall-material agreement: {agree / total:.1%} of {total:.0f} m^2 of matched walls")
    if glass[1]:
        print(f"windows glass: {glass[0] / glass[1]:.1%} of {glass[1]:.1f} m^2")
    if rf:
        names, ev = np.array(rf).T
        print(
            f"path-gain RMSE vs truth on GT geometry (median over seeds): names only "
            f"{np.median(names):.2f} dB, evidence {np.median(ev):.2f} dB"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
