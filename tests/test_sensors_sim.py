"""Obstacles, cameras, LiDAR and voxels through ``simulate`` with real Sionna RT + Open3D."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest

import scenekit.dataset
from scenekit.errors import ConfigError
from scenekit.rt.config import SimulationConfig, parse_config
from scenekit.rt.obstacles import doppler_reflection_hz
from scenekit.rt.simulate import simulate
from scenekit.sensors.config import CameraConfig
from scenekit.sensors.lidar import LidarTargets

from .sensors_scenes import ground_scene_dir, quad

TX = (-10.0, 0.0, 1.5)
RX = (10.0, 0.0, 1.5)
PED = {"name": "ped", "center_m": [0.0, 0.0, 0.9], "size_m": [0.5, 0.5, 1.8], "material": "wood"}
CAM = {"name": "front", "resolution": [64, 48], "samples_per_pixel": 8, "offset_m": [0, 0, 0.2]}


def base(**extra: Any) -> dict[str, Any]:
    return {
        "frequency_hz": 3.5e9,
        "transmitters": [{"name": "bs", "position_m": list(TX)}],
        "receivers": [{"kind": "points", "name": "ue", "positions_m": [list(RX)]}],
        "solver": {"max_depth": 2, "samples_per_src": 20000},
        "beams": {"codebook": "none"},
        "output": {"images": False},
        **extra,
    }


SENSORS = {
    "heading_deg": 180.0,  # the receiver faces the transmitter (-x)
    "cameras": [CAM],
    "lidar": {"beams": 8, "horizontal_resolution_deg": 1.0, "range_noise_m": 0.01, "seed": 5},
    "voxels": {"z_min_m": 0.0},
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("sensors")
    scene = ground_scene_dir(root / "scene")
    out = {"scene": scene}
    for name, obstacles in (("free", None), ("ped", {"static": [PED], "scenario": "nlos_ped"})):
        data = base(sensors=SENSORS)
        if obstacles is not None:
            data["obstacles"] = obstacles
        simulate(scene, parse_config(data), root / name)
        out[name] = root / name
    return out


def test_config_hash_and_errors() -> None:
    plain = parse_config(base())
    bridged = parse_config(base())
    assert isinstance(plain, SimulationConfig)
    assert bridged.to_json() == plain.to_json() and bridged.sha256() == plain.sha256()
    assert parse_config(base(sensors=SENSORS)).sha256() != plain.sha256()
    with pytest.raises(ConfigError) as e:
        parse_config(base(sensors={"lidar": {"beam": 4}}))
    assert e.value.one_line().count("\n") == 0
    assert 'unknown key "sensors.lidar.beam"' in e.value.message and "beams" in str(e.value.hint)
    with pytest.raises(ConfigError, match="duplicate obstacle names"):
        parse_config(base(obstacles={"static": [PED, PED]}))
    with pytest.raises(ConfigError, match="no receiver set 'cars'"):
        parse_config(base(sensors={"receiver_sets": ["cars"], "cameras": [CAM]}))
    with pytest.raises(ConfigError, match="voxels need"):
        parse_config(base(sensors={"voxels": {}}))
    with pytest.raises(ConfigError, match="no time span"):
        bad = base(obstacles={"dynamic": [{"name": "car", "start_m": [0, 5, 1], "end_m": [0, -5, 1], "size_m": [4, 2, 1.5]}]})  # fmt: skip
        parse_config(bad)


def test_box_blocks_los_and_lowers_gain(runs: dict[str, Path]) -> None:
    with scenekit.dataset.open(runs["free"]) as free, scenekit.dataset.open(runs["ped"]) as ped:
        f, p = free.rows[0], ped.rows[0]
        assert f["los"] and not p["los"]
        assert p["path_gain_db"] < f["path_gain_db"] - 3.0
        assert "ped" in ped.object_names
    meta = json.loads((runs["ped"] / "scenario.json").read_text())
    assert meta["scenario"] == "nlos_ped" and meta["num_samples"] == 1
    assert meta["static_obstacles"][0]["name"] == "ped"
    assert meta["rx_first_m"] == list(RX) and meta["transmitters"][0]["position_m"] == list(TX)


def test_pedestrian_appears_in_camera(runs: dict[str, Path]) -> None:
    with scenekit.dataset.open(runs["free"]) as free, scenekit.dataset.open(runs["ped"]) as ped:
        a = free[0].image("front").astype(float)
        b = ped[0].image("front").astype(float)
        k = ped[0]["camera_front_K"]
        e = ped[0]["camera_front_E"]
    assert a.shape == (48, 64, 3)
    assert np.allclose(k, CameraConfig.model_validate(CAM).intrinsics())
    # project the box corners with the stored intrinsics/extrinsics
    c, s = np.array(PED["center_m"]), np.array(PED["size_m"]) / 2
    corners = np.array(
        [c + s * np.array([i, j, m]) for i in (-1, 1) for j in (-1, 1) for m in (-1, 1)]
    )
    q = (e @ np.c_[corners, np.ones(8)].T)[:3]
    assert np.all(q[2] > 0)  # in front of the camera
    uv = (k @ q)[:2] / q[2]
    u0, v0 = np.floor(uv.min(axis=1)).astype(int)
    u1, v1 = np.ceil(uv.max(axis=1)).astype(int)
    assert 25 < u0 < u1 < 40 and 15 < v0 < v1 < 48
    diff = np.abs(a - b).sum(axis=-1)
    inside = np.zeros(diff.shape, dtype=bool)
    inside[v0:v1, u0:u1] = True
    assert diff[inside].mean() > 20.0
    assert diff[inside].mean() > 5 * diff[~inside].mean()


def test_lidar_and_voxels_in_run(runs: dict[str, Path]) -> None:
    with scenekit.dataset.open(runs["ped"]) as ds:
        s = ds[0]
        pts, grid, names = s["lidar_points"], s["voxels"], s["lidar_target_names"]
        assert s.row["lidar_points"] == len(pts) > 100
        tgt = s["lidar_target"]
    # every point on the ground or on the pedestrian box, within the noise (1 cm)
    ground = LidarTargets(
        {"ground": quad([(-50, -50, 0), (50, -50, 0), (50, 50, 0), (-50, 50, 0)])}
    )
    on_ped = tgt == list(names).index("ped")
    assert on_ped.sum() >= 4
    assert float(ground.distance(pts[~on_ped]).max()) < 0.06
    c, h = np.array(PED["center_m"]), np.array(PED["size_m"]) / 2
    outside = np.clip(np.abs(pts[on_ped] - c) - h, 0, None)
    assert float(np.linalg.norm(outside, axis=1).max()) < 0.06
    # voxels: rx at the grid centre; the tx 20 m behind it (-x) is on the grid's edge [-20, 20)
    assert grid.shape == (20, 20, 4)
    assert grid[10, 10, 1] == -2
    assert grid[0, 10, 1] == -1 and (grid == -1).sum() == 1
    assert grid[:, :, 0].max() == 1  # the ground
    with h5py.File(runs["ped"] / "sensors.h5") as h5:
        assert h5["cameras/front"].attrs["samples_per_pixel"] == 8


def test_moving_box_doppler(runs: dict[str, Path], tmp_path: Path) -> None:
    tx, rx = (-5.0, -1.0, 1.5), (-5.0, 1.0, 1.5)
    wall = {
        "name": "wall",
        "start_m": [10.0, 0.0, 2.0],
        "end_m": [0.0, 0.0, 2.0],
        "size_m": [0.5, 8.0, 4.0],
        "material": "metal",
        "end_time_s": 1.0,  # -10 m/s along x
    }
    data = base(obstacles={"dynamic": [wall]})
    data["transmitters"][0]["position_m"] = list(tx)
    data["receivers"][0]["positions_m"] = [list(rx)]
    data["solver"]["max_depth"] = 1
    simulate(runs["scene"], parse_config(data), tmp_path / "dop")
    with scenekit.dataset.open(tmp_path / "dop") as ds:
        s = ds[0]
        w = ds.object_names.index("wall")
        hit = s["valid"] & (s["objects"][0] == w)
        assert hit.sum() == 1
        los = s["valid"] & (s["interactions"][0] == 0)
        doppler = float(s["doppler"][hit][0])
    expect = doppler_reflection_hz(tx, rx, 10.0 - 0.25, -10.0, 299_792_458.0 / 3.5e9)
    assert expect > 200  # approaching: about 2 v / lambda = 233 Hz
    assert doppler == pytest.approx(expect, rel=1e-3)
    assert np.allclose(s["doppler"][los], 0.0)


def test_off_by_default_is_byte_identical(runs: dict[str, Path], tmp_path: Path) -> None:
    plain, bridged = tmp_path / "plain", tmp_path / "bridged"
    simulate(runs["scene"], parse_config(base()), plain)
    simulate(runs["scene"], parse_config(base()), bridged)
    for rel in ("manifest.csv", "run.json", "shards/samples-00000.h5"):
        assert (plain / rel).read_bytes() == (bridged / rel).read_bytes(), rel
    assert not (bridged / "sensors.h5").exists() and not (bridged / "scenario.json").exists()
    header = (bridged / "manifest.csv").read_text().splitlines()[0]
    assert header.endswith("shard_sha256,shard_bytes")


def test_dynamic_box_moves_per_sample(runs: dict[str, Path], tmp_path: Path) -> None:
    walker = {
        "name": "walker",
        "start_m": [0.0, -2.0, 0.9],
        "end_m": [0.0, 4.0, 0.9],
        "size_m": [0.5, 0.5, 1.8],
        "material": "wood",
    }
    data = base(
        obstacles={"dynamic": [walker]},
        sensors={"lidar": {"beams": 8, "horizontal_resolution_deg": 1.0}, "heading_deg": 180.0},
    )
    # rx walks 3 samples towards the tx at 1 m/s: times 0, 1, 2 s; the run ends at 3 s
    data["receivers"] = [
        {
            "kind": "trajectory",
            "name": "walk",
            "start_m": [10.0, 0.0, 1.5],
            "end_m": [7.0, 0.0, 1.5],
            "num_samples": 3,
            "speed_m_per_s": 1.0,
        }
    ]
    simulate(runs["scene"], parse_config(data), tmp_path / "walk")
    assert len(list((tmp_path / "walk" / "shards").glob("*.h5"))) == 3  # one solver call per time
    with scenekit.dataset.open(tmp_path / "walk") as ds:
        ys = []
        for i in range(3):
            s = ds[i]
            assert np.allclose(s["obstacle_center"][0], [0.0, -2.0 + 2.0 * i, 0.9])
            assert np.allclose(s["obstacle_velocity"][0], [0.0, 2.0, 0.0])
            hits = s["lidar_points"][
                s["lidar_target"] == list(s["lidar_target_names"]).index("walker")
            ]
            ys.append(float(hits[:, 1].mean()) if len(hits) else np.nan)
        los = [ds.rows[i]["los"] for i in range(3)]
    assert los == [True, False, True]  # the walker crosses the line of sight at t = 1 s
    assert abs(ys[1]) < 0.3  # the LiDAR sees it in the middle at t = 1 s
    meta = json.loads((tmp_path / "walk" / "scenario.json").read_text())
    d = meta["dynamic_obstacles"][0]
    assert d["speed_m_per_s"] == pytest.approx(2.0) and d["end_time_s"] == pytest.approx(3.0)
    assert d["at_last_sample"]["center_m"] == pytest.approx([0.0, 2.0, 0.9])


def test_glass_objects_found_by_material(tmp_path: Path) -> None:
    from scenekit.rt.sensors import _transparent_objects
    from scenekit.scene.scenedir import read_scene_dir

    from .sensors_scenes import street_scene_dir

    model = read_scene_dir(street_scene_dir(tmp_path / "street"))
    assert _transparent_objects(model, ["glass"]) == ["window"]
    assert _transparent_objects(model, []) == []


def test_receiver_inside_static_box(runs: dict[str, Path], tmp_path: Path) -> None:
    box = {**PED, "center_m": [RX[0], RX[1], 0.9]}
    with pytest.raises(ConfigError, match='inside object "ped"'):
        simulate(
            runs["scene"],
            parse_config(base(obstacles={"static": [box]})),
            tmp_path / "x",
        )


def test_sensor_tables_in_the_core_config() -> None:
    plain = json.loads(parse_config(base()).to_json())
    assert "sensors" not in plain and "obstacles" not in plain  # old configs hash as before
    full = parse_config(base(sensors=SENSORS, obstacles={"static": [PED]}))
    assert full.sensors is not None and full.obstacles is not None
    again = parse_config(json.loads(full.to_json()))
    assert again.to_json() == full.to_json()
    with pytest.raises(ConfigError, match='did you mean "beams"'):
        parse_config(base(sensors={"lidar": {"beam": 4}}))
