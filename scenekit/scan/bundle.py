"""Scan bundles: the documented on-disk input of ``scenekit reconstruct``.

A bundle is a folder (see ``docs/bundle-format.md``)::

    bundle.toml          format name + version, units, capture kind, sensor -> base extrinsics
    scans.csv            index,timestamp,file            (timestamp [s])
    scans/000000.npz     one cloud per scan in the SENSOR frame (NPZ, PLY or PCD)
    odometry.csv         timestamp,x,y,z,qx,qy,qz,qw      (drifting base pose [s], [m]; optional:
                         without it the scans are aligned by registration alone)
    imu.csv              timestamp,wx,wy,wz,ax,ay,az      (optional; [rad/s], [m/s^2])
    ground_truth/        optional: poses.csv, mesh.ply, scene/ (a named scene dir)

``capture`` in ``bundle.toml`` says what recorded the scans (:data:`CAPTURE_KINDS`):
``spinning_lidar`` (the default, also for bundles written before the key existed): sweeps in
the sensor frame with a drifting odometry; ``terrestrial_scanner``: static scans (E57) whose
odometry poses are the registration; ``registered_cloud``: clouds already in one world frame
(LAS/LAZ); ``airborne``: an aerial survey tile (LAS/LAZ). Every kind but ``spinning_lidar``
is pre-registered: ``reconstruct`` takes its poses as they are.

Every reader error is a :class:`BundleError` naming the file (and line / scan).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit.atomic import atomic_dir
from scenekit.confine import confined
from scenekit.errors import OutputExistsError, ScenekitError
from scenekit.tomlfile import load_toml

__all__ = [
    "BUNDLE_FORMAT",
    "BUNDLE_TOML",
    "BUNDLE_VERSION",
    "CAPTURE_KINDS",
    "REGISTERED_KINDS",
    "Bundle",
    "BundleError",
    "Extrinsics",
    "ImuData",
    "PoseSeries",
    "Scan",
    "ScanRecord",
    "check_increasing",
    "read_bundle",
    "read_cloud",
    "read_pose_csv",
    "read_text",
    "write_bundle",
    "write_cloud",
]

F64 = npt.NDArray[np.float64]
F32 = npt.NDArray[np.float32]

BUNDLE_FORMAT = "scenekit-scan-bundle"
BUNDLE_VERSION = 1
BUNDLE_TOML = "bundle.toml"
SCANS_CSV = "scans.csv"
ODOMETRY_CSV = "odometry.csv"
IMU_CSV = "imu.csv"
GT_DIR = "ground_truth"
GT_POSES = "poses.csv"
SCAN_SUFFIXES = (".npz", ".ply", ".pcd", ".bin")
POSE_HEADER = ("timestamp", "x", "y", "z", "qx", "qy", "qz", "qw")
IMU_HEADER = ("timestamp", "wx", "wy", "wz", "ax", "ay", "az")
SCANS_HEADER = ("index", "timestamp", "file")
CAPTURE_KINDS = ("spinning_lidar", "terrestrial_scanner", "registered_cloud", "airborne")
"""Values of ``capture`` in ``bundle.toml`` (default ``spinning_lidar``)."""
REGISTERED_KINDS = frozenset({"terrestrial_scanner", "registered_cloud", "airborne"})
"""Capture kinds whose poses are a registration (no range gate, no pose filter)."""


class BundleError(ScenekitError):
    """A scan bundle is missing a file, or a file is corrupt, empty, NaN-filled or disordered."""


@dataclass(frozen=True)
class Extrinsics:
    """A rigid transform ``p_base = R p_sensor + t`` (sensor -> base)."""

    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation_xyzw: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)

    def matrix(self) -> F64:
        """4x4 homogeneous matrix sensor -> base."""
        from scipy.spatial.transform import Rotation

        out = np.eye(4)
        out[:3, :3] = Rotation.from_quat(self.rotation_xyzw).as_matrix()
        out[:3, 3] = self.translation
        return out


@dataclass(frozen=True)
class ScanRecord:
    """One row of ``scans.csv``."""

    index: int
    timestamp: float  # [s]
    file: str  # relative to the bundle folder (POSIX)


I16 = npt.NDArray[np.int16]


@dataclass
class Scan:
    """One cloud in the sensor frame: ``points`` [m] (N,3), optional ``intensity`` and ``time`` [s].

    ``ring`` and ``azimuth_index`` (optional, NPZ only) give each point's slot in the
    sensor's organised (ring x azimuth) pattern: slots without a point are rays that were
    cast and came back empty (``bundle.toml`` ``[sensor]`` gives beams and azimuth_steps).
    """

    points: F32
    intensity: F32 | None = None
    time: F32 | None = None
    ring: I16 | None = None
    azimuth_index: I16 | None = None


@dataclass
class _Samples:
    """Samples at times ``t`` [s] (N,); ``len`` is N."""

    t: F64

    def __len__(self) -> int:
        return int(self.t.shape[0])


@dataclass
class PoseSeries(_Samples):
    """Timestamped poses: ``t`` [s] (N,), ``xyz`` [m] (N,3), ``quat_xyzw`` (N,4)."""

    xyz: F64
    quat_xyzw: F64

    def matrices(self) -> npt.NDArray[np.float64]:
        """(N,4,4) homogeneous base -> world matrices."""
        from scipy.spatial.transform import Rotation

        out = np.tile(np.eye(4), (len(self), 1, 1))
        out[:, :3, :3] = Rotation.from_quat(self.quat_xyzw).as_matrix()
        out[:, :3, 3] = self.xyz
        return out


@dataclass
class ImuData(_Samples):
    """IMU samples in the IMU frame at ``t`` [s]: ``gyro`` [rad/s] (N,3), ``accel`` specific
    force [m/s^2]."""

    gyro: F64
    accel: F64


@dataclass
class Bundle:
    """A scan bundle in memory (scans are read lazily with :meth:`scan`)."""

    root: Path
    scans: list[ScanRecord]
    odometry: PoseSeries
    lidar_to_base: Extrinsics = field(default_factory=Extrinsics)
    imu_to_base: Extrinsics = field(default_factory=Extrinsics)
    imu: ImuData | None = None
    ground_truth: PoseSeries | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    capture: str = "spinning_lidar"
    """What recorded the scans (:data:`CAPTURE_KINDS`)."""
    has_odometry: bool = True
    """False when the bundle has no ``odometry.csv`` (``odometry`` is then identity poses)."""

    @property
    def registered(self) -> bool:
        """True when the poses are a registration (:data:`REGISTERED_KINDS`)."""
        return self.capture in REGISTERED_KINDS

    def scan(self, i: int) -> Scan:
        """Read scan number ``i`` (position in :attr:`scans`) and validate it."""
        rec = self.scans[i]
        path = confined(self.root, rec.file)
        if path is None:  # a symlink out of the bundle (scans.csv paths are checked lexically)
            raise BundleError(
                f"scan {rec.index}: {rec.file} leads outside the bundle (a symlink?)",
                path=self.root / SCANS_CSV,
                hint="copy the scan file into the bundle instead of linking it",
            )
        return read_cloud(path, scan_index=rec.index)

    @property
    def gt_dir(self) -> Path:
        """The ``ground_truth/`` folder (may not exist)."""
        return self.root / GT_DIR


# ---------------------------------------------------------------------------- clouds


def _check_cloud(points: npt.NDArray[Any], path: Path, scan_index: int | None) -> F32:
    where = f" (scan {scan_index})" if scan_index is not None else ""
    arr = np.asarray(points)
    if arr.dtype.kind not in "fiub":
        raise BundleError(f"points must be numbers, not {arr.dtype}{where}", path=path)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise BundleError(f"points must be an (N,3) array, got shape {arr.shape}{where}", path=path)
    if arr.shape[0] == 0:
        raise BundleError(
            f"empty point cloud{where}", path=path, hint="drop the scan from scans.csv"
        )
    arr = arr.astype(np.float32)
    finite = np.isfinite(arr).all(axis=1)
    if not finite.any():
        raise BundleError(f"every point is NaN or infinite{where}", path=path)
    if not finite.all():
        raise BundleError(
            f"{int((~finite).sum())} of {arr.shape[0]} points are NaN or infinite{where}",
            path=path,
            hint="remove invalid returns before writing the bundle",
        )
    return arr


MAX_NPZ_BYTES = 4 * 2**30
"""Largest uncompressed NPZ scan we inflate [bytes] (a real sweep is a few MiB)."""
MAX_NPZ_RATIO = 200
"""Largest uncompressed/compressed ratio; float point clouds compress less than 3x."""


def _check_npz_size(path: Path, where: str) -> None:
    """Refuse an NPZ whose members would inflate far beyond the file (a zip bomb)."""
    import zipfile

    try:
        with zipfile.ZipFile(path) as zf:
            total = sum(info.file_size for info in zf.infolist())
    except (zipfile.BadZipFile, OSError) as exc:
        raise BundleError(f"corrupt NPZ{where}: {exc}", path=path) from None
    size = max(path.stat().st_size, 1)
    if total > MAX_NPZ_BYTES or total > MAX_NPZ_RATIO * size + 2**20:
        raise BundleError(
            f"NPZ{where} would inflate to {total / 2**20:.0f} MiB from {size / 2**20:.1f} MiB "
            f"(more than {MAX_NPZ_RATIO}x or {MAX_NPZ_BYTES // 2**30} GiB): corrupt or hostile",
            path=path,
            hint="re-export the scan; scenekit scan clouds are stored with np.savez_compressed",
        )


def read_cloud(path: Path, *, scan_index: int | None = None) -> Scan:
    """Read one sensor-frame cloud: NPZ (``points``, ``intensity``, ``time``, ``ring``,
    ``azimuth_index``), PLY, PCD or KITTI ``.bin``."""
    path = Path(path)
    where = f" (scan {scan_index})" if scan_index is not None else ""
    try:
        found = path.is_file()
    except OSError as exc:  # a name longer than the OS allows
        raise BundleError(f"cannot open scan file{where}: {exc.strerror}", path=path) from None
    if not found:
        raise BundleError(f"scan file not found{where}", path=path)
    suffix = path.suffix.lower()
    intensity: npt.NDArray[Any] | None = None
    ptime: npt.NDArray[Any] | None = None
    slots: dict[str, npt.NDArray[Any]] = {}
    if suffix == ".npz":
        _check_npz_size(path, where)
        try:
            with np.load(path, allow_pickle=False) as data:
                if "points" not in data.files:
                    raise BundleError(
                        f"NPZ has no 'points' array{where} (has {sorted(data.files)})", path=path
                    )
                points = np.asarray(data["points"])
                intensity = np.asarray(data["intensity"]) if "intensity" in data.files else None
                ptime = np.asarray(data["time"]) if "time" in data.files else None
                for key in ("ring", "azimuth_index"):
                    if key in data.files:
                        slots[key] = np.asarray(data[key])
        except BundleError:
            raise
        except Exception as exc:  # zipfile.BadZipFile, ValueError, OSError, ...
            raise BundleError(f"corrupt NPZ{where}: {exc}", path=path) from exc
    elif suffix == ".bin":  # KITTI Velodyne: float32 x, y, z, reflectance per point
        size = path.stat().st_size
        if size == 0:
            raise BundleError(f"empty point cloud{where}", path=path)
        if size % 16:
            raise BundleError(
                f"KITTI .bin size {size} is not a multiple of 16 bytes (x, y, z, i float32){where}",
                path=path,
            )
        raw = np.fromfile(path, dtype="<f4").reshape(-1, 4)
        points, intensity = raw[:, :3], raw[:, 3]
    elif suffix in (".ply", ".pcd"):
        from scenekit.o3d import import_open3d

        o3d = import_open3d()
        if path.stat().st_size == 0:
            raise BundleError(f"empty file{where}", path=path)
        try:
            cloud = o3d.t.io.read_point_cloud(str(path), remove_nan_points=False)
        except Exception as exc:  # pragma: no cover - Open3D mostly warns instead
            raise BundleError(f"cannot read point cloud{where}: {exc}", path=path) from exc
        if "positions" not in cloud.point:
            raise BundleError(f"unreadable or empty point cloud{where}", path=path)
        points = cloud.point["positions"].numpy()
        for key in ("intensity", "intensities", "scalar_intensity"):
            if key in cloud.point:
                intensity = cloud.point[key].numpy().reshape(-1)
                break
        for key in ("time", "t", "timestamp"):
            if key in cloud.point:
                ptime = cloud.point[key].numpy().reshape(-1)
                break
    else:
        raise BundleError(
            f"unsupported scan format {suffix!r}{where}",
            path=path,
            hint="use .npz, .ply, .pcd or KITTI .bin",
        )
    pts = _check_cloud(points, path, scan_index)
    n = pts.shape[0]
    extras: list[F32 | None] = []
    for name, arr in (("intensity", intensity), ("time", ptime)):
        if arr is None:
            extras.append(None)
            continue
        if np.asarray(arr).dtype.kind not in "fiub":
            raise BundleError(
                f"{name} must be numbers, not {np.asarray(arr).dtype}{where}", path=path
            )
        arr = np.asarray(arr, dtype=np.float32).reshape(-1)
        if arr.shape[0] != n:
            raise BundleError(f"{name} has {arr.shape[0]} values for {n} points{where}", path=path)
        if not np.isfinite(arr).all():
            raise BundleError(f"{name} has NaN or infinite values{where}", path=path)
        extras.append(arr)
    index: list[I16 | None] = []
    for name in ("ring", "azimuth_index"):
        if name not in slots:
            index.append(None)
            continue
        slot = slots[name].reshape(-1)
        if slot.shape[0] != n:
            raise BundleError(f"{name} has {slot.shape[0]} values for {n} points{where}", path=path)
        if slot.dtype.kind not in "iu" or (slot.size and (slot.min() < 0 or slot.max() > 32767)):
            raise BundleError(
                f"{name} must hold integers in 0..32767 (got {slot.dtype}){where}", path=path
            )
        index.append(slot.astype(np.int16))
    return Scan(
        points=pts, intensity=extras[0], time=extras[1], ring=index[0], azimuth_index=index[1]
    )


def write_cloud(path: Path, scan: Scan, *, dtype: str = "float32") -> None:
    """Write a cloud as NPZ (``dtype`` float32 or float16 positions), PLY/PCD or KITTI ``.bin`` (float32)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".bin":
        inten = scan.intensity if scan.intensity is not None else np.zeros(len(scan.points))
        raw = np.column_stack([scan.points, inten]).astype("<f4")
        path.write_bytes(raw.tobytes())
        return
    if suffix == ".npz":
        arrays: dict[str, npt.NDArray[Any]] = {"points": scan.points.astype(dtype)}
        if scan.intensity is not None:
            arrays["intensity"] = scan.intensity.astype(np.float16)
        if scan.time is not None:
            arrays["time"] = scan.time.astype(np.float32)
        if scan.ring is not None:
            arrays["ring"] = scan.ring.astype(np.int16)
        if scan.azimuth_index is not None:
            arrays["azimuth_index"] = scan.azimuth_index.astype(np.int16)
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)  # type: ignore[arg-type]
        path.write_bytes(buf.getvalue())
        return
    from scenekit.o3d import import_open3d

    o3d = import_open3d()
    cloud = o3d.t.geometry.PointCloud()
    cloud.point["positions"] = o3d.core.Tensor(scan.points.astype(np.float32))
    if scan.intensity is not None:
        cloud.point["intensity"] = o3d.core.Tensor(scan.intensity.astype(np.float32).reshape(-1, 1))
    if scan.time is not None:
        cloud.point["time"] = o3d.core.Tensor(scan.time.astype(np.float32).reshape(-1, 1))
    if not o3d.t.io.write_point_cloud(str(path), cloud, write_ascii=False):
        raise BundleError("cannot write point cloud", path=path)


# ---------------------------------------------------------------------------- CSV


def read_text(path: Path) -> str:
    """The UTF-8 text of a bundle or importer input file; a :class:`BundleError` when it is
    missing or not UTF-8."""
    if not path.is_file():
        raise BundleError("file not found", path=path)
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise BundleError(f"not UTF-8 text: {exc}", path=path) from exc


def check_increasing(
    t: npt.ArrayLike,
    message: Callable[[int], str],
    *,
    path: Path,
    hint: str,
    lines: Sequence[int] | None = None,
) -> None:
    """Raise a :class:`BundleError` unless ``t`` strictly increases.

    At the first sample ``i`` not above sample ``i - 1`` the error says ``message(i)``, names
    ``path`` (and ``lines[i]`` when given) and gives ``hint``.
    """
    bad = np.nonzero(np.diff(np.asarray(t)) <= 0)[0]
    if bad.size:
        i = int(bad[0]) + 1
        raise BundleError(
            message(i), path=path, line=None if lines is None else lines[i], hint=hint
        )


def _read_csv(path: Path, header: Sequence[str]) -> tuple[list[str], list[tuple[int, list[str]]]]:
    text = read_text(path)
    rows = [
        (i + 1, [c.strip() for c in row])
        for i, row in enumerate(csv.reader(io.StringIO(text)))
        if row and not row[0].lstrip().startswith("#")
    ]
    if not rows:
        raise BundleError("empty file", path=path, hint=f"expected a header {','.join(header)}")
    got = rows[0][1]
    missing = [h for h in header if h not in got]
    if missing:
        raise BundleError(
            f"header lacks column(s) {', '.join(missing)}",
            path=path,
            line=rows[0][0],
            hint=f"expected {','.join(header)}",
        )
    if len(rows) == 1:
        raise BundleError("no data rows", path=path)
    return got, rows[1:]


def _check_fields(row: Sequence[str], header: Sequence[str], path: Path, line: int) -> None:
    """Raise a :class:`BundleError` when a CSV ``row`` has fewer fields than the ``header``."""
    if len(row) < len(header):
        raise BundleError(f"expected {len(header)} fields, got {len(row)}", path=path, line=line)


def _numeric_table(path: Path, header: Sequence[str]) -> F64:
    got, rows = _read_csv(path, header)
    cols = [got.index(h) for h in header]
    out = np.empty((len(rows), len(header)))
    for r, (line, row) in enumerate(rows):
        _check_fields(row, got, path, line)
        for c, col in enumerate(cols):
            try:
                value = float(row[col])
            except ValueError:
                raise BundleError(
                    f"{header[c]} is not a number: {row[col]!r}", path=path, line=line
                ) from None
            if not math.isfinite(value):
                raise BundleError(f"{header[c]} is {row[col]}", path=path, line=line)
            out[r, c] = value
    t = out[:, 0]
    check_increasing(
        t,
        lambda i: f"timestamp {t[i]:.9g} does not increase (previous {t[i - 1]:.9g})",
        path=path,
        hint="rows must be sorted by strictly increasing time",
        lines=[line for line, _ in rows],
    )
    return out


def read_pose_csv(path: Path) -> PoseSeries:
    """Read ``timestamp,x,y,z,qx,qy,qz,qw`` rows (quaternions are normalised; zero ones rejected)."""
    table = _numeric_table(path, POSE_HEADER)
    quat = table[:, 4:8]
    norm = np.linalg.norm(quat, axis=1)
    bad = np.nonzero(norm < 1e-6)[0]
    if bad.size:
        raise BundleError("quaternion has zero length", path=path, line=int(bad[0]) + 2)
    return PoseSeries(t=table[:, 0], xyz=table[:, 1:4], quat_xyzw=quat / norm[:, None])


def read_imu_csv(path: Path) -> ImuData:
    """Read ``timestamp,wx,wy,wz,ax,ay,az`` rows ([s], [rad/s], [m/s^2])."""
    table = _numeric_table(path, IMU_HEADER)
    return ImuData(t=table[:, 0], gyro=table[:, 1:4], accel=table[:, 4:7])


def _read_scans_csv(root: Path) -> list[ScanRecord]:
    path = root / SCANS_CSV
    got, rows = _read_csv(path, SCANS_HEADER)
    ci, ct, cf = (got.index(h) for h in SCANS_HEADER)
    records: list[ScanRecord] = []
    for line, row in rows:
        _check_fields(row, got, path, line)
        try:
            index = int(row[ci])
            stamp = float(row[ct])
        except ValueError:
            raise BundleError(
                f"index/timestamp not numeric: {row[ci]!r}, {row[ct]!r}", path=path, line=line
            ) from None
        if not math.isfinite(stamp):
            raise BundleError(f"timestamp of scan {index} is {row[ct]}", path=path, line=line)
        rel = Path(row[cf])
        if rel.is_absolute() or ".." in rel.parts:
            raise BundleError(
                f"scan {index}: file {row[cf]!r} must be relative and inside the bundle",
                path=path,
                line=line,
            )
        if rel.suffix.lower() not in SCAN_SUFFIXES:
            raise BundleError(
                f"scan {index}: unsupported file type {rel.suffix!r}",
                path=path,
                line=line,
                hint="use .npz, .ply, .pcd or KITTI .bin",
            )
        records.append(ScanRecord(index=index, timestamp=stamp, file=rel.as_posix()))
    stamps = np.array([r.timestamp for r in records])
    check_increasing(
        stamps,
        lambda i: (
            f"scan {records[i].index} timestamp {stamps[i]:.9g} does not increase "
            f"(scan {records[i - 1].index} is at {stamps[i - 1]:.9g})"
        ),
        path=path,
        hint="scans must be listed in strictly increasing time",
        lines=[line for line, _ in rows],
    )
    seen: set[int] = set()
    for (line, _), rec in zip(rows, records, strict=True):
        if rec.index in seen:
            raise BundleError(f"duplicate scan index {rec.index}", path=path, line=line)
        seen.add(rec.index)
    return records


def _extrinsics(doc: dict[str, Any], key: str, path: Path) -> Extrinsics:
    table = doc.get("extrinsics", {})
    if not isinstance(table, dict):
        raise BundleError("[extrinsics] must be a table of sensor tables", path=path)
    section = table.get(key)
    if section is None:
        return Extrinsics()
    if not isinstance(section, dict):
        raise BundleError(
            f"[extrinsics.{key}] must be a table (translation = [x, y, z], rotation_xyzw = [...])",
            path=path,
        )
    try:
        t = tuple(float(x) for x in section.get("translation", (0.0, 0.0, 0.0)))
        q = tuple(float(x) for x in section.get("rotation_xyzw", (0.0, 0.0, 0.0, 1.0)))
    except (TypeError, ValueError, OverflowError) as exc:
        raise BundleError(f"[extrinsics.{key}] is not numeric: {exc}", path=path) from None
    if len(t) != 3 or len(q) != 4 or not all(map(math.isfinite, t + q)):
        raise BundleError(
            f"[extrinsics.{key}] needs translation = [x, y, z] and rotation_xyzw = [qx, qy, qz, qw]",
            path=path,
        )
    n = math.sqrt(sum(c * c for c in q))
    if n < 1e-6:
        raise BundleError(f"[extrinsics.{key}] rotation_xyzw has zero length", path=path)
    return Extrinsics(
        translation=(t[0], t[1], t[2]), rotation_xyzw=(q[0] / n, q[1] / n, q[2] / n, q[3] / n)
    )


def read_bundle(root: Path) -> Bundle:
    """Open and validate a bundle folder (CSV files fully, clouds when read with ``scan()``)."""
    root = Path(root)
    if not root.is_dir():
        raise BundleError("scan bundle folder not found", path=root)
    toml_path = root / BUNDLE_TOML
    if not toml_path.is_file():
        raise BundleError(
            f"not a scan bundle: no {BUNDLE_TOML}", path=root, hint="see docs/bundle-format.md"
        )
    doc = load_toml(toml_path, BUNDLE_TOML, BundleError)
    if doc.get("format") != BUNDLE_FORMAT:
        raise BundleError(
            f"format must be {BUNDLE_FORMAT!r}, got {doc.get('format')!r}", path=toml_path
        )
    version = doc.get("version")
    if version != BUNDLE_VERSION:
        raise BundleError(
            f"unsupported bundle version {version!r}",
            path=toml_path,
            hint=f"this scenekit reads version {BUNDLE_VERSION}",
        )
    units = doc.get("units", "m")
    if units != "m":
        raise BundleError(f"units must be 'm', got {units!r}", path=toml_path)
    capture = doc.get("capture", "spinning_lidar")
    if capture not in CAPTURE_KINDS:
        raise BundleError(
            f"unknown capture {capture!r}",
            path=toml_path,
            hint=f"use one of {', '.join(CAPTURE_KINDS)}",
        )
    scans = _read_scans_csv(root)
    has_odometry = (root / ODOMETRY_CSV).is_file()
    if has_odometry:
        odometry = read_pose_csv(root / ODOMETRY_CSV)
    else:  # registration alone: identity poses at the scan times stand in
        t_scans = np.array([r.timestamp for r in scans], dtype=np.float64)
        odometry = PoseSeries(
            t=t_scans,
            xyz=np.zeros((len(scans), 3)),
            quat_xyzw=np.tile([0.0, 0.0, 0.0, 1.0], (len(scans), 1)),
        )
    imu = read_imu_csv(root / IMU_CSV) if (root / IMU_CSV).is_file() else None
    gt_poses = root / GT_DIR / GT_POSES
    gt = read_pose_csv(gt_poses) if gt_poses.is_file() else None
    if gt is not None and len(gt) != len(scans):
        raise BundleError(f"{len(gt)} ground-truth poses for {len(scans)} scans", path=gt_poses)
    first, last = scans[0].timestamp, scans[-1].timestamp
    series = (
        ("odometry", odometry.t if has_odometry else None),
        ("imu", None if imu is None else imu.t),
    )
    for name, series_t in series:
        if series_t is None:
            continue
        if series_t[0] > first + 1e-6 or series_t[-1] < last - 1e-6:
            raise BundleError(
                f"{name} covers {series_t[0]:.6g}..{series_t[-1]:.6g} s but scans span "
                f"{first:.6g}..{last:.6g} s",
                path=root / (ODOMETRY_CSV if name == "odometry" else IMU_CSV),
                hint="every scan needs odometry/IMU samples around its time",
            )
    return Bundle(
        root=root,
        scans=scans,
        odometry=odometry,
        lidar_to_base=_extrinsics(doc, "lidar", toml_path),
        imu_to_base=_extrinsics(doc, "imu", toml_path),
        imu=imu,
        ground_truth=gt,
        meta=doc,
        capture=str(capture),
        has_odometry=has_odometry,
    )


# ---------------------------------------------------------------------------- writer


def _fmt(x: float) -> str:
    return f"{x:.9g}"


def pose_csv_text(series: PoseSeries) -> str:
    """``odometry.csv`` / ``poses.csv`` text."""
    lines = [",".join(POSE_HEADER)]
    for t, p, q in zip(series.t, series.xyz, series.quat_xyzw, strict=True):
        lines.append(",".join(_fmt(float(v)) for v in (t, *p, *q)))
    return "\n".join(lines) + "\n"


def imu_csv_text(imu: ImuData) -> str:
    """``imu.csv`` text."""
    lines = [",".join(IMU_HEADER)]
    for t, w, a in zip(imu.t, imu.gyro, imu.accel, strict=True):
        lines.append(",".join(_fmt(float(v)) for v in (t, *w, *a)))
    return "\n".join(lines) + "\n"


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def bundle_toml_text(
    lidar_to_base: Extrinsics,
    imu_to_base: Extrinsics,
    sensor: dict[str, Any] | None = None,
    generator: str = "",
    capture: str | None = None,
    georeference: dict[str, Any] | None = None,
) -> str:
    """The ``bundle.toml`` text (``capture`` and ``[georeference]`` only when given)."""
    out = [
        f"format = {_toml_value(BUNDLE_FORMAT)}",
        f"version = {BUNDLE_VERSION}",
        'units = "m"',
        f"generator = {_toml_value(generator)}",
    ]
    if capture is not None:
        if capture not in CAPTURE_KINDS:
            raise BundleError(
                f"unknown capture {capture!r}", hint=f"use one of {', '.join(CAPTURE_KINDS)}"
            )
        out.append(f"capture = {_toml_value(capture)}")
    out.append("")
    for title, table in (("sensor", sensor), ("georeference", georeference)):
        if table:
            out.append(f"[{title}]")
            out += [f"{k} = {_toml_value(v)}" for k, v in table.items() if v is not None]
            out.append("")
    for key, ext in (("lidar", lidar_to_base), ("imu", imu_to_base)):
        out.append(f"[extrinsics.{key}]")
        out.append(f"translation = {_toml_value(list(ext.translation))}")
        out.append(f"rotation_xyzw = {_toml_value(list(ext.rotation_xyzw))}")
        out.append("")
    return "\n".join(out)


def write_bundle(
    out: Path,
    scans: Sequence[tuple[float, Scan]],
    odometry: PoseSeries | None,
    *,
    imu: ImuData | None = None,
    lidar_to_base: Extrinsics | None = None,
    imu_to_base: Extrinsics | None = None,
    ground_truth: PoseSeries | None = None,
    sensor: dict[str, Any] | None = None,
    scan_format: str = "npz",
    dtype: str = "float32",
    extra: Callable[[Path], None] | None = None,
    overwrite: bool = False,
    generator: str = "",
    capture: str | None = None,
    georeference: dict[str, Any] | None = None,
) -> None:
    """Write a bundle into ``out`` as a whole (staged folder, then one rename).

    ``scans`` are (timestamp [s], cloud in the sensor frame); ``odometry`` None writes no
    ``odometry.csv`` (registration alone). ``capture`` (:data:`CAPTURE_KINDS`) and
    ``georeference`` (CRS, world origin) go to ``bundle.toml``. ``extra(stage)`` may add
    files (e.g. ``ground_truth/mesh.ply``) to the staged folder before it is published.
    """
    out = Path(out)
    if out.exists() and any(out.iterdir()):
        if not (out / BUNDLE_TOML).is_file():
            raise OutputExistsError(f"{out} is a non-empty folder that is not a scan bundle")
        if not overwrite:
            raise OutputExistsError(f"{out} already exists", hint="pass --force to replace it")
    if scan_format not in ("npz", "ply", "pcd", "bin"):
        raise BundleError(f"unsupported scan format {scan_format!r}", hint="npz, ply, pcd or bin")
    with atomic_dir(out) as stage:
        (stage / "scans").mkdir()
        rows = [",".join(SCANS_HEADER)]
        for i, (stamp, scan) in enumerate(scans):
            rel = f"scans/{i:06d}.{scan_format}"
            write_cloud(stage / rel, scan, dtype=dtype)
            rows.append(f"{i},{_fmt(stamp)},{rel}")
        (stage / SCANS_CSV).write_text("\n".join(rows) + "\n", encoding="utf-8")
        if odometry is not None:
            (stage / ODOMETRY_CSV).write_text(pose_csv_text(odometry), encoding="utf-8")
        if imu is not None:
            (stage / IMU_CSV).write_text(imu_csv_text(imu), encoding="utf-8")
        if ground_truth is not None:
            (stage / GT_DIR).mkdir(exist_ok=True)
            (stage / GT_DIR / GT_POSES).write_text(pose_csv_text(ground_truth), encoding="utf-8")
        (stage / BUNDLE_TOML).write_text(
            bundle_toml_text(
                lidar_to_base or Extrinsics(),
                imu_to_base or Extrinsics(),
                sensor,
                generator,
                capture=capture,
                georeference=georeference,
            ),
            encoding="utf-8",
        )
        if extra is not None:
            extra(stage)
