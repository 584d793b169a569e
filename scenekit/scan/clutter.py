"""Clutter surfaces: Open3D Poisson meshes cropped by density, simplified to a triangle budget.

:func:`poisson_clutter` meshes one cluster of points (furniture, a column) with screened
Poisson reconstruction, drops the vertices with the lowest support density (the surface
Poisson invents where no point was), decimates the result with ``fast-simplification`` to ``budget`` triangles and measures the geometric error that decimation introduced: the
symmetric Hausdorff and RMS distance between points sampled on the simplified and on the
unsimplified mesh.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scenekit.scan.geometry import F64, I64, sample_mesh

__all__ = ["ClutterMesh", "mesh_distance", "poisson_clutter", "simplify_to_budget"]


@dataclass
class ClutterMesh:
    """A simplified clutter mesh and what simplifying it cost."""

    vertices: F64  # (V, 3) [m]
    faces: I64  # (F, 3)
    triangles_before: int  # Poisson mesh after the density crop
    hausdorff_m: float  # symmetric Hausdorff distance, simplified vs unsimplified [m]
    rms_m: float  # symmetric RMS distance, simplified vs unsimplified [m]


def simplify_to_budget(vertices: F64, faces: I64, budget: int) -> tuple[F64, I64]:
    """Quadric decimation (``fast_simplification``) to about ``budget`` triangles.

    Open borders are not preserved: on a cropped surface they move inwards, which is part of
    the error :func:`mesh_distance` reports.
    """
    if len(faces) <= budget:
        return vertices, faces
    import fast_simplification

    v, f = fast_simplification.simplify(
        vertices.astype(np.float32),
        faces.astype(np.int32),
        target_reduction=1.0 - budget / len(faces),
    )
    return np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64)


def mesh_distance(
    v0: F64, f0: I64, v1: F64, f1: I64, spacing_m: float = 0.01, seed: int = 0
) -> tuple[float, float]:
    """Symmetric (Hausdorff, RMS) distance [m] between two meshes, from points sampled every
    ``spacing_m`` [m] on each and their nearest neighbours sampled on the other."""
    from scipy.spatial import cKDTree

    a = np.concatenate([sample_mesh(v0, f0, spacing_m, seed), v0])
    b = np.concatenate([sample_mesh(v1, f1, spacing_m, seed + 1), v1])
    if len(a) == 0 or len(b) == 0:
        return 0.0, 0.0
    d_ab = cKDTree(b).query(a, workers=-1)[0]
    d_ba = cKDTree(a).query(b, workers=-1)[0]
    d = np.concatenate([d_ab, d_ba])
    return float(d.max()), float(np.sqrt(np.mean(d**2)))


def poisson_clutter(
    points: F64,
    *,
    view_origins: F64 | None = None,
    depth: int = 7,
    density_quantile: float = 0.1,
    budget: int = 300,
    normal_radius_m: float = 0.1,
    error_spacing_m: float = 0.01,
    seed: int = 0,
) -> ClutterMesh | None:
    """Poisson surface of one cluster ``points`` [m], cropped and simplified to ``budget``.

    Args:
        points: (N, 3) cluster points in the world frame [m].
        view_origins: (N, 3) sensor position that saw each point [m]; normals are turned
            towards it (without: away from the cluster centre).
        depth: Poisson octree depth (cells of extent / 2**depth).
        density_quantile: vertices below this quantile of Poisson support density are removed.
        budget: triangles kept after simplification.
        normal_radius_m: neighbourhood radius for the normals [m].
        error_spacing_m: sample spacing of the simplification error [m].
        seed: seed of the error sampling.

    Returns:
        The mesh and its simplification error, or None when Poisson gives no surface.
    """
    from scenekit.o3d import import_open3d

    o3d = import_open3d()
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=normal_radius_m, max_nn=30))
    n = np.asarray(pcd.normals, dtype=np.float64)
    towards = (view_origins if view_origins is not None else 2 * points - points.mean(axis=0)) - (
        points
    )
    flip = np.einsum("ij,ij->i", n, towards) < 0
    n[flip] *= -1
    pcd.normals = o3d.utility.Vector3dVector(n)
    with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
        mesh, dens = o3d.geometry.TriangleMesh.create_from_point_cloud_poisson(
            pcd,
            depth=depth,
            linear_fit=True,
            n_threads=1,  # threaded Poisson varies run to run
        )
    dens = np.asarray(dens)
    if len(dens) == 0:
        return None
    mesh.remove_vertices_by_mask(dens < np.quantile(dens, density_quantile))
    # also crop to the points' box (+ a margin): Poisson closes the surface far outside
    lo, hi = points.min(axis=0) - 0.05, points.max(axis=0) + 0.05
    mesh = mesh.crop(o3d.geometry.AxisAlignedBoundingBox(lo, hi))
    mesh.remove_unreferenced_vertices()
    v0 = np.asarray(mesh.vertices, dtype=np.float64)
    f0 = np.asarray(mesh.triangles, dtype=np.int64)
    if len(f0) == 0:
        return None
    v1, f1 = simplify_to_budget(v0, f0, budget)
    h, rms = mesh_distance(v0, f0, v1, f1, error_spacing_m, seed)
    return ClutterMesh(v1, f1, len(f0), h, rms)
