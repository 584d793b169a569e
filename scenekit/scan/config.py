"""The ``scenekit reconstruct`` configuration: every threshold, unknown keys rejected."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, FiniteFloat, field_validator

from scenekit.tomlfile import load_model

__all__ = [
    "AlignConfig",
    "CleanConfig",
    "ReconstructConfig",
    "StructureConfig",
    "load_config",
]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class AlignConfig(_Section):
    """Pose estimation: UKF + scan-to-map registration."""

    prediction: Literal["auto", "imu", "imu_odometry", "odometry", "constant_velocity"] = Field(
        "auto",
        description="auto: imu_odometry (gyro rotation + odometry translation) when imu.csv exists, "
        "else odometry; without odometry.csv: imu, else constant_velocity (registration alone)",
    )
    method: Literal["gicp", "point_to_plane"] = "gicp"
    scan_voxel_m: float = Field(0.08, gt=0, description="scan downsampling for registration [m]")
    map_voxel_m: float = Field(0.08, gt=0, description="map downsampling [m]")
    map_radius_m: float = Field(20.0, gt=0, description="map crop around the prediction [m]")
    corr_factors: tuple[float, ...] = Field(
        (4.0, 1.5), min_length=1, description="ICP stages: max correspondence / scan voxel"
    )
    backface_culling: bool = Field(
        True, description="register only against map surfaces facing the sensor"
    )
    min_fitness: float = Field(0.3, ge=0, le=1, description="below: skip the update")
    max_iterations: int = Field(30, ge=1)
    meas_sigma_pos_m: float = Field(0.01, gt=0, description="registration 1-sigma [m]")
    meas_sigma_rot_deg: float = Field(0.2, gt=0, description="registration 1-sigma [deg]")
    max_range_m: float = Field(25.0, gt=0, description="ignore returns beyond [m]")
    min_range_m: float = Field(0.3, ge=0, description="ignore returns closer than [m] (robot body)")
    terrestrial_max_range_m: float = Field(
        300.0,
        gt=0,
        description="capture = terrestrial_scanner: ignore returns beyond [m] (no minimum); "
        "registered_cloud and airborne captures have no range gate",
    )
    deskew: bool = Field(
        True, description="undo motion during a sweep when scans have per-point time"
    )
    static_s: float = Field(
        0.8, ge=0, description="stationary time before the first scan for levelling [s]"
    )


class CleanConfig(_Section):
    """Outlier removal and downsampling of the global cloud."""

    voxel_m: float = Field(0.03, gt=0, description="output voxel [m]")
    sor_neighbours: int = Field(12, ge=2)
    sor_std_ratio: float = Field(2.5, gt=0)
    remove_dynamic: bool = Field(
        False, description="drop points on moving objects (other scans saw through them)"
    )
    dynamic_voxel_m: float = Field(0.1, gt=0, description="visibility vote grid [m]")
    dynamic_min_votes: int = Field(2, ge=1, description="scans that must see through a voxel")
    dynamic_free_ratio: float = Field(
        2.0, gt=0, description="see-through scans needed per scan with a return in the voxel"
    )
    dynamic_margin_m: float = Field(
        0.25, ge=0, description="a ray must end this far beyond the voxel [m]"
    )
    dynamic_max_rays: int = Field(300_000, ge=1, description="rays traced (seeded subset)")


class StructureConfig(_Section):
    """Planes, walls, openings, clutter."""

    seed: int = 0
    level_to_floor: bool = Field(True, description="rotate the map so the floor plane is level")
    level_max_deg: float = Field(3.0, gt=0, description="largest floor tilt corrected [deg]")
    plane_voxel_m: float = Field(0.05, gt=0, description="cloud voxel for plane fitting [m]")
    ransac_distance_m: float = Field(0.04, gt=0)
    ransac_iterations: int = Field(400, ge=10)
    min_plane_points: int = Field(150, ge=10)
    max_planes: int = Field(60, ge=1)
    max_plane_failures: int = Field(
        30,
        ge=1,
        description="RANSAC rounds whose inliers disagree in normal (clutter) before the plane "
        "search stops; after 5 it goes on only while plane_search_rest_share is unexplained",
    )
    plane_search_rest_share: float = Field(
        0.1,
        ge=0,
        le=1,
        description="share of the cloud still off every plane that keeps the search going "
        "past 5 failed rounds (a large storey's last walls come after its table tops)",
    )
    find_far_faces: bool = Field(
        True,
        description="look for each wall's other face a plausible thickness behind it once the "
        "plane search stops (a partition's room side seen from inside a small room)",
    )
    normal_tol_deg: float = Field(
        30.0, gt=0, le=90, description="plane inliers' normals within [deg]"
    )
    min_top_coverage: float = Field(
        0.5, ge=0, le=1, description="share of a wall's length seen within 0.5 m of the ceiling"
    )
    vertical_tol_deg: float = Field(
        10.0, gt=0, description="wall normals within this of horizontal"
    )
    manhattan_tol_deg: float = Field(
        6.0, gt=0, description="snap walls this close to the dominant axes"
    )
    manhattan_min_share: float = Field(
        0.7, ge=0, le=1, description="share of wall area needed to snap"
    )
    infer_ceiling: bool = Field(
        True,
        description="a ceiling must lie above the sensor path; when none is seen, infer it "
        "from the wall tops and storey_height_prior_m (false: the highest horizontal plane)",
    )
    ceiling_above_sensor_m: float = Field(
        0.3, ge=0, description="a ceiling plane is at least this far above the sensor path [m]"
    )
    storey_height_prior_m: float = Field(
        2.7,
        gt=1.5,
        le=10,
        description="floor-to-ceiling height assumed when no ceiling is seen [m]",
    )
    mounted_devices_m: tuple[tuple[FiniteFloat, FiniteFloat, FiniteFloat], ...] = Field(
        (),
        description="devices known to hang in the building, x y z [m] (access points; "
        "`scenekit run` adds its transmitters): an inferred ceiling over one is raised to "
        "device_clearance_m above it; observed ceilings are kept",
    )
    device_clearance_m: float = Field(
        0.3,
        ge=0,
        le=2,
        description="how far an inferred ceiling clears a mounted device under it [m] "
        "(a ceiling-mounted access point with its bracket)",
    )
    min_wall_length_m: float = Field(0.4, gt=0)
    min_wall_height_m: float = Field(0.8, gt=0)
    wall_gap_m: float = Field(
        0.5, gt=0, description="split a plane where its points leave a gap [m]"
    )
    max_wall_thickness_m: float = Field(0.35, gt=0)
    default_wall_thickness_m: float = Field(0.2, gt=0, description="when only one face is seen [m]")
    thickness_from_reveals: bool = Field(
        True,
        description="a wall seen from one side is at least as thick as its openings' deepest "
        "jamb: use that where it is over default_wall_thickness_m (the shell seen from inside)",
    )
    corner_snap_m: float = Field(
        1.0,
        gt=0,
        description="extend a wall end to a perpendicular wall this close [m] (occluded corners)",
    )
    shell_corner_m: float = Field(
        2.5,
        ge=0,
        description="close the building's shell: extend an exterior wall's free end and the "
        "wall it meets to their corner when both lie this close to it [m] (0: off)",
    )
    merge_offset_m: float = Field(0.06, gt=0, description="merge parallel planes closer than [m]")
    doorway_max_width_m: float = Field(
        1.6, ge=0, description="join collinear walls whose ends are this close (a doorway) [m]"
    )
    grid_m: float = Field(0.1, gt=0, description="opening grid cell [m]")
    opening_min_width_m: float = Field(0.5, gt=0)
    opening_min_height_m: float = Field(0.4, gt=0)
    opening_min_through: float = Field(
        0.5, gt=0, le=1, description="share of rays crossing a cell that pass it"
    )
    door_min_height_m: float = Field(1.7, gt=0)
    door_height_m: float = Field(
        2.1, gt=0, description="height given to a doorway whose top was never seen [m]"
    )
    door_max_sill_m: float = Field(0.15, ge=0)
    doors_closed: bool = Field(True, description="emit door_### quads filling doorways")
    find_closed_doors: bool = Field(
        True,
        description="find closed doors by their leaf set back into the wall (always a door_### "
        "quad); a door flush with the face it is seen from stays wall",
    )
    clutter_eps_m: float = Field(0.12, gt=0, description="DBSCAN radius [m]")
    clutter_min_points: int = Field(40, ge=3)
    clutter_min_height_m: float = Field(0.25, gt=0)
    clutter_margin_m: float = Field(0.08, ge=0, description="keep clutter this far from planes [m]")
    clutter: Literal["boxes", "poisson", "auto"] = Field(
        "boxes",
        description="clutter as wall-aligned boxes, Poisson surfaces, or Poisson when large (auto)",
    )
    clutter_poisson_min_extent_m: float = Field(
        1.0, gt=0, description="auto: Poisson for clusters at least this large [m]"
    )
    clutter_poisson_min_points: int = Field(300, ge=10, description="fewer: a box")
    clutter_poisson_depth: int = Field(7, ge=3, le=12, description="Poisson octree depth")
    clutter_poisson_density_quantile: float = Field(
        0.1, ge=0, lt=1, description="drop Poisson vertices below this density quantile"
    )
    clutter_triangles: int = Field(
        300, ge=12, description="triangle budget per Poisson clutter mesh"
    )


class PlausibilityConfig(_Section):
    """The plausibility gate (``scenekit.scan.plausibility``): codes to skip or re-level."""

    ignore: list[str] = Field(default_factory=list, description="check codes to skip, e.g. RC008")
    level: dict[str, Literal["error", "warning"]] = Field(
        default_factory=dict, description='per-code level, e.g. {RC003 = "error"}'
    )
    min_structure_share: float = Field(
        0.5, ge=0, le=1, description="RC006: least share of cleaned points on planes"
    )
    min_storey_height_m: float = Field(
        1.5, gt=0, description="RC010: a cloud less tall than this [m] is an object or a surface"
    )
    max_storey_span_m: float = Field(
        200.0, gt=0, description="RC010: a cloud wider than this [m] is terrain, not one storey"
    )

    @field_validator("ignore")
    @classmethod
    def _known_ignored(cls, codes: list[str]) -> list[str]:
        return [_known_check(c) for c in codes]

    @field_validator("level")
    @classmethod
    def _known_levels(
        cls, levels: dict[str, Literal["error", "warning"]]
    ) -> dict[str, Literal["error", "warning"]]:
        return {_known_check(c): v for c, v in levels.items()}


def _known_check(code: str) -> str:
    from scenekit.scan.checks import CHECKS

    if code not in CHECKS:
        raise ValueError(f"unknown check {code!r} (known: {', '.join(CHECKS)})")
    return code


class ReconstructConfig(_Section):
    """All stages."""

    align: AlignConfig = AlignConfig()
    clean: CleanConfig = CleanConfig()
    structure: StructureConfig = StructureConfig()
    plausibility: PlausibilityConfig = PlausibilityConfig()
    frequency_hz: float = Field(3.5e9, gt=0, description="material choice frequency [Hz]")
    triangle_budget: int = Field(5000, ge=12)

    def with_devices(self, points: Sequence[Sequence[float]]) -> ReconstructConfig:
        """This config with ``points`` (x, y, z [m]) added to ``structure.mounted_devices_m``
        (each once, after those already there)."""
        known = list(self.structure.mounted_devices_m)
        for p in points:
            xyz = (float(p[0]), float(p[1]), float(p[2]))
            if xyz not in known:
                known.append(xyz)
        if len(known) == len(self.structure.mounted_devices_m):
            return self
        structure = self.structure.model_copy(update={"mounted_devices_m": tuple(known)})
        return self.model_copy(update={"structure": structure})


def load_config(path: Path | None) -> ReconstructConfig:
    """Read a TOML config (sections ``[align]``, ``[clean]``, ``[structure]``); None -> defaults."""
    if path is None:
        return ReconstructConfig()
    return load_model(Path(path), ReconstructConfig, what="reconstruct config")
