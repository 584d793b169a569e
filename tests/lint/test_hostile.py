"""Hostile input: every case is a finding (or a clean user error) in well under a second."""

from __future__ import annotations

import json
import os
import socket
from collections.abc import Iterator
from pathlib import Path

import pytest

from scenekit.lint import engine
from scenekit.lint.engine import lint_file

from .helpers import run_settings

GOOD_TAIL = '<shape type="cube" id="c"><ref id="m"/></shape></scene>'


@pytest.fixture(autouse=True)
def no_network(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """Any attempt to open a connection fails the test."""

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("the linter tried to use the network")

    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setattr(socket, "create_connection", refuse)
    yield


def _lint(path: Path) -> list[tuple[str, str]]:
    # How fast each hostile file is refused is measured in bench/lint.py, not asserted here.
    result = lint_file(path, run_settings())
    assert result is not None
    return [(f.code, f.message) for f in result.findings]


def test_billion_laughs(tmp_path: Path) -> None:
    ents = '<!ENTITY lol "lol">' + "".join(
        f'<!ENTITY lol{i} "{"&lol{};".format(i - 1 if i > 1 else "") * 10}">' for i in range(1, 10)
    )
    p = tmp_path / "bomb.xml"
    p.write_text(
        f'<?xml version="1.0"?><!DOCTYPE scene [{ents}]><scene version="2.1.0">&lol9;</scene>'
    )
    assert [c for c, _ in _lint(p)] == ["SK002"]


def test_external_entity_is_never_read(tmp_path: Path) -> None:
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-VALUE")
    for body in ('<float name="x" value="&x;"/>', "&x;"):
        p = tmp_path / "xxe.xml"
        p.write_text(
            f'<!DOCTYPE scene [<!ENTITY x SYSTEM "file://{secret}">]><scene version="2.1.0">{body}</scene>'
        )
        found = _lint(p)
        assert [c for c, _ in found] in (["SK002"], ["SK001"])
        assert all("TOP-SECRET" not in m for _, m in found)


def test_external_dtd_over_network_is_not_fetched(tmp_path: Path) -> None:
    p = tmp_path / "dtd.xml"
    p.write_text('<!DOCTYPE scene SYSTEM "http://198.51.100.7/evil.dtd"><scene version="2.1.0"/>')
    assert [c for c, _ in _lint(p)] == ["SK002"]


def test_parameter_entity(tmp_path: Path) -> None:
    p = tmp_path / "pe.xml"
    p.write_text(
        '<!DOCTYPE scene [<!ENTITY % pe SYSTEM "http://198.51.100.7/x.dtd"> %pe;]>'
        '<scene version="2.1.0"/>'
    )
    assert [c for c, _ in _lint(p)] in (["SK002"], ["SK001"])


def test_deeply_nested(tmp_path: Path) -> None:
    for depth in (100, 100_000):
        p = tmp_path / f"deep{depth}.xml"
        p.write_text('<scene version="2.1.0">' + "<a>" * depth + "</a>" * depth + "</scene>")
        found = _lint(p)
        assert [c for c, _ in found] == ["SK001"], found


def test_huge_text_node(tmp_path: Path) -> None:
    p = tmp_path / "huge.xml"
    p.write_bytes(b'<scene version="2.1.0"><a>' + b"x" * (11 * 2**20) + b"</a></scene>")
    assert [c for c, _ in _lint(p)] == ["SK001"]


def test_file_over_the_size_cap(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from scenekit.lint import parse

    monkeypatch.setattr(engine, "MAX_XML_BYTES", 1 << 20)
    monkeypatch.setattr(parse, "MAX_XML_BYTES", 1 << 20)
    p = tmp_path / "big.xml"
    with p.open("wb") as fh:
        fh.write(b'<scene version="2.1.0">')
        fh.write(b"<!-- padding -->\n" * 200_000)
        fh.write(b"</scene>")
    found = _lint(p)
    assert [c for c, _ in found] == ["SK001"] and "larger than" in found[0][1]


def test_binary_garbage(tmp_path: Path) -> None:
    p = tmp_path / "garbage.xml"
    p.write_bytes(os.urandom(4096))
    assert [c for c, _ in _lint(p)] in (["SK003"], ["SK001"])
    p.write_bytes(b"\x00" * 100)
    assert [c for c, _ in _lint(p)] == ["SK001"]


def test_non_utf8(tmp_path: Path) -> None:
    p = tmp_path / "latin1.xml"
    p.write_bytes(
        b'<?xml version="1.0" encoding="ISO-8859-1"?>\n<scene version="2.1.0"><!-- caf\xe9 --></scene>'
    )
    found = _lint(p)
    assert [c for c, _ in found] == ["SK003"] and "0xe9" in found[0][1]
    p.write_bytes('<scene version="2.1.0"/>'.encode("utf-16"))
    assert [c for c, _ in _lint(p)] == ["SK003"]


def test_utf8_bom_is_fine(tmp_path: Path) -> None:
    p = tmp_path / "bom.xml"
    p.write_bytes(b"\xef\xbb\xbf" + b'<scene version="2.1.0"/>')
    assert _lint(p) == []


def test_empty_and_truncated(tmp_path: Path) -> None:
    for text in ("", "<scene", '<scene version="2.1.0"><shape>'):
        p = tmp_path / "t.xml"
        p.write_text(text)
        assert [c for c, _ in _lint(p)] == ["SK001"], text


def test_not_a_scene_is_skipped(tmp_path: Path) -> None:
    p = tmp_path / "pom.xml"
    p.write_text("<project><modelVersion>4.0.0</modelVersion></project>")
    assert lint_file(p, run_settings()) is None


def test_explicitly_named_non_scene_is_an_error(tmp_path: Path) -> None:
    """`scenekit lint page.xml` on an HTML file: exit 2, not "All clean: 0 scenes checked"."""
    from typer.testing import CliRunner

    from scenekit.cli.main import app

    page = tmp_path / "page.xml"
    page.write_text("<html><body>not a scene</body></html>")
    res = CliRunner().invoke(app, ["lint", str(page)])
    assert res.exit_code == 2
    assert "not a Mitsuba scene" in res.output and "All clean" not in res.output
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "pom.xml").write_text("<project/>")  # found in a folder: skipped
    res = CliRunner().invoke(app, ["lint", str(tmp_path / "sub")])
    assert res.exit_code == 0 and "0 scenes checked" in res.output


def test_missing_file_is_a_user_error(tmp_path: Path) -> None:
    from scenekit.errors import ScenekitError

    with pytest.raises(ScenekitError, match="file not found"):
        lint_file(tmp_path / "nope.xml", run_settings())


def test_unicode_columns(tmp_path: Path) -> None:
    p = tmp_path / "u.xml"
    p.write_text(
        '<scene version="2.1.0"><!-- ünïcödé --><bsdf type="itu-radio-material" id="é">'
        '<string name="type" value="concret"/></bsdf>' + GOOD_TAIL.replace('"m"', '"é"'),
        "utf-8",
    )
    result = lint_file(p, run_settings())
    assert result is not None
    f = next(f for f in result.findings if f.code == "SK102")
    line = p.read_text("utf-8").splitlines()[f.start.line - 1]
    assert line[f.start.column - 1 : f.end.column - 1] == "concret"


def test_directory_search_finds_hostile_scenes(tmp_path: Path) -> None:
    from scenekit.lint.engine import lint_paths

    (tmp_path / "bomb.xml").write_text(
        '<!DOCTYPE scene [<!ENTITY a "b">]>\n<scene version="2.1.0">&a;</scene>'
    )
    (tmp_path / "long_header.xml").write_text("<!-- <bsdf> " + "x" * 10_000 + " -->\n<scene/>")
    (tmp_path / "other.xml").write_text("<!-- <scene> --><project/>")
    results, skipped = lint_paths([tmp_path], run_settings())
    got = {r.path.name: [f.code for f in r.findings] for r in results}
    assert got == {"bomb.xml": ["SK002"], "long_header.xml": ["SK004"]} and skipped == 1


def test_ply_header_declaring_1e11_faces(tmp_path: Path) -> None:
    """A 200-byte PLY claiming 100 billion faces is refused from its size, not allocated."""
    from scenekit.convert import convert_xml
    from scenekit.errors import ScenekitError

    (tmp_path / "bomb.ply").write_bytes(
        b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
        b"property float y\nproperty float z\nelement face 100000000000\n"
        b"property list uchar int vertex_indices\nend_header\n" + b"\0" * 36 + b"\3" + b"\0" * 12
    )
    scene = tmp_path / "s.xml"
    scene.write_text(
        '<scene version="2.1.0"><bsdf type="itu-radio-material" id="c">'
        '<string name="type" value="concrete"/></bsdf><shape type="ply" id="mesh-w">'
        '<string name="filename" value="bomb.ply"/><ref id="c"/></shape></scene>'
    )
    found = _lint(scene)
    assert [c for c, _ in found] == ["SK405"]
    assert "declares 100000000000 faces, but the file has room for at most 13" in found[0][1]
    with pytest.raises(ScenekitError, match="declares 100000000000 faces"):
        convert_xml(scene, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_thousands_of_findings_are_capped_per_rule_in_text(tmp_path: Path) -> None:
    """250 dangling refs: 200 lines of SK006, then one summary line; JSON keeps all 250."""
    from scenekit.lint import reporters

    parts = ['<scene version="2.1.0"><bsdf type="itu-radio-material" id="c">']
    parts.append('<string name="type" value="concrete"/></bsdf>')
    parts += [f'<bsdf type="twosided" id="t{i}"><ref id="nope{i}"/></bsdf>' for i in range(250)]
    p = tmp_path / "many.xml"
    p.write_text("".join(parts) + "</scene>")
    result = lint_file(p, run_settings())
    assert result is not None and sum(f.code == "SK006" for f in result.findings) == 250
    out = reporters.text([result]).splitlines()
    assert sum(": SK006 [dangling-ref]" in line for line in out) == reporters.MAX_TEXT_PER_RULE
    assert out[-1].startswith("... and 50 more SK006 [dangling-ref] findings not shown")
    assert len(json.loads(reporters.json_report([result], 0))["findings"]) >= 250


def test_symlinked_mesh_leaving_the_folder_is_refused_like_convert(tmp_path: Path) -> None:
    """A mesh (or meshes/ folder) that is a symlink to outside fails SK402, as convert refuses."""
    from scenekit.scene.mesh_io import ply_bytes

    outside = tmp_path / "outside"
    outside.mkdir()
    v = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    import numpy as np

    (outside / "w.ply").write_bytes(ply_bytes(np.array(v, np.float32), np.array([[0, 1, 2]])))
    scene_dir = tmp_path / "scene"
    (scene_dir / "meshes").mkdir(parents=True)
    (scene_dir / "meshes" / "ok.ply").write_bytes((outside / "w.ply").read_bytes())
    (scene_dir / "meshes" / "link.ply").symlink_to(outside / "w.ply")
    (scene_dir / "linked").symlink_to(outside, target_is_directory=True)

    def scene(filename: str) -> Path:
        p = scene_dir / f"s_{filename.replace('/', '_')}.xml"
        p.write_text(
            '<scene version="2.1.0"><bsdf type="itu-radio-material" id="c">'
            '<string name="type" value="concrete"/></bsdf><shape type="ply" id="mesh-w">'
            f'<string name="filename" value="{filename}"/><ref id="c"/></shape></scene>'
        )
        return p

    assert _lint(scene("meshes/ok.ply")) == []
    assert [c for c, _ in _lint(scene("meshes/link.ply"))] == ["SK402"]
    assert [c for c, _ in _lint(scene("linked/w.ply"))] == ["SK402"]
