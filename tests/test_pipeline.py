"""``scenekit.pipeline.run`` end to end on a tiny generated bundle, its stamps, config and CLI."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import typer
from typer.testing import CliRunner

from scenekit.errors import ConfigError, OutputExistsError
from scenekit.pipeline import (
    STAGES,
    LintFailedError,
    ProgressEvent,
    load_pipeline_config,
    parse_pipeline_config,
    run,
)

from .test_checker_support import (
    ChatServer,
    Reply,
    Script,
    chat_server,  # noqa: F401  (the fixture)
    classes_in,
    completion,
    fast_config,
)
from .test_pipeline_support import TINY_CONFIG, copy_run, tiny_config, tiny_run

REPO = Path(__file__).resolve().parents[1]


def test_run_writes_every_stage() -> None:
    tr = tiny_run()
    res = tr.result
    assert [s.name for s in res.stages] == list(STAGES)
    assert all(s.status == "ran" for s in res.stages), [(s.name, s.status) for s in res.stages]
    out = tr.out
    for rel in (
        "reconstruct/scene.xml",
        "reconstruct/plan.png",
        "twin/scene.json",
        "lint.json",
        "dataset/manifest.csv",
        "ground_truth/scene/scene.json",
        "ground_truth/dataset/manifest.csv",
        "fidelity/fidelity.json",
        "fidelity/scatter.png",
        "fidelity/error_map.png",
        "report.html",
        "report.json",
    ):
        assert (out / rel).is_file(), rel
    for stage in STAGES:
        stamp = json.loads((out / "stamps" / f"{stage}.json").read_text())
        assert len(stamp["key"]) == 64
    import scenekit.dataset

    with scenekit.dataset.open(out / "dataset", verify=True) as ds:
        assert len(ds) == 20
    rep = json.loads((out / "report.json").read_text())
    m = rep["fidelity"]
    assert m["samples"] == 20
    assert math.isfinite(m["path_gain_db"]["rmse"])
    assert 0.0 <= m["beams"]["top1"] <= 1.0
    assert rep["lint"]["errors"] == 0
    assert set(rep["fidelity_targets"]) == {
        "path_gain_rmse_db_below_3",
        "top1_at_least_0.80",
        "top_k_at_least_0.95",
    }
    assert rep["fidelity_targets"]["top_k_at_least_0.95"] == (m["beams"]["top_k"] >= 0.95)
    assert {r["object"] for r in rep["materials"]} >= {"floor_000", "wall_000"}


def test_rerun_skips_every_stage(tmp_path: Path) -> None:
    out = copy_run(tmp_path / "run")
    events: list[ProgressEvent] = []
    res = run(tiny_run().bundle, TINY_CONFIG, out, progress=events.append)
    assert all(s.status == "skipped" for s in res.stages)
    assert [e.status for e in events] == ["skipped"] * len(STAGES)
    assert res.fidelity == tiny_run().result.fidelity


def test_changed_section_redoes_only_downstream(tmp_path: Path) -> None:
    out = copy_run(tmp_path / "run")
    cfg = tiny_config(fidelity={"top_k": 2})
    res = run(tiny_run().bundle, cfg, out)
    status = {s.name: s.status for s in res.stages}
    assert status == {
        "reconstruct": "skipped",
        "materials": "skipped",
        "lint": "skipped",
        "simulate": "skipped",
        "ground_truth": "skipped",
        "fidelity": "ran",
        "report": "ran",
    }
    assert res.fidelity is not None and res.fidelity["metrics"]["beams"]["k"] == 2


def test_lint_errors_stop_the_run(tmp_path: Path) -> None:
    # concrete is undefined at 105 GHz (ITU bands 1-100 and 110-330 GHz): the rule keeps the
    # old material, the lint stage must stop the run before simulate
    out = copy_run(tmp_path / "run")
    sim = dict(TINY_CONFIG["simulate"], frequency_hz=105e9)
    with pytest.raises(LintFailedError) as info:
        run(tiny_run().bundle, tiny_config(simulate=sim), out)
    assert info.value.findings
    assert "lint finding" in info.value.one_line()
    doc = json.loads((out / "lint.json").read_text())
    assert doc["summary"]["errors"] >= 1
    assert not (out / "stamps" / "lint.json").exists()


def test_config_errors_are_one_line(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r'unknown key "lint\.fail_onn"; did you mean "fail_on"'):
        parse_pipeline_config(tiny_config(lint={"fail_onn": "error"}))
    with pytest.raises(ConfigError, match=r'missing key "simulate"; add a \[simulate\] table'):
        parse_pipeline_config({})
    with pytest.raises(ConfigError, match="unknown stage"):
        run(tiny_run().bundle, TINY_CONFIG, tmp_path / "x", force=("simulat",))
    (tmp_path / "not_a_run").mkdir()
    (tmp_path / "not_a_run" / "keep.txt").write_text("x")
    with pytest.raises(OutputExistsError, match="not a scenekit run folder"):
        run(tiny_run().bundle, TINY_CONFIG, tmp_path / "not_a_run")


def test_simulate_section_may_reference_a_file(tmp_path: Path) -> None:
    (tmp_path / "sim.json").write_text(json.dumps(TINY_CONFIG["simulate"]))
    (tmp_path / "pipeline.json").write_text(json.dumps({"simulate": "sim.json"}))
    cfg = load_pipeline_config(tmp_path / "pipeline.json")
    assert cfg.simulate == parse_pipeline_config(TINY_CONFIG).simulate


def test_sample_config_parses() -> None:
    cfg = load_pipeline_config(REPO / "samples" / "pipeline.toml")
    assert cfg.simulate.frequency_hz == 3.5e9
    assert cfg.fidelity.enabled


def test_cli_run_json(tmp_path: Path) -> None:
    from scenekit.cli.run import register

    out = copy_run(tmp_path / "run")
    (tmp_path / "pipeline.json").write_text(json.dumps(TINY_CONFIG))
    app = typer.Typer()
    register(app)

    @app.callback()
    def _root() -> None:
        """test app"""

    args = ["run", str(tiny_run().bundle), "-c", str(tmp_path / "pipeline.json"), "-o", str(out)]
    res = CliRunner().invoke(app, [*args, "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout[res.stdout.index("{") :])
    assert all(s["status"] == "skipped" for s in summary["stages"].values())
    assert summary["fidelity"]["samples"] == 20
    bad = CliRunner().invoke(app, [*args[:-2], "-o", str(tmp_path / "o2"), "--force", "nope"])
    assert bad.exit_code == 2
    assert "unknown stage" in bad.output


def test_forced_stage_redoes_its_dependents(tmp_path: Path) -> None:
    out = copy_run(tmp_path / "run")
    res = run(tiny_run().bundle, TINY_CONFIG, out, force=("materials",))
    status = {s.name: s.status for s in res.stages}
    assert status == {
        "reconstruct": "skipped",
        "materials": "ran",
        "lint": "ran",
        "simulate": "ran",
        "ground_truth": "skipped",
        "fidelity": "ran",
        "report": "ran",
    }
    # the inputs did not change, so neither do the numbers (deterministic solver)
    assert res.fidelity == tiny_run().result.fidelity


def test_receivers_inside_furniture_are_dropped() -> None:
    from scenekit.pipeline import _devices_config, points_inside

    gt = REPO / "samples" / "sim_office_bundle" / "ground_truth" / "scene"
    pts = [[7.5, 3.5, 1.0], [7.5, 3.5, 2.2], [1.0, 1.0, 1.0], [1.4, 5.1, 0.5]]
    assert points_inside(gt, pts) == [(0, "furniture_003"), (3, "furniture_000")]
    sim = dict(TINY_CONFIG["simulate"])
    sim["receivers"] = [{"kind": "points", "name": "p", "positions_m": pts}]
    cfg = parse_pipeline_config(tiny_config(simulate=sim))
    new, dropped = _devices_config(cfg, [gt])
    assert [d["index"] for d in dropped] == [0, 3]
    assert new.receivers[0].positions().tolist() == [pts[1], pts[2]]
    off = parse_pipeline_config(tiny_config(simulate=sim, devices={"drop_inside": False}))
    assert _devices_config(off, [gt]) == (off.simulate, [])


def test_bundle_without_ground_truth_scene_skips_fidelity(tmp_path: Path) -> None:
    import shutil

    from scenekit.cli.run import register

    # ground_truth/ keeps its poses, mesh and building but loses the scene fidelity simulates
    src = tiny_run().bundle
    bundle = tmp_path / "bundle"
    shutil.copytree(
        src,
        bundle,
        ignore=lambda d, names: ["scene"] if Path(d) == src / "ground_truth" else [],
    )
    (tmp_path / "pipeline.json").write_text(json.dumps(TINY_CONFIG))
    app = typer.Typer()
    register(app)

    @app.callback()
    def _root() -> None:
        """test app"""

    args = ["run", str(bundle), "-c", str(tmp_path / "pipeline.json"), "-o", str(tmp_path / "run")]
    res = CliRunner().invoke(app, [*args, "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout[res.stdout.index("{") :])
    status = {k: v["status"] for k, v in summary["stages"].items()}
    assert status["ground_truth"] == "off" and status["fidelity"] == "off"
    assert status["simulate"] == "ran" and status["report"] == "ran"
    assert summary["fidelity"] is None
    assert summary["fidelity_skipped"]["missing"] == ["ground_truth/scene/scene.json"]
    # the console says what was found, what is missing and where the format is documented
    assert "fidelity skipped: ground truth incomplete" in res.stderr
    assert "ground_truth/poses.csv" in res.stderr and "docs/bundle-format.md" in res.stderr
    text = (tmp_path / "run" / "report.html").read_text()
    assert "ground_truth/scene/scene.json" in text and 'id="fidelity-skipped"' in text


def test_optional_checker_reviews_the_twin(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    chat_server: Callable[[Script], ChatServer],  # noqa: F811  (the imported fixture)
) -> None:
    """A checker (the OpenAI wire protocol, on loopback) turns the doors into plywood."""
    monkeypatch.setenv("SCENEKIT_CHECKER_CACHE", str(tmp_path / "cache"))

    def script(body: dict[str, Any], index: int) -> Reply:
        items = [
            {
                "class_id": cid,
                "material": "plywood",
                "thickness_m": 0.04,
                "category": "door",
                "confidence": 0.95,
                "reason": "doors in this building are plywood",
            }
            for cid, desc in classes_in(body).items()
            if desc["stem"] == "door"
        ]
        return Reply(body=completion(json.dumps({"classes": items})))

    server = chat_server(script)
    out = copy_run(tmp_path / "run")
    checker = fast_config(server.url).model_dump(mode="json")
    cfg = tiny_config(materials={"checker": checker, "override": True})
    res = run(tiny_run().bundle, cfg, out)
    assert res.stage("materials").status == "ran"
    assert server.requests
    twin = json.loads((out / "twin" / "scene.json").read_text())
    doors = [o for o in twin["objects"] if o["name"].startswith("door_")]
    assert doors and all(o["material"]["itu_type"] == "plywood" for o in doors)
    assert all(o["provenance"]["decided_by"] == "checker" for o in doors)
    walls = [o for o in twin["objects"] if o["name"].startswith("wall_")]
    assert {o["provenance"]["decided_by"] for o in walls} == {"rule", "evidence"}
    # the GT scene keeps its true wall materials and the rules for the rest, never the
    # checker: the comparison measures the twin's choices
    gt = json.loads((out / "ground_truth" / "scene" / "scene.json").read_text())
    for o in gt["objects"]:
        assert o["provenance"]["decided_by"] == ("source" if o["category"] == "wall" else "rule")


def test_cli_lint_errors_exit_1_with_the_findings(tmp_path: Path) -> None:
    from scenekit.cli.run import register

    out = copy_run(tmp_path / "run")
    sim = dict(TINY_CONFIG["simulate"], frequency_hz=105e9)
    (tmp_path / "pipeline.json").write_text(json.dumps(tiny_config(simulate=sim)))
    app = typer.Typer()
    register(app)

    @app.callback()
    def _root() -> None:
        """test app"""

    args = ["run", str(tiny_run().bundle), "-c", str(tmp_path / "pipeline.json"), "-o", str(out)]
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 1, res.output
    assert "lint finding" in res.output
    assert "SK" in res.output and "concrete" in res.output


def test_stage_keys_cover_tables_prompts_and_backend(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A changed ITU table or prompt redoes the stages that read it; versions key simulate."""
    import scenekit.resources
    from scenekit import pipeline

    real = scenekit.resources.material_tables_dir()
    copy = tmp_path / "material_tables"
    import shutil

    shutil.copytree(real, copy)
    pipeline.code_sha256.cache_clear()
    before = {s: pipeline.code_sha256(s) for s in pipeline.STAGE_CODE}
    (copy / "itu_p2040.toml").write_text(
        (copy / "itu_p2040.toml").read_text(encoding="utf-8") + "\n# edited\n", encoding="utf-8"
    )
    monkeypatch.setattr(scenekit.resources, "material_tables_dir", lambda: copy)
    pipeline.code_sha256.cache_clear()
    after = {s: pipeline.code_sha256(s) for s in pipeline.STAGE_CODE}
    pipeline.code_sha256.cache_clear()
    changed = {s for s in before if before[s] != after[s]}
    assert changed == {"reconstruct", "materials", "lint", "simulate", "ground_truth"}
    ident = pipeline._backend_identity()
    assert "sionna-rt=" in ident and "mitsuba=" in ident and "variant=" in ident
