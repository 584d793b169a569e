"""Output formats: text (human, unstable), json, sarif and github (machine, stable).

Every reporter returns a string; the CLI writes it with ``sys.stdout.write`` (never through
a Rich console, which would wrap lines and eat ``[...]``). JSON and SARIF are versioned:
fields are only ever added.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from scenekit._version import __version__
from scenekit.lint.engine import FileResult
from scenekit.lint.findings import Finding, Severity
from scenekit.lint.registry import RULES, all_rules

JSON_VERSION = 1
SARIF_SCHEMA = "https://json.schemastore.org/sarif-2.1.0.json"
INFO_URI = "https://github.com/scenekit/scenekit"


@dataclass
class Summary:
    """Counts over a run."""

    files: int
    skipped: int
    errors: int
    warnings: int
    notes: int
    fixable: int
    fixed: int
    hidden: int = 0  # unsafe fixes not offered (no --unsafe-fixes)

    @property
    def findings(self) -> int:
        """All findings."""
        return self.errors + self.warnings + self.notes

    def text(self) -> str:
        """One human line, e.g. ``Found 3 findings (2 errors, 1 warning) in 2 files.``"""

        def n(k: int, word: str) -> str:
            plural = "es" if word.endswith(("x", "s")) else "s"
            return f"{k} {word}{'' if k == 1 else plural}"

        parts = []
        if self.fixed:
            parts.append(f"Fixed {n(self.fixed, 'finding')}.")
        if self.findings == 0:
            parts.append(f"All clean: {n(self.files, 'scene')} checked.")
        else:
            kinds = [
                n(k, w)
                for k, w in (
                    (self.errors, "error"),
                    (self.warnings, "warning"),
                    (self.notes, "note"),
                )
                if k
            ]
            parts.append(
                f"Found {n(self.findings, 'finding')} ({', '.join(kinds)}) in "
                f"{n(self.files, 'scene')}."
            )
            if self.fixable:
                parts.append(f"{self.fixable} fixable with --fix.")
            if self.hidden:
                parts.append(f"{n(self.hidden, 'hidden fix')} can be enabled with --unsafe-fixes.")
        return " ".join(parts)


def summarise(results: Sequence[FileResult], skipped: int) -> Summary:
    """Count the findings of a run."""
    all_f = [f for r in results for f in r.findings]
    return Summary(
        files=len(results),
        skipped=skipped,
        errors=sum(f.severity is Severity.ERROR for f in all_f),
        warnings=sum(f.severity is Severity.WARNING for f in all_f),
        notes=sum(f.severity is Severity.NOTE for f in all_f),
        fixable=sum(f.fix is not None for f in all_f),
        fixed=sum(r.fixed for r in results),
        hidden=sum(f.hidden_fix for f in all_f),
    )


def display_path(path: Path) -> str:
    """The path relative to the working folder when it lies inside it, POSIX style."""
    return _display_path(path, Path.cwd())


@functools.lru_cache(maxsize=4096)
def _display_path(path: Path, cwd: Path) -> str:
    """:func:`display_path`, resolved once per (path, working folder), not once per finding."""
    try:
        return path.resolve().relative_to(cwd.resolve()).as_posix()
    except (ValueError, OSError):
        return path.as_posix()


def _findings(results: Sequence[FileResult]) -> list[Finding]:
    out = [f for r in results for f in r.findings]
    out.sort(key=Finding.sort_key)
    return out


# -- text --------------------------------------------------------------------------------

_COLOURS = {Severity.ERROR: "\x1b[31m", Severity.WARNING: "\x1b[33m", Severity.NOTE: "\x1b[36m"}
_BOLD, _DIM, _RESET = "\x1b[1m", "\x1b[2m", "\x1b[0m"


MAX_TEXT_PER_RULE = 200
"""The text report shows at most this many findings of one rule, then one line with the rest
(as compilers do); ``--format json``/``sarif``/``github`` always carry every finding."""


def text(
    results: Sequence[FileResult], *, colour: bool = False, per_rule: int = MAX_TEXT_PER_RULE
) -> str:
    """``path:line:col: SK102 [unknown-itu-material] message`` per finding.

    After ``per_rule`` findings of one code, the rest of that code is one summary line.
    """
    lines = []
    shown: dict[str, int] = {}
    hidden: dict[str, int] = {}
    for f in _findings(results):
        if shown.get(f.code, 0) >= per_rule:
            hidden[f.code] = hidden.get(f.code, 0) + 1
            continue
        shown[f.code] = shown.get(f.code, 0) + 1
        loc = f"{display_path(f.path)}:{f.start.line}:{f.start.column}:"
        code = f.code
        name = f"[{RULES[f.code].name}]"
        if colour:
            loc = f"{_BOLD}{loc}{_RESET}"
            code = f"{_BOLD}{_COLOURS[f.severity]}{code}{_RESET}"
            name = f"{_DIM}{name}{_RESET}"
        fix = ""
        if f.fix is not None:
            fix = " (unsafe fix)" if f.fix.applicability == "unsafe" else " (fixable)"
        lines.append(f"{loc} {code} {name} {f.message}{fix}")
    for code, n in hidden.items():
        lines.append(
            f"... and {n} more {code} [{RULES[code].name}] findings not shown "
            f"(first {per_rule} above; --format json lists all)"
        )
    return "".join(line + "\n" for line in lines)


# -- json --------------------------------------------------------------------------------


def _finding_json(f: Finding) -> dict[str, Any]:
    rule = RULES[f.code]
    return {
        "code": f.code,
        "name": rule.name,
        "severity": f.severity.value,
        "message": f.message,
        "path": display_path(f.path),
        "start": {"line": f.start.line, "column": f.start.column},
        "end": {"line": f.end.line, "column": f.end.column},
        "fix": (
            {"applicability": f.fix.applicability, "description": f.fix.description}
            if f.fix is not None
            else None
        ),
        "url": rule.url,
    }


def json_report(results: Sequence[FileResult], skipped: int) -> str:
    """One JSON document: version, tool, summary, findings."""
    s = summarise(results, skipped)
    doc = {
        "version": JSON_VERSION,
        "tool": {"name": "scenekit", "version": __version__},
        "summary": {
            "files": s.files,
            "skipped": s.skipped,
            "findings": s.findings,
            "errors": s.errors,
            "warnings": s.warnings,
            "notes": s.notes,
            "fixable": s.fixable,
            "fixed": s.fixed,
        },
        "findings": [_finding_json(f) for f in _findings(results)],
    }
    return json.dumps(doc, indent=2, ensure_ascii=False) + "\n"


# -- sarif -------------------------------------------------------------------------------


def _artifact(path: Path) -> dict[str, str]:
    shown = display_path(path)
    if Path(shown).is_absolute():
        return {"uri": path.resolve().as_uri()}
    return {"uri": shown, "uriBaseId": "%SRCROOT%"}


def sarif_report(results: Sequence[FileResult]) -> str:
    """A SARIF 2.1.0 log with one run, every rule described, usable by GitHub code scanning."""
    rules = list(all_rules())
    index = {r.code: i for i, r in enumerate(rules)}
    sarif_rules = [
        {
            "id": r.code,
            "name": r.name,
            "shortDescription": {"text": r.summary},
            "fullDescription": {"text": r.why},
            "help": {"text": f"{r.summary}\n\n{r.why}", "markdown": r.explain()},
            "helpUri": r.url,
            "defaultConfiguration": {"level": r.severity.value},
            "properties": {"tags": [r.family, r.sionna]},
        }
        for r in rules
    ]
    sarif_results = []
    for f in _findings(results):
        sarif_results.append(
            {
                "ruleId": f.code,
                "ruleIndex": index[f.code],
                "level": f.severity.value,
                "message": {"text": f.message},
                "locations": [
                    {
                        "physicalLocation": {
                            "artifactLocation": _artifact(f.path),
                            "region": {
                                "startLine": f.start.line,
                                "startColumn": f.start.column,
                                "endLine": f.end.line,
                                "endColumn": max(f.end.column, f.start.column + 1)
                                if f.end.line == f.start.line
                                else f.end.column,
                            },
                        }
                    }
                ],
            }
        )
    doc = {
        "$schema": SARIF_SCHEMA,
        "version": "2.1.0",
        "runs": [
            {
                "tool": {
                    "driver": {
                        "name": "scenekit",
                        "version": __version__,
                        "informationUri": INFO_URI,
                        "rules": sarif_rules,
                    }
                },
                "automationDetails": {"id": "scenekit-lint/"},
                "columnKind": "unicodeCodePoints",
                "invocations": [{"executionSuccessful": True}],
                "results": sarif_results,
            }
        ],
    }
    return json.dumps(doc, indent=2, ensure_ascii=False) + "\n"


# -- github ------------------------------------------------------------------------------


def _esc_data(s: str) -> str:
    return s.replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")


def _esc_prop(s: str) -> str:
    return _esc_data(s).replace(":", "%3A").replace(",", "%2C")


_GH_LEVEL = {Severity.ERROR: "error", Severity.WARNING: "warning", Severity.NOTE: "notice"}


def github_report(results: Sequence[FileResult], skipped: int) -> str:
    """GitHub Actions workflow commands (``::error file=...::message``) plus a summary line.

    GitHub shows at most 10 errors and 10 warnings per step, so upload SARIF for the rest.
    """
    out = []
    for f in _findings(results):
        rule = RULES[f.code]
        props = ",".join(
            [
                f"title={_esc_prop(f'scenekit {f.code} ({rule.name})')}",
                f"file={_esc_prop(display_path(f.path))}",
                f"line={f.start.line}",
                f"col={f.start.column}",
                f"endLine={f.end.line}",
                f"endColumn={f.end.column}",
            ]
        )
        out.append(f"::{_GH_LEVEL[f.severity]} {props}::{_esc_data(f.message)}\n")
    out.append(f"scenekit lint: {summarise(results, skipped).text()}\n")
    return "".join(out)
