"""Leg Jacobians for :func:`armp_nav.robot.leg_fk` (analytic, per leg, body frame).

With the FK of :mod:`armp_nav.robot` (hip frame at the hip-roll joint, ``s = -1`` for
right legs)::

    x  = -l2 sin q1 - l3 sin(q1 + q2)
    zp = -l2 cos q1 - l3 cos(q1 + q2),      yp = s l1
    y  = yp cos q0 - zp sin q0,             z = yp sin q0 + zp cos q0

the columns are ``d/dq0 = (0, -z, y)``, ``d/dq1 = (zp, -sin q0 dzp1, cos q0 dzp1)`` with
``dzp1 = -x``, and ``d/dq2 = (-l3 cos(q1+q2), -sin q0 dzp2, cos q0 dzp2)`` with
``dzp2 = l3 sin(q1+q2)``. ``tests/test_physics.py`` checks them against pybullet's
``calculateJacobian``.
"""

from __future__ import annotations

import numpy as np

from armp_nav.robot import AliengoConstants, aliengo


def leg_jacobians(joints: np.ndarray, robot: AliengoConstants | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Toe positions and their Jacobians in the body frame.

    joints : (12,) rad. Returns (feet (4, 3) body frame, J (4, 3, 3): J[leg] = d foot / d (q0, q1, q2)).
    """
    r = robot or aliengo()
    q = np.asarray(joints, float).reshape(4, 3)
    q0, q1, q2 = q[:, 0], q[:, 1], q[:, 2]
    l2, l3 = r.thigh_length, r.calf_length
    s0, c0, s1, c1 = np.sin(q0), np.cos(q0), np.sin(q1), np.cos(q1)
    s12, c12 = np.sin(q1 + q2), np.cos(q1 + q2)
    x = -l2 * s1 - l3 * s12
    zp = -l2 * c1 - l3 * c12
    yp = r.side_sign * r.hip_length
    y = yp * c0 - zp * s0
    z = yp * s0 + zp * c0
    J = np.empty((4, 3, 3))
    J[:, 0, 0] = 0.0
    J[:, 1, 0] = -z
    J[:, 2, 0] = y
    J[:, 0, 1] = zp
    J[:, 1, 1] = s0 * x
    J[:, 2, 1] = -c0 * x
    dzp2 = l3 * s12
    J[:, 0, 2] = -l3 * c12
    J[:, 1, 2] = -s0 * dzp2
    J[:, 2, 2] = c0 * dzp2
    feet = np.stack([x, y, z], -1) + r.hip_offsets
    return feet, J
