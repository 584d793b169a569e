"""Shared fuzz machinery: the profiles, the outcome check, a hang alarm and the per-target counts.

Profiles (chosen once, when this module is imported):

- ``ci`` (the default): about :data:`CI_EXAMPLES` inputs per target, so ``tests/fuzz`` takes
  well under a minute on 2 cores inside ``make test``;
- ``fuzz`` (``SCENEKIT_FUZZ=1`` or ``HYPOTHESIS_PROFILE=fuzz``, as ``make fuzz`` sets):
  :data:`FUZZ_EXAMPLES` inputs per target.

Both are deterministic (``derandomize=True``, no example database), so CI never flakes on a
new random input; ``make fuzz`` explores the same inputs every run of one hypothesis version.
"""

from __future__ import annotations

import json
import os
import signal
import traceback
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any, TypeVar

from hypothesis import HealthCheck, settings

from scenekit.errors import ScenekitError

T = TypeVar("T")

CI_EXAMPLES = 300
"""Inputs per target in the default profile (split over the target's tests)."""
FUZZ_EXAMPLES = 10_000
"""Inputs per target in the ``fuzz`` profile."""
HANG_SECONDS = 20.0
"""One input taking longer than this is a hang (they are a few KiB; each takes milliseconds)."""

_BASE: dict[str, Any] = {
    "deadline": None,
    "derandomize": True,
    "database": None,
    "print_blob": True,
    "suppress_health_check": list(HealthCheck),
}
settings.register_profile("ci", max_examples=CI_EXAMPLES, **_BASE)
settings.register_profile("fuzz", max_examples=FUZZ_EXAMPLES, **_BASE)


def _profile() -> str:
    if os.environ.get("SCENEKIT_FUZZ", "").strip().lower() in ("1", "true", "yes"):
        return "fuzz"
    return "fuzz" if os.environ.get("HYPOTHESIS_PROFILE", "") == "fuzz" else "ci"


PROFILE = _profile()
settings.load_profile(PROFILE)
TARGET_EXAMPLES = FUZZ_EXAMPLES if PROFILE == "fuzz" else CI_EXAMPLES

COUNTS: Counter[str] = Counter()
"""Inputs tried per target in this run (printed in the terminal summary)."""
ERRORS: Counter[str] = Counter()
"""Inputs per target that ended in the expected one-line error (the rest gave a result)."""
KNOWN: Counter[tuple[str, str, str]] = Counter()
"""(target, exception type, crash site) of known, tolerated crashes: how often each was hit."""


def budget(share: float) -> settings:
    """Settings for a test that takes ``share`` of its target's example budget."""
    return settings(max_examples=max(1, round(TARGET_EXAMPLES * share)))


class Hang(BaseException):
    """An input ran longer than :data:`HANG_SECONDS` (BaseException: no reader may swallow it)."""


@contextmanager
def time_limit(seconds: float = HANG_SECONDS) -> Iterator[None]:
    """Raise :class:`Hang` in the main thread when the block runs longer than ``seconds``."""

    def alarm(signum: int, frame: FrameType | None) -> None:
        raise Hang(f"input took more than {seconds:g} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def check_one_line(exc: BaseException) -> None:
    """The error's message is one non-empty line (and is ``one_line()`` for ScenekitErrors)."""
    text = str(exc)
    assert text.strip(), f"{type(exc).__name__} with an empty message"
    assert "\n" not in text and "\r" not in text, f"multi-line message: {text!r}"
    if isinstance(exc, ScenekitError):
        assert text == exc.one_line(), f"str() {text!r} is not one_line() {exc.one_line()!r}"


def crash_site(exc: BaseException) -> str:
    """``module.function`` of the innermost scenekit frame of ``exc``'s traceback."""
    site = "?"
    for frame, _ in traceback.walk_tb(exc.__traceback__):
        module = str(frame.f_globals.get("__name__", ""))
        if module.startswith("scenekit."):
            site = f"{module}.{frame.f_code.co_name}"
    return site


def outcome(
    target: str,
    call: Callable[[], T],
    expected: tuple[type[Exception], ...] = (ScenekitError,),
    known: frozenset[tuple[str, str]] = frozenset(),
) -> T | Exception:
    """Run ``call``: its result, or the expected one-line error; anything else fails the test.

    ``known`` lists crashes, as (exception type, :func:`crash_site`), that are reported but
    not fixed yet (in code another change owns); they are counted in :data:`KNOWN` instead.
    An expected error with a multi-line message is listed as ``("multi-line <type>", site)``.
    """
    COUNTS[target] += 1
    with time_limit():
        try:
            return call()
        except expected as exc:
            try:
                check_one_line(exc)
            except AssertionError:
                key = (f"multi-line {type(exc).__name__}", crash_site(exc))
                if key not in known:
                    raise
                KNOWN[(target, *key)] += 1
                return exc
            ERRORS[target] += 1
            return exc
        except Exception as exc:
            key = (type(exc).__name__, crash_site(exc))
            if key not in known:
                raise
            KNOWN[(target, *key)] += 1
            return exc


__all__ = [
    "COUNTS",
    "ERRORS",
    "KNOWN",
    "PROFILE",
    "TARGET_EXAMPLES",
    "Hang",
    "budget",
    "check_one_line",
    "crash_site",
    "outcome",
    "time_limit",
    "toml_text",
    "toml_value",
]


# --- TOML text from generated mappings (no TOML writer is a dependency) ---------------------


def _toml_string(text: str) -> str:
    """A TOML basic string (JSON's escapes, which TOML shares, plus DEL)."""
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def toml_value(value: object) -> str:
    """``value`` as a TOML inline value (tables inline, so any nesting is one line)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if value != value:
            return "nan"
        if value in (float("inf"), float("-inf")):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return (
            "{"
            + ", ".join(f"{_toml_string(str(k))} = {toml_value(v)}" for k, v in value.items())
            + "}"
        )
    raise TypeError(f"no TOML form for {type(value).__name__}")


def toml_text(doc: dict[str, Any]) -> str:
    """A mapping as TOML: one ``key = value`` line per top-level key."""
    return "".join(f"{_toml_string(str(k))} = {toml_value(v)}\n" for k, v in doc.items())
