"""Shared fixtures: real Sionna RT on the CPU, the bundled example scenes, scratch folders."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import pytest

from scenekit.rt.examples import SIONNA_SCENES, sionna_example_xml

__all__ = ["SIONNA_SCENES", "sionna_scene_xml"]


def sionna_scene_xml(name: str) -> Path:
    """Path of a bundled Sionna RT example scene (skips when sionna-rt is absent)."""
    if importlib.util.find_spec("sionna") is None:
        pytest.skip("sionna-rt is not installed")
    return sionna_example_xml(name)


@pytest.fixture(scope="session")
def rt() -> ModuleType:
    """``sionna.rt``, imported through scenekit's backend (LLVM on this machine)."""
    from scenekit.rt.backend import import_sionna_rt

    return import_sionna_rt()
