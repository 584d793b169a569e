"""The plausibility checks' codes, default levels and titles (one table for the config's
validation and for :mod:`scenekit.scan.plausibility`, which runs them)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = ["CHECKS", "Check", "Level"]

Level = Literal["error", "warning"]


@dataclass(frozen=True)
class Check:
    """One plausibility check: its code, default level and what it means."""

    code: str
    level: Level
    title: str


CHECKS: dict[str, Check] = {
    c.code: c
    for c in (
        Check("RC001", "error", "ceiling below the sensor path"),
        Check("RC002", "error", "ceiling below the observed wall tops"),
        Check("RC003", "warning", "ceiling inferred, not observed"),
        Check("RC004", "error", "no walls found"),
        Check("RC005", "error", "floor does not cover the sensor path"),
        Check("RC006", "warning", "little of the cloud explained by structure"),
        Check("RC007", "warning", "furniture object larger than a quarter of the floor"),
        Check("RC008", "warning", "no window or door found in any wall"),
        Check("RC009", "warning", "implausible storey height"),
        Check("RC010", "error", "no storey structure: outdoor or airborne capture, or one object"),
        Check("RC011", "warning", "transmitter at or above the twin's ceiling"),
    )
}
