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

_prefilters: dict[tuple[int, str], tuple[object, list[re.Pattern[str]]]] = {}
_BACKREF = re.compile(r"\\[1-9]|\(\?P=")


def _strict(rule: Any) -> bool:
    return rule.category in STRICT_CATEGORIES or str(rule.id).startswith("itu-")


def _compile(raw: list[str]) -> list[re.Pattern[str]]:
    if raw and not any(_BACKREF.search(p) for p in raw):
        try:  # one alternation: a single search per name
            return [re.compile("|".join(f"(?:{p})" for p in raw), re.IGNORECASE)]
        except re.error:
            pass
    return [re.compile(p, re.IGNORECASE) for p in raw]


def _prefilter(rules: Any, material: str) -> list[re.Pattern[str]]:
    """Patterns of the strict rules that do not accept ``material``.

    A name none of them matches cannot be flagged, whatever rule matches it first: the
    first match is then either not strict, or strict and accepting the material.
    """
    key = (id(rules), material)
    found = _prefilters.get(key)
    if found is not None and found[0] is rules:
        return found[1]
    raw = [
        p
        for r in rules
        if _strict(r) and r.materials and material not in r.materials
        for p in r.patterns
    ]
    pats = _compile(raw)
    _prefilters[key] = (rules, pats)
    return pats


def check(ctx: Context) -> None:
    """Report objects whose name's category does not accept their ITU material."""
    rules: Any = ctx.settings.naming_rules
    if rules is None:
        return
    from scenekit.materials.rules import normalise_name

    for shape in ctx.shapes:
        m = shape.material
        name = shape.object_name
        if m is None or name is None or not m.is_itu or m.itu_type is None:
            continue
        short, full = normalise_name(name), normalise_name(name, strip_suffix=False)
        keys = (short,) if short == full else (short, full)
        if not any(p.search(k) for p in _prefilter(rules, m.itu_type) for k in keys):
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
