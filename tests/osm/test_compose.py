"""``scenekit compose``: an indoor scene dir placed in an OSM scene by latitude/longitude."""

from __future__ import annotations

from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from scenekit.cli.osm import register
from scenekit.errors import ConfigError
from scenekit.osm.compose import Placement, compose_scenes, parse_placement
from scenekit.osm.scene import build_osm_scene, write_osm_scene
from scenekit.scene.mesh_io import read_mesh
from scenekit.scene.model import Provenance, RadioMaterialSpec, Scene, SceneObject
from scenekit.scene.scenedir import read_scene_dir, write_scene_dir

from .mapdata import ORIGIN, town
from .test_synthetic import TOWN_BBOX


@pytest.fixture(scope="module")
def outdoor(tmp_path_factory: pytest.TempPathFactory) -> Path:
    base = tmp_path_factory.mktemp("compose")
    out = base / "outdoor"
    write_osm_scene(build_osm_scene(town(base / "town.osm"), TOWN_BBOX), out, png=False)
    return out


@pytest.fixture(scope="module")
def indoor(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An 8 x 6 m room: a floor, one wall along +y at x = 0, and a name that clashes."""
    out = tmp_path_factory.mktemp("compose") / "indoor"
    floor = (
        np.array([[0, 0, 0], [8, 0, 0], [8, 6, 0], [0, 6, 0]], dtype=np.float32),
        np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64),
    )
    wall = (
        np.array([[0, 0, 0], [0, 6, 0], [0, 6, 3], [0, 0, 3]], dtype=np.float32),
        np.array([[0, 2, 1], [0, 3, 2]], dtype=np.int64),
    )
    concrete = RadioMaterialSpec(kind="itu", itu_type="concrete", thickness_m=0.2)
    prov = Provenance(decided_by="user", detail="test")
    objects = tuple(
        SceneObject(name=n, mesh=f"meshes/{n}.ply", category=c, material=concrete, provenance=prov)
        for n, c in (("floor_000", "floor"), ("wall_000", "wall"), ("ground_000", "floor"))
    )
    write_scene_dir(
        Scene(objects=objects), {"floor_000": floor, "wall_000": wall, "ground_000": floor}, out
    )
    return out


def test_parse_placement() -> None:
    assert parse_placement("60.1,25.2,30") == Placement(60.1, 25.2, 30.0, 0.0)
    assert parse_placement("60.1,25.2,30,4.5").height_m == 4.5
    for bad in ("60.1,25.2", "a,b,c", "60,25,1,2,3", "91,25,0"):
        with pytest.raises(ConfigError):
            parse_placement(bad)


def test_compose_places_rotates_and_replaces(outdoor: Path, indoor: Path, tmp_path: Path) -> None:
    lat, lon = ORIGIN.to_geodetic(55.0, 5.0)  # the middle of building_103 (10 x 10 m)
    out = tmp_path / "both"
    rep = compose_scenes(
        outdoor, indoor, Placement(lat, lon, 90.0, 1.5), out, replace_building=True
    )
    assert rep.removed == ["building_103", "building_103_roof"]
    assert rep.renamed == {"ground_000": "indoor_ground_000"}
    scene = read_scene_dir(out)
    names = scene.names()
    assert len(names) == len(set(names))
    assert "building_103" not in names and "building_104" in names
    assert {"floor_000", "wall_000", "indoor_ground_000", "ground_000"} <= set(names)
    assert scene.geo_origin == read_scene_dir(outdoor).geo_origin
    assert scene.object("wall_000").provenance == Provenance(decided_by="user", detail="test")
    # heading 90: the indoor +y axis points east, +x points south
    v, _ = read_mesh(out / scene.object("wall_000").mesh)
    e0, n0 = rep.offset_m[:2]
    assert (e0, n0) == pytest.approx((55.0, 5.0), abs=0.02)
    assert np.allclose(v[:, 0] - e0, [0, 6, 6, 0], atol=1e-3)  # wall along +y -> east
    assert np.allclose(v[:, 1] - n0, 0, atol=1e-3)
    assert np.allclose(v[:, 2], [1.5, 1.5, 4.5, 4.5])
    fv, _ = read_mesh(out / scene.object("floor_000").mesh)
    assert float((fv[:, 1] - n0).min()) == pytest.approx(-8.0, abs=1e-3)  # +x -> south


def test_compose_errors(outdoor: Path, indoor: Path, tmp_path: Path) -> None:
    lat, lon = ORIGIN.to_geodetic(-120.0, -90.0)  # open ground
    with pytest.raises(ConfigError, match="no OSM building footprint"):
        compose_scenes(outdoor, indoor, Placement(lat, lon), tmp_path / "x", replace_building=True)
    assert not (tmp_path / "x").exists()
    with pytest.raises(ConfigError, match="has no geo_origin"):
        compose_scenes(indoor, indoor, Placement(lat, lon), tmp_path / "y")


def test_compose_cli_and_sionna(
    rt: ModuleType, outdoor: Path, indoor: Path, tmp_path: Path
) -> None:
    app = typer.Typer()
    register(app)
    lat, lon = ORIGIN.to_geodetic(55.0, 5.0)
    out = tmp_path / "both"
    result = CliRunner().invoke(
        app,
        [
            "compose",
            str(outdoor),
            str(indoor),
            "--at",
            f"{lat},{lon},30,0",
            "--replace-building",
            "-o",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    assert "replaced: building_103, building_103_roof" in result.stderr
    assert "renamed: ground_000 -> indoor_ground_000" in result.stderr
    from scenekit.cli.main import app as main_app

    lint = CliRunner().invoke(main_app, ["lint", str(out)])
    assert lint.exit_code == 0, lint.output
    scene = rt.load_scene(str(out / "scene.xml"), merge_shapes=False)
    assert set(scene.objects) == set(read_scene_dir(out).names())
    bad = CliRunner().invoke(
        app, ["compose", str(outdoor), str(indoor), "--at", "1,2", "-o", str(out)]
    )
    assert bad.exit_code == 2 and "LAT,LON,HEADING" in bad.stderr
