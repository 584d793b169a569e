"""Shared CLI option parsing (frequencies with units, key=value params), consoles, and the
typer options that mean the same in several commands (as ``Annotated`` aliases)."""

from __future__ import annotations

import contextlib
import re
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape

from scenekit.errors import ScenekitError

_FREQ = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*([kMGT]?Hz)?\s*$", re.IGNORECASE)
_SCALE = {"": 1.0, "hz": 1.0, "khz": 1e3, "mhz": 1e6, "ghz": 1e9, "thz": 1e12}
MIN_FREQUENCY_HZ = 1e6
MAX_FREQUENCY_HZ = 1e12

# -- options shared by several commands (same flags, same meaning) ----------------------------

JsonFlag = Annotated[bool, typer.Option("--json", help="Machine-readable JSON on stdout.")]
"""``--json``: the command's result (report, summary) as JSON on stdout; messages stay on stderr."""

SceneArg = Annotated[
    Path,
    typer.Argument(metavar="SCENE", help="Scene dir (or a Mitsuba XML file).", show_default=False),
]
"""The scene a command reads: a scene dir or a Mitsuba XML file."""

SceneOut = Annotated[
    Path, typer.Option("-o", "--out", help="Scene dir to write.", show_default=False)
]
"""``-o/--out``: the scene dir a command writes."""

ForceScene = Annotated[bool, typer.Option("--force", help="Replace OUT if it is a scene dir.")]
"""``--force``: replace an existing scene dir at OUT (anything else there is refused)."""

ForceBundle = Annotated[bool, typer.Option("--force", help="Replace OUT if it is a bundle.")]
"""``--force``: replace an existing scan bundle at OUT (anything else there is refused)."""

MaterialFrequency = Annotated[
    str,
    typer.Option(
        "--frequency", "-f", help="Choose materials valid at this frequency (3.5e9, 28GHz)."
    ),
]
"""``-f/--frequency``: the carrier [text with units, see :func:`parse_frequency`] at which
every material chosen (by a rule or a checker) must be defined."""

NamingRules = Annotated[
    list[Path] | None,
    typer.Option(
        "--rules", "-r", help="Extra naming-rules TOML, tried before the defaults (repeatable)."
    ),
]
"""``-r/--rules``: naming-rule files tried before the packaged defaults."""

ResumeFlag = Annotated[
    bool,
    typer.Option("--resume", help="Continue an earlier run into OUT, keeping what it completed."),
]
"""``--resume``: keep the complete parts of an earlier run (or sweep) into OUT; it must have
been started with the same inputs."""

OverwriteFlag = Annotated[bool, typer.Option("--overwrite", help="Replace an earlier run in OUT.")]
"""``--overwrite``: remove an earlier run (or sweep) in OUT first; anything else there is refused."""


def parse_frequency(text: str) -> float:
    """``"3.5e9"``, ``"3.5GHz"``, ``"700 MHz"`` -> Hz; a typer error for anything else."""
    m = _FREQ.match(text)
    if not m:
        raise typer.BadParameter(f"{text!r} is not a frequency; write e.g. 3.5e9 or 28GHz")
    value = float(m.group(1)) * _SCALE[(m.group(2) or "").lower()]
    if not MIN_FREQUENCY_HZ <= value <= MAX_FREQUENCY_HZ:
        raise typer.BadParameter(
            f"{value:g} Hz is outside 1 MHz .. 1 THz (did you mean {text}GHz?)"
            if m.group(2) is None and value < MIN_FREQUENCY_HZ
            else f"{value:g} Hz is outside 1 MHz .. 1 THz"
        )
    return value


def parse_params(items: list[str]) -> dict[str, str]:
    """``["name=value", ...]`` -> dict, for Mitsuba ``$param`` substitution."""
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise typer.BadParameter(f"{item!r} is not NAME=VALUE")
        out[key] = value
    return out


def err_console() -> Console:
    """Rich console on stderr for human messages and progress (never machine output)."""
    return Console(stderr=True, highlight=False, soft_wrap=True)


def fail(err: ScenekitError) -> typer.Exit:
    """Print a user error as one line on stderr and return the ``typer.Exit`` to raise."""
    sys.stderr.write(f"error: {err.one_line()}\n")
    return typer.Exit(err.exit_code)


@contextlib.contextmanager
def user_errors() -> Iterator[None]:
    """Turn a :class:`~scenekit.errors.ScenekitError` raised inside into :func:`fail`'s one
    line on stderr and its exit code (every other exception passes through)."""
    try:
        yield
    except ScenekitError as exc:
        raise fail(exc) from None


@contextlib.contextmanager
def progress_bar(description: str) -> Iterator[Callable[[int, int], None]]:
    """A transient rich progress bar on stderr; yields ``update(done, total)``."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    with Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=err_console(),
        transient=True,
    ) as bar:
        task = bar.add_task(description, total=None)

        def update(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield update


def warn_crossed_twice(scene: Path, console: Console) -> None:
    """Print lint SK411 (a wall crossed twice) for ``scene`` as warnings, at most 5 lines."""
    from scenekit.lint.crossed import crossed_twice

    found = crossed_twice(scene)
    for f in found[:5]:
        console.print(f"[yellow]warning[/yellow] {f.code} {escape(f.message)}")
    if len(found) > 5:
        console.print(f"[yellow]warning[/yellow] SK411: {len(found) - 5} more; run `scenekit lint`")
