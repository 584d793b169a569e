"""Crash safety: a SIGKILLed run leaves no manifest; ``--resume`` gives byte-identical shards."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
from pathlib import Path

import h5py
import typer
from typer.testing import CliRunner

from scenekit.cli.simulate import register

from .test_sim_sionna import tiny_scene_dir

N_RX = 12
KILL_AT = 4  # the child SIGKILLs itself while writing this shard (0-based)

KILL_CHILD = """
import os, signal, sys
import scenekit.rt.simulate as sim
from scenekit.cli.main import app

kill_at, written = int(sys.argv[1]), 0
real_write = sim.write_fields


def write_then_die(h5, fields, level=4):
    global written
    real_write(h5, fields, level)
    if written == kill_at:
        h5.flush()
        os.kill(os.getpid(), signal.SIGKILL)
    written += 1


sim.write_fields = write_then_die
app(sys.argv[2:], prog_name="scenekit")
"""


def _app() -> typer.Typer:
    app = typer.Typer(add_completion=False)
    register(app)

    @app.callback()
    def _root() -> None:
        """test app"""

    return app


def _config(path: Path) -> Path:
    pts = ", ".join(
        f"[{15 * math.cos(2 * math.pi * k / N_RX):.3f}, {15 * math.sin(2 * math.pi * k / N_RX):.3f}, 1.5]"
        for k in range(N_RX)
    )
    path.write_text(
        f"""
frequency_hz = 28e9
[tx_array]
num_cols = 2
[[transmitters]]
name = "ap"
position_m = [0.0, 10.0, 3.0]
[[receivers]]
kind = "points"
positions_m = [{pts}]
[solver]
max_depth = 1
samples_per_src = 20000
[output]
receivers_per_shard = 1
images = false
""",
        encoding="utf-8",
    )
    return path


def test_sigkill_then_resume_is_byte_identical(tmp_path: Path) -> None:
    scene = tiny_scene_dir(tmp_path / "scene")
    cfg = _config(tmp_path / "sim.toml")
    runner = CliRunner()
    app = _app()

    ref = tmp_path / "ref"
    res = runner.invoke(app, ["simulate", str(scene), "-c", str(cfg), "-o", str(ref), "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert summary["shards"] == N_RX and summary["samples"] == N_RX

    again = runner.invoke(app, ["simulate", str(scene), "-c", str(cfg), "-o", str(ref)])
    assert again.exit_code == 2 and "already exists" in again.stderr and "--resume" in again.stderr

    run = tmp_path / "run"
    # SIGKILL at a deterministic point, not after a sleep: the child kills itself while shard
    # KILL_AT is written to its temporary file, so shards 0..KILL_AT-1 are published and one
    # is half done, however fast or loaded the machine is.
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            KILL_CHILD,
            str(KILL_AT),
            "simulate",
            str(scene),
            "-c",
            str(cfg),
            "-o",
            str(run),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        timeout=600,
        check=False,
    )
    assert proc.returncode == -signal.SIGKILL
    assert not (run / "manifest.csv").exists()  # nothing points at a partial shard
    done = sorted((run / "shards").glob("samples-*.h5"))
    assert [p.name for p in done] == [f"samples-{k:05d}.h5" for k in range(KILL_AT)]
    assert list((run / "shards").glob(".*"))  # the half-written shard, under a temporary name
    for path in done:  # whatever has its final name is complete
        with h5py.File(path, "r") as h5:
            assert h5["paths/a"].shape[0] == 1

    res = runner.invoke(
        app, ["simulate", str(scene), "-c", str(cfg), "-o", str(run), "--resume", "--json"]
    )
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["shards_reused"] == len(done)
    for k in range(N_RX):
        name = f"shards/samples-{k:05d}.h5"
        assert (run / name).read_bytes() == (ref / name).read_bytes(), name
    assert (run / "manifest.csv").read_text() == (ref / "manifest.csv").read_text()
    assert not list((run / "shards").glob(".*"))

    changed = cfg.read_text().replace("max_depth = 1", "max_depth = 2")
    cfg.write_text(changed)
    res = runner.invoke(app, ["simulate", str(scene), "-c", str(cfg), "-o", str(run), "--resume"])
    assert res.exit_code == 2 and "config_sha256 changed" in res.stderr
    # a run started with another ray tracer is not continued with this one
    cfg.write_text(changed.replace("max_depth = 2", "max_depth = 1"))
    ident = json.loads((run / "run.json").read_text())
    assert ident["variant"] and ident["mitsuba_version"]
    ident["mitsuba_version"] = "0.0.1"
    (run / "run.json").write_text(json.dumps(ident))
    res = runner.invoke(app, ["simulate", str(scene), "-c", str(cfg), "-o", str(run), "--resume"])
    assert res.exit_code == 2 and "mitsuba_version changed" in res.stderr
