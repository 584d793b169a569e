"""``pipeline.toml``: the settings of every stage, and its loader."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from scenekit.errors import ConfigError
from scenekit.materials.checkers.base import CheckerConfig
from scenekit.rt.config import SimulationConfig
from scenekit.scan.config import ReconstructConfig
from scenekit.tomlfile import load_config_mapping, validate_model

__all__ = [
    "PIPELINE_SCHEMA_VERSION",
    "DevicesStage",
    "FidelityStage",
    "LintStage",
    "MaterialsStage",
    "PipelineConfig",
    "ReportStage",
    "load_pipeline_config",
    "parse_pipeline_config",
]

PIPELINE_SCHEMA_VERSION = 1


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class MaterialsStage(_Section):
    """Material assignment of the twin (and of the GT scene, so both use the same rules)."""

    rules: list[Path] = Field(
        default_factory=list, description="extra naming-rules TOML files (relative to the config)"
    )
    default_rules: bool = Field(True, description="also use scenekit's default naming rules")
    checker: CheckerConfig | None = Field(
        None, description="optional checker reviewing the twin's materials (None: rules only)"
    )
    min_confidence: float = Field(0.7, ge=0, le=1, description="apply proposals at least this sure")
    override: bool = Field(False, description="let checker proposals replace rule decisions")


class LintStage(_Section):
    """``scenekit lint`` of the twin at the carrier frequency."""

    ignore: list[str] = Field(default_factory=list, description="rule codes or names to ignore")
    fail_on: Literal["error", "warning"] = Field(
        "error", description="stop the run on findings at or above this level"
    )
    check_mesh_data: bool = True


class DevicesStage(_Section):
    """Receiver placement checks shared by the twin and the ground-truth simulation."""

    drop_inside: bool = Field(
        True,
        description="drop grid/point receivers inside a closed object of the twin or the GT "
        "scene (reconstructed clutter is unpredictable); False: such receivers are an error",
    )
    ceilings_over_transmitters: bool = Field(
        True,
        description="hand the transmitters' positions to reconstruct "
        "(structure.mounted_devices_m): an inferred ceiling over one is raised to "
        "structure.device_clearance_m above it, not left under the access point; observed "
        "ceilings are kept (RC011 says when one is below a transmitter)",
    )


class FidelityStage(_Section):
    """Twin vs ground truth (only when the bundle has ``ground_truth/scene``)."""

    enabled: bool = True
    top_k: int = Field(3, ge=1, le=64, description="top-k beam agreement")


class ReportStage(_Section):
    """``report.html`` (self-contained) and ``report.json``."""

    enabled: bool = True
    cir_receivers: int = Field(4, ge=1, le=32, description="receivers in the CIR/PDP plot")


class PipelineConfig(_Section):
    """``pipeline.toml``: every stage's settings; ``simulate`` is required.

    ``reconstruct`` and ``simulate`` are tables with the keys of their own config files,
    or the path of such a file (relative to the pipeline config).
    """

    schema_version: int = PIPELINE_SCHEMA_VERSION
    reconstruct: ReconstructConfig = ReconstructConfig()
    materials: MaterialsStage = MaterialsStage()
    lint: LintStage = LintStage()
    devices: DevicesStage = DevicesStage()
    simulate: SimulationConfig
    fidelity: FidelityStage = FidelityStage()
    report: ReportStage = ReportStage()

    def section_json(self, name: str) -> str:
        """Canonical JSON of one section (sorted keys), for stage keys."""
        value = getattr(self, name)
        data = value.model_dump(mode="json") if isinstance(value, BaseModel) else value
        return json.dumps(data, sort_keys=True, separators=(",", ":"))


def _is_dir(path: Path) -> bool:
    """``path.is_dir()``, False (left to the loader to report) where the OS refuses the name."""
    try:
        return path.is_dir()
    except OSError:
        return False


def parse_pipeline_config(
    data: Mapping[str, Any], base: Path | None = None, *, source: Path | None = None
) -> PipelineConfig:
    """Validate a pipeline config mapping; ``base`` resolves relative file references.

    ``simulate`` / ``reconstruct`` given as strings are loaded from those files. Raises
    :class:`ConfigError` with one line naming ``source`` (default: ``base``).
    """
    from scenekit.rt.config import load_config as load_sim
    from scenekit.scan.config import load_config as load_recon

    base = base or Path.cwd()
    doc = dict(data)
    where = source or base
    for key, loader in (("simulate", load_sim), ("reconstruct", load_recon)):
        ref = doc.get(key)
        if isinstance(ref, str):
            path = Path(ref) if Path(ref).is_absolute() else base / ref
            if _is_dir(path):
                raise ConfigError(
                    f"{key} = {json.dumps(ref)} names a folder, not a config file",
                    path=where,
                    hint=f"give the path of a {key} TOML file, or a [{key}] table",
                )
            doc[key] = loader(path)
    mats = doc.get("materials")
    if isinstance(mats, dict) and isinstance(mats.get("rules"), list):
        mats = dict(mats)
        mats["rules"] = [
            str(p) if Path(str(p)).is_absolute() else str(base / str(p)) for p in mats["rules"]
        ]
        doc["materials"] = mats
    return validate_model(doc, PipelineConfig, path=where, hints=_MISSING_HINTS)


_MISSING_HINTS = {"simulate": "add a [simulate] table or simulate = 'sim.toml'"}


def load_pipeline_config(path: Path | str) -> PipelineConfig:
    """Read ``pipeline.toml`` (or .yaml/.json); file references are relative to it."""
    path = Path(path)
    data = load_config_mapping(path, "pipeline config")
    try:
        return parse_pipeline_config(data, path.resolve().parent, source=path)
    except ConfigError as exc:
        if exc.path is None:  # a new error, so that str(exc) names the file too
            raise ConfigError(
                exc.message, path=path, line=exc.line, column=exc.column, hint=exc.hint
            ) from None
        raise
