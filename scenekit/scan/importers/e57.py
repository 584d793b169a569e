"""Import an ASTM E57 file (terrestrial laser scans with their registration) as a scan bundle.

Each ``data3D`` scan becomes one bundle scan: its points stay in the scan's own frame (the
bundle's sensor frame) and its E57 ``pose`` (the registration, scan -> world) becomes the
odometry pose at the scan's time stamp; the bundle's ``capture`` is ``terrestrial_scanner``,
so ``scenekit reconstruct`` takes those poses as they are (no range gate beyond
``align.terrestrial_max_range_m``, no pose filter). E57 stores the rotation as a quaternion
``w, x, y, z``; the bundle uses ``x, y, z, w``. Spherical scans (range, azimuth, elevation
[m, rad]) are converted with the E57 convention ``x = r cos(el) cos(az)``,
``y = r cos(el) sin(az)``, ``z = r sin(el)``. Points whose ``cartesianInvalidState`` /
``sphericalInvalidState`` is non-zero are dropped.

Every number may be stored as a ``FloatNode``, ``IntegerNode`` or ``ScaledIntegerNode``
(limits, poses, time stamps and point fields alike); point fields are read as float64 with
libE57's conversion and scaling, so 8-, 16-bit or float intensity all read the same way.
Intensity is mapped to 0..1 with the scan's ``intensityLimits`` (else the field's declared
range, else the data's min/max; a constant intensity is not stored). Colour is not read: a
bundle keeps x, y, z and intensity, so a colour in any representation never stops an import.

libE57 prints C++ debug output on stderr (file descriptor 2) when it raises; that output is
captured while libE57 runs, so a bad file ends with one line.

Time stamps: ``acquisitionStart`` relative to the first scan when every scan has one and
they strictly increase, otherwise 1 s steps (static scans have no meaningful motion time).
"""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from scenekit.scan.bundle import BundleError, Scan
from scenekit.scan.importers._common import (
    F64,
    check_increasing,
    make_scan,
    poses_from_matrices,
    write_import,
)
from scenekit.scan.importers.report import ImportReport

__all__ = ["E57Scan", "import_e57", "quiet_stderr", "read_e57", "spherical_to_cartesian"]

CARTESIAN = ("cartesianX", "cartesianY", "cartesianZ")
SPHERICAL = ("sphericalRange", "sphericalAzimuth", "sphericalElevation")
COLOUR = ("colorRed", "colorGreen", "colorBlue")


@dataclass
class E57Scan:
    """One E57 scan: ``points`` (N,3) [m] in the scan frame, ``intensity`` 0..1 or None,
    ``pose`` 4x4 scan -> world, ``stamp`` acquisition start [s] or None, ``dropped`` invalid
    points, ``notes`` what was assumed or ignored while reading it."""

    name: str
    points: F64
    intensity: F64 | None
    pose: F64
    stamp: float | None
    dropped: int
    notes: list[str]


@contextmanager
def quiet_stderr() -> Iterator[list[str]]:
    """Capture what C/C++ code writes on file descriptor 2 (libE57's debug dump) meanwhile.

    Yields a list that holds the captured text (one string) after the block ends.
    """
    captured: list[str] = []
    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):  # no real stderr (embedded, some runners)
        fd = 2
    sys.stderr.flush()
    saved = os.dup(fd)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), fd)
        try:
            yield captured
        finally:
            sys.stderr.flush()
            os.dup2(saved, fd)
            os.close(saved)
            tmp.seek(0)
            captured.append(tmp.read().decode("utf-8", "replace"))


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0].strip() if text else type(exc).__name__


def spherical_to_cartesian(rng: npt.ArrayLike, az: npt.ArrayLike, el: npt.ArrayLike) -> F64:
    """E57 spherical (range [m], azimuth [rad], elevation [rad]) -> (N,3) cartesian [m]."""
    r = np.asarray(rng, dtype=np.float64)
    a = np.asarray(az, dtype=np.float64)
    e = np.asarray(el, dtype=np.float64)
    rc = r * np.cos(e)
    return np.column_stack([rc * np.cos(a), rc * np.sin(a), r * np.sin(e)])


def _cast(node: Any) -> Any:
    """The typed libE57 node (StructureNode, FloatNode, ScaledIntegerNode, ...) of ``node``."""
    from pye57 import libe57

    kinds = {
        libe57.NodeType.E57_BLOB: libe57.BlobNode,
        libe57.NodeType.E57_COMPRESSED_VECTOR: libe57.CompressedVectorNode,
        libe57.NodeType.E57_FLOAT: libe57.FloatNode,
        libe57.NodeType.E57_INTEGER: libe57.IntegerNode,
        libe57.NodeType.E57_SCALED_INTEGER: libe57.ScaledIntegerNode,
        libe57.NodeType.E57_STRING: libe57.StringNode,
        libe57.NodeType.E57_STRUCTURE: libe57.StructureNode,
        libe57.NodeType.E57_VECTOR: libe57.VectorNode,
    }
    cls = kinds.get(node.type())
    return node if cls is None or isinstance(node, cls) else cls(node)


def _child(node: Any, name: str) -> Any:
    """Typed child ``name`` of a structure node, or None when it is not defined."""
    if node is None or not node.isDefined(name):
        return None
    return _cast(node.get(name))


def _number(node: Any) -> float | None:
    """The value of a Float-, Integer- or ScaledIntegerNode (None for other nodes)."""
    from pye57 import libe57

    if node is None:
        return None
    if isinstance(node, libe57.ScaledIntegerNode):
        return float(node.scaledValue())
    if isinstance(node, libe57.FloatNode | libe57.IntegerNode):
        return float(node.value())
    return None


def _field_range(node: Any) -> tuple[float, float] | None:
    """Declared (minimum, maximum) of a point-field prototype node, scaled; None if unusable."""
    from pye57 import libe57

    if isinstance(node, libe57.ScaledIntegerNode):
        lo, hi = float(node.scaledMinimum()), float(node.scaledMaximum())
    elif isinstance(node, libe57.IntegerNode | libe57.FloatNode):
        lo, hi = float(node.minimum()), float(node.maximum())
    else:
        return None
    if not (np.isfinite(lo) and np.isfinite(hi)) or hi <= lo or hi - lo > 1e12:
        return None  # the type's full range (e.g. +-DBL_MAX) says nothing about the data
    return lo, hi


def _pose(node: Any, path: Path, what: str) -> F64:
    from scipy.spatial.transform import Rotation

    mat = np.eye(4)
    pose = _child(node, "pose")
    if pose is None:
        return mat
    rot = _child(pose, "rotation")
    if rot is not None:
        wxyz = [_number(_child(rot, k)) for k in ("w", "x", "y", "z")]
        if any(v is None for v in wxyz):
            raise BundleError(f"{what}: pose rotation lacks w, x, y or z", path=path)
        q = np.asarray(wxyz, dtype=np.float64)
        norm = float(np.linalg.norm(q))
        if not np.isfinite(norm) or norm < 1e-9:
            raise BundleError(f"{what}: pose rotation quaternion has zero length", path=path)
        mat[:3, :3] = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()
    tr = _child(pose, "translation")
    if tr is not None:
        xyz = [_number(_child(tr, k)) for k in ("x", "y", "z")]
        mat[:3, 3] = [0.0 if v is None else v for v in xyz]
    if not np.isfinite(mat).all():
        raise BundleError(f"{what}: pose is not finite", path=path)
    return mat


def _limits(node: Any) -> tuple[float, float] | None:
    lim = _child(node, "intensityLimits")
    lo = _number(_child(lim, "intensityMinimum"))
    hi = _number(_child(lim, "intensityMaximum"))
    if lo is None or hi is None or not hi > lo:
        return None
    return lo, hi


def _read_fields(imf: Any, points: Any, names: list[str], count: int) -> dict[str, F64]:
    """Read ``names`` of a points CompressedVectorNode as float64 (converted and scaled)."""
    from pye57 import libe57

    data: dict[str, F64] = {}
    buffers = libe57.VectorSourceDestBuffer()
    for name in names:
        arr = np.empty(count, dtype=np.float64)
        data[name] = arr
        buffers.append(libe57.SourceDestBuffer(imf, name, arr, count, True, True))
    reader = points.reader(buffers)
    try:
        got = 0
        while got < count:
            n = int(reader.read())
            if n == 0:
                break
            got += n
    finally:
        reader.close()
    if got != count:
        raise BundleError(f"read {got} of {count} points")
    return data


def _scan_intensity(
    raw: F64, node: Any, proto: dict[str, Any], keep: npt.NDArray[np.bool_], notes: list[str]
) -> F64 | None:
    lim = _limits(node)
    source = "intensityLimits"
    if lim is None:
        lim = _field_range(proto["intensity"])
        source = "the field's declared range"
    val = raw[keep]
    if lim is None and val.size:
        lo, hi = float(val.min()), float(val.max())
        lim = (lo, hi) if hi > lo else None
        source = "the data's min/max"
    if lim is None:
        notes.append("intensity is constant: not stored")
        return None
    lo, hi = lim
    notes.append(f"intensity mapped to 0..1 from {lo:.6g}..{hi:.6g} ({source})")
    out: F64 = np.clip((val - lo) / (hi - lo), 0.0, 1.0)
    return out


def read_e57(src: Path) -> list[E57Scan]:
    """Read every ``data3D`` scan of an E57 file (invalid points dropped, intensity in 0..1).

    Scans without points are skipped (with a note); libE57's stderr chatter is captured.
    """
    try:
        import pye57
    except ImportError as exc:
        from scenekit.errors import BackendError

        raise BackendError(
            f"reading E57 needs the pye57 package ({exc})", hint="pip install 'scenekit[import]'"
        ) from exc

    src = Path(src)
    if not src.is_file():
        raise BundleError("E57 file not found", path=src)
    if src.stat().st_size == 0:
        raise BundleError("empty E57 file", path=src)
    with quiet_stderr():
        try:
            e57 = pye57.E57(str(src))
            count = int(e57.scan_count)
        except Exception as exc:  # libE57 raises its own exception types
            raise BundleError(f"cannot read E57 file: {_first_line(exc)}", path=src) from None
        try:
            return _read_scans(e57, count, src)
        finally:
            e57.close()


def _read_scans(e57: Any, count: int, src: Path) -> list[E57Scan]:
    if count == 0:
        raise BundleError("E57 file holds no data3D scans", path=src)
    out: list[E57Scan] = []
    empty: list[str] = []
    for i in range(count):
        what = f"scan {i}"
        notes: list[str] = []
        try:
            node = _cast(e57.data3d.get(i))
            name_node = _child(node, "name")
            name = str(name_node.value()) if name_node is not None else what
            points = _child(node, "points")
            if points is None:
                raise BundleError(f"{what}: no points node", path=src)
            n = int(points.childCount())
            proto_node = _cast(points.prototype())
            proto = {
                proto_node.get(k).elementName(): _cast(proto_node.get(k))
                for k in range(proto_node.childCount())
            }
            if all(k in proto for k in CARTESIAN):
                coords, state_name = list(CARTESIAN), "cartesianInvalidState"
            elif all(k in proto for k in SPHERICAL):
                coords, state_name = list(SPHERICAL), "sphericalInvalidState"
            else:
                raise BundleError(
                    f"{what}: no cartesianX/Y/Z or sphericalRange/Azimuth/Elevation fields "
                    f"(has {', '.join(sorted(proto)) or 'none'})",
                    path=src,
                )
            if n == 0:
                empty.append(name)
                continue
            fields = coords + [f for f in (state_name, "intensity") if f in proto]
            raw = _read_fields(e57.image_file, points, fields, n)
        except BundleError as exc:
            if exc.path is None:
                raise BundleError(f"{what}: {exc.message}", path=src) from None
            raise
        except Exception as exc:
            raise BundleError(f"{what}: cannot read points: {_first_line(exc)}", path=src) from None
        if coords[0] == "cartesianX":
            pts = np.column_stack([raw[c] for c in coords])
        else:
            pts = spherical_to_cartesian(*(raw[c] for c in coords))
        state = raw.get(state_name)
        keep = np.ones(n, dtype=bool) if state is None else state == 0
        inten = (
            _scan_intensity(raw["intensity"], node, proto, keep, notes)
            if "intensity" in raw
            else None
        )
        ignored = sorted(set(proto) - set(fields))
        colour = [c for c in COLOUR if c in proto]
        if colour:
            notes.append("colour not stored (a bundle keeps x, y, z and intensity)")
        rest = [f for f in ignored if f not in colour]
        if rest:
            notes.append(f"fields not used: {', '.join(rest)}")
        stamp = _number(_child(_child(node, "acquisitionStart"), "dateTimeValue"))
        out.append(
            E57Scan(
                name=name,
                points=pts[keep],
                intensity=inten,
                pose=_pose(node, src, what),
                stamp=stamp,
                dropped=int((~keep).sum()),
                notes=notes,
            )
        )
    if not out:
        raise BundleError(
            f"E57 file holds no points ({count} data3D scan(s), every one empty)", path=src
        )
    if empty:
        out[0].notes.append(f"skipped {len(empty)} empty scan(s): {', '.join(empty)}")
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
        label = f"scan {i} ({s.name})"
        notes += [f"{label}: {n}" for n in s.notes]
        if s.dropped:
            notes.append(f"{label}: dropped {s.dropped} invalid points")
        scans.append(
            (
                float(t[i]),
                make_scan(
                    s.points,
                    s.intensity,
                    path=src,
                    what=label,
                    max_points=max_points,
                    notes=notes,
                ),
            )
        )
    notes.append("odometry = E57 registration poses (scan -> world); capture = terrestrial_scanner")
    odometry = poses_from_matrices(t, np.stack([s.pose for s in e57_scans]))
    return write_import(
        out,
        scans,
        odometry,
        source=str(src),
        notes=notes,
        sensor={"type": "terrestrial_laser_scanner", "source_format": "e57"},
        generator=f"scenekit import e57 {src.name}",
        overwrite=overwrite,
        capture="terrestrial_scanner",
    )
