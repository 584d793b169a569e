"""E57, LAS/LAZ and KITTI importers: write small real files, import, read the bundle back."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from scenekit.errors import OutputExistsError
from scenekit.scan.bundle import BundleError, read_bundle
from scenekit.scan.importers.kitti import import_kitti
from scenekit.scan.importers.report import ImportReport

F32_TOL = 1e-4  # [m] float32 round trip of coordinates within ~10 m


def _same_rotation(q1: np.ndarray, q2: np.ndarray) -> None:
    """Quaternions xyzw equal up to sign."""
    assert min(np.abs(q1 - q2).max(), np.abs(q1 + q2).max()) < 1e-6


# ------------------------------------------------------------------------------ E57


def _write_e57(path: Path, scans: list[dict[str, np.ndarray]], poses: list[np.ndarray]) -> None:
    pye57 = pytest.importorskip("pye57")
    e57 = pye57.E57(str(path), mode="w")
    for data, pose in zip(scans, poses, strict=True):
        q = Rotation.from_matrix(pose[:3, :3]).as_quat()  # xyzw
        e57.write_scan_raw(
            data, rotation=np.array([q[3], q[0], q[1], q[2]]), translation=pose[:3, 3]
        )
    e57.close()


def _e57_data(n: int, seed: int, invalid: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-8, 8, (n, 3))
    state = np.zeros(n, dtype=np.int8)
    state[:invalid] = 2
    return {
        "cartesianX": pts[:, 0],
        "cartesianY": pts[:, 1],
        "cartesianZ": pts[:, 2],
        "intensity": rng.uniform(100, 2000, n).astype(np.float32),
        "cartesianInvalidState": state,
    }


def _pose(yaw_deg: float, xyz: tuple[float, float, float]) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = Rotation.from_euler("zyx", [yaw_deg, 3.0, -2.0], degrees=True).as_matrix()
    m[:3, 3] = xyz
    return m


def test_e57_round_trip(tmp_path: Path) -> None:
    from scenekit.scan.importers.e57 import import_e57

    data = [_e57_data(300, 1, invalid=7), _e57_data(200, 2)]
    poses = [_pose(30, (10.0, -4.0, 1.5)), _pose(-120, (500123.0, 5400000.0, 250.0))]
    _write_e57(tmp_path / "site.e57", data, poses)
    rep = import_e57(tmp_path / "site.e57", tmp_path / "b")
    assert isinstance(rep, ImportReport)
    assert (rep.scans, rep.points, rep.time_span_s) == (2, 293 + 200, 1.0)
    assert any("dropped 7 invalid" in n for n in rep.notes)
    b = read_bundle(tmp_path / "b")
    assert [r.timestamp for r in b.scans] == [0.0, 1.0]
    for i, (d, pose) in enumerate(zip(data, poses, strict=True)):
        keep = d["cartesianInvalidState"] == 0
        want = np.column_stack([d["cartesianX"], d["cartesianY"], d["cartesianZ"]])[keep]
        scan = b.scan(i)
        np.testing.assert_allclose(scan.points, want, atol=F32_TOL)
        inten = d["intensity"][keep].astype(np.float64)
        lo, hi = d["intensity"].min(), d["intensity"].max()  # pye57 writes these limits
        assert scan.intensity is not None
        np.testing.assert_allclose(scan.intensity, (inten - lo) / (hi - lo), atol=2e-3)
        np.testing.assert_allclose(b.odometry.xyz[i], pose[:3, 3], atol=1e-6)
        _same_rotation(b.odometry.quat_xyzw[i], Rotation.from_matrix(pose[:3, :3]).as_quat())
    # registered: world points agree through the imported poses
    m = b.odometry.matrices()
    w0 = b.scan(0).points.astype(np.float64) @ m[0, :3, :3].T + m[0, :3, 3]
    want0 = _e57_data(300, 1)
    p0 = np.column_stack([want0["cartesianX"], want0["cartesianY"], want0["cartesianZ"]])[7:]
    np.testing.assert_allclose(w0, p0 @ poses[0][:3, :3].T + poses[0][:3, 3], atol=1e-3)


def test_e57_subsample_and_overwrite(tmp_path: Path) -> None:
    from scenekit.scan.importers.e57 import import_e57

    _write_e57(tmp_path / "a.e57", [_e57_data(500, 3)], [np.eye(4)])
    rep = import_e57(tmp_path / "a.e57", tmp_path / "b", max_points=50)
    assert rep.points == 50 and any("subsampled 500 -> 50" in n for n in rep.notes)
    assert len(read_bundle(tmp_path / "b").scan(0).points) == 50
    with pytest.raises(OutputExistsError):
        import_e57(tmp_path / "a.e57", tmp_path / "b")
    assert import_e57(tmp_path / "a.e57", tmp_path / "b", overwrite=True).points == 500


def test_e57_acquisition_times(tmp_path: Path) -> None:
    pye57 = pytest.importorskip("pye57")
    from scenekit.scan.importers.e57 import import_e57

    e57 = pye57.E57(str(tmp_path / "t.e57"), mode="w")
    for k, stamp in enumerate((1.7e9, 1.7e9 + 600.5)):
        d = _e57_data(50, k)
        lo = [float(d[c].min()) for c in ("cartesianX", "cartesianY", "cartesianZ")]
        hi = [float(d[c].max()) for c in ("cartesianX", "cartesianY", "cartesianZ")]
        header = SimpleNamespace(
            name=f"station {k}",
            acquisitionStart_dateTimeValue=stamp,
            intensityMinimum=0.0,
            intensityMaximum=4000.0,
            xMinimum=lo[0], yMinimum=lo[1], zMinimum=lo[2],
            xMaximum=hi[0], yMaximum=hi[1], zMaximum=hi[2],
        )  # fmt: skip
        e57.write_scan_raw(d, scan_header=header)
    e57.close()
    rep = import_e57(tmp_path / "t.e57", tmp_path / "b")
    assert rep.time_span_s == pytest.approx(600.5)
    b = read_bundle(tmp_path / "b")
    assert [r.timestamp for r in b.scans] == [0.0, 600.5]
    scan = b.scan(1)
    assert scan.intensity is not None  # scaled by the header limits 0..4000, not min/max
    np.testing.assert_allclose(scan.intensity, _e57_data(50, 1)["intensity"] / 4000.0, atol=1e-3)
    np.testing.assert_allclose(b.odometry.quat_xyzw, [[0, 0, 0, 1]] * 2, atol=1e-12)


def test_e57_spherical_convention() -> None:
    from scenekit.scan.importers.e57 import spherical_to_cartesian

    xyz = spherical_to_cartesian([2.0, 3.0, 1.0], [0.0, np.pi / 2, 0.3], [0.0, 0.0, np.pi / 2])
    np.testing.assert_allclose(xyz, [[2, 0, 0], [0, 3, 0], [0, 0, 1]], atol=1e-12)


def test_e57_errors(tmp_path: Path) -> None:
    pytest.importorskip("pye57")
    from scenekit.scan.importers.e57 import import_e57

    with pytest.raises(BundleError, match="not found"):
        import_e57(tmp_path / "missing.e57", tmp_path / "b")
    (tmp_path / "empty.e57").write_bytes(b"")
    with pytest.raises(BundleError, match="empty E57"):
        import_e57(tmp_path / "empty.e57", tmp_path / "b")
    (tmp_path / "junk.e57").write_bytes(b"not an e57 file at all" * 100)
    with pytest.raises(BundleError, match=r"junk\.e57: cannot read E57"):
        import_e57(tmp_path / "junk.e57", tmp_path / "b")
    assert not (tmp_path / "b").exists()


# ------------------------------------------------------------------------------ LAS / LAZ


def _write_las(path: Path, pts: np.ndarray, inten: np.ndarray) -> None:
    laspy = pytest.importorskip("laspy")
    header = laspy.LasHeader(point_format=3, version="1.2")
    header.offsets = np.floor(pts.min(axis=0, initial=np.inf)) if len(pts) else np.zeros(3)
    header.scales = np.array([0.001, 0.001, 0.001])
    las = laspy.LasData(header)
    las.x, las.y, las.z = pts[:, 0], pts[:, 1], pts[:, 2]
    las.intensity = inten
    las.write(str(path))


def _tile(n: int, seed: int, corner: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    pts = np.asarray(corner) + rng.uniform(0, 50, (n, 3))
    return np.round(pts, 3), rng.integers(0, 65535, n).astype(np.uint16)


def test_las_laz_round_trip(tmp_path: Path) -> None:
    from scenekit.scan.importers.las import import_las

    pytest.importorskip("lazrs")
    tiles = [
        _tile(400, 1, (500050.0, 5400020.0, 230.0)),
        _tile(300, 2, (500090.0, 5400040.0, 231.0)),
    ]
    _write_las(tmp_path / "t0.las", *tiles[0])
    _write_las(tmp_path / "t1.laz", *tiles[1])
    rep = import_las([tmp_path / "t0.las", tmp_path / "t1.laz"], tmp_path / "b")
    assert (rep.scans, rep.points, rep.time_span_s) == (2, 700, 1.0)
    b = read_bundle(tmp_path / "b")
    origin = np.asarray(b.meta["sensor"]["world_origin_m"])
    np.testing.assert_array_equal(origin, [500000.0, 5400000.0, 200.0])
    np.testing.assert_allclose(b.odometry.xyz, 0.0)
    np.testing.assert_allclose(b.odometry.quat_xyzw, [[0, 0, 0, 1]] * 2)
    for i, (pts, inten) in enumerate(tiles):
        scan = b.scan(i)
        np.testing.assert_allclose(scan.points + origin, pts, atol=2e-5 * 100)  # float32 at ~100 m
        assert scan.intensity is not None
        np.testing.assert_allclose(scan.intensity, inten / 65535.0, atol=1e-3)


def test_las_options(tmp_path: Path) -> None:
    from scenekit.scan.importers.las import import_las

    pts, inten = _tile(200, 3, (1.0, 2.0, 3.0))
    inten = (inten % 256).astype(np.uint16)
    _write_las(tmp_path / "a.las", pts, inten)
    rep = import_las([tmp_path / "a.las"], tmp_path / "full", intensity_max=None, recenter=False)
    full = read_bundle(tmp_path / "full").scan(0)
    assert full.intensity is not None
    np.testing.assert_allclose(full.intensity, inten / inten.max(), atol=1e-3)
    np.testing.assert_allclose(full.points, pts, atol=1e-5)
    rep = import_las([tmp_path / "a.las"], tmp_path / "b", max_points=20, recenter=False)
    assert rep.points == 20 and any("subsampled 200 -> 20" in n for n in rep.notes)
    scan = read_bundle(tmp_path / "b").scan(0)
    # the subset is a subset of the original points (world coordinates, no shift)
    d = np.linalg.norm(scan.points[:, None, :] - pts[None, :, :], axis=2).min(axis=1)
    assert d.max() < 1e-4


def test_las_errors(tmp_path: Path) -> None:
    pytest.importorskip("laspy")
    from scenekit.scan.importers.las import import_las

    with pytest.raises(BundleError, match="no LAS/LAZ files"):
        import_las([], tmp_path / "b")
    (tmp_path / "empty.las").write_bytes(b"")
    with pytest.raises(BundleError, match=r"empty\.las: empty LAS"):
        import_las([tmp_path / "empty.las"], tmp_path / "b")
    (tmp_path / "junk.las").write_bytes(b"\x00junk" * 200)
    with pytest.raises(BundleError, match=r"junk\.las: cannot read LAS"):
        import_las([tmp_path / "junk.las"], tmp_path / "b")
    _write_las(tmp_path / "none.las", np.zeros((0, 3)), np.zeros(0, dtype=np.uint16))
    with pytest.raises(BundleError, match="no points"):
        import_las([tmp_path / "none.las"], tmp_path / "b")


# ------------------------------------------------------------------------------ KITTI

TR = np.eye(4)
TR[:3, :3] = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])  # velo -> cam
TR[:3, 3] = [-0.004, -0.076, -0.27]


def _kitti_seq(
    root: Path, n: int = 5, *, calib: bool = True, times: bool = True
) -> tuple[list[np.ndarray], np.ndarray]:
    """A sequence whose LiDAR drives forward and turns left; returns clouds and LiDAR poses."""
    (root / "velodyne").mkdir(parents=True)
    rng = np.random.default_rng(0)
    clouds, lidar = [], []
    for i in range(n):
        cloud = np.column_stack([rng.uniform(-20, 20, (100, 3)), rng.uniform(0, 1, 100)])
        cloud.astype("<f4").tofile(root / "velodyne" / f"{i:06d}.bin")
        clouds.append(cloud.astype(np.float32))
        m = np.eye(4)
        m[:3, :3] = Rotation.from_euler("z", 5.0 * i, degrees=True).as_matrix()
        m[:3, 3] = [1.2 * i, 0.1 * i, 0.01 * i]
        lidar.append(m)
    tr = TR if calib else np.eye(4)
    cam = [tr @ m @ np.linalg.inv(tr) for m in lidar]
    (root / "poses.txt").write_text(
        "".join(" ".join(f"{v:.12e}" for v in c[:3].reshape(-1)) + "\n" for c in cam)
    )
    if calib:
        zeros = " ".join(["0"] * 12)
        (root / "calib.txt").write_text(
            f"P0: {zeros}\nP1: {zeros}\nTr: " + " ".join(f"{v:.12e}" for v in TR[:3].reshape(-1))
        )
    if times:
        (root / "times.txt").write_text("".join(f"{0.5 + 0.1037 * i:e}\n" for i in range(n)))
    return clouds, np.stack(lidar)


@pytest.mark.parametrize("calib", [True, False])
def test_kitti_round_trip(tmp_path: Path, calib: bool) -> None:
    clouds, lidar = _kitti_seq(tmp_path / "07", calib=calib)
    rep = import_kitti(tmp_path / "07", tmp_path / "b")
    assert (rep.scans, rep.points) == (5, 500)
    assert rep.time_span_s == pytest.approx(4 * 0.1037)
    b = read_bundle(tmp_path / "b")
    np.testing.assert_allclose([r.timestamp for r in b.scans], 0.5 + 0.1037 * np.arange(5))
    for i, cloud in enumerate(clouds):
        scan = b.scan(i)
        np.testing.assert_array_equal(scan.points, cloud[:, :3])
        assert scan.intensity is not None
        np.testing.assert_allclose(scan.intensity, cloud[:, 3], atol=1e-3)
    np.testing.assert_allclose(b.odometry.matrices(), lidar, atol=1e-9)
    assert np.allclose(b.odometry.xyz[:, 2], 0.01 * np.arange(5))  # z stays up


def test_kitti_every_max_scans_default_times(tmp_path: Path) -> None:
    _, lidar = _kitti_seq(tmp_path / "s", n=7, times=False)
    rep = import_kitti(tmp_path / "s", tmp_path / "b", every=2, max_scans=3, max_points=10)
    assert (rep.scans, rep.points) == (3, 30)
    b = read_bundle(tmp_path / "b")
    np.testing.assert_allclose([r.timestamp for r in b.scans], [0.0, 0.2, 0.4])
    np.testing.assert_allclose(b.odometry.matrices(), lidar[[0, 2, 4]], atol=1e-9)
    assert any("0.1 s apart" in n for n in rep.notes)


def test_kitti_errors(tmp_path: Path) -> None:
    seq = tmp_path / "s"
    _kitti_seq(seq)
    with pytest.raises(BundleError, match="not found"):
        import_kitti(tmp_path / "nope", tmp_path / "b")
    # mismatched poses vs scans
    good = (seq / "poses.txt").read_text()
    (seq / "poses.txt").write_text("".join(good.splitlines(keepends=True)[:4]))
    with pytest.raises(BundleError, match=r"poses\.txt: 4 poses for 5 velodyne scans"):
        import_kitti(seq, tmp_path / "b")
    (seq / "poses.txt").write_text(good + "1 2 3\n")
    with pytest.raises(BundleError, match=r"poses\.txt:6: expected 12 numbers, got 3"):
        import_kitti(seq, tmp_path / "b")
    (seq / "poses.txt").write_text(good)
    # non-increasing times
    (seq / "times.txt").write_text("0\n0.1\n0.1\n0.3\n0.4\n")
    with pytest.raises(BundleError, match=r"times\.txt: .*does not increase"):
        import_kitti(seq, tmp_path / "b")
    (seq / "times.txt").unlink()
    # NaN point, truncated and empty .bin
    bad = np.zeros((3, 4), dtype="<f4")
    bad[1, 0] = np.nan
    bad.tofile(seq / "velodyne" / "000002.bin")
    with pytest.raises(BundleError, match=r"000002\.bin: scan 2: 1 of 3 points are NaN"):
        import_kitti(seq, tmp_path / "b")
    (seq / "velodyne" / "000002.bin").write_bytes(b"\x00" * 20)
    with pytest.raises(BundleError, match="not a multiple of 16"):
        import_kitti(seq, tmp_path / "b")
    (seq / "velodyne" / "000002.bin").write_bytes(b"")
    with pytest.raises(BundleError, match="empty scan file"):
        import_kitti(seq, tmp_path / "b")
    (seq / "poses.txt").unlink()
    with pytest.raises(BundleError, match=r"poses\.txt not found"):
        import_kitti(seq, tmp_path / "b")
    assert not (tmp_path / "b").exists()


# ------------------------------------------------------------------------------ end to end

SAMPLE = Path(__file__).resolve().parents[2] / "samples" / "sim_office_bundle"


@pytest.mark.skipif(not SAMPLE.is_dir(), reason="samples/sim_office_bundle not present")
def test_e57_of_registered_scans_reconstructs(tmp_path: Path) -> None:
    """The sample's scans, written as a registered E57, reconstruct along their poses."""
    pytest.importorskip("pye57")
    pytest.importorskip("open3d")
    from scenekit.scan.importers.e57 import import_e57
    from scenekit.scan.reconstruct import reconstruct

    src = read_bundle(SAMPLE)
    assert src.ground_truth is not None
    poses = src.ground_truth.matrices() @ src.lidar_to_base.matrix()  # lidar -> world
    data = []
    for i in range(len(src.scans)):
        p = src.scan(i).points.astype(np.float64)
        data.append({"cartesianX": p[:, 0], "cartesianY": p[:, 1], "cartesianZ": p[:, 2]})
    _write_e57(tmp_path / "office.e57", data, list(poses))
    import_e57(tmp_path / "office.e57", tmp_path / "b")
    reconstruct(tmp_path / "b", tmp_path / "scene")
    traj = np.loadtxt(tmp_path / "scene" / "trajectory.csv", delimiter=",", skiprows=1)
    assert np.abs(traj[:, 1:4] - poses[:, :3, 3]).max() < 0.05
