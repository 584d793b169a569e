"""Imports run one way (docs/api.md, "Layers"): the import-linter contracts hold, a wrong
import breaks them, and no module imports one that imports it back (lazy imports count)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")


def _lint_imports(cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(LINT_IMPORTS), "--no-cache"],
        cwd=cwd,
        capture_output=True,
        text=True,
        env={"PYTHONPATH": str(cwd), "PATH": "/usr/bin:/bin"},
        check=False,
    )


def test_contracts_hold() -> None:
    run = _lint_imports(ROOT)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    assert "4 kept, 0 broken" in run.stdout


def test_a_wrong_import_breaks_the_layers(tmp_path: Path) -> None:
    shutil.copytree(
        ROOT / "scenekit", tmp_path / "scenekit", ignore=shutil.ignore_patterns("__pycache__")
    )
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    model = tmp_path / "scenekit" / "scene" / "model.py"
    model.write_text(model.read_text(encoding="utf-8") + "\nimport scenekit.rt.simulate\n")
    run = _lint_imports(tmp_path)
    assert run.returncode == 1
    assert "scenekit.scene is not allowed to import scenekit.rt" in run.stdout


def test_no_import_cycles() -> None:
    import grimp

    graph = grimp.build_graph("scenekit", include_external_packages=False)
    cycles = []
    for module in sorted(graph.modules):
        for imported in graph.find_modules_directly_imported_by(module):
            if graph.chain_exists(importer=imported, imported=module):
                cycles.append(f"{module} <-> {imported}")
    assert not cycles, "\n".join(sorted(set(cycles)))
