"""Homogeneous transforms as 4x4 numpy arrays (URDF conventions)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def rpy_matrix(rpy: npt.ArrayLike) -> np.ndarray:
    """Rotation matrix of URDF roll-pitch-yaw angles [rad]: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = np.asarray(rpy, dtype=float)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def transform(
    xyz: npt.ArrayLike = (0.0, 0.0, 0.0), rpy: npt.ArrayLike = (0.0, 0.0, 0.0)
) -> np.ndarray:
    """4x4 transform of a URDF ``<origin xyz rpy>``: translation [m] and rotation [rad]."""
    T = np.eye(4)
    T[:3, :3] = rpy_matrix(rpy)
    T[:3, 3] = np.asarray(xyz, dtype=float)
    return T


def axis_transform(joint_type: str, axis: npt.ArrayLike, q: float) -> np.ndarray:
    """Motion of a one-DOF joint: rotation by q [rad] about, or translation by q [m] along, axis."""
    a = np.asarray(axis, dtype=float)
    T = np.eye(4)
    if joint_type == "prismatic":
        T[:3, 3] = a * q
        return T
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    T[:3, :3] = np.eye(3) + np.sin(q) * K + (1.0 - np.cos(q)) * (K @ K)
    return T
