"""Checker answers: the JSON schema they must follow, and their validation.

An answer is accepted only as a whole. It must be one JSON object (optionally inside one
Markdown code fence), match :class:`Answer` exactly (no extra keys), and every item must
name a class of its batch (once), a material of the table that is defined at the
frequency, a thickness within bounds, a known category and a confidence in [0, 1].
Anything else rejects the whole batch with an :class:`AnswerRejected` that says why.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated, Any

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictFloat,
    StrictInt,
    StrictStr,
    ValidationError,
)

from scenekit.materials.checkers.base import FailureKind
from scenekit.materials.checkers.classes import NameClass, clean_text
from scenekit.materials.itu import ItuTable
from scenekit.materials.rules import CATEGORIES

__all__ = [
    "MAX_THICKNESS_M",
    "MIN_THICKNESS_M",
    "Answer",
    "AnswerRejected",
    "ClassAnswer",
    "Proposal",
    "answer_schema",
    "parse_answer",
]

MIN_THICKNESS_M = 0.001
MAX_THICKNESS_M = 5.0
MAX_REASON_CHARS = 500
"""Reasons are cut to this length (provenance keeps 200 characters)."""
MAX_REASON_INPUT_CHARS = 4000
"""A longer reason rejects the answer: the model is rambling, not answering."""
_FENCE_RE = re.compile(r"^```(?:json|JSON)?[ \t]*\n(.*)\n```$", re.DOTALL)

_Number = StrictFloat | StrictInt


class ClassAnswer(BaseModel):
    """The proposal for one class."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    class_id: StrictStr
    material: StrictStr
    thickness_m: Annotated[_Number, Field(allow_inf_nan=False)]
    category: StrictStr
    confidence: Annotated[_Number, Field(allow_inf_nan=False)]
    reason: Annotated[StrictStr, Field(max_length=MAX_REASON_INPUT_CHARS)]


class Answer(BaseModel):
    """A whole answer: one proposal per class the checker could judge."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    classes: list[ClassAnswer]


class AnswerRejected(Exception):
    """An answer failed validation; nothing of it is used."""

    def __init__(self, message: str, kind: FailureKind) -> None:
        super().__init__(message)
        self.message = message
        self.kind: FailureKind = kind


@dataclass(frozen=True)
class Proposal:
    """A validated proposal for one class."""

    class_id: str
    material: str
    thickness_m: float
    category: str
    confidence: float
    reason: str

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form (also what the cache stores)."""
        return {
            "material": self.material,
            "thickness_m": self.thickness_m,
            "category": self.category,
            "confidence": self.confidence,
            "reason": self.reason,
        }


def answer_schema(class_ids: Sequence[str], materials: Sequence[str]) -> dict[str, Any]:
    """JSON schema of a valid answer for a batch (OpenAI strict structured-output subset)."""
    item = {
        "type": "object",
        "properties": {
            "class_id": {"type": "string", "enum": list(class_ids)},
            "material": {"type": "string", "enum": list(materials)},
            "thickness_m": {"type": "number"},
            "category": {"type": "string", "enum": list(CATEGORIES)},
            "confidence": {"type": "number"},
            "reason": {"type": "string"},
        },
        "required": ["class_id", "material", "thickness_m", "category", "confidence", "reason"],
        "additionalProperties": False,
    }
    return {
        "type": "object",
        "properties": {"classes": {"type": "array", "items": item}},
        "required": ["classes"],
        "additionalProperties": False,
    }


def _loads_strict(text: str) -> Any:
    """JSON without NaN/Infinity, integers too large for a float, or duplicate keys."""

    def no_constants(name: str) -> Any:
        raise ValueError(f"{name} is not JSON")

    def pairs(items: list[tuple[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, value in items:
            if key in out:
                raise ValueError(f"duplicate key {key!r}")
            out[key] = value
        return out

    def integer(digits: str) -> int:
        value = int(digits)
        try:
            float(value)
        except OverflowError:  # (pydantic's finite-number check would crash on it)
            raise ValueError(f"integer {digits[:12]}... is too large") from None
        return value

    return json.loads(text, parse_constant=no_constants, parse_int=integer, object_pairs_hook=pairs)


def _short(text: str, limit: int = 80) -> str:
    return json.dumps(clean_text(text, limit), ensure_ascii=False)


def parse_answer(
    text: str,
    classes: Sequence[NameClass],
    table: ItuTable,
    frequency_hz: float,
) -> list[Proposal]:
    """Validate ``text`` against the batch ``classes``; AnswerRejected on any problem."""
    body = text.strip()
    fenced = _FENCE_RE.match(body)
    if fenced:
        body = fenced.group(1).strip()
    try:
        data = _loads_strict(body)
    except ValueError as exc:  # JSONDecodeError is a ValueError
        raise AnswerRejected(f"answer is not valid JSON: {exc}", "invalid-json") from None
    except RecursionError:  # arrays/objects nested thousands deep
        raise AnswerRejected(
            "answer is not valid JSON: nested too deeply", "invalid-json"
        ) from None
    try:
        answer = Answer.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"]) or "answer"
        raise AnswerRejected(
            f"answer does not follow the schema: {where}: {err['msg']}", "schema"
        ) from None
    ids = {c.id for c in classes}
    seen: set[str] = set()
    out: list[Proposal] = []
    for item in answer.classes:
        if item.class_id not in ids:
            raise AnswerRejected(
                f"answer names class {_short(item.class_id)}, which is not in the batch",
                "unknown-class",
            )
        if item.class_id in seen:
            raise AnswerRejected(f"answer names class {item.class_id} twice", "unknown-class")
        seen.add(item.class_id)
        if item.material not in table:
            raise AnswerRejected(
                f"{item.class_id}: material {_short(item.material)} is not in the ITU table",
                "unknown-material",
            )
        mat = table.get(item.material)
        if not mat.is_defined_at(frequency_hz):
            raise AnswerRejected(
                f"{item.class_id}: {item.material} is not defined at {frequency_hz / 1e9:g} GHz "
                f"(valid: {mat.describe_bands()})",
                "out-of-band",
            )
        thickness = float(item.thickness_m)
        if not MIN_THICKNESS_M <= thickness <= MAX_THICKNESS_M:
            raise AnswerRejected(
                f"{item.class_id}: thickness {thickness:g} m is outside "
                f"{MIN_THICKNESS_M:g}..{MAX_THICKNESS_M:g} m",
                "bad-value",
            )
        if item.category not in CATEGORIES:
            raise AnswerRejected(
                f"{item.class_id}: unknown category {_short(item.category)}", "bad-value"
            )
        confidence = float(item.confidence)
        if not (math.isfinite(confidence) and 0.0 <= confidence <= 1.0):
            raise AnswerRejected(
                f"{item.class_id}: confidence {confidence:g} is outside 0..1", "bad-value"
            )
        out.append(
            Proposal(
                class_id=item.class_id,
                material=item.material,
                thickness_m=thickness,
                category=item.category,
                confidence=confidence,
                reason=clean_text(item.reason, MAX_REASON_CHARS),
            )
        )
    return out
