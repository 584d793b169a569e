"""``scenekit materials assign`` on a Blender-style export: rules, provenance, idempotence."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from types import ModuleType
from typing import Any

from typer.testing import CliRunner

from scenekit.cli.main import app

SAMPLE = Path(__file__).resolve().parent.parent / "samples" / "blender_office" / "scene.xml"
runner = CliRunner()


def _assign(*args: str) -> tuple[int, str]:
    result = runner.invoke(app, ["materials", "assign", *args])
    return result.exit_code, result.stderr


def _objects(folder: Path) -> dict[str, dict[str, Any]]:
    doc = json.loads((folder / "scene.json").read_text(encoding="utf-8"))
    return {o["name"]: o for o in doc["objects"]}


def test_assign_from_blender_export_loads_in_sionna(rt: ModuleType, tmp_path: Path) -> None:
    out = tmp_path / "office"
    code, err = _assign(str(SAMPLE), "-o", str(out), "--rules", str(tmp_path / "none.toml"))
    assert code == 2 and "none.toml" in err  # a missing rules file is a clear error
    assert not out.exists()

    code, err = _assign(str(SAMPLE), "-o", str(out), "-f", "3.5GHz")
    assert code == 2, err  # obj_17 matches no rule and has no material: refused, nothing written
    assert "obj_17" in err and not out.exists()

    rules = tmp_path / "site.toml"
    rules.write_text(
        'version = 1\n[[rule]]\nid = "site-cabinet"\npatterns = ["^obj_17$"]\n'
        'category = "furniture"\nmaterials = ["chipboard"]\nthickness_m = 0.02\n'
        'description = "the metal-free cabinet in room 2"\n',
        encoding="utf-8",
    )
    code, err = _assign(str(SAMPLE), "-o", str(out), "-f", "3.5GHz", "--rules", str(rules))
    assert code == 0, err
    objs = _objects(out)
    expect = {
        "Floor": ("floor", "concrete"),
        "Ceiling.001": ("ceiling", "ceiling_board"),
        "Wand_Nord": ("wall", "concrete"),
        "Wand_Süd": ("wall", "concrete"),
        "wall_east": ("wall", "concrete"),
        "墙_西": ("wall", "concrete"),
        "Fenster_links": ("window", "glass"),
        "Door.002": ("door", "wood"),
        "table_1": ("furniture", "wood"),
        "obj_17": ("furniture", "chipboard"),
    }
    got = {n: (o["category"], o["material"]["itu_type"]) for n, o in objs.items()}
    assert got == expect
    assert objs["obj_17"]["provenance"] == {
        "decided_by": "rule",
        "rule": "site-cabinet",
        "detail": objs["obj_17"]["provenance"]["detail"],
    }
    assert "site.toml" in objs["obj_17"]["provenance"]["detail"]
    assert objs["obj_17"]["material"]["thickness_m"] == 0.02

    lint = runner.invoke(app, ["lint", str(out), "--frequency", "3.5GHz"])
    assert lint.exit_code == 0, lint.stdout + lint.stderr  # what assign writes, lint calls clean

    scene = rt.load_scene(str(out / "scene.xml"), merge_shapes=False)
    assert sorted(scene.objects) == sorted(expect)
    for name, (_, itu_type) in expect.items():
        assert scene.objects[name].radio_material.itu_type == itu_type


def test_assign_is_idempotent_and_keeps_user_decisions(tmp_path: Path) -> None:
    first = tmp_path / "a"
    code, err = _assign(str(SAMPLE), "-o", str(first), "--rules", str(_cabinet_rules(tmp_path)))
    assert code == 0, err
    second = tmp_path / "b"
    code, err = _assign(str(first), "-o", str(second), "--rules", str(_cabinet_rules(tmp_path)))
    assert code == 0, err
    assert "0 assigned" in err
    for rel in ("scene.xml", "scene.json"):
        assert (first / rel).read_bytes() == (second / rel).read_bytes()

    # a person decided the window is plasterboard-backed film: rules must not undo that
    doc = json.loads((second / "scene.json").read_text(encoding="utf-8"))
    for obj in doc["objects"]:
        if obj["name"] == "Fenster_links":
            obj["material"]["itu_type"] = "plasterboard"
            obj["provenance"] = {"decided_by": "user", "detail": "site survey 2026-11"}
    (second / "scene.json").write_text(json.dumps(doc), encoding="utf-8")
    code, err = _assign(str(second), "-o", str(second), "--rules", str(_cabinet_rules(tmp_path)))
    assert code == 0, err
    assert "1 kept" in err
    assert _objects(second)["Fenster_links"]["material"]["itu_type"] == "plasterboard"
    code, err = _assign(
        str(second), "-o", str(second), "--force", "--rules", str(_cabinet_rules(tmp_path))
    )
    assert code == 0, err
    assert _objects(second)["Fenster_links"]["material"]["itu_type"] == "glass"


def test_assign_frequency_fallback_and_band_error(tmp_path: Path) -> None:
    src = tmp_path / "src"
    shutil.copytree(SAMPLE.parent, src)
    xml = (src / "scene.xml").read_text(encoding="utf-8").replace("mesh-Floor", "mesh-terrain")
    (src / "scene.xml").write_text(xml, encoding="utf-8")
    rules = _cabinet_rules(tmp_path)
    low, high = tmp_path / "low", tmp_path / "high"
    assert _assign(str(src / "scene.xml"), "-o", str(low), "-f", "3.5GHz", "-r", str(rules))[0] == 0
    assert _assign(str(src / "scene.xml"), "-o", str(high), "-f", "28GHz", "-r", str(rules))[0] == 0
    assert _objects(low)["terrain"]["material"]["itu_type"] == "medium_dry_ground"
    assert _objects(high)["terrain"]["material"]["itu_type"] == "concrete"
    assert "28 GHz" in _objects(high)["terrain"]["provenance"]["detail"]


def _cabinet_rules(tmp_path: Path) -> Path:
    path = tmp_path / "cabinet.toml"
    path.write_text(
        'version = 1\n[[rule]]\nid = "site-cabinet"\npatterns = ["^obj_17$"]\n'
        'category = "furniture"\nmaterials = ["chipboard"]\nthickness_m = 0.02\n'
        'description = "cabinet"\n',
        encoding="utf-8",
    )
    return path
