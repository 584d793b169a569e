"""``scenekit simulate SCENE --config sim.toml -o RUN_DIR``: channel datasets with Sionna RT."""

from __future__ import annotations

import contextlib
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated

import typer

from scenekit.cli.options import (
    JsonFlag,
    OverwriteFlag,
    ResumeFlag,
    err_console,
    user_errors,
    warn_crossed_twice,
)

__all__ = ["register"]


def simulate_command(
    scene: Annotated[
        Path, typer.Argument(help="Scene dir (scene.xml + scene.json) or Mitsuba XML.")
    ],
    config: Annotated[
        Path,
        typer.Option(
            "--config", "-c", help="Simulation config (.toml/.yaml/.json).", show_default=False
        ),
    ],
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Run directory to write.", show_default=False)
    ],
    resume: ResumeFlag = False,
    overwrite: OverwriteFlag = False,
    images: Annotated[
        bool | None,
        typer.Option(
            "--images/--no-images",
            help="Write PNG/MP4 (default: the config's output.images).",
            show_default=False,
        ),
    ] = None,
    json_out: JsonFlag = False,
) -> None:
    """Trace paths, CIR/CFR/taps, beam labels and radio maps into channels.h5 + manifest.csv."""
    from scenekit.cli.options import progress_bar
    from scenekit.rt.simulate import simulate

    stack = contextlib.ExitStack()
    bar: list[Callable[[int, int], None]] = []

    def progress(stage: str, done: int, total: int) -> None:
        if not bar:  # opened lazily, so early errors print as one clean line
            bar.append(stack.enter_context(progress_bar("simulate")))
        bar[0](done, total)

    warn_crossed_twice(scene, err_console())
    with user_errors(), stack:
        result = simulate(
            scene,
            config,
            out,
            resume=resume,
            overwrite=overwrite,
            progress=progress,
            images=images,
        )
    summary = {
        "run_dir": str(result.run_dir),
        "channels": str(result.channels),
        "manifest": str(result.manifest),
        "receivers": result.n_receivers,
        "samples": result.n_samples,
        "shards": result.n_shards,
        "shards_computed": result.shards_computed,
        "shards_reused": result.shards_reused,
        "radio_maps": list(result.radio_maps),
        "images": [str(p) for p in result.images],
        "seconds": round(result.seconds, 3),
    }
    if json_out:
        sys.stdout.write(json.dumps(summary, indent=2) + "\n")
    else:
        err_console().print(
            f"wrote {result.n_samples} samples in {result.n_shards} shards "
            f"({result.shards_reused} reused), {len(result.radio_maps)} radio maps, "
            f"{len(result.images)} images to {result.run_dir} in {result.seconds:.1f} s"
        )


def register(app: typer.Typer) -> None:
    """Add the ``simulate`` command to ``app``."""
    app.command("simulate")(simulate_command)
