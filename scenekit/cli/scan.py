"""``scenekit scan synth`` (synthetic scan bundles) and ``scenekit reconstruct``."""

from __future__ import annotations

import functools
import json
import sys
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.markup import escape

from scenekit.cli.options import (
    ForceBundle,
    ForceScene,
    JsonFlag,
    SceneOut,
    err_console,
    progress_bar,
    user_errors,
)
from scenekit.errors import ConfigError

scan_app = typer.Typer(
    name="scan",
    help="Scan bundles: make synthetic ones with ground truth.",
    no_args_is_help=True,
    rich_markup_mode="markdown",
)


def _sim_config(path: Path | None, overrides: dict[str, Any]) -> Any:
    from scenekit.scan.simulate import SimConfig
    from scenekit.tomlfile import load_toml, validate_model

    doc = load_toml(path, "scan config") if path is not None else {}
    doc.update({k: v for k, v in overrides.items() if v is not None})
    return validate_model(doc, SimConfig, path=path)


@scan_app.command("synth")
def synth(
    out: Annotated[Path, typer.Argument(help="Bundle folder to write.", show_default=False)],
    rooms: Annotated[
        int | None, typer.Option("--rooms", help="Rooms along the corridor (1-8).")
    ] = None,
    seed: Annotated[int | None, typer.Option("--seed", help="Seed of every random draw.")] = None,
    scans: Annotated[
        int | None, typer.Option("--scans", help="Stop after this many scans.")
    ] = None,
    scan_rate: Annotated[
        float | None, typer.Option("--scan-rate", help="Scans per second [Hz].")
    ] = None,
    beams: Annotated[int | None, typer.Option("--beams", help="LiDAR rings.")] = None,
    azimuth: Annotated[
        int | None, typer.Option("--azimuth", help="Points per ring per turn.")
    ] = None,
    dtype: Annotated[
        str | None, typer.Option("--dtype", help="float32 or float16 scan storage.")
    ] = None,
    family: Annotated[
        str | None,
        typer.Option(
            "--family",
            help="Building family: office (rooms along a corridor, the default) or varied "
            "(seeded storeys: per-room ceilings, a rotated wing, doors, glass, furniture).",
        ),
    ] = None,
    mount: Annotated[
        str | None,
        typer.Option(
            "--mount",
            help="LiDAR mount: level or tilted (seeded 0.4-0.8 m high, tilted pitched up "
            "tilted_deg, 20 deg); default: lidar_mount of the config.",
        ),
    ] = None,
    config: Annotated[
        Path | None, typer.Option("--config", help="TOML with any SimConfig field.")
    ] = None,
    force: ForceBundle = False,
) -> None:
    """Ray-cast a multi-room building with a spinning LiDAR along a walking tour.

    Writes a scan bundle (docs/bundle-format.md) with drifting odometry, a biased noisy IMU
    and `ground_truth/` (poses, solid mesh, the named GT scene dir, building.json). The
    varied family (docs/reconstruct.md) draws a different storey for every seed and a
    VLP-16-like sensor; its scans keep each point's ring and azimuth index.

    Example: `scenekit scan synth bundles/office --rooms 3 --seed 1`, or
    `scenekit scan synth bundles/v7 --family varied --seed 7 --mount level`
    """
    from scenekit.scan.simulate import simulate_bundle

    with user_errors():
        if family is not None and family not in ("office", "varied"):
            raise ConfigError(f"--family {family!r}: use office or varied")
        if mount is not None and mount not in ("level", "tilted"):
            raise ConfigError(f"--mount {mount!r}: use level or tilted")
        cfg = _sim_config(
            config,
            {
                "rooms": rooms,
                "seed": seed,
                "max_scans": scans,
                "scan_rate_hz": scan_rate,
                "beams": beams,
                "azimuth_steps": azimuth,
                "dtype": dtype,
                "family": family,
                "mount": mount,
            },
        )
        with progress_bar("ray-casting scans") as update:
            summary = simulate_bundle(out, cfg, overwrite=force, progress=update)
    err_console().print(
        f"wrote {escape(str(out))}: {int(summary['scans'])} scans, {int(summary['points'])} points, "
        f"{summary['path_m']:.1f} m walked"
    )


@scan_app.command("simulate", hidden=True)
@functools.wraps(synth)
def _simulate_alias(*args: Any, **kwargs: Any) -> None:
    """The old name of ``scan synth`` (deprecated): says so in one line, then runs it."""
    err_console().print(
        "`scenekit scan simulate` is deprecated: use `scenekit scan synth` (same options)"
    )
    synth(*args, **kwargs)


def reconstruct(
    bundle: Annotated[Path, typer.Argument(help="Scan bundle folder.", show_default=False)],
    out: SceneOut,
    config: Annotated[
        Path | None,
        typer.Option(
            "--config",
            help="TOML thresholds (tables align, clean, structure); unknown keys are errors.",
        ),
    ] = None,
    report: Annotated[
        bool,
        typer.Option(
            "--report", help="Write report.json + plan.png (metrics vs ground_truth/ when present)."
        ),
    ] = False,
    json_out: JsonFlag = False,
    force: ForceScene = False,
    threads: Annotated[
        int | None,
        typer.Option(
            "--threads",
            min=1,
            help="Cap Open3D's worker threads (default: all cores). The output is the same bytes for any value.",
        ),
    ] = None,
    device: Annotated[
        list[str] | None,
        typer.Option(
            "--device",
            metavar="X,Y,Z",
            help="A device hung in the building (an access point) at X,Y,Z [m], repeatable: "
            "an inferred ceiling over it is raised to structure.device_clearance_m above it "
            "(`scenekit run` adds its transmitters itself).",
        ),
    ] = None,
) -> None:
    """Turn a scan bundle into a named, material-ready scene dir.

    Stages: UKF pose alignment (IMU or odometry prediction, scan-to-map registration),
    global cloud, outlier removal and downsampling, floor/ceiling/wall planes, openings by
    visibility, clutter boxes, export with the default naming rules (every object gets a
    material). `trajectory.csv` is written into OUT. Every reconstruction passes the
    plausibility gate (ceiling above the sensor and the wall tops, walls found, floor under
    the path, ...): warnings are printed, errors also make the exit code 1.

    Example: `scenekit reconstruct samples/sim_office_bundle -o scenes/office --report`
    """
    from scenekit.scan.config import load_config
    from scenekit.scan.reconstruct import reconstruct as run

    console = err_console()
    with user_errors():
        cfg = load_config(config).with_devices([_xyz(v) for v in device or []])
        result = run(
            bundle, out, cfg, report=report, overwrite=force, progress=progress_bar, threads=threads
        )
    rep = result.report
    console.print(
        f"wrote {escape(str(out))}: {rep['objects']} objects, {rep['triangles']} triangles, "
        f"{rep['points_in']} points in {rep['total_s']:.1f} s"
    )
    console.print(f"  path: {escape(str(rep['path']))}")
    ev = rep.get("evaluation", {})
    if "trajectory" in ev:
        console.print(
            f"  ATE {ev['trajectory']['ate_rmse_m'] * 100:.2f} cm (aligned in yaw + translation)"
        )
    if "structure_vs_gt_scene" in ev:
        console.print(f"  structure F-score@5cm {ev['structure_vs_gt_scene']['fscore@5cm']:.3f}")
    for finding in result.plausibility:
        colour = "red" if finding.level == "error" else "yellow"
        console.print(f"  [{colour}]{escape(finding.line())}[/]")
    if json_out:
        from scenekit.scan.reconstruct import jsonable

        sys.stdout.write(json.dumps(jsonable(rep), indent=1) + "\n")
    if any(f.level == "error" for f in result.plausibility):
        console.print(
            "the twin failed the plausibility gate: `scenekit run` would stop here "
            "(configure the checks in [plausibility] of the config)"
        )
        raise typer.Exit(1)


def _xyz(value: str) -> tuple[float, float, float]:
    """``"x,y,z"`` [m] as three finite floats, or a usage error saying what is wrong."""
    import math

    parts = value.split(",")
    try:
        xyz = tuple(float(p) for p in parts)
    except ValueError:
        xyz = ()
    if len(xyz) != 3 or not all(math.isfinite(c) for c in xyz):
        raise typer.BadParameter(
            f"{value!r} is not a position: give three finite numbers in metres, "
            "e.g. --device 4.2,1.0,3.2",
            param_hint="--device",
        )
    return xyz[0], xyz[1], xyz[2]


def register(app: typer.Typer) -> None:
    """Add ``scan synth``, ``scan import`` and ``reconstruct`` to the app."""
    from scenekit.cli.scan_import import register as register_import

    register_import(scan_app)
    app.add_typer(scan_app, name="scan")
    app.command("reconstruct")(reconstruct)
