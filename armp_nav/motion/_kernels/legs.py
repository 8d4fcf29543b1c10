"""Leg kinematics of the planner step, compiled: one leg's IK with its reach test, feet
pulled back toward the nominal stance until the legs reach them, body <-> world for
the feet, and the trunk quaternion. ``legs`` is a :class:`~.groups.LegModel` (body
frame); the formulas are ``armp_nav.robot``'s ``leg_ik`` / ``leg_ik_reachable``."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def ik_leg(px, py, pz, hx, hy, hz, l1, l2, l3, side, lo0, lo1, lo2, hi0, hi1, hi2):
    """One leg of ``robot._ik_arrays``: (q0, q1, q2, reachable)."""
    x, py, pz = px - hx, py - hy, pz - hz
    ryz2 = py ** 2 + pz ** 2 - l1 ** 2
    close = ryz2 < 0.0
    zp = -np.sqrt(max(ryz2, 0.0))
    q0 = np.arctan2(pz, py) - np.arctan2(zp, side * l1)
    q0 = (q0 + np.pi) % (2 * np.pi) - np.pi
    cos_k = (x ** 2 + zp ** 2 - l2 ** 2 - l3 ** 2) / (2 * l2 * l3)
    far = abs(cos_k) > 1.0
    q2 = -np.arccos(min(max(cos_k, -1.0), 1.0))
    q1 = np.arctan2(-x, -zp) - np.arctan2(l3 * np.sin(q2), l2 + l3 * np.cos(q2))
    tol = 1e-9
    outside = (q0 < lo0 - tol or q0 > hi0 + tol or q1 < lo1 - tol or q1 > hi1 + tol
               or q2 < lo2 - tol or q2 > hi2 + tol)
    return q0, q1, q2, not (close or far or outside)



@njit(cache=True)
def leg_ik(x, y, z, leg, legs):
    """:func:`ik_leg` of leg ``leg`` for the foot at (x, y, z), body frame: (q0, q1, q2, reachable)."""
    hip, lo, hi = legs.hip, legs.lo, legs.hi
    return ik_leg(x, y, z, hip[leg, 0], hip[leg, 1], hip[leg, 2], legs.l1, legs.l2, legs.l3, legs.side[leg],
                  lo[3 * leg], lo[3 * leg + 1], lo[3 * leg + 2], hi[3 * leg], hi[3 * leg + 1], hi[3 * leg + 2])


@njit(cache=True)
def reach(body, i, leg, legs):
    """Whether leg ``leg`` reaches robot i's foot ``body[i, leg]`` (body frame)."""
    return leg_ik(body[i, leg, 0], body[i, leg, 1], body[i, leg, 2], leg, legs)[3]


@njit(cache=True)
def pull_back(body, i, ok, legs):
    """``ARMP._pull_feet_back`` for robot i: unreachable feet toward the nominal stance
    (fractions 0.2 ... 1.0) until IK reaches them; ``ok (4,)`` bool of robot i."""
    nominal = legs.nominal
    for leg in range(4):
        if ok[leg]:
            continue
        sx, sy, sz = body[i, leg, 0], body[i, leg, 1], body[i, leg, 2]
        for f in (0.2, 0.4, 0.6, 0.8, 1.0):
            tx = (1 - f) * sx + f * nominal[leg, 0]
            ty = (1 - f) * sy + f * nominal[leg, 1]
            tz = (1 - f) * sz + f * nominal[leg, 2]
            if leg_ik(tx, ty, tz, leg, legs)[3]:
                body[i, leg, 0], body[i, leg, 1], body[i, leg, 2] = tx, ty, tz
                break


@njit(cache=True)
def to_body(feet, base, R, i, leg, body):
    """Robot i's foot ``leg`` (world) into ``body[0, leg]``: R^T (foot - base)."""
    ex = feet[i, leg, 0] - base[i, 0]
    ey = feet[i, leg, 1] - base[i, 1]
    ez = feet[i, leg, 2] - base[i, 2]
    for q in range(3):
        body[0, leg, q] = R[i, 0, q] * ex + R[i, 1, q] * ey + R[i, 2, q] * ez




@njit(cache=True)
def reach_or_pull(feet, base, R, i, body, okr, legs):
    """Robot i's feet (world) into ``body[0]`` (R^T (feet - base)), which legs reach them
    (``okr``); if any does not, :func:`pull_back` and the world feet updated. Returns
    whether all reached."""
    allok = True
    for leg in range(4):
        to_body(feet, base, R, i, leg, body)
        okr[leg] = reach(body, 0, leg, legs)
        allok = allok and okr[leg]
    if not allok:
        pull_back(body, 0, okr, legs)
        for leg in range(4):
            for r in range(3):
                feet[i, leg, r] = base[i, r] + (R[i, r, 0] * body[0, leg, 0] + R[i, r, 1] * body[0, leg, 1]
                                                + R[i, r, 2] * body[0, leg, 2])
    return allok


@njit(cache=True)
def quat_of(R, i, q):
    """``frames.matrix_to_quat`` of R[i] into q (4,): (x, y, z, w), w >= 0."""
    d0, d1, d2 = R[i, 0, 0], R[i, 1, 1], R[i, 2, 2]
    w = 0.5 * np.sqrt(max(0.0, 1.0 + d0 + d1 + d2))
    x = np.copysign(0.5 * np.sqrt(max(0.0, 1.0 + d0 - d1 - d2)), R[i, 2, 1] - R[i, 1, 2])
    y = np.copysign(0.5 * np.sqrt(max(0.0, 1.0 - d0 + d1 - d2)), R[i, 0, 2] - R[i, 2, 0])
    z = np.copysign(0.5 * np.sqrt(max(0.0, 1.0 - d0 - d1 + d2)), R[i, 1, 0] - R[i, 0, 1])
    nq = np.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / nq, y / nq, z / nq, w / nq
    if w < 1e-3:  # Shepperd near half turns
        tr = d0 + d1 + d2
        best = 0
        top = tr
        for k, v in enumerate((d0, d1, d2)):
            if v > top:
                top = v
                best = k + 1
        if best == 0:
            x, y, z, w = R[i, 2, 1] - R[i, 1, 2], R[i, 0, 2] - R[i, 2, 0], R[i, 1, 0] - R[i, 0, 1], 1 + tr
        elif best == 1:
            x, y, z, w = 1 + d0 - d1 - d2, R[i, 0, 1] + R[i, 1, 0], R[i, 0, 2] + R[i, 2, 0], R[i, 2, 1] - R[i, 1, 2]
        elif best == 2:
            x, y, z, w = R[i, 0, 1] + R[i, 1, 0], 1 + d1 - d0 - d2, R[i, 1, 2] + R[i, 2, 1], R[i, 0, 2] - R[i, 2, 0]
        else:
            x, y, z, w = R[i, 0, 2] + R[i, 2, 0], R[i, 1, 2] + R[i, 2, 1], 1 + d2 - d0 - d1, R[i, 1, 0] - R[i, 0, 1]
        nq = np.sqrt(x * x + y * y + z * z + w * w)
        sg = -1.0 if w / nq < 0 else 1.0
        x, y, z, w = x / nq * sg, y / nq * sg, z / nq * sg, w / nq * sg
    q[0], q[1], q[2], q[3] = x, y, z, w

