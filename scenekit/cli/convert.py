"""``scenekit convert``."""

from __future__ import annotations

from typing import Annotated

import typer
from rich.markup import escape

from scenekit.cli.options import (
    ForceScene,
    SceneOut,
    err_console,
    parse_frequency,
    parse_params,
    progress_bar,
    user_errors,
    warn_crossed_twice,
)


def convert(
    src: Annotated[
        str,
        typer.Argument(
            help="Mitsuba 3 XML scene to read, or sionna:NAME for a Sionna example (sionna:munich).",
            show_default=False,
        ),
    ],
    out: SceneOut,
    default_material: Annotated[
        str | None,
        typer.Option(
            "--default-material",
            help="ITU type for shapes without a radio material (e.g. concrete); "
            "without it such shapes are an error.",
        ),
    ] = None,
    frequency: Annotated[
        str,
        typer.Option("--frequency", "-f", help="Check materials at this frequency (3.5e9, 28GHz)."),
    ] = "3.5GHz",
    param: Annotated[
        list[str] | None,
        typer.Option("--param", "-p", help="NAME=VALUE for $NAME in the XML (repeatable)."),
    ] = None,
    force: ForceScene = False,
    copy_external: Annotated[
        bool,
        typer.Option(
            "--copy-external/--no-copy-external",
            help="Bring meshes outside the scene's folder (a shared ../meshes) into OUT, when "
            "they are mesh files you own. Use --no-copy-external for scenes you did not write: "
            "any path leaving the folder is then an error.",
        ),
    ] = True,
) -> None:
    """Normalise any Mitsuba XML scene into a scene dir.

    The scene dir holds `scene.xml` (explicit `itu-radio-material` / `radio-material`
    bsdfs, shape ids `mesh-<name>`), `meshes/<name>.ply` (binary, metres) and `scene.json`
    (per-object material, thickness and provenance). Legacy `mat-itu_*` bsdfs,
    obj/serialized meshes, cube/rectangle primitives, `to_world` transforms,
    `<default>`/`$param` and `<include>` are resolved. Nothing is written when anything
    is wrong (exit code 2 and one line saying what, where and how to fix it).

    Examples:

    `scenekit convert sionna:simple_street_canyon -o scenes/canyon`

    `scenekit convert blender_export.xml -o scenes/office --default-material concrete`

    `scenekit convert downloaded/scene.xml -o scenes/x --no-copy-external`
    """
    from scenekit.convert import convert_xml
    from scenekit.materials.itu import load_itu_table
    from scenekit.rt.examples import resolve_scene_arg
    from scenekit.scene.model import RadioMaterialSpec

    f_hz = parse_frequency(frequency)
    console = err_console()
    with user_errors():
        table = load_itu_table()
        spec = None
        if default_material is not None:
            spec = RadioMaterialSpec(kind="itu", itu_type=table.get(default_material).name)
        with progress_bar("writing meshes") as update:
            report = convert_xml(
                resolve_scene_arg(src),
                out,
                params=parse_params(param or []),
                default_material=spec,
                frequency_hz=f_hz,
                overwrite=force,
                table=table,
                progress=update,
                copy_external=copy_external,
            )
    for change in report.changes:
        console.print(f"  changed: {escape(change)}")
    n = len(report.scene.objects)
    console.print(f"wrote {escape(str(out))}: {n} objects, {len(report.changes)} changes")
    warn_crossed_twice(out, console)


def register(app: typer.Typer) -> None:
    """Add ``convert`` to the app."""
    app.command("convert")(convert)
