"""The Python API's use cases, one function each, typed (``scenekit.lint_scenes``, ``scenekit.assign``).

``run``, ``simulate``, ``reconstruct`` and ``convert`` are the stage functions themselves
(re-exported by :mod:`scenekit`); the ones here bundle what the CLI does around a lower-level
engine, so a script gets the same behaviour as ``scenekit lint``, ``scenekit materials
assign`` and ``scenekit materials check`` without building settings objects by hand (the CLI
calls them too).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from scenekit.lint.engine import FileResult
    from scenekit.materials.assign import AssignResult
    from scenekit.materials.checkers.review import Review

__all__ = ["assign", "check_materials", "lint_scenes"]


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


def check_materials(
    scene: Path | str,
    *,
    settings: Mapping[str, Any] | None = None,
    config: Path | str | None = None,
    frequency_hz: float = 3.5e9,
    rules: Sequence[Path | str] = (),
    min_confidence: float = 0.7,
    out: Path | str | None = None,
    override: bool = False,
    force: bool = False,
    cache_dir: Path | str | None = None,
    use_cache: bool = True,
    api_key_env: str | None = None,
    report: Path | str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Review:
    """``scenekit materials check``: a checker (``[checker]`` of ``config``, then the non-None
    ``settings``) reviews the materials of ``scene`` (scene dir or Mitsuba XML) class by class
    at ``frequency_hz`` [Hz]. With ``out`` the proposals at or above ``min_confidence`` are
    applied (rule decisions replaced only with ``override``) and the scene dir ``out`` written
    (it may be ``scene``); ``report`` gets the review as JSON. ``api_key_env`` names the
    environment variable whose key may go to the checker's ``base_url``."""
    from scenekit.atomic import write_text_atomic
    from scenekit.materials.checkers.cache import AnswerCache, default_cache_dir
    from scenekit.materials.checkers.config import load_checker_config
    from scenekit.materials.checkers.keys import granted
    from scenekit.materials.checkers.registry import create_checker
    from scenekit.materials.checkers.review import review_and_apply
    from scenekit.materials.itu import load_itu_table
    from scenekit.materials.rules import load_naming_rules
    from scenekit.materials.validity import check_scene_materials
    from scenekit.scene.from_xml import load_scene_input
    from scenekit.scene.scenedir import write_scene_dir

    scene_path = Path(scene)
    checker_settings = load_checker_config(Path(config) if config else None, settings)
    with granted(api_key_env, checker_settings.base_url):  # named by the caller: meant
        checker = create_checker(checker_settings)
    table = load_itu_table()
    model, meshes = load_scene_input(scene_path)
    cache = (
        AnswerCache(Path(cache_dir) if cache_dir else default_cache_dir()) if use_cache else None
    )
    new_model, review = review_and_apply(
        model,
        checker,
        table=table,
        rules=load_naming_rules([Path(r) for r in rules]),
        frequency_hz=frequency_hz,
        meshes=meshes,
        min_confidence=min_confidence,
        override=override,
        cache=cache,
        progress=progress,
        apply=out is not None,
    )
    if out is not None:
        check_scene_materials(new_model, table, frequency_hz, source=scene_path)
        same_place = Path(out).resolve() == scene_path.resolve()
        if new_model != model or not same_place:
            write_scene_dir(new_model, meshes, Path(out), overwrite=force or same_place)
    if report is not None:
        write_text_atomic(Path(report), review.to_json())
    return review
