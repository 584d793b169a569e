"""Import a ROS 1 ``.bag`` or a ROS 2 bag folder (``metadata.yaml`` + ``.db3``/``.mcap``).

Reads ``sensor_msgs/PointCloud2`` (scans, sensor frame), ``nav_msgs/Odometry`` (the
drifting base pose, optional) and ``sensor_msgs/Imu`` (optional) with
:class:`rosbags.highlevel.AnyReader` and writes a scan bundle with
:func:`scenekit.scan.bundle.write_bundle`. A bag without odometry (or with
``odom_topic="none"``) gives a bundle without ``odometry.csv``: ``reconstruct`` then aligns
the scans by registration alone (constant-velocity prediction). Raw
``velodyne_msgs/VelodyneScan`` packets are not decoded: the error names the driver
(``velodyne_pointcloud``) that turns them into PointCloud2.

Conventions:

- Times come from ``header.stamp`` and are written relative to the first odometry stamp
  (the first cloud stamp without odometry)
  (``time_origin_s`` in the report, ROS time [s]) so that ``scans.csv`` keeps µs digits (ns-exact until then).
- Per-point time fields (``t``, ``time``, ``timestamp``): integers are nanoseconds, floats
  seconds; values that look absolute (> 1e5 s, or > 1e15 ns) are made relative to the
  cloud's ``header.stamp``. The bundle stores them in seconds relative to the scan time.
- ``intensity`` is scaled to 0..1: kept when already in 0..1, else divided by the integer
  type's maximum, else by the largest value over all imported scans.
- NaN / infinite points are dropped; scans outside the odometry (and IMU) time span are
  dropped (both reported in ``notes``). Extrinsics are arguments (identity by default).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit.errors import BackendError
from scenekit.scan.bundle import (
    BundleError,
    Extrinsics,
    ImuData,
    PoseSeries,
    Scan,
    check_increasing,
    write_bundle,
)
from scenekit.scan.importers.report import ImportReport

__all__ = ["RosbagImportReport", "decode_pointcloud2", "import_rosbag"]

F32 = npt.NDArray[np.float32]
F64 = npt.NDArray[np.float64]

CLOUD_TYPES = ("sensor_msgs/msg/PointCloud2", "sensor_msgs/PointCloud2")
ODOM_TYPES = ("nav_msgs/msg/Odometry", "nav_msgs/Odometry")
IMU_TYPES = ("sensor_msgs/msg/Imu", "sensor_msgs/Imu")
PACKET_TYPES = {
    "velodyne_msgs/msg/VelodyneScan": "velodyne_pointcloud (ROS 1: rosrun velodyne_pointcloud "
    "cloud_node / transform_node; ROS 2: the velodyne_pointcloud transform node, or nebula)",
    "velodyne_msgs/VelodyneScan": "velodyne_pointcloud (rosrun velodyne_pointcloud cloud_node)",
    "ouster_msgs/msg/PacketMsg": "the ouster-ros driver (os_cloud node)",
    "pandar_msgs/msg/PandarScan": "the Hesai pandar driver (or nebula)",
}
TIME_FIELDS = ("t", "time", "timestamp")
INTENSITY_FIELDS = ("intensity", "intensities", "i")
# sensor_msgs/PointField datatype -> numpy type code
POINTFIELD_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
GENERATOR = "scenekit scan import (rosbag)"


@dataclass
class RosbagImportReport(ImportReport):
    """:class:`ImportReport` plus the topics used, sample counts and the time origin [s]."""

    cloud_topic: str = ""
    odom_topic: str = ""
    imu_topic: str | None = None
    odometry_samples: int = 0
    imu_samples: int = 0
    time_origin_s: float = 0.0  # ROS time [s] subtracted from every timestamp


@dataclass
class _Cloud:
    points: F32
    intensity: F64 | None
    intensity_max: float | None  # integer type max, None for floats
    time: F32 | None


def _stamp_ns(msg: Any) -> int:
    """``header.stamp`` in integer nanoseconds (ROS time; exact, unlike float seconds)."""
    st = msg.header.stamp
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


def decode_pointcloud2(msg: Any, *, where: str = "PointCloud2", path: Path | None = None) -> _Cloud:
    """Decode a deserialised ``sensor_msgs/PointCloud2``: x, y, z [m], intensity, time [s].

    Honours field offsets/datatypes, ``point_step``, ``row_step`` and ``is_bigendian``;
    drops points with a non-finite coordinate. Raises :class:`BundleError` (message
    prefixed with ``where``, naming ``path``) on missing x/y/z fields, truncated data or an empty cloud.
    """
    fields = {f.name: f for f in msg.fields}
    missing = [n for n in ("x", "y", "z") if n not in fields]
    if missing:
        raise BundleError(
            f"{where}: no {'/'.join(missing)} field (has {', '.join(sorted(fields)) or 'none'})",
            path=path,
        )
    order = ">" if msg.is_bigendian else "<"
    step, width, height = int(msg.point_step), int(msg.width), int(msg.height)
    row_step = int(msg.row_step)
    wanted = ["x", "y", "z"]
    inten_name = next((n for n in INTENSITY_FIELDS if n in fields), None)
    time_name = next((n for n in TIME_FIELDS if n in fields), None)
    wanted += [n for n in (inten_name, time_name) if n is not None]
    names, formats, offsets = [], [], []
    for name in wanted:
        f = fields[name]
        code = POINTFIELD_TYPES.get(int(f.datatype))
        if code is None:
            raise BundleError(
                f"{where}: field {name!r} has unknown datatype {f.datatype}", path=path
            )
        dt = np.dtype(order + code)
        if int(f.offset) + dt.itemsize > step:
            raise BundleError(
                f"{where}: field {name!r} at offset {f.offset} does not fit point_step {step}",
                path=path,
            )
        names.append(name)
        formats.append(dt)
        offsets.append(int(f.offset))
    n = width * height
    if n == 0:
        raise BundleError(f"{where}: empty point cloud (width {width}, height {height})", path=path)
    data = np.asarray(msg.data, dtype=np.uint8).reshape(-1)
    if row_step < width * step or data.size < (height - 1) * row_step + width * step:
        raise BundleError(
            f"{where}: {data.size} data bytes are too few for {height} x {width} points "
            f"(point_step {step}, row_step {row_step})",
            path=path,
        )
    if row_step == width * step:
        buf = data[: n * step]
    else:  # padded rows: keep the first width*point_step bytes of each row
        rows = np.lib.stride_tricks.as_strided(
            data, shape=(height, width * step), strides=(row_step, 1)
        )
        buf = np.ascontiguousarray(rows).reshape(-1)
    dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": step})
    rec = np.frombuffer(np.ascontiguousarray(buf).tobytes(), dtype=dtype, count=n)
    pts = np.column_stack([rec["x"], rec["y"], rec["z"]]).astype(np.float64)
    keep = np.isfinite(pts).all(axis=1)
    if not keep.any():
        raise BundleError(
            f"{where}: empty point cloud (all {n} points are NaN or infinite)", path=path
        )
    points = pts[keep].astype(np.float32)
    intensity: F64 | None = None
    inten_max: float | None = None
    if inten_name is not None:
        raw = rec[inten_name]
        intensity = np.nan_to_num(raw[keep].astype(np.float64), nan=0.0, posinf=0.0, neginf=0.0)
        if raw.dtype.kind in "iu":
            inten_max = float(np.iinfo(raw.dtype).max)
    ptime: F32 | None = None
    if time_name is not None:
        raw = rec[time_name]
        tv = raw[keep].astype(np.float64)
        if raw.dtype.kind in "iu" or np.abs(tv).max(initial=0.0) > 1e15:
            tv = tv * 1e-9  # nanoseconds
        if np.abs(tv).max(initial=0.0) > 1e5:  # absolute ROS time
            tv = tv - _stamp_ns(msg) * 1e-9
        ptime = np.nan_to_num(tv, nan=0.0).astype(np.float32)
    return _Cloud(points=points, intensity=intensity, intensity_max=inten_max, time=ptime)


def _pick_topic(
    topics: dict[str, str],
    kinds: Sequence[str],
    given: str | None,
    label: str,
    option: str,
    src: Path,
    *,
    required: bool,
) -> str | None:
    listing = ", ".join(f"{t} ({m})" for t, m in sorted(topics.items())) or "none"
    if given is not None:
        if given not in topics:
            raise BundleError(f"no topic {given!r} in the bag; topics: {listing}", path=src)
        if topics[given] not in kinds:
            raise BundleError(
                f"topic {given!r} is {topics[given]}, not {kinds[0]}; topics: {listing}", path=src
            )
        return given
    found = [t for t, m in sorted(topics.items()) if m in kinds]
    if len(found) == 1:
        return found[0]
    if not found:
        if not required:
            return None
        raise BundleError(f"no {label} topic ({kinds[0]}) in the bag; topics: {listing}", path=src)
    raise BundleError(
        f"{len(found)} {label} topics ({', '.join(found)})",
        path=src,
        hint=f"choose one with {option}",
    )


def _check_increasing(t_ns: Sequence[int], topic: str, src: Path) -> None:
    arr = np.asarray(t_ns, dtype=np.int64)
    check_increasing(
        arr,
        lambda i: (
            f"{topic}: message {i} header.stamp {arr[i] * 1e-9:.9f} s does not increase "
            f"(previous {arr[i - 1] * 1e-9:.9f} s)"
        ),
        path=src,
        hint="timestamps must be strictly increasing per topic; re-stamp or sort the bag",
    )


@dataclass
class _BagContents:
    """What an import read from a bag: the topics used and their messages, stamps in ROS ns.

    ``odo`` [n, 7] x y z [m] qx qy qz qw (zeros((0, 7)) without odometry) and ``odo_norm`` the
    quaternion norms; ``imu`` rows wx wy wz [rad/s] ax ay az [m/s^2]; ``dropped_nan`` counts
    the non-finite points left out of the kept clouds.
    """

    cloud_topic: str
    odom_topic: str | None
    imu_topic: str | None
    odo_t: list[int]
    odo: F64
    odo_norm: F64
    imu_t: list[int]
    imu: list[tuple[float, ...]]
    cloud_t: list[int]
    clouds: list[_Cloud]
    dropped_nan: int


def _bag_opener() -> Callable[[Path], Any]:
    """rosbags' reader as ``open_bag(src)`` (an opened ``AnyReader``; ROS 2 Humble types).

    Raises :class:`BackendError` when rosbags is not installed; ``open_bag`` raises
    :class:`BundleError` on a bag it cannot read.
    """
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError as exc:
        raise BackendError(
            f"reading ROS bags needs the rosbags package ({exc})", hint="pip install rosbags"
        ) from exc

    def open_bag(src: Path) -> Any:
        try:
            reader = AnyReader([src], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
            reader.open()
        except Exception as exc:  # AnyReaderError, ReaderError, sqlite/yaml errors, ...
            raise BundleError(f"cannot read bag: {exc}", path=src) from exc
        return reader

    return open_bag


def _check_options(src: Path, every: int, max_scans: int | None) -> None:
    """Refuse ``every`` / ``max_scans`` below 1 and a missing ``src``."""
    if every < 1:
        raise BundleError(f"every must be >= 1, got {every}")
    if max_scans is not None and max_scans < 1:
        raise BundleError(f"max_scans must be >= 1, got {max_scans}")
    if not src.exists():
        raise BundleError("bag not found", path=src)


def _refuse_packets(topics: dict[str, str], cloud_topic: str | None, src: Path) -> None:
    """Refuse a bag of raw sensor packets without a PointCloud2 (naming the driver to use)."""
    packets = [(t, m) for t, m in sorted(topics.items()) if m in PACKET_TYPES]
    if packets and cloud_topic is None and not any(m in CLOUD_TYPES for m in topics.values()):
        topic, msgtype = packets[0]
        raise BundleError(
            f"{topic} holds raw {msgtype} packets and the bag has no PointCloud2; scenekit "
            "does not decode sensor packets",
            path=src,
            hint=f"convert them to sensor_msgs/PointCloud2 with {PACKET_TYPES[msgtype]}, "
            "record that topic, and import the new bag",
        )


def _pick_topics(
    topics: dict[str, str],
    cloud_topic: str | None,
    odom_topic: str | None,
    imu_topic: str | None,
    src: Path,
) -> tuple[str, str | None, str | None]:
    """The cloud, odometry (None: none, or ``"none"``) and IMU topics, given or auto-detected."""
    c_topic = _pick_topic(
        topics, CLOUD_TYPES, cloud_topic, "point cloud", "--cloud-topic", src, required=True
    )
    o_topic = (
        None
        if odom_topic == "none"
        else _pick_topic(
            topics, ODOM_TYPES, odom_topic, "odometry", "--odom-topic", src, required=False
        )
    )
    i_topic = _pick_topic(topics, IMU_TYPES, imu_topic, "IMU", "--imu-topic", src, required=False)
    assert c_topic is not None
    return c_topic, o_topic, i_topic


def _messages(reader: Any, topic: str, src: Path) -> Iterator[Any]:
    """The deserialised messages of ``topic``; read errors as :class:`BundleError`."""
    conns = [c for c in reader.connections if c.topic == topic]
    try:
        for conn, _, raw in reader.messages(connections=conns):
            yield reader.deserialize(raw, conn.msgtype)
    except BundleError:
        raise
    except Exception as exc:
        raise BundleError(f"{topic}: cannot read message: {exc}", path=src) from exc


def _read_odometry(reader: Any, topic: str, src: Path) -> tuple[list[int], F64, F64]:
    """Stamps [ns], poses [n, 7] (x y z [m], qx qy qz qw) and quaternion norms of ``topic``.

    Raises :class:`BundleError` on no messages, disordered stamps or a zero/non-finite pose.
    """
    odo_t: list[int] = []  # header.stamp [ns]
    odo: list[tuple[float, ...]] = []
    for msg in _messages(reader, topic, src):
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        odo_t.append(_stamp_ns(msg))
        odo.append((p.x, p.y, p.z, q.x, q.y, q.z, q.w))
    if not odo:
        raise BundleError(f"{topic}: no odometry messages", path=src)
    _check_increasing(odo_t, topic, src)
    odo_arr = np.asarray(odo, dtype=np.float64)
    qn = np.linalg.norm(odo_arr[:, 3:], axis=1)
    if (qn < 1e-6).any() or not np.isfinite(odo_arr).all():
        i = int(np.nonzero((qn < 1e-6) | ~np.isfinite(odo_arr).all(axis=1))[0][0])
        raise BundleError(f"{topic}: message {i} has a zero or non-finite pose", path=src)
    return odo_t, odo_arr, qn


def _read_imu(reader: Any, topic: str, src: Path) -> tuple[list[int], list[tuple[float, ...]]]:
    """Stamps [ns] and rows wx wy wz [rad/s] ax ay az [m/s^2] of ``topic`` (strictly increasing)."""
    imu_t: list[int] = []
    imu: list[tuple[float, ...]] = []
    for msg in _messages(reader, topic, src):
        w, a = msg.angular_velocity, msg.linear_acceleration
        imu_t.append(_stamp_ns(msg))
        imu.append((w.x, w.y, w.z, a.x, a.y, a.z))
    if not imu:
        raise BundleError(f"{topic}: no IMU messages", path=src)
    _check_increasing(imu_t, topic, src)
    return imu_t, imu


def _read_clouds(
    reader: Any, topic: str, src: Path, every: int, max_scans: int | None
) -> tuple[list[int], list[_Cloud], int]:
    """Every ``every``-th cloud of ``topic`` (at most ``max_scans``): stamps [ns], the decoded
    clouds and the number of non-finite points dropped. Raises :class:`BundleError` on none."""
    cloud_t: list[int] = []
    clouds: list[_Cloud] = []
    dropped_nan = 0
    for k, msg in enumerate(_messages(reader, topic, src)):
        if k % every:
            continue
        stamp = _stamp_ns(msg)
        cloud = decode_pointcloud2(
            msg, where=f"{topic}: message {k} at {stamp * 1e-9:.9f} s", path=src
        )
        dropped_nan += int(msg.width) * int(msg.height) - len(cloud.points)
        cloud_t.append(stamp)
        clouds.append(cloud)
        if max_scans is not None and len(clouds) >= max_scans:
            break
    if not clouds:
        raise BundleError(f"{topic}: no point cloud messages", path=src)
    _check_increasing(cloud_t, topic, src)
    return cloud_t, clouds, dropped_nan


def _read_bag(
    reader: Any,
    src: Path,
    topics_given: tuple[str | None, str | None, str | None],
    every: int,
    max_scans: int | None,
) -> _BagContents:
    """Pick the (cloud, odometry, IMU) topics, then read odometry, IMU and clouds, in that order."""
    topics = {name: info.msgtype or "" for name, info in reader.topics.items()}
    _refuse_packets(topics, topics_given[0], src)
    c_topic, o_topic, i_topic = _pick_topics(topics, *topics_given, src)
    odo_t: list[int] = []
    odo_arr = np.zeros((0, 7))
    qn = np.zeros(0)
    if o_topic is not None:
        odo_t, odo_arr, qn = _read_odometry(reader, o_topic, src)
    imu_t: list[int] = []
    imu: list[tuple[float, ...]] = []
    if i_topic is not None:
        imu_t, imu = _read_imu(reader, i_topic, src)
    cloud_t, clouds, dropped_nan = _read_clouds(reader, c_topic, src, every, max_scans)
    return _BagContents(
        c_topic, o_topic, i_topic, odo_t, odo_arr, qn, imu_t, imu, cloud_t, clouds, dropped_nan
    )


def _covered_scans(
    bag: _BagContents, src: Path, notes: list[str]
) -> tuple[list[int], list[_Cloud]]:
    """The scans within the odometry (and IMU) time span, 1 µs of slack: stamps [ns], clouds.

    Raises :class:`BundleError` when none is (the topics' clocks probably differ).
    """
    cloud_t, odo_t, imu_t = bag.cloud_t, bag.odo_t, bag.imu_t
    lo, hi = (odo_t[0], odo_t[-1]) if odo_t else (cloud_t[0], cloud_t[-1])
    if imu_t:
        lo, hi = max(lo, imu_t[0]), min(hi, imu_t[-1])
    covered = [lo - 1000 <= t <= hi + 1000 for t in cloud_t]
    if not any(covered):
        raise BundleError(
            f"no scan of {bag.cloud_topic} ({cloud_t[0] * 1e-9:.3f}..{cloud_t[-1] * 1e-9:.3f} s) lies within the "
            f"odometry/IMU time span {lo * 1e-9:.3f}..{hi * 1e-9:.3f} s",
            path=src,
            hint="the topics are probably stamped by different clocks; pass --odom-topic none to "
            "import the clouds alone (registration-only alignment)",
        )
    if not all(covered):
        notes.append(f"dropped {covered.count(False)} scans outside the odometry/IMU time span")
    kept_t = [t for t, c in zip(cloud_t, covered, strict=True) if c]
    kept = [cl for cl, c in zip(bag.clouds, covered, strict=True) if c]
    return kept_t, kept


def _intensity_scale(clouds: list[_Cloud], notes: list[str]) -> float:
    """One intensity divisor for the whole import (1 when every value is already in 0..1)."""
    scale = 1.0
    inten = [c for c in clouds if c.intensity is not None]
    vmax = max(
        (float(c.intensity.max(initial=0.0)) for c in inten if c.intensity is not None), default=0.0
    )
    if vmax > 1.0:
        imax = [c.intensity_max for c in inten if c.intensity_max is not None]
        scale = max(imax) if imax else vmax
        notes.append(f"intensity divided by {scale:.6g} to lie in 0..1")
    return scale


def _time_origin(bag: _BagContents, cloud_t: list[int]) -> int:
    """The ROS time [ns] every timestamp is made relative to: the first odometry stamp, else
    the first kept cloud's (or the first IMU stamp when earlier)."""
    t0 = bag.odo_t[0] if bag.odo_t else cloud_t[0]
    if bag.imu_t and not bag.odo_t:
        t0 = min(t0, bag.imu_t[0])
    return t0


def _bundle_scans(
    cloud_t: list[int], clouds: list[_Cloud], t0: int, scale: float
) -> list[tuple[float, Scan]]:
    """(time [s] after ``t0``, scan) per kept cloud, intensity divided by ``scale`` into 0..1."""
    return [
        (
            (t - t0) * 1e-9,
            Scan(
                points=c.points,
                intensity=None
                if c.intensity is None
                else np.clip(c.intensity / scale, 0.0, 1.0).astype(np.float32),
                time=c.time,
            ),
        )
        for t, c in zip(cloud_t, clouds, strict=True)
    ]


def _pose_series(bag: _BagContents, t0: int) -> PoseSeries | None:
    """The odometry, times [s] after ``t0`` and unit quaternions (None without odometry)."""
    if not bag.odo_t:
        return None
    return PoseSeries(
        t=(np.asarray(bag.odo_t) - t0) * 1e-9,
        xyz=bag.odo[:, :3],
        quat_xyzw=bag.odo[:, 3:] / bag.odo_norm[:, None],
    )


def _imu_data(bag: _BagContents, t0: int) -> ImuData | None:
    """The IMU samples, times [s] after ``t0`` (None without IMU)."""
    if not bag.imu:
        return None
    imu_arr = np.asarray(bag.imu, dtype=np.float64)
    return ImuData(t=(np.asarray(bag.imu_t) - t0) * 1e-9, gyro=imu_arr[:, :3], accel=imu_arr[:, 3:])


def import_rosbag(
    src: Path,
    out: Path,
    *,
    cloud_topic: str | None = None,
    odom_topic: str | None = None,
    imu_topic: str | None = None,
    max_scans: int | None = None,
    every: int = 1,
    overwrite: bool = False,
    lidar_to_base: Extrinsics | None = None,
    imu_to_base: Extrinsics | None = None,
) -> RosbagImportReport:
    """Convert a ROS 1/2 bag at ``src`` into a scan bundle at ``out``.

    Topics are auto-detected by message type when a bag has exactly one of each kind
    (IMU optional). Keeps every ``every``-th cloud, at most ``max_scans`` of them.
    Raises :class:`BundleError` on unreadable bags, missing/ambiguous topics, empty
    clouds or disordered ``header.stamp``; ``OutputExistsError`` unless ``overwrite``.
    ``lidar_to_base`` / ``imu_to_base`` go to ``bundle.toml`` (identity when None; the
    bag's ``/tf_static`` is not read).
    """
    open_bag = _bag_opener()
    src, out = Path(src), Path(out)
    _check_options(src, every, max_scans)
    reader = open_bag(src)
    try:
        bag = _read_bag(reader, src, (cloud_topic, odom_topic, imu_topic), every, max_scans)
    finally:
        reader.close()

    notes: list[str] = []
    if bag.odom_topic is None:
        notes.append(
            "no odometry: the bundle has no odometry.csv; reconstruct aligns the scans by "
            "registration alone (constant-velocity prediction)"
        )
    cloud_t, clouds = _covered_scans(bag, src, notes)
    if bag.dropped_nan:
        notes.append(f"dropped {bag.dropped_nan} NaN/infinite points")
    scale = _intensity_scale(clouds, notes)
    t0 = _time_origin(bag, cloud_t)
    notes.append(f"timestamps are relative to ROS time {t0 // 10**9}.{t0 % 10**9:09d} s")
    if every > 1:
        notes.append(f"kept every {every}th cloud")
    scans = _bundle_scans(cloud_t, clouds, t0, scale)
    write_bundle(
        out,
        scans,
        _pose_series(bag, t0),
        imu=_imu_data(bag, t0),
        lidar_to_base=lidar_to_base,
        imu_to_base=imu_to_base,
        overwrite=overwrite,
        generator=GENERATOR,
    )
    return RosbagImportReport(
        source=str(src),
        scans=len(scans),
        points=sum(len(s.points) for _, s in scans),
        time_span_s=(cloud_t[-1] - cloud_t[0]) * 1e-9,
        notes=notes,
        cloud_topic=bag.cloud_topic,
        odom_topic=bag.odom_topic or "",
        imu_topic=bag.imu_topic,
        odometry_samples=len(bag.odo_t),
        imu_samples=len(bag.imu_t),
        time_origin_s=t0 * 1e-9,
    )
