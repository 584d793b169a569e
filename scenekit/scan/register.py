"""Scan registration with Open3D: generalized ICP (default) or point-to-plane ICP."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from scenekit.scan.geometry import F64

__all__ = ["RegistrationResult", "make_cloud", "register", "regularise_covariances"]

Method = Literal["gicp", "point_to_plane"]


@dataclass(frozen=True)
class RegistrationResult:
    """Source -> target transform, with Open3D's fitness (inlier share) and inlier RMSE [m]."""

    transform: F64
    fitness: float
    rmse: float


def make_cloud(points: npt.NDArray[np.floating], voxel: float | None = None) -> Any:
    """An Open3D legacy PointCloud of ``points`` [m], voxel-downsampled when ``voxel`` [m] is set."""
    from scenekit.o3d import import_open3d

    o3d = import_open3d()
    cloud = o3d.geometry.PointCloud(
        o3d.utility.Vector3dVector(np.asarray(points, dtype=np.float64))
    )
    if voxel:
        cloud = cloud.voxel_down_sample(voxel)
    return cloud


def regularise_covariances(cov: F64, epsilon: float = 1e-3) -> F64:
    """GICP plane-like covariances: eigenvalues (epsilon, 1, 1) on each point's own axes."""
    _, vecs = np.linalg.eigh(cov)
    scale = np.array([epsilon, 1.0, 1.0])
    out: F64 = np.einsum("nij,j,nkj->nik", vecs, scale, vecs)
    return out


def register(
    source: Any,
    target: Any,
    init: F64,
    *,
    voxel: float,
    method: Method = "gicp",
    max_iterations: int = 30,
    factors: tuple[float, ...] = (4.0, 1.5),
) -> RegistrationResult:
    """Register ``source`` onto ``target`` (Open3D PointClouds) starting from ``init`` (4x4).

    One stage per entry of ``factors``: correspondences within ``factor * voxel`` [m],
    coarse to fine. Normals (point-to-plane) or covariances (GICP) are estimated
    from neighbours within ``3 * voxel`` when missing. The ICP iterations run on one thread
    (:func:`serial_open3d`): bit-identical transforms whatever the thread count or load.
    """
    from scenekit.o3d import import_open3d, serial_open3d

    o3d = import_open3d()
    reg = o3d.pipelines.registration
    search = o3d.geometry.KDTreeSearchParamKNN(20)
    for cloud in (source, target):
        if method == "point_to_plane" and not cloud.has_normals():
            cloud.estimate_normals(search)
        if method == "gicp" and not cloud.has_covariances():
            cloud.estimate_covariances(search)
            cloud.covariances = o3d.utility.Matrix3dVector(
                regularise_covariances(np.asarray(cloud.covariances))
            )
    transform = np.asarray(init, dtype=np.float64)
    result: Any = None
    with serial_open3d():  # threaded reductions are order-dependent (see serial_open3d)
        for factor in factors:
            criteria = reg.ICPConvergenceCriteria(
                relative_fitness=1e-7, relative_rmse=1e-7, max_iteration=max_iterations
            )
            if method == "gicp":
                result = reg.registration_generalized_icp(
                    source,
                    target,
                    factor * voxel,
                    transform,
                    reg.TransformationEstimationForGeneralizedICP(),
                    criteria,
                )
            else:
                result = reg.registration_icp(
                    source,
                    target,
                    factor * voxel,
                    transform,
                    reg.TransformationEstimationPointToPlane(),
                    criteria,
                )
            transform = np.asarray(result.transformation, dtype=np.float64)
    return RegistrationResult(
        transform=transform, fitness=float(result.fitness), rmse=float(result.inlier_rmse)
    )
