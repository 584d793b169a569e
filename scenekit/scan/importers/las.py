"""Import LAS/LAZ point clouds (already registered, world coordinates) as a scan bundle.

Each file (or tile) becomes one scan with an **identity** odometry pose: its points stay in
world coordinates, i.e. the bundle's sensor frame is the world frame, and the
reconstruction starts from the correct (registration) poses. x/y/z are read with the
file's scale and offset applied (laspy does this). Projected coordinates (UTM: millions of
metres) do not fit float32 at millimetre precision, so by default every file is shifted by
one common ``origin`` (the first file's minimum corner, rounded down to 100 m); the origin
is recorded in ``bundle.toml`` (``[sensor] world_origin_m``) and in the report notes.
Intensity is divided by ``intensity_max`` (65535 by default, ``None``: the file's maximum).
Files are placed ``scan_period_s`` apart in time (static scans have no motion time). LAZ
needs the ``lazrs`` (or ``laszip``) backend.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from scenekit.scan.bundle import BundleError, PoseSeries, Scan, write_bundle
from scenekit.scan.importers._common import F64, make_scan
from scenekit.scan.importers.report import ImportReport

__all__ = ["import_las", "read_las"]


def read_las(path: Path) -> tuple[F64, F64 | None]:
    """Read one LAS/LAZ file: (N,3) world coordinates [m] (scale/offset applied) and raw intensity."""
    import laspy

    path = Path(path)
    if not path.is_file():
        raise BundleError("LAS/LAZ file not found", path=path)
    if path.stat().st_size == 0:
        raise BundleError("empty LAS/LAZ file", path=path)
    try:
        las = laspy.read(str(path))
    except Exception as exc:  # laspy.LaspyException, OSError, backend errors
        hint = "pip install lazrs for LAZ support" if "backend" in str(exc).lower() else None
        raise BundleError(f"cannot read LAS/LAZ: {exc}", path=path, hint=hint) from exc
    pts = np.column_stack(
        [np.asarray(las.x, dtype=np.float64), np.asarray(las.y), np.asarray(las.z)]
    ).astype(np.float64)
    if pts.shape[0] == 0:
        raise BundleError("LAS/LAZ file has no points", path=path)
    names = set(las.point_format.dimension_names)
    inten = np.asarray(las.intensity, dtype=np.float64) if "intensity" in names else None
    return pts, inten


def import_las(
    srcs: Sequence[Path],
    out: Path,
    *,
    overwrite: bool = False,
    max_points: int | None = None,
    intensity_max: float | None = 65535.0,
    recenter: bool = True,
    scan_period_s: float = 1.0,
) -> ImportReport:
    """Convert LAS/LAZ files (one scan each, in the given order) into the bundle folder ``out``.

    ``max_points`` caps points per file; ``intensity_max`` maps raw intensity to 0..1 (None:
    each file's maximum); ``recenter`` subtracts a common origin [m] (see the module doc);
    scans are ``scan_period_s`` [s] apart.
    """
    paths = [Path(p) for p in srcs]
    if not paths:
        raise BundleError("no LAS/LAZ files given")
    if not (math.isfinite(scan_period_s) and scan_period_s > 0):
        raise BundleError(f"scan_period_s must be > 0, got {scan_period_s}")
    if intensity_max is not None and not intensity_max > 0:
        raise BundleError(f"intensity_max must be > 0, got {intensity_max}")
    notes: list[str] = []
    origin = np.zeros(3)
    scans: list[tuple[float, Scan]] = []
    for i, path in enumerate(paths):
        pts, raw = read_las(path)
        if i == 0 and recenter:
            origin = np.floor(np.nanmin(pts, axis=0) / 100.0) * 100.0
            if not np.isfinite(origin).all():
                origin = np.zeros(3)
            notes.append(f"points shifted by -origin {origin.tolist()} m (world = bundle + origin)")
        inten = None
        if raw is not None:
            scale = float(raw.max(initial=0.0)) if intensity_max is None else intensity_max
            inten = raw / scale if scale > 0 else np.zeros_like(raw)
        scans.append(
            (
                i * scan_period_s,
                make_scan(
                    pts - origin,
                    inten,
                    path=path,
                    what=f"scan {i}",
                    max_points=max_points,
                    notes=notes,
                ),
            )
        )
    n = len(scans)
    t = np.arange(n, dtype=np.float64) * scan_period_s
    odometry = PoseSeries(
        t=t, xyz=np.zeros((n, 3)), quat_xyzw=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    )
    notes.append("identity odometry poses: points are already registered in world coordinates")
    write_bundle(
        out,
        scans,
        odometry,
        sensor={
            "type": "registered_point_cloud",
            "source_format": "las",
            "world_origin_m": [float(v) for v in origin],
        },
        overwrite=overwrite,
        generator=f"scenekit import las ({n} files)",
    )
    return ImportReport(
        source=", ".join(str(p) for p in paths),
        scans=n,
        points=sum(int(sc.points.shape[0]) for _, sc in scans),
        time_span_s=float(t[-1] - t[0]),
        notes=notes,
    )
