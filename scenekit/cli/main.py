"""The ``scenekit`` command: one typer app; each command group lives in its own module.

Every module here exposes ``register(app)``. Heavy libraries (sionna, mitsuba, open3d,
h5py) are imported inside the command functions, so ``scenekit --help`` stays fast.
"""

from __future__ import annotations

import sys

import typer

from scenekit._version import __version__
from scenekit.cli.options import fail

__all__ = ["app", "fail", "main"]

app = typer.Typer(
    name="scenekit",
    help=(
        "Scans of real buildings to validated, material-annotated Sionna RT scenes, "
        "and those scenes to channel datasets.\n\n"
        "Typical flow: convert (or reconstruct) -> materials assign -> lint -> simulate."
    ),
    no_args_is_help=True,
    rich_markup_mode="markdown",
    pretty_exceptions_show_locals=False,
    add_completion=False,
)


def _version_callback(value: bool) -> None:
    if value:
        sys.stdout.write(f"scenekit {__version__}\n")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: bool = typer.Option(
        False,
        "--version",
        callback=_version_callback,
        is_eager=True,
        help="Print the version and exit.",
    ),
) -> None:
    """scenekit command-line interface."""


def _register_all() -> None:
    from scenekit.cli import (
        convert,
        doctor,
        export,
        lint,
        materials,
        osm,
        run,
        scan,
        simulate,
        sweep,
    )

    for module in (run, scan, convert, materials, lint, simulate, sweep, export, osm, doctor):
        module.register(app)


_register_all()


def main() -> None:  # pragma: no cover - console entry point
    app()
