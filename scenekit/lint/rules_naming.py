"""SK301: an object's name and its ITU material must agree with the naming rules.

The naming rules suggest materials for *assignment*; most roles (a wall, a floor, a roof)
are legitimately built from many materials, so the lint only holds names to the rules where
the name settles the material: roles in ``STRICT_CATEGORIES`` (a window is glass, unless the
name says frame or sill) and names that spell an ITU type (``wall-itu_brick``).

Matching every name against the rules is the costly part, so names are filtered first: a
name can only be flagged when a strict pattern that refuses its material matches one of its
normalised forms, and such a pattern can only match a name holding one of the words it
requires (:mod:`scenekit.lint.literals`). Those words are looked up for all the names of
one material at once (a ``str.find`` per word over their joined text); a name that holds
one is searched with just the patterns that need it, and only a hit goes to
``NamingRules.match``.
"""

from __future__ import annotations

import functools
import operator
import re
from dataclasses import dataclass
from typing import Any

from scenekit.lint import literals
from scenekit.lint.context import Context, Material, Shape
from scenekit.scene.mitsuba_xml import object_name

STRICT_CATEGORIES = frozenset({"window", "door", "glass"})

_ID = operator.attrgetter("id")
_MATERIAL = operator.attrgetter("material")


@dataclass(frozen=True)
class _Refusing:
    """The strict patterns that refuse one ITU material, indexed by the words they need."""

    needles: tuple[str, ...] | None
    """Every word some pattern needs (None: a pattern needs none, so no name is skipped)."""
    by_needle: dict[str, tuple[str, ...]]
    """The patterns that need each word."""
    unfiltered: tuple[str, ...]
    """The patterns that need no word (always searched)."""
    every: tuple[str, ...]
    """All of them (for names that are not ASCII)."""


_refusing_cache: dict[tuple[int, str], tuple[object, _Refusing]] = {}


def _strict(rule: Any) -> bool:
    return rule.category in STRICT_CATEGORIES or str(rule.id).startswith("itu-")


def _refusing(rules: Any, material: str) -> _Refusing:
    """:class:`_Refusing` for ``material`` (built once per rule set and material)."""
    key = (id(rules), material)
    found = _refusing_cache.get(key)
    if found is not None and found[0] is rules:
        return found[1]
    every = tuple(
        dict.fromkeys(
            p
            for r in rules
            if _strict(r) and r.materials and material not in r.materials
            for p in r.patterns
        )
    )
    by_needle: dict[str, list[str]] = {}
    unfiltered: list[str] = []
    for pattern in every:
        words = _words(pattern)
        if words is None:
            unfiltered.append(pattern)
        for word in words or ():
            by_needle.setdefault(word, []).append(pattern)
    refusing = _Refusing(
        None if unfiltered else tuple(sorted(by_needle)),
        {w: tuple(ps) for w, ps in by_needle.items()},
        tuple(unfiltered),
        every,
    )
    _refusing_cache[key] = (rules, refusing)
    return refusing


def _words(pattern: str) -> tuple[str, ...] | None:
    """Lowercase ASCII words one of which every name a pattern can match contains (empty:
    it matches no ASCII name; None: unknown, or a word would hold a NUL)."""
    needed = literals.required(pattern)
    if needed is None:
        return None
    words = [w for w in literals.parts(needed) if w.isascii()]  # others never occur
    if not all(w and "\0" not in w for w in words):
        return None
    return tuple(sorted(words))


@functools.cache
def _compiled(pattern: str) -> re.Pattern[str]:
    return re.compile(pattern, re.IGNORECASE)


def _filtered(refusing: _Refusing, names: list[str]) -> list[bool]:
    """For each object id (or name): whether it holds a word some refusing pattern needs
    (False: no such pattern can match its name). ASCII ids are searched as one joined text,
    a ``str.find`` per word; others always pass."""
    if refusing.needles is None:
        return [True] * len(names)
    text = "\0".join(names)
    if not text.isascii() or text.count("\0") != len(names) - 1:
        return [not n.isascii() or _holds(refusing, n.lower()) for n in names]
    keep = [False] * len(names)
    text = text.lower()
    for needle in refusing.needles:  # (no needle holds a NUL)
        k, done = 0, 0
        at = text.find(needle)
        while at >= 0:
            k += text.count("\0", done, at)  # the name the hit is in
            keep[k] = True
            done = text.find("\0", at)
            if done < 0:
                break
            at = text.find(needle, done)
    return keep


def _holds(refusing: _Refusing, low: str) -> bool:
    """Whether the lowercased ASCII ``low`` holds a word some refusing pattern needs."""
    return any(n in low for n in refusing.needles or ())


def _may_flag_name(refusing: _Refusing, name: str) -> bool:
    """Whether a pattern refusing the material matches ``name``'s normalised forms (then
    the naming rules may flag it): only the patterns whose words it holds are searched."""
    from scenekit.materials.rules import name_keys

    if name.isascii():
        low = name.lower()
        words = [w for w in refusing.by_needle if w in low]
        patterns = dict.fromkeys(
            [*refusing.unfiltered, *(p for w in words for p in refusing.by_needle[w])]
        )
    else:
        patterns = dict.fromkeys(refusing.every)
    if not patterns:
        return False
    short, full = name_keys(name)
    keys = (short,) if short == full else (short, full)
    return any(_compiled(p).search(k) for p in patterns for k in keys)


def _candidates(ctx: Context, rules: Any) -> list[tuple[Shape, str, Material]]:
    """Objects the naming rules may flag: (shape, name, ITU material), by material. Shapes
    are grouped by material and their ids filtered per group (:func:`_filtered`: an id
    holds its object name); the names that pass are searched one by one. (Findings are
    sorted by position afterwards: the order here does not matter.)"""
    groups: dict[Material | None, list[Shape]] = {}
    for shape, m in zip(ctx.shapes, map(_MATERIAL, ctx.shapes), strict=True):
        group = groups.get(m)
        if group is None:
            groups[m] = [shape]
        else:
            group.append(shape)
    found: list[tuple[Shape, str, Material]] = []
    for m, group in groups.items():
        if m is None or m.itu_type is None or not m.is_itu:
            continue
        refusing = _refusing(rules, m.itu_type)
        if not refusing.every:
            continue
        ids = list(map(_ID, group))
        if None in ids:
            group = [s for s in group if s.id is not None]
            ids = list(map(_ID, group))
        for shape, sid, ok in zip(group, ids, _filtered(refusing, ids), strict=True):
            if ok:
                name = object_name(sid)
                if _may_flag_name(refusing, name):
                    found.append((shape, name, m))
    return found


def check(ctx: Context) -> None:
    """Report objects whose name's category does not accept their ITU material."""
    rules: Any = ctx.settings.naming_rules
    if rules is None:
        return
    for shape, name, m in _candidates(ctx, rules):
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
