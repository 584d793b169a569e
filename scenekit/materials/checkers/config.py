"""Checker settings from a TOML file (``[checker]`` table) merged with command-line values."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from scenekit.errors import ConfigError
from scenekit.materials.checkers.base import CheckerConfig
from scenekit.tomlfile import load_toml, validate_model

__all__ = ["load_checker_config"]


def load_checker_config(
    path: Path | None = None, overrides: Mapping[str, Any] | None = None
) -> CheckerConfig:
    """Defaults, then ``[checker]`` of ``path``, then the non-None ``overrides``."""
    data: dict[str, Any] = {}
    if path is not None:
        section = load_toml(Path(path), "checker config").get("checker")
        if not isinstance(section, dict):
            raise ConfigError(
                "checker config has no [checker] table",
                path=path,
                hint='start it with [checker] and name = "openai"',
            )
        data.update(section)
    data.update({k: v for k, v in (overrides or {}).items() if v is not None})
    return validate_model(data, CheckerConfig, path=path, section="checker")
