"""scenekit.lint: the material-lint for Mitsuba XML scenes (CI and pre-commit).

Predicts what Sionna RT 2.2 refuses when it loads a scene, plus physics sanity, without
importing Sionna, Mitsuba, Dr.Jit or Open3D. Findings are data (:class:`Finding`); rule
documentation lives in :mod:`scenekit.lint.registry` (``scenekit lint --explain CODE``).

    from scenekit.lint import lint_paths, load_run
    run, fail_on = load_run([Path("scenes")])
    results, skipped = lint_paths([Path("scenes")], run)
"""

from __future__ import annotations

from scenekit.lint.engine import FileResult, RunSettings, lint_bytes, lint_file, lint_paths
from scenekit.lint.findings import Edit, Finding, Fix, Position, Severity
from scenekit.lint.registry import RULES, Rule, lookup
from scenekit.lint.runconfig import CliOverrides
from scenekit.lint.runconfig import build_run as load_run

__all__ = [
    "RULES",
    "CliOverrides",
    "Edit",
    "FileResult",
    "Finding",
    "Fix",
    "Position",
    "Rule",
    "RunSettings",
    "Severity",
    "lint_bytes",
    "lint_file",
    "lint_paths",
    "load_run",
    "lookup",
]
