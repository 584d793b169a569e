"""Checker settings from a TOML file (``[checker]`` table) merged with command-line values."""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from scenekit.errors import ConfigError
from scenekit.materials.checkers.base import CheckerConfig
from scenekit.tomlfile import key_path

__all__ = ["load_checker_config"]

_MAX_BYTES = 1 << 20


def load_checker_config(
    path: Path | None = None, overrides: Mapping[str, Any] | None = None
) -> CheckerConfig:
    """Defaults, then ``[checker]`` of ``path``, then the non-None ``overrides``."""
    data: dict[str, Any] = {}
    if path is not None:
        try:
            raw = Path(path).read_bytes()
        except OSError as exc:
            raise ConfigError(
                f"cannot read checker config: {exc.strerror or exc}", path=path
            ) from None
        if len(raw) > _MAX_BYTES:
            raise ConfigError(f"checker config is larger than {_MAX_BYTES} bytes", path=path)
        try:
            doc = tomllib.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise ConfigError(f"malformed checker config: {exc}", path=path) from None
        section = doc.get("checker")
        if not isinstance(section, dict):
            raise ConfigError(
                "checker config has no [checker] table",
                path=path,
                hint='start it with [checker] and name = "openai"',
            )
        data.update(section)
    data.update({k: v for k, v in (overrides or {}).items() if v is not None})
    try:
        return CheckerConfig.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = key_path(err["loc"])
        hint = None
        if err["type"] == "extra_forbidden":
            hint = f"allowed keys: {', '.join(CheckerConfig.model_fields)}"
        raise ConfigError(f"checker setting {where}: {err['msg']}", path=path, hint=hint) from None
