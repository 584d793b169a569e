"""Snapshots of every output format, and SARIF validated against the official schema.

Update the snapshots with ``SCENEKIT_UPDATE_SNAPSHOTS=1 pytest tests/lint/test_reporters.py``.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from scenekit.lint import reporters
from scenekit.lint.engine import FileResult, lint_file
from scenekit.lint.registry import RULES

from .helpers import make_meshes, run_settings

HERE = Path(__file__).parent
SNAPSHOTS = HERE / "snapshots"
SCHEMA = HERE / "data" / "sarif-schema-2.1.0.json"


@pytest.fixture
def results(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> list[FileResult]:
    folder = tmp_path / "scenes"
    make_meshes(folder)
    shutil.copyfile(HERE / "fixtures" / "snapshot" / "scene.xml", folder / "scene.xml")
    monkeypatch.chdir(tmp_path)
    result = lint_file(Path("scenes/scene.xml"), run_settings())
    assert result is not None
    return [result]


def _check(name: str, text: str) -> None:
    path = SNAPSHOTS / name
    if os.environ.get("SCENEKIT_UPDATE_SNAPSHOTS") == "1":
        path.write_text(text, encoding="utf-8")
    if not path.exists():
        path.write_text(text, encoding="utf-8")
        pytest.fail(f"snapshot {name} was missing and has been written; check it and rerun")
    assert text == path.read_text(encoding="utf-8"), f"snapshot {name} differs"


def test_text(results: list[FileResult]) -> None:
    out = reporters.text(results)
    _check("text.txt", out)
    first = out.splitlines()[0]
    assert first.startswith("scenes/scene.xml:5:36: SK102 [unknown-itu-material] ")
    assert "\x1b[" not in out
    assert "\x1b[31m" in reporters.text(results, colour=True)


def test_json(results: list[FileResult]) -> None:
    out = reporters.json_report(results, skipped=0)
    _check("json.json", out)
    doc = json.loads(out)
    assert doc["version"] == 1 and doc["tool"]["name"] == "scenekit"
    assert doc["summary"]["findings"] == len(doc["findings"]) > 0
    for f in doc["findings"]:
        assert set(f) == {
            "code",
            "name",
            "severity",
            "message",
            "path",
            "start",
            "end",
            "fix",
            "url",
        }
        assert RULES[f["code"]].name == f["name"]


def test_github(results: list[FileResult]) -> None:
    out = reporters.github_report(results, skipped=0)
    _check("github.txt", out)
    lines = out.splitlines()
    assert lines[0].startswith(
        "::error title=scenekit SK102 (unknown-itu-material),file=scenes/scene.xml,line=5,col=36,"
    )
    assert any(line.startswith("::notice ") for line in lines)
    assert "100%25%3A" not in out and "100%25: wet" in out  # message: only % escaped
    assert lines[-1].startswith("scenekit lint: Found ")


def test_github_escaping() -> None:
    assert reporters._esc_data("a%b\r\nc") == "a%25b%0D%0Ac"
    assert reporters._esc_prop("x:y,z%") == "x%3Ay%2Cz%25"


def test_sarif_snapshot_and_schema(results: list[FileResult]) -> None:
    import jsonschema

    out = reporters.sarif_report(results)
    _check("sarif.json", out)
    doc = json.loads(out)
    schema = json.loads(SCHEMA.read_text())
    jsonschema.Draft4Validator.check_schema(schema)
    jsonschema.Draft4Validator(schema).validate(doc)
    run = doc["runs"][0]
    rules = run["tool"]["driver"]["rules"]
    for r in rules:  # what GitHub code scanning wants of each rule
        assert r["shortDescription"]["text"] and r["fullDescription"]["text"] and r["help"]["text"]
    for res in run["results"]:
        assert rules[res["ruleIndex"]]["id"] == res["ruleId"]
        region = res["locations"][0]["physicalLocation"]["region"]
        assert {"startLine", "startColumn", "endLine", "endColumn"} <= set(region)
        assert (
            res["locations"][0]["physicalLocation"]["artifactLocation"]["uri"] == "scenes/scene.xml"
        )


def test_sarif_clean_run_is_valid() -> None:
    import jsonschema

    doc = json.loads(reporters.sarif_report([]))
    jsonschema.Draft4Validator(json.loads(SCHEMA.read_text())).validate(doc)
    assert doc["runs"][0]["results"] == []


def test_sarif_rejects_broken_documents() -> None:
    """The vendored schema really checks: a result without a message is refused."""
    import jsonschema

    doc = json.loads(reporters.sarif_report([]))
    doc["runs"][0]["results"] = [{"ruleId": "SK102"}]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.Draft4Validator(json.loads(SCHEMA.read_text())).validate(doc)
