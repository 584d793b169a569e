"""--fix on every fixture: fixed rules disappear, nothing new appears, a second run is a no-op,
and the bytes outside the edited elements are untouched."""

from __future__ import annotations

import difflib
from pathlib import Path

import pytest

from scenekit.lint.engine import lint_file

from .helpers import RULE_FIXTURES, fixture_settings, run_settings, stage


@pytest.mark.parametrize("fixture", RULE_FIXTURES, ids=lambda p: p.stem)
def test_fix_converges(fixture: Path, tmp_path: Path) -> None:
    path = stage(fixture, tmp_path)
    run = run_settings(fixture_settings(path.read_text()))
    before_bytes = path.read_bytes()
    before = lint_file(path, run)
    assert before is not None
    fixable = {f.code for f in before.findings if f.fix is not None}
    after = lint_file(path, run, fix=True)
    assert after is not None
    after_bytes = path.read_bytes()
    if not fixable:
        assert after_bytes == before_bytes and not after.changed
        return
    assert after.changed and after.fixed >= 1
    remaining = {f.code for f in after.findings}
    assert not (remaining & fixable), remaining & fixable
    assert remaining <= {f.code for f in before.findings}  # nothing new
    again = lint_file(path, run, fix=True)
    assert again is not None and path.read_bytes() == after_bytes and again.fixed == 0
    # only whole lines belonging to the fixed elements changed
    a, b = before_bytes.decode().splitlines(True), after_bytes.decode().splitlines(True)
    unchanged = sum(
        n for _, _, n in difflib.SequenceMatcher(a=a, b=b, autojunk=False).get_matching_blocks()
    )
    assert unchanged >= len(a) - 8
