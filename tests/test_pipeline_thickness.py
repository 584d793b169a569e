"""``scenekit run`` keeps the wall thicknesses the reconstruction measured (issue: run threw them away)."""

from __future__ import annotations

import json
from pathlib import Path
from types import ModuleType

from scenekit.pipeline import run
from scenekit.scan.simulate import SimConfig, simulate_bundle
from scenekit.scene.scenedir import read_scene_dir

from .test_pipeline_support import tiny_config

# Two rooms: the corridor wall is 0.12 m, the partition between the rooms 0.08 m; both are
# seen from both sides on the tour, so both are measured. Exterior walls (0.2 m) are seen from
# inside only: they keep the rule's default 0.2 m, or their windows' jambs a little deeper.
CONFIG = tiny_config(
    fidelity={"enabled": False},
    report={"enabled": False},
)
CONFIG["simulate"] = {
    **CONFIG["simulate"],
    "receivers": [{"kind": "points", "name": "ue", "positions_m": [[2.0, 4.0, 1.5]]}],
    "radio_maps": [],
}


def test_run_keeps_measured_thicknesses(tmp_path: Path, rt: ModuleType) -> None:
    bundle = tmp_path / "bundle"
    simulate_bundle(bundle, SimConfig(rooms=2, seed=3, furniture=False, partition_m=0.08))
    out = tmp_path / "run"
    run(bundle, CONFIG, out)

    measured = {
        o.name: o.evidence.thickness_m
        for o in read_scene_dir(out / "reconstruct").objects
        if o.evidence is not None and o.evidence.both_faces
    }
    assert measured and all(t is not None for t in measured.values())
    values = sorted(t for t in measured.values() if t is not None)
    assert abs(values[0] - 0.08) < 0.02 and abs(values[-1] - 0.12) < 0.02, measured

    reveals = {
        o.name: o.evidence.thickness_m
        for o in read_scene_dir(out / "reconstruct").objects
        if o.evidence is not None and o.evidence.thickness_from == "reveals"
    }
    twin = read_scene_dir(out / "twin")
    scene = rt.load_scene(str(out / "twin" / "scene.xml"), merge_shapes=False)
    for obj in twin.objects:
        simulated = float(scene.objects[obj.name].radio_material.thickness[0])
        if obj.name in measured:
            assert abs(simulated - measured[obj.name]) < 1e-3, (obj.name, simulated)
            assert (
                obj.provenance is not None and "measured from both faces" in obj.provenance.detail
            )
        elif obj.name in reveals:  # a lower bound over the default, and near the truth
            assert abs(simulated - (reveals[obj.name] or 0.0)) < 1e-3, (obj.name, simulated)
            assert 0.2 < simulated < 0.225, (obj.name, simulated)
            assert obj.provenance is not None and "reveals" in obj.provenance.detail
        elif obj.category == "wall":
            assert abs(simulated - 0.2) < 1e-6, (obj.name, simulated)  # the rule's default
    doc = json.loads((out / "twin" / "scene.json").read_text())
    assert {o["name"] for o in doc["objects"] if o.get("evidence")} >= set(measured)


def test_user_rule_thickness_beats_the_measurement(tmp_path: Path) -> None:
    from scenekit.materials.assign import assign_materials
    from scenekit.materials.itu import load_itu_table
    from scenekit.materials.rules import load_naming_rules
    from scenekit.scene.model import Evidence, Scene, SceneObject

    rules_file = tmp_path / "site.toml"
    rules_file.write_text(
        'version = 1\n[[rule]]\nid = "site-walls"\ncategory = "wall"\nmaterials = ["plasterboard"]\n'
        'thickness_m = 0.15\ndescription = "site walls"\npatterns = ["^wall_"]\n'
    )
    table = load_itu_table()
    scene = Scene(
        objects=(
            SceneObject(
                name="wall_000",
                mesh="meshes/wall_000.ply",
                evidence=Evidence(thickness_m=0.1, both_faces=True),
            ),
            SceneObject(
                name="wall_001",
                mesh="meshes/wall_001.ply",
                evidence=Evidence(thickness_m=0.1, both_faces=False),
            ),
        )
    )
    default = assign_materials(scene, load_naming_rules(table=table), table, 3.5e9).scene
    assert [o.material.thickness_m for o in default.objects if o.material] == [0.1, 0.2]
    user = assign_materials(scene, load_naming_rules([rules_file], table=table), table, 3.5e9).scene
    w0 = user.object("wall_000")
    assert w0.material is not None and w0.material.thickness_m == 0.15
    assert w0.provenance is not None and "overrides the measured 0.100 m" in w0.provenance.detail
