"""Per-sample channel statistics and transmit-beam sweeps, in numpy (no Sionna).

Axis names follow Sionna RT 2.2 with a synthetic array: ``a`` is
``[rx, rx_ant, tx, tx_ant, path]``, ``tau`` and ``valid`` are ``[rx, tx, path]``,
``interactions`` is ``[depth, rx, tx, path]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = [
    "Codebook",
    "PathStats",
    "beam_powers",
    "dft_codebook",
    "file_codebook",
    "grid_codebook",
    "path_stats",
    "top_k",
]

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex64]


@dataclass(frozen=True)
class PathStats:
    """Per (rx, tx) link: LoS flag, valid paths, gain [dB], RMS delay spread [s], K-factor [dB]."""

    los: npt.NDArray[np.bool_]
    n_paths: npt.NDArray[np.int32]
    path_gain_db: FloatArray
    rms_delay_spread_s: FloatArray
    k_factor_db: FloatArray


def path_stats(
    a: npt.NDArray[np.complexfloating],
    tau: npt.NDArray[np.floating],
    valid: npt.NDArray[np.bool_],
    interactions: npt.NDArray[np.integer],
) -> PathStats:
    """Link statistics from per-path gains; the power of a path is averaged over antenna pairs.

    Gain ``-inf`` and delay spread ``nan`` where a link has no path; K-factor (LoS power over
    the rest) is ``-inf`` without LoS and ``+inf`` for a LoS-only link.
    """
    power = (np.abs(a.astype(np.complex128)) ** 2).mean(axis=(1, 3))  # [rx, tx, path]
    power = np.where(valid, power, 0.0)
    no_bounce = (interactions == 0).all(axis=0) if interactions.shape[0] else True
    is_los = np.asarray(valid & no_bounce, dtype=bool)
    total = power.sum(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        gain_db = 10.0 * np.log10(total)
        t = np.where(valid, tau.astype(np.float64), 0.0)
        mean = (power * t).sum(axis=-1) / total
        var = (power * t**2).sum(axis=-1) / total - mean**2
        spread = np.sqrt(np.maximum(var, 0.0))
        los_p = np.where(is_los, power, 0.0).sum(axis=-1)
        k_db = 10.0 * np.log10(los_p / (total - los_p))
    k_db = np.where(los_p > 0, k_db, -np.inf)
    k_db = np.where((los_p > 0) & (total - los_p <= 0), np.inf, k_db)
    return PathStats(
        los=np.asarray(is_los.any(axis=-1), dtype=bool),
        n_paths=valid.sum(axis=-1).astype(np.int32),
        path_gain_db=np.where(total > 0, gain_db, -np.inf),
        rms_delay_spread_s=np.where(total > 0, spread, np.nan),
        k_factor_db=k_db,
    )


@dataclass(frozen=True)
class Codebook:
    """Transmit beams: unit-norm weights ``[beam, tx_ant]`` and their pointing in the array frame.

    Angles [rad] are in the array's local frame (boresight +x): azimuth from +x towards +y,
    elevation above the x-y plane; ``nan`` for beams read from a file.
    """

    weights: npt.NDArray[np.complex64]
    azimuth_rad: FloatArray
    elevation_rad: FloatArray
    kind: str


def _steering(
    positions_wl: FloatArray, az: FloatArray, el: FloatArray
) -> npt.NDArray[np.complex128]:
    """Unit-norm beamforming weights ``[beam, ant]`` that point at (az, el)."""
    k = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1)
    phase = 2 * np.pi * k @ positions_wl.T  # [beam, ant]
    w = np.exp(-1j * phase)
    norm = np.linalg.norm(w, axis=1, keepdims=True)
    return np.asarray(w / norm)


def _ports(positions_wl: FloatArray, num_ant: int) -> FloatArray:
    """Positions per antenna port: Sionna numbers ports pattern-major (pattern * size + pos)."""
    reps = num_ant // positions_wl.shape[0]
    return np.tile(positions_wl, (reps, 1))


def dft_codebook(
    positions_wl: FloatArray, num_rows: int, num_cols: int, num_ant: int, oversampling: int = 1
) -> Codebook:
    """Oversampled 2-D DFT beams for a planar array with positions in wavelengths ``[pos, 3]``.

    Beams sit on the grid of direction cosines ``u = -1 + (2k + 1) / (O N)`` along the array's
    local y (columns) and z (rows); grid points outside the visible region are dropped.
    """

    def grid(n: int) -> FloatArray:
        m = n * oversampling
        return np.asarray(-1.0 + (2 * np.arange(m) + 1) / m) if n > 1 else np.zeros(1)

    gy, gz = np.meshgrid(grid(num_cols), grid(num_rows))
    keep = gy**2 + gz**2 <= 1.0
    uy, uz = gy[keep], gz[keep]
    el = np.arcsin(uz)
    az = np.arctan2(uy, np.sqrt(np.maximum(1.0 - uy**2 - uz**2, 0.0)))
    w = _steering(_ports(positions_wl, num_ant), az, el)
    return Codebook(w.astype(np.complex64), az, el, "dft")


def grid_codebook(
    positions_wl: FloatArray, num_ant: int, azimuth_deg: list[float], elevation_deg: list[float]
) -> Codebook:
    """Steering vectors on an azimuth x elevation grid [deg] (elevation slowest)."""
    ga, ge = np.meshgrid(np.radians(azimuth_deg), np.radians(elevation_deg))
    az, el = ga.ravel(), ge.ravel()
    w = _steering(_ports(positions_wl, num_ant), az, el)
    return Codebook(w.astype(np.complex64), az, el, "grid")


def file_codebook(weights: npt.NDArray[np.complexfloating], num_ant: int) -> Codebook:
    """Weights ``[beam, tx_ant]`` from a file, normalised to unit norm per beam."""
    w = np.asarray(weights, dtype=np.complex128)
    if w.ndim != 2 or w.shape[1] != num_ant or w.shape[0] == 0:
        raise ValueError(f"codebook must be [n_beams, {num_ant}], got {list(w.shape)}")
    norm = np.linalg.norm(w, axis=1, keepdims=True)
    if (norm == 0).any():
        raise ValueError("codebook has an all-zero beam")
    nan = np.full(w.shape[0], np.nan)
    return Codebook((w / norm).astype(np.complex64), nan, nan.copy(), "file")


def beam_powers(
    h: npt.NDArray[np.complexfloating], weights: npt.NDArray[np.complexfloating]
) -> FloatArray:
    """Received power gain per beam ``[rx, tx, beam]`` (linear, per unit transmit power).

    ``h`` is a CFR ``[rx, rx_ant, tx, tx_ant, time, subcarrier]``; power is summed over
    receive antennas and averaged over time and subcarriers.
    """
    y = np.einsum("rats...,bs->ratb...", h.astype(np.complex64), weights.astype(np.complex64))
    p = (np.abs(y) ** 2).astype(np.float64)  # [rx, rx_ant, tx, beam, time, sc]
    return np.asarray(p.sum(axis=1).mean(axis=(-2, -1)))


def top_k(powers: FloatArray, k: int) -> npt.NDArray[np.int32]:
    """Indices of the ``k`` strongest beams, strongest first ``[..., k]`` (ties: lower index)."""
    k = min(k, powers.shape[-1])
    order = np.argsort(-powers, axis=-1, kind="stable")
    return order[..., :k].astype(np.int32)
