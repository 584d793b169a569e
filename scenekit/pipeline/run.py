"""``scenekit run``: scan bundle -> twin -> dataset -> fidelity -> report, skipping what is
up to date (see :mod:`scenekit.pipeline.stamps`)."""

from __future__ import annotations

import shutil
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scenekit.errors import ConfigError, OutputExistsError
from scenekit.pipeline import stages
from scenekit.pipeline.config import (
    PIPELINE_SCHEMA_VERSION,
    PipelineConfig,
    load_pipeline_config,
    parse_pipeline_config,
)
from scenekit.pipeline.stamps import (
    RUN_JSON,
    STAGES,
    Ledger,
    ProgressCallback,
    StageRecord,
    write_json,
)

__all__ = ["PipelineResult", "run"]


@dataclass
class PipelineResult:
    """What ``run`` produced: the run folder, per-stage records, key paths and metrics."""

    out: Path
    stages: list[StageRecord]
    twin: Path
    dataset: Path
    ground_truth_dataset: Path | None
    fidelity: dict[str, Any] | None
    report_html: Path | None
    report_json: Path | None
    seconds: float
    plausibility: list[dict[str, str]] = field(default_factory=list)
    """The reconstruction's failed plausibility checks (warnings; errors stop the run)."""

    def stage(self, name: str) -> StageRecord:
        """The record of stage ``name``."""
        return next(s for s in self.stages if s.name == name)


def run(
    bundle: Path | str,
    config: PipelineConfig | Mapping[str, Any] | Path | str,
    out: Path | str,
    *,
    overwrite: bool = False,
    force: tuple[str, ...] = (),
    progress: ProgressCallback | None = None,
) -> PipelineResult:
    """Run every stage on scan bundle ``bundle`` into run folder ``out``.

    ``config`` is a :class:`PipelineConfig`, a mapping with the keys of ``pipeline.toml``, or
    the path of such a file. Stages whose inputs are unchanged since the last run into
    ``out`` are skipped; ``force`` names stages to redo anyway (a redone stage redoes the
    stages that depend on it) and ``overwrite`` empties ``out`` first. Raises
    :class:`~scenekit.errors.LintFailedError` (after writing ``OUT/lint.json``) when the
    twin has lint errors, and other :class:`ScenekitError` subclasses for user errors.
    """
    from scenekit._version import __version__
    from scenekit.scan.bundle import read_bundle

    t_start = time.perf_counter()
    cfg = _config(config)
    unknown = sorted(set(force) - set(STAGES))
    if unknown:
        raise ConfigError(
            f"unknown stage {unknown[0]!r} to force", hint=f"stages: {', '.join(STAGES)}"
        )
    bundle, out = Path(bundle), Path(out)
    read_bundle(bundle)  # validates the bundle before anything is written
    _prepare_out(out, overwrite)
    state = stages.RunState(bundle, out, cfg, Ledger(out, force, progress), __version__)
    write_json(
        out / RUN_JSON,
        {
            "schema_version": PIPELINE_SCHEMA_VERSION,
            "scenekit_version": __version__,
            "bundle": str(bundle.resolve()),
            "config": cfg.model_dump(mode="json"),
        },
    )
    stages.reconstruct(state)
    plausibility = stages.plausibility_gate(state.recon_dir)
    stages.materials(state)
    # receivers inside closed objects of the twin or the GT scene are dropped from both
    sim_cfg, n_dropped = stages.devices(state)
    plausibility += stages.transmitter_gate(state, sim_cfg)
    stages.lint(state)
    stages.simulate(state, sim_cfg, n_dropped)
    fidelity: dict[str, Any] | None = None
    if state.has_gt:
        stages.ground_truth(state, sim_cfg)
        fidelity = stages.fidelity(state)
    else:
        stages.no_ground_truth(state)
    report_html, report_json = stages.report(state)
    return PipelineResult(
        out=out,
        stages=state.ledger.records,
        twin=state.twin,
        dataset=state.dataset,
        ground_truth_dataset=state.gt_dataset if state.has_gt else None,
        fidelity=fidelity,
        report_html=report_html,
        report_json=report_json,
        seconds=time.perf_counter() - t_start,
        plausibility=plausibility,
    )


def _config(config: PipelineConfig | Mapping[str, Any] | Path | str) -> PipelineConfig:
    """``config`` as a :class:`PipelineConfig` (validated; a path is read)."""
    if isinstance(config, PipelineConfig):
        return config
    if isinstance(config, Mapping):
        return parse_pipeline_config(config)
    return load_pipeline_config(config)


def _prepare_out(out: Path, overwrite: bool) -> None:
    """Create run folder ``out``; refuse a non-empty folder that is not one, empty it on
    ``overwrite``."""
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"{out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()):
        if not (out / RUN_JSON).is_file():
            raise OutputExistsError(
                f"{out} is not empty and is not a scenekit run folder",
                hint="choose a new -o folder",
            )
        if overwrite:
            for child in out.iterdir():
                if child.is_dir() and not child.is_symlink():
                    shutil.rmtree(child)
                else:
                    child.unlink()
    out.mkdir(parents=True, exist_ok=True)
