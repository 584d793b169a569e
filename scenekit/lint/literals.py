"""Text every match of a regex must contain: a cheap, exact prefilter before a costly search.

:func:`required` reads a pattern with the ``re`` module's own parser and returns strings
(lowercase) such that every match of the pattern, searched case-insensitively in a
lowercase ASCII string, contains one of them; or None when it cannot tell (a pattern that
may match without any literal, such as ``\\d+``). A string that contains none of them
cannot match, so the search is skipped; one that contains one is searched as before. The
prefilter never changes an answer, only how often the regex engine runs (``str.find`` of a
few words over many names costs a fraction of one regex search per name).

The analysis is conservative: anything it does not model (classes, backreferences,
conditionals, optional parts) ends a run of literals; zero-width assertions are skipped.
"""

from __future__ import annotations

import functools
import importlib
import re
from collections.abc import Iterable, Sequence
from typing import Any

MAX_STRINGS = 64
"""A literal set grows by products (``t(?:ü|ue)r``) up to this many strings."""

_parser: Any = importlib.import_module("re._parser")  # the parser ``re.compile`` uses
_ZERO_WIDTH = frozenset({_parser.AT, _parser.ASSERT, _parser.ASSERT_NOT})
_REPEATS = frozenset({_parser.MAX_REPEAT, _parser.MIN_REPEAT, _parser.POSSESSIVE_REPEAT})

Strings = frozenset[str]
Found = tuple[Strings | None, Strings | None]
"""(every text the node can match, if few and all literal; strings one of which every
match contains, if known)."""


@functools.cache
def required(pattern: str) -> Strings | None:
    """Strings one of which every case-insensitive match of ``pattern`` contains (None:
    unknown). Only strings of ASCII characters can ever occur in an ASCII text."""
    try:
        tree = _parser.parse(pattern, re.IGNORECASE)
    except (re.error, RecursionError, ValueError, TypeError):
        return None
    exact, some = _sequence(tree.data)
    best = exact if exact is not None else some
    return best if best is not None and _score(best) > 0 else None


def parts(strings: Iterable[str]) -> Strings:
    """The longest ``_``-free piece of each string: ``itu_concrete`` -> ``concrete``.

    A name whose normalised form (``materials.rules.name_keys``) contains ``s`` contains
    each piece of ``s`` (lowercased): normalising only inserts or merges separators.
    """
    return frozenset(max(s.split("_"), key=len) for s in strings)


def _score(strings: Strings) -> int:
    """How well the set filters ASCII text: its shortest ASCII string's length (a set of
    non-ASCII strings never occurs in one)."""
    lengths = [len(s) for s in strings if s.isascii()]
    return min(lengths) if lengths else 1 << 20


def _better(a: Strings | None, b: Strings | None) -> Strings | None:
    if a is None:
        return b
    if b is None:
        return a
    return a if _score(a) >= _score(b) else b


def _product(a: Strings, b: Strings) -> Strings | None:
    if len(a) * len(b) > MAX_STRINGS:
        return None
    return frozenset(x + y for x in a for y in b)


def _sequence(items: Sequence[tuple[Any, Any]]) -> Found:
    """A concatenation: literal runs multiply out; the best run (or item) is required."""
    run: Strings | None = frozenset({""})
    best: Strings | None = None
    whole = True
    for op, av in items:
        if op in _ZERO_WIDTH:
            continue
        exact, some = _node(op, av)
        if exact is not None and run is not None:
            grown = _product(run, exact)
            if grown is None:  # too many strings: close the run, start anew
                best, run, whole = _better(best, run), exact, False
            else:
                run = grown
            continue
        best = _better(best, run)
        best = _better(best, exact if exact is not None else some)
        run, whole = frozenset({""}), False
    best = _better(best, run)
    return (run if whole else None), best


def _node(op: Any, av: Any) -> Found:
    """One parsed item: a literal, a group, an alternation, a repeat; anything else unknown."""
    if op is _parser.LITERAL:
        ch = chr(av)
        if ch.isascii():
            return frozenset({ch.lower()}), None
        return (None, None) if _ascii_twin(ch) else (frozenset({ch}), None)
    if op is _parser.SUBPATTERN:
        return _sequence(av[3].data)
    if op is _parser.ATOMIC_GROUP:
        return _sequence(av.data)
    if op is _parser.BRANCH:
        return _branch([_sequence(alt.data) for alt in av[1]])
    if op in _REPEATS:
        low, high, sub = av
        exact, some = _sequence(sub.data)
        if low < 1:
            return None, None
        inner = exact if exact is not None else some
        if exact is not None and low == high and len(exact) ** low <= MAX_STRINGS:
            out: Strings | None = frozenset({""})
            for _ in range(low):
                out = _product(out, exact) if out is not None else None
            return out, inner
        return None, inner
    return None, None


def _branch(alts: Sequence[Found]) -> Found:
    """An alternation: every branch must name its strings; the union is required."""
    exacts = [e for e, _ in alts]
    exact: Strings | None = None
    if all(e is not None for e in exacts):
        union = frozenset().union(*(e for e in exacts if e is not None))
        exact = union if len(union) <= MAX_STRINGS else None
    somes = [e if e is not None else s for e, s in alts]
    if any(s is None for s in somes):
        return exact, None
    return exact, frozenset().union(*(s for s in somes if s is not None))


@functools.cache
def _ascii_twin(ch: str) -> bool:
    """Whether a non-ASCII character matches an ASCII one case-insensitively (``K``, the
    Kelvin sign, matches ``k``): then it cannot stand for itself in an ASCII text."""
    pat = re.compile(re.escape(ch), re.IGNORECASE)
    return any(pat.fullmatch(chr(c)) for c in range(128))
