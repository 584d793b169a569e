"""Simulation config, checks before Sionna, numeric helpers (no Sionna needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from scenekit.dataset.stats import dft_codebook, path_stats
from scenekit.errors import ConfigError, FrequencyError
from scenekit.materials.itu import load_itu_table
from scenekit.rt.config import TrajectoryReceivers, load_config, parse_config
from scenekit.rt.sim_scene import check_scene_materials
from scenekit.scene.model import RadioMaterialSpec, Scene, SceneObject

SAMPLES = Path(__file__).resolve().parent.parent / "samples" / "sim"

BASE = {
    "frequency_hz": 3.5e9,
    "transmitters": [{"name": "bs", "position_m": [0, 0, 10]}],
    "receivers": [{"kind": "points", "positions_m": [[10, 0, 1.5]]}],
}


def test_unknown_keys_and_ranges_are_one_line_errors() -> None:
    bad = {**BASE, "solver": {"max_dept": 2}}
    with pytest.raises(ConfigError) as exc:
        parse_config(bad, "sim.toml")
    line = exc.value.one_line()
    assert "\n" not in line and 'unknown key "solver.max_dept"' in line and "max_depth" in line

    with pytest.raises(ConfigError, match="outside 1 MHz"):
        parse_config({**BASE, "frequency_hz": 3.5}, "sim.toml")
    with pytest.raises(ConfigError, match=r"receivers\.0\.positions_m"):
        parse_config({**BASE, "receivers": [{"kind": "points", "positions_m": []}]})
    with pytest.raises(ConfigError, match="nothing to simulate"):
        parse_config({**BASE, "receivers": []})
    with pytest.raises(ConfigError, match="orientation_rad or look_at_m"):
        tx = {
            "name": "a",
            "position_m": [0, 0, 1],
            "orientation_rad": [0, 0, 0],
            "look_at_m": [1, 0, 0],
        }
        parse_config({**BASE, "transmitters": [tx]})


def test_samples_load_as_toml_and_yaml(tmp_path: Path) -> None:
    for path in sorted(SAMPLES.glob("*.toml")):
        cfg = load_config(path)
        assert cfg.transmitters
    yml = tmp_path / "sim.yaml"
    yml.write_text(
        "frequency_hz: 28.0e9\ntransmitters:\n  - {name: bs, position_m: [0, 0, 10], power_dbm: 20}\n"
        "receivers:\n  - {kind: grid, center_m: [0, 0, 1.5], size_m: [4, 2], spacing_m: [2, 2]}\n"
    )
    cfg = load_config(yml)
    assert cfg.frequency_hz == 28e9 and len(cfg.receivers[0].positions()) == 3 * 2
    (tmp_path / "bad.toml").write_text("frequency_hz = \n")
    with pytest.raises(ConfigError, match=r"bad\.toml:1:\d+: malformed TOML"):
        load_config(tmp_path / "bad.toml")


def test_trajectory_is_sampled_evenly_with_velocity() -> None:
    t = TrajectoryReceivers(
        kind="trajectory", start_m=(0, 0, 1.5), end_m=(10, 0, 1.5), num_samples=5, speed_m_per_s=2.0
    )
    p = t.positions()
    assert np.allclose(p[:, 0], [0, 2, 4, 6, 8]) and np.allclose(np.diff(p[:, 0]), 10 / 5)
    assert np.allclose(t.velocities(), [2.0, 0, 0]) and np.allclose(t.times(), [0, 1, 2, 3, 4])


def test_materials_undefined_at_carrier_name_objects_and_bands() -> None:
    brick = RadioMaterialSpec(kind="itu", itu_type="brick")
    scene = Scene(
        objects=(
            SceneObject(name="wall_a", mesh="meshes/wall_a.ply", material=brick),
            SceneObject(name="wall_b", mesh="meshes/wall_b.ply", material=brick),
            SceneObject(
                name="floor",
                mesh="meshes/floor.ply",
                material=RadioMaterialSpec(kind="itu", itu_type="concrete"),
            ),
        )
    )
    table = load_itu_table()
    check_scene_materials(scene, table, 28e9)
    with pytest.raises(FrequencyError) as exc:
        check_scene_materials(scene, table, 60e9)
    msg = exc.value.one_line()
    assert '"brick"' in msg and "wall_a, wall_b" in msg and "40" in msg and "floor" not in msg


def test_link_stats_and_dft_codebook() -> None:
    a = np.zeros((1, 1, 1, 1, 2), np.complex64)
    a[..., 0], a[..., 1] = 1.0, 0.5
    tau = np.array([[[1e-7, 2e-7]]], np.float32)
    valid = np.ones((1, 1, 2), bool)
    inter = np.array([[[[0, 1]]]], np.uint32)  # path 0 LoS, path 1 one reflection
    s = path_stats(a, tau, valid, inter)
    assert s.los[0, 0] and s.n_paths[0, 0] == 2
    assert s.path_gain_db[0, 0] == pytest.approx(10 * np.log10(1.25))
    assert s.k_factor_db[0, 0] == pytest.approx(10 * np.log10(1 / 0.25))
    mean = (1 * 1e-7 + 0.25 * 2e-7) / 1.25
    var = (1 * 1e-14 + 0.25 * 4e-14) / 1.25 - mean**2
    assert s.rms_delay_spread_s[0, 0] == pytest.approx(np.sqrt(var), rel=1e-5)
    pos = np.stack([np.zeros(4), (np.arange(4) - 1.5) * 0.5, np.zeros(4)], axis=1)
    cb = dft_codebook(pos, 1, 4, 4)
    w = cb.weights
    assert w.shape == (4, 4) and np.allclose(np.abs(w @ w.conj().T), np.eye(4), atol=1e-6)


def test_cli_reports_bad_config_in_one_line(tmp_path: Path) -> None:
    import typer
    from typer.testing import CliRunner

    from scenekit.cli.simulate import register

    app = typer.Typer()
    register(app)

    @app.callback()
    def _root() -> None:
        """test app"""

    cfg = tmp_path / "sim.toml"
    cfg.write_text(
        'frequency_hz = 3.5e9\n[[transmitters]]\nname = "bs"\nposition_m = [0, 0, 1]\npower_dBm = 3\n'
    )
    res = CliRunner().invoke(
        app, ["simulate", str(tmp_path), "-c", str(cfg), "-o", str(tmp_path / "run")]
    )
    assert res.exit_code == 2
    assert res.stderr.count("\n") == 1 and 'unknown key "transmitters.0.power_dBm"' in res.stderr
    assert "power_dbm" in res.stderr and not (tmp_path / "run").exists()
