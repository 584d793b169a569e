"""One exception hierarchy for user mistakes.

Findings (lint results) are data, not exceptions. A ``ScenekitError`` is a user error: it
carries a one-line message that says what is wrong, where, and how to fix it, and the CLI
turns it into that line on stderr and ``exit_code``. Anything else is a bug and keeps its
traceback.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any


class ScenekitError(Exception):
    """Base class of every user-facing error (exit code 2 unless a subclass says otherwise)."""

    exit_code: int = 2

    def __init__(
        self,
        message: str,
        *,
        path: Path | str | None = None,
        line: int | None = None,
        column: int | None = None,
        hint: str | None = None,
    ) -> None:
        self.message = message
        self.path = Path(path) if path is not None else None
        self.line = line
        self.column = column
        self.hint = hint
        super().__init__(self.one_line())

    def location(self) -> str:
        """``path:line:col`` (as much of it as is known), or an empty string."""
        if self.path is None:
            return ""
        loc = str(self.path)
        if self.line is not None:
            loc += f":{self.line}"
            if self.column is not None:
                loc += f":{self.column}"
        return loc

    def one_line(self) -> str:
        """The message as the CLI prints it: ``where: what; hint``, always one line (line
        breaks and other control characters from a file or a library are escaped)."""
        text = self.message
        loc = self.location()
        if loc:
            text = f"{loc}: {text}"
        if self.hint:
            text = f"{text}; {self.hint}"
        if text.isprintable():
            return text
        return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class ConfigError(ScenekitError):
    """A configuration file or command-line option is invalid."""


class SceneFormatError(ScenekitError):
    """A scene file (XML, JSON sidecar) is malformed, unsafe or unsupported."""


class UnsafeSceneError(SceneFormatError):
    """A scene file asks for something we refuse: DTDs, entities, paths escaping the scene folder."""


class MeshError(ScenekitError):
    """A mesh file is missing, unreadable, empty or not made of triangles."""


class MaterialError(ScenekitError):
    """A material is unknown or badly specified."""


class FrequencyError(MaterialError):
    """A material (or scene) is not defined at the requested frequency."""


class BackendError(ScenekitError):
    """The ray-tracing or point-cloud backend cannot run on this machine."""


class OutputExistsError(ScenekitError):
    """The output path exists and overwriting was not allowed."""


class PlausibilityError(ScenekitError):
    """A reconstruction failed a plausibility check at level ``error``; ``findings`` lists them."""

    exit_code = 1

    def __init__(
        self,
        message: str,
        findings: list[dict[str, str]],
        *,
        path: Path | str | None = None,
        hint: str | None = None,
    ) -> None:
        super().__init__(message, path=path, hint=hint)
        self.findings = findings


class LintFailedError(ScenekitError):
    """A pipeline's twin has lint findings at or above ``lint.fail_on``; ``findings`` lists them."""

    def __init__(self, message: str, findings: list[dict[str, Any]], **kw: Any) -> None:
        super().__init__(message, **kw)
        self.findings = findings
