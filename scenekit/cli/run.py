"""``scenekit run BUNDLE --config pipeline.toml -o OUT``: scan bundle to twin, dataset and report."""

from __future__ import annotations

import contextlib
import json
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.markup import escape

from scenekit.cli.options import JsonFlag, err_console, fail
from scenekit.errors import ScenekitError

if TYPE_CHECKING:
    from scenekit.pipeline import PipelineResult, ProgressEvent

__all__ = ["register", "run_command"]

LINT_EXIT = 1


@contextmanager
def stage_display() -> Iterator[Callable[[ProgressEvent], None]]:
    """One rich display on stderr: a row per stage (pending, running with a bar, done, cached).

    Opened on the first event, so errors found before any stage starts print as one line.
    """
    from rich.progress import BarColumn, MofNCompleteColumn, Progress

    from scenekit.pipeline import STAGES

    stack = contextlib.ExitStack()
    state: dict[str, Any] = {}

    def opened() -> tuple[Progress, dict[str, Any]]:
        if "bar" not in state:
            bar = stack.enter_context(
                Progress(
                    "[progress.description]{task.description}",
                    BarColumn(),
                    MofNCompleteColumn(),
                    console=err_console(),
                    transient=False,
                )
            )
            state["bar"] = bar
            state["tasks"] = {
                name: bar.add_task(f"[dim]{i}/{len(STAGES)} {name}[/dim]", total=None, start=False)
                for i, name in enumerate(STAGES, 1)
            }
        return state["bar"], state["tasks"]

    def on_event(e: ProgressEvent) -> None:
        bar, tasks = opened()
        task = tasks[e.stage]
        head = f"{e.index}/{e.n_stages} {e.stage}"
        if e.status == "start":
            bar.start_task(task)
            bar.update(task, description=head)
        elif e.status == "step":
            bar.update(
                task,
                description=f"{head}: {escape(e.step)}",
                completed=e.done,
                total=e.total or None,
            )
        elif e.status == "done":
            bar.update(
                task,
                description=f"[green]{head} ({e.seconds:.1f} s)[/green]",
                completed=1,
                total=1,
            )
            bar.stop_task(task)
        elif e.status == "skipped":
            bar.update(task, description=f"[cyan]{head} (up to date)[/cyan]", completed=1, total=1)
        elif e.status == "off":
            bar.update(task, description=f"[dim]{head} (not applicable)[/dim]", total=1)

    with stack:
        yield on_event


def _summary(res: PipelineResult) -> dict[str, object]:
    return {
        "out": str(res.out),
        "report_html": str(res.report_html) if res.report_html else None,
        "report_json": str(res.report_json) if res.report_json else None,
        "twin": str(res.twin),
        "dataset": str(res.dataset),
        "ground_truth_dataset": str(res.ground_truth_dataset) if res.ground_truth_dataset else None,
        "stages": {
            s.name: {"status": s.status, "seconds": round(s.seconds, 3)} for s in res.stages
        },
        "fidelity": (res.fidelity or {}).get("metrics"),
        "fidelity_skipped": res.stage("fidelity").detail.get("skipped"),
        "plausibility": res.plausibility,
        "seconds": round(res.seconds, 3),
    }


def run_command(
    bundle: Annotated[
        Path, typer.Argument(help="Scan bundle folder (bundle.toml, scans/, odometry.csv, ...).")
    ],
    config: Annotated[
        Path,
        typer.Option("--config", "-c", help="Pipeline config (pipeline.toml).", show_default=False),
    ],
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Run folder to write.", show_default=False)
    ],
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Empty the run folder first (redo everything).")
    ] = False,
    force: Annotated[
        list[str] | None,
        typer.Option("--force", help="Redo this stage even if up to date (repeatable)."),
    ] = None,
    json_out: JsonFlag = False,
    api_key_env: Annotated[
        str | None,
        typer.Option(
            "--api-key-env",
            help="Let the materials checker send the key in this environment variable to the "
            "config's base_url (a pipeline config alone never sends a key).",
        ),
    ] = None,
) -> None:
    """Reconstruct, assign materials, lint, simulate, compare with ground truth, report.

    Stages whose inputs are unchanged since the last run into OUT are skipped, so a re-run
    is fast. A reconstruction that fails a plausibility check at level error (a ceiling
    below the sensor, no walls, ...) stops the run before anything is simulated (exit 1,
    see OUT/reconstruct/report.json); lint errors stop it (exit 1) after writing
    OUT/lint.json.

    Example: `scenekit run samples/sim_office_bundle --config samples/pipeline.toml -o out/demo`
    """
    from scenekit.errors import PlausibilityError
    from scenekit.materials.checkers.keys import granted
    from scenekit.pipeline import LintFailedError, run

    console = err_console()
    try:
        with granted(api_key_env), stage_display() as on_event:
            res = run(
                bundle,
                config,
                out,
                overwrite=overwrite,
                force=tuple(force or ()),
                progress=on_event,
            )
    except PlausibilityError as err:
        console.print(f"[red]error:[/red] {escape(err.one_line())}")
        for pf in err.findings:
            console.print(f"  {pf['level']} {pf['code']} {pf['title']}: {escape(pf['message'])}")
        raise typer.Exit(err.exit_code) from None
    except LintFailedError as err:
        console.print(f"[red]error:[/red] {escape(err.one_line())}")
        for f in err.findings[:20]:
            console.print(
                f"  {escape(str(f.get('path')))}:{f['start']['line']}:{f['start']['column']}: "
                f"{f['code']} [{f['name']}] {escape(f['message'])}"
            )
        raise typer.Exit(LINT_EXIT) from None
    except ScenekitError as err:
        raise fail(err) from None
    for pf in res.plausibility:
        console.print(
            f"[yellow]{pf['level']} {pf['code']} {pf['title']}:[/] {escape(pf['message'])}"
        )
    skipped = res.stage("fidelity").detail.get("skipped")
    if skipped:
        console.print(f"[yellow]fidelity skipped:[/] {escape(skipped['reason'])}")
        console.print(f"  how to provide it: {escape(skipped['hint'])}")
    summary = _summary(res)
    if json_out:
        sys.stdout.write(json.dumps(summary, indent=2) + "\n")
    fid = summary["fidelity"]
    if isinstance(fid, dict):
        pg, beams = fid["path_gain_db"], fid["beams"]
        rmse = pg.get("rmse")
        top1, topk = beams.get("top1"), beams.get("top_k")
        console.print(
            "twin vs ground truth: path-gain RMSE "
            + (f"{rmse:.2f} dB" if rmse is not None else "n/a")
            + (f", best beam top-1 {top1:.0%}" if top1 is not None else "")
            + (f", top-{beams['k']} {topk:.0%}" if topk is not None else "")
        )
    ran = sum(s.status == "ran" for s in res.stages)
    console.print(
        f"{ran} stages ran, {sum(s.status == 'skipped' for s in res.stages)} up to date, "
        f"in {res.seconds:.1f} s; report: {escape(str(res.report_html or res.out))}"
    )


def register(app: typer.Typer) -> None:
    """Add the ``run`` command to ``app``."""
    app.command("run")(run_command)
