"""Roll-pitch-yaw about fixed axes, the one Euler convention of the inputs we read.

``R = Rz(yaw) Ry(pitch) Rx(roll)`` for angles ``(roll, pitch, yaw)``: URDF ``rpy``
attributes, obstacle poses and the MMM ``RootRotation`` element (three angles in file
order) all use it.
"""

from __future__ import annotations

import numpy as np


def rpy_matrices(angles: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) from angles (..., 3) = (roll, pitch, yaw) in rad."""
    ang = np.asarray(angles, dtype=np.float64)
    cr, sr = np.cos(ang[..., 0]), np.sin(ang[..., 0])
    cp, sp = np.cos(ang[..., 1]), np.sin(ang[..., 1])
    cy, sy = np.cos(ang[..., 2]), np.sin(ang[..., 2])
    out = np.empty(ang.shape[:-1] + (3, 3), dtype=np.float64)
    out[..., 0, 0] = cy * cp
    out[..., 0, 1] = cy * sp * sr - sy * cr
    out[..., 0, 2] = cy * sp * cr + sy * sr
    out[..., 1, 0] = sy * cp
    out[..., 1, 1] = sy * sp * sr + cy * cr
    out[..., 1, 2] = sy * sp * cr - cy * sr
    out[..., 2, 0] = -sp
    out[..., 2, 1] = cp * sr
    out[..., 2, 2] = cp * cr
    return out
