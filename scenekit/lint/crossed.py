"""SK411 on its own: the check ``convert`` and ``simulate`` run on the scenes they touch."""

from __future__ import annotations

from pathlib import Path

from scenekit.lint.config import LintConfig
from scenekit.lint.engine import lint_file
from scenekit.lint.findings import Finding
from scenekit.lint.runconfig import CliOverrides, run_from_config

__all__ = ["crossed_twice"]


def crossed_twice(scene: Path) -> list[Finding]:
    """SK411 findings of a scene (``scene.xml``, or a scene dir holding one): walls whose two
    opposite faces each apply the whole slab, so rays are attenuated by twice the thickness.

    The same rule and thresholds as ``scenekit lint --select SK411``; an unreadable scene
    gives no findings here (``lint`` and the loaders report those problems themselves).
    """
    path = Path(scene)
    if path.is_dir():
        path = path / "scene.xml"
    if not path.is_file():
        return []
    run, _ = run_from_config(
        LintConfig(), path.parent, CliOverrides(select=["SK411"], check_mesh_data=True)
    )
    result = lint_file(path, run)
    return [] if result is None else [f for f in result.findings if f.code == "SK411"]
