"""Habitat's world frame and ours: the one place where the two meet.

Habitat (habitat-sim's ``geo``: ``UP = +y``, ``FRONT = -z``, ``RIGHT = +x``) is y-up
with the agent looking along -z; this project is z-up with the robot looking along +x.
Positions convert with :data:`HABITAT_TO_WORLD`, which **is** the glTF y-up -> z-up
rotation (``navmesh.meshio.Y_UP_TO_Z_UP``), because a y-up glTF stage sits in
habitat-sim's world as stored (its default stage frame is up +y, front -z)::

    (x, y, z)_world = (x_h, -z_h, y_h)          (x_h, y_h, z_h) = (x, z, -y)_world

So a scene and the episodes on it stay together however the scene is stored: a y-up
glTF goes through the same matrix on load, and a z-up stage (Gibson / MP3D, stage
config ``up = +z, front = +y``) is rotated by habitat-sim with exactly the inverse
matrix, so we read it as stored.  Both conversions are signed permutations: exact in
floating point, both ways.

Rotation: ``start_rotation`` is a quaternion ``[x, y, z, w]`` about Habitat's +y
(habitat-lab's generator writes ``[0, sin(a/2), 0, cos(a/2)]``); it turns the agent's
forward -z_h to ``(-sin a, 0, -cos a)_h``, which is ``(-sin a, cos a, 0)`` here, i.e.
the heading ``a + pi/2`` about +z::

    start_yaw = a + pi/2              a = start_yaw - pi/2        (wrapped to (-pi, pi])

The identity rotation (a = 0) faces our +y.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from navmesh.meshio import Y_UP_TO_Z_UP

#: (3, 3) rotation taking Habitat world coordinates (y-up, -z forward) to ours (z-up, x
#: forward): ``p_world = HABITAT_TO_WORLD @ p_habitat``.  The same matrix as glTF loading.
HABITAT_TO_WORLD: np.ndarray = np.array(Y_UP_TO_Z_UP[:3, :3], dtype=float)
HABITAT_TO_WORLD.setflags(write=False)
#: its inverse (and transpose): ``p_habitat = WORLD_TO_HABITAT @ p_world``
WORLD_TO_HABITAT: np.ndarray = np.array(HABITAT_TO_WORLD.T)
WORLD_TO_HABITAT.setflags(write=False)

#: habitat-sim's agent axes, in Habitat's frame (``habitat_sim.geo``)
HABITAT_UP = (0.0, 1.0, 0.0)
HABITAT_FRONT = (0.0, 0.0, -1.0)

#: the yaw (rad, about our +z) of the identity ``start_rotation``: Habitat's -z is our +y
YAW_OFFSET = math.pi / 2

#: how far from 1 a ``start_rotation``'s norm, and from 0 its x and z, may be
QUAT_TOLERANCE = 1e-3


def wrap_angle(a: float) -> float:
    """``a`` (rad) wrapped to (-pi, pi]."""
    w = math.remainder(float(a), 2 * math.pi)
    return math.pi if w == -math.pi else w


def position_from_habitat(p: Any) -> np.ndarray:
    """``(3,)`` or ``(n, 3)`` Habitat positions -> ours (z-up), exactly: ``(x, -z, y)``."""
    a = np.asarray(p, dtype=float)
    if a.shape[-1:] != (3,):
        raise ValueError(f"positions must have 3 coordinates (x, y, z), got shape {a.shape}")
    return np.stack([a[..., 0], -a[..., 2], a[..., 1]], axis=-1)


def position_to_habitat(p: Any) -> np.ndarray:
    """``(3,)`` or ``(n, 3)`` positions (ours, z-up) -> Habitat's frame, exactly: ``(x, z, -y)``."""
    a = np.asarray(p, dtype=float)
    if a.shape[-1:] != (3,):
        raise ValueError(f"positions must have 3 coordinates (x, y, z), got shape {a.shape}")
    return np.stack([a[..., 0], a[..., 2], -a[..., 1]], axis=-1)


def point_from_habitat(p: Any) -> tuple[float, float, float]:
    """One Habitat position (3 numbers) -> ours as a tuple, exactly :func:`position_from_habitat`."""
    x, y, z = (float(v) for v in p)
    return (x, -z, y)


def point_to_habitat(p: Any) -> tuple[float, float, float]:
    """One position (ours) -> Habitat's frame as a tuple, exactly :func:`position_to_habitat`."""
    x, y, z = (float(v) for v in p)
    return (x, z, -y)


def _quat_values(q: Any) -> list[float]:
    if isinstance(q, (str, bytes)) or not hasattr(q, "__len__"):
        raise ValueError(f"start_rotation must be 4 numbers (x, y, z, w), got {q!r}")
    vals = []
    for v in q:
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise ValueError(f"start_rotation must be 4 real numbers (x, y, z, w), got {q!r}")
        vals.append(float(v))
    if len(vals) != 4:
        raise ValueError(f"start_rotation needs 4 numbers (x, y, z, w), got {len(vals)}")
    if not all(math.isfinite(v) for v in vals):
        raise ValueError(f"start_rotation holds NaN or inf: {vals}")
    norm = math.sqrt(sum(v * v for v in vals))
    if abs(norm - 1.0) > QUAT_TOLERANCE:
        raise ValueError(f"start_rotation {vals} is not a unit quaternion (norm {norm:.6g}; expected 1 within "
                         f"{QUAT_TOLERANCE})")
    return vals


def habitat_rotation_angle(q: Any) -> float:
    """The angle ``a`` (rad, about Habitat's +y, in (-pi, pi]) of a ``start_rotation``
    ``[x, y, z, w]``.  It must be four finite numbers of norm 1 and a rotation about +y
    (x and z within :data:`QUAT_TOLERANCE` of 0); anything else raises ValueError saying
    which (a z-up file, whose rotations are about z, fails here)."""
    x, y, z, w = _quat_values(q)
    if abs(x) > QUAT_TOLERANCE or abs(z) > QUAT_TOLERANCE:
        raise ValueError(f"start_rotation {[x, y, z, w]} is not a rotation about Habitat's +y (x and z must be 0 "
                         f"within {QUAT_TOLERANCE}; Habitat's frame is y-up)")
    return wrap_angle(2.0 * math.atan2(y, w))


def yaw_from_habitat(q: Any) -> float:
    """Our ``start_yaw`` (rad about +z, in (-pi, pi]) for a Habitat ``start_rotation``
    ``[x, y, z, w]`` about +y: ``a + pi/2`` (module docstring)."""
    return wrap_angle(habitat_rotation_angle(q) + YAW_OFFSET)


def yaw_to_habitat(yaw: float) -> list[float]:
    """The Habitat ``start_rotation`` ``[0, sin(a/2), 0, cos(a/2)]`` (habitat-lab's
    generator's form) for our ``yaw``, with ``a = yaw - pi/2`` wrapped to (-pi, pi].
    :func:`yaw_from_habitat` reads it back within a few 1e-16 rad (a unit quaternion's
    components of about 0.7 cannot resolve angles more finely)."""
    a = wrap_angle(float(yaw) - YAW_OFFSET)
    return [0.0, math.sin(a / 2), 0.0, math.cos(a / 2)]


def forward_from_habitat(q: Any) -> np.ndarray:
    """``(3,)`` the agent's forward (Habitat's -z rotated by ``q``), in Habitat's frame.
    Computed from the full quaternion (not via the yaw rule) so tests can check one
    against the other."""
    x, y, z, w = _quat_values(q)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    r = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    return r @ np.array(HABITAT_FRONT)


def frame_rotation(up: Any, front: Any) -> np.ndarray:
    """``(3, 3)`` habitat-sim's ``CoordinateFrame::rotationFrameToWorld`` for a stage whose
    file axes are ``up`` and ``front``: the rotation taking ``up`` to Habitat's +y and
    ``front`` to -z (so ``front x up`` goes to +x).  Raises ValueError unless both are
    finite nonzero 3-vectors at a right angle."""
    u = np.asarray(up, dtype=float).reshape(-1)
    f = np.asarray(front, dtype=float).reshape(-1)
    if u.shape != (3,) or f.shape != (3,) or not (np.isfinite(u).all() and np.isfinite(f).all()):
        raise ValueError(f"up and front must be 3 finite numbers each, got {up!r} and {front!r}")
    nu, nf = np.linalg.norm(u), np.linalg.norm(f)
    if nu < 1e-9 or nf < 1e-9:
        raise ValueError(f"up and front must be nonzero, got {up!r} and {front!r}")
    u, f = u / nu, f / nf
    if abs(float(u @ f)) > 1e-6:
        raise ValueError(f"up {up!r} and front {front!r} must be at a right angle")
    src = np.stack([np.cross(f, u), u, f], axis=1)  # file axes that become +x, +y, -z... (columns)
    dst = np.stack([[1.0, 0.0, 0.0], HABITAT_UP, HABITAT_FRONT], axis=1)
    return dst @ src.T


def stage_to_world(up: Any, front: Any) -> np.ndarray:
    """``(4, 4)`` transform taking a stage file's coordinates to ours (z-up): habitat-sim's
    stage rotation (:func:`frame_rotation`) followed by :data:`HABITAT_TO_WORLD`.  The
    identity for a z-up stage (``up +z, front +y``: Gibson, MP3D), ``Y_UP_TO_Z_UP`` for
    habitat-sim's default frame (``up +y, front -z``: a y-up glTF)."""
    m = np.eye(4)
    m[:3, :3] = HABITAT_TO_WORLD @ frame_rotation(up, front)
    m[np.abs(m) < 1e-12] = 0.0
    return m


__all__ = [
    "HABITAT_TO_WORLD",
    "WORLD_TO_HABITAT",
    "HABITAT_UP",
    "HABITAT_FRONT",
    "YAW_OFFSET",
    "QUAT_TOLERANCE",
    "wrap_angle",
    "position_from_habitat",
    "position_to_habitat",
    "point_from_habitat",
    "point_to_habitat",
    "habitat_rotation_angle",
    "yaw_from_habitat",
    "yaw_to_habitat",
    "forward_from_habitat",
    "frame_rotation",
    "stage_to_world",
]
