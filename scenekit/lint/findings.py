"""Findings are data: a rule code, a message, a position, and maybe a fix.

Positions are 1-based lines and 1-based columns counted in characters (Unicode code
points) on the decoded line; ``end`` is exclusive (the column after the last character),
as SARIF wants it. ``offset`` is the byte offset of the start in the file, used to match
suppressions and to order findings.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from scenekit.lint.severity import Severity

__all__ = ["Edit", "Finding", "Fix", "Position", "Severity"]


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
