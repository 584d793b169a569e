"""Benchmark ``scenekit simulate`` against a hand-written Sionna RT 2.2 script, in one run.

1. **Overhead**: the same radio map and CIRs on simple_street_canyon (100 receivers in the
   streets, max depth 3), once through ``scenekit.rt.simulate.simulate`` (checks, HDF5 with
   gzip, manifest with sha256; images off) and once as the script a user would write
   (load, arrays, devices, PathSolver, ``cir``/``cfr``/``taps``, RadioMapSolver, ``np.savez``).
   Median of ``--repeat`` (5) alternating runs in this process, after one warm-up each, so
   JIT compilation is excluded from both. Target: ratio <= 1.05.
2. **Throughput**: CIRs per second for 10, 100 and 1,000 receivers (batched: one solver
   call per shard; the auto shard size keeps the deterministic solver within the 2 GiB
   memory budget), and the cost per receiver, for deterministic (the default, needed for
   byte-identical resumes) and non-deterministic solving.
3. **Peak memory** of a fresh process simulating 1,000 receivers (max RSS). Target < 4 GiB.

Run: ``python bench/simulate.py`` (``--quick`` uses 2 repeats and skips the 1,000 point).
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from scenekit.convert import convert_xml
from scenekit.rt.config import SimulationConfig, parse_config
from scenekit.rt.examples import sionna_example_xml
from scenekit.rt.simulate import simulate

TX = (-30.0, 0.0, 20.0)


def street_points(n: int, seed: int = 0) -> list[list[float]]:
    """``n`` receivers at 1.5 m in the main street of simple_street_canyon (y in -7..8 m)."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-85, 85, n)
    y = rng.uniform(-7, 8, n)
    return [[float(a), float(b), 1.5] for a, b in zip(x, y, strict=True)]


def bench_config(
    n_rx: int, samples: int = 200_000, radio_map: bool = True, deterministic: bool = True
) -> SimulationConfig:
    data: dict[str, Any] = {
        "frequency_hz": 3.5e9,
        "tx_array": {"num_rows": 1, "num_cols": 4},
        "transmitters": [{"name": "bs", "position_m": list(TX), "orientation_rad": [0, 0, 0]}],
        "receivers": [{"kind": "points", "positions_m": street_points(n_rx)}],
        "solver": {
            "max_depth": 3,
            "samples_per_src": samples,
            "seed": 1,
            "deterministic": deterministic,
        },
        "ofdm": {"num_subcarriers": 64},
        "beams": {"codebook": "none"},
        "output": {"images": False, "store_vertices": False},
    }
    if radio_map:
        data["radio_maps"] = [
            {
                "name": "m",
                "center_m": [0, 0, 1.5],
                "size_m": [180, 120],
                "cell_size_m": [2, 2],
                "samples_per_tx": 10**6,
            }
        ]
    return parse_config(data)


def hand_written(rt: Any, mi: Any, xml: Path, cfg: SimulationConfig, out: Path) -> None:
    """What a user writes by hand for the same outputs."""
    scene = rt.load_scene(str(xml), merge_shapes=False)
    scene.frequency = cfg.frequency_hz
    scene.bandwidth = cfg.bandwidth_hz
    scene.tx_array = rt.PlanarArray(num_rows=1, num_cols=4, pattern="iso", polarization="V")
    scene.rx_array = rt.PlanarArray(num_rows=1, num_cols=1, pattern="iso", polarization="V")
    scene.add(rt.Transmitter("bs", position=list(TX), orientation=[0.0, 0.0, 0.0], power_dbm=30.0))
    pts = cfg.receivers[0].positions()
    for i, p in enumerate(pts):
        scene.add(rt.Receiver(f"rx{i}", position=[float(v) for v in p]))
    paths = rt.PathSolver(deterministic=True)(
        scene, max_depth=3, samples_per_src=cfg.solver.samples_per_src, synthetic_array=True, seed=1
    )
    a, tau = paths.cir(normalize_delays=False, out_type="numpy")
    freqs = rt.subcarrier_frequencies(64, 30e3)
    h = paths.cfr(frequencies=freqs, normalize_delays=False, out_type="numpy")
    taps = paths.taps(
        bandwidth=cfg.bandwidth_hz, l_min=-6, l_max=20, normalize_delays=False, out_type="numpy"
    )
    rm = rt.RadioMapSolver()(
        scene,
        center=mi.Point3f(0, 0, 1.5),
        orientation=mi.Point3f(0, 0, 0),
        size=mi.Point2f(180, 120),
        cell_size=mi.Point2f(2, 2),
        samples_per_tx=10**6,
        max_depth=3,
        seed=1,
    )
    np.savez(
        out / "hand.npz",
        a=a,
        tau=tau,
        h=h,
        taps=taps,
        pg=rm.path_gain.numpy(),
        rss=rm.rss.numpy(),
        sinr=rm.sinr.numpy(),
        valid=paths.valid.numpy(),
        theta_t=paths.theta_t.numpy(),
        phi_t=paths.phi_t.numpy(),
        theta_r=paths.theta_r.numpy(),
        phi_r=paths.phi_r.numpy(),
        doppler=paths.doppler.numpy(),
        inter=paths.interactions.numpy(),
    )


def overhead(scene_dir: Path, work: Path, repeat: int) -> dict[str, Any]:
    from scenekit.rt.backend import import_mitsuba, import_sionna_rt

    rt, mi = import_sionna_rt(), import_mitsuba()
    cfg = bench_config(100)
    xml = scene_dir / "scene.xml"
    t_sk, t_hand = [], []
    for i in range(repeat + 1):  # first round warms the JIT cache for both
        t0 = time.perf_counter()
        simulate(scene_dir, cfg, work / "ovh", overwrite=True)
        t1 = time.perf_counter()
        hand_written(rt, mi, xml, cfg, work)
        t2 = time.perf_counter()
        if i:
            t_sk.append(t1 - t0)
            t_hand.append(t2 - t1)
    sk, hand = statistics.median(t_sk), statistics.median(t_hand)
    return {"scenekit_s": sk, "hand_s": hand, "ratio": sk / hand, "runs": repeat}


def throughput(
    scene_dir: Path, work: Path, sizes: list[int], deterministic: bool
) -> list[dict[str, Any]]:
    out = []
    for n in sizes:
        cfg = bench_config(n, radio_map=False, deterministic=deterministic)
        simulate(scene_dir, cfg, work / f"tp{n}", overwrite=True)  # warm-up (JIT)
        t0 = time.perf_counter()
        res = simulate(scene_dir, cfg, work / f"tp{n}", overwrite=True)
        dt = time.perf_counter() - t0
        out.append(
            {
                "receivers": n,
                "shards": res.n_shards,
                "seconds": dt,
                "cir_per_s": n / dt,
                "ms_per_rx": 1e3 * dt / n,
            }
        )
    return out


CHILD = """
import json, resource, sys, time
sys.path.insert(0, {bench!r})
from simulate import bench_config
from scenekit.rt.simulate import simulate
from pathlib import Path
t0 = time.perf_counter()
res = simulate(Path({scene!r}), bench_config(1000), Path({out!r}), overwrite=True)
print(json.dumps({{"seconds": time.perf_counter() - t0, "maxrss_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}}))
"""


def peak_memory(scene_dir: Path, work: Path) -> dict[str, Any]:
    code = CHILD.format(
        bench=str(Path(__file__).parent), scene=str(scene_dir), out=str(work / "mem")
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    data: dict[str, Any] = json.loads(proc.stdout.strip().splitlines()[-1])
    data["peak_gib"] = data["maxrss_kib"] / 2**20
    return data


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    repeat = 2 if args.quick else args.repeat
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        scene_dir = work / "canyon"
        convert_xml(sionna_example_xml("simple_street_canyon"), scene_dir)
        ovh = overhead(scene_dir, work, repeat)
        print(
            f"overhead (100 rx + 2 m radio map, median of {repeat}): scenekit {ovh['scenekit_s']:.3f} s, "
            f"hand-written Sionna {ovh['hand_s']:.3f} s, ratio {ovh['ratio']:.3f} (target <= 1.05)"
        )
        sizes = [10, 100] if args.quick else [10, 100, 1000]
        for det in (True, False):
            print(f"deterministic={det}: receivers  shards  seconds  CIR/s   ms/rx")
            for r in throughput(scene_dir, work, sizes, det):
                print(
                    f"{'':19s}{r['receivers']:9d}  {r['shards']:6d}  {r['seconds']:7.3f}  "
                    f"{r['cir_per_s']:6.1f}  {r['ms_per_rx']:6.2f}"
                )
        if not args.quick:
            mem = peak_memory(scene_dir, work)
            print(
                f"peak memory, 1000 rx in a fresh process: {mem['peak_gib']:.2f} GiB ({mem['seconds']:.1f} s incl. JIT) (target < 4 GiB)"
            )
    _ = resource


if __name__ == "__main__":
    main()
