"""The checker prompt: templates from ``prompts/``, filled for one batch of classes.

``prompts/material_check.toml`` names the system and user templates and their version
id. Templates use ``${placeholder}`` (:class:`string.Template`), substituted once, so text
inserted from the scene (already JSON-quoted and cut) is never expanded again.
"""

from __future__ import annotations

import hashlib
import json
import string
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from scenekit.errors import ConfigError
from scenekit.materials.checkers.answer import answer_schema
from scenekit.materials.checkers.base import CheckRequest
from scenekit.materials.checkers.classes import NameClass
from scenekit.materials.itu import ItuTable
from scenekit.materials.rules import NamingRules
from scenekit.resources import prompts_dir
from scenekit.tomlfile import parse_toml

__all__ = ["MANIFEST", "PLACEHOLDERS", "PromptTemplates", "build_request", "load_prompts"]

MANIFEST = "material_check.toml"
PLACEHOLDERS = (
    "frequency_ghz",
    "frequency_hz",
    "materials",
    "naming_rules",
    "site",
    "class_count",
    "classes",
    "schema",
)
_MAX_TEMPLATE_BYTES = 64 * 1024


@dataclass(frozen=True)
class PromptTemplates:
    """The system and user templates and their version id."""

    version: str
    system: str
    user: str

    @property
    def sha256(self) -> str:
        """Hash of both templates and the version (part of the cache key)."""
        blob = json.dumps([self.version, self.system, self.user], ensure_ascii=False)
        return hashlib.sha256(blob.encode("utf-8")).hexdigest()


def _read(path: Path) -> str:
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(
            f"cannot read prompt template: {exc.strerror or exc}", path=path
        ) from None
    if len(raw) > _MAX_TEMPLATE_BYTES:
        raise ConfigError(f"prompt template is larger than {_MAX_TEMPLATE_BYTES} bytes", path=path)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError("prompt template is not UTF-8", path=path) from None


def _check_placeholders(text: str, path: Path) -> None:
    for found in string.Template.pattern.finditer(text):
        name = found.group("named") or found.group("braced")
        if found.group("invalid") is not None or (name and name not in PLACEHOLDERS):
            raise ConfigError(
                f"unknown placeholder in prompt template: {found.group(0)!r}",
                path=path,
                line=text.count("\n", 0, found.start()) + 1,
                hint=f"placeholders: {', '.join('${' + p + '}' for p in PLACEHOLDERS)}; write $$ for $",
            )


def load_prompts(folder: Path | None = None) -> PromptTemplates:
    """Load ``material_check.toml`` and its templates from ``folder`` (default ``prompts/``)."""
    folder = Path(folder) if folder is not None else prompts_dir()
    manifest = folder / MANIFEST
    meta = parse_toml(_read(manifest), manifest)
    keys = {"version", "system", "user"}
    if set(meta) != keys or not all(isinstance(meta[k], str) and meta[k] for k in keys):
        raise ConfigError(
            "prompt manifest needs exactly the string keys version, system and user",
            path=manifest,
        )
    texts: dict[str, str] = {}
    for key in ("system", "user"):
        path = folder / meta[key]
        if Path(meta[key]).is_absolute() or not path.resolve().is_relative_to(folder.resolve()):
            raise ConfigError(f"prompt template {meta[key]!r} is outside {folder}", path=manifest)
        texts[key] = _read(path)
        _check_placeholders(texts[key], path)
    return PromptTemplates(version=meta["version"], system=texts["system"], user=texts["user"])


def _materials_block(table: ItuTable, allowed: Sequence[str], frequency_hz: float) -> str:
    lines = []
    for name in allowed:
        mat = table.get(name)
        eps, sigma = mat.properties_at(frequency_hz)
        lines.append(
            f"- {name}: eps_r {eps:.3g}, sigma {sigma:.3g} S/m; bands {mat.describe_bands()}"
        )
    return "\n".join(lines)


def _rules_block(rules: NamingRules, table: ItuTable, frequency_hz: float) -> str:
    lines = []
    for rule in rules:
        valid = [m for m in rule.materials if table.get(m).is_defined_at(frequency_hz)]
        mats = ", ".join(valid) if valid else "(none valid here)"
        when = ""
        if rule.when is not None:
            when = "; when " + ", ".join(
                f"{k}={json.dumps(v)}" for k, v in rule.when.content().items()
            )
        lines.append(f"- {rule.id}: {rule.category}; {mats}; {rule.thickness_m:g} m{when}")
    return "\n".join(lines)


def build_request(
    prompts: PromptTemplates,
    classes: Sequence[NameClass],
    table: ItuTable,
    rules: NamingRules,
    frequency_hz: float,
) -> CheckRequest:
    """The filled prompt and answer schema for one batch."""
    allowed = tuple(table.valid_at(frequency_hz))
    schema = answer_schema([c.id for c in classes], allowed)
    values = {
        "frequency_ghz": f"{frequency_hz / 1e9:g}",
        "frequency_hz": f"{frequency_hz:.6g}",
        "materials": _materials_block(table, allowed, frequency_hz),
        "naming_rules": _rules_block(rules, table, frequency_hz),
        "site": json.dumps(rules.site, ensure_ascii=False) if rules.site else "(nothing given)",
        "class_count": str(len(classes)),
        "classes": "\n".join(c.prompt_line() for c in classes),
        "schema": json.dumps(schema, separators=(",", ":")),
    }
    return CheckRequest(
        system=string.Template(prompts.system).substitute(values),
        user=string.Template(prompts.user).substitute(values),
        json_schema=schema,
        classes=tuple(classes),
        allowed_materials=allowed,
        frequency_hz=frequency_hz,
    )
