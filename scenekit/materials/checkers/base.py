"""The checker interface: what a material checker receives, returns and may raise.

A checker is asked about one *batch* of name classes at a time. It gets the filled
prompt (system and user text), the JSON schema its answer must follow and the classes
themselves, and returns the raw answer text. It never sees or touches the scene: the
review engine parses and validates every answer before anything is applied, so a checker
(built in or from a third-party package) cannot put an unknown material, a material
outside its band or a change to an unlisted class into a scene.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal, Protocol, runtime_checkable

from pydantic import BaseModel, ConfigDict, Field

from scenekit.errors import ScenekitError
from scenekit.materials.checkers.classes import NameClass

__all__ = [
    "CheckRequest",
    "Checker",
    "CheckerConfig",
    "CheckerError",
    "FailureKind",
    "StructuredMode",
]

StructuredMode = Literal["auto", "json_schema", "json_object", "off"]
"""How to ask for JSON: ``auto`` tries a JSON schema, then JSON mode, then plain text."""

FailureKind = Literal[
    "timeout",
    "connection",
    "http",
    "rate-limit",
    "refusal",
    "truncated",
    "bad-response",
    "invalid-json",
    "schema",
    "unknown-class",
    "unknown-material",
    "out-of-band",
    "bad-value",
]
"""Why a batch produced no proposals (the ``kind`` of a report problem)."""


class CheckerError(ScenekitError):
    """A checker could not produce an answer (timeout, HTTP error, rate limit, ...).

    The review engine catches it: the batch is reported as failed and the scene is left
    as it was. ``attempts`` is how many requests were sent.
    """

    exit_code = 1

    def __init__(self, message: str, *, kind: FailureKind, attempts: int = 1) -> None:
        super().__init__(message)
        self.kind: FailureKind = kind
        self.attempts = attempts


class CheckerConfig(BaseModel):
    """Settings for building a checker (from ``[checker]`` in a TOML file or the CLI)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = "none"
    base_url: str = "https://api.openai.com/v1"
    model: str | None = None
    api_key_env: str | None = Field(
        None, description="environment variable holding the API key (None: OPENAI_API_KEY if set)"
    )
    timeout_s: float = Field(60.0, gt=0, description="per-request timeout [s]")
    retries: int = Field(3, ge=0, le=10, description="retries after the first attempt")
    max_total_s: float = Field(
        300.0, gt=0, description="time budget per batch, retries included [s]"
    )
    backoff_s: float = Field(1.0, ge=0, description="first retry delay, doubled each time [s]")
    structured: StructuredMode = "auto"
    max_tokens: int = Field(4096, ge=64, le=1_000_000)
    options: dict[str, str | int | float | bool] = Field(
        default_factory=dict, description="free-form settings for third-party checkers"
    )


@dataclass(frozen=True)
class CheckRequest:
    """One batch of name classes to review, with its filled prompt."""

    system: str
    user: str
    json_schema: Mapping[str, Any]
    """The JSON schema of a valid answer (class ids and materials as enums)."""
    classes: tuple[NameClass, ...]
    allowed_materials: tuple[str, ...]
    """ITU materials valid at the frequency, in table order."""
    frequency_hz: float


@runtime_checkable
class Checker(Protocol):
    """A material checker: answers one batch with raw JSON text.

    ``name`` and ``model`` go into provenance and the cache key. ``ask`` returns the answer
    text (a JSON object following ``request.json_schema``) or raises :class:`CheckerError`.
    A checker may set ``cacheable = False`` to keep its answers out of the cache, and
    ``asks = False`` to be skipped altogether (``none``).
    """

    name: str
    model: str

    def ask(self, request: CheckRequest) -> str:
        """The raw answer to ``request``."""
        ...
