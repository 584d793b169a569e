"""The UKF against known motion, and alignment of a generated bundle."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from scenekit.scan.align import align_bundle
from scenekit.scan.bundle import read_bundle
from scenekit.scan.config import AlignConfig
from scenekit.scan.evaluate import ate_rmse, umeyama
from scenekit.scan.geometry import exp_so3, log_so3
from scenekit.scan.ukf import GRAVITY, PoseUKF


def _circle(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A 2 m circle at 0.5 rad/s, heading along the path, gently rolling."""
    w = 0.5
    p = np.stack([2 * np.sin(w * t), 2 - 2 * np.cos(w * t), 0.1 * np.sin(t)], axis=1)
    r = Rotation.from_euler(
        "ZYX", np.stack([w * t, 0.05 * np.sin(2 * t), 0.05 * np.cos(t)], axis=1)
    )
    return p, r.as_matrix()


def test_ukf_tracks_known_motion_and_learns_gyro_bias() -> None:
    dt = 0.01
    t = np.arange(0, 20, dt)
    p, r = _circle(t)
    rel = np.einsum("nji,njk->nik", r[:-1], r[1:])
    gyro = log_so3(rel) / dt
    acc = np.gradient(np.gradient(p, dt, axis=0), dt, axis=0)
    f = np.einsum("nji,nj->ni", r, acc - GRAVITY)[:-1]
    bias = np.array([0.01, -0.02, 0.015])
    v0 = np.gradient(p, dt, axis=0)[0]
    ukf = PoseUKF(p=p[0].copy(), v=v0, r=r[0].copy())
    rng = np.random.default_rng(0)
    step = 20  # a pose measurement every 0.2 s
    errs = []
    for k in range(0, len(t) - step - 1, step):
        sl = slice(k, k + step)
        ukf.predict_imu(np.full(step, dt), gyro[sl] + bias, f[sl])
        j = k + step
        noisy = p[j] + rng.normal(0, 0.005, 3)
        ukf.update_pose(noisy, r[j] @ exp_so3(rng.normal(0, 0.002, 3)), 0.005, 0.002)
        errs.append(np.linalg.norm(ukf.p - p[j]))
    assert np.mean(errs[-20:]) < 0.01
    rot_err = np.linalg.norm(log_so3(ukf.r.T @ r[j]))
    assert rot_err < np.radians(0.3)
    np.testing.assert_allclose(ukf.bg, bias, atol=3e-3)
    # the orientation stays a proper rotation (manifold update, not a renormalised vector)
    np.testing.assert_allclose(ukf.r @ ukf.r.T, np.eye(3), atol=1e-9)


def test_ukf_odometry_prediction_follows_increments() -> None:
    ukf = PoseUKF(p=np.zeros(3), v=np.zeros(3), r=np.eye(3))
    delta = np.eye(4)
    delta[:3, :3] = exp_so3(np.array([0.0, 0.0, 0.1]))
    delta[:3, 3] = [0.2, 0.0, 0.0]
    pose = np.eye(4)
    for _ in range(10):
        ukf.predict_odometry(delta, 0.5)
        pose = pose @ delta
    # the unscented mean of a curved path is not quite the image of the mean: within 2 mm
    np.testing.assert_allclose(ukf.pose()[:3, 3], pose[:3, 3], atol=2e-3)
    np.testing.assert_allclose(ukf.pose()[:3, :3], pose[:3, :3], atol=1e-9)


def test_umeyama_recovers_a_rigid_motion() -> None:
    rng = np.random.default_rng(1)
    a = rng.normal(size=(30, 3))
    t = np.eye(4)
    t[:3, :3] = exp_so3(np.array([0.1, -0.2, 0.3]))
    t[:3, 3] = [1, 2, 3]
    b = a @ t[:3, :3].T + t[:3, 3]
    np.testing.assert_allclose(umeyama(a, b), t, atol=1e-9)
    assert ate_rmse(a, b, dof=6)[0] < 1e-9
    assert ate_rmse(a, b)[0] > 0.01  # not a yaw-only motion


def test_align_small_bundle(small_bundle: Path) -> None:
    b = read_bundle(small_bundle)
    assert b.ground_truth is not None
    gt = b.ground_truth.matrices()
    for prediction in ("imu", "odometry"):
        a = align_bundle(b, AlignConfig(prediction=prediction))
        ate, _ = ate_rmse(a.poses[:, :3, 3], gt[:, :3, 3])
        assert ate < 0.02, (prediction, ate)
        assert all(a.updated)
        # roll/pitch levelled by gravity: within 0.5 deg of the truth everywhere
        err = log_so3(np.einsum("nji,njk->nik", gt[:, :3, :3], a.poses[:, :3, :3]))
        assert np.degrees(np.abs(err[:, :2]).max()) < 0.5


def test_deskew_with_per_point_time(tmp_path: Path) -> None:
    """A 0.1 s sweep while walking/turning smears the scan; per-point time undoes it."""
    from scenekit.scan.simulate import SimConfig, simulate_bundle

    from .conftest import SMALL

    bundle = tmp_path / "sweep"
    simulate_bundle(bundle, SMALL.model_copy(update={"sweep_s": 0.1, "max_scans": 12}))
    b = read_bundle(bundle)
    scan = b.scan(3)
    assert scan.time is not None and scan.time.min() >= 0.0 and scan.time.max() < 0.1
    assert b.ground_truth is not None
    gt = b.ground_truth.matrices()[:, :3, 3]
    ate = {}
    for deskew in (False, True):
        a = align_bundle(b, AlignConfig(deskew=deskew))
        ate[deskew] = ate_rmse(a.poses[:, :3, 3], gt)[0]
    assert ate[True] < 0.005 < ate[False], ate
    assert isinstance(SimConfig().sweep_s, float)
