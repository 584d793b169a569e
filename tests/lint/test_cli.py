"""``scenekit lint`` end to end through typer: exit codes, formats, options, --fix."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from scenekit.cli.main import app
from scenekit.lint.registry import RULES

from .helpers import FIXTURES, make_meshes

ENV = {"NO_COLOR": "1", "TERMINAL_WIDTH": "100", "GITHUB_ACTIONS": ""}
runner = CliRunner()


def invoke(*args: str) -> tuple[int, str, str]:
    r = runner.invoke(app, ["lint", *args], env=ENV)
    return r.exit_code, r.stdout, r.stderr


@pytest.fixture
def scenes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    folder = tmp_path / "scenes"
    make_meshes(folder)
    for name in ("SK102_fail", "SK116_fail", "SK114_fail", "SK108_pass"):
        shutil.copyfile(FIXTURES / "rules" / f"{name}.xml", folder / f"{name}.xml")
    (folder / "pom.xml").write_text("<project/>")
    shutil.rmtree(folder / "parts")
    monkeypatch.chdir(tmp_path)
    return folder


def test_clean_exit_0(scenes: Path) -> None:
    code, out, err = invoke("scenes/SK108_pass.xml")
    assert code == 0 and out == "" and "All clean" in err


def test_findings_exit_1_and_text_format(scenes: Path) -> None:
    code, out, err = invoke("scenes")
    assert code == 1
    assert "scenes/SK102_fail.xml:3:36: SK102 [unknown-itu-material] " in out
    assert "pom.xml" not in out + err  # not a scene: skipped
    assert "Found 3 findings (1 error, 1 warning, 1 note) in 4 scenes." in err


def test_exit_zero_and_fail_on(scenes: Path) -> None:
    assert invoke("scenes", "--exit-zero")[0] == 0
    assert invoke("scenes/SK114_fail.xml")[0] == 0  # a note does not fail by default
    assert invoke("scenes/SK114_fail.xml", "--fail-on", "note")[0] == 1
    assert invoke("scenes/SK116_fail.xml", "--fail-on", "error")[0] == 0


def test_select_ignore(scenes: Path) -> None:
    code, out, _ = invoke("scenes", "--select", "SK1", "--ignore", "SK102,unused-material")
    assert code == 0 and "SK114" in out and "SK102" not in out and "SK116" not in out
    code, out, _ = invoke("scenes", "--select", "SK10")
    assert code == 1 and {line.split()[1] for line in out.splitlines()} == {"SK102"}


def test_usage_errors_exit_2(scenes: Path) -> None:
    code, _, err = invoke("scenes", "--select", "SK777")
    assert code == 2 and 'error: --select: "SK777" matches no rule' in err
    code, _, err = invoke("nope/")
    assert code == 2 and "no such file or folder" in err
    code, _, err = invoke()
    assert code == 2 and "no PATHS" in err
    code, _, err = invoke("scenes", "--frequency", "fast")
    assert code == 2


def test_json_and_sarif_are_clean_documents(scenes: Path) -> None:
    code, out, _ = invoke("scenes", "--format", "json")
    doc = json.loads(out)
    assert code == 1 and doc["summary"]["findings"] == 3
    code, out, _ = invoke("scenes", "--format", "sarif")
    assert code == 1 and json.loads(out)["version"] == "2.1.0"


def test_github_format(scenes: Path) -> None:
    code, out, _ = invoke("scenes/SK102_fail.xml", "--format", "github")
    assert code == 1 and out.startswith(
        "::error title=scenekit SK102 (unknown-itu-material),file=scenes/SK102_fail.xml,"
    )


def test_frequency_and_band(scenes: Path) -> None:
    p = scenes / "SK202_pass.xml"
    shutil.copyfile(FIXTURES / "rules" / "SK202_fail.xml", p)
    assert invoke(str(p))[0] == 0
    code, out, _ = invoke(str(p), "--frequency", "60GHz")
    assert code == 1 and "float32" in out
    assert invoke(str(p), "--frequency", "59.9GHz")[0] == 0
    code, out, _ = invoke(str(p), "--band", "50GHz:70GHz")
    assert code == 1 and "whole band" in out
    assert invoke(str(p), "--band", "70GHz:50GHz")[0] == 2


def test_fix_is_safe_and_idempotent(scenes: Path) -> None:
    p = scenes / "SK114_fail.xml"
    before = p.read_bytes()
    os.chmod(p, 0o640)
    code, _, err = invoke(str(p), "--fix")
    assert code == 0 and "Fixed 1 finding" in err
    after = p.read_bytes()
    assert after != before and b'type="itu-radio-material" id="mat-itu_brick"' in after
    assert before.splitlines()[-5:] == after.splitlines()[-5:]  # the rest is untouched
    assert (p.stat().st_mode & 0o777) == 0o640
    assert invoke(str(p), "--fix")[0] == 0 and p.read_bytes() == after


def test_explain(scenes: Path) -> None:
    code, out, _ = invoke("--explain", "SK102")
    assert code == 0 and out == RULES["SK102"].explain()
    code, out, _ = invoke("--explain", "unknown-itu-material")
    assert code == 0 and out.startswith("## SK102 unknown-itu-material")
    code, out, _ = invoke("--explain", "ALL")
    assert code == 0 and len(out.splitlines()) == len(RULES)
    assert invoke("--explain", "SK000")[0] == 2


def test_help_teaches() -> None:
    r = runner.invoke(app, ["lint", "--help"], env=ENV)
    assert r.exit_code == 0
    for text in (
        "Examples",
        "scenekit lint scenes/",
        "--explain SK102",
        "[tool.scenekit.lint]",
        "<scene>",
        "ignore[SK109]",
        "--format",
    ):
        assert text in r.stdout, text


def test_config_in_pyproject(scenes: Path, tmp_path: Path) -> None:
    (tmp_path / "pyproject.toml").write_text(
        '[tool.scenekit.lint]\nignore = ["SK102"]\nfail-on = "error"\n'
        '[tool.scenekit.lint.severity]\nSK116 = "error"\n'
    )
    code, out, _ = invoke("scenes")
    assert code == 1 and "SK102" not in out and "SK116" in out
    (tmp_path / "pyproject.toml").write_text("[tool.scenekit.lint]\nignor = []\n")
    code, _, err = invoke("scenes")
    assert code == 2 and 'unknown key "ignor"' in err and 'did you mean "ignore"' in err


def test_no_heavy_imports(scenes: Path) -> None:
    """Linting never imports sionna, mitsuba, drjit or open3d (checked in a fresh process)."""
    code = (
        "import sys\n"
        "from scenekit.cli.main import app\n"
        "try:\n"
        "    app(['lint', 'scenes', '--exit-zero'])\n"
        "except SystemExit:\n"
        "    pass\n"
        "heavy = sorted(m for m in sys.modules if m.split('.')[0] in ('sionna', 'mitsuba', 'drjit', 'open3d'))\n"
        "print('HEAVY', heavy)\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False
    )
    assert "HEAVY []" in r.stdout, r.stdout + r.stderr
    assert "SK102" in r.stdout
