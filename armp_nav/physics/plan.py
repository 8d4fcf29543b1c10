"""Planned frames as arrays, validated, and the reference a tracker follows between them.

A plan is what :meth:`armp_nav.ARMP.step` returns, one robot: a list of
:class:`~armp_nav.motion.planner.Frame` at 30 Hz (or a dict of the same arrays
stacked, ``t (T,)``, ``base_pos (T, 3)``, ``base_quat (T, 4)``, ``feet_pos (T, 4, 3)``,
``contacts (T, 4)``, ``joint_angles (T, 12)``). The reference velocities and
accelerations come from the planned positions (central differences at 30 Hz), so
they agree with the positions the tracking errors are measured against.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from armp_nav.errors import InvalidPlanError
from armp_nav.motion.features import DT
from armp_nav.geometry import quat_to_matrix
from armp_nav.robot import aliengo

FIELDS = {"base_pos": (3,), "base_quat": (4,), "feet_pos": (4, 3), "contacts": (4,), "joint_angles": (12,)}


@dataclass(frozen=True)
class Plan:
    """Stacked, validated frames and their derived reference (world frame)."""

    t: np.ndarray  # (T,) s, from 0
    base_pos: np.ndarray  # (T, 3) trunk origin
    base_quat: np.ndarray  # (T, 4) x y z w
    feet_pos: np.ndarray  # (T, 4, 3) toe centres
    contacts: np.ndarray  # (T, 4) bool
    joint_angles: np.ndarray  # (T, 12)
    R: np.ndarray  # (T, 3, 3)
    com: np.ndarray  # (T, 3) whole-body COM (nominal-stance offset in the trunk frame)
    com_vel: np.ndarray  # (T, 3)
    com_acc: np.ndarray  # (T, 3)
    angvel: np.ndarray  # (T, 3) world
    feet_vel: np.ndarray  # (T, 4, 3)

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def __len__(self) -> int:
        return len(self.t)


def _stack(frames) -> dict[str, np.ndarray]:
    if isinstance(frames, dict):
        missing = [k for k in ("t", *FIELDS) if k not in frames]
        if missing:
            raise InvalidPlanError(f"frames dict is missing {missing}; expected keys t, {', '.join(FIELDS)}")
        return {k: np.asarray(frames[k]) for k in ("t", *FIELDS)}
    try:
        frames = list(frames)
    except TypeError:
        raise InvalidPlanError(f"frames must be a list of planner Frames or a dict of arrays, "
                               f"got {type(frames).__name__}") from None
    out = {}
    for k in ("t", *FIELDS):
        try:
            vals = [np.asarray(getattr(f, k)) for f in frames]
        except AttributeError:
            raise InvalidPlanError(f"frames: every item must be a planner Frame with .{k}, got "
                                   f"{type(frames[0]).__name__}") from None
        shapes = {v.shape for v in vals}
        want = () if k == "t" else FIELDS[k]
        if shapes != {want}:
            bad = next(i for i, v in enumerate(vals) if v.shape != want)
            raise InvalidPlanError(f"frames[{bad}].{k} has shape {vals[bad].shape}, expected {want} "
                                   "(one robot; split a batch's frames per robot)")
        out[k] = np.stack(vals) if vals else np.zeros((0,) + want)
    return out


def _central(x: np.ndarray, dt: float) -> np.ndarray:
    v = np.zeros_like(x)
    if len(x) >= 3:
        v[1:-1] = (x[2:] - x[:-2]) / (2 * dt)
        v[0] = (x[1] - x[0]) / dt
        v[-1] = (x[-1] - x[-2]) / dt
    elif len(x) == 2:
        v[:] = (x[1] - x[0]) / dt
    return v


def _angvel(R: np.ndarray, dt: float) -> np.ndarray:
    """(T, 3) world angular velocity from consecutive rotations (central)."""
    T = len(R)
    w = np.zeros((T, 3))
    if T < 2:
        return w
    rel = np.einsum("tij,tkj->tik", R[1:], R[:-1])  # R_{k+1} R_k^T (world increment)
    fwd = np.array([rotvec(m) for m in rel]) / dt
    w[1:-1] = 0.5 * (fwd[:-1] + fwd[1:])
    w[0], w[-1] = fwd[0], fwd[-1]
    return w


def rotvec(M: np.ndarray) -> np.ndarray:
    """(3, 3) rotation -> (3,) rotation vector (axis * angle)."""
    c = np.clip((np.trace(M) - 1) / 2, -1.0, 1.0)
    ang = np.arccos(c)
    ax = np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])
    s = np.sin(ang)
    if s < 1e-6:
        if c > 0:
            return 0.5 * ax
        # half turn: axis from the symmetric part
        B = (M + np.eye(3)) / 2
        k = int(np.argmax(np.diag(B)))
        a = B[:, k] / np.sqrt(max(B[k, k], 1e-12))
        return a * np.pi
    return ax * (ang / (2 * s))


def make_plan(frames, fps: float = 1.0 / DT, rate_tol: float = 1e-3) -> Plan:
    """Validate ``frames`` (see module docstring) and derive the reference.

    Raises :class:`InvalidPlanError` for fewer than 2 frames, a misshapen or non-finite
    field, non-unit quaternions, or times not spaced ``1 / fps`` (30 Hz) apart within
    ``rate_tol`` s.
    """
    a = _stack(frames)
    T = len(a["t"])
    if T < 2:
        raise InvalidPlanError(f"frames: need at least 2 frames to track, got {T}")
    for k in ("t", *FIELDS):
        want = (T,) + (() if k == "t" else FIELDS[k])
        if a[k].shape != want:
            raise InvalidPlanError(f"frames {k} has shape {a[k].shape}, expected {want}")
        if k != "contacts":
            x = a[k].astype(float)
            if not np.isfinite(x).all():
                i = int(np.flatnonzero((~np.isfinite(x.reshape(T, -1))).any(1))[0])
                raise InvalidPlanError(f"frames[{i}].{k} holds NaN or inf: {x[i].tolist()}")
    if a["contacts"].dtype != bool and not np.isin(a["contacts"], (0, 1)).all():
        raise InvalidPlanError("frames contacts must be booleans (or 0 / 1)")
    t = a["t"].astype(float)
    dt = np.diff(t)
    step = 1.0 / fps
    if np.any(np.abs(dt - step) > rate_tol):
        i = int(np.argmax(np.abs(dt - step)))
        raise InvalidPlanError(f"frames must be {fps:g} Hz ({step:.5f} s apart): frames {i} -> {i + 1} are "
                               f"{dt[i]:.5f} s apart")
    qn = np.linalg.norm(a["base_quat"], axis=1)
    if np.any(np.abs(qn - 1) > 1e-3):
        i = int(np.argmax(np.abs(qn - 1)))
        raise InvalidPlanError(f"frames[{i}].base_quat has norm {qn[i]:.4f}, expected a unit quaternion (x, y, z, w)")
    quat = a["base_quat"] / qn[:, None]
    R = quat_to_matrix(quat)
    pos = a["base_pos"].astype(float)
    com = pos + R @ aliengo().com_offset
    vel = _central(com, step)
    feet = a["feet_pos"].astype(float)
    return Plan(t=t - t[0], base_pos=pos, base_quat=quat, feet_pos=feet, contacts=a["contacts"].astype(bool),
                joint_angles=a["joint_angles"].astype(float), R=R, com=com, com_vel=vel,
                com_acc=_central(vel, step), angvel=_angvel(R, step), feet_vel=_central(feet, step))


def slerp(q0: np.ndarray, q1: np.ndarray, u: float) -> np.ndarray:
    """Spherical interpolation of unit quaternions (x, y, z, w), shortest arc."""
    d = float(q0 @ q1)
    if d < 0:
        q1, d = -q1, -d
    if d > 0.9995:
        q = q0 + u * (q1 - q0)
        return q / np.linalg.norm(q)
    th = np.arccos(d)
    return (np.sin((1 - u) * th) * q0 + np.sin(u * th) * q1) / np.sin(th)
