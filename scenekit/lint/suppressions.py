"""Inline suppressions as XML comments, and the SK9xx findings about them.

    <!-- scenekit: file-ignore[SK116] legacy scene, tracked in #42 -->
    <!-- scenekit: ignore[SK109, zero-thickness] glass pane modelled as a sheet -->
    <bsdf ...>                              (an own-line ignore covers the next element)
    <float name="thickness" value="0"/>  <!-- scenekit: ignore[SK109] -->  (same line)
    <!-- scenekit: disable[SK301] --> ... <!-- scenekit: enable[SK301] -->

Codes or kebab names are required, separated by commas; text after ``]`` is a free reason.
A covered element includes its children. XML comments cannot hold ``--``, so the syntax
has none.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Container
from dataclasses import dataclass, field

from scenekit.lint.findings import Edit, Finding, Fix, Position
from scenekit.lint.fixes import whole_lines_span
from scenekit.lint.locator import Comment, Locator
from scenekit.lint.registry import lookup

_PREFIX = re.compile(r"^\s*scenekit\s*:", re.I)
_DIRECTIVE = re.compile(
    r"^\s*scenekit\s*:\s*(?P<kind>ignore|disable|enable|file-ignore)\s*\[(?P<codes>[^\]]*)\](?P<reason>.*)$",
    re.I | re.S,
)
UNSUPPRESSIBLE = frozenset({"SK902"})


@dataclass
class Directive:
    """One parsed suppression comment."""

    comment: Comment
    kind: str
    codes: list[str]
    ranges: list[tuple[int, int]] = field(default_factory=list)
    used: set[str] = field(default_factory=set)
    partners: dict[str, Directive] = field(default_factory=dict)  # disable <-> enable per code


Report = Callable[[str, int, int, str, Fix | None], None]


def parse(locator: Locator, report: Report) -> list[Directive]:
    """Parse every ``scenekit:`` comment; report SK902/SK903 through ``report``."""
    out: list[Directive] = []
    open_ranges: dict[str, Directive] = {}
    size = len(locator.data)
    for c in locator.comments:
        if not _PREFIX.match(c.text):
            continue
        m = _DIRECTIVE.match(c.text)
        if m is None:
            report(
                "SK902",
                c.start,
                c.end,
                "malformed suppression; write e.g. <!-- scenekit: ignore[SK109] reason -->",
                None,
            )
            continue
        kind = m.group("kind").lower()
        tokens = [t.strip() for t in m.group("codes").split(",") if t.strip()]
        if not tokens:
            report("SK902", c.start, c.end, f"{kind}[] names no rule codes", None)
            continue
        codes: list[str] = []
        bad = False
        for t in tokens:
            rule = lookup(t)
            if rule is None:
                report("SK902", c.start, c.end, f'unknown rule "{t}" in suppression', None)
                bad = True
            elif rule.code not in codes:
                codes.append(rule.code)
        if bad:
            continue
        d = Directive(c, kind, codes)
        if kind == "file-ignore":
            d.ranges.append((0, size))
        elif kind == "ignore":
            idx = c.next_tag if c.own_line else c.line_tag
            if idx is None:
                report(
                    "SK902",
                    c.start,
                    c.end,
                    "ignore[...] covers nothing: put it on the line before an element, or after "
                    "a start tag on the same line",
                    None,
                )
                continue
            tag = locator.tags[idx]
            d.ranges.append((tag.start, tag.end))
        elif kind == "disable":
            for code in codes:
                if code in open_ranges:
                    report("SK903", c.start, c.end, f"{code} is already disabled", None)
                else:
                    open_ranges[code] = d
        else:  # enable
            for code in codes:
                start = open_ranges.pop(code, None)
                if start is None:
                    report(
                        "SK903", c.start, c.end, f"enable[{code}] without a disable[{code}]", None
                    )
                    continue
                start.ranges.append((start.comment.end, c.start))
                start.partners[code] = d
                d.partners[code] = start
        out.append(d)
    for code, d in open_ranges.items():
        d.ranges.append((d.comment.end, size))
        report(
            "SK903",
            d.comment.start,
            d.comment.end,
            f"disable[{code}] is never closed by enable[{code}]; it covers the rest of the file",
            None,
        )
    return out


def apply(directives: list[Directive], findings: list[Finding]) -> list[Finding]:
    """Drop suppressed findings, marking what each directive used."""
    if not directives:
        return findings
    kept: list[Finding] = []
    for f in findings:
        hit = False
        if f.code not in UNSUPPRESSIBLE:
            for d in directives:
                if f.code in d.codes and any(a <= f.offset < b for a, b in d.ranges):
                    d.used.add(f.code)
                    hit = True
        if not hit:
            kept.append(f)
    return kept


def unused(
    directives: list[Directive], locator: Locator, enabled: Container[str], report: Report
) -> None:
    """SK901 for codes that suppressed nothing (only for rules that ran)."""
    data = locator.data
    for d in directives:
        if d.kind == "enable":
            continue
        stale = [c for c in d.codes if c not in d.used and c in enabled]
        if not stale:
            continue
        keep = [c for c in d.codes if c not in stale]
        edits = [_rewrite(data, d, keep)]
        partners: dict[int, Directive] = {}
        for code in stale:
            partner = d.partners.get(code)
            if partner is not None:
                partners[id(partner)] = partner
        for partner in partners.values():
            edits.append(_rewrite(data, partner, [c for c in partner.codes if c not in stale]))
        fix = Fix(f"remove unused suppression of {', '.join(stale)}", tuple(edits))
        report(
            "SK901",
            d.comment.start,
            d.comment.end,
            f"{d.kind}[{', '.join(stale)}] suppresses nothing here; remove it",
            fix,
        )


def _rewrite(data: bytes, d: Directive, keep: list[str]) -> Edit:
    c = d.comment
    if not keep:
        s, e = whole_lines_span(data, c.start, c.end)
        if (s, e) == (c.start, c.end):
            # a trailing comment: also drop the whitespace before it
            while s > 0 and data[s - 1 : s] in (b" ", b"\t"):
                s -= 1
        return Edit(s, e, b"")
    m = _DIRECTIVE.match(c.text)
    assert m is not None
    text = f"<!--{c.text[: m.start('codes')]}{', '.join(keep)}{c.text[m.end('codes') :]}-->"
    return Edit(c.start, c.end, text.encode("utf-8"))


def position_report(locator: Locator, sink: list[Finding], path: object) -> Report:
    """A ``Report`` that appends findings at byte spans to ``sink``."""
    from pathlib import Path

    assert isinstance(path, Path)

    def report(code: str, start: int, end: int, message: str, fix: Fix | None) -> None:
        sink.append(
            Finding(
                code=code,
                message=message,
                path=path,
                start=locator.position(start),
                end=locator.position(end),
                offset=start,
                fix=fix,
            )
        )

    return report


__all__ = ["Directive", "Position", "apply", "parse", "position_report", "unused"]
