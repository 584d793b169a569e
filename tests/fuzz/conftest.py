"""Fuzz targets print how many inputs each one tried (and how many ended in a one-line error)."""

from __future__ import annotations

import pytest

from .support import COUNTS, ERRORS, KNOWN, PROFILE


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    """One line per fuzz target: inputs tried, of which refused with a one-line error."""
    if not COUNTS:
        return
    terminalreporter.section(f"fuzz targets (profile {PROFILE})")
    for target in sorted(COUNTS):
        terminalreporter.write_line(
            f"{target}: {COUNTS[target]} inputs, {ERRORS[target]} refused with a one-line error"
        )
    for (target, exc, site), n in sorted(KNOWN.items()):
        terminalreporter.write_line(f"{target}: KNOWN CRASH {exc} in {site}, hit {n} times")
