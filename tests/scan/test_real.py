"""Real scans from ../shared/data/real (skipped when that folder is absent)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from scenekit.scan.bundle import BundleError, read_cloud
from scenekit.scan.geometry import log_so3
from scenekit.scan.register import make_cloud, register

from .conftest import real_data_dir


def _real(sub: str) -> Path:
    root = real_data_dir()
    if root is None or not (root / sub).is_dir():
        pytest.skip(f"real data {sub} not present")
    return root / sub


def test_velodyne_pair_registers_to_reference() -> None:
    d = _real("koide3_small_gicp")
    src = read_cloud(d / "source.ply")
    tgt = read_cloud(d / "target.ply")
    assert src.intensity is not None and len(src.points) > 60000
    ref = np.loadtxt(d / "T_target_source.txt")
    res = register(
        make_cloud(src.points, 0.1),
        make_cloud(tgt.points, 0.1),
        np.eye(4),
        voxel=0.1,
        method="gicp",
    )
    err = np.linalg.inv(ref) @ res.transform
    assert np.linalg.norm(err[:3, 3]) < 0.02
    assert np.degrees(np.linalg.norm(log_so3(err[:3, :3]))) < 0.5


def test_kinect_frame_with_missing_depth_is_rejected_clearly() -> None:
    d = _real("pcl_office")
    with pytest.raises(
        BundleError, match=r"office1\.pcd: .* points are NaN or infinite \(scan 7\)"
    ):
        read_cloud(d / "office1.pcd", scan_index=7)


def test_kinect_office_planes() -> None:
    """Floor and walls of the real office frame come out as planes (camera frame: y down)."""
    from scenekit.o3d import import_open3d

    o3d = import_open3d()
    d = _real("pcl_office")
    cloud = o3d.io.read_point_cloud(str(d / "office1.pcd"), remove_nan_points=True)
    pts = np.asarray(cloud.voxel_down_sample(0.05).points)
    # camera (x right, y down, z forward) -> Z up
    zup = np.column_stack([pts[:, 0], pts[:, 2], -pts[:, 1]])
    from scenekit.scan.config import StructureConfig
    from scenekit.scan.structure import _ransac_planes

    planes = _ransac_planes(zup, StructureConfig(min_plane_points=500))
    normals = np.array([n for n, _, _ in planes])
    assert (np.abs(normals[:, 2]) > 0.9).sum() >= 1  # the floor
    assert (np.abs(normals[:, 2]) < 0.2).sum() >= 2  # two walls
