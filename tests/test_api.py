"""The typed Python facade: one function per use case, the same behaviour as the CLI."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import scenekit
from scenekit.scene.scenedir import read_scene_dir

SAMPLES = Path(__file__).resolve().parents[1] / "samples"


def test_import_is_light() -> None:
    code = (
        "import sys, scenekit; scenekit.lint_scenes; scenekit.assign; scenekit.convert_scene;"
        "scenekit.run; scenekit.reconstruct; scenekit.simulate;"
        "heavy = [m for m in ('sionna', 'mitsuba', 'drjit', 'open3d') if m in sys.modules];"
        "print(heavy)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_facade_exports_the_stage_functions() -> None:
    from scenekit.convert import convert_xml
    from scenekit.pipeline import run
    from scenekit.rt.simulate import simulate
    from scenekit.scan.reconstruct import reconstruct

    assert scenekit.run is run and scenekit.simulate is simulate
    assert scenekit.reconstruct is reconstruct and scenekit.convert_scene is convert_xml
    assert set(scenekit.__all__) >= {
        "run",
        "reconstruct",
        "convert_scene",
        "assign",
        "lint_scenes",
        "simulate",
    }


def test_assign_then_lint_from_python(tmp_path: Path) -> None:
    shutil.copytree(SAMPLES / "blender_office", tmp_path / "export")  # out of the repo's config
    src = tmp_path / "export" / "scene.xml"
    raw = scenekit.lint_scenes(src)
    assert raw and any(f.code == "SK103" for f in raw[0].findings)  # visual bsdfs: refused
    out = tmp_path / "office"
    result = scenekit.assign(
        src, out, rules=[tmp_path / "export" / "site_rules.toml"], frequency_hz=28e9
    )
    assert result.assigned and not result.unmatched
    assert all(o.material is not None for o in read_scene_dir(out).objects)
    clean = scenekit.lint_scenes(out, frequency_hz=28e9)
    assert [f.code for r in clean for f in r.findings] == []
