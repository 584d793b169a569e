"""Import LAS/LAZ point clouds (already registered, world coordinates) as a scan bundle.

Each file (or tile) becomes one scan. x/y/z are read with the file's scale and offset
applied (laspy does this) and converted to metres with the units of the file's coordinate
reference system: the WKT VLR or the GeoTIFF keys (``ProjLinearUnitsGeoKey`` 3076,
``VerticalUnitsGeoKey`` 4099), read with pyproj through laspy. International feet (0.3048 m)
and US survey feet (1200/3937 m) are converted; a compound CRS gives the vertical unit, else
the vertical unit is taken to be the horizontal one; a file without any CRS is taken to be in
metres (a note says so). Geographic coordinates (degrees) cannot be used as metres and are
refused unless ``crs`` reprojects them.

Every file must be in the same CRS; files in different ones are refused unless ``crs``
(e.g. ``"EPSG:32610"``, a projected CRS in metres) is given, which reprojects every file
with pyproj (horizontal coordinates; heights are only converted to metres). The CRS goes to
``bundle.toml`` (``[georeference]``: ``crs``, ``crs_name``, ``world_origin_m``).

Precision: projected coordinates (millions of metres) do not fit float32 at millimetre
precision, so each file is stored relative to its own ``origin`` (its minimum corner in
metres, rounded down to 100 m) and its odometry pose is the translation from the first
file's origin (``world_origin_m``, also in ``[sensor]``); world = bundle + world_origin_m.

Intensity: LAS stores 16 bits, but many writers use 8 (0..255); values are divided by 255
when no file of the import exceeds 255, else by 65535 (``intensity_max="auto"``), by the
largest value (``None``) or by a given number; an intensity that is 0 everywhere is not
stored. ``capture`` (``auto``) is ``airborne`` when a file has multiple returns and spans
more than 100 m, else ``registered_cloud``; both skip the LiDAR range gate and the pose
filter in ``reconstruct``. Files are placed ``scan_period_s`` apart in time. LAZ needs the
``lazrs`` (or ``laszip``) backend.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from scenekit.scan.bundle import BundleError, PoseSeries, Scan
from scenekit.scan.importers._common import F64, make_scan, write_import
from scenekit.scan.importers.report import ImportReport

__all__ = ["LasCloud", "import_las", "read_las", "read_las_cloud"]

US_SURVEY_FOOT_M = 1200.0 / 3937.0
FOOT_M = 0.3048
# EPSG unit codes in GeoTIFF keys -> metres per unit
GEOTIFF_UNITS_M = {9001: 1.0, 9002: FOOT_M, 9003: US_SURVEY_FOOT_M}
KEY_MODEL_TYPE, KEY_PROJ_LINEAR_UNITS, KEY_VERTICAL_UNITS = 1024, 3076, 4099
AIRBORNE_MIN_SPAN_M = 100.0

Capture = Literal["auto", "registered_cloud", "airborne", "terrestrial_scanner"]


@dataclass
class LasCloud:
    """One LAS/LAZ file read: ``points`` (N,3) [m] (scale/offset and units applied),
    raw ``intensity``, the CRS (pyproj or None) and how its units were found."""

    path: Path
    points: F64
    intensity: F64 | None
    crs: Any
    crs_name: str | None
    horizontal_unit_m: float
    vertical_unit_m: float
    geographic: bool
    multiple_returns: bool
    notes: list[str] = field(default_factory=list)


def _geokeys(header: Any) -> dict[int, int]:
    """GeoTIFF key id -> value for the keys stored inline (tiff_tag_location 0)."""
    out: dict[int, int] = {}
    for vlr in header.vlrs:
        for key in getattr(vlr, "geo_keys", []) or []:
            if int(key.tiff_tag_location) == 0 and int(key.id) > 0:
                out[int(key.id)] = int(key.value_offset)
    return out


def _unit_m(axis: Any) -> float:
    factor = float(getattr(axis, "unit_conversion_factor", 1.0) or 1.0)
    return factor if math.isfinite(factor) and factor > 0 else 1.0


def _crs_label(crs: Any) -> str:
    epsg = crs.to_epsg()
    return f"{crs.name} (EPSG:{epsg})" if epsg else str(crs.name)


def _units(crs: Any, keys: dict[int, int], notes: list[str]) -> tuple[float, float, bool]:
    """(horizontal, vertical) metres per unit and whether the CRS is geographic (degrees)."""
    if crs is not None:
        if crs.is_compound and len(crs.sub_crs_list) >= 2:
            horiz, vert = crs.sub_crs_list[0], crs.sub_crs_list[1]
            h = _unit_m(horiz.axis_info[0]) if horiz.axis_info else 1.0
            v = _unit_m(vert.axis_info[0]) if vert.axis_info else h
            return h, v, bool(horiz.is_geographic)
        if crs.is_geographic:
            return 1.0, 1.0, True
        h = _unit_m(crs.axis_info[0]) if crs.axis_info else 1.0
        if len(crs.axis_info) >= 3:
            return h, _unit_m(crs.axis_info[2]), False
        if KEY_VERTICAL_UNITS in keys and keys[KEY_VERTICAL_UNITS] in GEOTIFF_UNITS_M:
            return h, GEOTIFF_UNITS_M[keys[KEY_VERTICAL_UNITS]], False
        if h != 1.0:
            notes.append("no vertical unit in the file: heights taken in the horizontal unit")
        return h, h, False
    if keys.get(KEY_MODEL_TYPE) == 2:  # ModelTypeGeographic
        return 1.0, 1.0, True
    h = GEOTIFF_UNITS_M.get(keys.get(KEY_PROJ_LINEAR_UNITS, 9001), 1.0)
    v = GEOTIFF_UNITS_M.get(keys.get(KEY_VERTICAL_UNITS, -1), h)
    if KEY_PROJ_LINEAR_UNITS not in keys and KEY_VERTICAL_UNITS not in keys:
        notes.append("no coordinate reference system in the file: units taken as metres")
    return h, v, False


def read_las_cloud(path: Path) -> LasCloud:
    """Read one LAS/LAZ file: points in metres (scale/offset and CRS units applied)."""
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
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise BundleError(f"cannot read LAS/LAZ: {msg}", path=path, hint=hint) from None
    pts = np.column_stack(
        [np.asarray(las.x, dtype=np.float64), np.asarray(las.y), np.asarray(las.z)]
    ).astype(np.float64)
    if pts.shape[0] == 0:
        raise BundleError("LAS/LAZ file has no points", path=path)
    notes: list[str] = []
    crs: Any = None
    try:
        crs = las.header.parse_crs()
    except Exception as exc:  # pyproj missing, a WKT/GeoTIFF pyproj cannot parse
        notes.append(f"coordinate reference system not readable ({type(exc).__name__})")
    keys = _geokeys(las.header)
    h, v, geographic = _units(crs, keys, notes)
    if not geographic:
        pts[:, :2] *= h
        pts[:, 2] *= v
        for name, unit in (("horizontal", h), ("vertical", v)):
            if unit != 1.0:
                label = (
                    "US survey feet"
                    if abs(unit - US_SURVEY_FOOT_M) < 1e-12
                    else (
                        "international feet"
                        if abs(unit - FOOT_M) < 1e-12
                        else f"{unit:.9g} m units"
                    )
                )
                notes.append(f"{name} coordinates in {label}: converted to metres")
    names = set(las.point_format.dimension_names)
    inten = np.asarray(las.intensity, dtype=np.float64) if "intensity" in names else None
    multi = "number_of_returns" in names and int(np.max(las.number_of_returns, initial=0)) > 1
    return LasCloud(
        path=path,
        points=pts,
        intensity=inten,
        crs=crs,
        crs_name=None if crs is None else _crs_label(crs),
        horizontal_unit_m=h,
        vertical_unit_m=v,
        geographic=geographic,
        multiple_returns=multi,
        notes=notes,
    )


def read_las(path: Path) -> tuple[F64, F64 | None]:
    """Read one LAS/LAZ file: (N,3) world coordinates [m] and raw intensity (see the module doc)."""
    cloud = read_las_cloud(path)
    return cloud.points, cloud.intensity


def _target_crs(crs: str) -> Any:
    try:
        import pyproj
    except ImportError as exc:
        from scenekit.errors import BackendError

        raise BackendError(
            f"--crs needs the pyproj package ({exc})", hint="pip install pyproj"
        ) from exc
    try:
        target = pyproj.CRS.from_user_input(crs)
    except Exception:
        raise BundleError(
            f"--crs {crs!r} is not a coordinate reference system pyproj knows",
            hint="give one as EPSG:<code>, e.g. EPSG:32610",
        ) from None
    unit = _unit_m(target.axis_info[0]) if target.axis_info else 0.0
    if not target.is_projected or unit != 1.0:
        raise BundleError(
            f"--crs {crs} ({target.name}) is not a projected CRS in metres",
            hint="choose a metric projected CRS such as the local UTM zone (EPSG:326xx/327xx)",
        )
    return target


def _reproject(cloud: LasCloud, target: Any) -> None:
    """Reproject ``cloud.points`` (already in metres) into ``target`` (horizontal only)."""
    import pyproj

    if cloud.crs is None:
        raise BundleError(
            "has no coordinate reference system to reproject from",
            path=cloud.path,
            hint="drop --crs, or add the file's CRS (e.g. with pdal translate --a_srs)",
        )
    src = cloud.crs.sub_crs_list[0] if cloud.crs.is_compound else cloud.crs
    if src.equals(target, ignore_axis_order=True):
        return
    tr = pyproj.Transformer.from_crs(src, target, always_xy=True)
    x, y = cloud.points[:, 0], cloud.points[:, 1]
    if not cloud.geographic:  # pyproj wants the source CRS's own units back
        x, y = x / cloud.horizontal_unit_m, y / cloud.horizontal_unit_m
    nx, ny = tr.transform(x, y)
    cloud.points[:, 0], cloud.points[:, 1] = nx, ny
    if cloud.geographic:
        cloud.geographic = False
    cloud.notes.append(f"reprojected from {cloud.crs_name} to {_crs_label(target)}")


def _check_crs(clouds: list[LasCloud]) -> None:
    """Refuse files in different CRSs (or some without one) and geographic coordinates."""
    first = clouds[0]
    for c in clouds[1:]:
        same = (c.crs is None and first.crs is None) or (
            c.crs is not None and first.crs is not None and c.crs.equals(first.crs)
        )
        if not same:
            raise BundleError(
                f"{c.path.name} is in {c.crs_name or 'no CRS'} but {first.path.name} is in "
                f"{first.crs_name or 'no CRS'}",
                path=c.path,
                hint="import files of one coordinate reference system together, or pass "
                "--crs EPSG:<code> to reproject them all",
            )
    for c in clouds:
        if c.geographic:
            raise BundleError(
                f"coordinates are geographic (degrees) in {c.crs_name or 'a geographic CRS'}, "
                "not metres",
                path=c.path,
                hint="pass --crs EPSG:<code> with a projected CRS in metres (e.g. the UTM zone)",
            )


def _intensity_scale(
    clouds: list[LasCloud], intensity_max: float | Literal["auto"] | None
) -> float:
    vmax = max(
        (float(c.intensity.max(initial=0.0)) for c in clouds if c.intensity is not None),
        default=0.0,
    )
    if intensity_max == "auto":
        return 255.0 if vmax <= 255.0 else 65535.0
    if intensity_max is None:
        return vmax
    return float(intensity_max)


def import_las(
    srcs: Sequence[Path],
    out: Path,
    *,
    overwrite: bool = False,
    max_points: int | None = None,
    intensity_max: float | Literal["auto"] | None = "auto",
    recenter: bool = True,
    scan_period_s: float = 1.0,
    crs: str | None = None,
    capture: Capture = "auto",
) -> ImportReport:
    """Convert LAS/LAZ files (one scan each, in the given order) into the bundle folder ``out``.

    ``max_points`` caps points per file; ``intensity_max`` maps raw intensity to 0..1
    (``auto``: 255 or 65535 by the files' largest value; None: that value); ``recenter``
    stores each file relative to its own origin (see the module doc); ``crs`` reprojects every
    file into that CRS; ``capture`` is written to ``bundle.toml``; scans are ``scan_period_s``
    [s] apart.
    """
    paths = [Path(p) for p in srcs]
    if not paths:
        raise BundleError("no LAS/LAZ files given")
    if not (math.isfinite(scan_period_s) and scan_period_s > 0):
        raise BundleError(f"scan_period_s must be > 0, got {scan_period_s}")
    if isinstance(intensity_max, int | float) and not intensity_max > 0:
        raise BundleError(f"intensity_max must be > 0, got {intensity_max}")
    target = _target_crs(crs) if crs is not None else None
    clouds = [read_las_cloud(p) for p in paths]
    if target is not None:
        for c in clouds:
            _reproject(c, target)
    else:
        _check_crs(clouds)
    notes: list[str] = []
    for i, c in enumerate(clouds):
        notes += [f"scan {i} ({c.path.name}): {n}" for n in c.notes]
    scale = _intensity_scale(clouds, intensity_max)
    if scale > 0:
        notes.append(f"intensity divided by {scale:.6g}")
    origins = [
        np.floor(np.nanmin(c.points, axis=0) / 100.0) * 100.0 if recenter else np.zeros(3)
        for c in clouds
    ]
    origins = [o if np.isfinite(o).all() else np.zeros(3) for o in origins]
    world = origins[0]
    if recenter:
        notes.append(
            f"each file stored relative to its origin (its minimum corner rounded down to 100 m); "
            f"world = bundle + {world.tolist()} m"
        )
    scans: list[tuple[float, Scan]] = []
    for i, (c, origin) in enumerate(zip(clouds, origins, strict=True)):
        inten = None
        if c.intensity is not None and float(c.intensity.max(initial=0.0)) > 0 and scale > 0:
            inten = c.intensity / scale
        elif c.intensity is not None:
            notes.append(f"scan {i} ({c.path.name}): intensity is 0 everywhere: not stored")
        scans.append(
            (
                i * scan_period_s,
                make_scan(
                    c.points - origin,
                    inten,
                    path=c.path,
                    what=f"scan {i}",
                    max_points=max_points,
                    notes=notes,
                ),
            )
        )
    n = len(scans)
    t = np.arange(n, dtype=np.float64) * scan_period_s
    odometry = PoseSeries(
        t=t,
        xyz=np.stack([o - world for o in origins]),
        quat_xyzw=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
    )
    if capture == "auto":
        span = max(float(np.ptp(c.points[:, :2], axis=0).max()) for c in clouds)
        airborne = any(c.multiple_returns for c in clouds) and span > AIRBORNE_MIN_SPAN_M
        kind = "airborne" if airborne else "registered_cloud"
        notes.append(
            f"capture = {kind} (multiple returns: {any(c.multiple_returns for c in clouds)}, "
            f"largest span {span:.0f} m; --capture overrides)"
        )
    else:
        kind = capture
    notes.append("odometry = file origins: points are already registered in world coordinates")
    out_crs = target if target is not None else clouds[0].crs
    georef: dict[str, Any] = {
        "crs": None
        if out_crs is None
        else (f"EPSG:{out_crs.to_epsg()}" if out_crs.to_epsg() else out_crs.to_wkt()),
        "crs_name": None if out_crs is None else _crs_label(out_crs),
        "source_units_m": [clouds[0].horizontal_unit_m, clouds[0].vertical_unit_m],
        "world_origin_m": [float(v) for v in world],
    }
    return write_import(
        out,
        scans,
        odometry,
        source=", ".join(str(p) for p in paths),
        notes=notes,
        sensor={
            "type": "registered_point_cloud",
            "source_format": "las",
            "world_origin_m": [float(v) for v in world],
        },
        generator=f"scenekit import las ({n} files)",
        overwrite=overwrite,
        capture=kind,
        georeference=georef,
    )
