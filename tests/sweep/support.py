"""Small worlds for the sweep tests: a concrete block, a room with a table, sweep files, and
the bytes a sweep wrote (sha256 of every shard and manifest)."""

from __future__ import annotations

import hashlib
import math
from pathlib import Path
from typing import Any

from scenekit.scene.model import RadioMaterialSpec, Scene, SceneObject
from scenekit.scene.scenedir import write_scene_dir

from ..sensors_scenes import box, quad
from ..test_sim_sionna import tiny_scene_dir

__all__ = [
    "N_RX",
    "block_world",
    "room_scene_dir",
    "run_hashes",
    "sim_toml",
    "sweep_toml",
]

N_RX = 8
"""Receivers per cell; 4 per shard, so every cell has two shards."""


def sim_toml(samples: int = 100_000, receivers_per_shard: int = 4) -> str:
    """A simulate config: one transmitter template, :data:`N_RX` receivers on a ring."""
    pts = ", ".join(
        f"[{12 * math.cos(2 * math.pi * k / N_RX):.3f}, {12 * math.sin(2 * math.pi * k / N_RX):.3f}, 1.5]"
        for k in range(N_RX)
    )
    return f"""
frequency_hz = 3.5e9
[tx_array]
num_cols = 2
[[transmitters]]
name = "ap"
position_m = [0.0, 0.0, 3.0]
[[receivers]]
kind = "points"
positions_m = [{pts}]
[solver]
max_depth = 2
samples_per_src = {samples}
[ofdm]
num_subcarriers = 8
[beams]
codebook = "dft"
[output]
receivers_per_shard = {receivers_per_shard}
images = false
"""


def sweep_toml(
    placements: str, scenes: str = '[[scenes]]\nname = "block"\npath = "scene"\n'
) -> str:
    """A sweep file: ``scenes`` x ``placements`` x the config ``sim.toml``."""
    return f'{scenes}\n{placements}\n[[configs]]\nname = "base"\npath = "sim.toml"\n'


REF_PLACEMENTS = """
[[placements]]
name = "ap"
kind = "points"
positions_m = [[0.0, 0.0, 3.0], [4.0, -3.0, 2.5], [-5.0, 2.0, 3.5]]
"""


def block_world(root: Path, placements: str = REF_PLACEMENTS, **sim: Any) -> Path:
    """``root/{scene, sim.toml, sweep.toml}``: the block scene and a sweep over it."""
    root.mkdir(parents=True, exist_ok=True)
    if not (root / "scene").exists():
        tiny_scene_dir(root / "scene")
    (root / "sim.toml").write_text(sim_toml(**sim), encoding="utf-8")
    (root / "sweep.toml").write_text(sweep_toml(placements), encoding="utf-8")
    return root / "sweep.toml"


def room_scene_dir(out: Path) -> Path:
    """A 10 x 8 x 3 m room (floor, ceiling, four walls by category) with a closed table
    at x 1..4, y 1..3, z 0..1 m."""
    meshes = {
        "floor": quad([(0, 0, 0), (10, 0, 0), (10, 8, 0), (0, 8, 0)]),
        "ceiling": quad([(0, 0, 3), (0, 8, 3), (10, 8, 3), (10, 0, 3)]),
        "wall_s": quad([(0, 0, 0), (0, 0, 3), (10, 0, 3), (10, 0, 0)]),
        "wall_n": quad([(0, 8, 0), (10, 8, 0), (10, 8, 3), (0, 8, 3)]),
        "wall_w": quad([(0, 0, 0), (0, 8, 0), (0, 8, 3), (0, 0, 3)]),
        "wall_e": quad([(10, 0, 0), (10, 0, 3), (10, 8, 3), (10, 8, 0)]),
        "table": box((1, 1, 0), (4, 3, 1)),
    }
    cat = {"floor": "floor", "ceiling": "ceiling", "table": "furniture"}
    mat = {"floor": "concrete", "ceiling": "plasterboard", "table": "wood"}
    objs = tuple(
        SceneObject(
            name=n,
            mesh=f"meshes/{n}.ply",
            category=cat.get(n, "wall"),
            material=RadioMaterialSpec(kind="itu", itu_type=mat.get(n, "brick"), thickness_m=0.1),
        )
        for n in meshes
    )
    write_scene_dir(Scene(objects=objs), meshes, out)
    return out


def run_hashes(out: Path) -> dict[str, str]:
    """sha256 of every shard and run manifest under ``out/runs``, and of the sweep manifest."""
    files = sorted((out / "runs").rglob("shards/*.h5")) + sorted(
        (out / "runs").rglob("manifest.csv")
    )
    files.append(out / "sweep_manifest.csv")
    return {
        p.relative_to(out).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest() for p in files
    }
