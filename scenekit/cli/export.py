"""``scenekit export deepmimo RUN_DIR -o SCENARIO_DIR``: run dirs in other tools' formats."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from scenekit.cli.options import JsonFlag, err_console, user_errors

__all__ = ["register"]

export_app = typer.Typer(
    help="Write a `scenekit simulate` run dir in another tool's format (DeepMIMO v4).",
    no_args_is_help=True,
)


@export_app.command("deepmimo")
def deepmimo_command(
    run_dir: Annotated[
        Path, typer.Argument(help="Run dir written by `scenekit simulate`.", show_default=False)
    ],
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            "-o",
            help="Scenario folder to write; its lower-case name is what deepmimo.load takes.",
            show_default=False,
        ),
    ],
    name: Annotated[
        str | None,
        typer.Option("--name", help="Title recorded in params.json (default: the folder name)."),
    ] = None,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Replace an existing DeepMIMO scenario at -o.")
    ] = False,
    json_out: JsonFlag = False,
) -> None:
    """Export paths (power, phase, delay, angles, interactions), TX/RX sets, materials and the
    scene meshes as a DeepMIMO v4 scenario that `deepmimo.load` reads (docs/deepmimo.md).

    Beam labels, radio maps, sensors, CIR/CFR and Doppler stay in the run dir; the report
    lists them.

    Examples:

    `scenekit export deepmimo runs/office -o deepmimo_scenarios/office`

    `scenekit export deepmimo runs/office -o /data/dm/office_28ghz --name "Office, 28 GHz" --json`

    Then in Python: `dm.config.set("scenarios_folder", "deepmimo_scenarios"); dm.load("office")`.
    """
    from scenekit.dataset.deepmimo import export_deepmimo
    from scenekit.materials.itu import load_itu_table

    table = load_itu_table()
    with user_errors():
        report = export_deepmimo(
            run_dir,
            out,
            name=name,
            overwrite=overwrite,
            itu=lambda itu_type, f_hz: table.get(itu_type).properties_at(f_hz),
        )
    if json_out:
        sys.stdout.write(json.dumps(report.to_dict(), indent=2) + "\n")
        return
    con = err_console()
    con.print(
        f"wrote DeepMIMO scenario {report.scenario_dir} ({len(report.files)} files): "
        f"{len(report.tx_sets)} TX sets, {len(report.rx_sets)} RX sets, {report.n_links} links, "
        f"up to {report.max_paths} paths",
        markup=False,
    )
    for note in report.notes:
        con.print(f"note: {note}", markup=False)
    con.print("not exported (kept in the run dir):", markup=False)
    for item in report.not_exported:
        con.print(f"  - {item}", markup=False)
    con.print("load it with:\n" + report.load_snippet(), markup=False)


def register(app: typer.Typer) -> None:
    """Add the ``export`` group to ``app``."""
    app.add_typer(export_app, name="export")
