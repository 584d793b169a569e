"""Scenes a sweep builds: an OpenStreetMap extract (transmitters sampled on the ground,
never inside a building; not rebuilt on ``--resume``) and a scan bundle through
``scenekit run`` (transmitters on the twin's ceiling)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import scenekit

from ..osm.mapdata import ORIGIN, MapWriter, rect

SIM = """
frequency_hz = 3.5e9
[[transmitters]]
name = "ap"
position_m = [0.0, 0.0, 3.0]
{extra}
[[receivers]]
kind = "grid"
center_m = {center}
size_m = [2.0, 2.0]
spacing_m = [2.0, 2.0]
[solver]
max_depth = 1
samples_per_src = 10000
[beams]
codebook = "none"
[output]
images = false
"""

BUILDINGS = ((-15.0, -5.0), (5.0, -5.0))
"""South-west corners [m] of two 10 x 10 m, 8 m tall buildings."""


def _osm_map(path: Path) -> Path:
    m = MapWriter()
    for i, (x, y) in enumerate(BUILDINGS):
        m.way(100 + i, rect(x, y, 10, 10), {"building": "yes", "height": "8"})
    return m.write(path)


def test_an_osm_scene_is_built_once_and_sampled_outside_buildings(tmp_path: Path) -> None:
    _osm_map(tmp_path / "town.osm")
    s, w = ORIGIN.to_geodetic(-30, -30)
    n, e = ORIGIN.to_geodetic(30, 30)
    (tmp_path / "sim.toml").write_text(SIM.format(extra="", center="[0.0, 18.0, 1.5]"))
    (tmp_path / "sweep.toml").write_text(
        f"""
seed = 3
[[scenes]]
name = "town"
kind = "osm"
path = "town.osm"
bbox_deg = [{s!r}, {w!r}, {n!r}, {e!r}]
roads = "none"
[[placements]]
name = "street"
kind = "sampled"
surface = "ground"
count = 3
offset_m = 2.0
[[configs]]
name = "base"
path = "sim.toml"
""",
        encoding="utf-8",
    )
    out = tmp_path / "out"
    res = scenekit.sweep(tmp_path / "sweep.toml", out, jobs=2)
    assert res.cells_complete == 3 and not res.failures, res.failures
    with open(out / "placements.csv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 3
    for r in rows:
        x, y, z = float(r["x_m"]), float(r["y_m"]), float(r["z_m"])
        assert abs(z - 2.0) < 1e-3 and -40 <= x <= 40 and -40 <= y <= 40
        for bx, by in BUILDINGS:
            assert not (bx <= x <= bx + 10 and by <= y <= by + 10), (x, y)
    scene_json = out / "scenes/town/scene.json"
    built_at = scene_json.stat().st_mtime_ns
    again = scenekit.sweep(tmp_path / "sweep.toml", out, jobs=1, resume=True)
    assert again.cells_reused == 3 and again.shards_computed == 0
    assert scene_json.stat().st_mtime_ns == built_at  # not rebuilt


PIPELINE = """
[simulate]
frequency_hz = 3.5e9
[[simulate.transmitters]]
name = "ap"
position_m = [2.0, 1.0, 2.3]
[[simulate.receivers]]
kind = "points"
positions_m = [[2.0, 3.5, 1.5]]
[simulate.solver]
max_depth = 1
samples_per_src = 10000
[simulate.output]
images = false
[fidelity]
enabled = false
[report]
enabled = false
"""


def test_a_bundle_goes_through_run_and_its_twin_is_swept(tmp_path: Path) -> None:
    from scenekit.scan.simulate import SimConfig, simulate_bundle

    simulate_bundle(tmp_path / "bundle", SimConfig(rooms=1, seed=3, furniture=False))
    (tmp_path / "pipeline.toml").write_text(PIPELINE, encoding="utf-8")
    extra = "look_at_m = [2.0, 6.0, 1.2]"
    (tmp_path / "sim.toml").write_text(SIM.format(extra=extra, center="[2.0, 3.5, 1.5]"))
    (tmp_path / "sweep.toml").write_text(
        """
[[scenes]]
name = "lab"
kind = "bundle"
path = "bundle"
pipeline = "pipeline.toml"
[[placements]]
name = "ceiling"
kind = "sampled"
surface = "ceiling"
count = 1
offset_m = 0.4
[[configs]]
name = "base"
path = "sim.toml"
""",
        encoding="utf-8",
    )
    out = tmp_path / "out"
    res = scenekit.sweep(tmp_path / "sweep.toml", out, jobs=2)
    assert res.cells_complete == 1 and not res.failures, res.failures
    assert (out / "scenes/lab/twin/scene.json").is_file()
    run_json = json.loads((out / "runs/lab/base/ceiling-000/run.json").read_text())
    assert run_json["n_receivers"] == 4
    ceilings = [
        o
        for o in json.loads((out / "scenes/lab/twin/scene.json").read_text())["objects"]
        if o.get("category") == "ceiling"
    ]
    assert ceilings
    with open(out / "sweep_manifest.csv", encoding="utf-8") as fh:
        (row,) = list(csv.DictReader(fh))
    assert 1.5 < float(row["tx_z_m"]) < 3.5  # 0.4 m under the reconstructed ceiling
