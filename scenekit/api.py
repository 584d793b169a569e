"""The Python API's use cases, one function each, typed (``scenekit.lint_scenes``, ``scenekit.assign``).

``run``, ``simulate``, ``reconstruct`` and ``convert`` are the stage functions themselves
(re-exported by :mod:`scenekit`); the two here bundle what the CLI does around a lower-level
engine, so a script gets the same behaviour as ``scenekit lint`` and ``scenekit materials
assign`` without building settings objects by hand.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from scenekit.lint.engine import FileResult
    from scenekit.materials.assign import AssignResult

__all__ = ["assign", "lint_scenes"]


def lint_scenes(
    paths: Path | str | Sequence[Path | str],
    *,
    config: Path | str | None = None,
    frequency_hz: float | None = None,
    fix: bool = False,
) -> list[FileResult]:
    """Lint scene files or folders as ``scenekit lint`` does (the nearest ``pyproject.toml``
    ``[tool.scenekit.lint]`` or ``config``); ``frequency_hz`` [Hz] also checks the carrier.

    Returns one :class:`~scenekit.lint.engine.FileResult` per scene (findings as data).
    """
    from scenekit.lint.engine import lint_paths
    from scenekit.lint.runconfig import CliOverrides, build_run

    items = [paths] if isinstance(paths, (str, Path)) else list(paths)
    targets = [Path(p) for p in items]
    run, _ = build_run(
        targets,
        Path(config) if config is not None else None,
        CliOverrides(frequency_hz=frequency_hz),
    )
    results, _ = lint_paths(targets, run, fix=fix)
    return results


def assign(
    scene: Path | str,
    out: Path | str,
    *,
    rules: Sequence[Path | str] = (),
    frequency_hz: float = 3.5e9,
    force: bool = False,
    only_unassigned: bool = False,
) -> AssignResult:
    """``scenekit materials assign``: naming rules (``rules`` first, then the defaults) give
    every object of ``scene`` (a scene dir or Mitsuba XML) a material valid at
    ``frequency_hz`` [Hz]; the scene dir ``out`` is written (all or nothing)."""
    from scenekit.materials.assign import assign_scene_dir

    return assign_scene_dir(
        Path(scene),
        Path(out),
        rules=[Path(r) for r in rules],
        frequency_hz=frequency_hz,
        force=force,
        only_unassigned=only_unassigned,
    )
