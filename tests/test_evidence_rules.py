"""Material rules on evidence: a thin interior wall is plasterboard, a user rule and a site win."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from scenekit.errors import ConfigError
from scenekit.materials.assign import assign_materials
from scenekit.materials.itu import load_itu_table
from scenekit.materials.rules import load_naming_rules
from scenekit.scene.model import Evidence, Scene, SceneObject

from .test_checker_support import chat_server

__all__ = ["chat_server"]  # the loopback chat-completions fixture

THIN_INTERIOR = Evidence(thickness_m=0.12, both_faces=True, exterior=False, intensity_rel=1.4)
THICK_EXTERIOR = Evidence(thickness_m=0.2, both_faces=False, exterior=True, intensity_rel=0.85)
THICK_INTERIOR = Evidence(thickness_m=0.25, both_faces=True, exterior=False)

# (name, evidence, rule id that must decide)
EVIDENCE_CASES: list[tuple[str, Evidence | None, str]] = [
    ("wall_003", THIN_INTERIOR, "wall-interior-partition"),
    ("wall_000", THICK_EXTERIOR, "wall"),
    ("wall_007", THICK_INTERIOR, "wall"),
    ("wall_001", None, "wall"),  # no evidence: the name-only rule
    # one face seen: the thickness is not measured, so "under 16 cm" cannot be shown
    ("wall_002", Evidence(thickness_m=0.12, both_faces=False, exterior=False), "wall"),
    ("Ziegelwand", THIN_INTERIOR, "wall-brick"),  # an informative name beats evidence
    ("window_000", THIN_INTERIOR, "window"),
]


def _scene(*objs: tuple[str, Evidence | None]) -> Scene:
    return Scene(
        objects=tuple(SceneObject(name=n, mesh=f"meshes/{n}.ply", evidence=e) for n, e in objs)
    )


@pytest.mark.parametrize(("name", "evidence", "rule_id"), EVIDENCE_CASES)
def test_default_rules_on_evidence(name: str, evidence: Evidence | None, rule_id: str) -> None:
    found = load_naming_rules().match(name, evidence)
    assert found is not None and found.rule.id == rule_id


def test_thin_interior_partition_becomes_plasterboard_with_provenance() -> None:
    table = load_itu_table()
    res = assign_materials(
        _scene(("wall_003", THIN_INTERIOR), ("wall_000", THICK_EXTERIOR)),
        load_naming_rules(table=table),
        table,
        3.5e9,
    )
    thin, thick = res.scene.object("wall_003"), res.scene.object("wall_000")
    assert thin.material is not None and thin.material.itu_type == "plasterboard"
    assert thin.material.thickness_m == 0.12  # measured, not the rule's typical value
    assert thin.provenance is not None and thin.provenance.decided_by == "evidence"
    assert "evidence exterior=false, thickness 0.12 m <= 0.16" in thin.provenance.detail
    assert thick.material is not None and thick.material.itu_type == "concrete"
    assert thick.provenance is not None and thick.provenance.decided_by == "rule"


def test_the_shell_takes_the_thickness_of_its_reveals() -> None:
    # seen from inside only, its openings' jambs reach 0.29 m in: a measured lower bound
    # that replaces the default rule's 0.2 m
    shell = Evidence(thickness_m=0.29, thickness_from="reveals", exterior=True)
    assert shell.measured_thickness_m == 0.29
    table = load_itu_table()
    res = assign_materials(
        _scene(("wall_004", shell)), load_naming_rules(table=table), table, 3.5e9
    )
    wall = res.scene.object("wall_004")
    assert wall.material is not None and wall.material.itu_type == "concrete"
    assert wall.material.thickness_m == 0.29
    assert wall.provenance is not None
    assert "0.290 m measured from its openings' reveals" in wall.provenance.detail


def test_a_lower_bound_shows_a_minimum_thickness_never_a_maximum(tmp_path: Path) -> None:
    rules = tmp_path / "rules.toml"
    rules.write_text(
        "version = 1\n"
        '[[rule]]\nid = "thin"\ncategory = "wall"\nmaterials = ["plasterboard"]\n'
        "thickness_m = 0.1\npatterns = ['wall']\nwhen = { thickness_max_m = 0.3 }\n"
        '[[rule]]\nid = "thick"\ncategory = "wall"\nmaterials = ["brick"]\n'
        "thickness_m = 0.3\npatterns = ['wall']\nwhen = { thickness_min_m = 0.25 }\n"
    )
    table = load_itu_table()
    named = load_naming_rules([rules], table=table)
    # the same 0.27 m: between two faces it is under 0.3; as a reveal's depth it is a
    # lower bound, so only the minimum holds
    faces = Evidence(thickness_m=0.27, both_faces=True, thickness_from="faces")
    reveals = Evidence(thickness_m=0.27, thickness_from="reveals")
    found = named.match("wall_000", faces)
    assert found is not None and found.rule.id == "thin"
    found = named.match("wall_000", reveals)
    assert found is not None and found.rule.id == "thick"


def test_user_rule_on_evidence_overrides_the_default(tmp_path: Path) -> None:
    """A site whose bright interior walls are brick: the user's evidence rule comes first."""
    rules_file = tmp_path / "site.toml"
    rules_file.write_text(
        "version = 1\n[[rule]]\n"
        'id = "bright-interior-brick"\ncategory = "wall"\nmaterials = ["brick"]\n'
        'thickness_m = 0.115\ndescription = "bright interior walls are brick here"\n'
        "patterns = ['^wall_']\nwhen = { exterior = false, intensity_min = 1.2 }\n"
    )
    table = load_itu_table()
    rules = load_naming_rules([rules_file], table=table)
    res = assign_materials(
        _scene(("wall_003", THIN_INTERIOR), ("wall_000", THICK_EXTERIOR)), rules, table, 3.5e9
    )
    brick = res.scene.object("wall_003")
    assert brick.material is not None and brick.material.itu_type == "brick"
    assert brick.provenance is not None and brick.provenance.rule == "bright-interior-brick"
    assert "intensity 1.4 >= 1.2" in brick.provenance.detail
    # a user rule states its thickness explicitly: it beats the measured 0.12 m
    assert brick.material.thickness_m == 0.115
    assert res.scene.object("wall_000").material.itu_type == "concrete"  # type: ignore[union-attr]


def test_bad_when_table_is_a_positioned_config_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(
        "version = 1\n[[rule]]\n"
        'id = "x"\ncategory = "wall"\nmaterials = ["brick"]\nthickness_m = 0.1\n'
        "patterns = ['^wall_']\nwhen = { exterior = false, thikness_max_m = 0.1 }\n"
    )
    with pytest.raises(
        ConfigError,
        match=r'rule #1 \(id "x"\): when: unknown key "thikness_max_m"; did you mean "thickness_max_m"',
    ):
        load_naming_rules([bad])


def test_materials_explain_says_why(tmp_path: Path) -> None:
    import json

    import numpy as np
    from typer.testing import CliRunner

    from scenekit.cli.main import app
    from scenekit.scan.export import write_named_scene

    quad = (
        np.array([[0, 0, 0], [4, 0, 0], [4, 0, 2.6], [0, 0, 2.6]], float),
        np.array([[0, 1, 2], [0, 2, 3]]),
    )
    out = tmp_path / "scene"
    write_named_scene(
        {"wall_003": ("wall", *quad), "wall_000": ("wall", *quad)},
        out,
        evidence={"wall_003": THIN_INTERIOR, "wall_000": THICK_EXTERIOR},
    )
    res = CliRunner().invoke(app, ["materials", "explain", str(out), "wall_003"])
    assert res.exit_code == 0, res.output
    assert "plasterboard, 0.12 m" in res.output
    assert "decided by: evidence (rule wall-interior-partition)" in res.output
    assert "rule applies when: exterior = false, thickness_max_m = 0.16" in res.output
    assert "intensity_rel: 1.4" in res.output
    res = CliRunner().invoke(
        app, ["materials", "explain", str(out / "scene.xml"), "wall_000", "--json"]
    )
    assert res.exit_code == 0 and json.loads(res.stdout)["decided_by"] == "rule"
    res = CliRunner().invoke(app, ["materials", "explain", str(out), "wal_03"])
    assert res.exit_code == 2 and "did you mean wall_003" in res.output


def _ask_checker(scene: Scene, rules: Any, url: str, tmp_path: Path) -> None:
    """One review of ``scene`` by the OpenAI checker at ``url`` (the loopback server)."""
    from scenekit.materials.checkers.cache import AnswerCache
    from scenekit.materials.checkers.openai_chat import OpenAIChecker
    from scenekit.materials.checkers.review import review_scene

    from .test_checker_support import fast_config

    table = load_itu_table()
    review_scene(
        scene,
        OpenAIChecker(fast_config(url)),
        table=table,
        rules=rules,
        frequency_hz=3.5e9,
        cache=AnswerCache(tmp_path / "cache"),
    )


def test_checker_request_carries_the_evidence(chat_server: Any, tmp_path: Path) -> None:
    """Numbered walls split by evidence; one request; the body holds each group's evidence."""
    from .test_checker_support import Reply, classes_in, completion

    server = chat_server(lambda body, i: Reply(body=completion('{"classes": []}')))
    table = load_itu_table()
    rules = load_naming_rules(table=table)
    scene = assign_materials(
        _scene(
            ("wall_001", THIN_INTERIOR),
            ("wall_002", THIN_INTERIOR),
            ("wall_000", THICK_EXTERIOR),
            ("wall_003", THICK_EXTERIOR),
            ("floor_000", None),
        ),
        rules,
        table,
        3.5e9,
    ).scene
    _ask_checker(scene, rules, server.url, tmp_path)
    assert len(server.requests) == 1  # one batch of classes, as without evidence
    classes = list(classes_in(server.requests[0]).values())
    walls = {c["evidence"]["group"]: c for c in classes if c["stem"] == "wall"}
    assert set(walls) == {"interior, under 16 cm", "exterior, thickness not measured"}
    thin = walls["interior, under 16 cm"]
    assert thin["count"] == 2 and thin["evidence"]["measured_thickness_m"] == 0.12
    assert thin["evidence"]["lidar_intensity"].startswith("bright (1.40")
    assert len(thin["current"]) == 1 and "plasterboard" in thin["current"][0]
    assert walls["exterior, thickness not measured"]["evidence"]["lidar_intensity"].startswith(
        "average"
    )
    assert "evidence" not in next(c for c in classes if c["stem"] == "floor")


SITE = (
    "version = 1\n[site]\n"
    'description = "steel frame, brick infill partitions, precast concrete facade"\n'
    'interior_walls = "brick"\n'
)


def test_site_file_changes_the_outcome(tmp_path: Path) -> None:
    site = tmp_path / "site.toml"
    site.write_text(SITE)
    table = load_itu_table()
    scene = _scene(("wall_003", THIN_INTERIOR), ("wall_000", THICK_EXTERIOR), ("Wall.9", None))
    before = assign_materials(scene, load_naming_rules(table=table), table, 3.5e9).scene
    rules = load_naming_rules([site], table=table)
    after = assign_materials(scene, rules, table, 3.5e9).scene
    assert before.object("wall_003").material.itu_type == "plasterboard"  # type: ignore[union-attr]
    wall = after.object("wall_003")
    assert wall.material is not None and wall.material.itu_type == "brick"
    assert wall.material.thickness_m == 0.12  # measured: a site rule's thickness is typical
    assert wall.provenance is not None and wall.provenance.rule == "site-interior-walls"
    assert wall.provenance.decided_by == "evidence"
    # the site says nothing about exterior walls, and a name without evidence keeps its rule
    assert after.object("wall_000").material.itu_type == "concrete"  # type: ignore[union-attr]
    assert after.object("Wall.9").material.itu_type == "concrete"  # type: ignore[union-attr]
    assert rules.site.startswith("steel frame")
    assert rules.fingerprint() != load_naming_rules(table=table).fingerprint()


def test_site_with_unknown_material_or_key_is_a_config_error(tmp_path: Path) -> None:
    bad = tmp_path / "site.toml"
    bad.write_text('version = 1\n[site]\ninterior_walls = "drywal"\n')
    with pytest.raises(ConfigError, match=r"site.interior_walls: .*drywal"):
        load_naming_rules([bad])
    bad.write_text('version = 1\n[site]\ninteriour_walls = "brick"\n')
    with pytest.raises(
        ConfigError, match=r'unknown key "site\.interiour_walls"; did you mean "interior_walls"'
    ):
        load_naming_rules([bad])


def test_checker_request_carries_the_site(chat_server: Any, tmp_path: Path) -> None:
    from .test_checker_support import Reply, completion, user_text

    site = tmp_path / "site.toml"
    site.write_text(SITE)
    server = chat_server(lambda body, i: Reply(body=completion('{"classes": []}')))
    table = load_itu_table()
    rules = load_naming_rules([site], table=table)
    scene = assign_materials(_scene(("wall_003", THIN_INTERIOR)), rules, table, 3.5e9).scene
    _ask_checker(scene, rules, server.url, tmp_path)
    text = user_text(server.requests[0])
    assert '"steel frame, brick infill partitions, precast concrete facade"' in text
    assert "- site-interior-walls: wall; brick; 0.12 m; when exterior=false" in text
    assert (
        "- wall-interior-partition: wall; plasterboard, concrete; 0.12 m; when exterior=false, thickness_max_m=0.16"
        in text
    )
