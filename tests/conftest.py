"""Shared fixtures: real Sionna RT on the CPU, the bundled example scenes, scratch folders."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import pytest

SIONNA_SCENES = (
    "box", "box_knife", "box_one_screen", "box_two_screens", "double_reflector",
    "triple_reflector", "simple_reflector", "simple_wedge", "floor_wall",
    "simple_street_canyon", "simple_street_canyon_with_cars", "etoile", "munich",
    "florence", "san_francisco",
)


def sionna_scene_xml(name: str) -> Path:
    """Path of a bundled Sionna RT example scene, found without importing sionna."""
    spec = importlib.util.find_spec("sionna")
    if spec is None or not spec.submodule_search_locations:
        pytest.skip("sionna-rt is not installed")
    root = Path(next(iter(spec.submodule_search_locations)))
    return root / "rt" / "scenes" / name / f"{name}.xml"


@pytest.fixture(scope="session")
def rt() -> ModuleType:
    """``sionna.rt``, imported through scenekit's backend (LLVM on this machine)."""
    from scenekit.rt.backend import import_sionna_rt

    return import_sionna_rt()
