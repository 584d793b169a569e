"""Benchmark ``scenekit run`` end to end: wall time fresh and re-run, and twin fidelity.

Runs ``python -m scenekit run BUNDLE -c CONFIG -o OUT --json`` in a subprocess
pinned to two cores (``taskset -c 0,1`` when available), twice: fresh (every stage runs)
and again with nothing changed (every stage up to date). Prints one JSON object: both wall
times [s], per-stage seconds, and the fidelity metrics (path-gain RMSE / p95 [dB],
delay-spread RMSE [ns], LoS agreement, best-beam top-1 / top-3, beam-selection loss [dB]).

Run: ``python bench/pipeline.py`` (the bundled sample with samples/pipeline.toml), or
``python bench/pipeline.py --rooms 6`` for a larger generated building (the synthetic
scanner; one access point per three rooms, a 1 m receiver grid at 2.2 m over the whole
footprint). ``--keep DIR`` keeps the run folder.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "samples" / "sim_office_bundle"
CONFIG = REPO / "samples" / "pipeline.toml"


def _generated(rooms: int, root: Path) -> tuple[Path, Path]:
    """A ``rooms``-room bundle and a pipeline config (JSON) sized to its footprint."""
    from scenekit.scan.simulate import SimConfig, simulate_bundle

    bundle = root / f"bundle_{rooms}"
    simulate_bundle(bundle, SimConfig(rooms=rooms, seed=1))
    doc: dict[str, Any] = tomllib.loads(CONFIG.read_text(encoding="utf-8"))
    length = 4.0 * rooms
    sim = doc["simulate"]
    sim["transmitters"] = [
        {
            "name": f"ap{k}",
            "position_m": [min(6.0 + 12.0 * k, length - 2.0), 1.0, 2.3],
            "look_at_m": [min(6.0 + 12.0 * k, length - 2.0), 7.0, 1.2],
            "power_dbm": 20.0,
        }
        for k in range(max(1, (rooms + 2) // 3))
    ]
    sim["receivers"] = [
        {
            "kind": "grid",
            "name": "ues",
            "center_m": [length / 2, 3.5, 2.2],
            "size_m": [length - 1.0, 6.0],
            "spacing_m": [1.0, 1.0],
        }
    ]
    sim["radio_maps"][0].update({"center_m": [length / 2, 3.5, 2.2], "size_m": [length, 7.0]})
    config = root / f"pipeline_{rooms}.json"
    config.write_text(json.dumps(doc), encoding="utf-8")
    return bundle, config


def _run(bundle: Path, config: Path, out: Path) -> tuple[float, dict[str, Any]]:
    cmd = [sys.executable, "-m", "scenekit", "run", str(bundle)]
    cmd += ["-c", str(config), "-o", str(out), "--json"]
    if shutil.which("taskset"):
        cmd = ["taskset", "-c", "0,1", *cmd]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr[-4000:])
        raise SystemExit(proc.returncode)
    return wall, json.loads(proc.stdout)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rooms", type=int, default=None, help="generate a building instead")
    ap.add_argument("--keep", type=Path, default=None, help="keep the run folder here")
    args = ap.parse_args()
    root = Path(tempfile.mkdtemp(prefix="scenekit-bench-pipeline-"))
    try:
        if args.rooms is None:
            bundle, config = SAMPLE, CONFIG
        else:
            bundle, config = _generated(args.rooms, root)
        out = root / "run"
        fresh_s, fresh = _run(bundle, config, out)
        rerun_s, rerun = _run(bundle, config, out)
        report = {
            "bundle": str(bundle),
            "config": str(config),
            "cores": "taskset -c 0,1" if shutil.which("taskset") else "all",
            "fresh_wall_s": round(fresh_s, 2),
            "rerun_wall_s": round(rerun_s, 2),
            "stages_fresh_s": {k: v["seconds"] for k, v in fresh["stages"].items()},
            "rerun_all_up_to_date": all(
                v["status"] in ("skipped", "off") for v in rerun["stages"].values()
            ),
            "fidelity": fresh["fidelity"],
        }
        sys.stdout.write(json.dumps(report, indent=1) + "\n")
        if args.keep is not None:
            shutil.copytree(out, args.keep, dirs_exist_ok=True)
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
