"""The summary every scan-bundle importer returns."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["ImportReport"]


@dataclass
class ImportReport:
    """What an importer wrote into a bundle.

    ``source``: the input (path or description); ``scans``: clouds written; ``points``:
    points written over all scans; ``time_span_s``: last minus first scan timestamp [s];
    ``notes``: human-readable remarks (dropped points, subsampling, assumed conventions).
    """

    source: str
    scans: int
    points: int
    time_span_s: float
    notes: list[str] = field(default_factory=list)

    def summary(self) -> str:
        """One line for the CLI: ``<source>: N scans, M points over T s``."""
        return (
            f"{self.source}: {self.scans} scans, {self.points} points over {self.time_span_s:.6g} s"
        )
