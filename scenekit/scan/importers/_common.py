"""Helpers shared by the file importers (E57, LAS/LAZ, KITTI)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit.scan import bundle
from scenekit.scan.bundle import BundleError, PoseSeries, Scan, write_bundle
from scenekit.scan.importers.report import ImportReport

F32 = npt.NDArray[np.float32]
F64 = npt.NDArray[np.float64]


def make_scan(
    points: npt.ArrayLike,
    intensity: npt.ArrayLike | None,
    *,
    path: Path,
    what: str,
    max_points: int | None,
    notes: list[str],
) -> Scan:
    """Validate ``points`` (N,3) [m] and ``intensity`` (N,) in 0..1, subsample to ``max_points``.

    NaN/inf points raise a :class:`BundleError` naming ``path`` and ``what`` (e.g. ``scan 3``).
    Subsampling is a deterministic random subset (seed 0) that keeps the original order.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise BundleError(f"{what}: points must be (N,3), got shape {pts.shape}", path=path)
    if pts.shape[0] == 0:
        raise BundleError(f"{what}: no (valid) points", path=path)
    bad = ~np.isfinite(pts).all(axis=1)
    if bad.any():
        raise BundleError(
            f"{what}: {int(bad.sum())} of {pts.shape[0]} points are NaN or infinite",
            path=path,
            hint="remove or flag invalid returns in the source file",
        )
    inten: F64 | None = None
    if intensity is not None:
        inten = np.asarray(intensity, dtype=np.float64).reshape(-1)
        if inten.shape[0] != pts.shape[0]:
            raise BundleError(
                f"{what}: {inten.shape[0]} intensities for {pts.shape[0]} points", path=path
            )
        inten = np.clip(np.nan_to_num(inten, nan=0.0), 0.0, 1.0)
    if max_points is not None:
        if max_points < 1:
            raise BundleError(f"max_points must be >= 1, got {max_points}")
        if pts.shape[0] > max_points:
            keep = np.sort(np.random.default_rng(0).choice(pts.shape[0], max_points, replace=False))
            notes.append(f"{what}: subsampled {pts.shape[0]} -> {max_points} points")
            pts = pts[keep]
            inten = None if inten is None else inten[keep]
    return Scan(
        points=pts.astype(np.float32),
        intensity=None if inten is None else inten.astype(np.float32),
    )


def poses_from_matrices(t: F64, mats: F64) -> PoseSeries:
    """(N,) times [s] and (N,4,4) sensor -> world matrices -> a :class:`PoseSeries` (xyzw)."""
    from scipy.spatial.transform import Rotation

    quat = Rotation.from_matrix(mats[:, :3, :3]).as_quat()
    return PoseSeries(t=np.asarray(t, dtype=np.float64), xyz=mats[:, :3, 3].copy(), quat_xyzw=quat)


def check_increasing(t: F64, path: Path, what: str = "timestamp") -> None:
    """Raise a :class:`BundleError` unless the scan times ``t`` [s] strictly increase."""
    bundle.check_increasing(
        t,
        lambda i: (
            f"{what} {t[i]:.9g} of scan {i} does not increase (scan {i - 1} is at {t[i - 1]:.9g})"
        ),
        path=path,
        hint="scan times must strictly increase",
    )


def write_import(
    out: Path,
    scans: list[tuple[float, Scan]],
    odometry: PoseSeries,
    *,
    source: str,
    notes: list[str],
    sensor: dict[str, Any],
    generator: str,
    overwrite: bool,
    capture: str | None = None,
    georeference: dict[str, Any] | None = None,
) -> ImportReport:
    """Write the imported ``scans`` (time [s], cloud) and ``odometry`` as the bundle ``out``
    (:func:`~scenekit.scan.bundle.write_bundle`) and report them: ``source``, ``notes``,
    the scans and points written, the time span of ``odometry`` [s]."""
    write_bundle(
        out,
        scans,
        odometry,
        sensor=sensor,
        overwrite=overwrite,
        generator=generator,
        capture=capture,
        georeference=georeference,
    )
    return ImportReport(
        source=source,
        scans=len(scans),
        points=sum(int(sc.points.shape[0]) for _, sc in scans),
        time_span_s=float(odometry.t[-1] - odometry.t[0]),
        notes=notes,
    )
