"""Naming-convention rules: an object's name to a category, ITU materials and a thickness.

The rules live in TOML (``material_tables/naming_rules.toml`` and user files of the same
format). They are tried in order and the first rule with a pattern that matches the
normalised name wins; see that file's header for the conventions. User files come before
the defaults, a user rule with a default rule's ``id`` replaces that rule in place, and
``replace_defaults = true`` drops the defaults.

No Sionna, Mitsuba or Open3D here: this is plain data and regexes.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import re
import unicodedata
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    Strict,
    StrictBool,
    StrictInt,
    StrictStr,
    ValidationError,
)

from scenekit.errors import ConfigError, MaterialError
from scenekit.materials.conditions import EvidenceCondition
from scenekit.materials.itu import ItuTable, load_itu_table
from scenekit.resources import material_tables_dir
from scenekit.scene.model import Evidence
from scenekit.tomlfile import parse_toml, read_limited_text, validate_model

__all__ = [
    "CATEGORIES",
    "DEFAULT_RULES_FILENAME",
    "FORMAT_VERSION",
    "NamingRule",
    "NamingRules",
    "RuleMatch",
    "default_rules_path",
    "load_naming_rules",
    "name_keys",
    "normalise_name",
]

CATEGORIES: tuple[str, ...] = (
    "floor",
    "ceiling",
    "wall",
    "window",
    "door",
    "roof",
    "road",
    "ground",
    "glass",
    "metal",
    "furniture",
    "vegetation",
    "other",
)
"""Every category a rule may give. ``other`` means the rule says nothing about the role."""

DEFAULT_RULES_FILENAME = "naming_rules.toml"
"""Name of the default rules file inside :func:`scenekit.resources.material_tables_dir`."""

FORMAT_VERSION = 1
"""The ``version`` a rules file must declare."""

MAX_THICKNESS_M = 5.0
_MAX_FILE_BYTES = 1 << 20
_ID_RE = re.compile(r"^[a-z0-9]+(?:-[a-z0-9]+)*$")
_RULE_HEADER_RE = re.compile(r"^\s*\[\[\s*rule\s*\]\]")
_MESH_PREFIX_RE = re.compile(r"^mesh[-_]", re.IGNORECASE)
_SEPARATORS_RE = re.compile(r"[\W_]+")
_NUMERIC_SUFFIX_RE = re.compile(r"(?:_\d+)+$")


# -- names ----------------------------------------------------------------------------------


_CAMEL_ASCII_RE = re.compile(r"(?<=[a-z])(?=[A-Z])|(?<=[A-Z])(?=[A-Z][a-z])")


def _split_camel(text: str) -> str:
    """``GlassDoor`` -> ``Glass_Door``, ``HVACUnit`` -> ``HVAC_Unit`` (any script with case)."""
    if text.isascii():  # the same rule as the loop below, in one C pass
        return _CAMEL_ASCII_RE.sub("_", text)
    out: list[str] = []
    for i, ch in enumerate(text):
        if i and ch.isupper():
            prev = text[i - 1]
            nxt = text[i + 1] if i + 1 < len(text) else ""
            if prev.islower() or (prev.isupper() and nxt.islower()):
                out.append("_")
        out.append(ch)
    return "".join(out)


def normalise_name(name: str, *, strip_suffix: bool = True) -> str:
    """The form rules are matched against: ``"mesh-Wall.001"`` -> ``"wall"``.

    Unicode NFKC; a leading ``mesh-`` (or ``mesh_``) removed; camelCase split; lower case;
    every run of characters that are not letters or digits (``.``, ``-``, spaces, ``_``,
    ``:``, ...) made one ``_``, none at either end; then, with ``strip_suffix``, trailing
    numeric parts (``_003``, ``.001``) removed. ``"窗户2"`` stays ``"窗户2"``: digits only go
    with a separator.
    """
    short, full = name_keys(name)
    return short if strip_suffix else full


def name_keys(name: str) -> tuple[str, str]:
    """``(normalise_name(name), normalise_name(name, strip_suffix=False))`` in one pass."""
    text = name.strip() if name.isascii() else unicodedata.normalize("NFKC", name).strip()
    text = _MESH_PREFIX_RE.sub("", text, count=1)
    text = _split_camel(text).lower()
    full = _SEPARATORS_RE.sub("_", text).strip("_")
    return _NUMERIC_SUFFIX_RE.sub("", full), full


# -- rules ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class NamingRule:
    """One rule: names matching any of ``patterns`` get this category, material and thickness."""

    id: str
    patterns: tuple[str, ...]
    category: str
    materials: tuple[str, ...]
    """ITU material names in order of preference."""
    thickness_m: float
    description: str
    source: str
    """The file the rule came from."""
    when: EvidenceCondition | None = None
    """Evidence the object must show as well (``materials.conditions``); None: names only."""
    typical_thickness: bool = False
    """The thickness is a typical value (a ``[site]`` rule): a measured one beats it."""

    @property
    def is_default(self) -> bool:
        """Whether the rule comes from the packaged defaults."""
        return Path(self.source).resolve() == default_rules_path().resolve()

    @property
    def measured_thickness_wins(self) -> bool:
        """Whether a measured thickness replaces this rule's (defaults and ``[site]`` rules)."""
        return self.typical_thickness or self.is_default

    def material_at(self, frequency_hz: float, table: ItuTable) -> str | None:
        """The first of ``materials`` defined at ``frequency_hz`` [Hz], or None if none is."""
        for name in self.materials:
            if table.get(name).is_defined_at(frequency_hz):
                return name
        return None

    def content(self) -> dict[str, Any]:
        """The rule as plain data, without ``source`` (what the fingerprint covers)."""
        return {
            "id": self.id,
            "patterns": list(self.patterns),
            "category": self.category,
            "materials": list(self.materials),
            "thickness_m": self.thickness_m,
            "description": self.description,
            **({"when": self.when.content()} if self.when is not None else {}),
        }


@dataclass(frozen=True)
class RuleMatch:
    """The rule that matched a name, and which of its patterns did."""

    rule: NamingRule
    pattern: str


class NamingRules:
    """An ordered list of rules; the first one with a matching pattern wins."""

    def __init__(self, rules: Sequence[NamingRule], site: str = "") -> None:
        self.rules: tuple[NamingRule, ...] = tuple(rules)
        self.site = site
        """What the user knows about the site (``[site] description``), for the checker."""
        self._compiled: tuple[tuple[NamingRule, tuple[tuple[str, re.Pattern[str]], ...]], ...] = (
            tuple(
                (rule, tuple((p, re.compile(p, re.IGNORECASE)) for p in rule.patterns))
                for rule in self.rules
            )
        )

    def __len__(self) -> int:
        return len(self.rules)

    def __iter__(self) -> Iterator[NamingRule]:
        return iter(self.rules)

    def __repr__(self) -> str:
        return f"NamingRules({len(self.rules)} rules, fingerprint={self.fingerprint()[:12]})"

    def matches(self, name: str, evidence: Evidence | None = None) -> Iterator[RuleMatch]:
        """Every rule that matches ``name``, in order, each with its first matching pattern.

        A rule with a ``when`` condition matches only where ``evidence`` satisfies it.

        A pattern is searched in ``normalise_name(name)`` and, where that differs, in the
        same form with its numeric suffix kept (``obj_17``), so ``^obj_17$`` can single out
        one object while ``wall`` still matches ``Wall.001``.
        """
        keys = tuple(dict.fromkeys(name_keys(name)))
        for rule, patterns in self._compiled:
            if rule.when is not None and not rule.when.holds(evidence):
                continue
            hit = next((text for text, regex in patterns if any(map(regex.search, keys))), None)
            if hit is not None:
                yield RuleMatch(rule=rule, pattern=hit)

    def match(self, name: str, evidence: Evidence | None = None) -> RuleMatch | None:
        """The first rule (in order) whose pattern matches ``name`` and whose ``when`` holds."""
        return next(self.matches(name, evidence), None)

    def category_of(self, name: str, evidence: Evidence | None = None) -> str | None:
        """The category of ``name``; None if no rule matches.

        Usually the first match's category. If that is ``other`` (the rule names a material
        but no role, e.g. ``wall-itu_brick`` or ``concrete_column``), a later matching rule's
        category is used where one is more specific, so ``wall-itu_brick`` is a ``wall``.
        """
        first: str | None = None
        for found in self.matches(name, evidence):
            if found.rule.category != "other":
                return found.rule.category
            first = first or found.rule.category
        return first

    def get(self, rule_id: str) -> NamingRule:
        """The rule with this id; KeyError if there is none."""
        for rule in self.rules:
            if rule.id == rule_id:
                return rule
        raise KeyError(rule_id)

    def fingerprint(self) -> str:
        """SHA-256 (hex) of the rules' content and order, for provenance.

        Source paths are left out: the same rules from another folder give the same hash.
        """
        payload: dict[str, Any] = {
            "version": FORMAT_VERSION,
            "rules": [r.content() for r in self.rules],
        }
        if self.site:
            payload["site"] = self.site
        blob = json.dumps(payload, sort_keys=True, ensure_ascii=False, separators=(",", ":"))
        return hashlib.sha256(blob.encode("utf-8")).hexdigest()


# -- the file format ------------------------------------------------------------------------


class _RuleModel(BaseModel):
    model_config = ConfigDict(extra="forbid")

    id: StrictStr
    patterns: list[StrictStr]
    category: StrictStr
    materials: list[StrictStr]
    thickness_m: Annotated[float, Strict(), Field(allow_inf_nan=False)]
    description: StrictStr = ""
    when: EvidenceCondition | None = None


class _SiteModel(BaseModel):
    """``[site]``: what the user knows about the building (docs/materials in naming_rules.toml)."""

    model_config = ConfigDict(extra="forbid")

    description: StrictStr = ""
    interior_walls: StrictStr | None = None
    exterior_walls: StrictStr | None = None


class _FileModel(BaseModel):
    model_config = ConfigDict(extra="forbid")

    version: StrictInt
    replace_defaults: StrictBool = False
    site: _SiteModel | None = None
    rule: list[dict[str, Any]] = []


_RULE_KEYS = tuple(_RuleModel.model_fields)


@dataclass(frozen=True)
class _RuleFile:
    path: Path
    replace_defaults: bool
    rules: tuple[NamingRule, ...]
    lines: tuple[int | None, ...]
    site: str = ""


def default_rules_path() -> Path:
    """The packaged default rules file."""
    return material_tables_dir() / DEFAULT_RULES_FILENAME


def _read_text(path: Path) -> str:
    return read_limited_text(path, "naming rules file", ConfigError, _MAX_FILE_BYTES)


def _parse_toml(text: str, path: Path) -> dict[str, Any]:
    return parse_toml(text, path, ConfigError)


def _rule_lines(text: str) -> list[int]:
    """1-based line numbers of the ``[[rule]]`` headers, in order."""
    return [i for i, line in enumerate(text.splitlines(), 1) if _RULE_HEADER_RE.match(line)]


def _suggest(word: str, choices: Sequence[str]) -> str:
    close = difflib.get_close_matches(word, choices, n=1, cutoff=0.6)
    return f'; did you mean "{close[0]}"?' if close else ""


def _pydantic_problem(exc: ValidationError, allowed: Sequence[str]) -> tuple[str, str | None]:
    """The first error of ``exc`` as ``(message, hint)``."""
    err = exc.errors()[0]
    field = ".".join(str(part) for part in err["loc"])
    if err["type"] == "extra_forbidden":
        nested: dict[str, tuple[str, ...]] = {"when": tuple(EvidenceCondition.model_fields)}
        if len(err["loc"]) > 1 and str(err["loc"][0]) in nested:
            key = str(err["loc"][-1])
            keys = nested[str(err["loc"][0])]
            return (
                f'{err["loc"][0]}: unknown key "{key}"{_suggest(key, keys)}',
                f"allowed keys: {', '.join(keys)}",
            )
        key = str(err["loc"][0])
        return f'unknown key "{key}"{_suggest(key, allowed)}', f"allowed keys: {', '.join(allowed)}"
    if err["type"] == "missing":
        return f'missing key "{field}"', None
    return f"{field}: {err['msg']} (got {err.get('input')!r})", None


class _Where:
    """Builds ConfigErrors that name the file, the rule (index and id) and its line."""

    def __init__(self, path: Path, index: int, rule_id: object, line: int | None) -> None:
        self.path, self.index, self.line = path, index, line
        self.label = f"rule #{index + 1}"
        if isinstance(rule_id, str) and rule_id:
            self.label += f' (id "{rule_id}")'

    def error(self, problem: str, hint: str | None = None) -> ConfigError:
        return ConfigError(f"{self.label}: {problem}", path=self.path, line=self.line, hint=hint)


def _check_pattern(where: _Where, i: int, pattern: str) -> None:
    label = f"patterns[{i}] '{pattern}'"
    if not pattern.strip():
        raise where.error(f"patterns[{i}] is empty", hint="an empty regex matches every name")
    try:
        regex = re.compile(pattern, re.IGNORECASE)
    except re.error as exc:
        raise where.error(f"{label} is not a valid regex: {exc}") from None
    if regex.fullmatch(""):
        raise where.error(
            f"{label} matches the empty string, so it matches every name",
            hint="make at least one character required",
        )


def _build_rule(
    raw: dict[str, Any], where: _Where, table: ItuTable, source: str, seen: dict[str, int]
) -> NamingRule:
    try:
        model = _RuleModel.model_validate(raw)
    except ValidationError as exc:
        message, hint = _pydantic_problem(exc, _RULE_KEYS)
        raise where.error(message, hint) from None
    if not _ID_RE.match(model.id):
        raise where.error(
            f'id "{model.id}" is not a kebab-case id',
            hint='use lower-case letters, digits and single hyphens, e.g. "wall-brick"',
        )
    if model.id in seen:
        raise where.error(
            f'duplicate id "{model.id}" (also rule #{seen[model.id] + 1} in this file)'
        )
    if not model.patterns:
        raise where.error("patterns is empty", hint="give at least one regex")
    for i, pattern in enumerate(model.patterns):
        _check_pattern(where, i, pattern)
    if model.category not in CATEGORIES:
        raise where.error(
            f'unknown category "{model.category}"{_suggest(model.category, CATEGORIES)}',
            hint=f"categories: {', '.join(CATEGORIES)}",
        )
    if not model.materials:
        raise where.error("materials is empty", hint="list ITU materials in order of preference")
    for i, name in enumerate(model.materials):
        try:
            table.get(name)
        except MaterialError as exc:
            raise where.error(f"materials[{i}]: {exc.message}", hint=exc.hint) from None
        if name in model.materials[:i]:
            raise where.error(f'materials lists "{name}" twice')
    thickness = float(model.thickness_m)
    if not 0.0 < thickness <= MAX_THICKNESS_M:
        raise where.error(
            f"thickness_m must be > 0 and <= {MAX_THICKNESS_M:g} m, got {model.thickness_m!r}"
        )
    return NamingRule(
        id=model.id,
        patterns=tuple(model.patterns),
        category=model.category,
        materials=tuple(model.materials),
        thickness_m=thickness,
        description=model.description,
        source=source,
        when=model.when,
    )


def _read_rule_file(path: Path, table: ItuTable) -> _RuleFile:
    text = _read_text(path)
    data = _parse_toml(text, path)
    hint = f"start the file with: version = {FORMAT_VERSION}"
    top = validate_model(data, _FileModel, path=path, hints={"version": hint})
    if top.version != FORMAT_VERSION:
        raise ConfigError(
            f"unsupported naming rules version {top.version}",
            path=path,
            hint=f"this scenekit reads version = {FORMAT_VERSION}",
        )
    headers = _rule_lines(text)
    lines = tuple(
        headers[i] if len(headers) == len(top.rule) else None for i in range(len(top.rule))
    )
    seen: dict[str, int] = {}
    rules: list[NamingRule] = []
    for i, raw in enumerate(top.rule):
        where = _Where(path, i, raw.get("id"), lines[i])
        rule = _build_rule(raw, where, table, str(path), seen)
        seen[rule.id] = i
        rules.append(rule)
    site_rules = _site_rules(top.site, path, table) if top.site is not None else []
    return _RuleFile(
        path,
        top.replace_defaults,
        tuple(site_rules + rules),
        tuple([None] * len(site_rules)) + lines,
        top.site.description if top.site is not None else "",
    )


_WALL_PATTERN = "(?<![a-z])walls?(?![a-z])"


def _site_rules(site: _SiteModel, path: Path, table: ItuTable) -> list[NamingRule]:
    """``[site] interior_walls / exterior_walls`` as evidence rules, before the file's own.

    They decide scanned walls by the ``exterior`` evidence; their thickness is typical, so a
    measured one still wins.
    """
    out = []
    for key, exterior, thickness in (
        ("interior_walls", False, 0.12),
        ("exterior_walls", True, 0.25),
    ):
        material = getattr(site, key)
        if material is None:
            continue
        try:
            table.get(material)
        except MaterialError as exc:
            raise ConfigError(f"site.{key}: {exc.message}", path=path, hint=exc.hint) from None
        out.append(
            NamingRule(
                id=f"site-{key.replace('_', '-')}",
                patterns=(_WALL_PATTERN,),
                category="wall",
                materials=(material,),
                thickness_m=thickness,
                description=f"[site] {key} = {material}"
                + (f" ({site.description})" if site.description else ""),
                source=str(path),
                when=EvidenceCondition(exterior=exterior),
                typical_thickness=True,
            )
        )
    return out


def load_naming_rules(
    extra: Sequence[Path] = (),
    *,
    include_default: bool = True,
    table: ItuTable | None = None,
) -> NamingRules:
    """Load the rules: the files in ``extra`` (in that order), then the defaults.

    A user rule with the ``id`` of a default rule replaces that rule where it stands; a user
    file with ``replace_defaults = true`` (or ``include_default=False``) leaves the defaults
    out. Materials are checked against ``table`` (default: :func:`load_itu_table`). Any
    problem raises ConfigError naming the file, the rule and the line.
    """
    if table is None:
        table = load_itu_table()
    user_files = [_read_rule_file(Path(p), table) for p in extra]
    use_defaults = include_default and not any(f.replace_defaults for f in user_files)
    defaults = _read_rule_file(default_rules_path(), table).rules if use_defaults else ()
    default_ids = {rule.id for rule in defaults}

    front: list[NamingRule] = []
    replacements: dict[str, NamingRule] = {}
    seen: dict[str, Path] = {}
    for file in user_files:
        for rule, line in zip(file.rules, file.lines, strict=True):
            if rule.id in seen:
                raise ConfigError(
                    f'rule id "{rule.id}" is already defined in {seen[rule.id]}',
                    path=file.path,
                    line=line,
                    hint="give one of them another id",
                )
            seen[rule.id] = file.path
            if rule.id in default_ids:
                replacements[rule.id] = rule
            else:
                front.append(rule)
    merged = front + [replacements.get(rule.id, rule) for rule in defaults]
    return NamingRules(merged, site=" ".join(f.site for f in user_files if f.site))
