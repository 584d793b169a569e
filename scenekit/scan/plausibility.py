"""Plausibility gate: checks every reconstruction must pass before its twin is trusted.

A twin can be wrong in ways no error stops: a ceiling put at a table top under a level
LiDAR, a hall with no walls, a floor that does not cover the path the robot walked. Each
check has a lint-style code (``RC###``), a default level (``error`` stops ``scenekit run``
before it simulates; ``warning`` is reported) and a one-line explanation with the numbers.
``[plausibility]`` in the reconstruct config ignores codes or changes their level, as
``[lint]`` does for lint rules.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from scenekit.scan.checks import CHECKS, Check, Level
from scenekit.scan.config import PlausibilityConfig
from scenekit.scan.geometry import F64, mesh_area
from scenekit.scan.structure import Structure

__all__ = [
    "CHECKS",
    "Check",
    "PlausibilityFinding",
    "check_structure",
    "errors_of",
    "findings",
    "no_storey_reason",
]


@dataclass(frozen=True)
class PlausibilityFinding:
    """A failed check: code, level (after the config), and a one-line message with numbers."""

    code: str
    level: Level
    title: str
    message: str

    def line(self) -> str:
        """``error RC001 ceiling below the sensor path: ...`` (how the CLI prints it)."""
        return f"{self.level} {self.code} {self.title}: {self.message}"

    def to_json(self) -> dict[str, str]:
        """Plain data for report.json."""
        return asdict(self)


def errors_of(findings: list[PlausibilityFinding]) -> list[PlausibilityFinding]:
    """The findings at level ``error``."""
    return [f for f in findings if f.level == "error"]


def _inside_share(xy: F64, corners: F64) -> float:
    """Share of the points ``xy`` (K,2) inside the convex quad ``corners`` (4,2), 5 cm slack."""
    inside = np.ones(len(xy), dtype=bool)
    for i in range(4):
        a, b = corners[i], corners[(i + 1) % 4]
        edge = b - a
        normal = np.array([-edge[1], edge[0]]) / max(float(np.linalg.norm(edge)), 1e-12)
        side = (xy - a) @ normal
        centre_side = (corners.mean(axis=0) - a) @ normal
        inside &= side * np.sign(centre_side) >= -0.05
    return float(inside.mean()) if len(xy) else 1.0


def no_storey_reason(capture: str, cloud: F64 | None, cfg: PlausibilityConfig) -> str | None:
    """Why ``cloud`` (N,3) [m] is no storey (RC010), or None when it may be one."""
    if capture == "airborne":
        return (
            'the bundle is an airborne capture (bundle.toml capture = "airborne"): terrain and '
            "canopy seen from above have no floor, walls and ceiling to reconstruct"
        )
    if cloud is None or len(cloud) < 10:
        return None
    lo = np.percentile(cloud, 0.5, axis=0)
    hi = np.percentile(cloud, 99.5, axis=0)
    size = hi - lo
    span = float(max(size[0], size[1]))
    if size[2] < cfg.min_storey_height_m:
        return (
            f"the cloud is {size[0]:.2f} x {size[1]:.2f} m and only {size[2]:.2f} m tall "
            f"(< min_storey_height_m {cfg.min_storey_height_m:g} m): a surface or an object, "
            "not a room"
        )
    if span > cfg.max_storey_span_m:
        return (
            f"the cloud spans {size[0]:.0f} x {size[1]:.0f} m (> max_storey_span_m "
            f"{cfg.max_storey_span_m:g} m) and {size[2]:.0f} m tall: outdoor terrain or a site, "
            "not one storey (import it with --capture airborne, or raise max_storey_span_m)"
        )
    return None


def check_structure(
    structure: Structure,
    sensor_path: F64,
    points_clean: int,
    cfg: PlausibilityConfig,
    *,
    capture: str = "spinning_lidar",
    cloud: F64 | None = None,
) -> list[PlausibilityFinding]:
    """Run every check on a reconstruction; ``sensor_path`` (S,3) are the sensor positions [m].

    ``points_clean`` is the size of the cleaned cloud the structure was extracted from;
    ``capture`` (the bundle's kind) and ``cloud`` (that cleaned cloud, (N,3) [m]) feed RC010.
    """
    found: list[tuple[str, str]] = []
    storey = no_storey_reason(capture, cloud, cfg)
    if storey is not None:
        found.append(("RC010", storey))
    floor_z, ceiling_z = structure.floor_z, structure.ceiling_z
    sensor_top = float(sensor_path[:, 2].max()) if len(sensor_path) else None
    if sensor_top is not None and ceiling_z <= sensor_top + 0.1:
        found.append(
            (
                "RC001",
                f"ceiling at {ceiling_z:.2f} m, sensor up to {sensor_top:.2f} m: the ceiling plane "
                "is probably a table or shelf seen from below (set structure.infer_ceiling = true)",
            )
        )
    if structure.wall_top_z is not None and ceiling_z < structure.wall_top_z - 0.2:
        found.append(
            (
                "RC002",
                f"ceiling at {ceiling_z:.2f} m but walls have returns up to "
                f"{structure.wall_top_z:.2f} m: walls would be cut below their tops",
            )
        )
    if structure.ceiling_inferred is not None:
        found.append(("RC003", structure.ceiling_inferred))
    else:
        guessed = [(name, r) for name, r in structure.rooms if r.inferred is not None]
        if guessed:  # some rooms' ceilings seen, these not: the radio map under them is a guess
            area = sum(r.area_m2 for _, r in guessed)
            total = sum(r.area_m2 for _, r in structure.rooms)
            names = ", ".join(f"{name} at {r.ceiling_z:.2f} m" for name, r in guessed)
            found.append(
                (
                    "RC003",
                    f"no ceiling plane seen over {len(guessed)} of {len(structure.rooms)} rooms "
                    f"({area:.0f} of {total:.0f} m^2): {names}, from their wall tops, the "
                    "transmitters under them or storey_height_prior_m",
                )
            )
    if not structure.walls:
        found.append(
            (
                "RC004",
                "no wall passed the wall tests: the twin has no walls, so every path is "
                "line of sight (large halls: walls far away behind clutter)",
            )
        )
    floor = [v for c, v, _ in structure.objects.values() if c == "floor"]
    floor_area = sum(mesh_area(v, f) for c, v, f in structure.objects.values() if c == "floor")
    if floor and len(sensor_path):
        # a floor under 1 m^2 (one wall's extent: a degenerate quad) covers nothing
        share = _inside_share(sensor_path[:, :2], floor[0][:4, :2]) if floor_area >= 1.0 else 0.0
        if share < 0.9:
            found.append(
                (
                    "RC005",
                    f"only {share:.0%} of the sensor positions lie over the floor "
                    f"({floor_area:.1f} m^2): walls or the floor extent are missing",
                )
            )
    if points_clean > 0:
        share = 1.0 - structure.clutter_points / points_clean
        if share < cfg.min_structure_share:
            found.append(
                (
                    "RC006",
                    f"structure explains {share:.0%} of the cleaned points "
                    f"(< {cfg.min_structure_share:.0%}): walls or ceilings were probably missed",
                )
            )
    if floor_area > 0:
        sizes = {
            name: float(np.ptp(v[:, 0]) * np.ptp(v[:, 1]))
            for name, (c, v, _) in structure.objects.items()
            if c == "furniture"
        }
        if sizes:
            name = max(sizes, key=lambda k: sizes[k])
            if sizes[name] > 0.25 * floor_area:
                found.append(
                    (
                        "RC007",
                        f"{name} covers {sizes[name]:.1f} m^2, {sizes[name] / floor_area:.0%} of "
                        f"the floor: probably a missed ceiling or wall, not furniture",
                    )
                )
    if structure.walls and not any(w.openings for w in structure.walls):
        found.append(
            ("RC008", f"{len(structure.walls)} walls and not one opening: rooms without doors")
        )
    height = ceiling_z - floor_z
    if not 2.0 <= height <= 12.0:
        found.append(
            ("RC009", f"floor to ceiling {height:.2f} m (expected 2.0-12.0 m for a storey)")
        )
    return findings(found, cfg)


def findings(found: list[tuple[str, str]], cfg: PlausibilityConfig) -> list[PlausibilityFinding]:
    """(code, message) pairs as findings at their configured levels (ignored codes dropped)."""
    out: list[PlausibilityFinding] = []
    for code, message in found:
        if code in cfg.ignore:
            continue
        check = CHECKS[code]
        level: Level = cfg.level.get(code, check.level)
        out.append(PlausibilityFinding(code, level, check.title, message))
    return out
