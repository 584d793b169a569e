"""Clutter as Poisson surfaces simplified to a budget, with the simplification error reported."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from scenekit.scan.clutter import mesh_distance, poisson_clutter, simplify_to_budget
from scenekit.scan.config import StructureConfig
from scenekit.scan.geometry import sample_mesh
from scenekit.scan.structure import _clutter_boxes

F64 = npt.NDArray[np.float64]


def _box_cluster(lo: F64, hi: F64, n: int, seed: int = 0) -> F64:
    """Points on the five seen faces (not the bottom) of a box [m], 5 mm noise."""
    rng = np.random.default_rng(seed)
    faces = []
    for ax in range(3):
        for side in (lo, hi):
            if ax == 2 and side is lo:
                continue
            q = rng.uniform(lo, hi, (n, 3))
            q[:, ax] = side[ax]
            faces.append(q)
    pts = np.concatenate(faces)
    return pts + rng.normal(0.0, 0.005, pts.shape)


def test_poisson_cluster_simplified_with_error() -> None:
    lo, hi = np.array([1.0, 2.0, 0.0]), np.array([2.2, 2.6, 0.8])
    pts = _box_cluster(lo, hi, 1500)
    mesh = poisson_clutter(pts, budget=200)
    assert mesh is not None
    assert len(mesh.faces) <= 200 < mesh.triangles_before
    # the simplified surface stays on the points, and the reported error says how far it moved
    s = sample_mesh(mesh.vertices, mesh.faces, 0.01)
    assert np.percentile(cKDTree(pts).query(s)[0], 90) < 0.03
    assert np.percentile(cKDTree(s).query(pts)[0], 90) < 0.03
    assert 0.0 < mesh.rms_m < 0.03 and mesh.rms_m <= mesh.hausdorff_m < 0.3
    assert np.all(mesh.vertices.min(axis=0) > lo - 0.06)
    assert np.all(mesh.vertices.max(axis=0) < hi + 0.06)


def test_simplify_and_distance() -> None:
    # a closed 1 m cube subdivided to 3,072 triangles: decimating it moves (almost) nothing
    from scenekit.o3d import import_open3d

    o3d = import_open3d()
    cube = o3d.geometry.TriangleMesh.create_box(1.0, 1.0, 1.0).subdivide_midpoint(4)
    v = np.asarray(cube.vertices, dtype=np.float64)
    f = np.asarray(cube.triangles, dtype=np.int64)
    v2, f2 = simplify_to_budget(v, f, 100)
    assert len(f2) <= 110 and len(f) == 3072
    h, rms = mesh_distance(v, f, v2, f2)
    assert h < 0.03 and rms < 0.01
    assert simplify_to_budget(v, f, 10_000)[1] is f
    # the cube moved up by 3 cm: top and bottom faces are 3 cm off
    h, rms = mesh_distance(v, f, v + np.array([0.0, 0.0, 0.03]), f)
    assert 0.0 < rms < h and 0.025 < h < 0.04


def test_auto_meshes_large_clusters_and_boxes_small_ones() -> None:
    big = _box_cluster(np.array([1.0, 1.0, 0.0]), np.array([2.5, 1.8, 0.9]), 1500, seed=1)
    small = _box_cluster(np.array([4.0, 1.0, 0.0]), np.array([4.4, 1.4, 0.5]), 300, seed=2)
    pts = np.concatenate([big, small])
    out = _clutter_boxes(pts, StructureConfig(clutter="auto"), 0.0, 0.0, 3.0)
    assert len(out) == 2
    kinds = sorted(info is None for _, _, info in out)
    assert kinds == [False, True]  # one Poisson mesh (with its error), one 12-triangle box
    for _, f, info in out:
        if info is None:
            assert len(f) == 12
        else:
            assert len(f) <= 300 and info["hausdorff_m"] >= info["rms_m"] > 0
    boxes = _clutter_boxes(pts, StructureConfig(), 0.0, 0.0, 3.0)
    assert [len(f) for _, f, _ in boxes] == [12, 12]
