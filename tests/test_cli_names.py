"""One name per command: ``scan synth`` makes synthetic bundles; ``scan simulate``, its old
name, still works, hidden, and says in one line what to type instead."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from scenekit.cli.main import app

ARGS = ["--rooms", "1", "--scans", "2", "--azimuth", "60"]


def test_scan_synth_and_its_deprecated_alias(tmp_path: Path) -> None:
    runner = CliRunner()
    new = runner.invoke(app, ["scan", "synth", str(tmp_path / "a"), *ARGS])
    assert new.exit_code == 0, new.output
    assert "deprecated" not in new.output and (tmp_path / "a" / "bundle.toml").is_file()
    old = runner.invoke(app, ["scan", "simulate", str(tmp_path / "b"), *ARGS])
    assert old.exit_code == 0, old.output
    lines = [line for line in old.stderr.splitlines() if "deprecated" in line]
    assert lines == [
        "`scenekit scan simulate` is deprecated: use `scenekit scan synth` (same options)"
    ]
    assert (tmp_path / "b" / "scans.csv").read_bytes() == (
        tmp_path / "a" / "scans.csv"
    ).read_bytes()
    listing = runner.invoke(app, ["scan", "--help"]).output
    assert "synth" in listing and "simulate" not in listing
