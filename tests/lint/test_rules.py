"""One failing and one passing fixture per rule; markers say which finding goes where."""

from __future__ import annotations

from pathlib import Path

import pytest

from scenekit.lint.registry import RULES

from .helpers import RULE_FIXTURES, expected, lint_fixture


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
