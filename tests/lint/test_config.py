"""[tool.scenekit.lint]: strict keys, selection semantics, per-file ignores, severities."""

from __future__ import annotations

from pathlib import Path

import pytest

from scenekit.errors import ConfigError
from scenekit.lint.config import LintConfig, config_schema, find_config, load_config
from scenekit.lint.engine import glob_to_regex, resolve_selection
from scenekit.lint.findings import Severity
from scenekit.lint.registry import RULES
from scenekit.lint.runconfig import run_from_config


def test_selection_most_specific_wins() -> None:
    assert resolve_selection(None, [], []) == frozenset(RULES)
    s = resolve_selection(["SK1"], [], ["SK10"])
    assert "SK110" in s and "SK102" not in s and "SK001" not in s
    s = resolve_selection(["SK102"], [], ["SK1"])
    assert s == {"SK102"}
    assert resolve_selection(["ALL"], [], ["unused-material"]) == frozenset(RULES) - {"SK116"}
    assert resolve_selection(["SK0"], ["SK4"], []) == {c for c in RULES if c[:3] in ("SK0", "SK4")}


def test_glob() -> None:
    assert glob_to_regex("legacy/**/*.xml").match("legacy/a/b/c.xml")
    assert glob_to_regex("legacy/**/*.xml").match("legacy/c.xml")
    assert not glob_to_regex("legacy/*.xml").match("legacy/a/c.xml")
    assert glob_to_regex("*.xml").match("deep/down/c.xml")


def test_unknown_keys_and_bad_values(tmp_path: Path) -> None:
    p = tmp_path / "pyproject.toml"
    cases = {
        "frequency = 3e9": ('unknown key "frequency"', 'did you mean "frequency-hz"'),
        'select = ["SK9999"]': ('"SK9999" matches no rule', None),
        "band-hz = [5e9, 1e9]": ("band-hz", None),
        'fail-on = "fatal"': ("fail-on", None),
        '[tool.scenekit.lint.severity]\nSK102 = "loud"': ("severity", None),
        "frequency-hz = -1": ("frequency-hz", None),
    }
    for body, (msg, hint) in cases.items():
        p.write_text("[tool.scenekit.lint]\n" + body + "\n")
        with pytest.raises(ConfigError) as exc:
            load_config(p)
        assert msg in exc.value.one_line(), body
        assert str(p) in exc.value.one_line()
        if hint:
            assert hint in exc.value.one_line()


def test_find_config_walks_up(tmp_path: Path) -> None:
    (tmp_path / "pyproject.toml").write_text('[tool.scenekit.lint]\nignore = ["SK116"]\n')
    (tmp_path / "a" / "b").mkdir(parents=True)
    (tmp_path / "a" / "pyproject.toml").write_text("[project]\nname = 'x'\n")
    assert find_config(tmp_path / "a" / "b") == tmp_path / "pyproject.toml"
    cfg, base = load_config(find_config(tmp_path / "a" / "b"))
    assert cfg.ignore == ["SK116"] and base == tmp_path.resolve()


def test_standalone_toml(tmp_path: Path) -> None:
    p = tmp_path / "lint.toml"
    p.write_text('select = ["SK1"]\nfail-on = "error"\n')
    cfg, _ = load_config(p)
    assert cfg.select == ["SK1"] and cfg.fail_on == "error"


def test_severity_and_per_file(tmp_path: Path) -> None:
    cfg = LintConfig.model_validate(
        {
            "severity": {"SK116": "error", "zero-thickness": "off"},
            "per-file-ignores": {"legacy/**": ["SK1"]},
        }
    )
    run, threshold = run_from_config(cfg, tmp_path, table=None)
    assert threshold is Severity.WARNING
    assert run.severity == {"SK116": Severity.ERROR}
    assert "SK109" not in run.enabled
    pattern, codes = run.per_file_ignores[0]
    assert pattern.match("legacy/x/y.xml") and "SK102" in codes


def test_schema_is_kebab_case() -> None:
    props = config_schema()["properties"]
    assert "per-file-ignores" in props and "frequency-hz" in props and "fail_on" not in props
