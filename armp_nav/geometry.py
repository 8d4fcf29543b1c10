"""Rotations and angles: the one implementation of each, pure numpy, batched.

Conventions (as the rest of the project): world frame z-up; a quaternion is
``(x, y, z, w)``, scalar last, as pybullet and ``scipy.spatial.transform.Rotation``
write it; a rotation matrix ``R`` maps body-frame vectors to the world frame
(``v_world = R @ v_body``), so its columns are the body axes in world coordinates.
Every function takes any number of leading axes (``...``).
"""

from __future__ import annotations

import numpy as np


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions (x, y, z, w) -> (..., 3, 3) rotation matrices.

    The quaternion need not be unit: it is normalised first (a zero quaternion gives NaN).
    """
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 4) unit quaternions (x, y, z, w) with w >= 0.

    Each component's magnitude from the diagonal, its sign from the off-diagonal
    differences (w >= 0), cheap for small batches; near half turns (w ~ 0), where those
    signs degenerate, Shepperd's method. (``armp_nav.motion._kernels._quat`` is the
    compiled twin of this function for the planner.)
    """
    R = np.asarray(R, dtype=float)
    d0, d1, d2 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    q = np.empty(R.shape[:-2] + (4,))
    q[..., 3] = 0.5 * np.sqrt(np.maximum(0.0, 1.0 + d0 + d1 + d2))
    q[..., 0] = np.copysign(0.5 * np.sqrt(np.maximum(0.0, 1.0 + d0 - d1 - d2)), R[..., 2, 1] - R[..., 1, 2])
    q[..., 1] = np.copysign(0.5 * np.sqrt(np.maximum(0.0, 1.0 - d0 + d1 - d2)), R[..., 0, 2] - R[..., 2, 0])
    q[..., 2] = np.copysign(0.5 * np.sqrt(np.maximum(0.0, 1.0 - d0 - d1 + d2)), R[..., 1, 0] - R[..., 0, 1])
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    near_pi = q[..., 3] < 1e-3  # the signs above degenerate near half turns: use Shepperd there
    if np.any(near_pi):
        q[near_pi] = _shepperd(R[near_pi])
    return q


def _shepperd(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 4) (x, y, z, w) with w >= 0 (Shepperd's method, batched)."""
    R = np.asarray(R, dtype=float)
    tr = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    cand = np.stack([
        np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1], 1 + tr], -1),
        np.stack([1 + R[..., 0, 0] - R[..., 1, 1] - R[..., 2, 2], R[..., 0, 1] + R[..., 1, 0],
                  R[..., 0, 2] + R[..., 2, 0], R[..., 2, 1] - R[..., 1, 2]], -1),
        np.stack([R[..., 0, 1] + R[..., 1, 0], 1 + R[..., 1, 1] - R[..., 0, 0] - R[..., 2, 2],
                  R[..., 1, 2] + R[..., 2, 1], R[..., 0, 2] - R[..., 2, 0]], -1),
        np.stack([R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1],
                  1 + R[..., 2, 2] - R[..., 0, 0] - R[..., 1, 1], R[..., 1, 0] - R[..., 0, 1]], -1),
    ], -2)  # (..., 4 candidates, 4)
    diag = np.stack([tr, R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]], -1)
    best = np.argmax(diag, axis=-1)
    q = np.take_along_axis(cand, best[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return q * np.where(q[..., 3:4] < 0, -1.0, 1.0)


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """(...,) angles (rad) -> the same angles wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def yaw_quat(yaw: np.ndarray) -> np.ndarray:
    """(n,) yaw -> (n, 4) quaternion (x, y, z, w) about +z."""
    yaw = np.asarray(yaw, float)
    half = yaw / 2
    out = np.zeros(yaw.shape + (4,))
    out[..., 2] = np.sin(half)
    out[..., 3] = np.cos(half)
    return out


def quat_yaw(q: np.ndarray) -> np.ndarray:
    """(n, 4) quaternion (x, y, z, w) -> (n,) heading of the body x axis about +z."""
    x, y, z, w = np.moveaxis(np.asarray(q, float), -1, 0)
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


__all__ = ["quat_to_matrix", "matrix_to_quat", "wrap_angle", "yaw_quat", "quat_yaw"]
