"""The optional libraries ``scenekit osm`` needs, checked before anything imports them."""

from __future__ import annotations

import importlib.util

from scenekit.errors import BackendError

REQUIRED = {"osmium": "osmium>=4", "shapely": "shapely>=2.1"}
"""Import name -> pip requirement (shapely 2.1 brought constrained_delaunay_triangles)."""


def require_osm_deps() -> None:
    """Raise a one-line BackendError naming what to ``pip install`` if a library is missing."""
    missing = [req for mod, req in REQUIRED.items() if importlib.util.find_spec(mod) is None]
    if not missing:
        import shapely

        if not hasattr(shapely, "constrained_delaunay_triangles"):
            missing = ["shapely>=2.1"]
    if missing:
        raise BackendError(
            f"scenekit osm needs {' and '.join(missing)}",
            hint=f"pip install {' '.join(repr(m) for m in missing)}",
        )
