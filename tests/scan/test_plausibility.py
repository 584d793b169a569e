"""A level LiDAR that never sees the ceiling, and the plausibility gate every twin passes."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from scenekit.errors import ConfigError, PlausibilityError
from scenekit.scan.config import PlausibilityConfig
from scenekit.scan.plausibility import CHECKS, check_structure
from scenekit.scan.reconstruct import ReconstructResult, reconstruct
from scenekit.scan.simulate import SimConfig, simulate_bundle
from scenekit.scene.mesh_io import read_mesh
from scenekit.scene.scenedir import read_scene_dir

from ..test_pipeline_support import tiny_config

# The seed deployments' mount: a 16-beam LiDAR, +-15 deg, level, 0.6 m above the floor
# (base 0.45 m + mount 0.15 m). In a 4 x 5 m room its top ring reaches the 2.6 m ceiling only
# 7.5 m away, so it never does: the ceiling must be inferred, never put at a table top.
LEVEL = SimConfig(
    rooms=1,
    seed=3,
    beams=16,
    fov_up_deg=15.0,
    fov_down_deg=-15.0,
    lidar_mount=(0.1, 0.0, 0.15),
    scan_rate_hz=1.0,
)
TRUE_CEILING_M = 2.6


@pytest.fixture(scope="module")
def level_bundle(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("level") / "bundle"
    simulate_bundle(out, LEVEL)
    return out


@pytest.fixture(scope="module")
def level_scene(
    level_bundle: Path, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, ReconstructResult]:
    out = tmp_path_factory.mktemp("level") / "scene"
    return out, reconstruct(level_bundle, out, report=True)


def test_unobserved_ceiling_is_inferred_and_marked(
    level_scene: tuple[Path, ReconstructResult],
) -> None:
    out, result = level_scene
    s = result.structure
    assert s.sensor_z is not None and abs(s.sensor_z - 0.6) < 0.05
    assert s.ceiling_inferred is not None and "no ceiling plane seen" in s.ceiling_inferred
    # never below the sensor or the walls' observed tops; within 30 cm of the truth
    assert s.wall_top_z is not None and s.ceiling_z >= s.wall_top_z
    assert s.ceiling_z >= s.sensor_z + 0.3
    assert abs(s.ceiling_z - TRUE_CEILING_M) <= 0.3, s.ceiling_z
    codes = {f.code: f.level for f in result.plausibility}
    assert codes == {"RC003": "warning"}, result.plausibility
    report = json.loads((out / "report.json").read_text())
    assert report["ceiling_inferred"] == s.ceiling_inferred
    assert [f["code"] for f in report["plausibility"]] == ["RC003"]
    # scene.json marks the ceiling as inferred, in its evidence and its provenance
    scene = read_scene_dir(out)
    ceiling = next(o for o in scene.objects if o.category == "ceiling")
    assert ceiling.evidence is not None and ceiling.evidence.inferred == s.ceiling_inferred
    assert ceiling.provenance is not None and "geometry inferred" in ceiling.provenance.detail


def test_walls_reach_the_inferred_ceiling(level_scene: tuple[Path, ReconstructResult]) -> None:
    out, result = level_scene
    walls = [o for o in read_scene_dir(out).objects if o.category == "wall"]
    assert len(walls) >= 4  # the four sides of the room, at least
    for obj in walls:
        v, _ = read_mesh(out / obj.mesh)
        assert abs(float(v[:, 2].max()) - result.structure.ceiling_z) < 1e-3, obj.name


def test_default_mount_sees_its_ceiling(small_scene: tuple[Path, ReconstructResult]) -> None:
    _, result = small_scene
    assert result.structure.ceiling_inferred is None
    assert result.plausibility == []


def test_rooms_whose_ceiling_was_not_seen_are_named(
    small_scene: tuple[Path, ReconstructResult],
) -> None:
    """One room's ceiling seen, another's inferred (a level LiDAR in a tall corridor): the
    storey is not "observed", RC003 names the inferred rooms and their share of the floor."""
    from scenekit.scan.rooms import RoomModel

    _, result = small_scene
    path = result.alignment.sensor_poses()[:, :3, 3]
    seen = RoomModel(1, 30.0, 2.95, None, 0.6, 0.5, 2.8)
    guessed = RoomModel(2, 10.0, 2.70, "no ceiling plane seen over this room", 0.0, 0.5, 1.4)
    mixed = dataclasses.replace(
        result.structure,
        ceiling_inferred=None,
        rooms=[("ceiling_000", seen), ("ceiling_001", guessed)],
    )
    found = {
        f.code: f for f in check_structure(mixed, path, len(result.cloud), PlausibilityConfig())
    }
    assert found["RC003"].level == "warning"
    assert found["RC003"].message == (
        "no ceiling plane seen over 1 of 2 rooms (10 of 40 m^2): ceiling_001 at 2.70 m, "
        "from their wall tops, the transmitters under them or storey_height_prior_m"
    )
    every = dataclasses.replace(mixed, rooms=[("ceiling_000", seen)])
    assert "RC003" not in {
        f.code for f in check_structure(every, path, len(result.cloud), PlausibilityConfig())
    }


def test_gate_flags_an_implausible_twin(small_scene: tuple[Path, ReconstructResult]) -> None:
    """The old failure: a ceiling at table height over a 0.9 m sensor, then a wall-less twin."""
    _, result = small_scene
    path = result.alignment.sensor_poses()[:, :3, 3]
    n = len(result.cloud)
    low = dataclasses.replace(result.structure, ceiling_z=0.7)
    found = {f.code: f for f in check_structure(low, path, n, PlausibilityConfig())}
    assert found["RC001"].level == "error" and "ceiling at 0.70 m" in found["RC001"].message
    assert found["RC002"].level == "error"
    assert found["RC009"].level == "warning"
    bare = dataclasses.replace(result.structure, walls=[])
    assert [f.code for f in check_structure(bare, path, n, PlausibilityConfig())] == ["RC004"]
    # the sensor path far outside the floor: walls or floor extent missing
    away = path + np.array([30.0, 0.0, 0.0])
    assert "RC005" in {
        f.code for f in check_structure(result.structure, away, n, PlausibilityConfig())
    }
    # configured like lint rules
    quiet = PlausibilityConfig(ignore=["RC002", "RC009"], level={"RC001": "warning"})
    assert [(f.code, f.level) for f in check_structure(low, path, n, quiet)] == [
        ("RC001", "warning")
    ]


def test_unknown_check_code_is_a_config_error(tmp_path: Path) -> None:
    from scenekit.scan.config import load_config

    cfg = tmp_path / "c.toml"
    cfg.write_text('[plausibility]\nignore = ["RC999"]\n')
    with pytest.raises(ConfigError, match=r"unknown check 'RC999' \(known: RC001"):
        load_config(cfg)
    assert set(CHECKS) >= {"RC001", "RC002", "RC003", "RC004", "RC005"}


def test_run_stops_before_simulating_an_implausible_twin(
    level_bundle: Path, tmp_path: Path
) -> None:
    from scenekit.pipeline import run

    cfg = tiny_config(
        reconstruct={"plausibility": {"level": {"RC003": "error"}}},
        fidelity={"enabled": False},
    )
    out = tmp_path / "run"
    with pytest.raises(PlausibilityError, match=r"RC003 ceiling inferred, not observed") as info:
        run(level_bundle, cfg, out)
    assert [f["code"] for f in info.value.findings] == ["RC003"]
    assert (out / "reconstruct" / "report.json").is_file()
    assert not (out / "dataset").exists() and not (out / "twin").exists()


def test_transmitter_over_an_inferred_ceiling(level_bundle: Path, tmp_path: Path) -> None:
    """An access point hung at 2.9 m, over the level scan's ceiling inferred at 2.69 m (truth
    2.6 m), with the transmitters kept out of reconstruct: the twin would have it radiating
    from above the room. RC011 says so; at level error it stops the run before simulating."""
    import copy

    from scenekit.pipeline import run
    from scenekit.pipeline.devices import transmitters_over_ceilings
    from scenekit.rt.config import SimulationConfig

    sim = copy.deepcopy(tiny_config()["simulate"])
    sim["transmitters"][0]["position_m"] = [2.0, 1.0, 2.9]
    cfg = tiny_config(
        simulate=sim,
        reconstruct={"plausibility": {"level": {"RC011": "error"}}},
        devices={"ceilings_over_transmitters": False},  # the ceiling stays under the AP
        fidelity={"enabled": False},
    )
    out = tmp_path / "run"
    with pytest.raises(PlausibilityError, match=r'RC011 .*"ap" at 2.90 m is at or above') as info:
        run(level_bundle, cfg, out)
    assert "inferred: no ceiling plane seen" in info.value.findings[0]["message"]
    assert not (out / "dataset").exists()
    # under the ceiling (the tiny config's 2.3 m) nothing is said
    low = SimulationConfig.model_validate(tiny_config()["simulate"])
    assert transmitters_over_ceilings(out / "twin", low) == []


def test_a_transmitter_raises_the_inferred_ceiling_over_it(
    level_bundle: Path, level_scene: tuple[Path, ReconstructResult], tmp_path: Path
) -> None:
    """The level scan never sees its ceiling (inferred at 2.70 m). An access point the user
    hung at 2.9 m is evidence it is higher: the inferred ceiling of the room holding it
    clears it by device_clearance_m (3.2 m), the walls beside it reach it, and the why says
    so; the plan's other room (behind the free-standing shelf), seen by nobody, takes the
    storey's height from it. A device outside the building or on another storey says
    nothing; one under an atrium's ceiling (over STOREY_MAX_M) raises its own room only."""
    from scenekit.pipeline.devices import height_over
    from scenekit.scan.config import ReconstructConfig, StructureConfig

    _, plain = level_scene
    assert plain.structure.ceiling_z < 2.8 and len(plain.structure.rooms) == 1

    def ceilings(devices: tuple[tuple[float, float, float], ...], out: Path) -> list[Any]:
        cfg = ReconstructConfig(structure=StructureConfig(mounted_devices_m=devices))
        res = reconstruct(level_bundle, out, cfg)
        assert [(w.u0, w.u1, len(w.openings)) for w in res.structure.walls] == [
            (w.u0, w.u1, len(w.openings)) for w in plain.structure.walls
        ]  # only the ceilings move
        found = []
        for o in read_scene_dir(out).objects:
            if o.category == "ceiling":
                v, f = read_mesh(out / o.mesh)
                z = height_over(v.astype(np.float64)[f], np.array([2.0, 1.0]))
                found.append((z, float(v[:, 2].max()), o.evidence.inferred if o.evidence else ""))
        return found

    out = tmp_path / "scene"
    got = ceilings(((2.0, 1.0, 2.9), (40.0, 40.0, 3.5), (2.0, 1.5, 14.0)), out)
    assert len(got) == 1  # both rooms at 3.2 m: one ceiling, as the storey is one height
    z, top, why = got[0]
    assert z == pytest.approx(3.2, abs=1e-4) and top == pytest.approx(3.2, abs=1e-4)
    assert "a transmitter at 2.90 m" in (why or "")
    tops = [
        read_mesh(out / o.mesh)[0][:, 2].max()
        for o in read_scene_dir(out).objects
        if o.category == "wall"
    ]
    assert min(tops) == pytest.approx(3.2, abs=1e-3)
    # an access point at 4.5 m: its room is an atrium's height, the other room keeps 2.70 m
    atrium = ceilings(((2.0, 1.0, 4.5),), tmp_path / "atrium")
    over = [(z, w) for z, _, w in atrium if z is not None]
    assert [z for z, _ in over] == [pytest.approx(4.8, abs=1e-4)]
    assert sorted(round(t, 2) for _, t, _ in atrium) == [round(plain.structure.ceiling_z, 2), 4.8]


def test_cli_reconstruct_device_option(level_bundle: Path, tmp_path: Path) -> None:
    """``--device X,Y,Z`` is a mounted device; a malformed one is a usage error naming it,
    before anything is written."""
    from typer.testing import CliRunner

    from scenekit.cli.main import app

    out = tmp_path / "scene"
    for bad in ("2,1", "2,1,nan", "a,b,c"):
        res = CliRunner().invoke(
            app, ["reconstruct", str(level_bundle), "-o", str(out), "--device", bad]
        )
        assert res.exit_code == 2 and "is not a position" in res.output, res.output
        assert not out.exists()
    res = CliRunner().invoke(
        app, ["reconstruct", str(level_bundle), "-o", str(out), "--device", "2,1,2.9"]
    )
    assert res.exit_code == 0, res.output
    why = [o.evidence.inferred for o in read_scene_dir(out).objects if o.evidence]
    assert any("a transmitter at 2.90 m" in (w or "") for w in why)


def test_run_hands_its_transmitters_to_reconstruct() -> None:
    """`scenekit run` adds the simulate transmitters to the mounted devices (once, after the
    user's own); devices.ceilings_over_transmitters = false keeps them out."""
    from scenekit.pipeline.config import PipelineConfig
    from scenekit.pipeline.devices import reconstruct_config

    cfg = PipelineConfig.model_validate(
        tiny_config(reconstruct={"structure": {"mounted_devices_m": [[1.0, 1.0, 2.5]]}})
    )
    tx = tuple(float(x) for x in cfg.simulate.transmitters[0].position_m)
    assert reconstruct_config(cfg).structure.mounted_devices_m == ((1.0, 1.0, 2.5), tx)
    again = cfg.model_copy(update={"reconstruct": reconstruct_config(cfg)})  # already there
    assert reconstruct_config(again).structure.mounted_devices_m == ((1.0, 1.0, 2.5), tx)
    off = PipelineConfig.model_validate(tiny_config(devices={"ceilings_over_transmitters": False}))
    assert reconstruct_config(off) == off.reconstruct


def test_cli_run_prints_the_check_and_exits_1(level_bundle: Path, tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from scenekit.cli.main import app

    cfg = tmp_path / "p.toml"
    cfg.write_text(
        '[reconstruct.plausibility]\nlevel = {RC003 = "error"}\n'
        "[simulate]\nfrequency_hz = 3.5e9\n"
        '[[simulate.transmitters]]\nname = "ap"\nposition_m = [2.0, 1.0, 2.3]\n'
        '[[simulate.receivers]]\nkind = "points"\npositions_m = [[2.0, 4.0, 1.5]]\n'
    )
    res = CliRunner().invoke(
        app, ["run", str(level_bundle), "-c", str(cfg), "-o", str(tmp_path / "o")]
    )
    assert res.exit_code == 1, res.output
    assert "RC003 ceiling inferred, not observed" in res.output
    assert "not simulated" in res.output


def test_level_mount_finds_doorways_and_windows(
    level_scene: tuple[Path, ReconstructResult],
) -> None:
    """The lintel is never seen: the doorway is a door of typical height, not a split wall.

    Measured (this bundle): windows 2/2 and doors 1/1 found, 2 of 3 within 10 cm at every
    corner; 7 walls for 5 (a free-standing shelf's faces); before doorway joining, the
    unseen-top door rule and shelf fronts, 0 doors and more split walls.
    """
    _, result = level_scene
    ev = result.report["evaluation"]
    counts = ev["object_counts"]
    assert counts["door"]["reconstructed"] == counts["door"]["ground_truth"] == 1
    assert counts["window"]["reconstructed"] == counts["window"]["ground_truth"] == 2
    assert counts["wall"]["reconstructed"] <= counts["wall"]["ground_truth"] + 2
    assert ev["openings"]["recall"] >= 0.6
    doors = [r for w in result.structure.walls for k, r in w.openings if k == "door"]
    assert len(doors) == 1 and abs(doors[0].z1 - 2.1) < 0.1  # door height, GT 2.1 m


def test_cli_reconstruct_prints_checks_and_exits_1_on_error(
    level_bundle: Path, tmp_path: Path
) -> None:
    from typer.testing import CliRunner

    from scenekit.cli.main import app

    cfg = tmp_path / "r.toml"
    cfg.write_text('[plausibility]\nlevel = {RC003 = "error"}\n')
    out = tmp_path / "scene"
    res = CliRunner().invoke(
        app, ["reconstruct", str(level_bundle), "-o", str(out), "--config", str(cfg)]
    )
    assert res.exit_code == 1, res.output
    text = " ".join(res.output.split())
    assert "error RC003 ceiling inferred, not observed" in text
    assert "failed the plausibility gate" in text
    assert (out / "scene.xml").is_file()  # the scene is written, so it can be inspected
