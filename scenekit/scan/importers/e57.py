"""Import an ASTM E57 file (terrestrial laser scans with their registration) as a scan bundle.

Each ``data3D`` scan becomes one bundle scan: its points stay in the scan's own frame (the
bundle's sensor frame) and its E57 ``pose`` (the registration, scan -> world) becomes the
odometry pose at the scan's time stamp, so ``scenekit reconstruct`` starts from the
registered poses. E57 stores the rotation as a quaternion ``w, x, y, z``; the bundle uses
``x, y, z, w``. Spherical scans (range, azimuth, elevation [m, rad]) are converted with the
E57 convention ``x = r cos(el) cos(az)``, ``y = r cos(el) sin(az)``, ``z = r sin(el)``.
Points whose ``cartesianInvalidState`` / ``sphericalInvalidState`` is non-zero are dropped.
Intensity is mapped to 0..1 with the scan's ``intensityLimits`` (else its min/max).

Time stamps: ``acquisitionStart`` relative to the first scan when every scan has one and
they strictly increase, otherwise 1 s steps (static scans have no meaningful motion time).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit.scan.bundle import BundleError, Scan, write_bundle
from scenekit.scan.importers._common import F64, check_increasing, make_scan, poses_from_matrices
from scenekit.scan.importers.report import ImportReport

__all__ = ["E57Scan", "import_e57", "read_e57", "spherical_to_cartesian"]


@dataclass
class E57Scan:
    """One E57 scan: ``points`` (N,3) [m] in the scan frame, ``intensity`` 0..1 or None,
    ``pose`` 4x4 scan -> world, ``stamp`` acquisition start [s] or None, ``dropped`` invalid points."""

    name: str
    points: F64
    intensity: F64 | None
    pose: F64
    stamp: float | None
    dropped: int


def spherical_to_cartesian(rng: npt.ArrayLike, az: npt.ArrayLike, el: npt.ArrayLike) -> F64:
    """E57 spherical (range [m], azimuth [rad], elevation [rad]) -> (N,3) cartesian [m]."""
    r = np.asarray(rng, dtype=np.float64)
    a = np.asarray(az, dtype=np.float64)
    e = np.asarray(el, dtype=np.float64)
    rc = r * np.cos(e)
    return np.column_stack([rc * np.cos(a), rc * np.sin(a), r * np.sin(e)])


def _child(node: Any, name: str) -> Any:
    return node[name] if node.isDefined(name) else None


def _pose(node: Any, path: Path, what: str) -> F64:
    from scipy.spatial.transform import Rotation

    mat = np.eye(4)
    pose = _child(node, "pose")
    if pose is None:
        return mat
    rot = _child(pose, "rotation")
    if rot is not None:
        wxyz = [float(rot[k].value()) for k in ("w", "x", "y", "z")]
        norm = float(np.linalg.norm(wxyz))
        if not np.isfinite(norm) or norm < 1e-9:
            raise BundleError(f"{what}: pose rotation quaternion has zero length", path=path)
        mat[:3, :3] = Rotation.from_quat([wxyz[1], wxyz[2], wxyz[3], wxyz[0]]).as_matrix()
    tr = _child(pose, "translation")
    if tr is not None:
        mat[:3, 3] = [float(tr[k].value()) for k in ("x", "y", "z")]
    if not np.isfinite(mat).all():
        raise BundleError(f"{what}: pose is not finite", path=path)
    return mat


def _limits(node: Any) -> tuple[float, float] | None:
    lim = _child(node, "intensityLimits")
    if lim is None or not (lim.isDefined("intensityMinimum") and lim.isDefined("intensityMaximum")):
        return None
    return float(lim["intensityMinimum"].value()), float(lim["intensityMaximum"].value())


def read_e57(src: Path) -> list[E57Scan]:
    """Read every ``data3D`` scan of an E57 file (invalid points dropped, intensity in 0..1)."""
    import pye57

    src = Path(src)
    if not src.is_file():
        raise BundleError("E57 file not found", path=src)
    if src.stat().st_size == 0:
        raise BundleError("empty E57 file", path=src)
    try:
        e57 = pye57.E57(str(src))
        count = int(e57.scan_count)
    except Exception as exc:  # libE57 raises its own exception types
        raise BundleError(f"cannot read E57 file: {exc}", path=src) from exc
    if count == 0:
        raise BundleError("E57 file holds no data3D scans", path=src)
    out: list[E57Scan] = []
    for i in range(count):
        what = f"scan {i}"
        try:
            header = e57.get_header(i)
            raw: dict[str, npt.NDArray[Any]] = e57.read_scan_raw(i, ignore_unsupported_fields=True)
            node = header.node
            name = str(node["name"].value()) if node.isDefined("name") else what
        except Exception as exc:
            raise BundleError(f"{what}: cannot read points: {exc}", path=src) from exc
        if all(k in raw for k in ("cartesianX", "cartesianY", "cartesianZ")):
            pts = np.column_stack([raw["cartesianX"], raw["cartesianY"], raw["cartesianZ"]])
            state = raw.get("cartesianInvalidState")
        elif all(k in raw for k in ("sphericalRange", "sphericalAzimuth", "sphericalElevation")):
            pts = spherical_to_cartesian(
                raw["sphericalRange"], raw["sphericalAzimuth"], raw["sphericalElevation"]
            )
            state = raw.get("sphericalInvalidState")
        else:
            raise BundleError(
                f"{what}: no cartesianX/Y/Z or sphericalRange/Azimuth/Elevation fields "
                f"(has {sorted(raw)})",
                path=src,
            )
        keep = np.ones(pts.shape[0], dtype=bool) if state is None else np.asarray(state) == 0
        inten: F64 | None = None
        if "intensity" in raw:
            val = np.asarray(raw["intensity"], dtype=np.float64)
            lim = _limits(node)
            lo, hi = (
                lim if lim is not None else (float(val.min(initial=0)), float(val.max(initial=1)))
            )
            inten = (val - lo) / (hi - lo) if hi > lo else np.zeros_like(val)
            inten = inten[keep]
        stamp: float | None = None
        acq = _child(node, "acquisitionStart")
        if acq is not None and acq.isDefined("dateTimeValue"):
            stamp = float(acq["dateTimeValue"].value())
        out.append(
            E57Scan(
                name=name,
                points=pts[keep],
                intensity=inten,
                pose=_pose(node, src, what),
                stamp=stamp,
                dropped=int((~keep).sum()),
            )
        )
    return out


def import_e57(
    src: Path,
    out: Path,
    *,
    overwrite: bool = False,
    max_points: int | None = None,
) -> ImportReport:
    """Convert ``src`` (.e57) into the bundle folder ``out``; ``max_points`` caps points per scan."""
    src = Path(src)
    e57_scans = read_e57(src)
    notes: list[str] = []
    stamps = [s.stamp for s in e57_scans]
    t: F64
    if all(s is not None and s > 0 for s in stamps) and np.all(
        np.diff(np.asarray(stamps, dtype=np.float64)) > 0
    ):
        t = np.asarray(stamps, dtype=np.float64) - float(stamps[0] or 0.0)
        notes.append("time stamps from acquisitionStart, relative to the first scan")
    else:
        t = np.arange(len(e57_scans), dtype=np.float64)
        notes.append("no increasing acquisitionStart times: scans placed 1 s apart")
    check_increasing(t, src)
    scans: list[tuple[float, Scan]] = []
    for i, s in enumerate(e57_scans):
        if s.dropped:
            notes.append(f"scan {i} ({s.name}): dropped {s.dropped} invalid points")
        scans.append(
            (
                float(t[i]),
                make_scan(
                    s.points,
                    s.intensity,
                    path=src,
                    what=f"scan {i} ({s.name})",
                    max_points=max_points,
                    notes=notes,
                ),
            )
        )
    notes.append("odometry = E57 registration poses (scan -> world)")
    odometry = poses_from_matrices(t, np.stack([s.pose for s in e57_scans]))
    write_bundle(
        out,
        scans,
        odometry,
        sensor={"type": "terrestrial_laser_scanner", "source_format": "e57"},
        overwrite=overwrite,
        generator=f"scenekit import e57 {src.name}",
    )
    return ImportReport(
        source=str(src),
        scans=len(scans),
        points=sum(int(sc.points.shape[0]) for _, sc in scans),
        time_span_s=float(t[-1] - t[0]),
        notes=notes,
    )
