"""The linter predicts Sionna RT: what it calls clean loads, what it rejects fails to load.

Runs real Sionna RT 2.2 (CPU / LLVM) through ``scenekit.rt.backend``; skipped when it is
not installed. Scenes load with ``merge_shapes=True`` (the default, and the fast path).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from scenekit.lint.engine import lint_file
from scenekit.lint.registry import RULES
from scenekit.lint.runconfig import CliOverrides
from scenekit.rt.examples import SIONNA_SCENES, sionna_example_xml

from .helpers import RULE_FIXTURES, lint_fixture, run_settings

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("sionna") is None, reason="sionna-rt is not installed"
)


def _loads(rt: ModuleType, path: Path, freqs: list[float]) -> tuple[bool, str]:
    try:
        scene = rt.load_scene(str(path), merge_shapes=True)
        for f in freqs:
            scene.frequency = f
    except Exception as exc:  # Sionna raises RuntimeError, ValueError, TypeError, KeyError...
        return False, f"{type(exc).__name__}: {str(exc).strip().splitlines()[-1][:200]}"
    return True, ""


def test_fixtures_agree_with_sionna(rt: ModuleType, tmp_path: Path) -> None:
    """Every rule fixture: Sionna fails exactly when a 'rejects' rule fired."""
    disagreements = []
    for fixture in RULE_FIXTURES:
        path, result, cli = lint_fixture(fixture, tmp_path / fixture.stem)
        freqs = [f for f in (cli.frequency_hz,) if f is not None]
        if cli.band_hz is not None:
            freqs += list(cli.band_hz)
        kinds = {RULES[f.code].sionna for f in result.findings}
        if "crashes" in kinds:
            continue  # e.g. SK410: Sionna reads out of bounds and may segfault this process
        rejects = sorted({f.code for f in result.findings if RULES[f.code].sionna == "rejects"})
        ok, why = _loads(rt, path, freqs)
        if ok == bool(rejects):
            disagreements.append(
                f"{fixture.stem}: lint {rejects or 'clean'} but Sionna {'loaded it' if ok else why}"
            )
    assert not disagreements, "\n".join(disagreements)


def test_fix_never_breaks_a_fixture_sionna_loads(rt: ModuleType, tmp_path: Path) -> None:
    """``--fix --unsafe-fixes`` on every rule fixture: what loaded before still loads."""
    broken, fixed = [], 0
    for fixture in RULE_FIXTURES:
        path, result, cli = lint_fixture(fixture, tmp_path / fixture.stem)
        if any(RULES[f.code].sionna == "crashes" for f in result.findings):
            continue
        ok_before, _ = _loads(rt, path, [])
        cli.unsafe_fixes = True
        after = lint_file(path, run_settings(cli), fix=True)
        assert after is not None
        fixed += after.fixed
        ok_after, why = _loads(rt, path, [])
        if ok_before and not ok_after:
            broken.append(f"{fixture.stem}: loaded before --fix, now {why}")
    assert fixed >= 5, "the fixtures exercise the fixes"
    assert not broken, "\n".join(broken)


def test_non_utf8_fails_in_sionna_too(rt: ModuleType, tmp_path: Path) -> None:
    src = (Path(__file__).parent / "fixtures" / "rules" / "SK001_pass.xml").read_text()
    path, _, _ = lint_fixture(
        Path(__file__).parent / "fixtures" / "rules" / "SK001_pass.xml", tmp_path
    )
    path.write_bytes(src.replace("</scene>", "<!-- caf\xe9 --></scene>").encode("latin-1"))
    result = lint_file(path, run_settings())
    assert result is not None and [f.code for f in result.findings] == ["SK003"]
    assert not _loads(rt, path, [])[0]


FREQS = [0.5e9, 28e9, 45e9, 59.9e9, 60e9, 150e9]  # 3.5 GHz: the clean check above


def test_sionna_example_scenes(rt: ModuleType) -> None:
    """All 15 examples are clean at 3.5 GHz; at other frequencies lint and Sionna agree."""
    mismatches: list[str] = []
    for name in SIONNA_SCENES:
        path = sionna_example_xml(name)
        result = lint_file(path, run_settings(CliOverrides(check_mesh_data=False)))
        assert result is not None
        assert result.findings == [], (name, [(f.code, f.message) for f in result.findings])
        scene: Any = rt.load_scene(str(path), merge_shapes=True)
        for f in FREQS:
            lint = lint_file(
                path,
                run_settings(CliOverrides(frequency_hz=f, check_mesh_data=False, select=["SK2"])),
            )
            assert lint is not None
            try:
                scene.frequency = f
                ok = True
            except ValueError:
                ok = False
                scene.frequency = 3.5e9  # a failed change leaves the scene half-updated
            if ok == bool(lint.findings):
                mismatches.append(
                    f"{name} @ {f / 1e9:g} GHz: lint {[x.message for x in lint.findings]} Sionna ok={ok}"
                )
    assert not mismatches, "\n".join(mismatches)
