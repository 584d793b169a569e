"""One failing and one passing fixture per rule; markers say which finding goes where."""

from __future__ import annotations

from pathlib import Path

import pytest

from scenekit.lint.engine import lint_file
from scenekit.lint.registry import RULES

from .helpers import RULE_FIXTURES, expected, lint_fixture, run_settings


@pytest.mark.parametrize("fixture", RULE_FIXTURES, ids=lambda p: p.stem)
def test_fixture(fixture: Path, tmp_path: Path) -> None:
    path, result, _ = lint_fixture(fixture, tmp_path)
    got = {(f.start.line, f.code) for f in result.findings}
    want = expected(path.read_text())
    assert got == want, "\n".join(
        f"{f.start.line}:{f.start.column} {f.code} {f.message}" for f in result.findings
    )
    if fixture.stem.endswith("_pass"):
        assert not result.findings


def test_every_rule_has_both_fixtures() -> None:
    stems = {p.stem for p in RULE_FIXTURES}
    missing = []
    for code in RULES:
        if code == "SK003":
            continue  # bytes, not text: see test_hostile.py
        fails = [s for s in stems if s.startswith(code) and s.endswith("_fail")]
        if not fails or f"{code}_pass" not in stems:
            missing.append(code)
    assert not missing


def test_every_fail_fixture_shows_its_rule() -> None:
    for p in RULE_FIXTURES:
        if p.stem.endswith("_fail"):
            code = p.stem[:5]
            assert any(c == code for _, c in expected(p.read_text())), p.name


def test_naming_verdicts_shared_across_digit_runs_only_when_patterns_are_digit_blind(
    tmp_path: Path,
) -> None:
    """Names that differ only in a digit run are judged apart when a pattern can see
    digits: no prefilter or shortcut of SK301 may merge ``slot_1`` and ``slot_12``."""
    from scenekit.lint.runconfig import CliOverrides

    from .helpers import stage

    rules = tmp_path / "rules.toml"
    rules.write_text(
        'version = 1\n[[rule]]\nid = "pane-one"\npatterns = [\'^slot_1$\']\ncategory = "window"\n'
        'materials = ["glass"]\nthickness_m = 0.01\n',
        encoding="utf-8",
    )
    fixture = Path(__file__).parent / "fixtures" / "rules" / "SK301_pass.xml"
    path = stage(fixture, tmp_path)
    shapes = "".join(
        f'<shape type="ply" id="mesh-slot_{n}"><string name="filename" value="meshes/tri.ply"/>'
        '<ref id="wood"/></shape>'
        for n in ("12", "1", "7", "1")  # a miss first: a shared verdict would hide "1"
    )
    path.write_text(
        '<scene version="2.1.0"><bsdf type="itu-radio-material" id="wood">'
        f'<string name="type" value="wood"/></bsdf>{shapes}</scene>',
        encoding="utf-8",
    )
    result = lint_file(path, run_settings(CliOverrides(rules=[rules], select=["SK301"])))
    assert result is not None
    flagged = sorted(f.message.split('"')[1] for f in result.findings)
    assert flagged == ["slot_1", "slot_1"]
