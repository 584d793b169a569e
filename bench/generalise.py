"""Generalisation benchmark: the twin on N seeds of the varied family, and on real scans.

For every seed of ``scenekit scan simulate --family varied`` and every mount (level,
tilted), simulates a bundle, reconstructs it (``scenekit.scan.reconstruct``), assigns the
materials as ``scenekit run`` does (naming + evidence rules on the twin; the ground truth
keeps its own), simulates the same devices on the twin and on the ground truth (Sionna RT,
3.5 GHz, one access point with a 1x4 DFT codebook under the corridor ceiling, receivers on
a 0.5 m grid at 1.5 m in every room, clear of the true furniture) and compares them
(``scenekit.fidelity``). Prints one row per run and the distribution (median, 10th and 90th
percentile) of: ATE, structure F@5cm, per-room ceiling-height error, window/door recall
and precision, wall-material agreement, path-gain RMSE and best-beam top-1. Two floors
of the path-gain metric come with it: the truth against itself traced with another solver
seed (the ray tracer's noise) and with every wall moved by N(0, 5 mm) (its geometric
sensitivity: a link carried by one path near that path's shadow boundary flips).

Then reconstructs the real scans in ``../shared/data/real`` (and any bundle given on the
command line) and prints their plausibility findings.

Run: ``python bench/generalise.py`` (20 seeds, both mounts); ``--seeds 4 --quick`` for a
short run (0.5 Hz scans of 16 x 360 rays, fewer ray-tracing samples); ``--no-rf`` skips
the ray tracing; ``--rays N`` sets the rays per source of every trace; ``--keep DIR``
keeps bundles, scenes and datasets.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from scenekit.errors import ScenekitError
from scenekit.scan.bundle import read_bundle
from scenekit.scan.config import ReconstructConfig, StructureConfig
from scenekit.scan.evaluate import (
    ate_rmse,
    found_openings,
    opening_scores,
    room_ceiling_errors,
    wall_material_agreement,
)
from scenekit.scan.geometry import F64, polygon_distance
from scenekit.scan.simulate import SimConfig, simulate_bundle
from scenekit.scan.varied import make_varied_building

if TYPE_CHECKING:
    from scenekit.scene.model import SceneObject

REPO = Path(__file__).resolve().parents[1]
REAL = REPO.parent / "shared" / "data" / "real"
FREQUENCY_HZ = 3.5e9
METRICS = (
    ("ate_cm", "ATE [cm]"),
    ("fscore_5cm", "structure F@5cm"),
    ("ceiling_err_m", "ceiling |error| per room [m]"),
    ("ceiling_missing", "rooms without a ceiling [-]"),
    ("window_recall", "window recall"),
    ("window_precision", "window precision"),
    ("door_recall", "door recall"),
    ("door_precision", "door precision"),
    ("window_corners_ok", "window corners within 10 cm"),
    ("door_corners_ok", "door corners within 10 cm"),
    ("furniture_ratio", "furniture count twin/truth"),
    ("wall_material", "wall-material agreement"),
    ("thickness_err_cm", "wall thickness |error| [cm]"),
    ("one_sided_thickness_err_cm", "  ... seen from one side [cm]"),
    ("pg_rmse_db", "path-gain RMSE [dB]"),
    ("pg_rmse_materials_db", "  materials alone [dB]"),
    ("pg_median_abs_db", "  median |error| [dB]"),
    ("pg_noise_db", "  ray-tracer noise [dB]"),
    ("pg_floor_db", "  truth moved 5 mm [dB]"),
    ("top1", "best-beam top-1"),
)


RAYS: int | None = None
"""Rays per source for every trace (``--rays``); None: 3e5 with ``--quick``, else 1e6."""
DEVICE_CEILINGS = True
"""Hand the access point to reconstruct, as ``scenekit run`` does (``--no-device-ceilings``)."""


def devices(seed: int, quick: bool) -> dict[str, Any]:
    """The simulate config of one seed's building: AP in the corridor, receivers in every room."""
    b = make_varied_building(seed)
    corridor = next(r for r in b.rooms if r.kind == "corridor")
    poly = np.array(corridor.polygon)
    x_mid = float(poly[:, 0].mean())
    y_mid = float(poly[:, 1].mean())
    pts: list[list[float]] = []
    for room in b.rooms:
        p = np.array(room.polygon)
        lo, hi = p.min(axis=0), p.max(axis=0)
        gx, gy = np.meshgrid(
            np.arange(lo[0], hi[0], 0.5) + 0.25, np.arange(lo[1], hi[1], 0.5) + 0.25
        )
        cand = np.column_stack([gx.ravel(), gy.ravel()])
        inner = polygon_distance(cand, p) == 0.0
        # clear of the walls (0.3 m from the room outline) and the true furniture
        edge = np.min([polygon_distance(cand, q) for q in b.obstacle_polygons], axis=0)
        keep = inner & (edge > 0.3)
        pts += [[round(float(x), 3), round(float(y), 3), 1.5] for x, y in cand[keep]]
    return {
        "frequency_hz": FREQUENCY_HZ,
        "bandwidth_hz": 100e6,
        "tx_array": {"num_rows": 1, "num_cols": 4, "pattern": "iso", "polarization": "V"},
        "transmitters": [
            {
                "name": "ap",
                "position_m": [x_mid, y_mid, round(corridor.ceiling_z - 0.3, 3)],
                "look_at_m": [x_mid, y_mid + 4.0, 1.2],
                "power_dbm": 20.0,
            }
        ],
        "receivers": [{"kind": "points", "name": "ues", "positions_m": pts}],
        # 30 000 rays per source left the truth 3.4 dB RMSE from itself with another solver
        # seed (seed 17, the wing reached by depth-3 paths only), 100 000 5.8 dB; 300 000
        # 0.36 dB, Sionna's default 10**6 0.00 dB (the "ray-tracer noise" row measures it)
        "solver": {
            "max_depth": 3,
            "samples_per_src": RAYS or (300_000 if quick else 1_000_000),
            "seed": 1,
        },
        "ofdm": {"num_subcarriers": 16 if quick else 64, "subcarrier_spacing_hz": 1.5e6},
        "beams": {"codebook": "dft", "top_k": 3},
        "output": {"images": False, "video": False},
    }


def assign(src: Path, dest: Path, *, keep_source: bool) -> None:
    """Materials as ``scenekit run`` assigns them (no LLM checker)."""
    from scenekit.materials.assign import assign_materials
    from scenekit.materials.itu import load_itu_table
    from scenekit.materials.rules import load_naming_rules
    from scenekit.scene.scenedir import mesh_sources, read_scene_dir, write_scene_dir

    table = load_itu_table()
    scene = read_scene_dir(src)
    keep = ("source",) if keep_source else ()
    res = assign_materials(
        scene, load_naming_rules(table=table), table, FREQUENCY_HZ, force=True, keep=keep
    )
    write_scene_dir(res.scene, mesh_sources(res.scene, src), dest, overwrite=True)


def twin_walls(scene_dir: Path) -> list[tuple[str | None, F64, dict[str, Any]]]:
    """(ITU type, vertices, evidence) of the wall objects of a scene dir."""
    from scenekit.scene.mesh_io import read_mesh
    from scenekit.scene.scenedir import read_scene_dir

    out: list[tuple[str | None, F64, dict[str, Any]]] = []
    for obj in read_scene_dir(scene_dir).objects:
        if obj.category == "wall":
            v, _ = read_mesh(scene_dir / obj.mesh)
            ev = obj.evidence.model_dump() if obj.evidence else {}
            out.append((obj.material.itu_type if obj.material else None, v.astype(np.float64), ev))
    return out


def one_run(
    work: Path,
    seed: int,
    mount: str,
    quick: bool,
    rf: bool,
    gt_runs: dict[tuple[int, str], Path],
    cfg: ReconstructConfig | None = None,
) -> dict[str, Any]:
    """Simulate, reconstruct, evaluate (and ray-trace) one seed and mount."""
    from scenekit.scan.reconstruct import reconstruct

    update: dict[str, Any] = {"family": "varied", "seed": seed, "mount": mount}
    if quick:
        update.update(scan_rate_hz=0.5, azimuth_steps=360)
    sim_cfg = SimConfig.model_validate(update)
    bundle, scene = work / f"b{seed}_{mount}", work / f"s{seed}_{mount}"
    row: dict[str, Any] = {"seed": seed, "mount": mount}
    t0 = time.perf_counter()
    simulate_bundle(bundle, sim_cfg, overwrite=True)
    doc = json.loads((bundle / "ground_truth" / "building.json").read_text(encoding="utf-8"))
    row["features"] = len(doc.get("features", []))
    from scenekit.pipeline.config import DevicesStage, PipelineConfig
    from scenekit.pipeline.devices import reconstruct_config, transmitters_over_ceilings
    from scenekit.rt.config import SimulationConfig

    sim = SimulationConfig.model_validate(devices(seed, quick))
    # as `scenekit run` does: the access point is known, so an inferred ceiling clears it
    run_cfg = PipelineConfig(
        reconstruct=cfg or ReconstructConfig(),
        simulate=sim,
        devices=DevicesStage(ceilings_over_transmitters=DEVICE_CEILINGS),
    )
    try:
        # report=False: reconstruct's own evaluation (unbounded Chamfer queries) takes
        # minutes when twin and truth are metres apart; F@5cm is computed here, bounded
        res = reconstruct(bundle, scene, reconstruct_config(run_cfg), overwrite=True)
    except ScenekitError as exc:
        row["error"] = str(exc)
        row["seconds"] = time.perf_counter() - t0
        return row
    b = read_bundle(bundle)
    assert b.ground_truth is not None
    ate, align = ate_rmse(res.alignment.poses[:, :3, 3], b.ground_truth.matrices()[:, :3, 3])
    row["ate_cm"] = 100 * ate
    row["fscore_5cm"] = _structure_fscore(bundle, res.structure.objects, align)
    ceil = room_ceiling_errors(doc, res.structure.objects, align)
    errs = [abs(r["error_m"]) for r in ceil["rooms"] if r["error_m"] is not None]
    row["ceiling_err_m"] = float(np.median(errs)) if errs else None
    row["ceiling_err_by_room"] = {
        r["room"]: None if r["error_m"] is None else round(r["error_m"], 2) for r in ceil["rooms"]
    }
    row["ceiling_missing"] = sum(1 for r in ceil["rooms"] if r["error_m"] is None)
    ops = opening_scores(doc, found_openings(res.structure.walls, align))
    for kind in ("window", "door"):
        row[f"{kind}_recall"] = ops[kind]["recall"]
        row[f"{kind}_precision"] = ops[kind]["precision"]
        row[f"{kind}_corners_ok"] = ops[kind]["corners_ok"]
    row["door_recall_by_leaf"] = ops["door_recall_by_leaf"]
    row["plausibility"] = sorted({f.code for f in res.plausibility})
    row["furniture"] = (
        sum(1 for c, _, _ in res.structure.objects.values() if c == "furniture"),
        sum(1 for k in make_varied_building(seed).objects if k.startswith("furniture_")),
    )
    n_twin, n_truth = row["furniture"]
    row["furniture_ratio"] = n_twin / n_truth if n_truth else None
    twin = work / f"t{seed}_{mount}"
    assign(scene, twin, keep_source=False)
    walls = twin_walls(twin)
    # would `scenekit run` warn that the access point hangs over the twin's ceiling (RC011)?
    row["rc011"] = bool(transmitters_over_ceilings(twin, sim))
    agreement = wall_material_agreement(doc, [(m, v) for m, v, _ in walls], align)
    row["wall_material"] = agreement["agreement"]
    row["wall_confusion"] = agreement["confusion"]
    # the evidence of every matched wall, for the intensity calibration
    row["wall_evidence"] = [
        {
            "truth": truth,
            "assigned": walls[k_][0],
            "area_m2": area,
            "truth_thickness_m": doc["walls"][gi].get("thickness"),
            **{k: walls[k_][2].get(k) for k in EVIDENCE_KEYS},
        }
        for k_, truth, area, gi in agreement["matches"]
    ]
    for key, both in (("thickness_err_cm", True), ("one_sided_thickness_err_cm", False)):
        errs = thickness_errors(row["wall_evidence"], both)
        row[key] = float(np.median(errs[:, 0])) if len(errs) else None
    # each true wall takes the material of the twin wall that covers most of it
    carried: dict[str, tuple[float, str, float]] = {}
    for k_, _, area, gi in agreement["matches"]:
        itu, _, ev = walls[k_]
        name = f"wall_{gi:03d}"
        if itu is not None and area > carried.get(name, (0.0, "", 0.0))[0]:
            carried[name] = (area, itu, float(ev.get("thickness_m") or 0.2))
    row["carried_materials"] = {k: (m, t) for k, (_, m, t) in carried.items()}
    if rf:
        try:
            carried = row["carried_materials"]
            row.update(_rf(work, seed, mount, quick, bundle, twin, align, gt_runs, carried))
        except ScenekitError as exc:
            row["rf_error"] = str(exc)
    row["seconds"] = time.perf_counter() - t0
    return row


def _structure_fscore(bundle: Path, objects: dict[str, Any], align: F64) -> float | None:
    """Structure F@5cm vs the GT scene, sampled as ``reconstruct --report`` samples it."""
    from scenekit.scan.evaluate import fscore_at, sample_objects
    from scenekit.scan.geometry import transform_points
    from scenekit.scene.mesh_io import read_mesh
    from scenekit.scene.scenedir import read_scene_dir

    gt_dir = bundle / "ground_truth" / "scene"
    gt = {o.name: (o.category, *read_mesh(gt_dir / o.mesh)) for o in read_scene_dir(gt_dir).objects}
    gt = {k: (c, v.astype(np.float64), f) for k, (c, v, f) in gt.items()}
    moved = {k: (c, transform_points(align, v), f) for k, (c, v, f) in objects.items()}
    cats = {"wall", "floor", "ceiling", "window", "door"}
    pred, ref = sample_objects(moved, cats, 0.02, 0), sample_objects(gt, cats, 0.02, 0)
    if not len(pred) or not len(ref):
        return None
    return fscore_at(pred, ref, 0.05)["fscore"]


def _rf(
    work: Path,
    seed: int,
    mount: str,
    quick: bool,
    bundle: Path,
    twin: Path,
    align: F64,
    gt_runs: dict[tuple[int, str], Path],
    carried: dict[str, tuple[str, float]],
) -> dict[str, Any]:
    """Ray-trace the same devices on the twin (moved onto the truth) and the ground truth,
    and on the truth's geometry with the twin's wall materials (``carried``: GT wall name ->
    ITU type, thickness [m]), which measures the materials alone.

    Receivers inside a closed object of either scene are dropped from both (as ``scenekit
    run`` does with ``devices.drop_inside``).
    """
    from scenekit.fidelity import compare_runs
    from scenekit.pipeline import points_inside
    from scenekit.rt.simulate import simulate

    sim = devices(seed, quick)
    gt_scene = work / f"gt{seed}"
    if not gt_scene.is_dir():
        assign(bundle / "ground_truth" / "scene", gt_scene, keep_source=True)
    aligned = work / f"ta{seed}_{mount}"
    _transform_scene(twin, aligned, align)
    pos = np.array(sim["receivers"][0]["positions_m"])
    bad = {i for d in (aligned, gt_scene) for i, _ in points_inside(d, pos)}
    sim["receivers"][0]["positions_m"] = [p for i, p in enumerate(pos.tolist()) if i not in bad]
    key = (seed, json.dumps(sim["receivers"][0]["positions_m"]))
    if key not in gt_runs:
        gt_runs[key] = work / f"gtrun{seed}_{mount}"
        simulate(gt_scene, sim, gt_runs[key], overwrite=True)
    simulate(aligned, sim, work / f"run{seed}_{mount}", overwrite=True)
    m = compare_runs(work / f"run{seed}_{mount}", gt_runs[key]).metrics
    # materials alone: the true geometry with the twin's wall materials
    mat_scene = work / f"gtm{seed}_{mount}"
    with_wall_materials(gt_scene, mat_scene, carried)
    simulate(mat_scene, sim, work / f"runm{seed}_{mount}", overwrite=True)
    mm = compare_runs(work / f"runm{seed}_{mount}", gt_runs[key]).metrics
    # the metric's own floor: the truth against itself, traced with another solver seed
    noise_key = (seed, f"noise{key[1]}")
    if noise_key not in gt_runs:
        gt_runs[noise_key] = work / f"gtnoise{seed}_{mount}"
        other = {**sim, "solver": {**sim["solver"], "seed": 2}}
        simulate(gt_scene, other, gt_runs[noise_key], overwrite=True)
    noise = compare_runs(gt_runs[noise_key], gt_runs[key]).metrics
    # and its geometric floor: the truth against itself with every wall moved by a few mm
    # (a twin that good cannot do better where a link hangs on one path's shadow boundary)
    floor_key = (seed, f"floor{key[1]}")
    if floor_key not in gt_runs:
        jittered = work / f"gtj{seed}"
        if not jittered.is_dir():
            _jittered_scene(gt_scene, jittered, JITTER_M, seed)
        gt_runs[floor_key] = work / f"gtjrun{seed}_{mount}"
        simulate(jittered, sim, gt_runs[floor_key], overwrite=True)
    floor = compare_runs(gt_runs[floor_key], gt_runs[key]).metrics
    return {
        "pg_rmse_db": m["path_gain_db"]["rmse"],
        "pg_median_abs_db": m["path_gain_db"]["median_abs"],
        "pg_noise_db": noise["path_gain_db"]["rmse"],
        "pg_floor_db": floor["path_gain_db"]["rmse"],
        "pg_rmse_materials_db": mm["path_gain_db"]["rmse"],
        "top1": m.get("beams", {}).get("top1"),
        "receivers": len(sim["receivers"][0]["positions_m"]),
        "receivers_dropped": len(bad),
    }


def with_wall_materials(src: Path, dest: Path, materials: dict[str, tuple[str, float]]) -> None:
    """A copy of scene dir ``src`` whose named walls get (ITU type, thickness [m]) (also
    used by bench/materials.py)."""
    from scenekit.scene.scenedir import mesh_sources, read_scene_dir, write_scene_dir

    scene = read_scene_dir(src)
    objs = []
    for obj in scene.objects:
        if obj.name in materials and obj.material is not None:
            itu, t = materials[obj.name]
            mat = obj.material.model_copy(update={"itu_type": itu, "thickness_m": t})
            obj = obj.model_copy(update={"material": mat, "material_name": None})
        objs.append(obj)
    new = scene.model_copy(update={"objects": tuple(objs)})
    write_scene_dir(new, mesh_sources(new, src), dest, overwrite=True)


def _moved_scene(src: Path, dest: Path, move: Callable[[SceneObject, F64], F64]) -> None:
    """A copy of scene dir ``src`` with each object's mesh vertices (N,3) [m] ``move``d."""
    from scenekit.scene.mesh_io import read_mesh
    from scenekit.scene.scenedir import read_scene_dir, write_scene_dir

    scene = read_scene_dir(src)
    meshes: dict[str, tuple[Any, Any]] = {}
    for obj in scene.objects:
        v, f = read_mesh(src / obj.mesh)
        meshes[obj.name] = (move(obj, v.astype(np.float64)).astype(np.float32), f)
    write_scene_dir(scene, meshes, dest, overwrite=True)


def _transform_scene(src: Path, dest: Path, t: F64) -> None:
    """A copy of scene dir ``src`` with every mesh moved by the 4x4 ``t``."""
    _moved_scene(src, dest, lambda _obj, v: v @ t[:3, :3].T + t[:3, 3])


JITTER_M = 0.005
"""Standard deviation of the wall moves of the geometric floor [m]."""


def _jittered_scene(src: Path, dest: Path, sigma_m: float, seed: int) -> None:
    """A copy of scene dir ``src`` with each wall, window and door moved along its normal and
    each other object (but floor and ceiling) sideways, by N(0, ``sigma_m``) [m] (seeded)."""
    rng = np.random.default_rng(seed)

    def jitter(obj: SceneObject, v: F64) -> F64:
        move = np.zeros(3)
        if obj.category in ("wall", "window", "door"):
            xy = v[:, :2] - v[:, :2].mean(axis=0)
            _, vec = np.linalg.eigh(xy.T @ xy)
            move[:2] = vec[:, 0] * rng.normal(0.0, sigma_m)  # least spread: the normal
        elif obj.category not in ("floor", "ceiling"):
            move[:2] = rng.normal(0.0, sigma_m, 2)
        return v + move

    _moved_scene(src, dest, jitter)


EVIDENCE_KEYS = ("intensity_rel", "thickness_m", "both_faces", "thickness_from", "exterior")


def thickness_errors(evidence: list[dict[str, Any]], both_faces: bool = True) -> F64:
    """(|twin - true| thickness [cm], area [m^2], from reveals 0/1) (K, 3) of the matched
    walls seen from both sides (or, ``both_faces`` False, from one side only: their
    thickness from their reveals or the default) (``wall_evidence`` entries of
    :func:`one_run`)."""
    rows = [
        (
            100 * abs(e["thickness_m"] - e["truth_thickness_m"]),
            e["area_m2"],
            float(e.get("thickness_from") == "reveals"),
        )
        for e in evidence
        if bool(e.get("both_faces")) is both_faces
        and e.get("thickness_m")
        and e.get("truth_thickness_m")
    ]
    return np.array(rows, dtype=np.float64).reshape(-1, 3)


def material_tables(rows: list[dict[str, Any]]) -> str:
    """Wall area [m^2] true x assigned material over every run, and the intensity calibration.

    The calibration: per true material, the median (10th-90th percentile) of the walls'
    relative LiDAR intensity, and how well one threshold (midway between the two medians)
    alone would tell plasterboard from concrete, by wall area.
    """
    conf: dict[str, dict[str, float]] = {}
    for r in rows:
        for truth, got in (r.get("wall_confusion") or {}).items():
            for mat, area in got.items():
                conf.setdefault(truth, {}).setdefault(mat, 0.0)
                conf[truth][mat] += area
    if not conf:
        return "no matched walls"
    cols = sorted({m for got in conf.values() for m in got})
    lines = ["wall area [m^2], true (rows) x assigned (columns):"]
    lines.append(f"{'':14s}" + "".join(f"{c:>14s}" for c in cols) + f"{'agree':>8s}")
    for truth in sorted(conf):
        tot = sum(conf[truth].values())
        cells = "".join(f"{conf[truth].get(c, 0.0):14.1f}" for c in cols)
        lines.append(f"{truth:14s}{cells}{conf[truth].get(truth, 0.0) / tot:8.1%}")
    evidence = [e for r in rows for e in r.get("wall_evidence", [])]
    both = thickness_errors(evidence)
    if len(both):
        err, area = both[:, 0], both[:, 1]
        p50, p90 = np.percentile(err, [50, 90])
        lines.append(
            f"thickness of the walls seen from both sides: |error| {p50:.1f} cm median, "
            f"{p90:.1f} cm p90 ({len(both)} walls); within 2 cm: "
            f"{area[err <= 2].sum() / area.sum():.1%} of their area"
        )
    one = thickness_errors(evidence, both_faces=False)
    if len(one):
        err, area, rev = one[:, 0], one[:, 1], one[:, 2] > 0
        p50, p90 = np.percentile(err, [50, 90])
        lines.append(
            f"thickness of the walls seen from one side: |error| {p50:.1f} cm median, "
            f"{p90:.1f} cm p90 ({len(one)} walls, {int(rev.sum())} from their reveals); "
            f"within 3 cm: {area[err <= 3].sum() / area.sum():.1%} of their area"
        )
    ev = [e for r in rows for e in r.get("wall_evidence", []) if e.get("intensity_rel") is not None]
    med: dict[str, float] = {}
    lines.append("relative LiDAR intensity by true material: median [p10, p90] (walls, m^2)")
    for truth in sorted({e["truth"] for e in ev}):
        vals = np.array([e["intensity_rel"] for e in ev if e["truth"] == truth])
        area = sum(e["area_m2"] for e in ev if e["truth"] == truth)
        p10, p50, p90 = np.percentile(vals, [10, 50, 90])
        med[truth] = float(p50)
        lines.append(
            f"  {truth:14s} {p50:5.2f} [{p10:4.2f}, {p90:4.2f}]  ({len(vals)} walls, {area:.0f})"
        )
    if {"plasterboard", "concrete"} <= set(med):
        tau = 0.5 * (med["plasterboard"] + med["concrete"])
        two = [e for e in ev if e["truth"] in ("plasterboard", "concrete")]
        bright = med["plasterboard"] > med["concrete"]
        ok = sum(
            e["area_m2"]
            for e in two
            if ((e["intensity_rel"] > tau) == bright) == (e["truth"] == "plasterboard")
        )
        total = sum(e["area_m2"] for e in two)
        lines.append(f"  intensity alone (threshold {tau:.2f}): {ok / total:.1%} of the wall area")
    return "\n".join(lines)


def summary(rows: list[dict[str, Any]]) -> str:
    """The distribution table (median, p10, p90, n) of every metric."""
    lines = [f"{'metric':32s} {'median':>9s} {'p10':>9s} {'p90':>9s} {'n':>4s}"]
    for key, label in METRICS:
        vals = np.array([r[key] for r in rows if r.get(key) is not None], dtype=np.float64)
        if not len(vals):
            lines.append(f"{label:32s} {'-':>9s} {'-':>9s} {'-':>9s} {0:4d}")
            continue
        p10, med, p90 = np.percentile(vals, [10, 50, 90])
        lines.append(f"{label:32s} {med:9.3f} {p10:9.3f} {p90:9.3f} {len(vals):4d}")
    # the runs RC011 warns about (the access point over the twin's ceiling) and the others
    for flag, label in ((True, "path-gain RMSE, RC011 warns"), (False, "path-gain RMSE, no RC011")):
        pg = [r["pg_rmse_db"] for r in rows if r.get("rc011") is flag and "pg_rmse_db" in r]
        if pg:
            p10, med, p90 = np.percentile(np.array(pg, dtype=np.float64), [10, 50, 90])
            lines.append(f"{label:32s} {med:9.3f} {p10:9.3f} {p90:9.3f} {len(pg):4d}")
    return "\n".join(lines)


def real_bundles(work: Path) -> list[Path]:
    """Bundles of the real scans in ``../shared/data/real`` (absent folder: none)."""
    from scenekit.scan.bundle import Extrinsics, PoseSeries, Scan, read_cloud, write_bundle

    out: list[Path] = []
    koide = REAL / "koide3_small_gicp"
    if koide.is_dir():
        scans = [
            (float(i), read_cloud(koide / f"{n}.ply")) for i, n in enumerate(("target", "source"))
        ]
        path = work / "real_koide3_small_gicp"
        write_bundle(path, scans, None, overwrite=True, generator="bench/generalise.py")
        out.append(path)
    office = REAL / "pcl_office"
    if office.is_dir():
        from scenekit.o3d import import_open3d

        o3d = import_open3d()
        for name in ("office1", "five_people"):
            cloud = o3d.io.read_point_cloud(str(office / f"{name}.pcd"), remove_nan_points=True)
            pts = np.asarray(cloud.points, dtype=np.float32)
            # camera frame (x right, y down, z forward) -> base (x forward, y left, z up)
            q = (0.5, -0.5, 0.5, -0.5)
            path = work / f"real_pcl_{name}"
            write_bundle(
                path,
                [(0.0, Scan(points=pts))],
                PoseSeries(
                    t=np.array([0.0]),
                    xyz=np.array([[0.0, 0.0, 1.2]]),
                    quat_xyzw=np.array([[0.0, 0.0, 0.0, 1.0]]),
                ),
                lidar_to_base=Extrinsics(rotation_xyzw=q),
                overwrite=True,
                capture="terrestrial_scanner",
                generator="bench/generalise.py",
            )
            out.append(path)
    return out


def real_report(bundle: Path, work: Path) -> list[str]:
    """Plausibility lines of one real bundle's reconstruction (or its one-line error)."""
    from scenekit.scan.reconstruct import reconstruct

    try:
        res = reconstruct(bundle, work / f"scene_{bundle.name}", report=True, overwrite=True)
    except ScenekitError as exc:
        return [f"error: {exc}"]
    walls = sum(1 for c, _, _ in res.structure.objects.values() if c == "wall")
    furn = sum(1 for c, _, _ in res.structure.objects.values() if c == "furniture")
    head = f"{res.report['points_in']} points, {walls} walls, {furn} furniture"
    return [head] + [f.line() for f in res.plausibility] or [head, "no findings"]


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print the per-run rows and the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bundles", nargs="*", type=Path, help="real bundles to check as well")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--mounts", default="level,tilted")
    ap.add_argument("--quick", action="store_true", help="fewer rays and RT samples")
    ap.add_argument(
        "--rays",
        type=int,
        default=None,
        help="rays per source for every trace (default 3e5 with --quick, else 1e6)",
    )
    ap.add_argument("--no-rf", action="store_true", help="skip the ray tracing")
    ap.add_argument(
        "--no-device-ceilings",
        action="store_true",
        help="reconstruct without the access point's position (devices.ceilings_over_"
        "transmitters = false): inferred ceilings may then lie under it (RC011)",
    )
    ap.add_argument("--no-real", action="store_true", help="skip ../shared/data/real")
    ap.add_argument("--keep", type=Path, default=None)
    ap.add_argument(
        "--doors-closed",
        action="store_true",
        help="fill the doorways the scan saw open with door leaves (structure.doors_closed, "
        "scenekit's default); without it the twin keeps them open, as the truth has them",
    )
    args = ap.parse_args(argv)
    global RAYS, DEVICE_CEILINGS
    RAYS = args.rays
    DEVICE_CEILINGS = not args.no_device_ceilings
    # the door state is the scenario's, not the reconstruction's to guess: the varied truth
    # has its doorways open (the tour walks through them), so the twin models them open
    cfg = ReconstructConfig(structure=StructureConfig(doors_closed=args.doors_closed))
    work = Path(tempfile.mkdtemp(prefix="scenekit-generalise-")) if args.keep is None else args.keep
    work.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    rows: list[dict[str, Any]] = []
    gt_runs: dict[tuple[int, str], Path] = {}
    try:
        for seed in range(args.seeds):
            for mount in args.mounts.split(","):
                row = one_run(work, seed, mount, args.quick, not args.no_rf, gt_runs, cfg)
                rows.append(row)
                brief = {
                    k: v for k, v in row.items() if k not in ("wall_evidence", "carried_materials")
                }
                print(json.dumps(brief, default=str), flush=True)
        print()
        print(summary(rows))
        print()
        print(material_tables(rows))
        real = [] if args.no_real else real_bundles(work)
        for bundle in [*real, *args.bundles]:
            print(f"\nreal: {bundle.name}")
            for line in real_report(bundle, work):
                print(f"  {line}")
        print(f"\n{len(rows)} runs in {time.perf_counter() - t_start:.0f} s", flush=True)
    finally:
        if args.keep is None:
            shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
