"""Named meshes -> a material-ready scene dir (default naming rules, no manual step)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
import numpy.typing as npt

from scenekit.errors import MaterialError
from scenekit.scan.geometry import F64, I64
from scenekit.scene.model import Evidence, Scene, SceneObject

__all__ = ["named_scene", "scene_meshes", "write_named_scene"]


def named_scene(
    objects: Mapping[str, tuple[str, F64, I64]],
    *,
    frequency_hz: float | None = None,
    generator: str = "scenekit reconstruct",
    source: str | None = None,
    evidence: Mapping[str, Evidence] | None = None,
) -> Scene:
    """A Scene whose objects get their materials from the default naming rules.

    ``evidence`` maps object names to what the reconstruction measured (a wall's thickness
    from both of its faces); it is stored on the object, and the assignment uses a measured
    thickness instead of the rule's typical one (``materials.assign.slab_thickness``).

    ``objects`` maps names such as ``wall_012`` to (category, vertices [m], faces). Every
    name must match a default rule (they all do for scenekit's own names); otherwise a
    :class:`MaterialError` names the object.
    """
    from scenekit.materials.assign import assign_materials
    from scenekit.materials.itu import DEFAULT_FREQUENCY_HZ, load_itu_table
    from scenekit.materials.rules import load_naming_rules

    f_hz = DEFAULT_FREQUENCY_HZ if frequency_hz is None else frequency_hz
    table = load_itu_table()
    rules = load_naming_rules(table=table)
    measured = evidence or {}
    scene = Scene(
        generator=generator,
        source=source,
        objects=tuple(
            SceneObject(
                name=name, mesh=f"meshes/{name}.ply", category=cat, evidence=measured.get(name)
            )
            for name, (cat, _, _) in objects.items()
        ),
    )
    result = assign_materials(scene, rules, table, f_hz)
    if result.unmatched or result.no_valid_material:
        bad = result.unmatched + [n for n, _ in result.no_valid_material]
        raise MaterialError(f"no naming rule gives a material to {', '.join(bad)}")
    return result.scene


def write_named_scene(
    objects: Mapping[str, tuple[str, F64, I64]],
    out: Path,
    *,
    frequency_hz: float | None = None,
    overwrite: bool = False,
    generator: str = "scenekit reconstruct",
    source: str | None = None,
    progress: Callable[[], None] | None = None,
    evidence: Mapping[str, Evidence] | None = None,
) -> Scene:
    """Write ``objects`` as a scene dir through the core writer; return the Scene."""
    from scenekit.scene.scenedir import write_scene_dir

    scene = named_scene(
        objects,
        frequency_hz=frequency_hz,
        generator=generator,
        source=source,
        evidence=evidence,
    )
    write_scene_dir(scene, scene_meshes(objects), out, overwrite=overwrite, progress=progress)
    return scene


def scene_meshes(
    objects: Mapping[str, tuple[str, F64, I64]],
) -> dict[str, tuple[npt.NDArray[np.float32], I64]]:
    """The meshes of named ``objects`` as the scene-dir writer takes them (float32 vertices)."""
    return {
        name: (np.asarray(v, dtype=np.float32), np.asarray(f, dtype=np.int64))
        for name, (_, v, f) in objects.items()
    }
