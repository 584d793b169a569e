"""``scenekit materials check``: review material assignments with a (LLM) checker."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.markup import escape
from rich.table import Table

from scenekit.cli.options import (
    JsonFlag,
    MaterialFrequency,
    NamingRules,
    SceneArg,
    err_console,
    parse_frequency,
    progress_bar,
    user_errors,
)

if TYPE_CHECKING:
    from rich.console import Console

    from scenekit.materials.checkers.review import Review

__all__ = ["check_cmd", "register"]

STRICT_EXIT = 1


def check_cmd(
    scene_path: SceneArg,
    checker: Annotated[
        str | None,
        typer.Option(
            "--checker", "-c", help="Checker name: none (rules only), openai, or a plug-in's."
        ),
    ] = None,
    config: Annotated[
        Path | None,
        typer.Option(
            "--config", help="TOML file with a [checker] table (name, base_url, model, ...)."
        ),
    ] = None,
    base_url: Annotated[
        str | None,
        typer.Option(
            "--base-url", help="OpenAI-compatible API base, e.g. http://127.0.0.1:11434/v1."
        ),
    ] = None,
    model: Annotated[str | None, typer.Option("--model", "-m", help="Model name.")] = None,
    api_key_env: Annotated[
        str | None,
        typer.Option(
            "--api-key-env",
            help="Send the API key in this environment variable to --base-url (only a variable "
            "named here or granted in ~/.config/scenekit/keys.toml is ever sent; without it, "
            "$OPENAI_API_KEY goes to https://api.openai.com only).",
        ),
    ] = None,
    timeout: Annotated[
        float | None, typer.Option("--timeout", help="Per-request timeout [s] (default 60).")
    ] = None,
    retries: Annotated[
        int | None, typer.Option("--retries", help="Retries on timeouts, 429 and 5xx (default 3).")
    ] = None,
    max_time: Annotated[
        float | None,
        typer.Option(
            "--max-time", help="Time budget per request, retries included [s] (default 300)."
        ),
    ] = None,
    structured: Annotated[
        str | None,
        typer.Option("--structured", help="auto | json_schema | json_object | off (default auto)."),
    ] = None,
    frequency: MaterialFrequency = "3.5GHz",
    rules: NamingRules = None,
    min_confidence: Annotated[
        float,
        typer.Option(
            "--min-confidence", min=0.0, max=1.0, help="Apply proposals at least this sure."
        ),
    ] = 0.7,
    apply: Annotated[
        bool, typer.Option("--apply", help="Write the proposals that pass into OUT.")
    ] = False,
    out: Annotated[
        Path | None,
        typer.Option(
            "-o",
            "--out",
            help="Scene dir to write with --apply (may be SCENE).",
            show_default=False,
        ),
    ] = None,
    override: Annotated[
        bool, typer.Option("--override", help="Let proposals replace rule (and source) decisions.")
    ] = False,
    force: Annotated[bool, typer.Option("--force", help="Replace OUT if it exists.")] = False,
    cache_dir: Annotated[
        Path | None,
        typer.Option(
            "--cache-dir",
            help="Answer cache folder [$SCENEKIT_CHECKER_CACHE or ~/.cache/scenekit/checker].",
        ),
    ] = None,
    no_cache: Annotated[
        bool, typer.Option("--no-cache", help="Neither read nor write the cache.")
    ] = False,
    as_json: JsonFlag = False,
    report: Annotated[
        Path | None, typer.Option("--report", help="Also write the JSON report to this file.")
    ] = None,
    strict: Annotated[
        bool, typer.Option("--strict", help="Exit 1 if any request failed or was rejected.")
    ] = False,
) -> None:
    """Review material assignments with a checker, class by class; optionally apply them.

    Objects are grouped into name classes (Wall.001, wall_002 -> wall); the checker (an
    LLM behind any OpenAI-compatible endpoint) sees the classes with geometry hints and
    may only choose ITU materials valid at the frequency. Every answer is validated before
    use; a timeout, HTTP error, rate limit or invalid answer leaves the scene unchanged
    and is reported. With --apply the proposals at or above --min-confidence are written
    to OUT with provenance (checker:model:prompt version, reason); a person's decisions
    are never replaced, rule decisions only with --override. Answers are cached.

    Example: scenekit materials check scenes/office --checker openai
    --base-url http://127.0.0.1:11434/v1 --model qwen2.5:7b --apply -o scenes/office
    """
    from scenekit.api import check_materials
    from scenekit.materials.checkers.review import report_rows

    f_hz = parse_frequency(frequency)
    console = err_console()
    if apply and out is None:
        raise typer.BadParameter("--apply needs -o OUT (pass -o SCENE to update it in place)")
    settings = {
        "name": checker,
        "base_url": base_url,
        "model": model,
        "api_key_env": api_key_env,
        "timeout_s": timeout,
        "retries": retries,
        "max_total_s": max_time,
        "structured": structured,
    }
    with user_errors(), progress_bar("asking the checker") as update:
        review = check_materials(
            scene_path,
            settings=settings,
            config=config,
            frequency_hz=f_hz,
            rules=rules or [],
            min_confidence=min_confidence,
            out=out if apply else None,
            override=override,
            force=force,
            cache_dir=cache_dir,
            use_cache=not no_cache,
            api_key_env=api_key_env,
            report=report,
            progress=update,
        )

    _print_table(review_title(review, f_hz), report_rows(review), console)
    for problem in review.problems:
        console.print(
            f"[yellow]request {problem.batch} ({_plural(len(problem.class_ids), 'class')}): "
            f"{problem.kind}: {escape(problem.message)}; those classes are unchanged[/yellow]"
        )
    changed_objects = sum(c.changed for c in review.classes)
    kept = sum(c.kept_rule for c in review.classes)
    summary = f"{_plural(review.batches, 'request')}, {_plural(review.cache_hits, 'cached class')}"
    if apply:
        summary += f"; {changed_objects} objects changed, {kept} rule decisions kept"
        if kept and not override:
            summary += " (--override replaces them)"
        summary += f"; wrote {escape(str(out))}" if out is not None else ""
    console.print(summary)
    if as_json:
        sys.stdout.write(review.to_json())
    if strict and review.problems:
        raise typer.Exit(STRICT_EXIT)


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}es" if word.endswith("s") else f"{n} {word}s"


def review_title(review: Review, f_hz: float) -> str:
    """Table title: checker, model and frequency."""
    return f"material check: {review.checker} ({review.model}) at {f_hz / 1e9:g} GHz"


def _print_table(title: str, rows: list[dict[str, object]], console: Console) -> None:
    table = Table(title=escape(title))
    for col in ("class", "count", "current → proposed", "conf.", "status", "reason"):
        table.add_column(col, justify="right" if col in ("count", "conf.") else "left")
    for row in rows:
        arrow = f"{row['current']} → {row['proposed']}" if row["proposed"] else str(row["current"])
        table.add_row(
            escape(str(row["class"])),
            str(row["count"]),
            escape(arrow),
            str(row["confidence"]),
            str(row["status"]),
            escape(str(row["reason"])),
        )
    console.print(table)


def register(materials_app: typer.Typer) -> None:
    """Add ``check`` to the ``materials`` group."""
    materials_app.command("check")(check_cmd)
