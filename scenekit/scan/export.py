"""Named meshes -> a material-ready scene dir (default naming rules, no manual step)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from scenekit.errors import MaterialError
from scenekit.scan.geometry import F64, I64
from scenekit.scene.model import Scene, SceneObject

__all__ = ["named_scene", "write_named_scene"]


def named_scene(
    objects: Mapping[str, tuple[str, F64, I64]],
    *,
    frequency_hz: float | None = None,
    generator: str = "scenekit reconstruct",
    source: str | None = None,
    thickness_m: Mapping[str, tuple[float, str]] | None = None,
) -> Scene:
    """A Scene whose objects get their materials from the default naming rules.

    ``thickness_m`` maps object names to (thickness [m], why) replacing the rule's slab
    thickness (e.g. a wall thickness measured from both of its faces); the provenance says so.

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
    scene = Scene(
        generator=generator,
        source=source,
        objects=tuple(
            SceneObject(name=name, mesh=f"meshes/{name}.ply", category=cat)
            for name, (cat, _, _) in objects.items()
        ),
    )
    result = assign_materials(scene, rules, table, f_hz)
    if result.unmatched or result.no_valid_material:
        bad = result.unmatched + [n for n, _ in result.no_valid_material]
        raise MaterialError(f"no naming rule gives a material to {', '.join(bad)}")
    if not thickness_m:
        return result.scene
    objs = []
    for obj in result.scene.objects:
        if obj.name in thickness_m and obj.material is not None and obj.provenance is not None:
            value, why = thickness_m[obj.name]
            obj = obj.model_copy(
                update={
                    "material": obj.material.model_copy(update={"thickness_m": round(value, 4)}),
                    "provenance": obj.provenance.model_copy(
                        update={"detail": f"{obj.provenance.detail}; thickness {value:.3f} m {why}"}
                    ),
                }
            )
        objs.append(obj)
    return result.scene.model_copy(update={"objects": tuple(objs)})


def write_named_scene(
    objects: Mapping[str, tuple[str, F64, I64]],
    out: Path,
    *,
    frequency_hz: float | None = None,
    overwrite: bool = False,
    generator: str = "scenekit reconstruct",
    source: str | None = None,
    progress: Callable[[], None] | None = None,
    thickness_m: Mapping[str, tuple[float, str]] | None = None,
) -> Scene:
    """Write ``objects`` as a scene dir through the core writer; return the Scene."""
    from scenekit.scene.scenedir import write_scene_dir

    scene = named_scene(
        objects,
        frequency_hz=frequency_hz,
        generator=generator,
        source=source,
        thickness_m=thickness_m,
    )
    meshes = {
        name: (np.asarray(v, dtype=np.float32), np.asarray(f, dtype=np.int64))
        for name, (_, v, f) in objects.items()
    }
    write_scene_dir(scene, meshes, out, overwrite=overwrite, progress=progress)
    return scene
