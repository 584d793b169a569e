"""The sweep file and the executor options: bad input is one clear line (no Sionna here)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from scenekit.cli.main import app
from scenekit.errors import ConfigError, OutputExistsError
from scenekit.sweep.executors import make_executor
from scenekit.sweep.spec import load_sweep

from .support import block_world, sim_toml, sweep_toml

SAMPLED = """
[[placements]]
name = "ceil"
kind = "sampled"
surface = "ceiling"
count = 3
{key} = 0.3
"""


def _spec(tmp_path: Path, text: str) -> Path:
    (tmp_path / "sim.toml").write_text(sim_toml(), encoding="utf-8")
    path = tmp_path / "sweep.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_a_good_file_resolves_paths_against_itself(tmp_path: Path) -> None:
    spec = load_sweep(block_world(tmp_path))
    assert spec.scenes[0].path == (tmp_path / "scene").resolve()
    assert spec.configs[0].path == (tmp_path / "sim.toml").resolve()
    assert len(spec.load_configs()["base"].transmitters) == 1


def test_unknown_key_in_a_placement_says_did_you_mean(tmp_path: Path) -> None:
    path = _spec(tmp_path, sweep_toml(SAMPLED.format(key="ofset_m")))
    with pytest.raises(ConfigError) as exc:
        load_sweep(path)
    line = exc.value.one_line()
    assert 'unknown key "placements.0.ofset_m"' in line
    assert 'did you mean "offset_m"?' in line and str(path) in line


def test_unknown_top_level_key_and_kind(tmp_path: Path) -> None:
    path = _spec(tmp_path, "placement = 1\n" + sweep_toml(SAMPLED.format(key="offset_m")))
    with pytest.raises(ConfigError, match='did you mean "placements"'):
        load_sweep(path)
    bad_kind = sweep_toml(SAMPLED.format(key="offset_m").replace('"sampled"', '"sampld"'))
    with pytest.raises(ConfigError, match="sampld"):
        load_sweep(_spec(tmp_path, bad_kind))


def test_list_mode_names_must_exist(tmp_path: Path) -> None:
    text = 'mode = "list"\n' + sweep_toml(SAMPLED.format(key="offset_m"))
    text += '[[cells]]\nscene = "block"\nplacement = "cel"\nconfig = "base"\n'
    with pytest.raises(ConfigError, match="no placement named 'cel' \\(did you mean 'ceil'\\?\\)"):
        load_sweep(_spec(tmp_path, text))


def test_a_config_needs_exactly_one_transmitter(tmp_path: Path) -> None:
    spec = load_sweep(block_world(tmp_path))
    text = (tmp_path / "sim.toml").read_text(encoding="utf-8")
    text += '[[transmitters]]\nname = "ap2"\nposition_m = [1.0, 1.0, 3.0]\n'
    (tmp_path / "sim.toml").write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError, match="has 2 transmitters"):
        spec.load_configs()


def test_unknown_executor_and_bad_numbers() -> None:
    with pytest.raises(ConfigError, match="unknown executor 'rey'; did you mean ray"):
        make_executor("rey")
    with pytest.raises(ConfigError, match="--jobs must be >= 1"):
        make_executor("local", jobs=0)
    with pytest.raises(ConfigError, match="--address is for the ray executor"):
        make_executor("local", address="auto")


def test_ray_missing_names_the_extra() -> None:
    code = (
        "import sys; sys.modules['ray'] = None\n"  # as in an install without the extra
        "from scenekit.errors import ScenekitError\n"
        "from scenekit.sweep.executors import make_executor\n"
        "try:\n    make_executor('ray')\n"
        "except ScenekitError as e:\n    print(e.one_line())\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "pip install 'scenekit[ray]'" in out.stdout


def test_cli_errors_are_one_line_and_outputs_are_guarded(tmp_path: Path) -> None:
    runner = CliRunner()
    bad = _spec(tmp_path, sweep_toml(SAMPLED.format(key="ofset_m")))
    res = runner.invoke(app, ["sweep", str(bad), "-o", str(tmp_path / "o")])
    assert res.exit_code == 2
    assert res.stderr.count("\n") == 1 and res.stderr.startswith("error: ")
    good = block_world(tmp_path / "w")
    res = runner.invoke(app, ["sweep", str(good), "-o", str(tmp_path / "o"), "-e", "lokal"])
    assert res.exit_code == 2 and "did you mean local?" in res.stderr
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "x.txt").write_text("mine", encoding="utf-8")
    from scenekit.sweep.driver import run_sweep

    with pytest.raises(OutputExistsError, match="is not a scenekit sweep"):
        run_sweep(good, tmp_path / "busy")
    assert not (tmp_path / "o").exists()


def test_the_facade_is_callable_and_light() -> None:
    code = (
        "import sys, scenekit, scenekit.sweep.driver, scenekit.cli.sweep\n"
        "assert callable(scenekit.sweep) and scenekit.sweep.spec.SweepSpec\n"
        "print([m for m in ('sionna', 'mitsuba', 'drjit', 'open3d', 'ray') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
