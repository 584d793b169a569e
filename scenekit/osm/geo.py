"""Bounding boxes and the local metric frame (ENU around the bbox centre, WGS84).

Horizontal coordinates are exact east/north components of the local East-North-Up frame
at the origin (WGS84 ellipsoid, via ECEF). The up component (the Earth's curvature drop,
about 8 cm at 1 km) is dropped, so the ground is the plane z = 0 and heights above
ground are z [m]. No pyproj needed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from scenekit.errors import ConfigError
from scenekit.scene.model import GeoOrigin

WGS84_A = 6378137.0
"""WGS84 semi-major axis [m]."""
WGS84_F = 1.0 / 298.257223563
"""WGS84 flattening."""
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)
"""WGS84 first eccentricity squared."""

MAX_BBOX_SPAN_DEG = 1.0
"""Largest bbox side accepted [deg] (about 100 km): beyond that a flat frame is wrong."""

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class BBox:
    """A latitude/longitude box [deg], south < north, west < east."""

    south: float
    west: float
    north: float
    east: float

    def __post_init__(self) -> None:
        values = (self.south, self.west, self.north, self.east)
        if not all(math.isfinite(v) for v in values):
            raise ConfigError(f"bbox {values} has a non-finite value")
        if not (-90.0 <= self.south <= 90.0 and -90.0 <= self.north <= 90.0):
            raise ConfigError(f"bbox latitudes {self.south}, {self.north} are outside -90..90")
        if not (-180.0 <= self.west <= 180.0 and -180.0 <= self.east <= 180.0):
            raise ConfigError(f"bbox longitudes {self.west}, {self.east} are outside -180..180")
        if self.south >= self.north or self.west >= self.east:
            raise ConfigError(
                f"bbox {self.as_text()} is empty (need SOUTH < NORTH and WEST < EAST)",
                hint="write --bbox SOUTH,WEST,NORTH,EAST, e.g. 60.16,24.92,60.17,24.94",
            )

    @property
    def centre(self) -> tuple[float, float]:
        """(lat, lon) of the box centre [deg]."""
        return (0.5 * (self.south + self.north), 0.5 * (self.west + self.east))

    def check_local(self) -> BBox:
        """This box, if it is small enough for a flat local frame (ConfigError if not)."""
        if self.north - self.south > MAX_BBOX_SPAN_DEG or self.east - self.west > MAX_BBOX_SPAN_DEG:
            raise ConfigError(
                f"bbox {self.as_text()} spans more than {MAX_BBOX_SPAN_DEG:g} deg",
                hint="a local flat frame is only good for a few km; choose a smaller area",
            )
        return self

    def as_text(self) -> str:
        """``SOUTH,WEST,NORTH,EAST`` as the CLI takes it."""
        return f"{self.south:.7f},{self.west:.7f},{self.north:.7f},{self.east:.7f}"

    def contains(self, lat: FloatArray, lon: FloatArray) -> NDArray[np.bool_]:
        """Which points (arrays of [deg]) lie inside the box (edges included)."""
        return (lat >= self.south) & (lat <= self.north) & (lon >= self.west) & (lon <= self.east)


def parse_bbox(text: str) -> BBox:
    """``"SOUTH,WEST,NORTH,EAST"`` [deg] -> BBox (ConfigError when malformed or empty)."""
    parts = [p.strip() for p in text.split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 4:
        raise ConfigError(
            f"--bbox {text!r} is not SOUTH,WEST,NORTH,EAST (four numbers in degrees)",
            hint="e.g. --bbox 60.16,24.92,60.17,24.94",
        )
    return BBox(*values)


def bbox_around(lat: float, lon: float, radius_m: float) -> BBox:
    """The box of half-side ``radius_m`` [m] around (``lat``, ``lon``) [deg]."""
    if not math.isfinite(radius_m) or radius_m <= 0:
        raise ConfigError(f"radius {radius_m!r} m must be > 0")
    if not (-89.0 < lat < 89.0):
        raise ConfigError(f"centre latitude {lat} deg is too close to a pole (or invalid)")
    # metres per degree on the ellipsoid at this latitude
    s = math.sin(math.radians(lat))
    n_radius = WGS84_A / math.sqrt(1.0 - WGS84_E2 * s * s)
    m_radius = n_radius * (1.0 - WGS84_E2) / (1.0 - WGS84_E2 * s * s)
    dlat = math.degrees(radius_m / m_radius)
    dlon = math.degrees(radius_m / (n_radius * math.cos(math.radians(lat))))
    return BBox(lat - dlat, lon - dlon, lat + dlat, lon + dlon)


def parse_centre(text: str) -> tuple[float, float]:
    """``"LAT,LON"`` [deg] -> (lat, lon)."""
    parts = text.split(",")
    try:
        lat, lon = (float(p) for p in parts)
    except ValueError:
        raise ConfigError(f"--centre {text!r} is not LAT,LON in degrees") from None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise ConfigError(f"--centre {text!r} is outside -90..90, -180..180")
    return lat, lon


def _ecef(lat_deg: FloatArray, lon_deg: FloatArray, h_m: FloatArray | float) -> FloatArray:
    lat = np.radians(lat_deg)
    lon = np.radians(lon_deg)
    s = np.sin(lat)
    n = WGS84_A / np.sqrt(1.0 - WGS84_E2 * s * s)
    x = (n + h_m) * np.cos(lat) * np.cos(lon)
    y = (n + h_m) * np.cos(lat) * np.sin(lon)
    z = (n * (1.0 - WGS84_E2) + h_m) * s
    return np.stack([x, y, z], axis=-1)


@dataclass(frozen=True)
class EnuFrame:
    """Local East-North-Up frame at (``lat_deg``, ``lon_deg``, ``height_m``) [deg, deg, m]."""

    lat_deg: float
    lon_deg: float
    height_m: float = 0.0

    def _rotation(self) -> FloatArray:
        lat = math.radians(self.lat_deg)
        lon = math.radians(self.lon_deg)
        sl, cl = math.sin(lat), math.cos(lat)
        so, co = math.sin(lon), math.cos(lon)
        return np.array(
            [[-so, co, 0.0], [-sl * co, -sl * so, cl], [cl * co, cl * so, sl]], dtype=np.float64
        )

    def to_local(self, lat_deg: FloatArray, lon_deg: FloatArray) -> FloatArray:
        """Points [deg] on the ellipsoid -> ``[N, 2]`` east/north [m] from the origin."""
        lat = np.asarray(lat_deg, dtype=np.float64)
        lon = np.asarray(lon_deg, dtype=np.float64)
        origin = _ecef(np.array(self.lat_deg), np.array(self.lon_deg), self.height_m)
        d = _ecef(lat, lon, 0.0) - origin
        enu = d @ self._rotation().T
        return np.ascontiguousarray(enu[..., :2])

    def to_geodetic(self, east_m: float, north_m: float) -> tuple[float, float]:
        """East/north [m] -> (lat, lon) [deg] (Newton steps on :meth:`to_local`, < 1 mm)."""
        lat, lon = self.lat_deg, self.lon_deg
        target = np.array([east_m, north_m])
        for _ in range(6):
            here = self.to_local(np.array([lat]), np.array([lon]))[0]
            eps = 1e-6
            jl = (self.to_local(np.array([lat + eps]), np.array([lon]))[0] - here) / eps
            jo = (self.to_local(np.array([lat]), np.array([lon + eps]))[0] - here) / eps
            step = np.linalg.solve(np.column_stack([jl, jo]), target - here)
            lat, lon = lat + float(step[0]), lon + float(step[1])
        return lat, lon


def local_position(
    origin: GeoOrigin, lat_deg: float, lon_deg: float, height_m: float = 0.0
) -> tuple[float, float, float]:
    """Scene coordinates (x east, y north, z up) [m] of a point given by latitude and
    longitude [deg] and height above the ground [m], for a scene with ``origin``.

    Use it to place transmitters and receivers by coordinates.
    """
    frame = EnuFrame(origin.lat_deg, origin.lon_deg, origin.height_m)
    xy = frame.to_local(np.array([lat_deg]), np.array([lon_deg]))[0]
    return float(xy[0]), float(xy[1]), float(height_m)
