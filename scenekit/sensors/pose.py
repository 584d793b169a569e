"""Receiver heading frames and mounted-sensor poses (numpy only).

The heading frame of a receiver has +x along its heading (yaw ``psi`` [rad] about the world
z axis from +x), +y to its left and +z up. A sensor mounted at ``offset`` [m] in that frame
sits at ``rx + Rz(psi) @ offset`` in the world.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

__all__ = [
    "camera_axes",
    "extrinsics",
    "headings",
    "mount_position",
    "rot_x",
    "rot_y",
    "rot_z",
    "sionna_angles",
]

F64 = npt.NDArray[np.float64]


def rot_z(a: float) -> F64:
    """Rotation by ``a`` [rad] about z."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_y(a: float) -> F64:
    """Rotation by ``a`` [rad] about y."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_x(a: float) -> F64:
    """Rotation by ``a`` [rad] about x."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def headings(
    positions: F64, velocities: F64, sets: Sequence[str], fixed_deg: float | None = None
) -> F64:
    """Heading [rad] per receiver sample.

    ``fixed_deg`` wins; otherwise the velocity direction, otherwise the direction to the next
    sample of the same set (the previous one for the last sample), otherwise 0 (+x).
    """
    n = len(positions)
    if fixed_deg is not None:
        return np.full(n, math.radians(fixed_deg))
    out = np.zeros(n)
    for i in range(n):
        v = velocities[i, :2]
        if float(np.hypot(v[0], v[1])) > 1e-9:
            out[i] = math.atan2(float(v[1]), float(v[0]))
            continue
        j = i + 1 if i + 1 < n and sets[i + 1] == sets[i] else i - 1
        if 0 <= j < n and sets[j] == sets[i]:
            d = positions[max(i, j)] - positions[min(i, j)]
            if float(np.hypot(d[0], d[1])) > 1e-9:
                out[i] = math.atan2(float(d[1]), float(d[0]))
    return out


def mount_position(rx: F64, heading: float, offset: Sequence[float]) -> F64:
    """World position [m] of a sensor mounted at ``offset`` in the heading frame."""
    return np.asarray(rx, dtype=np.float64) + rot_z(heading) @ np.asarray(offset, dtype=np.float64)


def sionna_angles(heading: float, yaw_deg: float, pitch_deg: float, roll_deg: float) -> F64:
    """Sionna ``Camera`` orientation (alpha, beta, gamma) [rad]: rotations about z, y, x.

    Pitch up is a negative rotation about y (it turns +x towards +z).
    """
    return np.array(
        [heading + math.radians(yaw_deg), -math.radians(pitch_deg), math.radians(roll_deg)]
    )


def camera_axes(angles: F64) -> F64:
    """World rotation of the camera body: columns forward (+x), left (+y), up (+z)."""
    a, b, g = (float(x) for x in angles)
    return rot_z(a) @ rot_y(b) @ rot_x(g)


def extrinsics(position: F64, angles: F64) -> F64:
    """4x4 world-to-camera matrix in the OpenCV convention (x right, y down, z forward).

    A world point ``p`` maps to ``(E @ [p, 1])[:3]``; with the intrinsics ``K`` it lands on
    pixel ``K @ q / q[2]``.
    """
    body = camera_axes(angles)
    fwd, left, up = body[:, 0], body[:, 1], body[:, 2]
    r_wc = np.stack([-left, -up, fwd], axis=1)  # camera -> world, OpenCV axes
    e = np.eye(4)
    e[:3, :3] = r_wc.T
    e[:3, 3] = -r_wc.T @ np.asarray(position, dtype=np.float64)
    return e
