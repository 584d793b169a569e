"""End to end on a generated bundle: geometry vs ground truth, names, materials, Sionna RT, CLI."""

from __future__ import annotations

import json
import re
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from scenekit.cli.scan import register
from scenekit.errors import ConfigError, OutputExistsError
from scenekit.scan.align import Alignment, map_points
from scenekit.scan.bundle import read_bundle, read_pose_csv
from scenekit.scan.config import AlignConfig, load_config
from scenekit.scan.reconstruct import ReconstructResult, reconstruct
from scenekit.scene.scenedir import read_scene_dir

NAME = re.compile(r"^(floor|ceiling|wall|window|door|furniture)_\d{3}$")


def _eval(result: ReconstructResult) -> dict[str, object]:
    ev = result.report["evaluation"]
    assert isinstance(ev, dict)
    return ev


# Margins (bench/spread.py, this bundle's config over simulation seeds 0-9, and the test's own
# bundle over RANSAC seeds 0-7): ATE 1.1-1.7 mm (limit 20 mm); F@5cm 1.000 on all (limit
# 0.95); class areas within 0.9 % (limit 5 %); openings precision = recall = 1 on all 18; worst
# opening corner 42-97 mm over buildings (median 55 mm), 51.6-52.2 mm on this bundle (limit
# 100 mm). Before openings looked 3 cells past their cell box, 4 of 5 RANSAC seeds put this
# bundle's south window 12 cm off and 1 of 10 buildings lost a window.


def test_geometry_matches_ground_truth(small_scene: tuple[Path, ReconstructResult]) -> None:
    _, result = small_scene
    ev = _eval(result)
    assert ev["trajectory"]["ate_rmse_m"] < 0.02  # type: ignore[index]
    assert ev["structure_vs_gt_scene"]["fscore@5cm"] >= 0.95  # type: ignore[index]
    counts = ev["object_counts"]
    for cat in ("wall", "floor", "ceiling", "window", "door"):
        assert counts[cat]["reconstructed"] == counts[cat]["ground_truth"], cat  # type: ignore[index]
    areas = ev["class_area_m2"]
    for cat in ("wall", "floor", "ceiling"):
        a = areas[cat]  # type: ignore[index]
        assert abs(a["reconstructed"] - a["ground_truth"]) < 0.05 * a["ground_truth"], cat
    assert result.report["triangles"] < 5000
    op = ev["openings"]
    assert op["precision"] == 1.0 and op["recall"] == 1.0, op  # type: ignore[index]


def test_openings_found_by_visibility_within_10cm(
    small_bundle: Path, small_scene: tuple[Path, ReconstructResult]
) -> None:
    _, result = small_scene
    doc = json.loads((small_bundle / "ground_truth" / "building.json").read_text())
    gt = []
    for w in doc["walls"]:
        o, d = np.array(w["origin"]), np.array(w["direction"])
        for op in w["openings"]:
            a, b = o + op["u0"] * d, o + op["u1"] * d
            gt.append((op["kind"], np.array([*a, op["z0"]]), np.array([*b, op["z1"]])))
    found = []
    for wall in result.structure.walls:
        for kind, r in wall.openings:
            a = wall.origin + r.u0 * wall.direction
            b = wall.origin + r.u1 * wall.direction
            found.append((kind, np.array([a[0], a[1], r.z0]), np.array([b[0], b[1], r.z1])))
    assert len(found) == len(gt)
    for kind, a, b in gt:
        best = min(
            (max(np.abs(np.sort([fa, fb], axis=0) - np.sort([a, b], axis=0)).max(), 0.0), fk)
            for fk, fa, fb in found
        )
        assert best[1] == kind
        assert best[0] <= 0.1 + 1e-6, (kind, a, b, best)


def test_every_object_named_and_material_by_rule(
    small_scene: tuple[Path, ReconstructResult],
) -> None:
    out, _ = small_scene
    scene = read_scene_dir(out)
    assert scene.objects
    for obj in scene.objects:
        assert NAME.match(obj.name), obj.name
        assert obj.material is not None and obj.provenance is not None
        assert obj.provenance.decided_by in ("rule", "evidence")
    mats = {o.name: o.material.itu_type for o in scene.objects if o.material}
    assert {m for n, m in mats.items() if n.startswith("window")} == {"glass"}
    # walls by evidence: the one interior partition (0.12 m plaster, floor on both sides) is
    # plasterboard, the exterior walls (floor on one side only) concrete
    walls = {o.name: o for o in scene.objects if o.category == "wall"}
    interior = [n for n, o in walls.items() if o.evidence and o.evidence.exterior is False]
    assert len(interior) == 1 and mats[interior[0]] == "plasterboard"
    assert walls[interior[0]].provenance.decided_by == "evidence"  # type: ignore[union-attr]
    assert {mats[n] for n in walls if n not in interior} == {"concrete"}
    # the interior wall (0.12 m, seen from both sides) carries its measured thickness
    measured = [
        o.material.thickness_m
        for o in scene.objects
        if o.material and o.provenance and "measured from both faces" in o.provenance.detail
    ]
    assert len(measured) == 1 and abs(measured[0] - 0.12) < 0.02


def test_scene_loads_in_sionna_with_names(
    rt: ModuleType, small_scene: tuple[Path, ReconstructResult]
) -> None:
    out, _ = small_scene
    scene = rt.load_scene(str(out / "scene.xml"), merge_shapes=False)
    assert sorted(scene.objects) == sorted(read_scene_dir(out).names())


def test_trajectory_and_report_files(
    small_bundle: Path, small_scene: tuple[Path, ReconstructResult]
) -> None:
    out, _ = small_scene
    traj = read_pose_csv(out / "trajectory.csv")
    assert len(traj) == len(read_bundle(small_bundle).scans)
    rep = json.loads((out / "report.json").read_text())
    assert rep["evaluation"]["plan_png"].endswith("plan.png")
    assert (out / "plan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_points_mapped_with_ground_truth_poses_lie_on_the_mesh(small_bundle: Path) -> None:
    from scipy.spatial import cKDTree

    from scenekit.scan.geometry import sample_mesh
    from scenekit.scene.mesh_io import read_mesh

    b = read_bundle(small_bundle)
    assert b.ground_truth is not None
    poses = b.ground_truth.matrices()
    a = Alignment(t=b.ground_truth.t, poses=poses, lidar_to_base=b.lidar_to_base.matrix())
    cloud = map_points(b, a, AlignConfig())
    v, f = read_mesh(small_bundle / "ground_truth" / "mesh.ply")
    inside = np.all((v > [-0.5, -0.5, -0.3]) & (v < [4.5, 7.5, 3.0]), axis=1)
    ref = sample_mesh(v.astype(np.float64), f[inside[f].all(axis=1)], 0.02)
    d = cKDTree(ref).query(cloud.points[::20])[0]
    assert np.median(d) < 0.015  # range noise 1 cm, sampling 2 cm


def test_structure_is_deterministic(small_scene: tuple[Path, ReconstructResult]) -> None:
    from scenekit.scan.config import StructureConfig
    from scenekit.scan.structure import extract_structure

    _, result = small_scene
    pts = result.cloud[::2]
    a = extract_structure(pts, StructureConfig())
    b = extract_structure(pts, StructureConfig())
    assert list(a.objects) == list(b.objects)
    for k in a.objects:
        np.testing.assert_array_equal(a.objects[k][1], b.objects[k][1])


def test_config_rejects_unknown_keys(tmp_path: Path) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text("[structure]\nransac_distance_m = 0.03\nbogus = 1\n")
    with pytest.raises(ConfigError, match=r'c\.toml: unknown key "structure\.bogus"; valid keys'):
        load_config(cfg)
    cfg.write_text("[align]\nscan_voxel_m = -1\n")
    with pytest.raises(ConfigError, match=r"align\.scan_voxel_m"):
        load_config(cfg)
    cfg.write_text("[align]\nmethod = 'point_to_plane'\n")
    assert load_config(cfg).align.method == "point_to_plane"


def test_refuses_to_overwrite(
    small_bundle: Path, small_scene: tuple[Path, ReconstructResult]
) -> None:
    out, _ = small_scene
    with pytest.raises(OutputExistsError):
        reconstruct(small_bundle, out)


def _app() -> typer.Typer:
    app = typer.Typer()

    @app.callback()
    def _root() -> None:
        """test app"""

    register(app)
    return app


def test_cli_simulate_and_reconstruct_errors(tmp_path: Path) -> None:
    runner = CliRunner()
    app = _app()
    bundle = tmp_path / "b"
    res = runner.invoke(
        app, ["scan", "synth", str(bundle), "--rooms", "1", "--scans", "4", "--azimuth", "90"]
    )
    assert res.exit_code == 0, res.output
    assert len(read_bundle(bundle).scans) == 4
    bad = tmp_path / "bad.toml"
    bad.write_text("[clean]\nvoxel = 0.1\n")
    res = runner.invoke(
        app, ["reconstruct", str(bundle), "-o", str(tmp_path / "s"), "--config", str(bad)]
    )
    assert res.exit_code == 2
    assert 'unknown key "clean.voxel"; did you mean "voxel_m"?' in res.output
    assert not (tmp_path / "s").exists()
    res = runner.invoke(app, ["reconstruct", str(tmp_path / "nope"), "-o", str(tmp_path / "s")])
    assert res.exit_code == 2 and "scan bundle folder not found" in res.output
    res = runner.invoke(app, ["scan", "synth", str(bundle), "--scans", "3"])
    assert res.exit_code == 2 and "already exists" in res.output


@pytest.mark.parametrize("threads", [1, 16])
def test_reconstruct_is_deterministic(
    small_bundle: Path, small_scene: tuple[Path, ReconstructResult], tmp_path: Path, threads: int
) -> None:
    """Same bytes as the fixture's run (all cores) with 1 and 16 Open3D threads.

    Open3D's threaded ICP/GICP and Poisson reductions used to differ in the last bits from
    run to run (``serial_open3d``); ``make test-stress`` repeats this under a CPU hog.
    """
    first, _ = small_scene
    again = tmp_path / "again"
    reconstruct(small_bundle, again, threads=threads)
    assert (first / "trajectory.csv").read_bytes() == (again / "trajectory.csv").read_bytes()
    a, b = read_scene_dir(first), read_scene_dir(again)
    assert [(o.name, o.category, o.material) for o in a.objects] == [
        (o.name, o.category, o.material) for o in b.objects
    ]
    for obj in a.objects:
        assert (first / obj.mesh).read_bytes() == (again / obj.mesh).read_bytes(), obj.name
    assert (first / "scene.xml").read_bytes() == (again / "scene.xml").read_bytes()


def test_cli_simulate_config_file(tmp_path: Path) -> None:
    runner = CliRunner()
    app = _app()
    cfg = tmp_path / "sim.toml"
    cfg.write_text("beams = 8\nazimuth_steps = 64\nmax_scans = 2\nrooms = 1\n")
    res = runner.invoke(app, ["scan", "synth", str(tmp_path / "b"), "--config", str(cfg)])
    assert res.exit_code == 0, res.output
    assert read_bundle(tmp_path / "b").meta["sensor"]["beams"] == 8
    cfg.write_text("beems = 8\n")
    res = runner.invoke(app, ["scan", "synth", str(tmp_path / "c"), "--config", str(cfg)])
    assert res.exit_code == 2 and 'unknown key "beems"; did you mean "beams"?' in res.output
