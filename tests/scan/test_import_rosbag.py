"""ROS 1 / ROS 2 bag import: real bags written with rosbags' writers, read back as bundles."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

pytest.importorskip("rosbags")

from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from scenekit.errors import OutputExistsError
from scenekit.scan.bundle import BundleError, read_bundle
from scenekit.scan.importers.rosbag import decode_pointcloud2, import_rosbag

EPOCH = 1_700_000_000  # ROS time of the first odometry sample [s]
N_POINTS = 300
CLOUD_DT = np.dtype(
    {
        "names": ["x", "y", "z", "intensity", "t"],
        "formats": ["<f4", "<f4", "<f4", "<f4", "<u4"],
        "offsets": [0, 4, 8, 16, 20],  # a 4-byte hole at 12 (as many drivers write)
        "itemsize": 24,
    }
)


@dataclass
class Expected:
    """What a synthetic bag holds, times relative to EPOCH [s]."""

    scan_t: list[float] = field(default_factory=list)
    points: list[npt.NDArray[np.float32]] = field(default_factory=list)  # finite points only
    intensity: list[npt.NDArray[np.float32]] = field(default_factory=list)  # raw 0..200
    ptime: list[npt.NDArray[np.float32]] = field(default_factory=list)  # [s] rel. to stamp
    odo_t: list[float] = field(default_factory=list)
    odo: list[list[float]] = field(default_factory=list)  # x y z qx qy qz qw
    imu_t: list[float] = field(default_factory=list)
    imu: list[list[float]] = field(default_factory=list)  # wx wy wz ax ay az


class Msgs:
    """Builds ROS messages with one typestore (ROS 1 Noetic or ROS 2 Humble)."""

    def __init__(self, ros1: bool) -> None:
        self.store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
        self.ros1 = ros1
        self.T = self.store.types

    def header(self, t: float) -> Any:
        """A header stamped ``EPOCH + t`` (``t`` [s], exact to the nanosecond)."""
        sec = int(np.floor(t))
        ns = round((t - sec) * 1e9)
        stamp = self.T["builtin_interfaces/msg/Time"](sec=EPOCH + sec, nanosec=ns)
        if self.ros1:
            return self.T["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id="lidar")
        return self.T["std_msgs/msg/Header"](stamp=stamp, frame_id="lidar")

    def vec(self, x: float, y: float, z: float) -> Any:
        return self.T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)

    def quat(self, q: list[float]) -> Any:
        return self.T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3])

    def cloud(self, t: float, rec: npt.NDArray[Any], width: int, height: int = 1) -> Any:
        pf = self.T["sensor_msgs/msg/PointField"]
        fields = [
            pf(name=n, offset=o, datatype=7, count=1)
            for n, o in (("x", 0), ("y", 4), ("z", 8), ("intensity", 16))
        ] + [pf(name="t", offset=20, datatype=6, count=1)]
        data = np.frombuffer(rec.tobytes(), dtype=np.uint8)
        return self.T["sensor_msgs/msg/PointCloud2"](
            header=self.header(t), height=height, width=width, fields=fields,
            is_bigendian=False, point_step=24, row_step=24 * width, data=data, is_dense=False,
        )  # fmt: skip

    def odom(self, t: float, row: list[float]) -> Any:
        T = self.T
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=row[0], y=row[1], z=row[2]),
            orientation=self.quat(row[3:]),
        )
        twist = T["geometry_msgs/msg/Twist"](linear=self.vec(0, 0, 0), angular=self.vec(0, 0, 0))
        return T["nav_msgs/msg/Odometry"](
            header=self.header(t), child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
        )  # fmt: skip

    def imu(self, t: float, row: list[float]) -> Any:
        return self.T["sensor_msgs/msg/Imu"](
            header=self.header(t), orientation=self.quat([0, 0, 0, 1]),
            orientation_covariance=np.zeros(9), angular_velocity=self.vec(*row[:3]),
            angular_velocity_covariance=np.zeros(9), linear_acceleration=self.vec(*row[3:]),
            linear_acceleration_covariance=np.zeros(9),
        )  # fmt: skip

    def serialize(self, msg: Any) -> bytes:
        if self.ros1:
            return bytes(self.store.serialize_ros1(msg, msg.__msgtype__))
        return bytes(self.store.serialize_cdr(msg, msg.__msgtype__))


def write_bag(
    path: Path,
    kind: str,
    *,
    n_scans: int = 5,
    odometry: bool = True,
    imu: bool = True,
    empty_scan: int | None = None,
    odo_swap: int | None = None,
    odo_until: float | None = None,
) -> Expected:
    """Write a small bag: ``kind`` is ros1, ros2 (sqlite3) or mcap; clouds at 10 Hz from 0.5 s."""
    rng = np.random.default_rng(7)
    m = Msgs(kind == "ros1")
    exp = Expected()
    out: list[tuple[str, str, float, Any]] = []  # topic, msgtype, log time, msg
    for k in range(n_scans):
        t = 0.5 + 0.1 * k
        n = 0 if k == empty_scan else N_POINTS
        rec = np.zeros(n, dtype=CLOUD_DT)
        xyz = rng.uniform(-10, 10, (n, 3)).astype(np.float32)
        xyz[::37, 1] = np.nan  # "no return" markers
        rec["x"], rec["y"], rec["z"] = xyz.T
        rec["intensity"] = rng.uniform(0, 200, n).astype(np.float32)
        rec["t"] = (np.arange(n) * 100_000).astype(np.uint32)  # ns after the stamp
        ok = np.isfinite(xyz).all(axis=1)
        exp.scan_t.append(t)
        exp.points.append(xyz[ok])
        exp.intensity.append(rec["intensity"][ok])
        exp.ptime.append((rec["t"][ok] * 1e-9).astype(np.float32))
        out.append(("/points", "sensor_msgs/msg/PointCloud2", t, m.cloud(t, rec, n)))
    if odometry:
        times = [round(0.05 * i, 6) for i in range(int(0.5 / 0.05 + 0.1 * n_scans / 0.05) + 2)]
        if odo_until is not None:
            times = [t for t in times if t <= odo_until]
        stamps = list(times)
        if odo_swap is not None:  # header stamps out of order, log times in order
            stamps[odo_swap], stamps[odo_swap + 1] = stamps[odo_swap + 1], stamps[odo_swap]
        for t, stamp in zip(times, stamps, strict=True):
            yaw = 0.2 * t
            row = [0.5 * t, 0.1 * t, 0.0, 0.0, 0.0, float(np.sin(yaw / 2)), float(np.cos(yaw / 2))]
            exp.odo_t.append(t)
            exp.odo.append(row)
            out.append(("/odom", "nav_msgs/msg/Odometry", t, m.odom(stamp, row)))
    if imu:
        for i in range(int(100 * (0.5 + 0.1 * n_scans)) + 5):
            t = round(0.01 * i, 6)
            row = [0.0, 0.0, 0.2, 0.01 * np.sin(i), 0.0, 9.81]
            exp.imu_t.append(t)
            exp.imu.append(row)
            out.append(("/imu/data", "sensor_msgs/msg/Imu", t, m.imu(t, row)))
    out.sort(key=lambda r: r[2])
    if kind == "ros1":
        writer: Any = Writer1(path)
    else:
        plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
    with writer:
        conns: dict[str, Any] = {}
        for topic, msgtype, t, msg in out:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=m.store)
            writer.write(conns[topic], EPOCH * 10**9 + round(t * 1e9), m.serialize(msg))
    return exp


def bag_path(tmp_path: Path, kind: str) -> Path:
    return tmp_path / ("in.bag" if kind == "ros1" else "in_bag")


@pytest.mark.parametrize("kind", ["ros1", "ros2", "mcap"])
def test_import_roundtrip(tmp_path: Path, kind: str) -> None:
    src = bag_path(tmp_path, kind)
    exp = write_bag(src, kind)
    report = import_rosbag(src, tmp_path / "bundle")
    assert (report.scans, report.cloud_topic, report.odom_topic) == (5, "/points", "/odom")
    assert report.imu_topic == "/imu/data"
    assert report.odometry_samples == len(exp.odo_t) and report.imu_samples == len(exp.imu_t)
    assert report.points == sum(len(p) for p in exp.points)
    assert report.time_span_s == pytest.approx(0.4)
    assert report.time_origin_s == pytest.approx(EPOCH)
    assert any("NaN" in n for n in report.notes)

    b = read_bundle(tmp_path / "bundle")
    assert [r.timestamp for r in b.scans] == pytest.approx(exp.scan_t, abs=1e-9)
    scale = max(float(i.max()) for i in exp.intensity)
    for i in range(5):
        scan = b.scan(i)
        np.testing.assert_array_equal(scan.points, exp.points[i])
        assert scan.intensity is not None and scan.time is not None
        np.testing.assert_allclose(scan.intensity, exp.intensity[i] / scale, atol=1e-3)
        np.testing.assert_allclose(scan.time, exp.ptime[i], atol=1e-7)
    np.testing.assert_allclose(b.odometry.t, exp.odo_t, atol=1e-9)
    odo = np.asarray(exp.odo)
    np.testing.assert_allclose(b.odometry.xyz, odo[:, :3], atol=1e-7)
    np.testing.assert_allclose(b.odometry.quat_xyzw, odo[:, 3:], atol=1e-7)
    assert b.imu is not None
    imu = np.asarray(exp.imu)
    np.testing.assert_allclose(b.imu.t, exp.imu_t, atol=1e-9)
    np.testing.assert_allclose(b.imu.gyro, imu[:, :3], atol=1e-7)
    np.testing.assert_allclose(b.imu.accel, imu[:, 3:], atol=1e-7)


def test_every_max_scans_topics_and_overwrite(tmp_path: Path) -> None:
    src = bag_path(tmp_path, "ros2")
    exp = write_bag(src, "ros2", imu=False)
    out = tmp_path / "bundle"
    report = import_rosbag(src, out, every=2, max_scans=2, cloud_topic="/points")
    assert report.scans == 2 and report.imu_topic is None
    b = read_bundle(out)
    assert b.imu is None
    assert [r.timestamp for r in b.scans] == pytest.approx([exp.scan_t[0], exp.scan_t[2]])
    np.testing.assert_array_equal(b.scan(1).points, exp.points[2])
    with pytest.raises(OutputExistsError):
        import_rosbag(src, out)
    assert import_rosbag(src, out, overwrite=True).scans == 5


def test_scans_outside_odometry_dropped(tmp_path: Path) -> None:
    src = bag_path(tmp_path, "ros2")
    exp = write_bag(src, "ros2", odo_until=0.72)
    report = import_rosbag(src, tmp_path / "bundle")
    assert report.scans == 3
    assert any("dropped 2 scans outside" in n for n in report.notes)
    b = read_bundle(tmp_path / "bundle")
    assert [r.timestamp for r in b.scans] == pytest.approx(exp.scan_t[:3])
    src2 = tmp_path / "late"
    write_bag(src2, "ros2", odo_until=0.3)
    with pytest.raises(BundleError, match=r"no scan of /points .* lies within"):
        import_rosbag(src2, tmp_path / "bundle2")


def test_no_odometry_imports_for_registration_alone(tmp_path: Path) -> None:
    """A bag without nav_msgs/Odometry gives a bundle without odometry.csv (LiDAR-only)."""
    src = bag_path(tmp_path, "ros1")
    exp = write_bag(src, "ros1", odometry=False, imu=False)
    report = import_rosbag(src, tmp_path / "bundle")
    assert report.odom_topic == "" and report.scans == len(exp.scan_t)
    assert any("registration alone" in n for n in report.notes)
    b = read_bundle(tmp_path / "bundle")
    assert not b.has_odometry and not (tmp_path / "bundle" / "odometry.csv").exists()
    np.testing.assert_allclose([r.timestamp for r in b.scans], np.asarray(exp.scan_t) - 0.5)
    # --odom-topic none ignores an odometry topic that is there
    src2 = tmp_path / "with_odom.bag"
    write_bag(src2, "ros1")
    report = import_rosbag(src2, tmp_path / "bundle2", odom_topic="none")
    assert not read_bundle(tmp_path / "bundle2").has_odometry and report.imu_topic == "/imu/data"


def test_wrong_topic_names(tmp_path: Path) -> None:
    src = bag_path(tmp_path, "ros2")
    write_bag(src, "ros2")
    with pytest.raises(BundleError, match="no topic '/velodyne_points'"):
        import_rosbag(src, tmp_path / "b", cloud_topic="/velodyne_points")
    with pytest.raises(BundleError, match="'/imu/data' is sensor_msgs/msg/Imu, not nav_msgs"):
        import_rosbag(src, tmp_path / "b", odom_topic="/imu/data")


def test_empty_cloud_refused(tmp_path: Path) -> None:
    src = bag_path(tmp_path, "ros2")
    write_bag(src, "ros2", empty_scan=3)
    with pytest.raises(BundleError, match=r"in_bag: /points: message 3 .*empty point cloud"):
        import_rosbag(src, tmp_path / "bundle")


def test_disordered_odometry_refused(tmp_path: Path) -> None:
    src = bag_path(tmp_path, "ros1")
    write_bag(src, "ros1", odo_swap=4)
    with pytest.raises(BundleError, match=r"/odom: message 5 header.stamp .* does not increase"):
        import_rosbag(src, tmp_path / "bundle")


def test_corrupt_and_missing_bags(tmp_path: Path) -> None:
    bad = tmp_path / "bad.bag"
    bad.write_bytes(b"#ROSBAG V2.0\n" + bytes(range(256)) * 8)
    with pytest.raises(BundleError, match=r"bad\.bag: cannot read bag"):
        import_rosbag(bad, tmp_path / "b1")
    folder = tmp_path / "bad_ros2"
    folder.mkdir()
    (folder / "metadata.yaml").write_text("rosbag2_bagfile_information: [oops\n")
    with pytest.raises(BundleError, match="cannot read bag"):
        import_rosbag(folder, tmp_path / "b2")
    with pytest.raises(BundleError, match="bag not found"):
        import_rosbag(tmp_path / "nope.bag", tmp_path / "b3")


def test_decode_bigendian_padded_rows() -> None:
    m = Msgs(ros1=False)
    pf = m.T["sensor_msgs/msg/PointField"]
    width, height, step, row_step = 3, 2, 16, 56  # 8 padding bytes per row
    xyz = np.arange(width * height * 3, dtype=np.float32).reshape(-1, 3)
    xyz[4, 2] = np.nan
    data = np.zeros(height * row_step, dtype=np.uint8)  # x y z, relative time [s] at 12
    for r in range(height):
        for c in range(width):
            o = r * row_step + c * step
            vals = np.array([*xyz[r * width + c], 0.001 * c], dtype=">f4")
            data[o : o + 16] = np.frombuffer(vals.tobytes(), np.uint8)
    fields = [pf(name=n, offset=4 * i, datatype=7, count=1) for i, n in enumerate("xyz")]
    fields.append(pf(name="time", offset=12, datatype=7, count=1))
    msg = m.T["sensor_msgs/msg/PointCloud2"](
        header=m.header(0.5), height=height, width=width, fields=fields,
        is_bigendian=True, point_step=step, row_step=row_step, data=data, is_dense=False,
    )  # fmt: skip
    cloud = decode_pointcloud2(msg)
    keep = np.isfinite(xyz).all(axis=1)
    np.testing.assert_array_equal(cloud.points, xyz[keep])
    assert cloud.time is not None and cloud.intensity is None
    np.testing.assert_allclose(cloud.time, np.tile(0.001 * np.arange(3), 2)[keep], atol=1e-7)


def bundle_to_bag(bundle: Path, out: Path) -> None:
    """Write a scan bundle's scans, odometry and IMU into a ROS 2 bag (times + EPOCH)."""
    b = read_bundle(bundle)
    m = Msgs(ros1=False)
    msgs: list[tuple[str, str, float, Any]] = []
    for i, r in enumerate(b.scans):
        s = b.scan(i)
        rec = np.zeros(len(s.points), dtype=CLOUD_DT)
        rec["x"], rec["y"], rec["z"] = s.points.T
        rec["intensity"] = 0.0 if s.intensity is None else s.intensity
        msgs.append(("/points", "sensor_msgs/msg/PointCloud2", r.timestamp, m.cloud(r.timestamp, rec, len(rec))))  # fmt: skip
    o = b.odometry
    for t, x, q in zip(o.t, o.xyz, o.quat_xyzw, strict=True):
        msgs.append(("/odom", "nav_msgs/msg/Odometry", float(t), m.odom(float(t), [*x, *q])))
    assert b.imu is not None
    for t, g, a in zip(b.imu.t, b.imu.gyro, b.imu.accel, strict=True):
        msgs.append(("/imu", "sensor_msgs/msg/Imu", float(t), m.imu(float(t), [*g, *a])))
    msgs.sort(key=lambda r: r[2])
    with Writer2(out, version=9) as writer:
        conns: dict[str, Any] = {}
        for topic, msgtype, t, msg in msgs:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=m.store)
            writer.write(conns[topic], EPOCH * 10**9 + round(t * 1e9), m.serialize(msg))


def test_sample_bundle_roundtrip(tmp_path: Path) -> None:
    """samples/sim_office_bundle -> ROS 2 bag -> bundle keeps every scan, pose and IMU row."""
    sample = Path(__file__).resolve().parents[2] / "samples" / "sim_office_bundle"
    bundle_to_bag(sample, tmp_path / "office_bag")
    a = read_bundle(sample)
    report = import_rosbag(
        tmp_path / "office_bag",
        tmp_path / "office",
        lidar_to_base=a.lidar_to_base,
        imu_to_base=a.imu_to_base,
    )
    b = read_bundle(tmp_path / "office")
    assert report.scans == len(a.scans) == len(b.scans)
    assert (b.lidar_to_base, b.imu_to_base) == (a.lidar_to_base, a.imu_to_base)
    assert [r.timestamp for r in b.scans] == pytest.approx([r.timestamp for r in a.scans])
    for i in range(0, len(a.scans), 7):
        np.testing.assert_array_equal(b.scan(i).points, a.scan(i).points)
    np.testing.assert_allclose(b.odometry.t, a.odometry.t, atol=1e-9)
    np.testing.assert_allclose(b.odometry.xyz, a.odometry.xyz, atol=1e-12)
    assert a.imu is not None and b.imu is not None
    np.testing.assert_allclose(b.imu.accel, a.imu.accel, atol=1e-12)
