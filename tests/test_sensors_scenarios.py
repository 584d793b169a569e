"""The SMART scenario templates under samples/scenarios/ parse and are geometrically sane."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from scenekit.rt.config import load_config
from scenekit.rt.obstacles import obstacle_states, run_end_time_s, scenario_metadata
from scenekit.rt.sim_compute import Receivers
from scenekit.sensors.config import ObstaclesConfig, obstacles_of, sensors_of

SCENARIOS = Path(__file__).resolve().parent.parent / "samples" / "scenarios"
TEMPLATES = sorted(SCENARIOS.glob("*.toml"))


def test_the_four_smart_categories() -> None:
    names = {p.stem for p in TEMPLATES}
    assert "los_passing" in names
    assert {"nlos_pedestrian_standing", "nlos_pedestrian_left_to_right"} <= names
    assert "nlos_pedestrian_right_to_left" in names
    assert "nlos_static_car" in names
    assert {"nlos_moving_car_same_lane", "nlos_moving_car_opposite_lane"} <= names


@pytest.mark.parametrize("path", TEMPLATES, ids=lambda p: p.stem)
def test_template(path: Path) -> None:
    cfg = load_config(path)
    sensors = sensors_of(cfg)
    assert sensors is not None and sensors.lidar is not None and len(sensors.cameras) == 2
    obs = cfg.obstacles or ObstaclesConfig()
    assert obs.scenario == path.stem.replace("left_to_right", "walking_left_to_right").replace(
        "right_to_left", "walking_right_to_left"
    )
    rx = Receivers.from_config(cfg)
    end = run_end_time_s(cfg)
    assert end == pytest.approx(6.0)
    tx = np.array(cfg.transmitters[0].position_m)
    blocked = 0
    for p, t in zip(rx.positions, rx.times, strict=True):
        for s in obstacle_states(obs, float(t), end):
            lo, hi = s.center - s.size / 2, s.center + s.size / 2
            assert not np.all((p > lo) & (p < hi)), f"rx inside {s.name} at t = {t} s"
            seg = tx + np.linspace(0, 1, 400)[:, None] * (p - tx)[None, :]
            blocked += bool(np.any(np.all((seg > lo) & (seg < hi), axis=1)))
    # every NLoS template blocks the line of sight for some samples, the LoS one never
    assert (blocked == 0) == (obstacles_of(cfg) is None)
    meta = scenario_metadata(cfg, obs, rx.positions, rx.times)
    assert meta["num_samples"] == 60 and meta["rx_first_m"] == [-30.0, -3.0, 1.5]


def test_obstacle_material_errors() -> None:
    from scenekit.errors import ConfigError
    from scenekit.rt.obstacles import check_obstacles

    cfg = load_config(TEMPLATES[0])
    bad = ObstaclesConfig.model_validate(
        {
            "static": [
                {"name": "b", "center_m": [0, 0, 1], "size_m": [1, 1, 2], "material": "concret"}
            ]
        }
    )
    with pytest.raises(ConfigError, match='obstacle "b"') as e:
        check_obstacles(cfg, bad, [])
    assert "\n" not in e.value.one_line()
    clash = bad.model_copy(
        update={"static": [bad.static[0].model_copy(update={"material": "brick", "name": "floor"})]}
    )
    with pytest.raises(ConfigError, match="already has an object"):
        check_obstacles(cfg, clash, ["floor"])
    # brick is undefined between 40 and 110 GHz
    hot = cfg.model_copy(update={"frequency_hz": 60e9})
    with pytest.raises(ConfigError, match="undefined at 60 GHz"):
        check_obstacles(hot, clash, [])


def test_obstacle_motion() -> None:
    obs = ObstaclesConfig.model_validate(
        {
            "dynamic": [
                {
                    "name": "car",
                    "start_m": [0, 0, 1],
                    "end_m": [10, 0, 1],
                    "size_m": [4, 2, 1.5],
                    "start_time_s": 1.0,
                    "end_time_s": 3.0,
                }
            ]
        }
    )
    before, mid, after = (obstacle_states(obs, t, 99.0)[0] for t in (0.0, 2.0, 5.0))
    assert np.allclose(before.center, [0, 0, 1]) and np.allclose(before.velocity, 0)
    assert np.allclose(mid.center, [5, 0, 1]) and np.allclose(mid.velocity, [5, 0, 0])
    assert np.allclose(after.center, [10, 0, 1]) and np.allclose(after.velocity, 0)
