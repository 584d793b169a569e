"""Shared by the pipeline, fidelity and report tests: one tiny bundle and one finished run.

Built once per test session (``functools.cache``) in a temporary folder removed at exit, so
``test_pipeline.py`` and ``test_fidelity.py`` share the (Sionna-heavy) run.
"""

from __future__ import annotations

import atexit
import copy
import functools
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["TINY_CONFIG", "TinyRun", "copy_run", "shift_walls", "tiny_config", "tiny_run"]

# one room (4 x 5 m) north of a 4 x 2 m corridor, no furniture; an AP in the corridor
TINY_CONFIG: dict[str, Any] = {
    "simulate": {
        "frequency_hz": 3.5e9,
        "bandwidth_hz": 50e6,
        "tx_array": {"num_rows": 1, "num_cols": 4},
        "transmitters": [
            {"name": "ap", "position_m": [2.0, 1.0, 2.3], "look_at_m": [2.0, 6.0, 1.2]}
        ],
        "receivers": [
            {
                "kind": "grid",
                "name": "ues",
                "center_m": [2.0, 3.5, 1.5],
                "size_m": [3.0, 4.0],
                "spacing_m": [1.0, 1.0],
            }
        ],
        "solver": {"max_depth": 2, "samples_per_src": 20000, "seed": 1},
        "ofdm": {"num_subcarriers": 16},
        "taps": {"l_max": 8},
        "radio_maps": [
            {
                "name": "map",
                "center_m": [2.0, 3.5, 1.5],
                "size_m": [4.0, 7.0],
                "cell_size_m": [0.5, 0.5],
                "samples_per_tx": 100000,
            }
        ],
        "output": {"video": False},
    },
    "report": {"cir_receivers": 2},
}


def tiny_config(**changes: Any) -> dict[str, Any]:
    """A deep copy of :data:`TINY_CONFIG` with top-level sections replaced."""
    cfg = copy.deepcopy(TINY_CONFIG)
    cfg.update(changes)
    return cfg


@dataclass(frozen=True)
class TinyRun:
    """The bundle, the run folder and the pipeline result of the shared run."""

    root: Path
    bundle: Path
    out: Path
    result: Any


@functools.cache
def tiny_run() -> TinyRun:
    """Simulate a one-room bundle with ground truth and run the whole pipeline on it."""
    from scenekit.pipeline import run
    from scenekit.scan.simulate import SimConfig, simulate_bundle

    root = Path(tempfile.mkdtemp(prefix="scenekit-pipeline-"))
    atexit.register(shutil.rmtree, root, True)
    bundle = root / "bundle"
    simulate_bundle(bundle, SimConfig(rooms=1, seed=3, furniture=False))
    out = root / "run"
    result = run(bundle, TINY_CONFIG, out)
    return TinyRun(root=root, bundle=bundle, out=out, result=result)


def copy_run(dest: Path) -> Path:
    """A copy of the shared run folder at ``dest`` (to change without disturbing others)."""
    shutil.copytree(tiny_run().out, dest)
    return dest


def shift_walls(scene_dir: Path, offset_m: float) -> int:
    """Move every ``wall_*`` mesh of a scene dir by ``offset_m`` [m] along its normal.

    Returns the number of walls moved. The normal is the horizontal unit normal of the
    mesh's first triangle.
    """
    from scenekit.scene.mesh_io import read_mesh, write_ply
    from scenekit.scene.scenedir import read_scene_dir

    scene = read_scene_dir(scene_dir)
    moved = 0
    for obj in scene.objects:
        if not obj.name.startswith("wall_"):
            continue
        path = scene_dir / obj.mesh
        v, f = read_mesh(path)
        a, b, c = v[f[0]].astype(np.float64)
        n = np.cross(b - a, c - a)
        n[2] = 0.0
        n /= np.linalg.norm(n)
        write_ply(path, (v + offset_m * n).astype(np.float32), f)
        moved += 1
    return moved
