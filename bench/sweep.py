"""Benchmark ``scenekit sweep``: executors on one machine, in one run.

The sweep: simple_street_canyon (as a scene dir) x 8 transmitter placements along the main
street x one config (``--receivers`` receivers in the street, 200k samples, depth 3, one
shard a cell). After one sweep that fills the Dr.Jit kernel cache on disk, each executor is
started and runs the sweep twice: on fresh workers (each process's first solver call
compiles and faults in its memory) and again on the now warm workers, which is the
throughput *after start-up* the targets are about. The executors take turns for
``--rounds`` rounds and each keeps its best round (the machine may be shared: the best round
is the one the others disturbed least):

1. ``local --jobs 1`` and ``local --jobs 2`` (one Dr.Jit thread a job). Target: jobs 2 gives
   >= 1.7x the throughput of jobs 1 (receivers/s after start-up). The load average and the
   cores the workers actually got (their CPU seconds over the compute time, from /proc) are
   printed too: on a machine other people use, "2 cores" may be less.
2. ``ray`` on a local 2-CPU runtime it starts itself. Target: within 15 % of local jobs 2
   after start-up; the start-up (``ray.init`` + warming the workers) is reported.
3. Bytes: sha256 of every shard and every run manifest are identical across the three.
4. The cost of a 1,000-placement sweep on this machine, extrapolated from the measured cell
   time: ``T(N) = startup + N * t_cell / jobs``, and ``N * bytes_cell`` on disk.

Run: ``python bench/sweep.py`` (``--receivers``, ``--placements`` change the size).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

import scenekit
from scenekit.convert import convert_xml
from scenekit.rt.examples import sionna_example_xml
from scenekit.sweep.executors import make_executor

TX_Y_M = 0.0


def street_points(n: int, seed: int = 0) -> list[list[float]]:
    """``n`` receivers at 1.5 m in the main street of simple_street_canyon (y in -7..8 m)."""
    rng = np.random.default_rng(seed)
    return [
        [float(x), float(y), 1.5]
        for x, y in zip(rng.uniform(-85, 85, n), rng.uniform(-7, 8, n), strict=True)
    ]


def write_sweep(work: Path, n_rx: int, n_tx: int, samples: int) -> Path:
    """The scene dir, ``sim.toml`` and ``sweep.toml`` of the benchmark sweep."""
    scene = work / "canyon"
    if not scene.exists():
        convert_xml(sionna_example_xml("simple_street_canyon"), scene)
    pts = ", ".join(f"[{x:.3f}, {y:.3f}, {z:.1f}]" for x, y, z in street_points(n_rx))
    (work / "sim.toml").write_text(
        f"""
frequency_hz = 3.5e9
[tx_array]
num_cols = 4
[[transmitters]]
name = "bs"
position_m = [0.0, 0.0, 20.0]
orientation_rad = [0.0, 0.0, 0.0]
[[receivers]]
kind = "points"
positions_m = [{pts}]
[solver]
max_depth = 3
samples_per_src = {samples}
seed = 1
[beams]
codebook = "none"
[output]
images = false
store_vertices = false
""",
        encoding="utf-8",
    )
    xs = np.linspace(-70, 70, n_tx)
    placements = ", ".join(f"[{x:.3f}, {TX_Y_M}, {12 + 4 * (i % 3):.1f}]" for i, x in enumerate(xs))
    spec = work / "sweep.toml"
    spec.write_text(
        f"""
[[scenes]]
name = "canyon"
path = "canyon"
[[placements]]
name = "bs"
kind = "points"
positions_m = [{placements}]
[[configs]]
name = "base"
path = "sim.toml"
""",
        encoding="utf-8",
    )
    return spec


def shard_hashes(out: Path) -> dict[str, str]:
    """sha256 of every shard and run manifest of a sweep dir."""
    files = sorted((out / "runs").rglob("shards/*.h5")) + sorted(
        (out / "runs").rglob("manifest.csv")
    )
    return {
        p.relative_to(out).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest() for p in files
    }


def _worker_pids() -> list[int]:
    """The sweep's workers: this process's children (local) and Ray's task workers."""
    pids: set[int] = set()
    for children in Path("/proc/self/task").glob("*/children"):
        pids |= {int(x) for x in children.read_text().split()}
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if cmdline.read_bytes().startswith(b"ray::"):
                pids.add(int(cmdline.parent.name))
        except OSError:
            continue
    return sorted(pids)


def _cpu_s(pids: list[int]) -> dict[int, float]:
    """user + system CPU seconds of each live process in ``pids``."""
    tick = os.sysconf("SC_CLK_TCK")
    out = {}
    for pid in pids:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        out[pid] = (int(fields[11]) + int(fields[12])) / tick
    return out


def one(spec: Path, out: Path, executor: Any, jobs: int) -> dict[str, Any]:
    """One sweep, with the load average [runnable processes] and the CPU seconds its workers
    got between the first and the last cell event (the cores this shared machine gave us)."""
    load0 = os.getloadavg()[0]
    marks: dict[str, tuple[float, dict[int, float]]] = {}

    def progress(p: Any) -> None:
        if p.event in ("start", "done"):
            marks[p.event] = (time.perf_counter(), _cpu_s(_worker_pids()))

    res = scenekit.sweep(spec, out, executor=executor, overwrite=True, progress=progress)
    s = json.loads(res.summary.read_text(encoding="utf-8"))
    assert not res.failures, res.failures
    compute = float(s["timings_s"]["compute"])
    (t0, c0), (t1, c1) = marks["start"], marks["done"]
    used = sum(v - c0.get(k, 0.0) for k, v in c1.items())
    return {
        "executor": executor.kind,
        "jobs": jobs,
        "startup_s": res.startup_s,
        "compute_s": compute,
        "rx_per_s": res.receivers_computed / compute,
        "rx_per_cpu_s": res.receivers_computed / used,
        "cores": used / (t1 - t0),
        "cells": res.cells_complete,
        "bytes": int(s["bytes"]["total"]),
        "load": (load0 + os.getloadavg()[0]) / 2,
        "hashes": shard_hashes(out),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--receivers", type=int, default=100, help="receivers per cell")
    ap.add_argument("--placements", type=int, default=8)
    ap.add_argument("--samples", type=int, default=200_000)
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args()
    kinds = (("local", 1), ("local", 2), ("ray", 2))
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        spec = write_sweep(work, args.receivers, args.placements, args.samples)
        warm = write_sweep(work / "warm", args.receivers, 1, args.samples)
        ex0 = make_executor("local", jobs=1)
        one(warm, work / "warm" / "out", ex0, 1)  # fills the Dr.Jit kernel cache on disk
        ex0.close()
        cold: list[list[dict[str, Any]]] = []
        rounds: list[list[dict[str, Any]]] = []
        for r in range(args.rounds):
            cold.append([])
            rounds.append([])
            for e, j in kinds:
                ex = make_executor(e, jobs=j)
                ex.start()
                try:  # the first sweep on fresh workers, then the same sweep on warm ones
                    cold[-1].append(one(spec, work / f"cold-{e}-{j}-{r}", ex, j))
                    rounds[-1].append(one(spec, work / f"out-{e}-{j}-{r}", ex, j))
                finally:
                    ex.close()
                rounds[-1][-1]["startup_s"] = ex.startup_s
    best = [max((rnd[i] for rnd in rounds), key=lambda x: x["rx_per_s"]) for i in range(len(kinds))]
    first = [max((rnd[i] for rnd in cold), key=lambda x: x["rx_per_s"]) for i in range(len(kinds))]
    runs = best
    l1, l2, ray = runs
    same = all(r["hashes"] == l1["hashes"] for rnd in rounds + cold for r in rnd)
    print(
        f"sweep: {args.placements} placements x {args.receivers} receivers, "
        f"{args.samples} samples, depth 3, 1 shard a cell (simple_street_canyon); "
        f"best of {args.rounds} rounds"
    )
    print(
        "after start-up (warm workers: the executor's second sweep)\n"
        "executor  jobs  start-up s  compute s  receivers/s  vs local-1  load avg  cores got"
        "  rx/CPU-s"
    )
    for r in runs:
        print(
            f"{r['executor']:8s}  {r['jobs']:4d}  {r['startup_s']:10.2f}  {r['compute_s']:9.2f}  "
            f"{r['rx_per_s']:11.2f}  {r['rx_per_s'] / l1['rx_per_s']:9.2f}x  {r['load']:8.2f}  "
            f"{r['cores']:9.2f}  {r['rx_per_cpu_s']:8.2f}"
        )
    print("first sweep on fresh workers (first solver call and memory of each process)")
    for r in first:
        print(
            f"{r['executor']:8s}  {r['jobs']:4d}  {'':10s}  {r['compute_s']:9.2f}  "
            f"{r['rx_per_s']:11.2f}  {r['rx_per_s'] / first[0]['rx_per_s']:9.2f}x  "
            f"{r['load']:8.2f}  {r['cores']:9.2f}  {r['rx_per_cpu_s']:8.2f}"
        )
    print(f"local jobs 2 / jobs 1: {l2['rx_per_s'] / l1['rx_per_s']:.2f}x (target >= 1.7)")
    eff = l2["rx_per_cpu_s"] / l1["rx_per_cpu_s"]
    print(
        f"  work per CPU-second, jobs 2 / jobs 1: {eff:.2f}; with a free core per job that "
        f"is {2 * eff:.2f}x (a projection: 'cores got' is what this machine gave)"
    )
    print(
        f"ray / local jobs 2 after start-up: {ray['rx_per_s'] / l2['rx_per_s']:.2f} "
        f"(target >= 0.85); ray start-up {ray['startup_s']:.1f} s"
    )
    print(
        f"byte-identical shards and manifests across every run: {same} "
        f"({len(l1['hashes'])} files a run)"
    )
    t_cell = l1["compute_s"] / args.placements  # one job, one cell [s]
    b_cell = l2["bytes"] / args.placements
    n = 1000
    est = l2["startup_s"] + n * t_cell / 2
    print(
        f"1,000 placements on this machine (jobs 2): T = startup + N * t_cell / jobs = "
        f"{l2['startup_s']:.1f} + 1000 * {t_cell:.2f} / 2 = {est:.0f} s ({est / 3600:.2f} h), "
        f"disk 1000 * {b_cell / 1e6:.2f} MB = {n * b_cell / 1e9:.2f} GB"
    )
    if not same:
        sys.exit(1)


if __name__ == "__main__":
    main()
