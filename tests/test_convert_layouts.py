"""``convert`` on the layouts people really have: shared mesh folders, forward references,
includes beside includes, anonymous visual bsdfs (issue 24)."""

from __future__ import annotations

import json
from pathlib import Path
from types import ModuleType

import pytest

from scenekit.scene.mesh_io import write_ply
from tests.test_convert import QUAD_F, QUAD_V, _run, _scene

CONCRETE = '<bsdf type="itu-radio-material" id="c"><string name="type" value="concrete"/></bsdf>'
REAL = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "real-scenes"


def _shared_layout(root: Path) -> Path:
    """Two scenes side by side using one ``shared/meshes`` folder, as the RIS scenes do."""
    (root / "shared" / "meshes").mkdir(parents=True)
    write_ply(root / "shared" / "meshes" / "floor.ply", QUAD_V, QUAD_F)
    return _scene(
        root / "room_a",
        CONCRETE + '<shape type="ply" id="mesh-floor">'
        '<string name="filename" value="../shared/meshes/floor.ply"/><ref id="c"/></shape>',
        meshes=(),
    )


def test_shared_mesh_folder_is_copied_in(rt: ModuleType, tmp_path: Path) -> None:
    src = _shared_layout(tmp_path)
    code, _, err = _run("convert", str(src), "-o", str(tmp_path / "out"))
    assert code == 0, err
    assert "outside the scene folder copied in" in err
    assert (tmp_path / "out" / "meshes" / "floor.ply").is_file()
    scene = rt.load_scene(str(tmp_path / "out" / "scene.xml"), merge_shapes=False)
    assert set(scene.objects) == {"floor"}


def test_no_copy_external_keeps_the_folder_closed(tmp_path: Path) -> None:
    src = _shared_layout(tmp_path)
    code, _, err = _run("convert", str(src), "-o", str(tmp_path / "out"), "--no-copy-external")
    assert code == 2 and "escapes the scene folder" in err and "--copy-external" in err
    assert not (tmp_path / "out").exists()


def test_forward_references_and_emitter_refs(rt: ModuleType, tmp_path: Path) -> None:
    src = _scene(
        tmp_path / "src",
        '<shape type="ply" id="mesh-floor"><string name="filename" value="meshes/floor.ply"/>'
        '<ref id="c"/><ref id="glow"/></shape>' + CONCRETE + '<emitter type="area" id="glow">'
        '<rgb name="radiance" value="1"/></emitter>',
    )
    code, _, err = _run("convert", str(src), "-o", str(tmp_path / "out"))
    assert code == 0, err
    doc = json.loads((tmp_path / "out" / "scene.json").read_text(encoding="utf-8"))
    assert doc["objects"][0]["material"]["itu_type"] == "concrete"
    bad = _scene(
        tmp_path / "bad",
        '<shape type="ply" id="mesh-floor"><string name="filename" value="meshes/floor.ply"/>'
        '<ref id="nowhere"/></shape>' + CONCRETE,
    )
    code, _, err = _run("convert", str(bad), "-o", str(tmp_path / "o2"))
    assert code == 2 and 'undefined id "nowhere"' in err and "scene.xml:2:" in err


def test_anonymous_visual_bsdf_takes_the_default_material(tmp_path: Path) -> None:
    src = _scene(
        tmp_path / "src",
        '<shape type="ply" id="mesh-floor"><string name="filename" value="meshes/floor.ply"/>'
        '<bsdf type="twosided"><bsdf type="diffuse"/></bsdf></shape>',
    )
    code, _, err = _run("convert", str(src), "-o", str(tmp_path / "a"))
    assert code == 2 and "an unnamed twosided bsdf" in err
    code, _, err = _run(
        "convert", str(src), "-o", str(tmp_path / "b"), "--default-material", "concrete"
    )
    assert code == 0, err
    assert "with non-radio an unnamed twosided bsdf: given the default material" in err


def test_include_resolves_beside_the_including_fragment(tmp_path: Path) -> None:
    src = _scene(
        tmp_path / "src",
        '<include filename="parts/shapes.xml"/>',
    )
    parts = tmp_path / "src" / "parts"
    parts.mkdir()
    (parts / "shapes.xml").write_text(
        '<scene version="2.1.0"><include filename="materials.xml"/>'
        '<shape type="ply" id="mesh-floor"><string name="filename" value="meshes/floor.ply"/>'
        '<ref id="c"/></shape></scene>',
        encoding="utf-8",
    )
    (parts / "materials.xml").write_text(
        f'<scene version="2.1.0">{CONCRETE}</scene>', encoding="utf-8"
    )
    code, _, err = _run("convert", str(src), "-o", str(tmp_path / "out"))
    assert code == 0, err


@pytest.mark.skipif(not REAL.is_dir(), reason=f"real data not found at {REAL}")
def test_cbox_from_fragments_converts_and_loads(rt: ModuleType, tmp_path: Path) -> None:
    code, _, err = _run(
        "convert",
        str(REAL / "mi_cbox" / "cbox-rgb.xml"),
        "-o",
        str(tmp_path / "cbox"),
        "--default-material",
        "concrete",
    )
    assert code == 0, err
    scene = rt.load_scene(str(tmp_path / "cbox" / "scene.xml"), merge_shapes=False)
    assert len(scene.objects) == 8
