"""An Unscented Kalman Filter on SE(3) x R^9 with an SO(3) error state.

Nominal state: position ``p`` [m], velocity ``v`` [m/s] (world), orientation ``R``
(base -> world), gyro bias ``bg`` [rad/s], accel bias ``ba`` [m/s^2]. The covariance lives
on the 15-D error state ``[dp, dv, dtheta, dbg, dba]`` with ``R = R_hat Exp(dtheta)``
(right perturbation), so the orientation is never a renormalised 4-vector: sigma points are
``R_hat Exp(+-sqrt((n+lambda) P) columns)`` and their mean is found on the manifold.

Prediction integrates IMU samples (or applies odometry increments) to every sigma point;
the measurement is a full pose (from scan-to-map registration), compared in the tangent
space at the predicted mean.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from scenekit.scan.geometry import F64, exp_so3, log_so3

__all__ = ["PoseUKF", "UkfNoise"]

N = 15
GRAVITY = np.array([0.0, 0.0, -9.81])  # [m/s^2]


@dataclass(frozen=True)
class UkfNoise:
    """Noise densities and initial uncertainties (1-sigma)."""

    gyro: float = 0.003  # [rad/s/sqrt(Hz)]-ish per-second white noise
    accel: float = 0.05  # [m/s^2/sqrt(Hz)]
    gyro_bias_walk: float = 1e-4  # [rad/s/sqrt(s)]
    accel_bias_walk: float = 1e-3  # [m/s^2/sqrt(s)]
    odom_pos_per_m: float = 0.05  # odometry position noise per metre travelled [-]
    odom_rot_per_m: float = 0.03  # odometry heading noise per metre [rad/m]
    init_pos: float = 0.01  # [m]
    init_vel: float = 0.05  # [m/s]
    init_rot: float = 0.02  # [rad]
    init_gyro_bias: float = 0.005  # [rad/s]
    init_accel_bias: float = 0.1  # [m/s^2]


@dataclass
class PoseUKF:
    """The filter. Call :meth:`predict_imu` / :meth:`predict_odometry`, then :meth:`update_pose`."""

    p: F64
    v: F64
    r: F64
    bg: F64 = field(default_factory=lambda: np.zeros(3))
    ba: F64 = field(default_factory=lambda: np.zeros(3))
    noise: UkfNoise = field(default_factory=UkfNoise)
    cov: F64 = field(default_factory=lambda: np.zeros((N, N)))
    kappa: float = 0.0

    def __post_init__(self) -> None:
        if not self.cov.any():
            n = self.noise
            sig = [n.init_pos] * 3 + [n.init_vel] * 3 + [n.init_rot] * 3
            sig += [n.init_gyro_bias] * 3 + [n.init_accel_bias] * 3
            self.cov = np.diag(np.square(sig))

    # ----------------------------------------------------------------- sigma points
    def _weights(self) -> tuple[F64, float]:
        lam = self.kappa
        w = np.full(2 * N + 1, 1.0 / (2 * (N + lam)))
        w[0] = lam / (N + lam)
        return w, lam

    def _offsets(self) -> F64:
        """Error-state sigma offsets (2N+1, N)."""
        _, lam = self._weights()
        cov = 0.5 * (self.cov + self.cov.T)
        try:
            chol = np.linalg.cholesky((N + lam) * cov)
        except np.linalg.LinAlgError:
            vals, vecs = np.linalg.eigh((N + lam) * cov)
            chol = vecs * np.sqrt(np.clip(vals, 1e-15, None))
        return np.vstack([np.zeros(N), chol.T, -chol.T])

    def _sigma(self) -> tuple[F64, F64, F64, F64, F64, F64]:
        d = self._offsets()
        p = self.p + d[:, 0:3]
        v = self.v + d[:, 3:6]
        r = self.r @ exp_so3(d[:, 6:9])
        bg = self.bg + d[:, 9:12]
        ba = self.ba + d[:, 12:15]
        return d, p, v, r, bg, ba

    def _recombine(self, p: F64, v: F64, r: F64, bg: F64, ba: F64, q: F64) -> None:
        """Mean (orientation on the manifold) and covariance of propagated sigma points."""
        w, _ = self._weights()
        r_mean = r[0].copy()
        for _ in range(5):
            delta = log_so3(np.einsum("ji,njk->nik", r_mean, r))
            step = (w[:, None] * delta).sum(axis=0)
            r_mean = r_mean @ exp_so3(step)
            if np.linalg.norm(step) < 1e-10:
                break
        delta = log_so3(np.einsum("ji,njk->nik", r_mean, r))
        x = np.hstack([p, v, delta, bg, ba])
        mean = (w[:, None] * x).sum(axis=0)
        mean[6:9] = 0.0
        dx = x - mean
        self.cov = np.einsum("n,ni,nj->ij", w, dx, dx) + q
        self.p, self.v, self.r = mean[0:3], mean[3:6], r_mean
        self.bg, self.ba = mean[9:12], mean[12:15]

    # ----------------------------------------------------------------- prediction
    def predict_imu(self, dts: F64, gyro: F64, accel: F64) -> None:
        """Integrate IMU samples (base frame): ``dts`` [s] (K,), ``gyro`` [rad/s], ``accel`` [m/s^2] (K,3)."""
        _, p, v, r, bg, ba = self._sigma()
        for dt, w, f in zip(dts, gyro, accel, strict=True):
            a = np.einsum("nij,nj->ni", r, f - ba) + GRAVITY
            p = p + v * dt + 0.5 * a * dt * dt
            v = v + a * dt
            r = r @ exp_so3((w - bg) * dt)
        total = float(np.sum(dts))
        n = self.noise
        q = self._process_noise(
            (0.5 * n.accel * total**1.5) ** 2, n.accel**2 * total, n.gyro**2 * total, total
        )
        self._recombine(p, v, r, bg, ba, q)

    def predict_gyro_odometry(self, dts: F64, gyro: F64, delta: F64) -> None:
        """Rotation from the gyro (bias-corrected), translation from an odometry increment.

        ``delta`` (4x4) is the odometry motion over the same interval in the base frame at
        its start; its translation is applied in each sigma point's starting orientation
        (legged odometry drifts in heading far more than a gyro, and an accelerometer drifts
        in position far more than odometry).
        """
        _, p, _v, r, bg, ba = self._sigma()
        total = float(np.sum(dts))
        p2, v2, _, var_p, var_v = self._odometry_step(p, r, delta, total)
        for dt, w in zip(dts, gyro, strict=True):
            r = r @ exp_so3((w - bg) * dt)
        q = self._process_noise(var_p, var_v, self.noise.gyro**2 * total, total)
        self._recombine(p2, v2, r, bg, ba, q)

    def predict_odometry(self, delta: F64, dt: float) -> None:
        """Apply an odometry increment ``delta`` (4x4, base frame) over ``dt`` [s]."""
        _, p, _v, r, bg, ba = self._sigma()
        p2, v2, dist, var_p, var_v = self._odometry_step(p, r, delta, dt)
        r2 = r @ delta[:3, :3]
        q = self._process_noise(var_p, var_v, (self.noise.odom_rot_per_m * dist + 0.002) ** 2, dt)
        self._recombine(p2, v2, r2, bg, ba, q)

    def _odometry_step(
        self, p: F64, r: F64, delta: F64, dt: float
    ) -> tuple[F64, F64, float, float, float]:
        """Sigma positions ``p`` moved by the translation of the odometry increment ``delta``
        (4x4, base frame) in their orientations ``r`` over ``dt`` [s]: the new positions and
        velocities, the distance [m], and the position [m^2] and velocity [m^2/s^2] variances."""
        step = delta[:3, 3]
        p2 = p + np.einsum("nij,j->ni", r, step)
        v2 = (p2 - p) / max(dt, 1e-6)
        dist = float(np.linalg.norm(step))
        per_m = self.noise.odom_pos_per_m
        return p2, v2, dist, (per_m * dist + 0.002) ** 2, (0.1 + per_m * dist / max(dt, 1e-6)) ** 2

    def _process_noise(self, var_p: float, var_v: float, var_r: float, dt: float) -> F64:
        """Diagonal process noise: position, velocity and rotation variances, then the gyro and
        accelerometer bias random walks over ``dt`` [s]."""
        n = self.noise
        q = np.zeros(N)
        q[0:3] = var_p
        q[3:6] = var_v
        q[6:9] = var_r
        q[9:12] = n.gyro_bias_walk**2 * dt
        q[12:15] = n.accel_bias_walk**2 * dt
        return np.diag(q)

    # ----------------------------------------------------------------- update
    def update_pose(self, p_meas: F64, r_meas: F64, sigma_pos: float, sigma_rot: float) -> F64:
        """Fuse a measured pose with 1-sigma ``sigma_pos`` [m] and ``sigma_rot`` [rad]; return the innovation."""
        w, _ = self._weights()
        d, p, _, r, _, _ = self._sigma()
        z = np.hstack([p, log_so3(np.einsum("ji,njk->nik", self.r, r))])
        z_mean = (w[:, None] * z).sum(axis=0)
        dz = z - z_mean
        s = np.einsum("n,ni,nj->ij", w, dz, dz)
        s += np.diag([sigma_pos**2] * 3 + [sigma_rot**2] * 3)
        c = np.einsum("n,ni,nj->ij", w, d, dz)
        gain = c @ np.linalg.inv(s)
        y: F64 = np.hstack([p_meas, log_so3(self.r.T @ r_meas)]) - z_mean
        dx = gain @ y
        self.p = self.p + dx[0:3]
        self.v = self.v + dx[3:6]
        self.r = self.r @ exp_so3(dx[6:9])
        self.bg = self.bg + dx[9:12]
        self.ba = self.ba + dx[12:15]
        self.cov = self.cov - gain @ s @ gain.T
        self.cov = 0.5 * (self.cov + self.cov.T)
        return y

    def pose(self) -> F64:
        """Current base -> world 4x4."""
        t: F64 = np.eye(4)
        t[:3, :3], t[:3, 3] = self.r, self.p
        return t
