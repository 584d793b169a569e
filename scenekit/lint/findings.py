"""Findings are data: a rule code, a message, a position, and maybe a fix.

Positions are 1-based lines and 1-based columns counted in characters (Unicode code
points) on the decoded line; ``end`` is exclusive (the column after the last character),
as SARIF wants it. ``offset`` is the byte offset of the start in the file, used to match
suppressions and to order findings.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path


class Severity(StrEnum):
    """How bad a finding is; SARIF's vocabulary (``none`` means off)."""

    ERROR = "error"
    WARNING = "warning"
    NOTE = "note"

    @property
    def rank(self) -> int:
        """2 for error, 1 for warning, 0 for note."""
        return {"error": 2, "warning": 1, "note": 0}[self.value]


@dataclass(frozen=True)
class Edit:
    """Replace ``data[start:end]`` (byte offsets) with ``text``."""

    start: int
    end: int
    text: bytes


@dataclass(frozen=True)
class Fix:
    """A safe fix: byte edits that cannot change what Sionna RT computes."""

    description: str
    edits: tuple[Edit, ...]


@dataclass(frozen=True)
class Position:
    """1-based line and column (characters)."""

    line: int
    column: int


@dataclass
class Finding:
    """One lint result."""

    code: str
    message: str
    path: Path
    start: Position
    end: Position
    offset: int = 0
    severity: Severity = Severity.ERROR
    fix: Fix | None = None
    related: list[str] = field(default_factory=list)

    @property
    def name(self) -> str:
        """The rule's kebab-case name."""
        from scenekit.lint.registry import RULES

        return RULES[self.code].name

    def sort_key(self) -> tuple[str, int, int, str]:
        """Order by file, line, column, code."""
        return (str(self.path), self.start.line, self.start.column, self.code)
