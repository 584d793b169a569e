"""Sionna RT's bundled example scenes, found without importing sionna (``sionna:<name>``)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

from scenekit.errors import ScenekitError

SIONNA_SCENES = (
    "box",
    "box_knife",
    "box_one_screen",
    "box_two_screens",
    "double_reflector",
    "triple_reflector",
    "simple_reflector",
    "simple_wedge",
    "floor_wall",
    "simple_street_canyon",
    "simple_street_canyon_with_cars",
    "etoile",
    "munich",
    "florence",
    "san_francisco",
)
"""The 15 example scenes shipped with sionna-rt 2.2."""

PREFIX = "sionna:"


def sionna_scenes_dir() -> Path:
    """``<site-packages>/sionna/rt/scenes``."""
    spec = importlib.util.find_spec("sionna")
    if spec is None or not spec.submodule_search_locations:
        raise ScenekitError("sionna-rt is not installed", hint="pip install 'sionna-rt==2.2.*'")
    return Path(next(iter(spec.submodule_search_locations))) / "rt" / "scenes"


def sionna_example_xml(name: str) -> Path:
    """The XML file of example scene ``name`` (e.g. ``munich``)."""
    if name not in SIONNA_SCENES:
        raise ScenekitError(
            f"unknown Sionna example scene {name!r}",
            hint=f"choose one of: {', '.join(SIONNA_SCENES)}",
        )
    return sionna_scenes_dir() / name / f"{name}.xml"


def resolve_scene_arg(text: str) -> Path:
    """A scene argument: a path, or ``sionna:<name>`` for a bundled example."""
    if text.startswith(PREFIX):
        return sionna_example_xml(text[len(PREFIX) :])
    return Path(text)
