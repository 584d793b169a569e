"""``scenekit convert`` on the inputs people have, and on bad input (clear error, nothing written)."""

from __future__ import annotations

import json
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from typer.testing import CliRunner

from scenekit.cli.main import app
from scenekit.convert import convert_xml
from scenekit.scene.mesh_io import read_mesh, write_ply, write_serialized

runner = CliRunner()

QUAD_V = np.array([[0, 0, 0], [4, 0, 0], [4, 3, 0], [0, 3, 0]], dtype=np.float32)
QUAD_F = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)


def _scene(folder: Path, body: str, meshes: tuple[str, ...] = ("floor",)) -> Path:
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    for name in meshes:
        write_ply(folder / "meshes" / f"{name}.ply", QUAD_V, QUAD_F)
    path = folder / "scene.xml"
    path.write_text(f'<scene version="2.1.0">\n{body}\n</scene>\n', encoding="utf-8")
    return path


def _run(*args: str) -> tuple[int, str, str]:
    result = runner.invoke(app, list(args))
    return result.exit_code, result.stdout, result.stderr


BLENDER_LIKE = """
    <default name="wall_thickness" value="0.25"/>
    <bsdf type="twosided" id="mat-itu_concrete">
        <bsdf type="principled"><rgb name="base_color" value="0.5 0.5 0.5"/></bsdf>
    </bsdf>
    <bsdf type="diffuse" id="itu_glass"><float name="thickness" value="0.006"/></bsdf>
    <bsdf type="radio-material" id="custom">
        <float name="relative_permittivity" value="4.5"/>
        <float name="conductivity" value="0.02"/>
        <float name="thickness" value="$wall_thickness"/>
    </bsdf>
    <shape type="ply" id="mesh-floor">
        <string name="filename" value="meshes/floor.ply"/>
        <ref id="mat-itu_concrete" name="bsdf"/>
    </shape>
    <shape type="obj" id="Window.001">
        <string name="filename" value="meshes/window.obj"/>
        <ref id="itu_glass"/>
    </shape>
    <shape type="serialized" id="mesh-wall">
        <string name="filename" value="meshes/wall.serialized"/>
        <ref id="custom" name="bsdf"/>
    </shape>
    <shape type="rectangle" id="mesh-ceiling">
        <transform name="to_world">
            <scale x="2" y="1.5"/>
            <translate x="2" y="1.5" z="3"/>
        </transform>
        <bsdf type="itu-radio-material" id="ceiling-mat">
            <string name="type" value="ceiling_board"/>
            <float name="thickness" value="0.02"/>
        </bsdf>
    </shape>
"""


def _blender_like(folder: Path) -> Path:
    path = _scene(folder, BLENDER_LIKE)
    (folder / "meshes" / "window.obj").write_text(
        "v 0 0 1\nv 1 0 1\nv 1 0 2\nv 0 0 2\nf 1 2 3 4\n", encoding="utf-8"
    )
    wall_v = np.array([[0, 3, 0], [4, 3, 0], [4, 3, 3], [0, 3, 3]], dtype=np.float32)
    write_serialized(folder / "meshes" / "wall.serialized", wall_v, QUAD_F)
    return path


def test_convert_blender_like_scene_loads_in_sionna(rt: ModuleType, tmp_path: Path) -> None:
    src = _blender_like(tmp_path / "src")
    out = tmp_path / "out"
    code, _, err = _run("convert", str(src), "-o", str(out))
    assert code == 0, err
    assert "legacy name" in err
    doc = json.loads((out / "scene.json").read_text(encoding="utf-8"))
    by_name = {o["name"]: o for o in doc["objects"]}
    assert by_name["floor"]["material"] == {
        "kind": "itu",
        "itu_type": "concrete",
        "thickness_m": 0.1,
        "scattering_coefficient": 0.0,
        "xpd_coefficient": 0.0,
        "color": [0.5, 0.5, 0.5],
    }
    assert by_name["Window.001"]["material"]["itu_type"] == "glass"
    assert by_name["Window.001"]["material"]["thickness_m"] == 0.006
    assert by_name["wall"]["material"]["relative_permittivity"] == 4.5
    assert by_name["wall"]["material"]["thickness_m"] == 0.25  # from <default>
    assert by_name["floor"]["provenance"]["decided_by"] == "source"
    v, _ = read_mesh(out / "meshes" / "ceiling.ply")
    np.testing.assert_allclose(v.min(axis=0), [0, 0, 3])
    np.testing.assert_allclose(v.max(axis=0), [4, 3, 3])
    assert len(read_mesh(out / "meshes" / "Window.001.ply")[1]) == 2  # quad split in two

    scene = rt.load_scene(str(out / "scene.xml"), merge_shapes=False)
    assert sorted(scene.objects) == ["Window.001", "ceiling", "floor", "wall"]
    wall = scene.objects["wall"].radio_material
    assert float(wall.relative_permittivity[0]) == pytest.approx(4.5)
    assert scene.objects["ceiling"].radio_material.itu_type == "ceiling_board"


def test_serialized_reader_matches_mitsuba(rt: ModuleType, tmp_path: Path) -> None:
    import mitsuba as mi

    rng = np.random.default_rng(0)
    v = rng.uniform(-5, 5, (30, 3)).astype(np.float32)
    f = rng.integers(0, 30, (20, 3)).astype(np.int64)
    path = tmp_path / "m.serialized"
    write_serialized(path, v, f)
    mesh = mi.load_dict({"type": "serialized", "filename": str(path)})
    mi_v = np.array(mesh.vertex_positions_buffer()).reshape(-1, 3)
    mi_f = np.array(mesh.faces_buffer()).reshape(-1, 3)
    ours_v, ours_f = read_mesh(path)
    np.testing.assert_array_equal(ours_v, mi_v)
    np.testing.assert_array_equal(ours_f, mi_f)


def test_convert_is_deterministic(tmp_path: Path) -> None:
    src = _blender_like(tmp_path / "src")
    convert_xml(src, tmp_path / "a")
    convert_xml(src, tmp_path / "b")
    for rel in ("scene.xml", "scene.json", "meshes/wall.ply"):
        assert (tmp_path / "a" / rel).read_bytes() == (tmp_path / "b" / rel).read_bytes()


def test_param_override_and_unresolved(tmp_path: Path) -> None:
    src = _blender_like(tmp_path / "src")
    code, _, err = _run("convert", str(src), "-o", str(tmp_path / "o"), "-p", "wall_thickness=0.4")
    assert code == 0, err
    doc = json.loads((tmp_path / "o" / "scene.json").read_text(encoding="utf-8"))
    assert {o["name"]: o for o in doc["objects"]}["wall"]["material"]["thickness_m"] == 0.4
    bad = _scene(
        tmp_path / "bad",
        '<bsdf type="itu-radio-material" id="c"><string name="type" value="$kind"/></bsdf>',
    )
    code, _, err = _run("convert", str(bad), "-o", str(tmp_path / "o2"))
    assert code == 2 and "unresolved parameter $kind" in err and "scene.xml:2:" in err


BAD_CASES = {
    "malformed": (
        '<shape type="ply" id="a"><string name="filename" value="meshes/floor.ply"/>',
        "malformed XML",
    ),
    "doctype": (None, "DOCTYPE"),
    "xinclude": (
        '<xi:include xmlns:xi="http://www.w3.org/2001/XInclude" href="file:///etc/passwd" '
        'parse="text"/>',
        "<xi:include> is not a Mitsuba element",
    ),
    "escape": (
        '<bsdf type="itu-radio-material" id="c"><string name="type" value="concrete"/></bsdf>'
        '<shape type="ply" id="a">\n<string name="filename" value="../../etc/passwd.ply"/>'
        '<ref id="c"/></shape>',
        "escapes the scene folder",
    ),
    "missing_mesh": (
        '<bsdf type="itu-radio-material" id="c"><string name="type" value="concrete"/></bsdf>'
        '<shape type="ply" id="a">\n<string name="filename" value="meshes/nope.ply"/>'
        '<ref id="c"/></shape>',
        "not found",
    ),
    "unknown_itu": (
        '<bsdf type="itu-radio-material" id="c">\n<string name="type" value="concret"/></bsdf>'
        '<shape type="ply" id="a"><string name="filename" value="meshes/floor.ply"/>'
        '<ref id="c"/></shape>',
        'did you mean "concrete"',
    ),
    "band": (
        '<bsdf type="itu-radio-material" id="c">\n<string name="type" value="floorboard"/></bsdf>'
        '<shape type="ply" id="a"><string name="filename" value="meshes/floor.ply"/>'
        '<ref id="c"/></shape>',
        "not defined at 3.5 GHz",
    ),
    "analytic": (
        '<bsdf type="itu-radio-material" id="c"><string name="type" value="concrete"/></bsdf>'
        '\n<shape type="sphere" id="ball"><ref id="c"/></shape>',
        "analytic sphere",
    ),
    "no_material": (
        '<bsdf type="diffuse" id="paint"/><shape type="ply" id="a">'
        '<string name="filename" value="meshes/floor.ply"/><ref id="paint"/></shape>',
        "no radio material",
    ),
    "negative_thickness": (
        '<bsdf type="itu-radio-material" id="c"><string name="type" value="concrete"/>'
        '<float name="thickness" value="-0.1"/></bsdf>',
        "thickness_m",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_input_one_line_error_exit_2_nothing_written(tmp_path: Path, case: str) -> None:
    body, expected = BAD_CASES[case]
    folder = tmp_path / "src"
    if body is None:
        src = _scene(folder, "")
        src.write_text(
            '<?xml version="1.0"?>\n<!DOCTYPE scene [<!ENTITY a "b">]>\n'
            '<scene version="2.1.0">&a;</scene>\n',
            encoding="utf-8",
        )
    else:
        src = _scene(folder, body)
    out = tmp_path / "out"
    code, stdout, err = _run("convert", str(src), "-o", str(out))
    assert code == 2, (stdout, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"error: {src}:"), lines[0]
    assert expected in lines[0]
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["src"]  # no staging debris


def test_frequency_option_checks_band(tmp_path: Path) -> None:
    src = _scene(
        tmp_path / "src",
        '<bsdf type="itu-radio-material" id="b">\n<string name="type" '
        'value="brick"/></bsdf><shape type="ply" id="mesh-wall"><string name="filename" '
        'value="meshes/floor.ply"/><ref id="b"/></shape>',
    )
    code, _, err = _run("convert", str(src), "-o", str(tmp_path / "o"), "--frequency", "60GHz")
    assert code == 2 and "brick" in err and "1-40 GHz" in err.replace("\u2013", "-")
    code, _, err = _run("convert", str(src), "-o", str(tmp_path / "o"), "--frequency", "28GHz")
    assert code == 0, err
    code, _, err = _run("convert", str(src), "-o", str(tmp_path / "o2"), "--frequency", "-3")
    assert code == 2 and "frequency" in err.lower()


def test_existing_output_needs_force_and_keeps_other_folders(tmp_path: Path) -> None:
    src = _blender_like(tmp_path / "src")
    out = tmp_path / "out"
    assert _run("convert", str(src), "-o", str(out))[0] == 0
    code, _, err = _run("convert", str(src), "-o", str(out))
    assert code == 2 and "--force" in err
    assert _run("convert", str(src), "-o", str(out), "--force")[0] == 0
    precious = tmp_path / "precious"
    precious.mkdir()
    (precious / "thesis.tex").write_text("x", encoding="utf-8")
    code, _, err = _run("convert", str(src), "-o", str(precious), "--force")
    assert code == 2 and "not a scene dir" in err
    assert (precious / "thesis.tex").read_text(encoding="utf-8") == "x"


def test_serialized_zlib_bomb_is_refused_not_inflated(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A .serialized mesh that inflates past the cap is a one-line MeshError, read bounded."""
    import struct
    import zlib

    from scenekit.errors import MeshError
    from scenekit.scene import mesh_io

    path = tmp_path / "bomb.serialized"
    body = struct.pack("<I", 0x1000) + b"bomb\0" + struct.pack("<QQ", 10**6, 10**6)
    path.write_bytes(struct.pack("<HH", 0x041C, 4) + zlib.compress(body + b"\0" * (8 << 20), 9))
    assert path.stat().st_size < 64 * 1024  # 8 MiB of zeros, deflated
    monkeypatch.setattr(mesh_io, "MAX_SERIALIZED_BYTES", 1 << 20)
    with pytest.raises(MeshError, match="inflates to more than 1 MiB"):
        mesh_io.read_serialized(path)
