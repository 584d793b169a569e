"""``scenekit materials``: the ITU table and batch assignment by naming rules."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.table import Table

from scenekit.cli.options import (
    JsonFlag,
    MaterialFrequency,
    NamingRules,
    SceneArg,
    SceneOut,
    err_console,
    parse_frequency,
    user_errors,
)

materials_app = typer.Typer(
    help="ITU-R P.2040 materials: print the table, assign materials by object names.",
    no_args_is_help=True,
)


@materials_app.command("table")
def table_cmd(
    frequency: Annotated[
        str | None,
        typer.Option(
            "--frequency", "-f", help="Show eps_r and sigma at this frequency (3.5e9, 28GHz)."
        ),
    ] = None,
    as_json: JsonFlag = False,
) -> None:
    """Print the ITU-R P.2040 material table with its valid bands.

    With --frequency, each material's relative permittivity and conductivity [S/m] at
    that frequency, or "undefined" where the ITU fit has no band (Sionna refuses those).
    """
    from scenekit.materials.itu import load_itu_table, table_rows

    f_hz = parse_frequency(frequency) if frequency else None
    with user_errors():
        table = load_itu_table()
    rows = table_rows(table, f_hz)
    if as_json:
        doc = {"table_version": table.version, "frequency_hz": f_hz, "materials": rows}
        sys.stdout.write(json.dumps(doc, indent=2) + "\n")
        return
    title = f"ITU-R P.2040 materials ({table.version})"
    if f_hz is not None:
        title += f" at {f_hz / 1e9:g} GHz"
    out = Table(title=title)
    out.add_column("material")
    out.add_column("valid bands")
    if f_hz is not None:
        out.add_column("eps_r", justify="right")
        out.add_column("sigma [S/m]", justify="right")
    for row in rows:
        cells = [str(row["material"]), str(row["bands"])]
        if f_hz is not None:
            if row["defined"]:
                cells += [
                    f"{row['relative_permittivity']:.4g}",
                    f"{row['conductivity_s_per_m']:.4g}",
                ]
            else:
                cells += ["[red]undefined[/red]", ""]
        out.add_row(*cells)
    from rich.console import Console

    Console().print(out)


@materials_app.command("assign")
def assign_cmd(
    scene_path: SceneArg,
    out: SceneOut,
    rules: NamingRules = None,
    frequency: MaterialFrequency = "3.5GHz",
    only_unassigned: Annotated[
        bool,
        typer.Option(
            "--only-unassigned", help="Touch only objects without a material (or a default one)."
        ),
    ] = False,
    force: Annotated[
        bool, typer.Option("--force", help="Override user/checker decisions and replace OUT.")
    ] = False,
) -> None:
    """Assign materials to every object whose name matches a naming rule.

    Rules are ordered regex patterns (English, German, Chinese: wall/Wand/墙, window/
    Fenster/窗户, ...) mapping a name to a category, ITU materials in order of preference
    and a thickness. Each decision is recorded in scene.json with the rule that made it;
    unmatched objects are listed. Running it again on its output changes nothing.

    Example: scenekit materials assign scenes/office -o scenes/office --force -f 28GHz
    """
    from scenekit.materials.assign import assign_scene_dir

    f_hz = parse_frequency(frequency)
    console = err_console()
    with user_errors():
        result = assign_scene_dir(
            scene_path,
            out,
            rules=list(rules or []),
            frequency_hz=f_hz,
            force=force,
            only_unassigned=only_unassigned,
        )
    for name, rule_id, label in result.assigned:
        console.print(f"  {escape(name)}: {escape(label)} (rule {escape(rule_id)})")
    for name, rule_id in result.no_valid_material:
        console.print(
            f"  [yellow]{escape(name)}: rule {escape(rule_id)} has no material valid at "
            f"{f_hz / 1e9:g} GHz; left as it was[/yellow]"
        )
    if result.unmatched:
        shown = ", ".join(result.unmatched[:20]) + (" ..." if len(result.unmatched) > 20 else "")
        console.print(f"[yellow]unmatched ({len(result.unmatched)}):[/yellow] {escape(shown)}")
    console.print(
        f"wrote {escape(str(out))}: {len(result.assigned)} assigned, {len(result.unchanged)} unchanged, "
        f"{len(result.kept)} kept, {len(result.unmatched)} unmatched"
    )


@materials_app.command("explain")
def explain_cmd(
    scene: Annotated[
        Path, typer.Argument(help="Scene dir (or its scene.xml).", show_default=False)
    ],
    name: Annotated[str, typer.Argument(help="Object name, e.g. wall_003.", show_default=False)],
    rules: Annotated[
        list[Path] | None,
        typer.Option(
            "--rules", help="Extra rule files the scene was assigned with (to show their rule)."
        ),
    ] = None,
    as_json: JsonFlag = False,
) -> None:
    """Say why OBJECT got its material: who decided (rule, evidence, checker, user), the
    rule and its conditions, the evidence the scan measured, and the reason given.

    Example: `scenekit materials explain out/demo/twin wall_002`
    """
    from scenekit.materials.explain import explain_object
    from scenekit.materials.rules import load_naming_rules
    from scenekit.scene.scenedir import read_scene_dir

    folder = scene.parent if scene.suffix.lower() == ".xml" else scene
    with user_errors():
        info = explain_object(read_scene_dir(folder), name, load_naming_rules(list(rules or [])))
    if as_json:
        sys.stdout.write(json.dumps(info, indent=2) + "\n")
        return
    out = typer.echo
    mat = info["material"] or {}
    label = mat.get("itu_type") or mat.get("kind") or "none"
    out(
        f"{info['object']} ({info['category'] or 'no category'}): {label}"
        + (f", {mat['thickness_m']:g} m" if "thickness_m" in mat else "")
    )
    out(f"  decided by: {info['decided_by']}" + (f" (rule {info['rule']})" if info["rule"] else ""))
    if info["why"]:
        out(f"  why: {info['why']}")
    detail = info.get("rule_detail")
    if detail:
        out(f"  rule: {detail['description']}")
        if detail["when"]:
            conds = ", ".join(f"{k} = {json.dumps(v)}" for k, v in detail["when"].items())
            out(f"  rule applies when: {conds}")
    if info["evidence"]:
        out("  evidence (measured by the reconstruction):")
        for key, value in info["evidence"].items():
            out(f"    {key}: {value}")


def register(app: typer.Typer) -> None:
    """Add the ``materials`` group to the app."""
    from scenekit.cli.materials_check import register as _register_check

    _register_check(materials_app)
    app.add_typer(materials_app, name="materials")
