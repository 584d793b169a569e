"""The varied building family: determinism, reachability, ground truth, missing returns."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from scenekit.scan.bundle import Scan, read_bundle, read_cloud, write_cloud
from scenekit.scan.evaluate import (
    ate_rmse,
    found_openings,
    fscore_at,
    opening_scores,
    room_ceiling_errors,
    sample_objects,
    wall_material_agreement,
)
from scenekit.scan.geometry import polygon_distance, transform_points
from scenekit.scan.simulate import SimConfig, effective_config, make_trajectory, simulate_bundle
from scenekit.scan.varied import make_varied_building
from scenekit.scene.mesh_io import read_mesh
from scenekit.scene.scenedir import read_scene_dir
from scenekit.sensors.lidar import beam_pattern

SMALL = SimConfig(family="varied", seed=0, mount="level", scan_rate_hz=0.3, azimuth_steps=360)


@pytest.fixture(scope="module")
def varied_bundle(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Seed 0 (wing, double-height room, dropped corridor), level mount, about 30 scans."""
    out = tmp_path_factory.mktemp("varied") / "seed0"
    simulate_bundle(out, SMALL)
    return out


def _doc(bundle: Path) -> dict[str, object]:
    doc: dict[str, object] = json.loads((bundle / "ground_truth" / "building.json").read_text())
    return doc


def test_same_seed_same_bytes(tmp_path: Path) -> None:
    cfg = SMALL.model_copy(update={"max_scans": 3, "mount": "tilted"})
    simulate_bundle(tmp_path / "a", cfg)
    simulate_bundle(tmp_path / "b", cfg)
    files = sorted(
        p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*") if p.is_file()
    )
    assert len(files) > 20
    for rel in files:
        assert (tmp_path / "a" / rel).read_bytes() == (tmp_path / "b" / rel).read_bytes(), rel
    other = make_varied_building(1)
    assert len(other.walls) != len(make_varied_building(0).walls) or other.rooms != (
        make_varied_building(0).rooms
    )


@pytest.mark.parametrize("seed", range(8))
def test_every_room_walked_through(seed: int) -> None:
    b = make_varied_building(seed)
    traj = make_trajectory(b, effective_config(SimConfig(family="varied", seed=seed)))  # clearance
    xy = traj.p[:, :2]
    for room in b.rooms:
        poly = np.array(room.polygon)
        inside = polygon_distance(xy, poly) == 0.0
        assert inside.sum() > 10, f"seed {seed}: {room.name} never entered"


def test_features_across_seeds() -> None:
    feats = [set(make_varied_building(s).features) for s in range(4)]
    union = set().union(*feats)
    for f in (
        "dropped_corridor_ceiling",
        "double_height_room",
        "drywall_partitions",
        "concrete_partitions",
        "windows_to_open_land",
        "windows_facing_facades",
        "door_flush",
        "door_recessed",
        "door_glass",
        "tables",
        "shelves",
        "column",
    ):
        assert f in union, f
    assert any(f.startswith("non_manhattan_wing_") for f in union)
    assert any("non_manhattan" not in " ".join(f) for f in feats)  # seed 3: no wing


def test_per_room_heights_and_non_manhattan_walls(varied_bundle: Path) -> None:
    doc = _doc(varied_bundle)
    rooms = doc["rooms"]
    assert isinstance(rooms, list)
    heights = {r["name"]: r["ceiling_z"] for r in rooms}
    assert heights["corridor"] <= 2.6
    assert max(heights.values()) >= 5.2  # the double-height room
    assert len(set(heights.values())) >= 4
    gt = read_scene_dir(varied_bundle / "ground_truth" / "scene")
    ceilings = {
        round(
            float(read_mesh(varied_bundle / "ground_truth" / "scene" / o.mesh)[0][:, 2].mean()), 3
        )
        for o in gt.objects
        if o.category == "ceiling"
    }
    assert {round(h, 3) for h in heights.values()} == ceilings
    walls = doc["walls"]
    assert isinstance(walls, list)
    angles = [abs(np.degrees(np.arctan2(w["direction"][1], w["direction"][0]))) % 90 for w in walls]
    oblique = [a for a in angles if 1.0 < a < 89.0]
    assert len(oblique) >= 4 and all(15 <= min(a, 90 - a) <= 40 for a in oblique)
    # the ceiling metric reads the GT's own ceilings back exactly
    objs = {
        o.name: (
            o.category,
            *map(np.asarray, read_mesh(varied_bundle / "ground_truth/scene" / o.mesh)),
        )
        for o in gt.objects
    }
    errs = room_ceiling_errors(doc, objs)
    assert errs["max_abs_m"] < 1e-6 and errs["covered"] == 1.0


def test_gt_scene_materials(varied_bundle: Path) -> None:
    doc = _doc(varied_bundle)
    gt = read_scene_dir(varied_bundle / "ground_truth" / "scene")
    cats = {o.category for o in gt.objects}
    assert {"wall", "floor", "ceiling", "window", "door", "furniture"} <= cats
    walls = doc["walls"]
    assert isinstance(walls, list)
    for k, w in enumerate(walls):
        obj = gt.object(f"wall_{k:03d}")
        assert obj.material is not None and obj.provenance is not None
        assert obj.provenance.decided_by == "source"
        assert obj.material.itu_type == w["itu"]
        assert obj.material.thickness_m == pytest.approx(w["thickness"])
        if w["itu"] == "plasterboard":
            assert 0.10 <= w["thickness"] <= 0.15
        else:
            assert 0.20 <= w["thickness"] <= 0.30
    doors = [o for o in gt.objects if o.category == "door"]
    assert any(o.material is not None and o.material.itu_type == "glass" for o in doors)
    leaves = {op.get("leaf") for w in walls for op in w["openings"] if op["kind"] == "door"}
    assert {"open", "flush", "recessed", "glass"} <= leaves
    # open doorways have a lintel: the wall above the door is in the radio scene
    opening = next(op for w in walls for op in w["openings"] if op.get("leaf") == "open")
    assert opening["z1"] < 2.2


def test_missing_returns_through_windows_to_open_land(varied_bundle: Path) -> None:
    b = read_bundle(varied_bundle)
    assert b.ground_truth is not None
    sensor = b.meta.get("sensor", {}) if isinstance(b.meta, dict) else {}
    beams, steps = int(sensor.get("beams", 16)), int(sensor.get("azimuth_steps", 360))
    assert sensor.get("organised") is True
    dirs, _ = beam_pattern(beams, steps, (sensor["fov_down_deg"], sensor["fov_up_deg"]))
    windows = [
        (np.array(w["origin"]), np.array(w["direction"]), op)
        for w in _doc(varied_bundle)["walls"]  # type: ignore[attr-defined]
        for op in w["openings"]
        if op["kind"] == "window" and op.get("outside") == "open"
    ]
    assert windows
    t_bs = b.lidar_to_base.matrix()
    gt = b.ground_truth.matrices()
    through = 0
    for i in range(0, len(b.scans), 3):
        scan = b.scan(i)
        assert scan.ring is not None and scan.azimuth_index is not None
        seen = np.zeros(beams * steps, dtype=bool)
        seen[scan.ring.astype(int) * steps + scan.azimuth_index.astype(int)] = True
        assert 0 < seen.sum() < len(seen)
        t_ws = gt[i] @ t_bs
        d = dirs[~seen] @ t_ws[:3, :3].T
        o = t_ws[:3, 3]
        for wo, wd, op in windows:
            n = np.array([-wd[1], wd[0]])
            den = d[:, :2] @ n
            with np.errstate(divide="ignore", invalid="ignore"):
                t = ((wo - o[:2]) @ n) / den
            p = o + t[:, None] * d
            u = (p[:, :2] - wo) @ wd
            hit = (t > 0) & (t < 30) & (u > op["u0"]) & (u < op["u1"])
            hit &= (p[:, 2] > op["z0"]) & (p[:, 2] < op["z1"])
            through += int(hit.sum())
    assert through > 50


def test_ring_index_round_trip_and_old_npz(tmp_path: Path) -> None:
    pts = np.random.default_rng(0).normal(size=(5, 3)).astype(np.float32)
    write_cloud(tmp_path / "old.npz", Scan(points=pts))
    old = read_cloud(tmp_path / "old.npz")
    assert old.ring is None and old.azimuth_index is None
    ring = np.array([0, 1, 2, 3, 15], dtype=np.int16)
    az = np.array([0, 5, 9, 700, 719], dtype=np.int16)
    write_cloud(tmp_path / "new.npz", Scan(points=pts, ring=ring, azimuth_index=az))
    new = read_cloud(tmp_path / "new.npz")
    assert new.ring is not None and new.azimuth_index is not None
    assert np.array_equal(new.ring, ring) and np.array_equal(new.azimuth_index, az)


def _reconstruct_and_score(bundle: Path, out: Path) -> dict[str, Any]:
    """Reconstruct ``bundle`` and score it against its own ground truth (bounded metrics)."""
    from scenekit.scan.reconstruct import reconstruct

    doc = _doc(bundle)
    res = reconstruct(bundle, out)  # no --report: the bench's bounded metrics are enough here
    b = read_bundle(bundle)
    assert b.ground_truth is not None
    ate, align = ate_rmse(res.alignment.poses[:, :3, 3], b.ground_truth.matrices()[:, :3, 3])
    gt_dir = bundle / "ground_truth" / "scene"
    gt = {
        o.name: (
            o.category,
            read_mesh(gt_dir / o.mesh)[0].astype(np.float64),
            read_mesh(gt_dir / o.mesh)[1],
        )
        for o in read_scene_dir(gt_dir).objects
    }
    moved = {
        k: (c, transform_points(align, v), f) for k, (c, v, f) in res.structure.objects.items()
    }
    cats = {"wall", "floor", "ceiling", "window", "door"}
    fs = fscore_at(sample_objects(moved, cats, 0.02), sample_objects(gt, cats, 0.02))
    found = found_openings(res.structure.walls, align)
    return {
        "result": res,
        "ate_m": ate,
        "fscore_5cm": fs["fscore"],
        "ceilings": room_ceiling_errors(doc, res.structure.objects, align),
        "openings": opening_scores(doc, found),
        "plausibility": sorted(f.code for f in res.plausibility),
        "scene": read_scene_dir(out),
    }


def test_level_mount_twin(varied_bundle: Path, tmp_path: Path) -> None:
    """A level LiDAR at 0.4 m sees the low corridor ceiling only by a few far rays and the
    others never: those are inferred, marked, never below the sensor or the walls' tops;
    doorways are found as doors in one wall; windows with only open land behind them are
    found from the rays that came back empty."""
    got = _reconstruct_and_score(varied_bundle, tmp_path / "scene")
    res = got["result"]
    assert got["ate_m"] < 0.01
    assert got["fscore_5cm"] > 0.5  # measured 0.56 (0.43 before per-room ceilings)
    assert "RC003" in got["plausibility"]
    for _, room in res.structure.rooms:
        assert room.ceiling_z >= (room.sensor_z or 0.0) + 0.3
        assert room.wall_top_z is None or room.ceiling_z >= room.wall_top_z - 0.15
    # the dropped corridor ceiling (2.55 m) is seen by a few far rays, sparse but true; the
    # rest are inferred and marked (the band the top ring draws on the walls is no ceiling)
    errors = {r["room"]: r["error_m"] for r in got["ceilings"]["rooms"]}
    assert abs(errors["corridor"]) < 0.1
    inferred = [r for _, r in res.structure.rooms if r.inferred is not None]
    assert inferred and len(inferred) < len(res.structure.rooms)
    ceilings = [o for o in got["scene"].objects if o.category == "ceiling"]
    assert sum(1 for o in ceilings if o.evidence and o.evidence.inferred) == len(inferred)
    # openings match by overlap (IoU >= 0.5); corner accuracy is scored apart
    doors = got["openings"]["door"]
    assert doors["recall"] >= 0.5 and doors["precision"] >= 0.9  # measured 0.56 / 1.0
    windows = got["openings"]["window"]
    # from empty rays and the band under the view's top: measured 0.47 / 0.88 (corners 0.14:
    # the heads are never seen and put at door height)
    assert windows["recall"] >= 0.4 and windows["precision"] >= 0.8


@pytest.fixture(scope="module")
def tilted(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    """Seed 0 tilted 20 deg up: the bundle and its scored reconstruction (one for both tests)."""
    tmp = tmp_path_factory.mktemp("tilted")
    bundle = tmp / "bundle"
    simulate_bundle(bundle, SMALL.model_copy(update={"mount": "tilted"}))
    return bundle, _reconstruct_and_score(bundle, tmp / "scene")


def test_tilted_mount_per_room_ceilings(tilted: tuple[Path, dict[str, Any]]) -> None:
    """Tilted 20 deg up, the ceilings are seen: each room gets its own (a dropped corridor
    2.55 m next to 2.95-3.95 m rooms), within 10 cm where observed."""
    _, got = tilted
    rooms = {r["room"]: r for r in got["ceilings"]["rooms"]}
    assert abs(rooms["corridor"]["error_m"]) < 0.1, (rooms, got["result"].structure.rooms)
    close = [r for r in rooms.values() if r["error_m"] is not None and abs(r["error_m"]) < 0.1]
    assert len(close) >= 4, rooms  # measured 5 of 7; the 5.6 m room's ceiling is out of view
    heights = {round(r.ceiling_z, 1) for _, r in got["result"].structure.rooms}
    assert len(heights) >= 3
    assert got["fscore_5cm"] > 0.6  # measured 0.78
    # the recessed door (its leaf 10 cm inside the partition) is found although no ray passes
    assert got["openings"]["door_recall_by_leaf"]["recessed"] == 1.0
    doors, windows = got["openings"]["door"], got["openings"]["window"]
    assert doors["recall"] >= 0.8 and doors["precision"] >= 0.9  # measured 1.0 / 1.0
    # measured 7 of 9: the flush door's head and the glass door's (found since the head
    # reaches the open cells' top) are 12 cm low
    assert doors["corners_ok"] >= 0.75
    assert windows["recall"] >= 0.6 and windows["precision"] >= 0.7  # measured 0.67 / 0.77
    # the 5.6 m room's ceiling is out of view: inferred, and said so by name
    inferred = [name for name, r in got["result"].structure.rooms if r.inferred is not None]
    assert inferred and "RC003" in got["plausibility"]
    rc003 = next(f for f in got["result"].plausibility if f.code == "RC003")
    assert all(name in rc003.message for name in inferred), rc003.message


def test_tilted_mount_materials_from_evidence(tilted: tuple[Path, dict[str, Any]]) -> None:
    """Walls get their material from what the scan measured: the wing's 15 cm drywall
    partition (both faces seen, between two rooms) is plasterboard, the exterior walls and
    the 20-27 cm partitions concrete, every wall as the truth has it."""
    bundle, got = tilted
    walls = [o for o in got["scene"].objects if o.category == "wall"]
    thin = [o for o in walls if o.evidence and o.evidence.measured_thickness_m is not None]
    thin = [o for o in thin if o.evidence and (o.evidence.measured_thickness_m or 1.0) < 0.16]
    assert thin, [(o.name, o.evidence) for o in walls]
    for o in thin:
        assert o.evidence is not None and o.evidence.exterior is False
        assert o.evidence.rooms is not None and len(o.evidence.rooms) == 2  # between two rooms
        assert o.material is not None and o.material.itu_type == "plasterboard"
        assert o.provenance is not None and o.provenance.decided_by == "evidence"
    for o in walls:
        if o.evidence and o.evidence.exterior:
            assert o.material is not None and o.material.itu_type == "concrete", o.name
    doc = _doc(bundle)
    res = got["result"]
    b = read_bundle(bundle)
    assert b.ground_truth is not None
    _, align = ate_rmse(res.alignment.poses[:, :3, 3], b.ground_truth.matrices()[:, :3, 3])
    scene_dir = bundle.parent / "scene"
    twin = [
        (o.material.itu_type if o.material else None, read_mesh(scene_dir / o.mesh)[0])
        for o in walls
    ]
    agreement = wall_material_agreement(doc, twin, align)
    assert agreement["agreement"] == 1.0, agreement["confusion"]  # measured 1.0
