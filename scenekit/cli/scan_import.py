"""``scenekit scan import``: ROS bags, E57, LAS/LAZ and KITTI sequences -> a scan bundle."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Literal

import typer
from rich.markup import escape

from scenekit.cli.options import ForceBundle, JsonFlag, err_console, user_errors
from scenekit.errors import ConfigError

Format = Literal["auto", "rosbag", "e57", "las", "kitti"]


def detect_format(src: Path) -> str:
    """Guess the input format from the path (raises ConfigError when it cannot)."""
    suffix = src.suffix.lower()
    if suffix == ".bag" or (src.is_dir() and (src / "metadata.yaml").is_file()):
        return "rosbag"
    if suffix in (".mcap", ".db3"):
        return "rosbag"
    if suffix == ".e57":
        return "e57"
    if suffix in (".las", ".laz"):
        return "las"
    if src.is_dir() and (src / "velodyne").is_dir():
        return "kitti"
    raise ConfigError(
        f"cannot tell the format of {src}",
        hint="pass --format rosbag|e57|las|kitti (ROS 2 bags are folders with metadata.yaml; "
        "KITTI sequences are folders with velodyne/ and poses.txt)",
    )


def import_cmd(
    src: Annotated[
        list[Path],
        typer.Argument(help="Bag file/folder, .e57, .las/.laz file(s) or a KITTI sequence folder."),
    ],
    out: Annotated[Path, typer.Option("-o", "--out", help="Scan bundle folder to write.")],
    fmt: Annotated[str, typer.Option("--format", help="auto, rosbag, e57, las or kitti.")] = "auto",
    max_scans: Annotated[
        int | None, typer.Option("--max-scans", help="Import at most this many scans.")
    ] = None,
    every: Annotated[int, typer.Option("--every", min=1, help="Keep every Nth scan.")] = 1,
    max_points: Annotated[
        int | None,
        typer.Option("--max-points", help="E57/LAS/KITTI: keep at most this many points a scan."),
    ] = None,
    cloud_topic: Annotated[
        str | None, typer.Option("--cloud-topic", help="ROS: PointCloud2 topic (auto if one).")
    ] = None,
    odom_topic: Annotated[
        str | None,
        typer.Option(
            "--odom-topic",
            help="ROS: Odometry topic (auto if one; none: ignore odometry, registration alone).",
        ),
    ] = None,
    imu_topic: Annotated[
        str | None, typer.Option("--imu-topic", help="ROS: Imu topic (auto if one).")
    ] = None,
    crs: Annotated[
        str | None,
        typer.Option(
            "--crs",
            help="LAS/LAZ: reproject every file into this projected CRS in metres (EPSG:xxxx).",
        ),
    ] = None,
    capture: Annotated[
        str,
        typer.Option(
            "--capture",
            help="LAS/LAZ: auto, registered_cloud, airborne or terrestrial_scanner.",
        ),
    ] = "auto",
    as_json: JsonFlag = False,
    force: ForceBundle = False,
) -> None:
    """Turn real-world recordings into a scan bundle for `scenekit reconstruct` / `scenekit run`.

    ROS 1 and ROS 2 bags: PointCloud2 scans, nav_msgs/Odometry (optional: without it the
    scans are aligned by registration alone), sensor_msgs/Imu (topics found by type when
    there is one of each). E57 scans keep their registration pose (capture
    terrestrial_scanner); LAS/LAZ clouds are already registered (one scan per file, units and
    CRS from the file, feet converted; files in different CRSs need --crs); KITTI sequences
    read velodyne/*.bin with poses.txt (+ calib.txt, times.txt).

    Example: `scenekit scan import run_2026-11-02/ -o bundles/lab && scenekit run bundles/lab -c pipeline.toml -o out/lab`
    """
    from scenekit.scan.importers.report import ImportReport

    console = err_console()
    report: ImportReport
    with user_errors():
        kind = fmt if fmt != "auto" else detect_format(src[0])
        if kind != "las" and len(src) != 1:
            raise ConfigError(f"--format {kind} takes one input, got {len(src)}")
        if kind != "las" and (crs is not None or capture != "auto"):
            raise ConfigError(f"--crs and --capture are for LAS/LAZ input, not {kind}")
        if kind == "rosbag":
            from scenekit.scan.importers.rosbag import import_rosbag

            report = import_rosbag(
                src[0],
                out,
                cloud_topic=cloud_topic,
                odom_topic=odom_topic,
                imu_topic=imu_topic,
                max_scans=max_scans,
                every=every,
                overwrite=force,
            )
        elif kind == "e57":
            from scenekit.scan.importers.e57 import import_e57

            report = import_e57(src[0], out, overwrite=force, max_points=max_points)
        elif kind == "las":
            from scenekit.scan.importers.las import import_las

            if capture not in ("auto", "registered_cloud", "airborne", "terrestrial_scanner"):
                raise ConfigError(
                    f"unknown --capture {capture!r}",
                    hint="use auto, registered_cloud, airborne or terrestrial_scanner",
                )
            report = import_las(
                src,
                out,
                overwrite=force,
                max_points=max_points,
                crs=crs,
                capture=capture,  # type: ignore[arg-type]
            )
        elif kind == "kitti":
            from scenekit.scan.importers.kitti import import_kitti

            report = import_kitti(
                src[0],
                out,
                max_scans=max_scans,
                every=every,
                max_points=max_points,
                overwrite=force,
            )
        else:
            raise ConfigError(
                f"unknown --format {fmt!r}", hint="use auto, rosbag, e57, las or kitti"
            )
    if as_json:
        sys.stdout.write(json.dumps(report.__dict__, default=str, indent=2) + "\n")
    console.print(
        f"wrote {escape(str(out))}: {report.scans} scans, {report.points} points, "
        f"{report.time_span_s:.1f} s from {escape(str(report.source))}"
    )
    for note in report.notes:
        console.print(f"  note: {escape(note)}")


def register(scan_app: typer.Typer) -> None:
    """Add ``import`` to the ``scan`` group."""
    scan_app.command("import")(import_cmd)
