"""Small scenes shared by the sensor tests: boxes and planes as (vertices, faces)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from scenekit.scene.model import RadioMaterialSpec, Scene, SceneObject
from scenekit.scene.scenedir import write_scene_dir


def box(lo: tuple[float, float, float], hi: tuple[float, float, float]) -> tuple[Any, Any]:
    """A closed axis-aligned box: 8 vertices, 12 outward triangles."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    v = np.array(
        [[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
         [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]],
        dtype=np.float32,
    )  # fmt: skip
    f = np.array(
        [[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
         [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]],
        dtype=np.int64,
    )  # fmt: skip
    return v, f


def quad(corners: list[tuple[float, float, float]]) -> tuple[Any, Any]:
    """A planar quad (two triangles) from four corners in order."""
    return np.array(corners, dtype=np.float32), np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64)


def street_meshes() -> dict[str, tuple[Any, Any]]:
    """A ground plane 60 x 60 m, two buildings, and a glass pane across x = 6 m."""
    return {
        "ground": quad([(-30, -30, 0), (30, -30, 0), (30, 30, 0), (-30, 30, 0)]),
        "building_a": box((-10, 8, 0), (10, 14, 10)),
        "building_b": box((-10, -14, 0), (10, -8, 10)),
        "window": quad([(6, -3, 0.5), (6, 3, 0.5), (6, 3, 3), (6, -3, 3)]),
    }


MATERIALS = {
    "ground": "concrete",
    "building_a": "concrete",
    "building_b": "brick",
    "window": "glass",
}


def street_scene_dir(out: Path) -> Path:
    """:func:`street_meshes` as a scene dir with ITU materials."""
    objs = tuple(
        SceneObject(
            name=n,
            mesh=f"meshes/{n}.ply",
            material=RadioMaterialSpec(kind="itu", itu_type=MATERIALS[n], thickness_m=0.1),
        )
        for n in street_meshes()
    )
    write_scene_dir(Scene(objects=objs), street_meshes(), out)
    return out


def ground_scene_dir(out: Path, size_m: float = 100.0) -> Path:
    """A single concrete ground quad of ``size_m`` x ``size_m`` centred on the origin."""
    h = size_m / 2
    spec = RadioMaterialSpec(kind="itu", itu_type="concrete", thickness_m=0.2)
    scene = Scene(objects=(SceneObject(name="ground", mesh="meshes/ground.ply", material=spec),))
    write_scene_dir(scene, {"ground": quad([(-h, -h, 0), (h, -h, 0), (h, h, 0), (-h, h, 0)])}, out)
    return out
