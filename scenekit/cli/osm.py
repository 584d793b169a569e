"""``scenekit osm`` (an outdoor scene from an OpenStreetMap file) and ``scenekit compose``."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Literal

import typer
from rich.markup import escape

from scenekit.cli.options import (
    ForceScene,
    JsonFlag,
    MaterialFrequency,
    SceneOut,
    err_console,
    parse_frequency,
    progress_bar,
    user_errors,
)
from scenekit.errors import ConfigError

GroundChoice = Literal["medium_dry", "wet", "very_dry", "concrete"]
RoadChoice = Literal["all", "vehicle", "none"]


def osm(
    map_file: Annotated[
        Path,
        typer.Argument(help="OpenStreetMap file (.osm XML or .osm.pbf).", show_default=False),
    ],
    out: SceneOut,
    bbox: Annotated[
        str | None,
        typer.Option(
            "--bbox",
            help="SOUTH,WEST,NORTH,EAST [deg]; default: the whole file.",
            show_default=False,
        ),
    ] = None,
    centre: Annotated[
        str | None,
        typer.Option("--centre", "--center", help="LAT,LON [deg] of the area (with --radius)."),
    ] = None,
    radius: Annotated[
        float | None, typer.Option("--radius", help="Half-side of the area around --centre [m].")
    ] = None,
    frequency: MaterialFrequency = "3.5GHz",
    storey_height: Annotated[
        float, typer.Option("--storey-height", min=0.5, max=20.0, help="Height of one level [m].")
    ] = 3.0,
    default_height: Annotated[
        float,
        typer.Option(
            "--default-height", min=1.0, max=500.0, help="Height without height/levels tags [m]."
        ),
    ] = 10.0,
    roof_height: Annotated[
        float,
        typer.Option("--roof-height", min=0.0, max=50.0, help="Default pitched-roof height [m]."),
    ] = 3.0,
    ground: Annotated[
        GroundChoice | None,
        typer.Option(
            "--ground",
            help="Ground type (ITU grounds are only defined 1-10 GHz; concrete elsewhere). "
            "Default medium_dry.",
            show_default=False,
        ),
    ] = None,
    roads: Annotated[
        RoadChoice,
        typer.Option("--roads", help="all highway ways, vehicle roads only, or none."),
    ] = "all",
    rules: Annotated[
        list[Path] | None,
        typer.Option("--rules", help="Extra naming-rule TOML files (before the defaults)."),
    ] = None,
    png: Annotated[
        bool, typer.Option("--png/--no-png", help="Write footprints.png (top-down map).")
    ] = True,
    json_out: JsonFlag = False,
    force: ForceScene = False,
) -> None:
    """Build an outdoor scene dir from an OpenStreetMap file, offline, without Blender.

    Buildings are extruded from their footprints (courtyards kept as holes) to `height`,
    else `building:levels` x --storey-height, else --default-height; roads are flat
    ribbons from `highway` ways; a ground plane `ground_000` covers the area. Materials
    come from OSM tags through the naming rules, valid at --frequency. The local frame is
    East-North-Up around the bbox centre, recorded in scene.json as `geo_origin`.

    Examples:

    `scenekit osm helsinki.osm.pbf --bbox 60.165,24.935,60.175,24.950 -o scenes/helsinki`

    `scenekit osm city.osm --centre 48.137,11.575 --radius 300 -f 28GHz -o scenes/munich`
    """
    from scenekit.osm.deps import require_osm_deps

    f_hz = parse_frequency(frequency)
    console = err_console()
    with user_errors():
        require_osm_deps()
        from scenekit.osm.buildings import HeightOptions
        from scenekit.osm.geo import bbox_around, parse_bbox, parse_centre
        from scenekit.osm.scene import OsmOptions, build_osm_scene, write_osm_scene

        if bbox is not None and (centre is not None or radius is not None):
            raise ConfigError("give either --bbox or --centre with --radius, not both")
        area = None
        if bbox is not None:
            area = parse_bbox(bbox)
        elif centre is not None or radius is not None:
            if centre is None or radius is None:
                raise ConfigError("--centre and --radius go together")
            area = bbox_around(*parse_centre(centre), radius)
        options = OsmOptions(
            frequency_hz=f_hz,
            heights=HeightOptions(
                storey_height_m=storey_height,
                default_height_m=default_height,
                default_roof_height_m=roof_height,
            ),
            ground=ground or "medium_dry",
            ground_from_user=ground is not None,
            roads=roads,
            rules=tuple(rules or ()),
        )
        with progress_bar("reading map") as update:
            result = build_osm_scene(map_file, area, options, progress=update)
        n = len(result.scene.objects)
        with progress_bar("writing meshes") as update:
            count = [0]

            def step() -> None:
                count[0] += 1
                if count[0] % 100 == 0 or count[0] == n:
                    update(count[0], n)

            write_osm_scene(result, out, overwrite=force, png=png, progress=step)
    rep = result.report
    if json_out:
        sys.stdout.write(json.dumps(rep.as_dict(), indent=2) + "\n")
    heights = ", ".join(f"{k} {v}" for k, v in sorted(rep.height_sources.items()))
    skipped = ", ".join(f"{k} {v}" for k, v in sorted(rep.skipped.items())) or "none"
    o = rep.origin
    console.print(
        f"wrote {escape(str(out))}: {rep.buildings} buildings "
        f"({rep.footprint_area_m2:,.0f} m2 of footprint), {rep.roads} roads, ground; "
        f"{n} objects"
    )
    console.print(f"  heights from: {heights}; roof fallbacks to flat: {rep.roof_fallbacks}")
    console.print(f"  skipped: {escape(skipped)}")
    console.print(f"  ENU origin: lat {o.lat_deg:.7f}, lon {o.lon_deg:.7f} (scene.json geo_origin)")


def compose(
    outdoor: Annotated[Path, typer.Argument(help="Outdoor scene dir (from `scenekit osm`).")],
    indoor: Annotated[Path, typer.Argument(help="Indoor scene dir.")],
    at: Annotated[
        str,
        typer.Option(
            "--at",
            help="LAT,LON,HEADING[,HEIGHT]: where the indoor origin goes [deg, deg, deg "
            "clockwise from north for the indoor +y axis, m].",
            show_default=False,
        ),
    ],
    out: SceneOut,
    replace_building: Annotated[
        bool,
        typer.Option(
            "--replace-building", help="Remove the OSM building whose footprint contains LAT,LON."
        ),
    ] = False,
    prefix: Annotated[
        str, typer.Option("--prefix", help="Prefix for indoor names that clash with outdoor ones.")
    ] = "indoor_",
    force: ForceScene = False,
) -> None:
    """Place an indoor scene inside an outdoor one: one scene dir, unique names.

    Example:

    `scenekit compose scenes/helsinki scenes/office --at 60.1690,24.9410,30,0 --replace-building -o scenes/both`
    """
    from scenekit.osm.compose import compose_scenes, parse_placement

    console = err_console()
    with user_errors():
        placement = parse_placement(at)
        with progress_bar("writing meshes") as update:
            count = [0]

            def step() -> None:
                count[0] += 1
                update(count[0], 0)

            report = compose_scenes(
                outdoor,
                indoor,
                placement,
                out,
                replace_building=replace_building,
                prefix=prefix,
                overwrite=force,
                progress=step,
            )
    e, n, z = report.offset_m
    console.print(
        f"wrote {escape(str(out))}: {report.outdoor_objects} outdoor + "
        f"{report.indoor_objects} indoor objects; indoor origin at east {e:.2f} m, "
        f"north {n:.2f} m, up {z:.2f} m, heading {report.heading_deg:g} deg"
    )
    if report.removed:
        console.print(f"  replaced: {escape(', '.join(report.removed))}")
    for old, new in report.renamed.items():
        console.print(f"  renamed: {escape(old)} -> {escape(new)}")


def register(app: typer.Typer) -> None:
    """Add ``osm`` and ``compose`` to the app."""
    app.command("osm")(osm)
    app.command("compose")(compose)
