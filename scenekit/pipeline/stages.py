"""The stages of ``scenekit run``, one function each: key the stage, skip it when up to date,
else do the work and fill its record. Folders are those of the run folder ``OUT``::

    reconstruct   OUT/reconstruct/      scene dir + trajectory.csv, plan.png, report.json
    materials     OUT/twin/             the digital twin: rules (+ optional checker) at the carrier
    lint          OUT/lint.json         stops the run when the twin has lint errors
    simulate      OUT/dataset/          channel dataset of the twin (scenekit simulate)
    ground_truth  OUT/ground_truth/     GT scene (its true materials; rules for the rest) + dataset
    fidelity      OUT/fidelity/         twin-vs-GT metrics + plots (bundles with GT only)
    report        OUT/report.html, OUT/report.json
"""

from __future__ import annotations

import functools
import hashlib
import json
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from scenekit.dataset.layout import MANIFEST
from scenekit.errors import LintFailedError, PlausibilityError, ScenekitError
from scenekit.pipeline.config import PipelineConfig
from scenekit.pipeline.devices import devices_config, reconstruct_config
from scenekit.pipeline.stamps import (
    STAGES,
    Ledger,
    code_sha256,
    read_json,
    stage_key,
    tree_sha256,
    write_json,
)
from scenekit.rt.config import SimulationConfig

__all__ = [
    "RunState",
    "devices",
    "fidelity",
    "ground_truth",
    "lint",
    "materials",
    "no_ground_truth",
    "plausibility_gate",
    "reconstruct",
    "report",
    "simulate",
    "transmitter_gate",
]

_RANK = {"error": 2, "warning": 1, "note": 0}


@dataclass
class RunState:
    """One call of :func:`scenekit.pipeline.run`: its inputs, the run folder and its ledger."""

    bundle: Path
    out: Path
    cfg: PipelineConfig
    ledger: Ledger
    version: str

    @property
    def recon_dir(self) -> Path:
        return self.out / "reconstruct"

    @property
    def twin(self) -> Path:
        return self.out / "twin"

    @property
    def dataset(self) -> Path:
        return self.out / "dataset"

    @property
    def gt_scene(self) -> Path:
        """The bundle's ground-truth scene dir (it may not exist)."""
        from scenekit.scan.bundle import GT_DIR

        return self.bundle / GT_DIR / "scene"

    @property
    def gt_dataset(self) -> Path:
        return self.out / "ground_truth" / "dataset"

    @property
    def has_gt(self) -> bool:
        """The bundle has a ground-truth scene and fidelity is enabled."""
        return (self.gt_scene / "scene.json").is_file() and self.cfg.fidelity.enabled

    @functools.cached_property
    def rule_files(self) -> str:
        """The sha256 of each extra naming-rules file (its path where it is missing)."""
        return "".join(
            hashlib.sha256(Path(p).read_bytes()).hexdigest() if Path(p).is_file() else str(p)
            for p in self.cfg.materials.rules
        )

    def key(self, stage: str, *parts: str) -> str:
        """The key of ``stage``: its name, the version, its code and ``parts``."""
        return stage_key(stage, self.version, code_sha256(stage), *parts)


def reconstruct(run: RunState) -> None:
    """Scan bundle -> scene dir ``OUT/reconstruct`` (with its report)."""
    rc = reconstruct_config(run.cfg)  # the transmitters among its mounted devices
    used = run.cfg.model_copy(update={"reconstruct": rc})
    key = run.key("reconstruct", tree_sha256(run.bundle), used.section_json("reconstruct"))
    with run.ledger.stage("reconstruct", key, run.recon_dir / "scene.json") as rec:
        if rec is None:
            return
        from scenekit.scan.reconstruct import reconstruct as reconstruct_bundle

        step = run.ledger.stepper("reconstruct")

        @contextmanager
        def factory(label: str) -> Iterator[Callable[[int, int], None]]:
            yield lambda done, total: step(label, done, total)

        r = reconstruct_bundle(
            run.bundle,
            run.recon_dir,
            rc,
            report=True,
            overwrite=True,
            progress=factory,
        )
        rec.detail = {
            "timings_s": r.timings_s,
            "objects": r.report.get("objects"),
            "triangles": r.report.get("triangles"),
        }


def plausibility_gate(recon_dir: Path) -> list[dict[str, str]]:
    """The reconstruction's plausibility findings; raises on any at level ``error``."""
    report = recon_dir / "report.json"
    findings = list((read_json(report) or {}).get("plausibility") or [])
    errors = [f for f in findings if f.get("level") == "error"]
    if errors:
        first = errors[0]
        raise PlausibilityError(
            f"the reconstruction failed {len(errors)} plausibility check(s), so it was not "
            f"simulated; first: {first['code']} {first['title']}: {first['message']}",
            errors,
            path=report,
            hint="fix the scan or the reconstruct config; [reconstruct.plausibility] "
            "ignore/level configure the checks",
        )
    return findings


def transmitter_gate(run: RunState, sim_cfg: SimulationConfig) -> list[dict[str, str]]:
    """RC011 for each transmitter at or above the twin's ceiling over it (at its configured
    level: an ``error`` stops the run before simulating); written to
    ``OUT/transmitter_checks.json`` for the report."""
    from scenekit.pipeline.devices import transmitters_over_ceilings
    from scenekit.scan.plausibility import findings

    lines = transmitters_over_ceilings(run.twin, sim_cfg)
    found = [
        f.to_json()
        for f in findings([("RC011", line) for line in lines], run.cfg.reconstruct.plausibility)
    ]
    path = run.out / "transmitter_checks.json"
    if found:
        write_json(path, found)
    else:
        path.unlink(missing_ok=True)
    errors = [f for f in found if f["level"] == "error"]
    if errors:
        raise PlausibilityError(
            f"{errors[0]['code']} {errors[0]['title']}: {errors[0]['message']}",
            errors,
            path=path,
            hint="lower the transmitter, or give the rooms their real height "
            "(reconstruct.structure.storey_height_prior_m)",
        )
    return found


def materials(run: RunState) -> None:
    """Naming rules (+ optional checker) at the carrier: ``OUT/reconstruct`` -> ``OUT/twin``."""
    cfg = run.cfg
    key = run.key(
        "materials",
        run.ledger.keys["reconstruct"],
        cfg.section_json("materials"),
        run.rule_files,
        repr(cfg.simulate.frequency_hz),
    )
    with run.ledger.stage("materials", key, run.twin / "scene.json") as rec:
        if rec is not None:
            step = run.ledger.stepper("materials")
            rec.detail = _assign(
                run.recon_dir,
                run.twin,
                cfg,
                use_checker=True,
                progress=lambda d, t: step("checker", d, t),
            )


def devices(run: RunState) -> tuple[SimulationConfig, int]:
    """The simulate config of twin and truth, without receivers inside their closed objects
    (listed in ``OUT/dropped_receivers.json``); returns it and how many were dropped."""
    scenes = [run.twin, run.gt_scene] if run.has_gt else [run.twin]
    sim_cfg, dropped = devices_config(run.cfg, scenes)
    if dropped:
        write_json(run.out / "dropped_receivers.json", dropped)
    else:
        (run.out / "dropped_receivers.json").unlink(missing_ok=True)
    return sim_cfg, len(dropped)


def lint(run: RunState) -> None:
    """``scenekit lint`` of the twin into ``OUT/lint.json``; :class:`LintFailedError` on
    findings at or above ``lint.fail_on``."""
    cfg = run.cfg
    lint_json = run.out / "lint.json"
    key = run.key(
        "lint", run.ledger.keys["materials"], cfg.section_json("lint"), cfg.simulate.sha256()
    )
    with run.ledger.stage("lint", key, lint_json) as rec:
        if rec is None:
            return
        doc = _lint(run.twin, cfg)
        write_json(lint_json, doc)
        rec.detail = dict(doc["summary"])
        bad = [f for f in doc["findings"] if _RANK[f["severity"]] >= _RANK[cfg.lint.fail_on]]
        if bad:
            first = bad[0]
            raise LintFailedError(
                f"the twin has {len(bad)} lint finding(s) at or above {cfg.lint.fail_on}; "
                f"first: {first['code']} [{first['name']}] {first['message']}",
                bad,
                path=lint_json,
                hint="fix the naming rules or materials, or set lint.ignore",
            )


def simulate(run: RunState, sim_cfg: SimulationConfig, n_dropped: int) -> None:
    """The twin's channel dataset ``OUT/dataset`` (resumed where its shards match)."""
    key = run.key("simulate", run.ledger.keys["materials"], sim_cfg.sha256())
    with run.ledger.stage("simulate", key, run.dataset / MANIFEST) as rec:
        if rec is not None:
            rec.detail = _simulate(
                run.twin,
                sim_cfg,
                run.dataset,
                run.ledger.stepper("simulate"),
                fresh="simulate" in run.ledger.force,
            )
            rec.detail["dropped_receivers"] = n_dropped


def ground_truth(run: RunState, sim_cfg: SimulationConfig) -> None:
    """The truth's scene (its own materials, the rules for the rest) and dataset."""
    cfg = run.cfg
    key = run.key(
        "ground_truth",
        tree_sha256(run.gt_scene),
        cfg.section_json("materials"),
        run.rule_files,
        sim_cfg.sha256(),
    )
    with run.ledger.stage("ground_truth", key, run.gt_dataset / MANIFEST) as rec:
        if rec is not None:
            gt_twin = run.out / "ground_truth" / "scene"
            # the truth's own materials (decided_by = source) stay; the rest get the rules
            info = _assign(run.gt_scene, gt_twin, cfg, use_checker=False, keep=("source",))
            step = run.ledger.stepper("ground_truth")
            fresh = "ground_truth" in run.ledger.force
            rec.detail = {
                "materials": info,
                "simulate": _simulate(gt_twin, sim_cfg, run.gt_dataset, step, fresh=fresh),
            }


def fidelity(run: RunState) -> dict[str, Any] | None:
    """Twin vs truth metrics and plots in ``OUT/fidelity``; returns ``fidelity.json``."""
    fid_dir = run.out / "fidelity"
    keys = run.ledger.keys
    key = run.key(
        "fidelity", keys["simulate"], keys["ground_truth"], run.cfg.section_json("fidelity")
    )
    with run.ledger.stage("fidelity", key, fid_dir / "fidelity.json") as rec:
        if rec is not None:
            from scenekit.fidelity import compare_runs, write_fidelity

            result = compare_runs(run.dataset, run.gt_dataset, top_k=run.cfg.fidelity.top_k)
            write_fidelity(result, fid_dir, plan_scene=run.out / "ground_truth" / "scene")
            rec.detail = {"metrics": result.metrics}
    found: dict[str, Any] | None = read_json(fid_dir / "fidelity.json")
    return found


def no_ground_truth(run: RunState) -> None:
    """Record ground truth and fidelity as off, with why (for the report)."""
    from scenekit.report.ground_truth import fidelity_skip

    skip = fidelity_skip(run.bundle, enabled=run.cfg.fidelity.enabled)
    why = {"skipped": skip.to_json()} if skip else {}
    run.ledger.off("ground_truth", why)
    run.ledger.off("fidelity", why)


def report(run: RunState) -> tuple[Path | None, Path | None]:
    """``OUT/report.html`` and ``OUT/report.json`` (both None when the report is off)."""
    if not run.cfg.report.enabled:
        run.ledger.off("report")
        return None, None
    report_html, report_json = run.out / "report.html", run.out / "report.json"
    upstream = [run.ledger.keys.get(s, "") for s in STAGES[:-1]]
    key = run.key("report", *upstream, run.cfg.section_json("report"))
    with run.ledger.stage("report", key, report_html) as rec:
        if rec is not None:
            from scenekit.report.html import write_report

            write_report(
                run.out,
                bundle=run.bundle,
                config=run.cfg,
                timings_s=run.ledger.timings(),
                cir_receivers=run.cfg.report.cir_receivers,
            )
    return report_html, report_json


# -- the work behind the stages --------------------------------------------------------------


def _assign(
    src: Path,
    dest: Path,
    cfg: PipelineConfig,
    *,
    use_checker: bool,
    progress: Callable[[int, int], None] | None = None,
    keep: tuple[str, ...] = (),
) -> dict[str, Any]:
    """Rules (+ checker) on scene dir ``src`` at the carrier; writes scene dir ``dest``.

    Objects decided by one of ``keep`` keep their material (a ground truth's own).
    """
    from scenekit.materials.assign import assign_materials
    from scenekit.materials.itu import load_itu_table
    from scenekit.materials.rules import load_naming_rules
    from scenekit.scene.scenedir import mesh_sources, read_scene_dir, write_scene_dir

    f_hz = cfg.simulate.frequency_hz
    table = load_itu_table()
    rules = load_naming_rules(
        list(cfg.materials.rules), include_default=cfg.materials.default_rules, table=table
    )
    scene = read_scene_dir(src)
    res = assign_materials(scene, rules, table, f_hz, force=True, keep=keep)
    scene = res.scene
    info: dict[str, Any] = {
        "assigned": len(res.assigned),
        "unchanged": len(res.unchanged),
        "unmatched": list(res.unmatched),
        "no_valid_material": [list(x) for x in res.no_valid_material],
        "frequency_hz": f_hz,
        "checker": None,
    }
    checker_cfg = cfg.materials.checker
    if use_checker and checker_cfg is not None and checker_cfg.name != "none":
        from scenekit.materials.checkers.cache import AnswerCache, default_cache_dir
        from scenekit.materials.checkers.registry import create_checker
        from scenekit.materials.checkers.review import review_and_apply

        scene, review = review_and_apply(
            scene,
            create_checker(checker_cfg),
            table=table,
            rules=rules,
            frequency_hz=f_hz,
            meshes=mesh_sources(scene, src),
            min_confidence=cfg.materials.min_confidence,
            override=cfg.materials.override,
            cache=AnswerCache(default_cache_dir()),
            progress=progress,
        )
        info["checker"] = json.loads(review.to_json())
    write_scene_dir(scene, mesh_sources(scene, src), dest, overwrite=True)
    return info


def _lint(twin: Path, cfg: PipelineConfig) -> dict[str, Any]:
    """Lint ``twin/scene.xml`` at the carrier; returns the JSON report (as a dict)."""
    from scenekit.lint.config import LintConfig
    from scenekit.lint.engine import lint_file
    from scenekit.lint.reporters import json_report
    from scenekit.lint.runconfig import CliOverrides, run_from_config
    from scenekit.materials.itu import load_itu_table

    settings, _ = run_from_config(
        LintConfig(),
        twin,
        CliOverrides(
            frequency_hz=cfg.simulate.frequency_hz,
            ignore=list(cfg.lint.ignore),
            check_mesh_data=cfg.lint.check_mesh_data,
        ),
        table=load_itu_table(),
    )
    result = lint_file(twin / "scene.xml", settings)
    results = [] if result is None else [result]
    doc: dict[str, Any] = json.loads(json_report(results, 0))
    return doc


def _simulate(
    scene: Path,
    sim: SimulationConfig,
    out: Path,
    step: Callable[[str, int, int], None],
    *,
    fresh: bool = False,
) -> dict[str, Any]:
    """``scenekit simulate`` into ``out``: resumes a matching earlier run (its shards are kept),
    else replaces it; ``fresh`` always replaces."""
    from scenekit.rt.simulate import simulate as simulate_scene

    resume = (out / "run.json").is_file() and not fresh
    try:
        res = simulate_scene(scene, sim, out, resume=resume, overwrite=not resume, progress=step)
    except ScenekitError:
        if not resume:
            raise
        res = simulate_scene(scene, sim, out, overwrite=True, progress=step)
    return {
        "receivers": res.n_receivers,
        "samples": res.n_samples,
        "shards": res.n_shards,
        "shards_reused": res.shards_reused,
        "radio_maps": list(res.radio_maps),
        "images": [str(p.relative_to(out)) for p in res.images],
        "seconds": res.seconds,
    }
