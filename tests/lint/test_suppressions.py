"""Inline suppression comments: scopes, names, hygiene findings and the kill switch."""

from __future__ import annotations

from pathlib import Path

from scenekit.lint.config import LintConfig
from scenekit.lint.engine import lint_file

from .helpers import make_meshes, run_settings

MAT = """    <bsdf type="itu-radio-material" id="{id}">
        <string name="type" value="concrete"/>
        <float name="thickness" value="{t}"/>
    </bsdf>
"""
SHAPE = """    <shape type="ply" id="mesh-wall">
        <string name="filename" value="meshes/tri.ply"/>
        <ref id="a" name="bsdf"/>
    </shape>
"""


def _lint(tmp: Path, body: str, cfg: LintConfig | None = None) -> list[tuple[int, str]]:
    make_meshes(tmp)
    p = tmp / "s.xml"
    p.write_text('<scene version="2.1.0">\n' + body + "</scene>\n")
    r = lint_file(p, run_settings(cfg=cfg))
    assert r is not None
    return sorted((f.start.line, f.code) for f in r.findings)


def test_own_line_ignore_covers_next_element_and_children(tmp_path: Path) -> None:
    body = "    <!-- scenekit: ignore[SK109] sheet -->\n" + MAT.format(id="a", t="0") + SHAPE
    assert _lint(tmp_path, body) == []
    body = (
        "    <!-- scenekit: ignore[SK109] -->\n    <default name='x' value='1'/>\n"
        + MAT.format(id="a", t="0")
        + SHAPE
    )
    assert _lint(tmp_path, body) == [(2, "SK901"), (6, "SK109")]


def test_trailing_ignore_and_names(tmp_path: Path) -> None:
    mat = MAT.format(id="a", t="0").replace(
        'value="0"/>', 'value="0"/> <!-- scenekit: ignore[zero-thickness] -->'
    )
    assert _lint(tmp_path, mat + SHAPE) == []


def test_range_and_file_scope(tmp_path: Path) -> None:
    unused = MAT.format(id="b", t="0.2") + MAT.format(id="c", t="0.2")
    body = MAT.format(id="a", t="0.2") + "    <!-- scenekit: disable[SK116] -->\n" + unused
    body += "    <!-- scenekit: enable[SK116] -->\n" + MAT.format(id="d", t="0.2") + SHAPE
    assert _lint(tmp_path, body) == [(16, "SK116")]
    body = (
        "    <!-- scenekit: file-ignore[SK116, SK109] legacy -->\n"
        + MAT.format(id="a", t="0")
        + unused
        + SHAPE
    )
    assert _lint(tmp_path, body) == []


def test_unmatched_and_invalid(tmp_path: Path) -> None:
    body = "    <!-- scenekit: enable[SK116] -->\n    <!-- scenekit: ignore[] -->\n    <!-- scenekit: nope -->\n"
    body += MAT.format(id="a", t="0.2") + SHAPE
    assert _lint(tmp_path, body) == [(2, "SK903"), (3, "SK902"), (4, "SK902")]


def test_unused_is_only_reported_for_enabled_rules(tmp_path: Path) -> None:
    body = "    <!-- scenekit: ignore[SK109] -->\n" + MAT.format(id="a", t="0.2") + SHAPE
    assert _lint(tmp_path, body) == [(2, "SK901")]
    assert _lint(tmp_path, body, LintConfig(ignore=["SK109"])) == []


def test_kill_switch(tmp_path: Path) -> None:
    body = "    <!-- scenekit: ignore[SK109] -->\n" + MAT.format(id="a", t="0") + SHAPE
    assert _lint(tmp_path, body, LintConfig(allow_suppressions=False)) == [(5, "SK109")]


def test_fix_removes_only_unused_codes(tmp_path: Path) -> None:
    make_meshes(tmp_path)
    p = tmp_path / "s.xml"
    p.write_text(
        '<scene version="2.1.0">\n    <!-- scenekit: ignore[SK109, SK108] pane -->\n'
        + MAT.format(id="a", t="0")
        + SHAPE
        + "    <!-- scenekit: ignore[SK116] -->\n    <default name='x' value='1'/>\n</scene>\n"
    )
    r = lint_file(p, run_settings(), fix=True)
    assert r is not None and r.findings == [] and r.fixed == 2
    text = p.read_text()
    assert "<!-- scenekit: ignore[SK109] pane -->" in text and "SK116" not in text
    assert "    <default name='x' value='1'/>\n</scene>\n" in text
