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
from typing import Literal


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
    """A fix as byte edits, with ruff's applicability.

    ``safe``: cannot change what Sionna RT computes; ``--fix`` applies it. ``unsafe``: changes
    the physics to what the author most likely meant; offered only with ``--unsafe-fixes``
    (the engine drops it from findings otherwise, so plain ``--fix`` never applies it).
    """

    description: str
    edits: tuple[Edit, ...]
    applicability: Literal["safe", "unsafe"] = "safe"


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
    hidden_fix: bool = False  # an unsafe fix exists but --unsafe-fixes is off

    @property
    def name(self) -> str:
        """The rule's kebab-case name."""
        from scenekit.lint.registry import RULES

        return RULES[self.code].name

    def sort_key(self) -> tuple[str, int, int, str]:
        """Order by file, line, column, code."""
        return (str(self.path), self.start.line, self.start.column, self.code)
