"""The Ray executor on a real local Ray runtime (2 CPUs, one per module): the bytes of the
local executor; a Ray worker SIGKILLed mid-shard is retried; a driver killed mid-sweep is
resumed."""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import ray

import scenekit
from scenekit.rt.config import load_config
from scenekit.rt.simulate import simulate

from .conftest import Reference
from .support import block_world, run_hashes


@pytest.fixture(scope="module")
def runtime() -> Iterator[str]:
    """A local Ray runtime with two CPUs; yields its address for other drivers."""
    ray.init(
        num_cpus=2,
        include_dashboard=False,
        object_store_memory=200 * 2**20,
        log_to_driver=False,
        logging_level="warning",
    )
    try:
        yield str(ray.get_runtime_context().gcs_address)
    finally:
        ray.shutdown()


def test_ray_gives_the_bytes_of_the_local_executor(
    runtime: str, reference: Reference, tmp_path: Path
) -> None:
    out = tmp_path / "ray"
    res = scenekit.sweep(reference.spec, out, executor="ray")
    assert res.cells_complete == 3 and res.shards_computed == 6 and not res.failures
    assert run_hashes(out) == reference.hashes
    summary = (out / "sweep_summary.json").read_text(encoding="utf-8")
    assert '"kind": "ray"' in summary and '"address": "existing"' in summary


def _kill_first(prefix: str, killed: list[int], stop: threading.Event) -> None:
    """SIGKILL the first process whose title starts with ``prefix`` (Ray names a worker
    ``ray::<task name>`` in /proc/<pid>/cmdline while it runs that task)."""
    want = prefix.encode()
    while not stop.is_set() and not killed:
        for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
            try:
                title = cmdline.read_bytes()
            except OSError:
                continue
            if title.startswith(want):
                pid = int(cmdline.parent.name)
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
                return
        time.sleep(0.005)


def test_a_ray_worker_killed_mid_shard_is_retried(runtime: str, tmp_path: Path) -> None:
    one = '[[placements]]\nname = "ap"\nkind = "points"\npositions_m = [[4.0, -3.0, 2.5]]\n'
    spec = block_world(tmp_path, one, samples=400_000)  # shards of about a second
    killed: list[int] = []
    stop = threading.Event()
    thread = threading.Thread(target=_kill_first, args=("ray::shard ", killed, stop))
    thread.start()
    try:
        res = scenekit.sweep(spec, tmp_path / "out", executor="ray")
    finally:
        stop.set()
        thread.join()
    assert killed and res.retries >= 1 and res.cells_complete == 1 and not res.failures
    cfg = load_config(tmp_path / "sim.toml")
    tx = cfg.transmitters[0].model_copy(update={"position_m": (4.0, -3.0, 2.5)})
    direct = simulate(
        tmp_path / "scene", cfg.model_copy(update={"transmitters": [tx]}), tmp_path / "d"
    )
    hashes = run_hashes(tmp_path / "out")
    for k in range(direct.n_shards):
        rel = f"shards/samples-{k:05d}.h5"
        assert (
            hashes[f"runs/block/base/ap-000/{rel}"]
            == hashlib.sha256((direct.run_dir / rel).read_bytes()).hexdigest()
        )


def test_a_killed_driver_resumes(runtime: str, reference: Reference, tmp_path: Path) -> None:
    out = tmp_path / "out"
    cmd: list[Any] = [sys.executable, "-m", "scenekit", "sweep", reference.spec, "-o", out]
    driver = subprocess.Popen(
        [str(c) for c in [*cmd, "--executor", "ray", "--address", runtime]],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    deadline = time.monotonic() + 300
    try:
        while not list((out / "runs").glob("*/*/*/manifest.csv")):
            assert driver.poll() is None, driver.stderr.read() if driver.stderr else ""
            assert time.monotonic() < deadline, "no cell finished"
            time.sleep(0.02)
    finally:
        driver.kill()  # the driver dies mid-sweep: Ray drops its tasks
        driver.wait()
    assert not (out / "sweep_manifest.csv").exists()
    res = scenekit.sweep(reference.spec, out, executor="ray", resume=True)
    assert res.cells_reused >= 1 and res.cells_complete == 3 and not res.failures
    assert run_hashes(out) == reference.hashes
