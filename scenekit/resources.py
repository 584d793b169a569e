"""Where scenekit's data files live (``material_tables/``, ``prompts/``)."""

from __future__ import annotations

from pathlib import Path

_REPO_ROOT = Path(__file__).resolve().parent.parent


def material_tables_dir() -> Path:
    """Folder holding the ITU table and the default naming rules."""
    return _REPO_ROOT / "material_tables"


def prompts_dir() -> Path:
    """Folder holding the LLM checker prompt templates."""
    return _REPO_ROOT / "prompts"
