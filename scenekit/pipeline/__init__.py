"""The end-to-end run behind ``scenekit run``: scan bundle -> twin -> dataset -> fidelity -> report.

``config`` (``pipeline.toml``), ``stamps`` (stage keys, resume), ``devices`` (receiver
placement), ``stages`` (one function a stage) and ``run`` (the order). The stages and their
folders are listed in :mod:`scenekit.pipeline.stages`.
"""

from __future__ import annotations

from scenekit.errors import LintFailedError
from scenekit.pipeline.config import (
    DevicesStage,
    FidelityStage,
    LintStage,
    MaterialsStage,
    PipelineConfig,
    ReportStage,
    load_pipeline_config,
    parse_pipeline_config,
)
from scenekit.pipeline.devices import devices_config as _devices_config
from scenekit.pipeline.devices import points_inside
from scenekit.pipeline.run import PipelineResult, run
from scenekit.pipeline.stamps import (
    STAGE_CODE,
    STAGES,
    ProgressEvent,
    StageRecord,
    _backend_identity,
    code_sha256,
    tree_sha256,
)

__all__ = [
    "STAGES",
    "STAGE_CODE",
    "DevicesStage",
    "FidelityStage",
    "LintFailedError",
    "LintStage",
    "MaterialsStage",
    "PipelineConfig",
    "PipelineResult",
    "ProgressEvent",
    "ReportStage",
    "StageRecord",
    "_backend_identity",
    "_devices_config",
    "code_sha256",
    "load_pipeline_config",
    "parse_pipeline_config",
    "points_inside",
    "run",
    "tree_sha256",
]
