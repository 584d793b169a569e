"""The synthetic scanner: bundle contents, ground truth, determinism, clearance."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from scenekit.errors import ConfigError
from scenekit.scan.building import make_building
from scenekit.scan.bundle import read_bundle
from scenekit.scan.simulate import SimConfig, _check_clearance, make_trajectory, simulate_bundle
from scenekit.scene.scenedir import read_scene_dir

from .conftest import REPO, SMALL


def test_bundle_has_everything(small_bundle: Path) -> None:
    b = read_bundle(small_bundle)
    assert 15 <= len(b.scans) <= 40
    assert b.imu is not None and b.ground_truth is not None
    assert len(b.ground_truth) == len(b.scans)
    scan = b.scan(0)
    assert len(scan.points) > 1000 and scan.intensity is not None
    gt = read_scene_dir(small_bundle / "ground_truth" / "scene")
    cats = {o.category for o in gt.objects}
    assert {"wall", "floor", "ceiling", "window", "door", "furniture"} <= cats
    assert all(o.material is not None for o in gt.objects)
    doc = json.loads((small_bundle / "ground_truth" / "building.json").read_text())
    assert len(doc["walls"]) == 5


def test_odometry_drifts_and_imu_is_biased(small_bundle: Path) -> None:
    b = read_bundle(small_bundle)
    assert b.ground_truth is not None and b.imu is not None
    from scenekit.scan.align import interpolate_pose

    gt = b.ground_truth.matrices()
    odo = np.stack([interpolate_pose(b.odometry, s.timestamp) for s in b.scans])
    drift = np.linalg.norm(odo[-1, :3, 3] - gt[-1, :3, 3])
    assert drift > 0.03  # 2 % scale + 1 deg/m heading drift
    still = b.imu.t < 1.0
    assert np.abs(b.imu.gyro[still].mean(axis=0)).max() > 1e-4  # a gyro bias


def test_deterministic(tmp_path: Path) -> None:
    cfg = SMALL.model_copy(update={"max_scans": 3, "azimuth_steps": 64})
    simulate_bundle(tmp_path / "a", cfg)
    simulate_bundle(tmp_path / "b", cfg)
    for rel in ("scans/000002.npz", "imu.csv", "odometry.csv", "ground_truth/poses.csv"):
        assert (tmp_path / "a" / rel).read_bytes() == (tmp_path / "b" / rel).read_bytes(), rel
    simulate_bundle(tmp_path / "c", cfg.model_copy(update={"seed": 99}))
    assert (tmp_path / "a/imu.csv").read_bytes() != (tmp_path / "c/imu.csv").read_bytes()


def test_trajectory_keeps_clear_of_obstacles() -> None:
    b = make_building(3)
    traj = make_trajectory(b, SimConfig(rooms=3))
    _check_clearance(b, traj, 0.3)
    with pytest.raises(ConfigError, match=r"passes .* m from an obstacle"):
        _check_clearance(b, traj, 0.6)


def test_shipped_sample_is_small_and_valid() -> None:
    sample = REPO / "samples" / "sim_office_bundle"
    if not sample.is_dir():
        pytest.skip("samples/sim_office_bundle not present")
    size = sum(p.stat().st_size for p in sample.rglob("*") if p.is_file())
    assert size <= 3 * 2**20
    b = read_bundle(sample)
    assert len(b.scans) >= 20
    assert b.scan(0).points.dtype == np.float32
