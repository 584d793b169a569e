"""The local executor with real worker processes: the same bytes for any number of jobs and
as ``scenekit simulate``; a worker SIGKILLed mid-shard is retried; a failing cell is
recorded and the rest go on; an interrupted sweep resumes without redoing finished work."""

from __future__ import annotations

import csv
import hashlib
import json
import os
import signal
from pathlib import Path

import pytest
from typer.testing import CliRunner

import scenekit
from scenekit.cli.main import app
from scenekit.rt.config import load_config
from scenekit.rt.simulate import simulate
from scenekit.sweep.driver import SweepProgress

from .conftest import Reference
from .support import block_world, run_hashes


def test_jobs_1_gives_the_bytes_of_jobs_2_and_of_simulate(
    reference: Reference, tmp_path: Path
) -> None:
    out = tmp_path / "one"
    res = scenekit.sweep(reference.spec, out, jobs=1)
    assert res.cells_complete == 3 and res.shards_computed == 6 and res.retries == 0
    assert run_hashes(out) == reference.hashes
    # one cell by hand: the template config with the transmitter moved, simulated directly
    cfg = load_config(reference.spec.parent / "sim.toml")
    tx = cfg.transmitters[0].model_copy(update={"position_m": (4.0, -3.0, 2.5)})
    direct = simulate(
        reference.spec.parent / "scene",
        cfg.model_copy(update={"transmitters": [tx]}),
        tmp_path / "direct",
    )
    assert direct.n_shards == 2
    for k in range(2):
        rel = f"shards/samples-{k:05d}.h5"
        mine = hashlib.sha256((direct.run_dir / rel).read_bytes()).hexdigest()
        assert mine == reference.hashes[f"runs/block/base/ap-001/{rel}"]
    assert (direct.run_dir / "manifest.csv").read_bytes() == (
        reference.out / "runs/block/base/ap-001/manifest.csv"
    ).read_bytes()


def test_manifest_and_summary(reference: Reference) -> None:
    with open(reference.out / "sweep_manifest.csv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["cell"] for r in rows] == [f"block/base/ap-00{i}" for i in range(3)]
    for r in rows:
        run = reference.out / r["run_dir"]
        assert (
            r["manifest_sha256"] == hashlib.sha256((run / "manifest.csv").read_bytes()).hexdigest()
        )
        assert (run / "channels.h5").is_file() and r["shards"] == "2" and r["samples"] == "8"
    assert (rows[1]["tx_x_m"], rows[1]["tx_y_m"], rows[1]["tx_z_m"]) == ("4.0", "-3.0", "2.5")
    summary = json.loads((reference.out / "sweep_summary.json").read_text(encoding="utf-8"))
    assert summary["cells"] == {"total": 3, "complete": 3, "computed": 3, "reused": 0, "failed": 0}
    assert summary["shards"]["computed"] == 6 and summary["receivers"]["computed"] == 24
    assert summary["executor"]["kind"] == "local" and summary["executor"]["jobs"] == 2
    assert summary["bytes"]["total"] == sum(int(r["run_bytes"]) for r in rows)
    assert summary["progress"]["cells_done"] == 3 and summary["progress"]["eta_s"] is not None
    assert summary["timings_s"]["compute"] > 0 and summary["throughput"]["receivers_per_s"] > 0
    assert len(summary["timeline"]) == 3 and summary["failures"] == []


def test_a_worker_killed_mid_shard_is_retried(reference: Reference, tmp_path: Path) -> None:
    killed: list[int] = []

    def kill_first_shard(p: SweepProgress) -> None:
        if p.event == "started" and p.task.startswith("shard") and not killed and p.pid:
            os.kill(p.pid, signal.SIGKILL)  # the worker has just begun this shard
            killed.append(p.pid)

    out = tmp_path / "killed"
    res = scenekit.sweep(reference.spec, out, jobs=2, progress=kill_first_shard)
    assert killed and res.retries == 1 and res.cells_complete == 3 and not res.failures
    assert run_hashes(out) == reference.hashes
    assert not list(out.rglob(".*.tmp*"))  # the killed attempt's temp file is gone


def test_interrupted_sweep_resumes_and_skips_finished_work(
    reference: Reference, tmp_path: Path
) -> None:
    def stop_after_first_cell(p: SweepProgress) -> None:
        if p.event == "cell":
            raise KeyboardInterrupt

    out = tmp_path / "stopped"
    with pytest.raises(KeyboardInterrupt):
        scenekit.sweep(reference.spec, out, jobs=2, progress=stop_after_first_cell)
    assert not (out / "sweep_manifest.csv").exists()
    manifests = sorted(out.rglob("manifest.csv"))
    assert len(manifests) == 1  # only the finished cell committed its manifest
    res = scenekit.sweep(reference.spec, out, jobs=2, resume=True)
    assert res.cells_reused == 1 and res.cells_complete == 3
    assert res.shards_computed + res.shards_reused == 6 and res.shards_reused >= 2
    assert run_hashes(out) == reference.hashes
    again = scenekit.sweep(reference.spec, out, jobs=2, resume=True)
    assert again.cells_reused == 3 and again.shards_computed == 0
    assert run_hashes(out) == reference.hashes


def test_a_failed_cell_is_recorded_and_the_others_complete(tmp_path: Path) -> None:
    inside = """
[[placements]]
name = "ap"
kind = "points"
positions_m = [[0.0, 0.0, 3.0], [0.0, 32.0, 2.0]]
"""
    spec = block_world(tmp_path, inside, samples=10_000)
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["sweep", str(spec), "-o", str(out), "--jobs", "2", "--json"])
    assert res.exit_code == 1, res.output
    assert "failed block/base/ap-001 at prepare block/base/ap-001" in res.stderr
    summary = json.loads(res.stdout)
    assert summary["cells"]["complete"] == 1 and summary["cells"]["failed"] == 1
    (failure,) = summary["failures"]
    assert failure["cell"] == "block/base/ap-001"
    assert 'transmitter "ap" at (0.0, 32.0, 2.0) m is inside object "block"' in failure["error"]
    with open(out / "sweep_manifest.csv", encoding="utf-8") as fh:
        assert [r["cell"] for r in csv.DictReader(fh)] == ["block/base/ap-000"]
    assert not (out / "runs/block/base/ap-001").exists()  # nothing written for a bad cell


def test_a_list_sweep_runs_only_its_cells(tmp_path: Path) -> None:
    two = """
[[placements]]
name = "ap"
kind = "points"
positions_m = [[0.0, 0.0, 3.0], [4.0, -3.0, 2.5]]
[[placements]]
name = "ceil"
kind = "sampled"
surface = "ceiling"
count = 1
"""
    spec = block_world(tmp_path, two, samples=10_000)
    text = spec.read_text(encoding="utf-8")  # the block has no ceiling: "ceil" is never placed
    text = (
        'mode = "list"\n' + text + '[[cells]]\nscene = "block"\nplacement = "ap"\nconfig = "base"\n'
    )
    spec.write_text(text, encoding="utf-8")
    res = scenekit.sweep(spec, tmp_path / "out", jobs=1)
    assert res.cells_complete == 2 and not res.failures
    with open(tmp_path / "out" / "placements.csv", encoding="utf-8") as fh:
        assert [r["name"] for r in csv.DictReader(fh)] == ["ap-000", "ap-001"]


def test_an_executor_the_caller_keeps_serves_several_sweeps(
    reference: Reference, tmp_path: Path
) -> None:
    from scenekit.sweep.executors import make_executor

    ex = make_executor("local", jobs=2)
    try:
        first = scenekit.sweep(reference.spec, tmp_path / "a", executor=ex)
        assert ex.started and first.startup_s > 0
        second = scenekit.sweep(reference.spec, tmp_path / "b", executor=ex)
        assert ex.started and second.cells_complete == 3
    finally:
        ex.close()
    assert not ex.started
    assert run_hashes(tmp_path / "a") == run_hashes(tmp_path / "b") == reference.hashes
