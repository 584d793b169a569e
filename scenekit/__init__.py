"""scenekit: scans of real buildings to validated, material-annotated Sionna RT digital twins."""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
