"""The scene of a sweep entry: a scene dir as is, an OpenStreetMap extract built with
``scenekit osm``'s builder, or a scan bundle's twin from ``scenekit run``.

Built scenes go to ``DIR/scenes/<name>``. An OSM scene is rebuilt only when its key (map
file hash, options, scenekit version) changed; a bundle's run skips its stages that are up
to date (the pipeline's own stamps), so ``--resume`` rebuilds nothing.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from scenekit._version import __version__
from scenekit.atomic import write_text_atomic
from scenekit.errors import SceneFormatError
from scenekit.sweep.layout import SCENES_DIR
from scenekit.sweep.spec import BundleScene, OsmScene, SceneDir

__all__ = ["materialize"]


def _file_sha256(path: Path) -> str:
    from scenekit.dataset.h5 import file_sha256

    if not path.is_file():
        raise SceneFormatError(f"map file not found: {path}", path=path)
    return file_sha256(path)


def _osm(entry: OsmScene, out: Path, frequency_hz: float) -> Path:
    from scenekit.osm.deps import require_osm_deps

    require_osm_deps()
    from scenekit.osm.geo import BBox
    from scenekit.osm.scene import OsmOptions, build_osm_scene, write_osm_scene

    f_hz = entry.frequency_hz or frequency_hz
    key = hashlib.sha256(
        json.dumps(
            [_file_sha256(entry.path), entry.model_dump(mode="json"), f_hz, __version__],
            sort_keys=True,
        ).encode()
    ).hexdigest()
    stamp = out.parent / f"{out.name}.key"
    if (out / "scene.json").is_file() and stamp.is_file() and stamp.read_text().strip() == key:
        return out
    bbox = BBox(*entry.bbox_deg) if entry.bbox_deg is not None else None
    options = OsmOptions(
        frequency_hz=f_hz,
        ground=entry.ground or "medium_dry",
        ground_from_user=entry.ground is not None,
        roads=entry.roads,
    )
    stamp.unlink(missing_ok=True)
    write_osm_scene(build_osm_scene(entry.path, bbox, options), out, overwrite=True)
    write_text_atomic(stamp, key + "\n")
    return out


def materialize(
    entry: SceneDir | OsmScene | BundleScene, sweep_dir: Path, frequency_hz: float
) -> Path:
    """The scene dir (or XML) to simulate for ``entry``, built into ``sweep_dir`` if needed.

    ``frequency_hz`` [Hz] chooses OSM materials when the entry does not say.
    """
    if isinstance(entry, SceneDir):
        return entry.path
    out = sweep_dir / SCENES_DIR / entry.name
    if isinstance(entry, OsmScene):
        return _osm(entry, out, frequency_hz)
    from scenekit.pipeline import run

    return run(entry.path, entry.pipeline, out).twin
