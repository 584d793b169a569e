"""``scenekit convert``: any Mitsuba XML scene Sionna could read -> a normalised scene dir."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from scenekit.materials.itu import DEFAULT_FREQUENCY_HZ, ItuTable, load_itu_table
from scenekit.materials.validity import check_scene_materials
from scenekit.scene.from_xml import xml_to_scene
from scenekit.scene.mitsuba_xml import read_mitsuba_xml
from scenekit.scene.model import RadioMaterialSpec, Scene
from scenekit.scene.scenedir import write_scene_dir

__all__ = ["ConvertReport", "convert_xml"]


@dataclass
class ConvertReport:
    """What ``convert`` produced and what it had to change on the way."""

    scene: Scene
    out: Path
    changes: list[str] = field(default_factory=list)


def convert_xml(
    src: Path,
    out: Path,
    *,
    params: Mapping[str, str] | None = None,
    default_material: RadioMaterialSpec | None = None,
    frequency_hz: float = DEFAULT_FREQUENCY_HZ,
    overwrite: bool = False,
    table: ItuTable | None = None,
    progress: Callable[[int, int], None] | None = None,
    copy_external: bool = True,
) -> ConvertReport:
    """Read ``src``, check it, and write the scene dir ``out`` (all or nothing).

    ``progress(done, total)`` is called as objects are written. ``copy_external`` brings
    meshes the user owns from outside the scene folder (a shared ``../meshes``) into ``out``;
    off, such a path is an error (for scenes from untrusted sources).
    """
    xml = read_mitsuba_xml(src, params, copy_external=copy_external)
    scene, meshes, changes = xml_to_scene(xml, default_material)
    lines = {s.name: s.material.line for s in xml.shapes if s.material is not None}
    check_scene_materials(
        scene,
        table or load_itu_table(),
        frequency_hz,
        source=Path(src),
        lines=lines,
        require_material=False,
    )
    total, done = len(scene.objects), [0]

    def step() -> None:
        done[0] += 1
        if progress is not None:
            progress(done[0], total)

    write_scene_dir(scene, meshes, out, overwrite=overwrite, progress=step)
    return ConvertReport(scene=scene, out=out, changes=changes)
