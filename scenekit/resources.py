"""Where scenekit's data files live (``material_tables/``, ``prompts/``).

In a checkout (or an editable install) they are the top-level folders of the repository;
in a wheel they are copied to ``scenekit/_data/`` by ``setup.py``.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def _data_dir(name: str) -> Path:
    checkout = _PACKAGE.parent / name
    return checkout if checkout.is_dir() else _PACKAGE / "_data" / name


def material_tables_dir() -> Path:
    """Folder holding the ITU table and the default naming rules."""
    return _data_dir("material_tables")


def prompts_dir() -> Path:
    """Folder holding the LLM checker prompt templates."""
    return _data_dir("prompts")
