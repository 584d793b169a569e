"""``scenekit sweep SWEEP.toml -o DIR``: scenes x placements x configs on local processes or Ray."""

from __future__ import annotations

import contextlib
import json
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.markup import escape

from scenekit.cli.options import JsonFlag, OverwriteFlag, ResumeFlag, err_console, user_errors

if TYPE_CHECKING:
    from scenekit.sweep.driver import SweepProgress

__all__ = ["register"]


def _eta(seconds: float | None) -> str:
    if seconds is None:
        return "ETA -"
    s = int(seconds + 0.5)
    return f"ETA {s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


@contextlib.contextmanager
def _sweep_bar() -> Iterator[Any]:
    """The progress bar style of ``progress_bar`` (stderr, transient) with the sweep's
    cells, receivers/s and ETA; yields ``update(SweepProgress)``."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    console = err_console()
    with Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        "shards",
        "{task.fields[cells]}",
        TimeElapsedColumn(),
        console=console,
        transient=True,
    ) as bar:
        task = bar.add_task("sweep", total=None, cells="")

        def update(p: SweepProgress) -> None:
            if p.message and p.event in ("retry", "failed"):
                colour = "yellow" if p.event == "retry" else "red"
                bar.console.print(f"[{colour}]{p.event}[/{colour}] {escape(p.message)}")
            cells = (
                f"cells {p.cells_done}/{p.cells_total}"
                + (f" ({p.cells_failed} failed)" if p.cells_failed else "")
                + f"  {p.receivers_per_s:.1f} rx/s  {_eta(p.eta_s)}"
            )
            bar.update(task, completed=p.shards_done, total=p.shards_total or None, cells=cells)

        yield update


def sweep_command(
    spec: Annotated[
        Path,
        typer.Argument(
            metavar="SWEEP.toml",
            help="Sweep file (scenes, placements, configs).",
            show_default=False,
        ),
    ],
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Sweep dir to write.", show_default=False)
    ],
    executor: Annotated[
        str, typer.Option("--executor", "-e", help="local (processes here) or ray.")
    ] = "local",
    jobs: Annotated[
        int | None,
        typer.Option(
            "--jobs", "-j", help="Parallel jobs (default: one per CPU).", show_default=False
        ),
    ] = None,
    threads: Annotated[int, typer.Option("--threads", help="Dr.Jit threads per job.")] = 1,
    address: Annotated[
        str | None,
        typer.Option(
            "--address", help="Ray cluster to join (auto, or HOST:PORT).", show_default=False
        ),
    ] = None,
    resume: ResumeFlag = False,
    overwrite: OverwriteFlag = False,
    max_retries: Annotated[
        int, typer.Option("--max-retries", help="Retries of a task whose worker died.")
    ] = 3,
    json_out: JsonFlag = False,
) -> None:
    """Simulate every scene x transmitter placement x config into one run dir each.

    Writes `DIR/runs/<scene>/<config>/<placement>/` (ordinary run dirs), `placements.csv`,
    `sweep_summary.json` and, last, `sweep_manifest.csv` (sha256 of every run's manifest).
    A failing cell is recorded and the others go on (exit code 1 at the end).

    Examples:

    `scenekit sweep sweep.toml -o out/sweep --jobs 2`

    `scenekit sweep sweep.toml -o out/sweep --executor ray --address auto --resume`
    """
    from scenekit.sweep import sweep

    stack = contextlib.ExitStack()
    bar: list[Any] = []

    def progress(p: SweepProgress) -> None:
        if not bar:  # opened lazily, so early errors print as one clean line
            bar.append(stack.enter_context(_sweep_bar()))
        bar[0](p)

    console = err_console()
    try:
        with user_errors(), stack:
            result = sweep(
                spec,
                out,
                executor=executor,
                jobs=jobs,
                threads=threads,
                address=address,
                resume=resume,
                overwrite=overwrite,
                max_retries=max_retries,
                progress=progress,
            )
    except KeyboardInterrupt:
        sys.stderr.write(f"interrupted; `--resume` continues {out} where it stopped\n")
        raise typer.Exit(130) from None
    summary = json.loads(result.summary.read_text(encoding="utf-8"))
    if json_out:
        sys.stdout.write(json.dumps(summary, indent=2) + "\n")
    c, t = summary["cells"], summary["timings_s"]
    console.print(
        f"{c['complete']}/{c['total']} cells complete ({c['reused']} reused, {c['failed']} failed), "
        f"{summary['shards']['computed']} shards computed, {result.retries} retries, "
        f"{result.receivers_per_s:.1f} receivers/s; start-up {t['startup']:.1f} s, "
        f"total {t['wall']:.1f} s -> {escape(str(result.manifest))}"
    )
    for f in result.failures:
        console.print(f"[red]failed[/red] {escape(f.cell)} at {escape(f.task)}: {escape(f.error)}")
    if result.failures:
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    """Add the ``sweep`` command to ``app``."""
    app.command("sweep")(sweep_command)
