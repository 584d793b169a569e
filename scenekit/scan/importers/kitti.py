"""Import a KITTI odometry sequence (``velodyne/*.bin`` + ``poses.txt``) as a scan bundle.

Layout (``sequence_dir``): ``velodyne/NNNNNN.bin`` (float32 ``x y z reflectance``),
``poses.txt`` (one line per scan, 12 numbers: the 3x4 row-major pose of camera 0 in the
frame of camera 0 at scan 0), optional ``calib.txt`` (the ``Tr:`` line: the 3x4
velodyne -> camera-0 transform, ``p_cam = Tr p_velo``) and optional ``times.txt``
(one time stamp [s] per scan; else 0.1 s steps, the Velodyne's 10 Hz).

Convention: the bundle's odometry is the LiDAR pose in the LiDAR frame of scan 0 (x
forward, y left, **z up**, as the bundle requires), ``T_i = Tr^-1 P_i Tr`` with ``P_i``
the camera-0 pose from ``poses.txt`` (the SemanticKITTI convention). Without ``calib.txt``
the poses are taken as LiDAR poses already (``Tr`` = identity) and a note says so.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from scenekit.scan.bundle import BundleError, Scan, read_text
from scenekit.scan.importers._common import (
    F64,
    check_increasing,
    make_scan,
    poses_from_matrices,
    write_import,
)
from scenekit.scan.importers.report import ImportReport

__all__ = ["import_kitti", "lidar_poses", "read_calib_tr", "read_kitti_bin", "read_poses_txt"]

KITTI_PERIOD_S = 0.1


def _numbers(path: Path, line_no: int, text: str, count: int) -> F64:
    try:
        vals = np.array([float(v) for v in text.split()], dtype=np.float64)
    except ValueError:
        raise BundleError(f"not numeric: {text.strip()[:60]!r}", path=path, line=line_no) from None
    if vals.shape[0] != count:
        raise BundleError(f"expected {count} numbers, got {vals.shape[0]}", path=path, line=line_no)
    if not np.isfinite(vals).all():
        raise BundleError("NaN or infinite value", path=path, line=line_no)
    return vals


def _lines(path: Path) -> list[tuple[int, str]]:
    rows = [(i + 1, ln) for i, ln in enumerate(read_text(path).splitlines()) if ln.strip()]
    if not rows:
        raise BundleError("empty file", path=path)
    return rows


def _to4x4(vals: F64) -> F64:
    mat = np.eye(4)
    mat[:3, :4] = vals.reshape(3, 4)
    return mat


def read_poses_txt(path: Path) -> F64:
    """``poses.txt`` -> (N,4,4) camera-0 poses (12 numbers a line, 3x4 row-major)."""
    return np.stack([_to4x4(_numbers(path, n, ln, 12)) for n, ln in _lines(path)])


def read_calib_tr(path: Path) -> F64:
    """The 4x4 velodyne -> camera-0 transform from ``calib.txt`` (``Tr:`` or ``Tr_velo_to_cam:``)."""
    for n, ln in _lines(path):
        key, _, rest = ln.partition(":")
        if key.strip() in ("Tr", "Tr_velo_to_cam"):
            tr = _to4x4(_numbers(path, n, rest, 12))
            if abs(np.linalg.det(tr[:3, :3]) - 1.0) > 1e-3:
                raise BundleError("Tr is not a rotation + translation", path=path, line=n)
            return tr
    raise BundleError("no 'Tr:' line (velodyne -> camera 0)", path=path)


def read_times_txt(path: Path) -> F64:
    """``times.txt`` -> (N,) time stamps [s], strictly increasing."""
    t = np.array([_numbers(path, n, ln, 1)[0] for n, ln in _lines(path)])
    check_increasing(t, path)
    return t


def lidar_poses(cam_poses: F64, tr: F64) -> F64:
    """Camera-0 poses (N,4,4) -> LiDAR poses in the LiDAR frame of scan 0: ``Tr^-1 P_i Tr``."""
    tr_inv = np.linalg.inv(tr)
    out: F64 = tr_inv[None] @ cam_poses @ tr[None]
    return out


def read_kitti_bin(path: Path) -> tuple[F64, F64]:
    """One ``.bin`` scan -> (N,3) points [m] in the LiDAR frame and (N,) reflectance 0..1."""
    size = path.stat().st_size
    if size == 0:
        raise BundleError("empty scan file", path=path)
    if size % 16:
        raise BundleError(f"size {size} is not a multiple of 16 bytes (x y z i float32)", path=path)
    raw = np.fromfile(path, dtype="<f4").reshape(-1, 4).astype(np.float64)
    return raw[:, :3], raw[:, 3]


def import_kitti(
    sequence_dir: Path,
    out: Path,
    *,
    max_scans: int | None = None,
    every: int = 1,
    max_points: int | None = None,
    overwrite: bool = False,
) -> ImportReport:
    """Convert a KITTI odometry sequence folder into the bundle folder ``out``.

    ``every`` keeps every n-th scan, ``max_scans`` caps the number kept, ``max_points``
    the points per scan.
    """
    seq = Path(sequence_dir)
    if not seq.is_dir():
        raise BundleError("KITTI sequence folder not found", path=seq)
    if every < 1:
        raise BundleError(f"every must be >= 1, got {every}")
    if max_scans is not None and max_scans < 1:
        raise BundleError(f"max_scans must be >= 1, got {max_scans}")
    vel = seq / "velodyne"
    bins = sorted(vel.glob("*.bin")) if vel.is_dir() else []
    if not bins:
        raise BundleError("no velodyne/*.bin scans", path=seq)
    notes: list[str] = []
    poses_path = seq / "poses.txt"
    if not poses_path.is_file():
        raise BundleError(
            "poses.txt not found",
            path=seq,
            hint="copy dataset/poses/<seq>.txt to <seq>/poses.txt (test sequences have no poses)",
        )
    cam = read_poses_txt(poses_path)
    if cam.shape[0] != len(bins):
        raise BundleError(f"{cam.shape[0]} poses for {len(bins)} velodyne scans", path=poses_path)
    calib = seq / "calib.txt"
    if calib.is_file():
        tr = read_calib_tr(calib)
        notes.append("poses converted to the LiDAR frame: T = Tr^-1 P Tr (calib.txt)")
    else:
        tr = np.eye(4)
        notes.append("no calib.txt: poses.txt taken as LiDAR poses (Tr = identity)")
    mats = lidar_poses(cam, tr)
    times_path = seq / "times.txt"
    if times_path.is_file():
        t_all = read_times_txt(times_path)
        if t_all.shape[0] != len(bins):
            raise BundleError(
                f"{t_all.shape[0]} time stamps for {len(bins)} velodyne scans", path=times_path
            )
    else:
        t_all = np.arange(len(bins), dtype=np.float64) * KITTI_PERIOD_S
        notes.append(f"no times.txt: scans {KITTI_PERIOD_S} s apart")
    keep = list(range(0, len(bins), every))[:max_scans]
    scans: list[tuple[float, Scan]] = []
    for i in keep:
        pts, refl = read_kitti_bin(bins[i])
        scans.append(
            (
                float(t_all[i]),
                make_scan(
                    pts, refl, path=bins[i], what=f"scan {i}", max_points=max_points, notes=notes
                ),
            )
        )
    t = t_all[keep]
    odometry = poses_from_matrices(t, mats[keep])
    return write_import(
        out,
        scans,
        odometry,
        source=str(seq),
        notes=notes,
        sensor={"type": "spinning_lidar", "source_format": "kitti"},
        generator=f"scenekit import kitti {seq.name}",
        overwrite=overwrite,
    )
