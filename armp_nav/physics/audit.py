"""Is a plan physically possible for the Aliengo at all? A check of the plan alone, no simulation.

When tracking fails the question is whether the tracker or the plan is at fault. This
check asks the plan, frame by frame, what any tracker would need:

* *stance frames*: the whole-body wrench of the single rigid body, ``m (a + g)`` and
  ``I_w dw + w x I_w w`` about the COM (the plan's own COM acceleration and angular
  velocity derivative, 30 Hz central differences), carried by the planned stance feet
  with pushing-only forces inside friction pyramids of ``mu`` (non-negative least
  squares over the pyramid edges); ``force_residual`` / ``torque_residual`` is what
  no contact force can supply (N, N m), and ``torque_ratio`` the smallest possible
  largest joint torque (``J^T R^T f`` at the planned joint angles, over every admissible
  force distribution that supplies the closest achievable wrench: a linear program) over
  the URDF's 44.4 N m -- a lower bound for any tracker that follows the plan;
* *flight frames* (no foot down): only gravity acts, so the COM must fall at ``g``:
  ``flight_acc_error`` is ``|a - g|`` (m/s^2, 0 for a ballistic COM).

A frame is *possible* when the residuals are below ``force_tol`` / ``torque_tol`` (stance)
or the COM is ballistic within ``flight_tol`` (flight), and the joint torques are within
the limit. :func:`audit_window` summarises a time window (e.g. the second before a fall).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog, nnls

from armp_nav.physics.legs import leg_jacobians
from armp_nav.physics.plan import Plan, _central, make_plan
from armp_nav.physics.world import GRAVITY
from armp_nav.robot import aliengo

#: the URDF's joint effort limit (N m), the same for every Aliengo joint
TORQUE_LIMIT = 44.4


def _min_max_torque(M, b, legs, q, R, G, robot) -> float:
    """min over lam >= 0 with M lam = b of the largest |joint torque| (N m): a linear program."""
    _, J = leg_jacobians(q, robot)
    n = 4 * len(legs)
    rows = []
    for k, leg in enumerate(legs):
        A = J[leg].T @ R.T @ G  # (3, 4): joint torques of leg per pyramid edge
        for j in range(3):
            row = np.zeros(n + 1)
            row[4 * k:4 * k + 4] = A[j]
            row[n] = -1.0
            rows.append(row)
            neg = -row
            neg[n] = -1.0
            rows.append(neg)
    c = np.zeros(n + 1)
    c[n] = 1.0
    res = linprog(c, A_ub=np.array(rows), b_ub=np.zeros(len(rows)), A_eq=np.hstack([M, np.zeros((6, 1))]),
                  b_eq=b, bounds=[(0, None)] * (n + 1), method="highs")
    if res.status != 0:  # numerically at the edge of the cone: the NNLS distribution's own torques
        lam, _ = nnls(M, b)
        return float(max(np.abs(J[leg].T @ R.T @ G @ lam[4 * k:4 * k + 4]).max() for k, leg in enumerate(legs)))
    return float(res.x[n])


@dataclass
class Audit:
    """Per frame (T,): ``stance (T, 4)`` planned contacts, ``force_residual`` N,
    ``torque_residual`` N m, ``torque_ratio`` (largest needed joint torque / limit; 0 in
    flight), ``flight_acc_error`` m/s^2 (NaN in stance), ``possible`` bool."""

    t: np.ndarray
    stance: np.ndarray
    force_residual: np.ndarray
    torque_residual: np.ndarray
    torque_ratio: np.ndarray
    flight_acc_error: np.ndarray
    possible: np.ndarray

    def summary(self, lo: float = 0.0, hi: float = np.inf) -> dict:
        """Figures over the frames with ``lo <= t <= hi``."""
        k = (self.t >= lo) & (self.t <= hi)
        fl = k & ~self.stance.any(1)
        st = k & self.stance.any(1)
        return dict(frames=int(k.sum()), possible_fraction=float(self.possible[k].mean()) if k.any() else 1.0,
                    flight_frames=int(fl.sum()),
                    flight_acc_error_max=float(np.nanmax(self.flight_acc_error[fl])) if fl.any() else 0.0,
                    force_residual_max_N=float(self.force_residual[st].max()) if st.any() else 0.0,
                    torque_residual_max_Nm=float(self.torque_residual[st].max()) if st.any() else 0.0,
                    torque_ratio_max=float(self.torque_ratio[k].max()) if k.any() else 0.0,
                    torque_over_limit_frames=int((self.torque_ratio[k] > 1.0).sum()))


def audit(frames, mu: float = 0.6, force_tol: float = 0.1, torque_tol: float = 0.1,
          flight_tol: float = 2.0, window: tuple[float, float] | None = None) -> Audit:
    """Audit a plan (planner Frames, a frame dict or a :class:`Plan`); see the module docstring.

    ``force_tol`` / ``torque_tol`` are fractions of the body's weight ``m g`` and of
    ``m g x 0.1 m``; ``flight_tol`` m/s^2. ``window=(lo, hi)`` s: audit only those frames
    (the others are reported possible, with zero residuals)."""
    p = frames if isinstance(frames, Plan) else make_plan(frames)
    r = aliengo()
    m, I_b = r.mass, r.inertia
    G = np.array([[mu, 0, 1], [-mu, 0, 1], [0, mu, 1], [0, -mu, 1]], float).T
    dw = _central(p.angvel, p.t[1] - p.t[0])
    T = len(p)
    fres, tres, ratio = np.zeros(T), np.zeros(T), np.zeros(T)
    fl_err = np.full(T, np.nan)
    g = np.array([0.0, 0.0, GRAVITY])
    lo, hi = (-np.inf, np.inf) if window is None else window
    for i in range(T):
        if not lo <= p.t[i] <= hi:
            continue
        legs = np.flatnonzero(p.contacts[i])
        if not len(legs):
            fl_err[i] = float(np.linalg.norm(p.com_acc[i] + g))
            continue
        R = p.R[i]
        I_w = R @ I_b @ R.T
        w = p.angvel[i]
        b = np.concatenate([m * (p.com_acc[i] + g), I_w @ dw[i] + np.cross(w, I_w @ w)])
        M = np.zeros((6, 4 * len(legs)))
        for k, leg in enumerate(legs):
            d = p.feet_pos[i, leg] - p.com[i]
            M[:3, 4 * k:4 * k + 4] = G
            M[3:, 4 * k:4 * k + 4] = np.cross(d[None, :], G.T).T
        lam, _ = nnls(M, b, maxiter=200 * len(legs))
        e = M @ lam - b
        fres[i], tres[i] = np.linalg.norm(e[:3]), np.linalg.norm(e[3:])
        ratio[i] = _min_max_torque(M, M @ lam, legs, p.joint_angles[i], R, G, r) / TORQUE_LIMIT
    weight = m * GRAVITY
    stance = p.contacts.any(1)
    skipped = (p.t < lo) | (p.t > hi)
    possible = skipped | np.where(stance, (fres <= force_tol * weight) & (tres <= torque_tol * weight * 0.1)
                                  & (ratio <= 1.0), np.nan_to_num(fl_err, nan=np.inf) <= flight_tol)
    return Audit(p.t, p.contacts.copy(), fres, tres, ratio, fl_err, possible)
