"""World <-> local-frame conversions of the robot state (layout from :mod:`.features`).

A local frame is ``(origin (n, 3) world, yaw (n,))``: origin = base xy at the
frame's ``ground_ref`` height, x along the heading. Rotations are numpy, batched.
"""

from __future__ import annotations

import numpy as np

from armp_nav.motion.features import STATE


def rotz(yaw: np.ndarray) -> np.ndarray:
    """(...,) -> (..., 3, 3) rotation about z."""
    yaw = np.asarray(yaw, dtype=float)
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.zeros(yaw.shape + (3, 3))
    R[..., 0, 0] = c
    R[..., 0, 1] = -s
    R[..., 1, 0] = s
    R[..., 1, 1] = c
    R[..., 2, 2] = 1.0
    return R


def heading_of(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (...,) yaw of the body x axis projected on the ground."""
    return np.arctan2(R[..., 1, 0], R[..., 0, 0])


def _rot_shape(vs: tuple, cs: tuple) -> tuple:
    """np.broadcast_shapes(vs, cs + (1,)) for ``cs = (n, 1, ..., 1)``, without its cost
    in the common case of one angle per leading row."""
    if len(vs) == len(cs) + 1 and vs[0] == cs[0]:
        return vs
    return np.broadcast_shapes(vs, cs + (1,))


def _rot_xy(v: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """``v (n, ..., k)`` with its first two components rotated counter-clockwise by ``yaw (n,)``
    and the others copied."""
    shape = (-1,) + (1,) * (v.ndim - 2)
    c = np.cos(yaw).reshape(shape)
    s = np.sin(yaw).reshape(shape)
    out = np.empty(_rot_shape(v.shape, c.shape))
    x, y = v[..., 0], v[..., 1]
    out[..., 0] = c * x - s * y
    out[..., 1] = s * x + c * y
    if v.shape[-1] > 2:
        out[..., 2:] = v[..., 2:]
    return out


def rot2(v: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Rotate planar vectors ``v (n, ..., 2)`` by ``yaw (n,)`` (counter-clockwise)."""
    return _rot_xy(v, yaw)


def rot3(v: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Rotate 3-vectors ``v (n, ..., 3)`` about z by ``yaw (n,)``."""
    return _rot_xy(v, yaw)


def rot6d(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 6): the first two columns, column by column."""
    return np.concatenate([R[..., :, 0], R[..., :, 1]], -1)


def from_rot6d(r: np.ndarray) -> np.ndarray:
    """(..., 6) -> (..., 3, 3) by Gram-Schmidt (the inverse of :func:`rot6d` on rotations)."""
    a, b = r[..., 0:3], r[..., 3:6]
    x = a / np.maximum(np.linalg.norm(a, axis=-1, keepdims=True), 1e-9)
    b = b - np.sum(x * b, -1, keepdims=True) * x
    y = b / np.maximum(np.linalg.norm(b, axis=-1, keepdims=True), 1e-9)
    out = np.empty(r.shape[:-1] + (3, 3))
    out[..., 0], out[..., 1] = x, y
    x0, x1, x2 = x[..., 0], x[..., 1], x[..., 2]  # z = x cross y, as np.cross computes it
    y0, y1, y2 = y[..., 0], y[..., 1], y[..., 2]
    out[..., 0, 2] = x1 * y2 - x2 * y1
    out[..., 1, 2] = x2 * y0 - x0 * y2
    out[..., 2, 2] = x0 * y1 - x1 * y0
    return out


def encode_state(world: dict[str, np.ndarray], origin: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """World state -> ``(n, STATE.size)`` in the local frames ``(origin (n, 3), yaw (n,))``.

    world : base_pos (n, 3), base_rot (n, 3, 3), base_vel (n, 3), base_angvel (n, 3),
    feet_pos (n, 4, 3), feet_vel (n, 4, 3), contacts (n, 4); all world.
    """
    neg = -np.asarray(yaw, dtype=float)
    n = len(neg)
    r_local = rotz(neg) @ world["base_rot"]
    return STATE.pack({
        "root_height": world["base_pos"][:, 2:3] - origin[:, 2:3],
        "root_vel": rot3(world["base_vel"], neg),
        "root_rot6d": rot6d(r_local),
        "root_angvel": rot3(world["base_angvel"], neg),
        "feet_pos": rot3(world["feet_pos"] - origin[:, None, :], neg).reshape(n, 12),
        "feet_vel": rot3(world["feet_vel"], neg).reshape(n, 12),
        "contacts": np.asarray(world["contacts"], dtype=float),
    })


def decode_state(state: np.ndarray, origin: np.ndarray, yaw: np.ndarray) -> dict[str, np.ndarray]:
    """Inverse of :func:`encode_state` (contacts stay the raw network values)."""
    yaw = np.asarray(yaw, dtype=float)
    n = state.shape[0]
    g = STATE.get
    base_pos = origin + np.concatenate([np.zeros((n, 2)), g(state, "root_height")], -1)
    return {
        "base_pos": base_pos,
        "base_rot": rotz(yaw) @ from_rot6d(g(state, "root_rot6d")),
        "base_vel": rot3(g(state, "root_vel"), yaw),
        "base_angvel": rot3(g(state, "root_angvel"), yaw),
        "feet_pos": rot3(g(state, "feet_pos").reshape(n, 4, 3), yaw) + origin[:, None, :],
        "feet_vel": rot3(g(state, "feet_vel").reshape(n, 4, 3), yaw),
        "contacts": g(state, "contacts").copy(),
    }


__all__ = ["rotz", "heading_of", "rot2", "rot3", "rot6d",
           "from_rot6d", "encode_state", "decode_state"]
