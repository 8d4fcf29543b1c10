"""Tracking controllers: planned reference + measured state -> 12 joint torques.

``"qp"`` (the default, model-based): the planned stance feet carry the single rigid
body. A desired COM acceleration and trunk angular acceleration (planned feed-forward
plus PD on the COM position / velocity and trunk orientation / angular velocity) give
the wrench ``[m (a + g), I_w dw]`` about the COM; ground forces ``f_i = G_i l_i``,
``l_i >= 0`` over the 4 edges of each stance foot's friction pyramid (unilateral,
inside the cone) match it in weighted least squares (``scipy.optimize.nnls`` on the
stacked, regularised system: the small QP); each stance leg's torques are
``-J_i^T R^T f_i``. Every leg also gets a joint PD toward the joint angles that put
its toe at the planned world foot from the *measured* trunk pose (leg IK; the plan's
own angles where IK cannot reach), stiff for swing legs, light for stance legs; a
swing foot's target is moved by ``foot_placement`` x the COM's horizontal velocity
error (capture-point stepping: with two diagonal feet down nothing the feet push can
turn the trunk about their diagonal, only where the next feet land can).

``"pd"`` (a baseline): joint PD toward the planned joint angles only -- what a
kinematic playback with position servos does. ``benchmarks/physics_bench.py`` compares
the two.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import nnls

from armp_nav.physics.legs import leg_jacobians
from armp_nav.physics.plan import Plan, rotvec, slerp
from armp_nav.robot import _ik_arrays, aliengo
from armp_nav.geometry import quat_to_matrix
from armp_nav.physics.world import GRAVITY


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


class Reference:
    """The plan sampled at any time ``t`` (linear between frames, slerp for the trunk)."""

    def __init__(self, plan: Plan):
        self.p = plan
        self.fps = 1.0 / (plan.t[1] - plan.t[0])
        self.T = len(plan)
        self.dq = np.gradient(plan.joint_angles, plan.t, axis=0) if self.T > 1 else np.zeros_like(plan.joint_angles)

    def index(self, t: float) -> tuple[int, float]:
        x = min(max(t * self.fps, 0.0), self.T - 1.0)
        i = min(int(x), self.T - 2)
        return i, x - i

    def at(self, t: float) -> dict:
        p = self.p
        i, u = self.index(t)
        lerp = lambda a: a[i] + u * (a[i + 1] - a[i])  # noqa: E731
        q = slerp(p.base_quat[i], p.base_quat[i + 1], u)
        return dict(i=i, u=u, base_pos=lerp(p.base_pos), quat=q, R=quat_to_matrix(q), com=lerp(p.com),
                    com_vel=lerp(p.com_vel), com_acc=lerp(p.com_acc), angvel=lerp(p.angvel),
                    feet=lerp(p.feet_pos), feet_vel=lerp(p.feet_vel), joints=lerp(p.joint_angles),
                    djoints=lerp(self.dq), contacts=p.contacts[i + (1 if u >= 0.5 else 0)])


class QPController:
    """Stance-force QP on the single rigid body + joint PD (see module docstring)."""

    def __init__(self, cfg):
        self.cfg = cfg
        r = aliengo()
        self.r = r
        self.m = r.mass
        self.I_body = r.inertia
        self.c_off = r.com_offset
        mu = cfg.qp_friction
        self.G = np.array([[mu, 0, 1], [-mu, 0, 1], [0, mu, 1], [0, -mu, 1]], float).T  # (3, 4) edges, z normal
        self.W = np.sqrt(np.array(cfg.qp_weights, float))
        self.kp_c, self.kd_c = np.array(cfg.com_kp, float), np.array(cfg.com_kd, float)
        self.leg = {k: v for k, v in r.__dict__.items()}
        self.last_forces = np.zeros((4, 3))

    def torques(self, ref: dict, base, joints) -> np.ndarray:
        cfg = self.cfg
        p, quat, v, w = base
        q, dq = joints
        R = quat_to_matrix(quat)
        feet_b, J = leg_jacobians(q, self.r)
        c_off_w = R @ self.c_off
        com = p + c_off_w
        vcom = v + np.cross(w, c_off_w)
        # joint targets: the planned world feet seen from the measured trunk; swing feet
        # moved by the capture-point term (foot_placement x the COM velocity error)
        tgt = ref["feet"].copy()
        shift = np.clip(cfg.foot_placement * (vcom[:2] - ref["com_vel"][:2]), -cfg.foot_placement_max,
                        cfg.foot_placement_max)
        tgt[~ref["contacts"], :2] += shift
        body_t = (tgt - p) @ R
        q_ik, close, far, out = _ik_arrays(body_t, **self.leg)
        bad = close | far | out.any(-1)
        q_des = np.where(bad[:, None], ref["joints"].reshape(4, 3), q_ik).reshape(12)
        stance = ref["contacts"]
        kp = np.where(np.repeat(stance, 3), cfg.stance_kp, cfg.swing_kp)
        kd = np.where(np.repeat(stance, 3), cfg.stance_kd, cfg.swing_kd)
        tau = kp * (q_des - q) + kd * (ref["djoints"] - dq)
        self.last_forces[:] = 0.0
        if not stance.any():
            return tau
        e_p = np.clip(ref["com"] - com, -cfg.max_pos_error, cfg.max_pos_error)
        acc = ref["com_acc"] + self.kp_c * e_p + self.kd_c * (ref["com_vel"] - vcom)
        e_R = rotvec(ref["R"] @ R.T)
        dw = cfg.ori_kp * e_R + cfg.ori_kd * (ref["angvel"] - w)
        I_w = R @ self.I_body @ R.T
        b = np.concatenate([self.m * (acc + np.array([0.0, 0.0, GRAVITY])), I_w @ dw + np.cross(w, I_w @ w)])
        legs = np.flatnonzero(stance)
        feet_w = p + feet_b @ R.T
        n = len(legs)
        M = np.empty((6, 4 * n))
        for k, leg in enumerate(legs):
            M[:3, 4 * k:4 * k + 4] = self.G
            M[3:, 4 * k:4 * k + 4] = _skew(feet_w[leg] - com) @ self.G
        A = np.vstack([self.W[:, None] * M, np.sqrt(cfg.qp_reg) * np.eye(4 * n)])
        rhs = np.concatenate([self.W * b, np.zeros(4 * n)])
        lam, _ = nnls(A, rhs, maxiter=50 * 4 * n)
        self.last_wrench = (b, M @ lam)
        for k, leg in enumerate(legs):
            f = self.G @ lam[4 * k:4 * k + 4]
            self.last_forces[leg] = f
            tau[3 * leg:3 * leg + 3] += -J[leg].T @ (R.T @ f)
        return tau


class PDController:
    """Joint PD toward the planned joint angles only (the kinematic-playback baseline)."""

    def __init__(self, cfg):
        self.cfg = cfg
        self.last_forces = np.zeros((4, 3))

    def torques(self, ref: dict, base, joints) -> np.ndarray:
        q, dq = joints
        return self.cfg.pd_kp * (ref["joints"] - q) + self.cfg.pd_kd * (ref["djoints"] - dq)


CONTROLLERS = {"qp": QPController, "pd": PDController}


class CompiledController:
    """The same controllers as one compiled call per step (:mod:`._kernels`); what
    :func:`~armp_nav.physics.track` runs. ``QPController`` / ``PDController`` above are
    their numpy references."""

    def __init__(self, cfg, plan: Plan, inv_inertial):
        from armp_nav.physics import _kernels as K

        self.K = K
        r = aliengo()
        ref = Reference(plan)
        c = np.ascontiguousarray
        self.fps = float(ref.fps)
        self.plan_arrays = tuple(c(a, dtype=float) for a in (
            plan.base_pos, plan.base_quat, plan.com, plan.com_vel, plan.com_acc, plan.angvel, plan.feet_pos,
            plan.joint_angles, ref.dq)) + (c(plan.contacts, dtype=np.bool_),)
        self.inv = (c(inv_inertial[0], dtype=float), c(inv_inertial[1], dtype=float))
        self.robot = (c(r.hip_offsets), float(r.hip_length), float(r.thigh_length), float(r.calf_length),
                      c(r.side_sign, dtype=float), c(r.joint_lower), c(r.joint_upper), float(r.mass), c(r.inertia),
                      c(r.com_offset))
        mu = cfg.qp_friction
        G = np.array([[mu, 0, 1], [-mu, 0, 1], [0, mu, 1], [0, -mu, 1]], float).T.copy()
        self.ctrl = (0 if cfg.controller == "qp" else 1, G, np.sqrt(np.array(cfg.qp_weights, float)),
                     float(cfg.qp_reg), np.array(cfg.com_kp, float), np.array(cfg.com_kd, float), float(cfg.ori_kp),
                     float(cfg.ori_kd), float(cfg.max_pos_error),
                     np.array([cfg.swing_kp, cfg.swing_kd, cfg.stance_kp, cfg.stance_kd, cfg.pd_kp, cfg.pd_kd], float))
        self.fp_gain, self.fp_max = float(cfg.foot_placement), float(cfg.foot_placement_max)

    def update(self, t: float, com_in, orn_in, v_in, w, q, dq, touching):
        """-> (tau (12,), QP forces (4, 3), trunk pos, quat, R, feet world (4, 3), planned trunk z)."""
        return self.K.control(float(t), self.fps, *self.plan_arrays, com_in, orn_in, v_in, w, q, dq, *self.inv,
                              *self.robot, *self.ctrl, touching, self.fp_gain, self.fp_max)
