"""Every real third-party file in ../shared/data/real-files: imported, and reconstructed where
it is a building, a room or a tile worth trying; each ends as the table below says.

The files come unchanged from public repositories (sources in that folder's README.md) and
are used from there, never copied into the project. The table is the contract: an import
gives ``scans``/``points``/``capture``, or its exact one-line error (``{D}`` is the data folder,
``{T}`` the test's scratch folder); a reconstruction gives exactly the listed plausibility
codes, or its exact one-line error. Big clouds are subsampled (``max_points``) so the whole
module stays well under a minute on two cores.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from scenekit.errors import ScenekitError
from scenekit.scan.bundle import read_bundle
from scenekit.scan.importers.report import ImportReport

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "real-files"

US_FT = 1200.0 / 3937.0  # [m]
FT = 0.3048  # [m]


def _data() -> Path:
    if not DATA.is_dir():
        pytest.skip(f"real data {DATA} not present")
    return DATA


@dataclass(frozen=True)
class Case:
    """Expected outcome for one corpus file (see the module doc)."""

    source: str
    licence: str
    result: tuple[int, int, str] | str  # (scans, points, capture) or the import error
    reconstruct: tuple[str, ...] | str | None = None  # finding codes, or the error; None: not tried
    max_points: int | None = None
    odom_topic: str | None = None


PYE57 = "davidcaron/pye57 tests/test_data (MIT)"
LIBE57 = "asmaloney/libE57Format-test-data self/, reference/, 3rdParty/"
LIBE57_LICENCE = "no licence file in the test-data repo (libE57Format: BSL-1.0)"
PDAL = "PDAL/PDAL test/data/e57 (BSD)"
LASPY = "laspy/laspy tests/data (BSD-2-Clause)"
EMBAG = "embarktrucks/embag test (MIT)"

CORPUS: dict[str, Case] = {
    # ------------------------------------------------------------------ E57
    "pumpAVisualReferenceImage.e57": Case(
        PYE57, "MIT", (1, 155201, "terrestrial_scanner"), ("RC003", "RC005")
    ),
    "testWithNormals.e57": Case(PYE57, "MIT", (1, 2, "terrestrial_scanner")),
    "translationWithoutRotation.e57": Case(PYE57, "MIT", (1, 4, "terrestrial_scanner")),
    "bunnyDouble.e57": Case(LIBE57, LIBE57_LICENCE, (1, 30571, "terrestrial_scanner")),
    "bunnyInt32.e57": Case(
        LIBE57,
        LIBE57_LICENCE,
        (1, 30571, "terrestrial_scanner"),
        "{T}/bunnyInt32.e57.bundle: error RC010 no storey structure: outdoor or airborne "
        "capture, or one object: the cloud is 0.15 x 0.13 m and only 0.09 m tall "
        "(< min_storey_height_m 1.5 m): a surface or an object, not a room (structure "
        "extraction stopped: found no floor plane below the sensor in the cloud)",
    ),
    "ColourRepresentation.e57": Case(LIBE57, LIBE57_LICENCE, (1, 153, "terrestrial_scanner")),
    "ColouredCubeFloat.e57": Case(LIBE57, LIBE57_LICENCE, (1, 7680, "terrestrial_scanner")),
    "ZeroPoints.e57": Case(
        LIBE57,
        LIBE57_LICENCE,
        "{D}/ZeroPoints.e57: E57 file holds no points (1 data3D scan(s), every one empty)",
    ),
    "empty.e57": Case(LIBE57, LIBE57_LICENCE, "{D}/empty.e57: E57 file holds no data3D scans"),
    "bad-crc.e57": Case(
        LIBE57,
        LIBE57_LICENCE,
        "{D}/bad-crc.e57: cannot read E57 file: checksum mismatch, file is corrupted "
        "(ErrorBadChecksum)",
    ),
    "pdal_A4.e57": Case(PDAL, "BSD", (1, 4, "terrestrial_scanner")),
    "pdal_A_B.e57": Case(
        PDAL,
        "BSD",
        (2, 6, "terrestrial_scanner"),
        "{T}/pdal_A_B.e57.bundle/scans/000000.npz: scan 0 has only 2 points; reconstruct needs "
        "at least 10 a scan; drop the scan from scans.csv or merge it with its neighbours",
    ),
    "pdal_A_moved_B.e57": Case(PDAL, "BSD", (2, 6, "terrestrial_scanner")),
    # ------------------------------------------------------------------ LAS / LAZ
    "laspy_autzen_trim.laz": Case(
        LASPY,
        "BSD-2-Clause",
        (1, 20000, "airborne"),
        ("RC004", "RC009", "RC010"),
        max_points=20000,
    ),
    "laspy_plane.laz": Case(
        LASPY, "BSD-2-Clause", (1, 28185, "registered_cloud"), ("RC003", "RC004", "RC010")
    ),
    "laspy_file_with_both_wkt_and_geotiff_vlrs.las": Case(
        LASPY, "BSD-2-Clause", (1, 25408, "registered_cloud"), ("RC003", "RC004")
    ),
    "laspy_fullwave.laz": Case(LASPY, "BSD-2-Clause", (1, 10750, "registered_cloud")),
    "laspy_1_4_w_evlr.laz": Case(LASPY, "BSD-2-Clause", (1, 1000, "airborne")),
    "laspy_simple.las": Case(LASPY, "BSD-2-Clause", (1, 1065, "airborne")),
    "laspy_simple.laz": Case(LASPY, "BSD-2-Clause", (1, 1065, "airborne")),
    "laspy_simple1_1.las": Case(LASPY, "BSD-2-Clause", (1, 1065, "airborne")),
    "laspy_simple.copc.laz": Case(LASPY, "BSD-2-Clause", (1, 1065, "airborne")),
    "laspy_extra.laz": Case(LASPY, "BSD-2-Clause", (1, 1065, "airborne")),
    "laspy_extrabytes.las": Case(LASPY, "BSD-2-Clause", (1, 1065, "airborne")),
    "laspy_vegetation_1_3.las": Case(LASPY, "BSD-2-Clause", (1, 10683, "registered_cloud")),
    "laspy_unregistered_extra_bytes.las": Case(LASPY, "BSD-2-Clause", (1, 4, "registered_cloud")),
    "laspy_simple1_4.las": Case(
        LASPY,
        "BSD-2-Clause",
        "{D}/laspy_simple1_4.las: coordinates are geographic (degrees) in Geographic Coordinate "
        "System (EPSG:4326), not metres; pass --crs EPSG:<code> with a projected CRS in metres "
        "(e.g. the UTM zone)",
    ),
    # ------------------------------------------------------------------ ROS bags
    "embag_test.bag": Case(
        EMBAG,
        "MIT",
        "{D}/embag_test.bag: no scan of /luminar_pointcloud (1583971570.015..1583971570.416 s) "
        "lies within the odometry/IMU time span 60.200..60.600 s; the topics are probably "
        "stamped by different clocks; pass --odom-topic none to import the clouds alone "
        "(registration-only alignment)",
    ),
    "embag_test_2.bag": Case(
        EMBAG,
        "MIT",
        "{D}/embag_test_2.bag: no point cloud topic (sensor_msgs/msg/PointCloud2) in the bag; "
        "topics: chatter (std_msgs/msg/String)",
    ),
    "embag_array_test.bag": Case(
        EMBAG,
        "MIT",
        "{D}/embag_array_test.bag: no point cloud topic (sensor_msgs/msg/PointCloud2) in the "
        "bag; topics: /array_test (basic_msgs/msg/Arrays)",
    ),
    "toposens_test.bag": Case(
        "ashnarayan13/toposens_reader tests (no licence file)",
        "none stated",
        (20, 79, "spinning_lidar"),
        "{T}/toposens_test.bag.bundle/scans/000000.npz: scan 0 has only 4 points; reconstruct "
        "needs at least 10 a scan; drop the scan from scans.csv or merge it with its neighbours",
    ),
    "diommede_test.bag": Case(
        "Diommede/calibration (no licence file)",
        "none stated",
        "{D}/diommede_test.bag: no point cloud topic (sensor_msgs/msg/PointCloud2) in the bag; "
        "topics: /dist (geometry_msgs/msg/PoseStamped), /pose (geometry_msgs/msg/PoseStamped)",
    ),
    "nebula_vlp16": Case(
        "tier4/nebula test_resources (Apache-2.0)",
        "Apache-2.0",
        "{D}/nebula_vlp16: /velodyne_packets holds raw velodyne_msgs/msg/VelodyneScan packets and "
        "the bag has no PointCloud2; scenekit does not decode sensor packets; convert them to "
        "sensor_msgs/PointCloud2 with velodyne_pointcloud (ROS 1: rosrun velodyne_pointcloud "
        "cloud_node / transform_node; ROS 2: the velodyne_pointcloud transform node, or nebula), "
        "record that topic, and import the new bag",
    ),
    # ------------------------------------------------------------------ KITTI
    "kitti_kazuki": Case(
        "Kazuki-Hara/kitti velodyne/ (KITTI object frames; KITTI is CC BY-NC-SA 3.0)",
        "CC BY-NC-SA 3.0",
        "{D}/kitti_kazuki: poses.txt not found; copy dataset/poses/<seq>.txt to <seq>/poses.txt "
        "(test sequences have no poses)",
    ),
}

# the embag clouds on their own (the odometry runs on another clock): LiDAR-only import
EMBAG_LIDAR_ONLY = (5, 180822, "spinning_lidar")
MAX_SCANS = 20  # bags: the first 20 clouds


def import_file(src: Path, out: Path, case: Case) -> ImportReport:
    """Import one corpus entry with the importer its name calls for."""
    name = src.name
    if name.endswith(".e57"):
        from scenekit.scan.importers.e57 import import_e57

        return import_e57(src, out, max_points=case.max_points)
    if name.endswith((".las", ".laz")):
        from scenekit.scan.importers.las import import_las

        return import_las([src], out, max_points=case.max_points)
    if name.endswith(".bag") or (src / "metadata.yaml").is_file():
        from scenekit.scan.importers.rosbag import import_rosbag

        return import_rosbag(src, out, max_scans=MAX_SCANS, odom_topic=case.odom_topic)
    from scenekit.scan.importers.kitti import import_kitti

    return import_kitti(src, out, max_points=case.max_points)


def _text(exc: ScenekitError, tmp: Path) -> str:
    return str(exc).replace(str(DATA), "{D}").replace(str(tmp), "{T}")


def test_corpus_lists_every_file() -> None:
    """The table covers the folder exactly (a new file needs a row)."""
    names = {p.name for p in _data().iterdir() if p.name not in ("README.md", "SHA256SUMS")}
    assert names == set(CORPUS)


@pytest.mark.parametrize("name", sorted(CORPUS))
def test_corpus_file(name: str, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    """Import (and reconstruct) one file: the result or the exact one-line error of the table."""
    case = CORPUS[name]
    src = _data() / name
    bundle = tmp_path / f"{name}.bundle"
    if isinstance(case.result, str):
        with pytest.raises(ScenekitError) as info:
            import_file(src, bundle, case)
        text = _text(info.value, tmp_path)
        assert text == case.result
        assert "\n" not in str(info.value)
        assert not bundle.exists()
        assert capfd.readouterr().err == ""  # libE57's C++ chatter is captured
        return
    report = import_file(src, bundle, case)
    b = read_bundle(bundle)
    assert (report.scans, report.points, b.capture) == case.result
    assert all(len(b.scan(i).points) for i in range(len(b.scans)))
    if case.reconstruct is None:
        return
    from scenekit.scan.reconstruct import reconstruct

    scene = tmp_path / "scene"
    if isinstance(case.reconstruct, str):
        with pytest.raises(ScenekitError) as info:
            reconstruct(bundle, scene, threads=2)
        assert _text(info.value, tmp_path) == case.reconstruct
        assert "\n" not in str(info.value)
        return
    result = reconstruct(bundle, scene, threads=2)
    assert tuple(sorted(f.code for f in result.plausibility)) == case.reconstruct
    assert (scene / "scene.xml").is_file()
    assert result.report["capture"] == b.capture
    if b.registered:
        assert result.report["path"].startswith(f"registered ({b.capture})")
        assert result.report["registration_skipped"] == 0


# ---------------------------------------------------------------------- units, CRS, precision


def test_us_survey_feet_become_metres(tmp_path: Path) -> None:
    """NAD83(2011) / Nebraska (ftUS), GeoTIFF + WKT VLRs: x, y and z converted, CRS recorded."""
    import laspy

    from scenekit.scan.importers.las import import_las

    src = _data() / "laspy_file_with_both_wkt_and_geotiff_vlrs.las"
    rep = import_las([src], tmp_path / "b")
    assert any("US survey feet: converted to metres" in n for n in rep.notes)
    b = read_bundle(tmp_path / "b")
    geo = b.meta["georeference"]
    assert geo["crs"] == "EPSG:6880" and geo["source_units_m"][0] == pytest.approx(US_FT)
    las = laspy.read(str(src))
    want = np.column_stack([las.x, las.y, las.z]) * US_FT
    world = b.scan(0).points.astype(np.float64) + b.odometry.xyz[0] + geo["world_origin_m"]
    np.testing.assert_allclose(world, want, atol=2e-3)  # float32 near the small origin
    assert np.ptp(world[:, 0]) == pytest.approx(59.99 * US_FT, abs=0.01)  # 18.3 m, not 60


def test_international_feet_and_small_coordinates(tmp_path: Path) -> None:
    """autzen (Oregon LCC, international feet): heights in feet too; stored near an origin."""
    import laspy

    from scenekit.scan.importers.las import import_las

    src = _data() / "laspy_autzen_trim.laz"
    import_las([src], tmp_path / "b")
    b = read_bundle(tmp_path / "b")
    pts = b.scan(0).points
    assert float(np.abs(pts).max()) < 500.0  # float32 keeps ~0.03 mm there
    las = laspy.read(str(src))
    want = np.column_stack([las.x, las.y, las.z]) * FT
    world = pts.astype(np.float64) + b.odometry.xyz[0] + b.meta["georeference"]["world_origin_m"]
    np.testing.assert_allclose(world, want, atol=1e-3)
    assert np.ptp(world[:, 2]) == pytest.approx(114.25 * FT, abs=0.01)
    assert b.scan(0).intensity is not None
    assert float(b.scan(0).intensity.max()) == pytest.approx(254 / 255, abs=2e-3)  # 8-bit


def test_compound_crs_vertical_feet_only(tmp_path: Path) -> None:
    """COPC with Oregon LCC (m) + NAVD88 height (ftUS): only z is converted."""
    from scenekit.scan.importers.las import import_las

    rep = import_las([_data() / "laspy_simple.copc.laz"], tmp_path / "b")
    assert [n for n in rep.notes if "converted to metres" in n] == [
        "scan 0 (laspy_simple.copc.laz): vertical coordinates in US survey feet: converted to "
        "metres"
    ]
    units = read_bundle(tmp_path / "b").meta["georeference"]["source_units_m"]
    assert units == [1.0, pytest.approx(US_FT)]


def test_mixed_crs_refused_then_reprojected(tmp_path: Path) -> None:
    """Oregon LCC (ft) and UTM 23S: refused; with --crs both land in UTM 10N, CRS recorded."""
    from scenekit.scan.bundle import BundleError
    from scenekit.scan.importers.las import import_las

    a, b = _data() / "laspy_autzen_trim.laz", _data() / "laspy_fullwave.laz"
    with pytest.raises(BundleError) as info:
        import_las([a, b], tmp_path / "mixed")
    assert _text(info.value, tmp_path) == (
        "{D}/laspy_fullwave.laz: laspy_fullwave.laz is in WGS 84 / UTM zone 23S (EPSG:32723) "
        "but laspy_autzen_trim.laz is in NAD_1983_HARN_Lambert_Conformal_Conic; import files of "
        "one coordinate reference system together, or pass --crs EPSG:<code> to reproject "
        "them all"
    )
    assert not (tmp_path / "mixed").exists()
    rep = import_las([a, b], tmp_path / "utm", crs="EPSG:32610", max_points=2000)
    assert sum("reprojected" in n for n in rep.notes) == 2
    bundle = read_bundle(tmp_path / "utm")
    geo = bundle.meta["georeference"]
    assert geo["crs"] == "EPSG:32610"
    # autzen (Eugene, Oregon) lies near 493 km E, 4878 km N in UTM 10N
    origin = np.asarray(geo["world_origin_m"])
    assert 490e3 < origin[0] < 496e3 and 4870e3 < origin[1] < 4885e3
    # each file keeps small float32 coordinates around its own origin
    assert all(float(np.abs(bundle.scan(i).points).max()) < 1000 for i in range(2))
    with pytest.raises(BundleError, match=r"--crs EPSG:4326 \(WGS 84\) is not a projected CRS"):
        import_las([a], tmp_path / "deg", crs="EPSG:4326")


def test_cli_import_las_crs_and_capture(tmp_path: Path) -> None:
    """`scenekit scan import a.laz --capture registered_cloud` writes that kind, one-line errors."""
    from typer.testing import CliRunner

    from scenekit.cli.main import app

    runner = CliRunner()
    src = str(_data() / "laspy_plane.laz")
    out = tmp_path / "b"
    res = runner.invoke(app, ["scan", "import", src, "-o", str(out), "--capture", "airborne"])
    assert res.exit_code == 0, res.stderr
    doc = tomllib.loads((out / "bundle.toml").read_text(encoding="utf-8"))
    assert doc["capture"] == "airborne"
    res = runner.invoke(
        app,
        ["scan", "import", str(_data() / "laspy_simple1_4.las"), "-o", str(tmp_path / "c")],
    )
    assert res.exit_code == 2 and len(res.stderr.strip().splitlines()) == 1
    assert "geographic (degrees)" in res.stderr


# ---------------------------------------------------------------------- LiDAR-only bag


def test_embag_clouds_alone(tmp_path: Path) -> None:
    """The Luminar clouds with --odom-topic none: a bundle without odometry.csv."""
    from scenekit.scan.importers.rosbag import import_rosbag

    rep = import_rosbag(_data() / "embag_test.bag", tmp_path / "b", odom_topic="none")
    b = read_bundle(tmp_path / "b")
    assert (rep.scans, rep.points, b.capture) == EMBAG_LIDAR_ONLY
    assert not b.has_odometry
