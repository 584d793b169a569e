"""Scenes built from ``<include>``s are linted as Mitsuba assembles them (issue 24)."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from scenekit.cli.main import app
from scenekit.lint.engine import FileResult, lint_file, lint_paths
from scenekit.lint.runconfig import CliOverrides
from scenekit.scene import ply

from .helpers import QUAD, run_settings, write_ply

CONCRETE = (
    '    <bsdf type="itu-radio-material" id="{id}">\n'
    '        <string name="type" value="concrete"/>\n'
    "    </bsdf>\n"
)
SHAPE = (
    '    <shape type="ply" id="mesh-{id}">\n'
    '        <string name="filename" value="meshes/tri.ply"/>\n'
    '        <ref id="{mat}"/>\n'
    "    </shape>\n"
)


def _xml(*parts: str) -> str:
    return '<scene version="2.1.0">\n' + "".join(parts) + "</scene>\n"


def _layout(root: Path, main: str, fragments: dict[str, str]) -> Path:
    (root / "meshes").mkdir(parents=True, exist_ok=True)
    write_ply(root / "meshes" / "tri.ply", QUAD, [[0, 1, 2], [1, 3, 2]])
    for name, text in fragments.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text, encoding="utf-8")
    path = root / "scene.xml"
    path.write_text(main, encoding="utf-8")
    return path


def _codes(result: FileResult | None) -> list[tuple[str, str, int]]:
    assert result is not None
    return [(f.code, f.path.name, f.start.line) for f in result.findings]


def test_ids_are_shared_across_fragments_and_findings_land_in_the_fragment(
    tmp_path: Path,
) -> None:
    main = _layout(
        tmp_path,
        _xml(
            '    <include filename="parts/materials.xml"/>\n',
            '    <include filename="parts/shapes.xml"/>\n',
        ),
        {
            "parts/materials.xml": _xml(CONCRETE.format(id="c"), CONCRETE.format(id="spare")),
            "parts/shapes.xml": _xml(SHAPE.format(id="a", mat="c"), SHAPE.format(id="b", mat="x")),
        },
    )
    found = _codes(lint_file(main, run_settings()))
    # the dangling ref is on line 8 of shapes.xml; the unused bsdf on line 5 of materials.xml
    assert ("SK006", "shapes.xml", 8) in found
    assert ("SK116", "materials.xml", 5) in found
    assert not any(code == "SK006" and line == 4 for code, _, line in found)  # "c" resolved


def test_fix_never_edits_a_fragment(tmp_path: Path) -> None:
    fragment = _xml(CONCRETE.format(id="spare"), CONCRETE.format(id="c"))
    main = _layout(
        tmp_path,
        _xml(
            '    <include filename="parts/materials.xml"/>\n',
            CONCRETE.format(id="unused_here"),
            SHAPE.format(id="a", mat="c"),
        ),
        {"parts/materials.xml": fragment},
    )
    result = lint_file(main, run_settings(), fix=True)
    assert result is not None and result.fixed == 1  # the main file's unused bsdf
    assert "unused_here" not in main.read_text(encoding="utf-8")
    assert (tmp_path / "parts" / "materials.xml").read_text(encoding="utf-8") == fragment
    left = [f for f in result.findings if f.code == "SK116"]
    assert [f.path.name for f in left] == ["materials.xml"] and left[0].fix is None


def test_legacy_ids_in_fragments_are_not_rewritten_by_sionna(tmp_path: Path) -> None:
    main = _layout(
        tmp_path,
        _xml('    <include filename="parts/m.xml"/>\n', SHAPE.format(id="a", mat="mat-itu_wood")),
        {"parts/m.xml": _xml('    <bsdf type="diffuse" id="mat-itu_wood"/>\n')},
    )
    assert ("SK103", "scene.xml", 5) in _codes(lint_file(main, run_settings()))


def test_cycles_missing_and_broken_fragments(tmp_path: Path) -> None:
    main = _layout(
        tmp_path,
        _xml(
            '    <include filename="parts/loop.xml"/>\n',
            '    <include filename="parts/missing.xml"/>\n',
            '    <include filename="parts/broken.xml"/>\n',
            SHAPE.format(id="a", mat="defined_nowhere"),
        ),
        {
            "parts/loop.xml": _xml('    <include filename="loop.xml"/>\n'),
            "parts/broken.xml": "<scene version='2.1.0'><bsdf>\n</scene>\n",
        },
    )
    result = lint_file(main, run_settings())
    assert result is not None
    messages = {(f.code, f.path.name): " ".join(f.message.split()) for f in result.findings}
    assert "includes itself" in messages[("SK009", "loop.xml")]
    assert "not found" in messages[("SK009", "scene.xml")]
    assert "malformed XML" in messages[("SK001", "broken.xml")]
    assert "\n" not in messages[("SK001", "broken.xml")]
    assert not any(f.code == "SK006" for f in result.findings)  # ids unknown: stay quiet


def test_folder_scan_lints_fragments_only_inside_their_scene(tmp_path: Path) -> None:
    fragments = {
        "fragments/materials.xml": _xml(CONCRETE.format(id="c")),
        "fragments/spare.xml": _xml(CONCRETE.format(id="only_in_a_spare_file")),
        "fragments/shapes.xml": _xml(SHAPE.format(id="a", mat="c")),
    }
    main = _layout(
        tmp_path / "one",
        _xml(
            '    <include filename="fragments/materials.xml"/>\n',
            '    <include filename="fragments/shapes.xml"/>\n',
        ),
        fragments,
    )
    (main.parent / "two.xml").write_text(main.read_text(encoding="utf-8"), encoding="utf-8")
    results, skipped = lint_paths([tmp_path / "one"], run_settings(), fix=True)
    assert sorted(r.path.name for r in results) == ["scene.xml", "two.xml"]
    assert skipped == 3 and all(not r.findings for r in results)
    assert "only_in_a_spare_file" in (main.parent / "fragments" / "spare.xml").read_text()
    results, _ = lint_paths([tmp_path / "one" / "fragments"], run_settings(), fix=True)
    assert results == []  # the scene one folder up includes them


def test_a_fragment_shared_by_two_scenes_is_reported_once(tmp_path: Path) -> None:
    main = _layout(
        tmp_path,
        _xml('    <include filename="parts/shapes.xml"/>\n', CONCRETE.format(id="c")),
        {"parts/shapes.xml": _xml(SHAPE.format(id="a", mat="typo"))},
    )
    (tmp_path / "copy.xml").write_text(main.read_text(encoding="utf-8"), encoding="utf-8")
    results, _ = lint_paths([tmp_path], run_settings())
    reported = [f for r in results for f in r.findings if f.code == "SK006"]
    assert len(reported) == 1
    assert all(any(f.code == "SK006" for f in r.verdict) for r in results)


def test_search_path_folders(tmp_path: Path) -> None:
    main = _layout(
        tmp_path,
        _xml(
            '    <path value="assets"/>\n', CONCRETE.format(id="c"), SHAPE.format(id="a", mat="c")
        ),
        {},
    )
    (tmp_path / "meshes" / "tri.ply").rename(tmp_path / "tri.ply")
    (tmp_path / "meshes").rmdir()
    (tmp_path / "assets" / "meshes").mkdir(parents=True)
    (tmp_path / "tri.ply").rename(tmp_path / "assets" / "meshes" / "tri.ply")
    assert _codes(lint_file(main, run_settings())) == []  # found through <path>
    (tmp_path / "assets" / "meshes" / "tri.ply").rename(tmp_path / "tri.ply")
    for p in (tmp_path / "assets" / "meshes", tmp_path / "assets"):
        p.rmdir()
    assert [c for c, _, _ in _codes(lint_file(main, run_settings()))] == ["SK009", "SK401"]


def test_outside_meshes_are_checked_and_can_be_allowed(tmp_path: Path) -> None:
    shared = tmp_path / "shared"
    shared.mkdir()
    write_ply(shared / "floor.ply", QUAD, [[0, 1, 2]])
    body = CONCRETE.format(id="c") + (
        '    <shape type="ply" id="mesh-a"><string name="filename" value="../shared/floor.ply"/>'
        '<ref id="c"/></shape>\n'
        '    <shape type="ply" id="mesh-b"><string name="filename" value="../shared/gone.ply"/>'
        '<ref id="c"/></shape>\n'
    )
    main = _layout(tmp_path / "scene", _xml(body), {})
    found = [c for c, _, _ in _codes(lint_file(main, run_settings()))]
    assert found == ["SK402", "SK401", "SK402"]  # gone.ply: escapes *and* missing
    allowed = run_settings(CliOverrides(allow_outside=[shared]))
    assert [c for c, _, _ in _codes(lint_file(main, allowed))] == ["SK401"]
    r = CliRunner().invoke(app, ["lint", str(main), "--allow-outside", str(shared)])
    assert r.exit_code == 1 and "SK402" not in r.stdout and "gone.ply" in r.stdout
    r = CliRunner().invoke(app, ["lint", str(main), "--allow-outside", str(tmp_path / "typo")])
    assert r.exit_code == 2 and "is not a folder" in r.stderr


def _per_face_ply(path: Path, ascii_: bool) -> None:
    """Mitsuba's own layout: per-face colour *after* the index list, plus an edge element."""
    header = (
        f"ply\nformat {'ascii' if ascii_ else 'binary_little_endian'} 1.0\n"
        "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 2\nproperty uchar flags\nproperty list uchar int vertex_indices\n"
        "property float color_0\nproperty double weight\n"
        "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n"
    ).encode()
    faces = [[0, 1, 2], [1, 3, 2]]
    if ascii_:
        body = "".join(f"{x} {y} {z}\n" for x, y, z in QUAD)
        body += "".join(f"7 3 {a} {b} {c} 0.5 1.0\n" for a, b, c in faces) + "0 1\n"
        path.write_bytes(header + body.encode())
        return
    data = header + np.asarray(QUAD, "<f4").tobytes()
    for f in faces:
        data += struct.pack("<BB3ifd", 7, 3, *f, 0.5, 1.0)
    path.write_bytes(data + struct.pack("<2i", 0, 1))


def test_ply_with_per_face_properties(tmp_path: Path) -> None:
    for ascii_ in (False, True):
        path = tmp_path / f"faces_{ascii_}.ply"
        _per_face_ply(path, ascii_)
        data = path.read_bytes()
        body = ply.read_body(data, ply.read_header(data))
        assert body.triangles.tolist() == [[0, 1, 2], [1, 3, 2]] and body.face_sizes is None
    # a quad among them takes the record-by-record path
    data = bytearray((tmp_path / "faces_False.ply").read_bytes())
    header = data[: data.index(b"end_header\n") + 11]
    quad = bytes(header).replace(b"element face 2", b"element face 1")
    quad += np.asarray(QUAD, "<f4").tobytes()
    quad += struct.pack("<BB4ifd", 7, 4, 0, 1, 3, 2, 0.5, 1.0) + struct.pack("<2i", 0, 1)
    body = ply.read_body(bytes(quad), ply.read_header(bytes(quad)))
    assert body.face_sizes is not None and body.face_sizes.tolist() == [4]
