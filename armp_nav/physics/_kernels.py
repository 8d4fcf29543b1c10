"""The tracking controller's per-step arithmetic, compiled (numba).

One call per physics step: pybullet's base inertial-frame state -> the trunk link frame,
the plan sampled at ``t``, leg FK / Jacobians / IK, the joint PD and (controller "qp")
the stance-force QP solved by an active-set NNLS on its normal equations. The same
equations as :mod:`.controller` states; ``tests/test_physics.py`` checks the pieces
against numpy / scipy references (``leg_fk``, ``scipy.optimize.nnls``, pybullet's
Jacobian).
"""

from __future__ import annotations

import numpy as np
from numba import njit

GRAVITY = 9.81


@njit(cache=True)
def quat_mul(a, b):
    """Hamilton product of (x, y, z, w) quaternions."""
    ax, ay, az, aw = a[0], a[1], a[2], a[3]
    bx, by, bz, bw = b[0], b[1], b[2], b[3]
    return np.array([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz])


@njit(cache=True)
def quat_mat(q):
    n = np.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    x, y, z, w = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    R = np.empty((3, 3))
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 2 * (x * y - z * w)
    R[0, 2] = 2 * (x * z + y * w)
    R[1, 0] = 2 * (x * y + z * w)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - x * w)
    R[2, 0] = 2 * (x * z - y * w)
    R[2, 1] = 2 * (y * z + x * w)
    R[2, 2] = 1 - 2 * (x * x + y * y)
    return R


@njit(cache=True)
def rotvec(M):
    """(3, 3) rotation -> rotation vector (axis * angle)."""
    c = (M[0, 0] + M[1, 1] + M[2, 2] - 1.0) / 2.0
    c = min(1.0, max(-1.0, c))
    ang = np.arccos(c)
    ax = np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])
    s = np.sin(ang)
    if s < 1e-6:
        if c > 0:
            return 0.5 * ax
        k = 0
        for i in range(3):
            if M[i, i] > M[k, k]:
                k = i
        a = np.empty(3)
        d = np.sqrt(max((M[k, k] + 1.0) / 2.0, 1e-12))
        for i in range(3):
            a[i] = (M[i, k] + (1.0 if i == k else 0.0)) / 2.0 / d
        return a * np.pi
    return ax * (ang / (2.0 * s))


@njit(cache=True)
def slerp(q0, q1, u):
    d = q0[0] * q1[0] + q0[1] * q1[1] + q0[2] * q1[2] + q0[3] * q1[3]
    b = q1.copy()
    if d < 0:
        b = -b
        d = -d
    if d > 0.9995:
        q = q0 + u * (b - q0)
        return q / np.sqrt((q * q).sum())
    th = np.arccos(d)
    return (np.sin((1 - u) * th) * q0 + np.sin(u * th) * b) / np.sin(th)


@njit(cache=True)
def legs(q, hip, l1, l2, l3, side):
    """(12,) joints -> (feet (4, 3) body, J (4, 3, 3)); see :mod:`.legs`."""
    feet = np.empty((4, 3))
    J = np.empty((4, 3, 3))
    for leg in range(4):
        q0, q1, q2 = q[3 * leg], q[3 * leg + 1], q[3 * leg + 2]
        s0, c0, s1, c1 = np.sin(q0), np.cos(q0), np.sin(q1), np.cos(q1)
        s12, c12 = np.sin(q1 + q2), np.cos(q1 + q2)
        x = -l2 * s1 - l3 * s12
        zp = -l2 * c1 - l3 * c12
        yp = side[leg] * l1
        y = yp * c0 - zp * s0
        z = yp * s0 + zp * c0
        J[leg, 0, 0] = 0.0
        J[leg, 1, 0] = -z
        J[leg, 2, 0] = y
        J[leg, 0, 1] = zp
        J[leg, 1, 1] = s0 * x
        J[leg, 2, 1] = -c0 * x
        J[leg, 0, 2] = -l3 * c12
        J[leg, 1, 2] = -s0 * l3 * s12
        J[leg, 2, 2] = c0 * l3 * s12
        feet[leg, 0] = x + hip[leg, 0]
        feet[leg, 1] = y + hip[leg, 1]
        feet[leg, 2] = z + hip[leg, 2]
    return feet, J


@njit(cache=True)
def leg_ik(p, leg, hip, l1, l2, l3, side, lower, upper, out):
    """IK of one toe target ``p (3,)`` body frame (robot._ik_arrays, one leg) into
    ``out[3 leg: 3 leg + 3]``; False (out untouched) if unreachable or beyond a limit."""
    x, py, pz = p[0] - hip[leg, 0], p[1] - hip[leg, 1], p[2] - hip[leg, 2]
    ryz2 = py * py + pz * pz - l1 * l1
    if ryz2 < 0:
        return False
    zp = -np.sqrt(ryz2)
    q0 = np.arctan2(pz, py) - np.arctan2(zp, side[leg] * l1)
    q0 = (q0 + np.pi) % (2 * np.pi) - np.pi
    ck = (x * x + zp * zp - l2 * l2 - l3 * l3) / (2 * l2 * l3)
    if abs(ck) > 1.0:
        return False
    q2 = -np.arccos(ck)
    q1 = np.arctan2(-x, -zp) - np.arctan2(l3 * np.sin(q2), l2 + l3 * np.cos(q2))
    v = (q0, q1, q2)
    for k in range(3):
        if v[k] < lower[3 * leg + k] - 1e-9 or v[k] > upper[3 * leg + k] + 1e-9:
            return False
    for k in range(3):
        out[3 * leg + k] = v[k]
    return True


@njit(cache=True)
def nnls_quadratic(H, g, maxiter):
    """min 1/2 x^T H x - g^T x subject to x >= 0 (H positive definite): Lawson-Hanson's
    active set on the normal equations. Returns x."""
    n = len(g)
    x = np.zeros(n)
    P = np.zeros(n, np.bool_)
    it = 0
    tol = 1e-10 * (np.abs(g).max() + 1.0)
    while True:
        w = g - H @ x
        j, wmax = -1, tol
        for i in range(n):
            if not P[i] and w[i] > wmax:
                j, wmax = i, w[i]
        if j < 0:
            return x
        P[j] = True
        while True:
            it += 1
            if it > maxiter:
                return x
            idx = np.flatnonzero(P)
            Hp = np.empty((len(idx), len(idx)))
            gp = np.empty(len(idx))
            for a in range(len(idx)):
                gp[a] = g[idx[a]]
                for b in range(len(idx)):
                    Hp[a, b] = H[idx[a], idx[b]]
            zp = np.linalg.solve(Hp, gp)
            if zp.min() > 0:
                x[:] = 0.0
                for a in range(len(idx)):
                    x[idx[a]] = zp[a]
                break
            alpha = np.inf
            for a in range(len(idx)):
                if zp[a] <= 0:
                    i = idx[a]
                    r = x[i] / (x[i] - zp[a])
                    if r < alpha:
                        alpha = r
            z = np.zeros(n)
            for a in range(len(idx)):
                z[idx[a]] = zp[a]
            x = x + alpha * (z - x)
            for i in range(n):
                if P[i] and x[i] <= 1e-12:
                    P[i] = False
                    x[i] = 0.0


@njit(cache=True)
def control(t, fps, base_pos, base_quat, com, com_vel, com_acc, angvel, feet, joints, djoints, contacts,
            com_in, orn_in, v_in, w, q, dq, inv_pos, inv_orn,
            hip, l1, l2, l3, side, lower, upper, mass, I_body, c_off,
            kind, G, W, reg, kp_c, kd_c, ori_kp, ori_kd, max_err, gains, touching, fp_gain, fp_max):
    """One controller update.

    com_in / orn_in / v_in: pybullet's base inertial frame position, orientation and
    velocity; ``w`` angular velocity; ``inv_pos / inv_orn`` the inertial -> trunk link
    transform. gains: (swing_kp, swing_kd, stance_kp, stance_kd, pd_kp, pd_kd).
    touching (4,) bool: toes touching the scene now; only planned stance feet that touch
    carry QP forces. fp_gain (s): a planned swing foot's target moves by fp_gain x the
    COM's horizontal velocity error (at most fp_max m), the capture-point foot placement.
    Returns (tau (12,), forces (4, 3), trunk pos (3,), quat (4,), R (3, 3), feet world
    (4, 3), planned trunk height)."""
    T = base_pos.shape[0]
    x = min(max(t * fps, 0.0), T - 1.0)
    i = min(int(x), T - 2)
    u = x - i
    # trunk link frame from the inertial frame
    Rin = quat_mat(orn_in)
    p = com_in + Rin @ inv_pos
    quat = quat_mul(orn_in, inv_orn)
    R = quat_mat(quat)
    v = v_in + np.cross(w, p - com_in)
    fb, J = legs(q, hip, l1, l2, l3, side)
    feet_w = np.empty((4, 3))
    for leg in range(4):
        feet_w[leg] = p + R @ fb[leg]
    pz = base_pos[i, 2] + u * (base_pos[i + 1, 2] - base_pos[i, 2])
    tau = np.zeros(12)
    forces = np.zeros((4, 3))
    q_ref = joints[i] + u * (joints[i + 1] - joints[i])
    dq_ref = djoints[i] + u * (djoints[i + 1] - djoints[i])
    if kind == 1:
        for k in range(12):
            tau[k] = gains[4] * (q_ref[k] - q[k]) + gains[5] * (dq_ref[k] - dq[k])
        return tau, forces, p, quat, R, feet_w, pz
    planned = contacts[i + 1] if u >= 0.5 else contacts[i]
    cw = R @ c_off
    c = p + cw
    vc = v + np.cross(w, cw)
    vr = com_vel[i] + u * (com_vel[i + 1] - com_vel[i])
    q_des = q_ref.copy()
    for leg in range(4):
        tgt = feet[i, leg] + u * (feet[i + 1, leg] - feet[i, leg])
        if not planned[leg]:
            for k in range(2):
                tgt[k] += min(fp_max, max(-fp_max, fp_gain * (vc[k] - vr[k])))
        leg_ik(R.T @ (tgt - p), leg, hip, l1, l2, l3, side, lower, upper, q_des)
    n = 0
    stance = np.zeros(4, np.bool_)
    for leg in range(4):
        stance[leg] = planned[leg] and touching[leg]
        kp = gains[2] if planned[leg] else gains[0]
        kd = gains[3] if planned[leg] else gains[1]
        n += 1 if stance[leg] else 0
        for k in range(3 * leg, 3 * leg + 3):
            tau[k] = kp * (q_des[k] - q[k]) + kd * (dq_ref[k] - dq[k])
    if n == 0:
        return tau, forces, p, quat, R, feet_w, pz
    acc = np.empty(3)
    for k in range(3):
        e = com[i, k] + u * (com[i + 1, k] - com[i, k]) - c[k]
        e = min(max_err, max(-max_err, e))
        ar = com_acc[i, k] + u * (com_acc[i + 1, k] - com_acc[i, k])
        acc[k] = ar + kp_c[k] * e + kd_c[k] * (vr[k] - vc[k])
    q_r = slerp(base_quat[i], base_quat[i + 1], u)
    e_R = rotvec(quat_mat(q_r) @ R.T)
    w_r = angvel[i] + u * (angvel[i + 1] - angvel[i])
    dw = ori_kp * e_R + ori_kd * (w_r - w)
    I_w = R @ I_body @ R.T
    b = np.empty(6)
    b[0], b[1], b[2] = mass * acc[0], mass * acc[1], mass * (acc[2] + GRAVITY)
    Iw_w = I_w @ w
    b[3:] = I_w @ dw + np.cross(w, Iw_w)
    M = np.zeros((6, 4 * n))
    legs_in = np.empty(n, np.int64)
    k = 0
    for leg in range(4):
        if stance[leg]:
            legs_in[k] = leg
            r = feet_w[leg] - c
            for e in range(4):
                gx, gy, gz = G[0, e], G[1, e], G[2, e]
                col = 4 * k + e
                M[0, col], M[1, col], M[2, col] = gx, gy, gz
                M[3, col] = r[1] * gz - r[2] * gy
                M[4, col] = r[2] * gx - r[0] * gz
                M[5, col] = r[0] * gy - r[1] * gx
            k += 1
    MW = M * (W * W).reshape(6, 1)
    H = MW.T @ M + reg * np.eye(4 * n)
    g = MW.T @ b
    lam = nnls_quadratic(H, g, 200)
    for k in range(n):
        leg = legs_in[k]
        f = G @ lam[4 * k:4 * k + 4]
        forces[leg] = f
        fbody = R.T @ f
        for a in range(3):
            s = 0.0
            for bb in range(3):
                s += J[leg, bb, a] * fbody[bb]
            tau[3 * leg + a] -= s
    return tau, forces, p, quat, R, feet_w, pz
