"""``scenekit lint``: the material-lint for CI and pre-commit."""

from __future__ import annotations

import os
import sys
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from scenekit.cli.options import parse_frequency, user_errors
from scenekit.errors import ConfigError


class Format(StrEnum):
    """Output formats."""

    text = "text"
    json = "json"
    sarif = "sarif"
    github = "github"


class FailOn(StrEnum):
    """Lowest severity that makes the exit code 1."""

    error = "error"
    warning = "warning"
    note = "note"


def _codes(values: list[str] | None) -> list[str]:
    out: list[str] = []
    for v in values or []:
        out.extend(c.strip() for c in v.split(",") if c.strip())
    return out


def _band(text: str) -> tuple[float, float]:
    lo, sep, hi = text.partition(":")
    if not sep:
        raise typer.BadParameter(f"{text!r} is not FMIN:FMAX (e.g. 24.25GHz:29.5GHz)")
    f_lo, f_hi = parse_frequency(lo), parse_frequency(hi)
    if f_lo > f_hi:
        raise typer.BadParameter(f"band {text!r} has FMIN > FMAX")
    return f_lo, f_hi


HELP = """Check Mitsuba XML scenes for what would stop Sionna RT or make its physics wrong.

PATHS are scene files or folders (searched for `*.xml` files whose root is `<scene>`;
other XML is skipped). Needs neither Sionna nor a GPU. Exit code: 0 clean (or only findings below
--fail-on), 1 findings, 2 usage, config or I/O error.

Configure in `pyproject.toml` under `[tool.scenekit.lint]` (see docs/lint.md); the
command line wins. Suppress inline with `<!-- scenekit: ignore[SK109] reason -->`.

Examples:

`scenekit lint scenes/`

`scenekit lint scene.xml --frequency 28GHz`

`scenekit lint scenes/ --band 24.25GHz:29.5GHz --ignore SK116`

`scenekit lint scenes/ --format sarif > lint.sarif`

`scenekit lint scene.xml --fix`

`scenekit lint scene.xml --fix --unsafe-fixes`

`scenekit lint ris/ --allow-outside ris/shared_meshes`

`scenekit lint --explain SK102`
"""


def lint(
    paths: Annotated[
        list[Path] | None,
        typer.Argument(help="Scene files or folders.", show_default=False),
    ] = None,
    output_format: Annotated[
        Format, typer.Option("--format", help="text, json, sarif (SARIF 2.1.0) or github.")
    ] = Format.text,
    frequency: Annotated[
        str | None,
        typer.Option(
            "--frequency",
            "-f",
            help="Also check ITU materials at this frequency (3.5e9, 28GHz).",
            show_default=False,
        ),
    ] = None,
    band: Annotated[
        str | None,
        typer.Option(
            "--band",
            help="Check ITU materials over FMIN:FMAX (24.25GHz:29.5GHz).",
            show_default=False,
        ),
    ] = None,
    select: Annotated[
        list[str] | None,
        typer.Option(
            "--select",
            help="Only these rules: codes, prefixes (SK1), names or ALL; "
            "comma-separated or repeated. Replaces the config's select.",
            show_default=False,
        ),
    ] = None,
    extend_select: Annotated[
        list[str] | None,
        typer.Option("--extend-select", help="Add rules to the selection.", show_default=False),
    ] = None,
    ignore: Annotated[
        list[str] | None,
        typer.Option(
            "--ignore", help="Skip these rules (added to the config's ignore).", show_default=False
        ),
    ] = None,
    fix: Annotated[
        bool, typer.Option("--fix", help="Apply safe fixes in place (physics never changes).")
    ] = False,
    unsafe_fixes: Annotated[
        bool | None,
        typer.Option(
            "--unsafe-fixes/--no-unsafe-fixes",
            help="Also offer fixes that change the physics (SK411 halves a thickness); "
            "--fix then applies them too. Default: the config's unsafe-fixes (false).",
            show_default=False,
        ),
    ] = None,
    exit_zero: Annotated[
        bool, typer.Option("--exit-zero", help="Exit 0 even when there are findings.")
    ] = False,
    fail_on: Annotated[
        FailOn | None,
        typer.Option(
            "--fail-on", help="Lowest severity that fails (default: warning).", show_default=False
        ),
    ] = None,
    explain: Annotated[
        str | None,
        typer.Option(
            "--explain",
            help="Print the documentation of a rule (code or name; ALL lists them).",
            show_default=False,
        ),
    ] = None,
    config: Annotated[
        Path | None,
        typer.Option(
            "--config",
            help="Config file (pyproject.toml or a TOML with the lint keys); "
            "default: the nearest pyproject.toml with [tool.scenekit.lint].",
            show_default=False,
        ),
    ] = None,
    rules: Annotated[
        list[Path] | None,
        typer.Option(
            "--rules", help="Extra naming-rules TOML file (repeatable).", show_default=False
        ),
    ] = None,
    allow_outside: Annotated[
        list[Path] | None,
        typer.Option(
            "--allow-outside",
            help="A folder outside the scene's that mesh paths and includes may lead to "
            "(a shared meshes/ folder); repeatable. Adds to the config's allow-outside.",
            show_default=False,
        ),
    ] = None,
    mesh_data: Annotated[
        bool,
        typer.Option(
            "--mesh-data/--no-mesh-data",
            help="Read mesh bodies (NaN, non-triangle, degenerate checks); headers are always read.",
        ),
    ] = True,
) -> None:
    """Check Mitsuba XML scenes (see the long help)."""
    from scenekit.lint import reporters
    from scenekit.lint.engine import explain as explain_rule
    from scenekit.lint.engine import lint_paths
    from scenekit.lint.registry import all_rules
    from scenekit.lint.runconfig import CliOverrides, build_run

    with user_errors():
        if explain is not None:
            if explain.upper() == "ALL":
                for r in all_rules():
                    sys.stdout.write(f"{r.code}  {r.name:32s} {r.severity.value:8s} {r.summary}\n")
            else:
                sys.stdout.write(explain_rule(explain))
            raise typer.Exit(0)
        if not paths:
            raise ConfigError("no PATHS given", hint="try: scenekit lint scenes/  (or --help)")
        overrides = CliOverrides(
            select=_codes(select) if select else None,
            extend_select=_codes(extend_select),
            ignore=_codes(ignore),
            frequency_hz=parse_frequency(frequency) if frequency is not None else None,
            band_hz=_band(band) if band is not None else None,
            fail_on=fail_on.value if fail_on is not None else None,
            rules=list(rules or []),
            check_mesh_data=mesh_data,
            unsafe_fixes=unsafe_fixes,
            allow_outside=list(allow_outside or []),
        )
        run, threshold = build_run(paths, config, overrides)
        results, skipped = lint_paths(paths, run, fix=fix)

    if output_format is Format.text:
        colour = sys.stdout.isatty() and "NO_COLOR" not in os.environ
        sys.stdout.write(reporters.text(results, colour=colour))
        summary = reporters.summarise(results, skipped)
        sys.stderr.write(summary.text() + "\n")
    elif output_format is Format.json:
        sys.stdout.write(reporters.json_report(results, skipped))
    elif output_format is Format.sarif:
        sys.stdout.write(reporters.sarif_report(results))
    else:
        sys.stdout.write(reporters.github_report(results, skipped))
    sys.stdout.flush()
    failing = any(f.severity.rank >= threshold.rank for r in results for f in r.findings)
    raise typer.Exit(1 if failing and not exit_zero else 0)


def register(app: typer.Typer) -> None:
    """Add ``lint`` to the app."""
    app.command("lint", help=HELP, no_args_is_help=False)(lint)
