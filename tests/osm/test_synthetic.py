"""The OSM pipeline on a small hand-written map: footprints, heights, roofs, roads,
materials and the skip counts for broken footprints."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from scenekit.errors import ConfigError
from scenekit.osm.geo import BBox
from scenekit.osm.scene import OsmOptions, OsmScene, build_osm_scene

from .mapdata import ORIGIN, town


def local_bbox(x0: float, y0: float, x1: float, y1: float) -> BBox:
    """The lat/lon box of a local rectangle [m] around the test origin."""
    s, w = ORIGIN.to_geodetic(x0, y0)
    n, e = ORIGIN.to_geodetic(x1, y1)
    return BBox(s, w, n, e)


TOWN_BBOX = local_bbox(-130, -100, 130, 100)
"""Centred on the test origin, so scene coordinates are the map's metres."""


@pytest.fixture(scope="module")
def town_map(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return town(tmp_path_factory.mktemp("osm") / "town.osm")


@pytest.fixture(scope="module")
def built(town_map: Path) -> OsmScene:
    return build_osm_scene(town_map, TOWN_BBOX)


def zmax(result: OsmScene, name: str) -> float:
    return float(result.meshes[name][0][:, 2].max())


def test_buildings_and_skip_counts(built: OsmScene) -> None:
    names = {b.building.name for b in built.footprints}
    assert names == {f"building_{i}" for i in range(101, 110)} | {"building_r301"}
    assert built.report.skipped["building_self_intersecting"] == 1  # bow-tie 401
    assert built.report.skipped["building_degenerate"] == 2  # collinear 402, tiny 403
    assert built.report.skipped["building_unclosed"] == 1  # 404
    assert built.report.skipped["building_incomplete"] == 1  # 405: a node is missing
    assert "building_406" not in {o.name for o in built.scene.objects}  # building=no
    assert built.report.buildings == 10


def test_courtyard_is_a_hole(built: OsmScene) -> None:
    fp = next(f for f in built.footprints if f.building.name == "building_r301")
    assert len(fp.geometry.geoms) == 1 and len(fp.geometry.geoms[0].interiors) == 1
    assert fp.area_m2 == pytest.approx(40 * 40 - 20 * 20, rel=2e-3)  # OSM stores 1e-7 deg (~1 cm)
    # the flat roof covers the block but not the courtyard
    v, f = built.meshes["building_r301_roof"]
    from scenekit.osm.buildings import roof_area_xy

    assert roof_area_xy(v, f) == pytest.approx(fp.area_m2, rel=1e-6)
    # courtyard walls: 4 outer + 4 inner edges, two triangles each
    assert len(built.meshes["building_r301"][1]) == 16


def test_height_precedence(built: OsmScene) -> None:
    assert zmax(built, "building_101") == pytest.approx(21.5)  # height beats levels
    assert zmax(built, "building_102") == pytest.approx(12.0)  # 4 levels x 3 m
    assert zmax(built, "building_103") == pytest.approx(10.0)  # default
    assert zmax(built, "building_109") == pytest.approx(40 * 0.3048, rel=1e-5)  # feet
    assert zmax(built, "building_r301") == pytest.approx(15.0)  # relation tags
    assert built.report.height_sources == {"height": 3, "levels": 3, "default": 4}


def test_options_change_storey_and_default(town_map: Path) -> None:
    from scenekit.osm.buildings import HeightOptions

    opts = OsmOptions(heights=HeightOptions(storey_height_m=4.0, default_height_m=7.0))
    res = build_osm_scene(town_map, TOWN_BBOX, opts)
    assert zmax(res, "building_102") == pytest.approx(16.0)
    assert zmax(res, "building_103") == pytest.approx(7.0)
    assert zmax(res, "building_101") == pytest.approx(21.5)


def test_roof_shapes(built: OsmScene) -> None:
    # gabled, tagged 12 m total: walls 9 m + 3 m roof; ridge along the long (x) side
    v, _ = built.meshes["building_104_roof"]
    assert float(v[:, 2].max()) == pytest.approx(12.0)
    ridge = v[np.isclose(v[:, 2], 12.0)]
    assert np.ptp(ridge[:, 0]) == pytest.approx(12.0, abs=0.02) and np.ptp(ridge[:, 1]) < 0.02
    walls_v, _ = built.meshes["building_104"]
    assert float(walls_v[:, 2].max()) == pytest.approx(12.0)  # gable ends are walls
    # hipped on 2 levels: walls 6 m, roof 3 m on top, ridge shortened by the hips
    v, _ = built.meshes["building_105_roof"]
    assert float(v[:, 2].max()) == pytest.approx(9.0)
    ridge = v[np.isclose(v[:, 2], 9.0)]
    assert 0 < np.ptp(ridge[:, 0]) < 12.0
    # pyramidal with roof:height 4 on the 10 m default
    v, _ = built.meshes["building_106_roof"]
    assert float(v[:, 2].max()) == pytest.approx(14.0)
    # L-shape: gabled does not fit -> flat, counted
    assert zmax(built, "building_107_roof") == pytest.approx(10.0)
    assert built.report.roof_fallbacks == 1
    assert built.report.roof_shapes == {"flat": 7, "gabled": 1, "hipped": 1, "pyramidal": 1}


def test_meshes_are_clean_and_face_outwards(built: OsmScene) -> None:
    for name, (v, f) in built.meshes.items():
        assert v.dtype == np.float32 and f.dtype == np.int64 and len(f) > 0, name
        a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
        n = np.cross(b - a, c - a)
        assert (np.linalg.norm(n, axis=1) > 1e-6).all(), name
        if name.endswith("_roof") or name.startswith(("road_", "ground_")):
            assert (n[:, 2] > 0).all(), name  # roofs, roads, ground face up
    # walls of a simple box face away from its centre
    v, f = built.meshes["building_103"]
    centre = np.array([55.0, 5.0])
    tri_c = v[f].mean(axis=1)[:, :2]
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    n = np.cross(b - a, c - a)[:, :2]
    assert (np.einsum("ij,ij->i", n, tri_c - centre) > 0).all()


def test_roads_widths_and_classes(built: OsmScene) -> None:
    roads = built.roads
    assert set(roads) == {"road_501", "road_502", "road_503", "road_504", "road_507"}
    assert roads["road_507"].area == pytest.approx(200.0, rel=2e-3)  # area=yes: the polygon
    assert built.report.skipped["road_underground_or_indoor"] == 1  # tunnel
    assert built.report.skipped["road_not_a_surface"] == 1  # proposed
    # width from the tag (9 m) over 130 m, clipped by the bbox to 140 m of the box? no:
    # the way runs -10..120 inside the box (-15..125), so 130 m x 9 m
    assert roads["road_501"].area == pytest.approx(130 * 9, rel=1e-3)
    assert roads["road_502"].area == pytest.approx(70 * 2 * 3.25, rel=1e-3)  # lanes
    assert roads["road_503"].area == pytest.approx(70 * 2.0, rel=1e-3)  # footway default
    v, _ = built.meshes["road_501"]
    assert np.allclose(v[:, 2], 0.05)


def test_roads_clipped_to_bbox(town_map: Path) -> None:
    res = build_osm_scene(town_map, local_bbox(-15, -15, 60, 90))
    assert res.roads["road_501"].area == pytest.approx(70 * 9, rel=1e-3)  # -10..60


def test_materials_and_provenance(built: OsmScene) -> None:
    sc = built.scene
    glass = sc.object("building_108")
    assert glass.material is not None and glass.material.itu_type == "glass"
    assert (
        glass.provenance is not None and "building:facade:material=glass" in glass.provenance.detail
    )
    assert sc.object("building_108_roof").material.itu_type == "metal"  # type: ignore[union-attr]
    brick = sc.object("building_109")
    assert brick.material.itu_type == "brick"  # type: ignore[union-attr]
    assert brick.provenance.rule == "wall-brick"  # type: ignore[union-attr]
    plain = sc.object("building_103")
    assert plain.material.itu_type == "concrete"  # type: ignore[union-attr]
    assert plain.provenance.decided_by == "default"  # type: ignore[union-attr]
    assert sc.object("building_103_roof").category == "roof"
    assert sc.object("road_501").material.itu_type == "asphalt_concrete"  # type: ignore[union-attr]
    assert sc.object("road_503").material.itu_type == "concrete"  # type: ignore[union-attr]
    paved = sc.object("road_504")
    assert "surface=paving_stones" in paved.provenance.detail  # type: ignore[union-attr]
    ground = sc.object("ground_000")
    assert ground.material.itu_type == "medium_dry_ground"  # type: ignore[union-attr]
    assert sc.geo_origin is not None
    assert (sc.geo_origin.lat_deg, sc.geo_origin.lon_deg) == pytest.approx(TOWN_BBOX.centre)


@pytest.mark.parametrize(
    ("f_hz", "ground", "road", "brick"),
    [
        (3.5e9, "medium_dry_ground", "asphalt_concrete", "brick"),
        (28e9, "concrete", "asphalt_concrete", "brick"),
        (60e9, "concrete", "concrete", "concrete"),
    ],
)
def test_materials_respect_frequency_bands(
    town_map: Path, f_hz: float, ground: str, road: str, brick: str
) -> None:
    res = build_osm_scene(town_map, TOWN_BBOX, OsmOptions(frequency_hz=f_hz))
    sc = res.scene
    assert sc.object("ground_000").material.itu_type == ground  # type: ignore[union-attr]
    assert sc.object("road_501").material.itu_type == road  # type: ignore[union-attr]
    assert sc.object("building_109").material.itu_type == brick  # type: ignore[union-attr]
    from scenekit.materials.itu import load_itu_table

    table = load_itu_table()
    for obj in sc.objects:
        assert obj.material is not None and obj.material.itu_type is not None
        assert table.get(obj.material.itu_type).is_defined_at(f_hz), obj.name


def test_ground_choice(town_map: Path) -> None:
    res = build_osm_scene(town_map, TOWN_BBOX, OsmOptions(ground="wet", ground_from_user=True))
    g = res.scene.object("ground_000")
    assert g.material.itu_type == "wet_ground"  # type: ignore[union-attr]
    assert g.provenance.decided_by == "user"  # type: ignore[union-attr]
    v, _ = res.meshes["ground_000"]
    assert float(v[:, 0].min()) < -135 and float(v[:, 1].max()) > 105  # bbox + margin


def test_empty_bbox_is_a_clear_error(town_map: Path) -> None:
    with pytest.raises(ConfigError, match="holds no usable buildings or roads") as info:
        build_osm_scene(town_map, local_bbox(5000, 5000, 5100, 5100))
    assert "the file covers" in info.value.one_line()
    assert "\n" not in info.value.one_line()
    with pytest.raises(ConfigError, match="empty"):
        BBox(60.1, 25.0, 60.0, 25.1)


def test_roads_none_and_vehicle(town_map: Path) -> None:
    res = build_osm_scene(town_map, TOWN_BBOX, OsmOptions(roads="vehicle"))
    assert set(res.roads) == {"road_501", "road_502", "road_504"}
    res = build_osm_scene(town_map, TOWN_BBOX, OsmOptions(roads="none"))
    assert not res.roads


def test_random_footprints_never_crash(tmp_path: Path) -> None:
    """Random rings (bow-ties, spikes, repeated and collinear nodes, holes outside their
    outline): every building is either built or skipped with a reason."""
    from .mapdata import MapWriter, rect

    rng = np.random.default_rng(7)
    m = MapWriter()
    n_ways = 60
    for i in range(n_ways):
        k = int(rng.integers(3, 9))
        cx, cy = rng.uniform(-100, 100, size=2)
        pts = [(float(cx + x), float(cy + y)) for x, y in rng.normal(0, 8, size=(k, 2))]
        if i % 5 == 0:
            pts.insert(2, pts[1])  # a repeated node
        if i % 7 == 0:
            pts = [(cx, cy), (cx + 5, cy), (cx + 10, cy)]  # collinear
        m.way(
            1000 + i,
            pts,
            {"building": "yes", "roof:shape": ["gabled", "hipped", "pyramidal", "dome"][i % 4]},
        )
    # multipolygons whose hole lies outside the outline, or crosses it
    for j, (dx, dy) in enumerate([(30, 0), (15, 5)]):
        m.way(2000 + 2 * j, rect(150 + 40 * j, 0, 20, 20), {})
        m.way(2001 + 2 * j, rect(150 + 40 * j + dx, dy, 8, 8), {})
        m.multipolygon(
            3000 + j, [(2000 + 2 * j, "outer"), (2001 + 2 * j, "inner")], {"building": "yes"}
        )
    res = build_osm_scene(m.write(tmp_path / "random.osm"), local_bbox(-200, -200, 250, 200))
    skipped = sum(v for k, v in res.report.skipped.items() if k.startswith("building_"))
    assert res.report.buildings + skipped == n_ways + 2
    assert res.report.skipped["building_self_intersecting"] > 0
    assert res.report.skipped["building_degenerate"] > 0
    assert res.report.skipped["building_relation_invalid"] == 1  # the hole crossing its outline
    for v, f in res.meshes.values():
        assert np.isfinite(v).all() and len(f) > 0
