"""Cost per sample of each modality of a SMART-style run: channels, LiDAR, voxels, cameras.

Scene: Sionna's simple_street_canyon (converted to a scene dir); config:
``samples/scenarios/nlos_moving_car_opposite_lane.toml`` (a van moving through the line of
sight, so every sample needs its own solver call) with the trajectory cut to ``--samples``
samples. Per modality the median wall time per sample [s] over the samples after the first
(the first, which includes Dr.Jit/Mitsuba JIT compilation, is reported separately), and the
stored bytes per sample. Then the whole ``simulate()`` call with every modality on.

Run: ``python bench/sensors.py`` (``--samples 8``, ``--resolution 128 96``, ``--spp 16``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from scenekit.convert import convert_xml
from scenekit.rt.config import SimulationConfig, load_config
from scenekit.rt.examples import sionna_example_xml

TEMPLATE = (
    Path(__file__).resolve().parent.parent / "samples/scenarios/nlos_moving_car_opposite_lane.toml"
)


def _config(n: int, resolution: tuple[int, int], spp: int) -> SimulationConfig:
    cfg = load_config(TEMPLATE)
    data = cfg.model_dump(mode="python", exclude_none=True)
    traj = data["receivers"][0]
    step = (np.array(traj["end_m"]) - np.array(traj["start_m"])) / traj["num_samples"]
    traj["end_m"] = list(np.array(traj["start_m"]) + step * n)
    traj["num_samples"] = n
    for cam in data["sensors"]["cameras"]:
        cam["resolution"] = list(resolution)
        cam["samples_per_pixel"] = spp
    dyn = data["obstacles"]["dynamic"][0]
    dyn["end_time_s"] = 6.0  # keep the van's speed of the full template (10 m/s)
    return SimulationConfig.model_validate(data)


def _stats(xs: list[float]) -> dict[str, float]:
    rest = xs[1:] or xs
    return {"first_s": round(xs[0], 4), "median_s": round(statistics.median(rest), 4)}


def run(n: int, resolution: tuple[int, int], spp: int) -> dict[str, Any]:
    from scenekit.rt.obstacles import Obstacles
    from scenekit.rt.sensors import capture
    from scenekit.rt.sim_compute import Receivers, compute_shard, object_table
    from scenekit.rt.sim_scene import load_sionna_scene, resolve_scene
    from scenekit.rt.simulate import simulate

    cfg = _config(n, resolution, spp)
    assert cfg.obstacles is not None
    with tempfile.TemporaryDirectory(prefix="bench-sensors-") as tmp:
        root = Path(tmp)
        convert_xml(sionna_example_xml("simple_street_canyon"), root / "scene")
        src = resolve_scene(root / "scene")
        scene = load_sionna_scene(src, cfg)
        obstacles = Obstacles(scene, cfg, cfg.obstacles)
        rx = Receivers.from_config(cfg)
        names = object_table(scene)
        from scenekit.rt.backend import import_sionna_rt

        solver = import_sionna_rt().PathSolver(deterministic=True)
        chan: list[float] = []
        for i in range(len(rx)):
            t0 = time.perf_counter()
            obstacles.place(float(rx.times[i]))
            compute_shard(scene, solver, cfg, rx, np.array([i]), None, names)
            chan.append(time.perf_counter() - t0)
        (root / "cap").mkdir()
        cap = capture(root / "cap", scene, cfg, src.model, rx, obstacles)
        h5_bytes = (root / "cap" / "sensors.h5").stat().st_size
        png_bytes = [p.stat().st_size for p in cap.images]
        result: dict[str, Any] = {
            "samples": n,
            "camera_resolution": list(resolution),
            "camera_spp": spp,
            "lidar_rays_per_scan": cfg.sensors.lidar.beams * cfg.sensors.lidar.columns
            if cfg.sensors and cfg.sensors.lidar
            else 0,
            "channels (1 PathSolver call, depth 3, 1e5 samples/src)": _stats(chan),
            "lidar_setup_s": round(cap.timings.get("lidar_setup", [0.0])[0], 4),
        }
        for key, xs in cap.timings.items():
            if key != "lidar_setup":
                result[key] = _stats(xs)
        result["sensors_h5_bytes_per_sample"] = h5_bytes // max(n, 1)
        result["png_bytes_mean"] = int(statistics.mean(png_bytes)) if png_bytes else 0
        t0 = time.perf_counter()
        simulate(root / "scene", cfg, root / "run")
        total = time.perf_counter() - t0
        result["simulate_all_on_s_per_sample"] = round(total / n, 3)
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--resolution", type=int, nargs=2, default=(128, 96))
    ap.add_argument("--spp", type=int, default=16)
    args = ap.parse_args()
    res = run(args.samples, (args.resolution[0], args.resolution[1]), args.spp)
    sys.stdout.write(json.dumps(res, indent=2) + "\n")


if __name__ == "__main__":
    main()
