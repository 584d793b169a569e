"""Shared fixtures: real Sionna RT on the CPU, the bundled example scenes, scratch folders.

Also the skip gate: every run lists its skipped tests with their reasons (addopts ``-ra``
includes ``-rs``; the hooks below add an "unexpected skips" section), and a run in which a test
is skipped for any reason not in :data:`ALLOWED_SKIP_REASONS` (hardware this machine has or
lacks) fails, even when everything else passed. A test skipped because Chromium
or libLLVM 15 is missing would otherwise check nothing, silently. ``make system-deps`` installs
what the skipped tests need; ``SCENEKIT_ALLOW_SKIPS=1`` lets a local run pass regardless (the
skips are still listed). Deselecting (``-k``, ``-m``, a file or a node id) is not skipping:
a subset fails only when a test in it is really skipped.
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path
from types import ModuleType

import pytest

from scenekit.rt.examples import SIONNA_SCENES, sionna_example_xml

__all__ = [
    "ALLOWED_SKIP_PREFIXES",
    "ALLOWED_SKIP_REASONS",
    "ENV_ALLOW_SKIPS",
    "SIONNA_SCENES",
    "SKIP_GPU_PRESENT",
    "sionna_scene_xml",
]

SKIP_GPU_PRESENT = "this machine has a usable GPU"
"""Reason of the CPU-fallback tests (tests/test_backend.py) that cannot run where CUDA works."""

ALLOWED_SKIP_REASONS: frozenset[str] = frozenset({SKIP_GPU_PRESENT})
"""The only skip reasons (exact text) a run accepts: hardware, which no install step changes."""

ALLOWED_SKIP_PREFIXES: tuple[str, ...] = ("real data ",)
"""Reasons starting with these pass too: the real scans live outside the repository by policy
(``../shared/data``, never copied in), so a machine without them lacks data, not an install
step; tests/scan/test_real.py says which folder was missing."""

ENV_ALLOW_SKIPS = "SCENEKIT_ALLOW_SKIPS"
"""Set to 1 to let a run with unexpected skips pass (they are still listed)."""

_UNEXPECTED_SKIPS: list[tuple[str, str]] = []
"""(node id, reason) of each skip this run that is not allow-listed."""


def sionna_scene_xml(name: str) -> Path:
    """Path of a bundled Sionna RT example scene (skips when sionna-rt is absent)."""
    if importlib.util.find_spec("sionna") is None:
        pytest.skip("sionna-rt is not installed")
    return sionna_example_xml(name)


@pytest.fixture(scope="session")
def rt() -> ModuleType:
    """``sionna.rt``, imported through scenekit's backend (LLVM on this machine)."""
    from scenekit.rt.backend import import_sionna_rt

    return import_sionna_rt()


# --- the skip gate ------------------------------------------------------------------------


def _skip_reason(report: pytest.TestReport | pytest.CollectReport) -> str:
    longrepr = report.longrepr
    text = str(longrepr[2]) if isinstance(longrepr, tuple) else str(longrepr)
    return text.removeprefix("Skipped: ")


def _allow_skips() -> bool:
    return os.environ.get(ENV_ALLOW_SKIPS, "").strip().lower() in ("1", "true", "yes")


def _record_skip(report: pytest.TestReport | pytest.CollectReport) -> None:
    if not report.skipped or hasattr(report, "wasxfail"):
        return  # an xfail is reported as skipped; it is not one
    reason = _skip_reason(report)
    if reason not in ALLOWED_SKIP_REASONS and not reason.startswith(ALLOWED_SKIP_PREFIXES):
        _UNEXPECTED_SKIPS.append((report.nodeid, reason))


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    _record_skip(report)


def pytest_collectreport(report: pytest.CollectReport) -> None:
    _record_skip(report)  # a whole module skipped (pytest.importorskip at module level)


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Fail a run that passed but skipped a test for a reason not allow-listed."""
    if _UNEXPECTED_SKIPS and not _allow_skips() and session.exitstatus == pytest.ExitCode.OK:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_terminal_summary(
    terminalreporter: pytest.TerminalReporter, exitstatus: int, config: pytest.Config
) -> None:
    skips = _UNEXPECTED_SKIPS
    if not skips:
        return
    allowed = _allow_skips()
    terminalreporter.section("unexpected skips", sep="=", red=not allowed, yellow=allowed)
    for nodeid, reason in skips:
        terminalreporter.line(f"{nodeid}: {reason}")
    if allowed:
        terminalreporter.line(f"{ENV_ALLOW_SKIPS}=1: the run does not fail on them.")
    else:
        terminalreporter.line(
            f"The run fails on these {len(skips)} skip(s): only {sorted(ALLOWED_SKIP_REASONS)} "
            "may be skipped. Install what they need (make system-deps; README, Development), "
            f"or set {ENV_ALLOW_SKIPS}=1 to let a local run pass."
        )
