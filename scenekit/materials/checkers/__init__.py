"""Pluggable material checkers (an LLM reviewing material assignments), safe by construction.

Public entry points: :func:`create_checker` (by name, built-ins and the
``scenekit.checkers`` entry point group), :func:`review_scene` and :func:`apply_review`.
"""

from __future__ import annotations

from scenekit.materials.checkers.base import Checker, CheckerConfig, CheckerError, CheckRequest
from scenekit.materials.checkers.registry import (
    ENTRY_POINT_GROUP,
    available_checkers,
    create_checker,
)
from scenekit.materials.checkers.review import Review, apply_review, review_scene

__all__ = [
    "ENTRY_POINT_GROUP",
    "CheckRequest",
    "Checker",
    "CheckerConfig",
    "CheckerError",
    "Review",
    "apply_review",
    "available_checkers",
    "create_checker",
    "review_scene",
]
