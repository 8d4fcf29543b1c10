"""Unitree Aliengo constants and analytic 3-DoF leg kinematics.

Every number comes from pybullet_data's ``aliengo/aliengo.urdf``: the kinematic
chain (hip offsets, link lengths, joint limits, toe radius) is read from the XML;
mass and the composite inertia at the nominal stance come from pybullet itself,
loaded with ``URDF_USE_INERTIA_FROM_FILE`` (without it pybullet recomputes the
trunk inertia from its collision box, about 2x off).

Frames and conventions
----------------------
* Body frame: the URDF ``trunk`` link frame (x forward, y left, z up).
* Leg order FR, FL, RR, RL (as in the URDF); joints per leg (hip roll, thigh
  pitch, knee pitch), so a joint vector is ``(12,)`` = 4 legs x 3.
* "Foot" is the centre of the toe sphere (the URDF ``*_toe`` link origin). On the
  ground it sits ``foot_radius`` above the surface.
* The nominal stance puts each toe straight below its thigh joint at
  ``standing_height`` below the trunk origin; ``standing_height`` is
  ``STANDING_LEG_RATIO`` x (thigh + calf length), a design choice, not a URDF value.

Leg FK/IK (per leg, in the hip frame at the hip-roll joint)::

    p = Rx(q0) [ (0, s*l1, 0) + (-l2 sin q1 - l3 sin(q1+q2), 0, -l2 cos q1 - l3 cos(q1+q2)) ]

with ``s = -1`` for right legs. IK picks the knee-backward branch (q2 < 0) that the
joint limits allow and raises :class:`~armp_nav.errors.UnreachableTargetError`
naming the leg and the reason when a target is out of reach.
"""

from __future__ import annotations

import functools
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from armp_nav.errors import UnreachableTargetError
from armp_nav.geometry import wrap_angle

LEG_NAMES: tuple[str, ...] = ("FR", "FL", "RR", "RL")
STANDING_LEG_RATIO = 0.72
"""Standing height as a fraction of thigh + calf length (0.36 m for the Aliengo)."""


def urdf_path() -> str:
    """Path of pybullet_data's ``aliengo/aliengo.urdf``."""
    import pybullet_data

    return os.path.join(pybullet_data.getDataPath(), "aliengo", "aliengo.urdf")


@dataclass(frozen=True)
class AliengoConstants:
    """Robot constants, all read from the URDF (see module docstring).

    Arrays: ``hip_offsets (4,3)`` body frame; ``nominal_feet (4,3)`` body frame;
    ``joint_lower/upper (12,)``; ``inertia (3,3)`` body frame about the COM;
    ``com_offset (3,)`` composite COM in the body frame at the nominal stance.
    """

    mass: float
    inertia: np.ndarray
    com_offset: np.ndarray
    hip_offsets: np.ndarray
    hip_length: float  # l1: hip-roll joint -> thigh joint, lateral
    thigh_length: float  # l2
    calf_length: float  # l3
    side_sign: np.ndarray  # (4,) -1 right, +1 left
    joint_lower: np.ndarray
    joint_upper: np.ndarray
    foot_radius: float
    standing_height: float
    nominal_feet: np.ndarray
    nominal_joints: np.ndarray  # (12,)
    trunk_size: np.ndarray  # (3,) collision box


def _xyz(el: ET.Element | None) -> np.ndarray:
    if el is None:
        return np.zeros(3)
    return np.array([float(v) for v in el.get("xyz", "0 0 0").split()])


def _parse_urdf(path: str) -> dict:
    root = ET.parse(path).getroot()
    joints = {j.get("name"): j for j in root.findall("joint")}
    links = {lk.get("name"): lk for lk in root.findall("link")}
    hip = np.array([_xyz(joints[f"{n}_hip_joint"].find("origin")) for n in LEG_NAMES])
    thigh = np.array([_xyz(joints[f"{n}_upper_joint"].find("origin")) for n in LEG_NAMES])
    knee = np.array([_xyz(joints[f"{n}_lower_joint"].find("origin")) for n in LEG_NAMES])
    toe = np.array([_xyz(joints[f"{n}_toe_fixed"].find("origin")) for n in LEG_NAMES])
    lower, upper = [], []
    for n in LEG_NAMES:
        for part in ("hip", "upper", "lower"):
            lim = joints[f"{n}_{part}_joint"].find("limit")
            lo = lim.get("lower") if lim is not None else None
            hi = lim.get("upper") if lim is not None else None
            lower.append(float(lo) if lo is not None else -np.pi)
            upper.append(float(hi) if hi is not None else np.pi)
    toe_sphere = links["FR_toe"].find("collision/geometry/sphere")
    box = links["trunk"].find("collision/geometry/box")
    return dict(
        hip=hip,
        l1=float(np.mean(np.abs(thigh[:, 1]))),
        side=np.sign(thigh[:, 1]),
        l2=float(np.mean(-knee[:, 2])),
        l3=float(np.mean(-toe[:, 2])),
        lower=np.array(lower),
        upper=np.array(upper),
        foot_radius=float(toe_sphere.get("radius")),
        trunk_size=np.array([float(v) for v in box.get("size").split()]),
    )


def _mass_properties(path: str, joints: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Whole-body mass, COM (body frame) and composite inertia about it, via pybullet.

    ``loadURDF`` puts the trunk *link* frame at the given pose (its COM is reported by
    ``getBasePositionAndOrientation``), so world coordinates here are body coordinates.
    """
    import pybullet as pb

    cid = pb.connect(pb.DIRECT)
    try:
        rid = pb.loadURDF(path, [0, 0, 0], [0, 0, 0, 1], flags=pb.URDF_USE_INERTIA_FROM_FILE,
                          physicsClientId=cid)
        jidx = _movable_joint_indices(pb, rid, cid)
        for j, q in zip(jidx, joints):
            pb.resetJointState(rid, j, float(q), physicsClientId=cid)
        bodies = []
        for link in range(-1, pb.getNumJoints(rid, physicsClientId=cid)):
            dyn = pb.getDynamicsInfo(rid, link, physicsClientId=cid)
            m, diag = dyn[0], np.array(dyn[2])
            if link == -1:
                pos, orn = pb.getBasePositionAndOrientation(rid, physicsClientId=cid)
            else:
                st = pb.getLinkState(rid, link, computeForwardKinematics=True, physicsClientId=cid)
                pos, orn = st[0], st[1]
            rot = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
            bodies.append((m, np.array(pos), rot @ np.diag(diag) @ rot.T))
    finally:
        pb.disconnect(cid)
    mass = sum(b[0] for b in bodies)
    com = sum(b[0] * b[1] for b in bodies) / mass
    inertia = np.zeros((3, 3))
    for m, p, i_c in bodies:
        d = p - com
        inertia += i_c + m * (d @ d * np.eye(3) - np.outer(d, d))
    return float(mass), com, inertia


def _movable_joint_indices(pb, rid: int, cid: int) -> list[int]:
    """pybullet joint indices of the 12 leg joints in (FR, FL, RR, RL) x (hip, upper, lower) order."""
    names = {pb.getJointInfo(rid, j, physicsClientId=cid)[1].decode(): j
             for j in range(pb.getNumJoints(rid, physicsClientId=cid))}
    return [names[f"{n}_{part}_joint"] for n in LEG_NAMES for part in ("hip", "upper", "lower")]


@functools.lru_cache(maxsize=1)
def aliengo() -> AliengoConstants:
    """The Aliengo constants (parsed once per process)."""
    path = urdf_path()
    u = _parse_urdf(path)
    h = STANDING_LEG_RATIO * (u["l2"] + u["l3"])
    nominal = u["hip"] + np.stack([np.zeros(4), u["side"] * u["l1"], -h * np.ones(4)], axis=1)
    partial = dict(hip_offsets=u["hip"], hip_length=u["l1"], thigh_length=u["l2"],
                   calf_length=u["l3"], side_sign=u["side"], joint_lower=u["lower"],
                   joint_upper=u["upper"])
    q_nom = _ik_arrays(nominal[None], **partial)[0][0]
    mass, com, inertia = _mass_properties(path, q_nom.reshape(-1))
    return AliengoConstants(
        mass=mass, inertia=inertia, com_offset=com, foot_radius=u["foot_radius"],
        standing_height=float(h), nominal_feet=nominal, nominal_joints=q_nom.reshape(-1),
        trunk_size=u["trunk_size"], **partial,
    )


def leg_fk(joints: np.ndarray, robot: AliengoConstants | None = None) -> np.ndarray:
    """Foot (toe-centre) positions in the body frame.

    joints : (..., 12) or (..., 4, 3) float, rad. Returns (..., 4, 3) float, body frame.
    """
    r = robot or aliengo()
    q = np.asarray(joints, dtype=float)
    q = q.reshape(q.shape[:-1] + (4, 3)) if q.shape[-1] == 12 else q
    q0, q1, q2 = q[..., 0], q[..., 1], q[..., 2]
    l2, l3 = r.thigh_length, r.calf_length
    x = -l2 * np.sin(q1) - l3 * np.sin(q1 + q2)
    zp = -l2 * np.cos(q1) - l3 * np.cos(q1 + q2)
    yp = np.broadcast_to(r.side_sign * r.hip_length, x.shape)
    y = yp * np.cos(q0) - zp * np.sin(q0)
    z = yp * np.sin(q0) + zp * np.cos(q0)
    return np.stack([x, y, z], -1) + r.hip_offsets


def _ik_arrays(feet, hip_offsets, hip_length, thigh_length, calf_length, side_sign,
               joint_lower, joint_upper, **_):
    p = np.asarray(feet, dtype=float) - hip_offsets
    x, py, pz = p[..., 0], p[..., 1], p[..., 2]
    l1, l2, l3 = hip_length, thigh_length, calf_length
    ryz2 = py**2 + pz**2 - l1**2
    too_close_yz = ryz2 < 0.0
    zp = -np.sqrt(np.maximum(ryz2, 0.0))
    q0 = np.arctan2(pz, py) - np.arctan2(zp, side_sign * l1)
    q0 = wrap_angle(q0)
    cos_k = (x**2 + zp**2 - l2**2 - l3**2) / (2 * l2 * l3)
    out_of_reach = np.abs(cos_k) > 1.0
    q2 = -np.arccos(np.clip(cos_k, -1.0, 1.0))
    q1 = np.arctan2(-x, -zp) - np.arctan2(l3 * np.sin(q2), l2 + l3 * np.cos(q2))
    q = np.stack([q0, q1, q2], -1)
    lo, hi = joint_lower.reshape(4, 3), joint_upper.reshape(4, 3)
    tol = 1e-9
    outside = (q < lo - tol) | (q > hi + tol)
    return q, too_close_yz, out_of_reach, outside


def leg_ik(feet: np.ndarray, robot: AliengoConstants | None = None) -> np.ndarray:
    """Joint angles that put the toes at ``feet``.

    feet : (4, 3) or (n, 4, 3) float, body frame. Returns (12,) or (n, 12) float, rad,
    legs FR, FL, RR, RL x (hip, thigh, knee). Vectorised over ``n``.
    Raises :class:`UnreachableTargetError` if any target is out of reach or needs a
    joint beyond its URDF limit.
    """
    r = robot or aliengo()
    f = np.asarray(feet, dtype=float)
    if f.shape[-2:] != (4, 3):
        raise UnreachableTargetError(f"feet must have shape (4, 3) or (n, 4, 3), got {f.shape}")
    q, close, far, outside = _ik_arrays(f, **r.__dict__)
    bad = close | far | outside.any(-1)
    if np.any(bad):
        idx = np.argwhere(bad)[0]
        leg = int(idx[-1])
        where = f"sample {int(idx[0])}, " if f.ndim == 3 else ""
        if np.asarray(close)[tuple(idx)]:
            why = f"closer to the hip-roll axis than the hip length {r.hip_length:.3f} m"
        elif np.asarray(far)[tuple(idx)]:
            dist = float(np.linalg.norm(f[tuple(idx)] - r.hip_offsets[leg]))
            why = (f"{dist:.3f} m from the hip, beyond reach "
                   f"(thigh {r.thigh_length:.3f} + calf {r.calf_length:.3f} m)")
        else:
            j = int(np.argmax(outside[tuple(idx)]))
            k = leg * 3 + j
            why = (f"needs joint {('hip', 'thigh', 'knee')[j]} = {q[tuple(idx)][j]:.3f} rad outside "
                   f"[{r.joint_lower[k]:.3f}, {r.joint_upper[k]:.3f}]")
        raise UnreachableTargetError(
            f"{where}leg {LEG_NAMES[leg]}: foot target {np.round(f[tuple(idx)], 4).tolist()} "
            f"(body frame) is unreachable: {why}")
    return q.reshape(f.shape[:-2] + (12,))


def leg_ik_reachable(feet: np.ndarray, robot: AliengoConstants | None = None) -> np.ndarray:
    """(..., 4) bool: which toe targets (body frame) IK can reach within joint limits."""
    r = robot or aliengo()
    _, close, far, outside = _ik_arrays(np.asarray(feet, dtype=float), **r.__dict__)
    return ~(close | far | outside.any(-1))


__all__ = ["AliengoConstants", "LEG_NAMES", "aliengo", "leg_fk", "leg_ik", "leg_ik_reachable",
           "urdf_path"]
