"""Config models of the multimodal twin: sensors on the receiver and obstacles in the scene.

Two optional tables of the simulate config (TOML keys in brackets)::

    [sensors]            cameras and a LiDAR mounted on the receiver (+ SMART voxel grid)
    [obstacles]          static boxes and boxes moving during the trajectory

Nothing here imports Sionna or Open3D. Units are in the key names (``_m``, ``_deg``, ``_s``).
Vectors are ``[x, y, z]`` in the scene frame (metres, z up); mounting offsets and
orientations are in the receiver's *heading frame*: +x along the heading (the trajectory
direction unless ``heading_deg`` is set), +y to its left, +z up.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = [
    "BoxObstacle",
    "CameraConfig",
    "DynamicObstacle",
    "LidarConfig",
    "ObstaclesConfig",
    "SensorsConfig",
    "VoxelConfig",
    "obstacles_of",
    "sensors_of",
    "trajectory_end_time_s",
]

Vec3 = tuple[float, float, float]
_NAME = r"^[A-Za-z0-9_-]+$"


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class CameraConfig(_Model):
    """A pinhole camera on the receiver, rendered by Sionna RT's Mitsuba renderer.

    ``offset_m`` is the mounting point in the heading frame [m]; ``yaw_deg`` (left of the
    heading, about z), ``pitch_deg`` (up, about the camera's y) and ``roll_deg`` turn it.
    ``fov_deg`` is the horizontal field of view [deg]; give it or ``focal_length_px``.
    """

    name: str = Field(min_length=1, pattern=_NAME)
    offset_m: Vec3 = (0.0, 0.0, 0.0)
    yaw_deg: float = Field(0.0, ge=-360, le=360)
    pitch_deg: float = Field(0.0, ge=-90, le=90)
    roll_deg: float = Field(0.0, ge=-180, le=180)
    fov_deg: float | None = Field(None, gt=0, lt=180)
    focal_length_px: float | None = Field(None, gt=0)
    resolution: tuple[int, int] = (64, 48)
    samples_per_pixel: int = Field(16, ge=1, le=4096)

    @model_validator(mode="after")
    def _fov(self) -> CameraConfig:
        if self.fov_deg is not None and self.focal_length_px is not None:
            raise ValueError("give fov_deg or focal_length_px, not both")
        if min(self.resolution) < 1 or max(self.resolution) > 8192:
            raise ValueError("resolution must be [width, height] in 1..8192 px")
        return self

    @property
    def horizontal_fov_deg(self) -> float:
        """Horizontal field of view [deg] (45 when neither fov nor focal length is given)."""
        if self.focal_length_px is not None:
            return math.degrees(2 * math.atan(self.resolution[0] / 2 / self.focal_length_px))
        return 45.0 if self.fov_deg is None else self.fov_deg

    def intrinsics(self) -> npt.NDArray[np.float64]:
        """3x3 pinhole matrix K [px]: square pixels, principal point at the image centre.

        Pixel (u, v) with u right and v down; a camera-frame point (x right, y down, z
        forward) projects to ``K @ p / p[2]`` (OpenCV convention).
        """
        w, h = self.resolution
        fx = w / 2 / math.tan(math.radians(self.horizontal_fov_deg) / 2)
        return np.array([[fx, 0.0, w / 2], [0.0, fx, h / 2], [0.0, 0.0, 1.0]])


class LidarConfig(_Model):
    """A spinning LiDAR on the receiver, ray-cast against the scene meshes and obstacles.

    ``beams`` channels evenly spread over ``vertical_fov_deg`` (lowest, highest) [deg]; one
    revolution sampled every ``horizontal_resolution_deg``. Ranges get Gaussian noise of
    ``range_noise_m`` (1 sigma) [m]; each return is dropped with probability ``dropout``;
    a beam hitting an object whose material is in ``transparent_materials`` passes through
    with probability ``glass_transmission``. Noise and dropout are seeded by ``seed`` and
    the sample index, so a rerun gives the same points.
    """

    enabled: bool = True
    offset_m: Vec3 = (0.0, 0.0, 0.3)
    beams: int = Field(16, ge=1, le=1024)
    vertical_fov_deg: tuple[float, float] = (-15.0, 15.0)
    horizontal_resolution_deg: float = Field(2.0, gt=0, le=360)
    min_range_m: float = Field(0.1, ge=0)
    max_range_m: float = Field(50.0, gt=0, le=10_000)
    range_noise_m: float = Field(0.0, ge=0, le=10)
    dropout: float = Field(0.0, ge=0, le=1)
    transparent_materials: list[str] = Field(default_factory=lambda: ["glass"])
    glass_transmission: float = Field(1.0, ge=0, le=1)
    seed: int = Field(0, ge=0, le=2**31 - 1)

    @model_validator(mode="after")
    def _ranges(self) -> LidarConfig:
        lo, hi = self.vertical_fov_deg
        if not -90 <= lo <= hi <= 90:
            raise ValueError("vertical_fov_deg must be [low, high] with -90 <= low <= high <= 90")
        if self.min_range_m >= self.max_range_m:
            raise ValueError("min_range_m must be below max_range_m")
        return self

    @property
    def columns(self) -> int:
        """Azimuth steps per revolution."""
        return max(1, round(360.0 / self.horizontal_resolution_deg))


class VoxelConfig(_Model):
    """SMART's LiDAR voxel grid around the receiver.

    Points within ``radius_m`` [m] of the receiver are quantised to ``cells`` (x, y, z) of
    ``cell_size_m`` [m]; the grid is centred on the receiver horizontally, and vertically
    starts at ``z_min_m`` (absolute [m]; None: centred on the receiver too). ``frame``
    ``world`` keeps the grid axis-aligned; ``heading`` turns it with the receiver heading.
    Occupied cells are 1, empty 0, the transmitter's cell -1 and the receiver's -2.
    """

    enabled: bool = True
    radius_m: float = Field(20.0, gt=0)
    cells: tuple[int, int, int] = (20, 20, 4)
    cell_size_m: Vec3 = (2.0, 2.0, 1.0)
    z_min_m: float | None = None
    frame: Literal["world", "heading"] = "world"

    @model_validator(mode="after")
    def _sizes(self) -> VoxelConfig:
        if min(self.cells) < 1 or max(self.cells) > 1024:
            raise ValueError("cells must be 1..1024 per axis")
        if min(self.cell_size_m) <= 0:
            raise ValueError("cell_size_m must be > 0")
        return self


class SensorsConfig(_Model):
    """Sensors on every receiver sample; each modality can be switched off.

    ``heading_deg`` fixes the receiver heading (about z from +x [deg]); None follows the
    receiver's velocity, then its trajectory direction, then +x.
    """

    heading_deg: float | None = Field(None, ge=-360, le=360)
    cameras: list[CameraConfig] = Field(default_factory=list)
    lidar: LidarConfig | None = None
    voxels: VoxelConfig | None = None
    receiver_sets: list[str] | None = Field(
        None, description="receiver sets with sensors (None: every set)"
    )

    @model_validator(mode="after")
    def _names(self) -> SensorsConfig:
        names = [c.name for c in self.cameras]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"duplicate camera names: {', '.join(dup)}")
        if self.voxels is not None and self.voxels.enabled and self.lidar is None:
            raise ValueError("voxels need a [sensors.lidar] (the grid is built from its points)")
        return self

    def check_sets(self, receivers: Sequence[Any]) -> None:
        """ValueError when ``receiver_sets`` names a set the config does not have."""
        have = [str(getattr(r, "name", "")) for r in receivers]
        for name in self.receiver_sets or ():
            if name not in have:
                raise ValueError(f"sensors.receiver_sets: no receiver set {name!r}; have {have}")

    @property
    def any_enabled(self) -> bool:
        """At least one modality is on."""
        lidar = self.lidar is not None and self.lidar.enabled
        return bool(self.cameras) or lidar


class BoxObstacle(_Model):
    """A static axis-aligned box: centre [m], ``size_m`` = (l along x, w along y, h along z).

    ``material`` is an ITU material name (e.g. ``concrete``, ``metal``, ``wood``) with
    ``thickness_m`` [m] for its transmission coefficient.
    """

    name: str = Field(min_length=1, pattern=_NAME)
    center_m: Vec3
    size_m: Vec3
    material: str = "concrete"
    thickness_m: float = Field(0.1, gt=0, le=100)

    @model_validator(mode="after")
    def _size(self) -> BoxObstacle:
        if min(self.size_m) <= 0:
            raise ValueError("size_m must be > 0 along every axis")
        return self


class DynamicObstacle(_Model):
    """A box moving in a straight line from ``start_m`` to ``end_m`` (centres [m]).

    It moves at constant velocity between ``start_time_s`` and ``end_time_s`` [s] (None:
    the end of the run's trajectories, i.e. ``num_samples * |step| / speed``) and stands
    still before and after. The velocity feeds Sionna's Doppler.
    """

    name: str = Field(min_length=1, pattern=_NAME)
    start_m: Vec3
    end_m: Vec3
    size_m: Vec3
    material: str = "metal"
    thickness_m: float = Field(0.1, gt=0, le=100)
    start_time_s: float = Field(0.0, ge=0)
    end_time_s: float | None = Field(None, gt=0)

    @model_validator(mode="after")
    def _checks(self) -> DynamicObstacle:
        if min(self.size_m) <= 0:
            raise ValueError("size_m must be > 0 along every axis")
        if self.end_time_s is not None and self.end_time_s <= self.start_time_s:
            raise ValueError("end_time_s must be after start_time_s")
        return self


class ObstaclesConfig(_Model):
    """Obstacles placed in the Sionna scene (and seen by the cameras and the LiDAR)."""

    static: list[BoxObstacle] = Field(default_factory=list)
    dynamic: list[DynamicObstacle] = Field(default_factory=list)
    scenario: str = Field("", description="free-text scenario label stored in scenario.json")

    @model_validator(mode="after")
    def _names(self) -> ObstaclesConfig:
        names = [o.name for o in self.static] + [o.name for o in self.dynamic]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"duplicate obstacle names: {', '.join(dup)}")
        return self

    def check_times(self, receivers: Sequence[Any]) -> None:
        """ValueError when a dynamic obstacle has no time span (no end_time_s, no moving rx)."""
        end = trajectory_end_time_s(receivers)
        for d in self.dynamic:
            t1 = d.end_time_s if d.end_time_s is not None else end
            if t1 <= d.start_time_s:
                raise ValueError(
                    f'dynamic obstacle "{d.name}": no time span to move in (end {t1:g} s <= '
                    f"start {d.start_time_s:g} s); give end_time_s, or a trajectory with "
                    "speed_m_per_s > 0"
                )


def trajectory_end_time_s(receivers: Sequence[Any]) -> float:
    """End time [s] of the trajectories: max of ``|end - start| / speed`` (0: none moves).

    ``receivers`` are the config's receiver sets; only ``kind = "trajectory"`` with a speed
    counts (its last sample is one step before this time).
    """
    end = 0.0
    for r in receivers:
        speed = float(getattr(r, "speed_m_per_s", 0.0) or 0.0)
        if getattr(r, "kind", "") == "trajectory" and speed > 0:
            length = float(np.linalg.norm(np.subtract(r.end_m, r.start_m)))
            end = max(end, length / speed)
    return end


def sensors_of(cfg: Any) -> SensorsConfig | None:
    """``cfg.sensors`` when the config has the field (None otherwise or when off)."""
    s = getattr(cfg, "sensors", None)
    return s if isinstance(s, SensorsConfig) else None


def obstacles_of(cfg: Any) -> ObstaclesConfig | None:
    """``cfg.obstacles`` when the config has the field and lists at least one obstacle."""
    o = getattr(cfg, "obstacles", None)
    if isinstance(o, ObstaclesConfig) and (o.static or o.dynamic):
        return o
    return None
