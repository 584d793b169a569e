"""Malformed maps and bad options: one-line errors, exit code 2, nothing written; the CLI."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from scenekit.cli.osm import register
from scenekit.errors import ConfigError, SceneFormatError
from scenekit.osm.geo import BBox, EnuFrame, bbox_around, parse_bbox
from scenekit.osm.reader import read_osm

from .mapdata import ORIGIN, town
from .test_synthetic import TOWN_BBOX


@pytest.fixture(scope="module")
def app() -> typer.Typer:
    a = typer.Typer()
    register(a)
    return a


@pytest.fixture(scope="module")
def town_map(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return town(tmp_path_factory.mktemp("osm") / "town.osm")


@pytest.mark.parametrize(
    ("name", "content", "match"),
    [
        ("cut.osm", b'<osm version="0.6"><node id="1" lat="60" lon="25"', "XML parsing error"),
        ("notxml.osm", b"hello, world\n", "XML parsing error"),
        ("junk.osm.pbf", bytes(range(256)) * 8, "PBF error"),
        ("empty.osm.pbf", b"", "cannot read"),
    ],
)
def test_malformed_map_is_one_line_error(
    tmp_path: Path, name: str, content: bytes, match: str
) -> None:
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(SceneFormatError, match=match) as info:
        read_osm(path, TOWN_BBOX)
    line = info.value.one_line()
    assert "\n" not in line and str(path) in line


def test_truncated_pbf(tmp_path: Path) -> None:
    from .mapdata import pyrosm_data

    src = pyrosm_data("test.osm.pbf").read_bytes()
    path = tmp_path / "half.osm.pbf"
    path.write_bytes(src[: len(src) // 2])
    with pytest.raises(SceneFormatError, match="cannot read OpenStreetMap data"):
        read_osm(path)


def test_missing_and_wrong_kind_of_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not found"):
        read_osm(tmp_path / "nope.osm")
    (tmp_path / "map.geojson").write_text("{}")
    with pytest.raises(ConfigError, match="unknown extension"):
        read_osm(tmp_path / "map.geojson")


def test_gzipped_xml_reads(tmp_path: Path, town_map: Path) -> None:
    gz = tmp_path / "town.osm.gz"
    gz.write_bytes(gzip.compress(town_map.read_bytes()))
    assert len(read_osm(gz, TOWN_BBOX).buildings) == len(read_osm(town_map, TOWN_BBOX).buildings)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("60,25,61", "SOUTH,WEST,NORTH,EAST"),
        ("a,b,c,d", "SOUTH,WEST,NORTH,EAST"),
        ("60.2,25,60.1,25.1", "empty"),
        ("60,25.1,60.1,25.1", "empty"),
        ("95,25,96,26", "outside -90..90"),
        ("60,nan,60.1,25", "non-finite"),
    ],
)
def test_bad_bbox(text: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        parse_bbox(text)


def test_huge_bbox_refused_for_a_flat_frame() -> None:
    with pytest.raises(ConfigError, match="spans more than"):
        BBox(50, 5, 55, 10).check_local()


def test_enu_round_trip_and_scale() -> None:
    f = EnuFrame(60.0, 25.0)
    lat, lon = f.to_geodetic(300.0, -400.0)
    import numpy as np

    back = f.to_local(np.array([lat]), np.array([lon]))[0]
    assert back == pytest.approx([300.0, -400.0], abs=1e-4)
    # one arc-minute of latitude at 60 N: the WGS84 meridian radius of curvature x arc
    e2 = 0.00669437999014
    m_radius = 6378137.0 * (1 - e2) / (1 - e2 * np.sin(np.radians(60.0)) ** 2) ** 1.5
    d = f.to_local(np.array([60.0 + 1 / 60]), np.array([25.0]))[0]
    assert d[1] == pytest.approx(m_radius * np.radians(1 / 60), rel=1e-4) and abs(d[0]) < 1e-6
    box = bbox_around(60.0, 25.0, 500.0)
    corner = f.to_local(np.array([box.north]), np.array([box.east]))[0]
    assert corner == pytest.approx([500.0, 500.0], abs=0.5)


def test_cli_osm_writes_scene(app: typer.Typer, town_map: Path, tmp_path: Path) -> None:
    out = tmp_path / "scene"
    result = CliRunner().invoke(
        app,
        [
            "osm",
            str(town_map),
            "--bbox",
            TOWN_BBOX.as_text(),
            "-o",
            str(out),
            "--json",
            "-f",
            "28GHz",
        ],
    )
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert report["buildings"] == 10 and report["frequency_hz"] == 28e9
    assert report["materials"]["ground:concrete"] == 1
    assert report["skipped"]["building_self_intersecting"] == 1
    assert "heights from: default 4, height 3, levels 3" in result.stderr
    assert (out / "scene.xml").is_file() and (out / "footprints.png").is_file()
    from scenekit.cli.main import app as main_app

    lint = CliRunner().invoke(main_app, ["lint", str(out), "--frequency", "28GHz"])
    assert lint.exit_code == 0, lint.output  # materials valid at the frequency asked for
    # again without --force: refused, and the scene is left alone
    again = CliRunner().invoke(app, ["osm", str(town_map), "-o", str(out)])
    assert again.exit_code == 2 and "already exists" in again.stderr


def test_cli_centre_radius(app: typer.Typer, town_map: Path, tmp_path: Path) -> None:
    out = tmp_path / "scene"
    result = CliRunner().invoke(
        app,
        [
            "osm",
            str(town_map),
            "--centre",
            f"{ORIGIN.lat_deg},{ORIGIN.lon_deg}",
            "--radius",
            "150",
            "-o",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    assert "10 buildings" in result.stderr


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--bbox", "61,25,60,26"], "is empty"),
        (["--bbox", "70.0,10.0,70.01,10.01"], "holds no usable buildings or roads"),
        (["--centre", "60,25"], "--centre and --radius go together"),
        (["--bbox", "60,25,60.1,25.1", "--radius", "5"], "not both"),
    ],
)
def test_cli_errors_are_one_line(
    app: typer.Typer, town_map: Path, tmp_path: Path, args: list[str], match: str
) -> None:
    out = tmp_path / "scene"
    result = CliRunner().invoke(app, ["osm", str(town_map), "-o", str(out), *args])
    assert result.exit_code == 2, result.output
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and match in lines[0]
    assert not out.exists()


def test_cli_malformed_map(app: typer.Typer, tmp_path: Path) -> None:
    bad = tmp_path / "bad.osm"
    bad.write_text("<osm><way id='1'>")
    result = CliRunner().invoke(app, ["osm", str(bad), "-o", str(tmp_path / "x")])
    assert result.exit_code == 2
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "cannot read OpenStreetMap data" in lines[0]


def test_map_without_nodes(tmp_path: Path) -> None:
    from scenekit.osm.scene import build_osm_scene

    empty = tmp_path / "empty.osm"
    empty.write_text('<?xml version="1.0"?>\n<osm version="0.6" generator="t"></osm>\n')
    with pytest.raises(ConfigError, match="holds no nodes"):
        build_osm_scene(empty)
    with pytest.raises(ConfigError, match="holds no usable buildings or roads"):
        build_osm_scene(empty, TOWN_BBOX)


def test_missing_osmium_is_one_line(
    app: typer.Typer, town_map: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "osmium" else real(name, *a)
    )
    result = CliRunner().invoke(app, ["osm", str(town_map), "-o", str(tmp_path / "s")])
    assert result.exit_code == 2
    assert "needs osmium>=4" in result.stderr and "pip install" in result.stderr
