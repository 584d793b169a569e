"""``[tool.scenekit.lint]`` configuration: a strict pydantic model (unknown keys are errors).

Keys are kebab-case, as in ruff::

    [tool.scenekit.lint]
    select = ["ALL"]                 # codes, prefixes (SK1), names, or ALL
    extend-select = []
    ignore = ["SK113"]
    fail-on = "warning"              # error | warning | note
    frequency-hz = 28e9              # also check every ITU material here [Hz]
    band-hz = [24.25e9, 29.5e9]      # ... or over a whole band [Hz]
    naming-rules = ["naming.toml"]   # extra naming rules (relative to this file)
    exclude = ["build/**"]
    allow-outside = ["shared/meshes"]  # folders mesh paths may lead to (relative to this file)
    unsafe-fixes = false             # true: offer fixes that change the physics (as ruff)
    [tool.scenekit.lint.severity]
    SK116 = "note"                   # or "off"
    [tool.scenekit.lint.per-file-ignores]
    "legacy/**/*.xml" = ["SK114"]

The command line wins over the file: ``--select`` replaces ``select``; ``--ignore`` and
``--extend-select`` add to the file's lists.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from scenekit.errors import ConfigError

SeverityName = Literal["error", "warning", "note"]


def _kebab(name: str) -> str:
    return name.replace("_", "-")


class LintConfig(BaseModel):
    """The ``[tool.scenekit.lint]`` table."""

    model_config = ConfigDict(extra="forbid", alias_generator=_kebab, populate_by_name=True)

    select: list[str] | None = None
    extend_select: list[str] = Field(default_factory=list)
    ignore: list[str] = Field(default_factory=list)
    per_file_ignores: dict[str, list[str]] = Field(default_factory=dict)
    severity: dict[str, Literal["error", "warning", "note", "off"]] = Field(default_factory=dict)
    fail_on: SeverityName = "warning"
    frequency_hz: float | None = Field(default=None, gt=0, le=1e13)
    band_hz: tuple[float, float] | None = None
    naming_rules: list[str] = Field(default_factory=list)
    default_naming_rules: bool = True
    check_mesh_data: bool = True
    allow_suppressions: bool = True
    exclude: list[str] = Field(default_factory=list)
    allow_outside: list[str] = Field(default_factory=list)
    unsafe_fixes: bool = False

    @field_validator("band_hz")
    @classmethod
    def _band_order(cls, v: tuple[float, float] | None) -> tuple[float, float] | None:
        if v is not None and not 0 < v[0] <= v[1]:
            raise ValueError("band-hz must be [f_min, f_max] with 0 < f_min <= f_max [Hz]")
        return v

    @model_validator(mode="after")
    def _codes_known(self) -> LintConfig:
        from scenekit.lint.engine import check_selectors
        from scenekit.lint.registry import lookup

        check_selectors(self.select or [], "select")
        check_selectors(self.extend_select, "extend-select")
        check_selectors(self.ignore, "ignore")
        for pattern, codes in self.per_file_ignores.items():
            check_selectors(codes, f"per-file-ignores.{pattern}")
        for code in self.severity:
            if lookup(code) is None:
                raise ValueError(f'severity: unknown rule "{code}"')
        return self


def _fields() -> list[str]:
    return [_kebab(n) for n in LintConfig.model_fields]


def _one_line(exc: ValidationError, source: Path) -> ConfigError:
    from scenekit.tomlfile import validation_error

    found = validation_error(exc, _fields(), path=source, section="tool.scenekit.lint")
    assert isinstance(found, ConfigError)
    return found


def parse_config(table: dict[str, Any], source: Path) -> LintConfig:
    """Validate a lint table; any problem is one ConfigError naming the file and key."""
    try:
        return LintConfig.model_validate(table)
    except ValidationError as exc:
        raise _one_line(exc, source) from None
    except ConfigError as exc:
        raise ConfigError(
            f"[tool.scenekit.lint] {exc.message}", path=source, hint=exc.hint
        ) from None


def _read_toml(path: Path) -> dict[str, Any]:
    from scenekit.tomlfile import load_toml

    return load_toml(path, "config file")


def _lint_table(data: dict[str, Any], path: Path, *, top_level_ok: bool) -> dict[str, Any] | None:
    tool = data.get("tool")
    if isinstance(tool, dict):
        sk = tool.get("scenekit")
        if isinstance(sk, dict) and "lint" in sk:
            table = sk["lint"]
            if not isinstance(table, dict):
                raise ConfigError("[tool.scenekit.lint] must be a table", path=path)
            return table
    if top_level_ok:
        return {k: v for k, v in data.items() if k != "tool"}
    return None


def find_config(start: Path) -> Path | None:
    """The nearest ``pyproject.toml`` at or above ``start`` that has ``[tool.scenekit.lint]``."""
    folder = start if start.is_dir() else start.parent
    folder = folder.resolve()
    for d in (folder, *folder.parents):
        candidate = d / "pyproject.toml"
        if candidate.is_file():
            try:
                data = _read_toml(candidate)
            except ConfigError:
                return candidate  # report the broken file rather than skip it
            if _lint_table(data, candidate, top_level_ok=False) is not None:
                return candidate
    return None


def load_config(path: Path | None) -> tuple[LintConfig, Path]:
    """Load a config file (pyproject.toml or a standalone TOML); None gives the defaults.

    Returns the config and the folder its relative paths are relative to.
    """
    if path is None:
        return LintConfig(), Path.cwd()
    data = _read_toml(path)
    table = _lint_table(data, path, top_level_ok=path.name != "pyproject.toml")
    return parse_config(table or {}, path), path.resolve().parent


def config_schema() -> dict[str, Any]:
    """JSON schema of the table (for validate-pyproject or editors)."""
    return LintConfig.model_json_schema(by_alias=True)
