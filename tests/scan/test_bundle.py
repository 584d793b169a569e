"""Bundle reader/writer: round trips in every cloud format and clear errors for bad input."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from scenekit.scan.bundle import (
    BundleError,
    ImuData,
    PoseSeries,
    Scan,
    read_bundle,
    read_cloud,
    write_bundle,
    write_cloud,
)
from scenekit.scan.geometry import Rect, wall_rectangles


def _scan(n: int = 50, seed: int = 0) -> Scan:
    rng = np.random.default_rng(seed)
    return Scan(
        points=rng.uniform(-5, 5, (n, 3)).astype(np.float32),
        intensity=rng.uniform(0, 1, n).astype(np.float32),
    )


def _poses(t: list[float]) -> PoseSeries:
    n = len(t)
    return PoseSeries(
        t=np.array(t),
        xyz=np.column_stack([np.arange(n) * 0.1, np.zeros(n), np.zeros(n)]),
        quat_xyzw=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
    )


def _bundle(tmp: Path, fmt: str = "npz") -> Path:
    out = tmp / f"b_{fmt}"
    imu_t = np.arange(0.0, 2.01, 0.01)
    imu = ImuData(
        t=imu_t,
        gyro=np.zeros((len(imu_t), 3)),
        accel=np.tile([0.0, 0.0, 9.81], (len(imu_t), 1)),
    )
    write_bundle(
        out,
        [(0.5, _scan(seed=1)), (1.0, _scan(seed=2)), (1.5, _scan(seed=3))],
        _poses([0.0, 0.5, 1.0, 1.5, 2.0]),
        imu=imu,
        scan_format=fmt,
    )
    return out


@pytest.mark.parametrize("fmt", ["npz", "ply", "pcd", "bin"])
def test_round_trip(tmp_path: Path, fmt: str) -> None:
    out = _bundle(tmp_path, fmt)
    b = read_bundle(out)
    assert [s.index for s in b.scans] == [0, 1, 2]
    assert b.scans[1].file == f"scans/000001.{fmt}"
    scan = b.scan(1)
    ref = _scan(seed=2)
    np.testing.assert_allclose(scan.points, ref.points, atol=1e-6)
    assert scan.intensity is not None
    assert ref.intensity is not None
    np.testing.assert_allclose(scan.intensity, ref.intensity, atol=2e-3)
    assert b.imu is not None and len(b.imu) == 201
    assert len(b.odometry) == 5


def test_kitti_bin_size_checked(tmp_path: Path) -> None:
    (tmp_path / "x.bin").write_bytes(b"\0" * 20)
    with pytest.raises(BundleError, match="not a multiple of 16 bytes"):
        read_cloud(tmp_path / "x.bin", scan_index=2)


def test_float16_npz_and_time(tmp_path: Path) -> None:
    s = _scan()
    s.time = np.linspace(0, 0.1, 50).astype(np.float32)
    write_cloud(tmp_path / "a.npz", s, dtype="float16")
    back = read_cloud(tmp_path / "a.npz")
    assert np.abs(back.points - s.points).max() < 5e-3
    assert back.time is not None and back.time.shape == (50,)


def test_errors_name_file_and_scan(tmp_path: Path) -> None:
    out = _bundle(tmp_path)
    # corrupt NPZ
    (out / "scans/000001.npz").write_bytes(b"not a zip file")
    with pytest.raises(BundleError, match=r"000001\.npz: corrupt NPZ \(scan 1\)"):
        read_bundle(out).scan(1)
    # empty cloud
    np.savez(out / "scans/000001.npz", points=np.zeros((0, 3), np.float32))
    with pytest.raises(BundleError, match=r"empty point cloud \(scan 1\)"):
        read_bundle(out).scan(1)
    # NaN points
    pts = _scan().points
    pts[3] = np.nan
    np.savez(out / "scans/000001.npz", points=pts)
    with pytest.raises(BundleError, match=r"1 of 50 points are NaN"):
        read_bundle(out).scan(1)
    # all NaN
    np.savez(out / "scans/000001.npz", points=np.full((4, 3), np.nan, np.float32))
    with pytest.raises(BundleError, match="every point is NaN"):
        read_bundle(out).scan(1)


def test_time_disorder(tmp_path: Path) -> None:
    out = _bundle(tmp_path)
    text = (out / "scans.csv").read_text().replace("1,1,scans", "1,0.4,scans")
    (out / "scans.csv").write_text(text)
    with pytest.raises(BundleError, match=r"scans\.csv:3: scan 1 timestamp 0\.4 does not increase"):
        read_bundle(out)
    out2 = _bundle(tmp_path / "x")
    lines = (out2 / "imu.csv").read_text().splitlines()
    lines[10], lines[11] = lines[11], lines[10]
    (out2 / "imu.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(BundleError, match=r"imu\.csv:12: timestamp 0\.09 does not increase"):
        read_bundle(out2)


def test_bad_tables_and_toml(tmp_path: Path) -> None:
    out = _bundle(tmp_path)
    good = (out / "odometry.csv").read_text()
    (out / "odometry.csv").write_text(good.replace("timestamp,x", "time,x", 1))
    with pytest.raises(BundleError, match="header lacks column"):
        read_bundle(out)
    lines = good.splitlines()
    lines[2] = lines[2].replace(lines[2].split(",")[1], "nan", 1)
    (out / "odometry.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(BundleError, match=r"odometry\.csv:3: x is nan"):
        read_bundle(out)
    (out / "odometry.csv").write_text("")
    with pytest.raises(BundleError, match="empty file"):
        read_bundle(out)
    (out / "odometry.csv").write_text(good)
    toml = (out / "bundle.toml").read_text()
    (out / "bundle.toml").write_text(toml.replace("version = 1", "version = 9"))
    with pytest.raises(BundleError, match="unsupported bundle version 9"):
        read_bundle(out)
    (out / "bundle.toml").write_text(toml)
    (out / "scans.csv").write_text(
        (out / "scans.csv").read_text().replace("scans/000002.npz", "../x.npz")
    )
    with pytest.raises(BundleError, match="must be relative and inside the bundle"):
        read_bundle(out)
    shutil.rmtree(out / "scans")
    (out / "bundle.toml").unlink()
    with pytest.raises(BundleError, match=r"not a scan bundle: no bundle\.toml"):
        read_bundle(out)


def test_odometry_must_cover_scans(tmp_path: Path) -> None:
    out = tmp_path / "b"
    write_bundle(out, [(0.5, _scan()), (3.0, _scan())], _poses([0.0, 1.0, 2.0]))
    with pytest.raises(BundleError, match=r"odometry covers 0\.\.2 s but scans span 0\.5\.\.3 s"):
        read_bundle(out)


def test_wall_rectangles_cover_wall_minus_openings() -> None:
    ops = [Rect(1.0, 2.0, 0.0, 2.0), Rect(3.0, 4.0, 1.0, 2.0)]
    rects = wall_rectangles(0.0, 5.0, 0.0, 2.5, ops)
    area = sum(r.area for r in rects)
    assert area == pytest.approx(5.0 * 2.5 - 2.0 - 1.0)
