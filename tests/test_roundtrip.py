"""Round trip: every bundled Sionna scene -> scene dir -> Sionna RT, same names, materials, gains."""

from __future__ import annotations

from pathlib import Path
from types import ModuleType

import pytest

from scenekit.convert import convert_xml
from scenekit.rt.roundtrip import compare_scenes

from .conftest import SIONNA_SCENES, sionna_scene_xml


@pytest.mark.parametrize("name", SIONNA_SCENES)
def test_roundtrip_sionna_example(rt: ModuleType, tmp_path: Path, name: str) -> None:
    src = sionna_scene_xml(name)
    out = tmp_path / name
    report = convert_xml(src, out)
    assert (out / "scene.xml").is_file() and (out / "scene.json").is_file()
    assert len(list((out / "meshes").glob("*.ply"))) == len(report.scene.objects)

    result = compare_scenes(src, out / "scene.xml")
    assert result.names_equal
    assert result.materials_equal
    assert result.receivers_with_paths > 0, (
        f"no receiver of {name} sees a path: placement is useless"
    )
    assert result.same_reachability
    assert result.max_abs_diff_db < 0.01, (
        f"{name}: path gains differ by {result.max_abs_diff_db:.4f} dB"
    )
