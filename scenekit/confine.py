"""Paths named inside a file (a manifest, a bundle, a scene) stay inside that file's folder.

A CSV row or a TOML key from someone else's dataset must not make scenekit read
``/etc/passwd`` or ``../../secrets``: the path is resolved with symlinks followed and must
land inside the folder it was written relative to.
"""

from __future__ import annotations

import os
from pathlib import Path


def confined(root: Path, rel: str | Path) -> Path | None:
    """``root / rel`` with symlinks followed, or None when it is absolute or leaves ``root``."""
    rel_path = Path(str(rel).replace("\\", "/"))
    if rel_path.is_absolute():
        return None
    real_root = os.path.realpath(root)
    target = os.path.realpath(os.path.join(real_root, rel_path))
    if target != real_root and not target.startswith(real_root.rstrip(os.sep) + os.sep):
        return None
    return Path(target)
