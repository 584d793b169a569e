"""Capture kinds: registered inputs skip the LiDAR range gate and the filter; LiDAR-only
bundles align by registration alone; an emptied range gate names the setting and the cause."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from scenekit.scan.align import map_points, range_gate, registered_alignment
from scenekit.scan.bundle import BundleError, read_bundle
from scenekit.scan.config import AlignConfig
from scenekit.scan.reconstruct import reconstruct

from .test_import_corpus import _data


def test_old_bundles_are_spinning_lidar_and_unknown_kinds_refused(small_bundle: Path) -> None:
    b = read_bundle(small_bundle)
    assert b.capture == "spinning_lidar" and not b.registered and b.has_odometry
    assert "capture" not in (small_bundle / "bundle.toml").read_text()


def test_unknown_capture_refused(small_bundle: Path, tmp_path: Path) -> None:
    copy = tmp_path / "b"
    shutil.copytree(small_bundle, copy)
    toml = (copy / "bundle.toml").read_text()
    (copy / "bundle.toml").write_text(toml.replace('units = "m"', 'units = "m"\ncapture = "sonar"'))
    with pytest.raises(BundleError, match=r"bundle\.toml: unknown capture 'sonar'; use one of"):
        read_bundle(copy)


def test_range_gates_per_kind() -> None:
    cfg = AlignConfig()
    assert range_gate("spinning_lidar", cfg) == (0.3, 25.0)
    assert range_gate("terrestrial_scanner", cfg) == (0.0, 300.0)
    assert range_gate("registered_cloud", cfg) == (0.0, float("inf"))
    assert range_gate("airborne", cfg) == (0.0, float("inf"))


def test_terrestrial_scanner_keeps_returns_to_300_m(tmp_path: Path) -> None:
    """An E57 station with returns at 30-280 m (beyond the LiDAR's 25 m) and some at 350 m."""
    pye57 = pytest.importorskip("pye57")
    from scenekit.scan.importers.e57 import import_e57

    rng = np.random.default_rng(0)
    dirs = rng.normal(size=(120, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    ranges = np.concatenate([rng.uniform(30, 280, 100), np.full(20, 350.0)])
    pts = dirs * ranges[:, None]
    e57 = pye57.E57(str(tmp_path / "far.e57"), mode="w")
    e57.write_scan_raw(
        {"cartesianX": pts[:, 0], "cartesianY": pts[:, 1], "cartesianZ": pts[:, 2]},
        rotation=np.array([1.0, 0.0, 0.0, 0.0]),
        translation=np.array([5.0, 6.0, 1.5]),
    )
    e57.close()
    import_e57(tmp_path / "far.e57", tmp_path / "b")
    b = read_bundle(tmp_path / "b")
    assert b.capture == "terrestrial_scanner" and b.registered
    cloud = map_points(b, registered_alignment(b), AlignConfig())
    assert len(cloud.points) == 100
    np.testing.assert_allclose(cloud.origins, [[5.0, 6.0, 1.5]])


def test_range_gate_error_names_setting_and_cause(tmp_path: Path) -> None:
    """A LAS bundle whose capture line is lost is read as LiDAR sweeps: the error says why."""
    from scenekit.scan.importers.las import import_las

    import_las([_data() / "laspy_plane.laz"], tmp_path / "b")
    toml = tmp_path / "b" / "bundle.toml"
    toml.write_text(toml.read_text().replace('capture = "registered_cloud"\n', ""))
    with pytest.raises(BundleError) as info:
        reconstruct(tmp_path / "b", tmp_path / "scene")
    text = str(info.value)
    assert "\n" not in text
    assert (
        "scan 0 has 0 of 28185 points within the range gate align.min_range_m..align.max_range_m"
        in text
    )
    assert "= 0.3..25 m (spinning_lidar); every return is beyond it (nearest" in text
    assert "registered cloud" in text and 'capture = "registered_cloud"' in text


def test_lidar_only_bundle_aligns_by_registration(tmp_path: Path) -> None:
    """No odometry.csv and no imu.csv: constant-velocity prediction + registration, reported.

    At 5 Hz (a real LiDAR spins at 10 Hz) the walk between scans stays within registration's
    reach; at the 1 Hz of the shared small bundle it does not (ATE of metres).
    """
    from scenekit.scan.simulate import SimConfig, simulate_bundle

    bundle = tmp_path / "b"
    cfg = SimConfig(rooms=1, scan_rate_hz=5.0, beams=32, azimuth_steps=180, seed=3, max_scans=20)
    simulate_bundle(bundle, cfg)
    (bundle / "odometry.csv").unlink()
    (bundle / "imu.csv").unlink()
    b = read_bundle(bundle)
    assert not b.has_odometry and b.imu is None
    result = reconstruct(bundle, tmp_path / "scene", report=True, threads=2)
    rep = result.report
    assert rep["prediction"] == "constant_velocity (no odometry: LiDAR registration alone)"
    assert rep["odometry"] == "none (registration alone)"
    assert rep["path"] == "spinning LiDAR without odometry: UKF with registration alone"
    assert rep["registration_skipped"] == 0
    assert rep["evaluation"]["trajectory"]["ate_rmse_m"] < 0.15  # [m] no odometry at all
