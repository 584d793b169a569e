"""LiDAR ray casting (Open3D) and SMART's voxel grid, without Sionna."""

from __future__ import annotations

import numpy as np
import pytest

from scenekit.sensors.config import LidarConfig, VoxelConfig
from scenekit.sensors.lidar import Box, LidarTargets, scan, voxel_cell, voxel_grid

from .sensors_scenes import street_meshes

RX = (0.0, 0.0, 1.5)


@pytest.fixture(scope="module")
def targets() -> LidarTargets:
    return LidarTargets(street_meshes(), transparent=["window"])


def test_points_lie_on_surfaces(targets: LidarTargets) -> None:
    cfg = LidarConfig(beams=16, horizontal_resolution_deg=2.0, max_range_m=40.0)
    s = scan(targets, cfg, RX, heading=0.3)
    assert len(s.points) > 1000
    d = targets.distance(s.points)
    assert float(d.max()) < 2e-3  # float32 rays and points
    r = np.linalg.norm(s.points - s.origin[None, :], axis=1)
    assert np.allclose(r, s.range_m, atol=1e-3)
    assert r.max() <= cfg.max_range_m + 1e-3
    assert np.allclose(s.origin, [0, 0, 1.8])  # default mount 0.3 m above the receiver


def test_noise_dropout_seeded(targets: LidarTargets) -> None:
    sigma = 0.02
    cfg = LidarConfig(beams=8, horizontal_resolution_deg=4.0, range_noise_m=sigma, dropout=0.3)
    a = scan(targets, cfg, RX, heading=0.0, sample_index=3)
    b = scan(targets, cfg, RX, heading=0.0, sample_index=3)
    c = scan(targets, cfg, RX, heading=0.0, sample_index=4)
    assert np.array_equal(a.points, b.points)
    assert not np.array_equal(a.points, c.points) or len(a.points) != len(c.points)
    full = scan(targets, cfg.model_copy(update={"dropout": 0.0}), RX, 0.0, sample_index=3)
    assert 0.6 < len(a.points) / len(full.points) < 0.8
    d = targets.distance(a.points)
    assert float(d.max()) <= 6 * sigma  # within the noise
    assert float(d.mean()) > 0.2 * sigma  # and the noise is really there


def test_glass_transparency(targets: LidarTargets) -> None:
    window = targets.names.index("window")
    cfg = LidarConfig(beams=4, vertical_fov_deg=(-5.0, 5.0), horizontal_resolution_deg=1.0)
    see = scan(targets, cfg, RX, 0.0)
    assert not (see.target == window).any()  # glass fully transparent by default
    opaque = scan(targets, cfg.model_copy(update={"glass_transmission": 0.0}), RX, 0.0)
    assert (opaque.target == window).sum() > 20


def test_boxes_are_hit(targets: LidarTargets) -> None:
    cfg = LidarConfig(beams=8, horizontal_resolution_deg=2.0)
    ped = Box.from_center("ped", (3.0, 0.0, 0.9), (0.5, 0.5, 1.8))
    s = scan(targets, cfg, RX, 0.0, boxes=[ped])
    hits = s.points[s.target == len(targets.names)]
    assert len(hits) > 5
    assert np.all(hits[:, 0] >= 2.75 - 1e-3) and np.all(hits[:, 0] <= 3.25 + 1e-3)
    assert np.all(np.abs(hits[:, 1]) <= 0.25 + 1e-3)


def test_voxels_mark_tx_and_rx(targets: LidarTargets) -> None:
    lidar = LidarConfig(beams=16, horizontal_resolution_deg=2.0)
    vox = VoxelConfig(z_min_m=0.0)
    rx = (1.0, 1.0, 1.5)
    tx = (9.0, -5.0, 3.5)
    s = scan(targets, lidar, rx, 0.0)
    g = voxel_grid(s.points, rx, [tx], vox)
    assert g.shape == (20, 20, 4) and g.dtype == np.int8
    # grid centred on rx: x in [-19, 21), y in [-19, 21), z in [0, 4)
    assert g[10, 10, 1] == -2  # rx at local (0, 0, 1.5) -> cell (10, 10, 1)
    assert g[14, 7, 3] == -1  # tx at local (8, -6, 3.5) -> cell (14, 7, 3)
    assert voxel_cell(tx, rx, vox) == (14, 7, 3)
    assert set(np.unique(g)) <= {-2, -1, 0, 1}
    assert (g[:, :, 0] == 1).sum() > 50  # the ground (z 0..1 layer)
    assert g[10, 13, 2] == 1  # building_a face at y = 8: local y 7 -> iy 13, z 2..3 -> iz 2
    assert voxel_cell((100.0, 0.0, 1.0), rx, vox) is None
    # a tx outside the grid leaves no mark; a grid-corner point beyond the radius is dropped
    g2 = voxel_grid(np.array([[19.0, 19.0, 1.0]]), rx, [(50.0, 0.0, 1.0)], vox)
    assert (g2 == -1).sum() == 0 and (g2 == 1).sum() == 0
