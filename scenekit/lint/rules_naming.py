"""SK301: an object's name and its ITU material must agree with the naming rules.

The naming rules suggest materials for *assignment*; most roles (a wall, a floor, a roof)
are legitimately built from many materials, so the lint only holds names to the rules where
the name settles the material: roles in ``STRICT_CATEGORIES`` (a window is glass, unless the
name says frame or sill) and names that spell an ITU type (``wall-itu_brick``).
"""

from __future__ import annotations

import re
from typing import Any

from scenekit.lint.context import Context

STRICT_CATEGORIES = frozenset({"window", "door", "glass"})

_prefilters: dict[tuple[int, str], tuple[object, list[re.Pattern[str]], bool]] = {}
_BACKREF = re.compile(r"\\[1-9]|\(\?P=")
_DIGIT_AWARE = re.compile(r"\d|\\[dDwWbBsS0-9]|\{|\.(?![*+])|\[(?:\^|[^\]]*[\d\\])")
"""Regex syntax that can tell ``_12_`` from ``_0_``: digits, ``\\d``/``\\w``, counts, a lone
``.``, and character classes that are negated or hold digits or escapes."""
_DIGITS = re.compile(r"\d+")
_verdicts: dict[tuple[int, str, str], bool] = {}


def _strict(rule: Any) -> bool:
    return rule.category in STRICT_CATEGORIES or str(rule.id).startswith("itu-")


def _compile(raw: list[str]) -> list[re.Pattern[str]]:
    if raw and not any(_BACKREF.search(p) for p in raw):
        try:  # one alternation: a single search per name
            return [re.compile("|".join(f"(?:{p})" for p in raw), re.IGNORECASE)]
        except re.error:
            pass
    return [re.compile(p, re.IGNORECASE) for p in raw]


def _prefilter(rules: Any, material: str) -> tuple[list[re.Pattern[str]], bool]:
    """Patterns of the strict rules that do not accept ``material``, and whether they are
    blind to the value of digit runs (then ``element_12`` and ``element_7`` share a verdict).

    A name none of them matches cannot be flagged, whatever rule matches it first: the
    first match is then either not strict, or strict and accepting the material.
    """
    key = (id(rules), material)
    found = _prefilters.get(key)
    if found is not None and found[0] is rules:
        return found[1], found[2]
    raw = [
        p
        for r in rules
        if _strict(r) and r.materials and material not in r.materials
        for p in r.patterns
    ]
    pats = _compile(raw)
    blind = not any(_DIGIT_AWARE.search(p) for p in raw)
    _prefilters[key] = (rules, pats, blind)
    return pats, blind


def _may_flag(rules: Any, material: str, keys: tuple[str, ...]) -> bool:
    """Whether any strict pattern that refuses ``material`` matches one of ``keys``."""
    pats, blind = _prefilter(rules, material)
    if not blind:
        return any(p.search(k) for p in pats for k in keys)
    memo = (id(rules), material, "\0".join(_DIGITS.sub("0", k) for k in keys))
    hit = _verdicts.get(memo)
    if hit is None:
        hit = any(p.search(k) for p in pats for k in keys)
        if len(_verdicts) > 100_000:
            _verdicts.clear()
        _verdicts[memo] = hit
    return hit


def check(ctx: Context) -> None:
    """Report objects whose name's category does not accept their ITU material."""
    rules: Any = ctx.settings.naming_rules
    if rules is None:
        return
    from scenekit.materials.rules import name_keys

    for shape in ctx.shapes:
        m = shape.material
        name = shape.object_name
        if m is None or name is None or not m.is_itu or m.itu_type is None:
            continue
        short, full = name_keys(name)
        keys = (short,) if short == full else (short, full)
        if not _may_flag(rules, m.itu_type, keys):
            continue
        match = rules.match(name)
        if match is None:
            continue
        rule = match.rule
        if not _strict(rule):
            continue
        accepted = list(rule.materials)
        if not accepted or m.itu_type in accepted:
            continue
        ctx.report(
            "SK301",
            shape.elem,
            f'object "{name}" looks like a {rule.category} (naming rule "{rule.id}") but its '
            f'material "{m.id}" is ITU "{m.itu_type}"; expected {" or ".join(accepted)}',
            attr="id",
        )
