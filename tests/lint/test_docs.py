"""docs/lint.md carries the registry's rule reference; the pre-commit hooks are well formed."""

from __future__ import annotations

import os
from pathlib import Path

from scenekit.lint.registry import RULES, render_docs

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs" / "lint.md"


def test_docs_match_registry() -> None:
    text = DOCS.read_text(encoding="utf-8")
    fresh = render_docs(text)
    if os.environ.get("SCENEKIT_UPDATE_SNAPSHOTS") == "1":
        DOCS.write_text(fresh, encoding="utf-8")
    assert text == fresh, (
        "docs/lint.md is stale: run SCENEKIT_UPDATE_SNAPSHOTS=1 pytest tests/lint/test_docs.py"
    )
    for rule in RULES.values():
        assert rule.explain().replace("## ", "#### ", 1) in text


def test_rule_docs_are_complete() -> None:
    for rule in RULES.values():
        assert rule.summary and rule.why and rule.bad.strip() and rule.good.strip(), rule.code
        assert rule.name == rule.name.lower() and " " not in rule.name


def test_precommit_hooks() -> None:
    text = (ROOT / ".pre-commit-hooks.yaml").read_text()
    try:
        import yaml
    except ImportError:  # pragma: no cover - PyYAML ships with pre-commit, not with us
        assert "- id: scenekit-lint\n" in text and "types: [xml]" in text
        return
    hooks = yaml.safe_load(text)
    assert {h["id"] for h in hooks} == {"scenekit-lint", "scenekit-lint-fix"}
    for h in hooks:
        assert {"id", "name", "entry", "language"} <= set(h) and h["types"] == ["xml"]
        assert h["entry"].startswith("scenekit lint")
