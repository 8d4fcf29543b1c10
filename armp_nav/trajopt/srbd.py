"""Single-rigid-body trajectory optimization (casadi + IPOPT), TOWR-style.

Model: M c'' = sum_j f_j - M g ;  I w_b' + w_b x I w_b = R^T sum_j (p_j - c) x f_j,
with c the whole-body COM (world), R the trunk orientation, w_b the body-frame
angular velocity, I the composite inertia at the nominal stance (body frame, about
the COM; its tiny xy/yz products are dropped so that left/right mirrored solutions stay
solutions, see :mod:`armp_nav.trajopt.mirror`) and M the whole-body mass, all from
:mod:`armp_nav.robot`. The torque is written about the COM, in the world frame, then
rotated into the body frame.

Parameterisation (our choice, equivalent to TOWR's phase-based Hermite splines at
the knot level): a direct transcription on knots ``k = 0..N`` at ``dt`` (1/30 s by
default, so knots *are* the library's 30 fps frames):

* state per knot: COM position ``c`` (3), velocity ``v`` (3), ZYX Euler angles
  ``(roll, pitch, yaw)`` (3), body angular velocity ``w_b`` (3);
* feet, phase-based as in TOWR: one constant xyz per *stance phase* (a stance
  foot cannot slip by construction) and one xyz per knot of a *swing phase*;
* forces: one xyz per knot; swing knots are bounded to zero.

Dynamics are symplectic Euler: ``v[k+1] = v[k] + dt a[k]``, ``c[k+1] = c[k] + dt
v[k+1]`` (so the central second difference of c equals a[k] exactly, which the
independent check in :mod:`armp_nav.trajopt.check` evaluates), ``w[k+1] = w[k] +
dt I^-1 (tau[k] - w[k] x I w[k])`` and ``E(theta[k]) (theta[k+1] - theta[k]) / dt
= w[k+1]`` (Euler-rate map, no division).

Constraints: feet in a box around their nominal body-frame position (the lateral
half size less twice the COM's 1.8 mm offset, room the mirror image needs); stance
feet on their phase's fixed terrain level (kept ``edge_margin`` from edges, the zone
is chosen before solving); swing feet above a padded, smoothed terrain envelope plus
a clearance bump; friction pyramid in the terrain frame, pushing-only normal force
below ``max_force``; the window's first knot equal to the given state; final base
xy / yaw within ``goal_tol`` of the target. Forces are variables in body weights
(``M g``), which keeps the KKT systems well scaled.

Leg clearance (box terrains, windows whose base path passes within ``leg_reach`` of the box):
at every knot but the first, points along each thigh (thigh joint -> knee) and calf (knee ->
toe) -- the knee from the closed-form IK, :mod:`armp_nav.trajopt.legs` -- and on the trunk's
bottom edges stay ``radius + leg_margin`` outside the box (radii of capsules around the URDF's
collision boxes; the first thigh point carries the hip's sphere), swing toes ``toe_radius +
toe_margin``, by a smooth (log-sum-exp) under-estimate of the distance beyond the box's faces.
These windows get ``leg_max_iter`` iterations (a jump takes 100-250).

Costs: base-height tracking, a weak reference-path pull, roll and pitch (pitch
against the terrain's pitch under the hips), angular rate, base acceleration, force
rate (also from the previous window's last force into this window's first, so
stitched forces do not jump), swing-foot acceleration, stance-foot placement under
the hip (``w_foot``; for a stance phase that runs on into the next window, at the
phase's middle with the base extrapolated at the wanted final velocity) and a
terminal term on velocity (``end_vel``, by default the reference's), body rates,
height, roll and pitch, so a window hands over a state the next one continues from.

One casadi solver is built per (schedule, horizon, dt, terrain kind, number of
edges, config) and reused; terrain, zones, references and the start state enter
as parameters or bounds. ``guess`` warm-starts a window from a solved one with the
same schedule (its motion relative to its reference, laid over this reference).
IPOPT is capped by ``max_iter``, with the Hessian perturbation capped at 1e6 and the
barrier parameter at 1: a hopeless solve then ends in ~150 iterations of ~20 ms
instead of crawling through slow, heavily regularised ones; ``max_wall_time`` is
only a safety net (the one non-deterministic cap). A failed solve returns a
:class:`SolveResult` with ``success=False`` and IPOPT's status, never an exception; a solve
stopped by SIGINT or SIGTERM raises :class:`armp_nav.interrupts.Interrupted` (IPOPT would
report it as a failure, which is not an outcome of the problem).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np

from armp_nav.errors import InvalidConfigError
from armp_nav.interrupts import stop_on_signals
from armp_nav.robot import aliengo
from armp_nav.trajopt.gaits import phases_of
from armp_nav.trajopt.legs import ca_box_clearance, ca_leg_points, leg_shapes, obstacle_box
from armp_nav.trajopt.terrain import Terrain

GRAVITY = 9.81


def _force_scale() -> float:
    return aliengo().mass * GRAVITY


@dataclass(frozen=True)
class TrajOptConfig:
    """Settings of one SRBD solve (defaults in one place)."""

    dt: float = 1.0 / 30.0
    mu: float = 0.6
    max_force_factor: float = 3.0  # per-foot normal force bound, in body weights
    foot_box: tuple[float, float, float] = (0.15, 0.10, 0.11)  # half sizes, body frame, m (z: stairs down)
    swing_clearance: float = 0.05  # m, peak of the minimum-height bump of a swing
    edge_margin: float = 0.04  # m, stance feet distance from step edges
    edge_pad: float = 0.05  # m, swing envelope steps moved outward by this
    edge_width: float = 0.01  # m, smoothing width of the swing envelope
    goal_tol: float = 0.02  # m and rad
    reach_margin: float = 0.005  # m kept from the leg's full extension
    max_iter: int = 150
    max_wall_time: float = 10.0  # s per solve, a safety net: the iteration cap normally ends a solve first
    w_height: float = 20.0
    w_track: float = 3.0  # pull towards the Hermite reference path (resists back-steps on stairs)
    w_rp: float = 1.0
    w_omega: float = 0.02
    w_acc: float = 0.002
    w_force_rate: float = 2.0
    w_swing_acc: float = 200.0
    w_terminal: float = 50.0
    w_foot: float = 20.0  # stance foot xy off its nominal body-frame place, per stance phase
    # whole-leg clearance to the jump box (box terrains, windows passing within leg_reach of it)
    leg_margin: float = 0.02  # m, thighs, calves, hips and trunk beyond their shapes' radii; 0: off
    toe_margin: float = 0.01  # m, swing toes beyond the toe sphere (stance toes: edge_margin)
    # points per thigh and per calf (4.2 cm apart): where a segment sweeps past a box edge between
    # two of them it may come up to 2 mm closer than the margin (within the check's tolerance); 9 points
    # would keep the full margin but converge less often (13 of 16 library jumps against 16 of 16)
    leg_samples: int = 7
    leg_beta: float = 300.0  # 1/m, sharpness of the smooth max over the box faces
    leg_reach: float = 0.8  # m, windows whose base path comes this close to the box get the constraint
    leg_max_iter: int = 500  # IPOPT cap of those windows (a jump with the constraint takes 100-200)
    leg_max_wall_time: float = 60.0  # s, their safety net

    def __post_init__(self) -> None:
        def need(cond: bool, name: str, what: str) -> None:
            if not cond:
                raise InvalidConfigError(f"TrajOptConfig.{name} must be {what}, got {getattr(self, name)!r}")

        try:  # a list is fine as input, but the config is a (hashable) solver-cache key
            object.__setattr__(self, "foot_box", tuple(float(b) for b in self.foot_box))
        except TypeError:
            need(False, "foot_box", "three half sizes in (0, 0.3] m")

        need(0 < self.dt <= 1.0 / 30.0 + 1e-12, "dt", "in (0, 1/30] s (coarser knots clip obstacles)")
        need(0 < self.mu <= 2.0, "mu", "in (0, 2]")
        need(self.max_force_factor > 0.5, "max_force_factor", "> 0.5 body weights")
        need(len(self.foot_box) == 3 and all(0 < b <= 0.3 for b in self.foot_box), "foot_box",
             "three half sizes in (0, 0.3] m")
        need(0 <= self.swing_clearance <= 0.3, "swing_clearance", "in [0, 0.3] m")
        need(0 <= self.edge_margin <= 0.1, "edge_margin", "in [0, 0.1] m")
        need(0 <= self.edge_pad <= 0.2, "edge_pad", "in [0, 0.2] m")
        need(0 < self.edge_width <= 0.1, "edge_width", "in (0, 0.1] m")
        need(self.goal_tol > 0, "goal_tol", "> 0")
        need(0 <= self.reach_margin <= 0.1, "reach_margin", "in [0, 0.1] m")
        need(isinstance(self.max_iter, int) and self.max_iter >= 1, "max_iter", "an int >= 1")
        need(self.max_wall_time > 0, "max_wall_time", "> 0 s")
        for name in ("w_height", "w_track", "w_rp", "w_omega", "w_acc", "w_force_rate", "w_swing_acc",
                     "w_terminal", "w_foot"):
            need(getattr(self, name) >= 0, name, ">= 0")
        need(0 <= self.leg_margin <= 0.1, "leg_margin", "in [0, 0.1] m")
        need(0 <= self.toe_margin <= 0.1, "toe_margin", "in [0, 0.1] m")
        need(isinstance(self.leg_samples, int) and 2 <= self.leg_samples <= 50, "leg_samples",
             "an int in [2, 50]")
        need(self.leg_beta >= 50, "leg_beta", ">= 50 1/m")
        need(self.leg_reach >= 0.5, "leg_reach", ">= 0.5 m")
        need(isinstance(self.leg_max_iter, int) and self.leg_max_iter >= 1, "leg_max_iter", "an int >= 1")
        need(self.leg_max_wall_time > 0, "leg_max_wall_time", "> 0 s")

    def leg_fields(self) -> tuple[str, ...]:
        """Names of the leg-clearance settings (a window without the constraint ignores them)."""
        return ("leg_margin", "toe_margin", "leg_samples", "leg_beta", "leg_reach", "leg_max_iter",
                "leg_max_wall_time")


@dataclass(frozen=True)
class StartState:
    """Window start: COM pos/vel (3,) world, euler (roll, pitch, yaw), w_b (3,) body,
    feet (4,3) world toe centres, feet_vel (4,3) world."""

    com: np.ndarray
    vel: np.ndarray
    euler: np.ndarray
    omega: np.ndarray
    feet: np.ndarray
    feet_vel: np.ndarray
    forces: np.ndarray | None = None  # (4,3) world, N: the previous window's last forces, if any


@dataclass
class SolveResult:
    """Per knot (K = N+1): com, vel, euler, omega (K,3); feet (K,4,3); forces (K,4,3)
    (the last knot's force is the zero-order hold of the previous one); contacts (K,4)."""

    success: bool
    status: str
    iterations: int
    solve_time: float
    build_time: float
    com: np.ndarray | None = None
    vel: np.ndarray | None = None
    euler: np.ndarray | None = None
    omega: np.ndarray | None = None
    feet: np.ndarray | None = None
    forces: np.ndarray | None = None
    contacts: np.ndarray | None = None
    info: dict = field(default_factory=dict)


def mirror_symmetric_inertia(inertia: np.ndarray) -> np.ndarray:
    """(3,3) the inertia with its xy and yz products (below 1e-3 kg m^2 for the Aliengo)
    zeroed: the part a left/right reflection keeps, so mirrored solutions stay solutions."""
    S = np.diag([1.0, -1.0, 1.0])
    return 0.5 * (inertia + S @ inertia @ S)


def rotation_zyx(euler: np.ndarray) -> np.ndarray:
    """(..., 3) (roll, pitch, yaw) -> (..., 3, 3) R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = np.moveaxis(np.asarray(euler, dtype=float), -1, 0)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.stack([
        np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1),
        np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1),
        np.stack([-sp, cp * sr, cp * cr], -1)], -2)


def _ca_rotation(ca, e):
    r, p, y = e[0], e[1], e[2]
    cr, sr, cp, sp, cy, sy = ca.cos(r), ca.sin(r), ca.cos(p), ca.sin(p), ca.cos(y), ca.sin(y)
    return ca.vertcat(
        ca.horzcat(cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
        ca.horzcat(sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
        ca.horzcat(-sp, cp * sr, cp * cr))


def _ca_euler_rate_map(ca, e):
    """E with w_b = E(theta) theta' for ZYX Euler angles."""
    r, p = e[0], e[1]
    return ca.vertcat(
        ca.horzcat(1, 0, -ca.sin(p)),
        ca.horzcat(0, ca.cos(r), ca.sin(r) * ca.cos(p)),
        ca.horzcat(0, -ca.sin(r), ca.cos(r) * ca.cos(p)))


class _Layout:
    """Variable indexing of one (schedule, config, terrain-shape) problem."""

    def __init__(self, contacts: np.ndarray):
        self.K = contacts.shape[0]
        self.contacts = contacts
        self.runs = phases_of(contacts)
        off = 0
        self.state = off
        off += 12 * self.K
        self.force = off
        off += 12 * self.K
        # feet: per leg per run, stance -> 3 vars, swing -> 3 per knot
        self.foot_index = np.zeros((self.K, 4), dtype=int)  # start of xyz for (knot, leg)
        self.stance_phases: list[tuple[int, int, int, int]] = []  # (leg, start, stop, var)
        for j, runs in enumerate(self.runs):
            for start, stop, stance in runs:
                if stance:
                    self.stance_phases.append((j, start, stop, off))
                    self.foot_index[start:stop, j] = off
                    off += 3
                else:
                    self.foot_index[start:stop, j] = off + 3 * np.arange(stop - start)
                    off += 3 * (stop - start)
        self.n = off

    def s(self, k: int, part: str) -> slice:
        base = self.state + 12 * k + {"com": 0, "vel": 3, "euler": 6, "omega": 9}[part]
        return slice(base, base + 3)

    def f(self, k: int, j: int) -> slice:
        b = self.force + 12 * k + 3 * j
        return slice(b, b + 3)

    def p(self, k: int, j: int) -> slice:
        b = int(self.foot_index[k, j])
        return slice(b, b + 3)


_SOLVERS: dict[tuple, tuple] = {}


def _build(contacts: np.ndarray, n_edges: int, cfg: TrajOptConfig, legs: bool = False):
    import casadi as ca

    rob = aliengo()
    lay = _Layout(contacts)
    K, dt, M = lay.K, cfg.dt, rob.mass
    FS = _force_scale()
    x = ca.SX.sym("x", lay.n)
    n_par = 9 + 2 + 2 * n_edges + len(lay.stance_phases) + 5 * K + 12 + 13 + 3 + (3 if legs else 0)
    P = ca.SX.sym("p", n_par)
    nt1t2 = ca.reshape(P[0:9], 3, 3).T  # rows n, t1, t2
    a_s, b_s = P[9], P[10]
    o = 11
    edges = P[o:o + n_edges]
    rises = P[o + n_edges:o + 2 * n_edges]
    o += 2 * n_edges
    levels = P[o:o + len(lay.stance_phases)]
    o += len(lay.stance_phases)
    zref, xref, yref, yawref, pref = (P[o + i * K:o + (i + 1) * K] for i in range(5))
    o += 5 * K
    v0 = ca.reshape(P[o:o + 12], 3, 4)
    o += 12
    f_prev, w_prev = P[o:o + 12], P[o + 12]  # previous window's last forces (body weights), on/off
    v_end = P[o + 13:o + 16]  # wanted final COM velocity, world
    obstacle = P[o + 16:o + 19] if legs else None  # box x0, x1, top height (world)

    def V(sl):
        return x[sl]

    I_sym = mirror_symmetric_inertia(rob.inertia)
    I = ca.DM(I_sym)
    I_inv = ca.DM(np.linalg.inv(I_sym))
    c_off = ca.DM(rob.com_offset)
    nominal = rob.nominal_feet
    # the lateral box gives up twice the COM's offset from the mid-plane, so the mirrored
    # trajectory (whose trunk origin hangs off the reflected COM) still fits it
    box = np.asarray(cfg.foot_box) - np.array([0.0, 2.0 * abs(rob.com_offset[1]) + 1e-4, 0.0])
    l2, l3, qk = rob.thigh_length, rob.calf_length, rob.joint_upper[2]
    reach2 = (np.sqrt(l2**2 + l3**2 + 2 * l2 * l3 * np.cos(qk)) - cfg.reach_margin) ** 2
    g, lbg, ubg = [], [], []

    labels: list[str] = []

    def add(expr, lo, hi, label=""):
        g.append(expr)
        n = expr.shape[0]
        labels.extend([label] * n)
        lbg.extend(np.broadcast_to(lo, (n,)).tolist())
        ubg.extend(np.broadcast_to(hi, (n,)).tolist())

    def envelope(px):
        h = 0
        for i in range(n_edges):
            h = h + rises[i] * 0.5 * (1 + ca.tanh((px - edges[i]) / (2 * cfg.edge_width)))
        return h

    stance_len = np.ones((K, 4))
    foot_cost = np.zeros((K, 4), dtype=bool)  # stance knots whose foot is a free variable
    for j, runs in enumerate(lay.runs):
        for start, stop, stance in runs:
            stance_len[start:stop, j] = stop - start
            foot_cost[start:stop, j] = stance and start > 0 and stop < K
    J = 0
    Rs = [_ca_rotation(ca, V(lay.s(k, "euler"))) for k in range(K)]
    for k in range(K):
        com, vel, eul, om = (V(lay.s(k, p)) for p in ("com", "vel", "euler", "omega"))
        R = Rs[k]
        base = com - R @ c_off
        # kinematic box, body frame relative to the trunk origin
        for j in range(4):
            pj = V(lay.p(k, j))
            rel = R.T @ (pj - base) - nominal[j]
            add(rel, -box, box, f"box k{k} leg{j}")
            if foot_cost[k, j] and cfg.w_foot:
                # stance feet near their nominal place under the hip (Raibert-like, keeps
                # window ends away from the box limits so the next window can continue);
                # not the feet the start state fixes, or the cost would drag the trunk back
                J += cfg.w_foot / stance_len[k, j] * ca.sumsqr(rel[:2])
            # exact leg reach (knee upper limit): sagittal distance thigh joint -> toe
            d = rel + nominal[j] - rob.hip_offsets[j]
            add(ca.vertcat(ca.sumsqr(d) - rob.hip_length**2), -np.inf, reach2, f"reach k{k} leg{j}")
        if k < K - 1:
            ftot = 0
            tau = 0
            for j in range(4):
                fj = FS * V(lay.f(k, j))
                ftot = ftot + fj
                tau = tau + ca.cross(V(lay.p(k, j)) - com, fj)
            acc = ftot / M - ca.DM([0, 0, GRAVITY])
            com1, vel1, eul1, om1 = (V(lay.s(k + 1, p)) for p in ("com", "vel", "euler", "omega"))
            add(vel1 - vel - dt * acc, 0, 0, f"dyn_v k{k}")
            add(com1 - com - dt * vel1, 0, 0, f"dyn_c k{k}")
            add(om1 - om - dt * (I_inv @ (R.T @ tau - ca.cross(om, I @ om))), 0, 0, f"dyn_w k{k}")
            add(_ca_euler_rate_map(ca, eul) @ (eul1 - eul) / dt - om1, 0, 0, f"dyn_e k{k}")
            J += cfg.w_acc * ca.sumsqr(acc)
        # friction pyramid on every knot's force (swing forces are bounded to zero)
        for j in range(4):
            if contacts[k, j]:
                fj = V(lay.f(k, j))  # in body weights
                fn, ft1, ft2 = (ca.dot(nt1t2[i, :].T, fj) for i in range(3))
                add(ca.vertcat(fn), 0, cfg.max_force_factor, f"fn k{k} leg{j}")
                add(ca.vertcat(cfg.mu * fn - ft1, cfg.mu * fn + ft1, cfg.mu * fn - ft2,
                               cfg.mu * fn + ft2), 0, np.inf, f"friction k{k} leg{j}")
        J += cfg.w_height * (com[2] - zref[k]) ** 2
        J += cfg.w_track * ((com[0] - xref[k]) ** 2 + (com[1] - yref[k]) ** 2 + 0.1 * (eul[2] - yawref[k]) ** 2)
        J += cfg.w_rp * (eul[0] ** 2 + 0.3 * (eul[1] - pref[k]) ** 2) + cfg.w_omega * ca.sumsqr(om)
        if k < K - 2:
            df = V(slice(lay.force + 12 * (k + 1), lay.force + 12 * (k + 2))) - \
                V(slice(lay.force + 12 * k, lay.force + 12 * (k + 1)))
            J += cfg.w_force_rate * ca.sumsqr(df)
    # a stance phase that runs on into the next window: place the foot under its hip at the
    # phase's *middle*, the final base extrapolated with the wanted final velocity (windows
    # hold whole gait cycles, so the phase continues as this schedule's first run of the leg)
    cK = V(lay.s(K - 1, "com"))
    RK = Rs[K - 1]
    baseK = cK - RK @ c_off
    for j, runs in enumerate(lay.runs):
        start, stop, stance = runs[-1]
        if not (stance and start > 0 and cfg.w_foot):
            continue
        first_start, first_stop, first_stance = runs[0]
        rest = (first_stop - 1) if first_stance else 0  # knots of the phase after this window
        t_mid = 0.5 * (rest - (K - 1 - start)) * dt
        want = baseK + RK @ ca.DM(nominal[j]) + t_mid * v_end
        J += cfg.w_foot * ca.sumsqr(V(lay.p(K - 1, j))[:2] - want[:2])
        if rest > 0:  # and the foot must still be inside its box when the phase ends there
            later = RK.T @ (V(lay.p(K - 1, j)) - baseK - rest * dt * v_end) - nominal[j]
            add(later[:2], -box[:2], box[:2], f"box_next leg{j}")
    # force continuity across windows: the first knot's force continues the previous window's
    J += w_prev * cfg.w_force_rate * ca.sumsqr(V(slice(lay.force, lay.force + 12)) - f_prev)
    # stance feet on their phase's level
    for i, (j, start, stop, var) in enumerate(lay.stance_phases):
        if start == 0:
            continue  # fixed to the start state by bounds
        p = x[var:var + 3]
        add(ca.vertcat(p[2] - (levels[i] + a_s * p[0] + b_s * p[1] + rob.foot_radius)), 0, 0, f"stance{i} leg{j}")
    # swing feet: above the envelope with a clearance bump; smooth
    for j, runs in enumerate(lay.runs):
        for start, stop, stance in runs:
            if stance:
                continue
            L = stop - start
            for i, k in enumerate(range(start, stop)):
                s = (i + 1) / (L + 1)
                if k == 0:
                    continue
                p = V(lay.p(k, j))
                bump = cfg.swing_clearance * 4 * s * (1 - s) if (start > 0 and stop < K) else 0.0
                add(ca.vertcat(p[2] - (a_s * p[0] + b_s * p[1] + envelope(p[0]) + rob.foot_radius + bump)),
                    0, np.inf, f"swing k{k} leg{j}")
            if start == 0 and L >= 2:
                add(V(lay.p(1, j)) - V(lay.p(0, j)) - dt * v0[:, j], 0, 0, f"swing_v0 leg{j}")
    for j in range(4):
        for k in range(1, K - 1):
            if not (lay.contacts[k - 1:k + 2, j].all()):
                acc = V(lay.p(k + 1, j)) - 2 * V(lay.p(k, j)) + V(lay.p(k - 1, j))
                J += cfg.w_swing_acc * ca.sumsqr(acc)
    if legs:
        _add_leg_clearance(ca, add, V, lay, Rs, c_off, obstacle, cfg)
    # terminal: the window must hand over a state the next window can continue from
    vN, omN, cN = V(lay.s(K - 1, "vel")), V(lay.s(K - 1, "omega")), V(lay.s(K - 1, "com"))
    J += cfg.w_terminal * (ca.sumsqr(vN - v_end) + ca.sumsqr(omN) + 10 * (cN[2] - zref[K - 1]) ** 2)
    eN = V(lay.s(K - 1, "euler"))
    J += cfg.w_terminal * (eN[0] ** 2 + (eN[1] - pref[K - 1]) ** 2)
    nlp = {"x": x, "p": P, "f": J, "g": ca.vertcat(*g)}
    opts = {"ipopt.print_level": 0, "print_time": False,
            "ipopt.max_iter": cfg.leg_max_iter if legs else cfg.max_iter,
            "ipopt.max_wall_time": cfg.leg_max_wall_time if legs else cfg.max_wall_time, "ipopt.tol": 1e-6,
            "ipopt.constr_viol_tol": 1e-6, "ipopt.acceptable_iter": 0,
            "ipopt.mu_strategy": "adaptive", "ipopt.sb": "yes",
            # a window that needs huge Hessian regularisation is lost anyway; without this cap
            # its iterations crawl (dozens of factorisations each) up to the wall cap
            "ipopt.max_hessian_perturbation": 1e6,
            # nor one whose adaptive barrier parameter runs away (mu -> 1e2..1e5): its KKT
            # systems get slow to factorise; capped, it fails in ~150 fast iterations
            "ipopt.mu_max": 1.0}
    solver = ca.nlpsol("srbd", "ipopt", nlp, opts)
    lay.g_labels = labels
    return solver, lay, np.array(lbg), np.array(ubg), n_par


def _add_leg_clearance(ca, add, V, lay, Rs, c_off, obstacle, cfg: TrajOptConfig) -> None:
    """Whole-leg clearance to the box ``obstacle`` = (x0, x1, top), at every knot but the
    (fixed) first: per leg, ``leg_samples`` points on the thigh (thigh joint -> knee, the first
    carrying the hip's sphere) and on the calf (knee -> toe), the knee from the closed-form IK
    (:func:`armp_nav.trajopt.legs.ca_leg_points`), each ``radius + leg_margin`` outside the box
    by the smooth conservative face distance (:func:`armp_nav.trajopt.legs.ca_box_clearance`);
    the toe of a swing leg ``toe radius + toe_margin``; points on the trunk's bottom edges
    ``leg_margin``."""
    rob = aliengo()
    shp = leg_shapes()
    x0, x1, top = obstacle[0], obstacle[1], obstacle[2]
    n = cfg.leg_samples
    s_all = np.linspace(0.0, 1.0, n)
    hx, hy, hz = 0.5 * np.asarray(rob.trunk_size)
    trunk_pts = [ca.DM([x, y, -hz]) for x in np.linspace(-hx, hx, 5) for y in (-hy, hy)]
    m = cfg.leg_margin

    def clear(p, need, label):
        add(ca.vertcat(ca_box_clearance(ca, p, x0, x1, top, cfg.leg_beta) - need), 0, np.inf, label)

    for k in range(1, lay.K):
        R = Rs[k]
        base = V(lay.s(k, "com")) - R @ c_off
        for j in range(4):
            F = V(lay.p(k, j))
            T, Kn = ca_leg_points(ca, R.T @ (F - base) - ca.DM(rob.hip_offsets[j]), j)
            Tw, Kw = base + R @ T, base + R @ Kn
            for i, s in enumerate(s_all):
                clear(Tw + s * (Kw - Tw), (shp.hip_radius if i == 0 else shp.thigh_radius) + m,
                      f"leg thigh{i} k{k} leg{j}")
            for i, s in enumerate(s_all[1:], start=1):
                need = shp.calf_radius + m
                if i == n - 1 and not lay.contacts[k, j]:
                    need = max(need, shp.toe_radius + cfg.toe_margin)
                clear(Kw + s * (F - Kw), need, f"leg calf{i} k{k} leg{j}")
        for i, p in enumerate(trunk_pts):
            clear(base + R @ p, m, f"leg trunk{i} k{k}")


def uses_leg_clearance(terrain: Terrain, start_x: float, target_x: float, cfg: TrajOptConfig) -> bool:
    """Whether a window from base x ``start_x`` to ``target_x`` gets the leg-clearance
    constraint: a box terrain, ``leg_margin`` > 0, and the base path within ``leg_reach`` of the box."""
    if cfg.leg_margin <= 0 or terrain.kind != "box":
        return False
    lo, hi = min(start_x, target_x) - cfg.leg_reach, max(start_x, target_x) + cfg.leg_reach
    return bool(lo < terrain.edges[1] and hi > terrain.edges[0])


def get_solver(contacts: np.ndarray, n_edges: int, cfg: TrajOptConfig, legs: bool = False):
    """(solver, layout, lbg, ubg, n_par, build_time) from the per-process cache."""
    key = (contacts.shape, contacts.tobytes(), n_edges, tuple(sorted(asdict(cfg).items())), legs)
    if key not in _SOLVERS:
        t0 = time.perf_counter()
        built = _build(contacts, n_edges, cfg, legs)
        _SOLVERS[key] = (*built, time.perf_counter() - t0)
        return _SOLVERS[key]
    return (*_SOLVERS[key][:5], 0.0)


def reference_path(start: StartState, target: np.ndarray, K: int, terrain: Terrain,
                   height: float, dt: float = 1.0 / 30.0, end_vel: np.ndarray | None = None) -> np.ndarray:
    """(K, 5) base reference (x, y, com z, yaw, pitch): xy a cubic Hermite curve from the start
    (position and velocity) to the target, ending at ``end_vel`` (default: the window's mean
    velocity), so a speed change is spread over the window; the height over a wide-smoothed
    terrain under the hips; the pitch along the line from the hind hips' ground to the front
    hips' (nose up on stairs up, along a slope)."""
    s = np.linspace(0.0, 1.0, K)
    T = (K - 1) * dt
    p0, p1 = np.asarray(start.com[:2], dtype=float), np.asarray(target[:2], dtype=float)
    v0 = np.asarray(start.vel[:2], dtype=float) * T
    v1 = (p1 - p0) if end_vel is None else np.asarray(end_vel[:2], dtype=float) * T
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    xy = h00[:, None] * p0 + h10[:, None] * v0 + h01[:, None] * p1 + h11[:, None] * v1
    yaw = start.euler[2] + s * np.angle(np.exp(1j * (target[2] - start.euler[2])))
    half = float(aliengo().hip_offsets[0, 0])  # hip x offset, m
    along = np.stack([np.cos(yaw), np.sin(yaw)], -1)
    if terrain.n_edges:
        front, mid, hind = (terrain.envelope(xy + d * along, 0.0, 0.12) for d in (half, 0.0, -half))
    else:
        front, mid, hind = (terrain.height(xy + d * along) for d in (half, 0.0, -half))
    ground = (front + mid + hind) / 3.0
    pitch = np.arctan2(hind - front, 2.0 * half)
    z0 = start.com[2]
    zt = ground + height
    # blend from the start height to the terrain-relative height over the first 0.3 s
    w = np.clip(np.arange(K) / 9.0, 0.0, 1.0)
    z = (1 - w) * (z0 + (ground - ground[0])) + w * zt
    return np.stack([xy[:, 0], xy[:, 1], z, yaw, pitch], axis=1)


def _rotz(yaw: np.ndarray) -> np.ndarray:
    """(...,) yaw -> (..., 2, 2) planar rotations."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def _usable_guess(guess: SolveResult | None, contacts: np.ndarray) -> bool:
    """Whether ``guess`` can warm-start a window with schedule ``contacts``."""
    return guess is not None and guess.contacts is not None and guess.com is not None \
        and guess.contacts.shape == contacts.shape and bool(np.all(guess.contacts == contacts)) \
        and "ref" in guess.info


def setup_window(contacts: np.ndarray, start: StartState, target: np.ndarray, terrain: Terrain,
                 cfg: TrajOptConfig, guess: SolveResult | None = None, end_vel: np.ndarray | None = None):
    """The solver and its inputs for one window: (solver, layout, x0, lbx, ubx, lbg, ubg, params, ref,
    build_time).

    ``guess``: a solved window with the same schedule (usually the previous window of the same
    trajectory); its motion *relative to its own reference* (height offset, roll/pitch, body
    rates, forces in the heading frame, foot placement relative to the COM) seeds the initial
    point, laid over this window's reference. Without one the guess is the reference itself.
    ``end_vel``: (3,) world, the final COM velocity the terminal cost asks for; by default the
    reference's (a jump window asks for the next window's speed instead of its own average).
    """
    rob = aliengo()
    legs = uses_leg_clearance(terrain, float(start.com[0]), float(target[0]), cfg)
    solver, lay, lbg, ubg, n_par, build_time = get_solver(contacts, terrain.n_edges, cfg, legs)
    K = lay.K
    com_h = rob.standing_height + rob.foot_radius + rob.com_offset[2]
    ref = reference_path(start, target, K, terrain, com_h, cfg.dt, end_vel)
    lbx = np.full(lay.n, -np.inf)
    ubx = np.full(lay.n, np.inf)
    x0 = np.zeros(lay.n)
    # state guess and start
    for k in range(K):
        x0[lay.s(k, "com")] = ref[k, :3]
        x0[lay.s(k, "euler")] = [0.0, ref[k, 4], ref[k, 3]]
        if k + 1 < K:
            x0[lay.s(k, "vel")] = (ref[k + 1, :3] - ref[k, :3]) / cfg.dt
    warm = _usable_guess(guess, contacts)
    if warm:
        gref = np.asarray(guess.info["ref"])
        com = ref[:, :3].copy()
        com[:, 2] += guess.com[:, 2] - gref[:, 2]
        dyaw = ref[:, 3] - guess.euler[:, 2]
        Rd = _rotz(dyaw)
        for k in range(K):
            x0[lay.s(k, "com")] = com[k]
            x0[lay.s(k, "euler")] = [guess.euler[k, 0], guess.euler[k, 1], ref[k, 3]]
            x0[lay.s(k, "omega")] = guess.omega[k]
            if k > 0:
                x0[lay.s(k, "vel")] = (com[k] - com[k - 1]) / cfg.dt
            for j in range(4):
                f = lay.f(k, j)
                gf = guess.forces[k, j] / _force_scale()
                x0[f] = np.r_[Rd[k] @ gf[:2], gf[2]]
    for part, val in (("com", start.com), ("vel", start.vel), ("euler", start.euler), ("omega", start.omega)):
        lbx[lay.s(0, part)] = ubx[lay.s(0, part)] = x0[lay.s(0, part)] = val
    for i, val in enumerate(target[:2]):
        sl = lay.s(K - 1, "com")
        # the target is the base origin's xy; the COM offset is small, so bound the COM
        lbx[sl.start + i] = val - cfg.goal_tol
        ubx[sl.start + i] = val + cfg.goal_tol
    sl = lay.s(K - 1, "euler")
    yaw_t = start.euler[2] + np.angle(np.exp(1j * (target[2] - start.euler[2])))
    lbx[sl.start + 2], ubx[sl.start + 2] = yaw_t - cfg.goal_tol, yaw_t + cfg.goal_tol
    # forces
    n_down = np.maximum(contacts.sum(1), 1)
    for k in range(K):
        for j in range(4):
            f = lay.f(k, j)
            if contacts[k, j]:
                x0[f.start + 2] = 1.0 / n_down[k]
            else:
                lbx[f] = ubx[f] = 0.0
    # feet guess, stance zones and levels
    levels = []
    nominal = rob.nominal_feet
    for (j, start_k, stop, var) in lay.stance_phases:
        mid = (start_k + stop - 1) // 2
        R = rotation_zyx([0.0, 0.0, ref[mid, 3]])
        guess_p = np.r_[ref[mid, :2], 0.0] + R @ nominal[j]
        if warm:
            rel = _rotz(-guess.euler[mid, 2]) @ (guess.feet[mid, j, :2] - guess.com[mid, :2])
            guess_p[:2] = ref[mid, :2] + _rotz(ref[mid, 3]) @ rel
        if start_k == 0:
            lbx[var:var + 3] = ubx[var:var + 3] = x0[var:var + 3] = start.feet[j]
            levels.append(terrain.level_at(start.feet[j][0]))
            continue
        lo, hi, level = terrain.segment(guess_p[0], cfg.edge_margin)
        gx = float(np.clip(guess_p[0], lo, hi))
        lbx[var], ubx[var] = lo, hi
        levels.append(level)
        x0[var:var + 3] = [gx, guess_p[1],
                           level + terrain.slope[0] * gx + terrain.slope[1] * guess_p[1] + rob.foot_radius]
    for j, runs in enumerate(lay.runs):
        for start_k, stop, stance in runs:
            if stance:
                continue
            a = x0[lay.p(start_k - 1, j)] if start_k > 0 else start.feet[j]
            if stop < K:
                b = x0[lay.p(stop, j)]
            else:  # swing runs past the window: follow the reference's displacement
                b = np.asarray(a, dtype=float) + np.r_[ref[-1, :2] - ref[max(start_k - 1, 0), :2], 0.0]
            L = stop - start_k
            for i, k in enumerate(range(start_k, stop)):
                s = (i + 1) / (L + 1)
                p = (1 - s) * np.asarray(a) + s * np.asarray(b)
                p[2] = max(p[2], terrain.envelope(p[:2], cfg.edge_pad, cfg.edge_width) + rob.foot_radius) \
                    + 1.5 * cfg.swing_clearance * 4 * s * (1 - s)
                x0[lay.p(k, j)] = p
            if start_k == 0:
                lbx[lay.p(0, j)] = ubx[lay.p(0, j)] = x0[lay.p(0, j)] = start.feet[j]
    params = np.concatenate([
        terrain.normal_frame().reshape(-1), terrain.slope,
        terrain.padded_edges(cfg.edge_pad), np.asarray(terrain.rises, dtype=float),
        np.asarray(levels, dtype=float), ref[:, 2], ref[:, 0], ref[:, 1], ref[:, 3], ref[:, 4],
        np.asarray(start.feet_vel, dtype=float).T.reshape(-1),
        np.zeros(12) if start.forces is None else np.asarray(start.forces, dtype=float).reshape(-1) / _force_scale(),
        [0.0 if start.forces is None else 1.0],
        (ref[-1, :3] - ref[-2, :3]) / cfg.dt if end_vel is None else np.asarray(end_vel, dtype=float),
        _obstacle_params(terrain) if legs else np.zeros(0)])
    if params.shape != (n_par,):  # internal invariant
        raise RuntimeError(f"SRBD parameter vector has {params.shape[0]} entries, expected {n_par}")
    x0 = np.clip(x0, lbx, ubx)
    return solver, lay, x0, lbx, ubx, lbg, ubg, params, ref, build_time


def _obstacle_params(terrain: Terrain) -> np.ndarray:
    """(3,) box x0, x1 and top height of a box terrain (the constraint's obstacle)."""
    lo, hi = obstacle_box(terrain)
    return np.array([lo[0], hi[0], hi[2]])


def solve_window(contacts: np.ndarray, start: StartState, target: np.ndarray, terrain: Terrain,
                 cfg: TrajOptConfig | None = None, guess: SolveResult | None = None,
                 end_vel: np.ndarray | None = None) -> SolveResult:
    """Solve one window.

    contacts : (K, 4) bool schedule; start : the knot-0 state; target : (3,) final base
    (x, y, yaw), world. Returns a :class:`SolveResult`; failure is reported, not raised.
    Raises :class:`armp_nav.interrupts.Interrupted` when SIGINT or SIGTERM stops the solve.
    """
    cfg = cfg or TrajOptConfig()
    contacts = np.asarray(contacts, dtype=bool)
    solver, lay, x0, lbx, ubx, lbg, ubg, params, ref, build_time = setup_window(
        contacts, start, target, terrain, cfg, guess, end_vel)
    K = lay.K
    t0 = time.perf_counter()
    with stop_on_signals():  # IPOPT stops on SIGINT / SIGTERM and returns a failure: raise instead
        sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, p=params)
    solve_time = time.perf_counter() - t0
    stats = solver.stats()
    status = str(stats.get("return_status", "unknown"))
    ok = bool(stats.get("success", False))
    res = SolveResult(success=ok, status=status, iterations=int(stats.get("iter_count", -1)),
                      solve_time=solve_time, build_time=build_time, contacts=contacts,
                      info={"ref": ref, "warm": _usable_guess(guess, contacts),
                            "legs": uses_leg_clearance(terrain, float(start.com[0]), float(target[0]), cfg)})
    xs = np.asarray(sol["x"]).reshape(-1)
    if not np.all(np.isfinite(xs)):
        res.success = False
        return res
    res.com = np.array([xs[lay.s(k, "com")] for k in range(K)])
    res.vel = np.array([xs[lay.s(k, "vel")] for k in range(K)])
    res.euler = np.array([xs[lay.s(k, "euler")] for k in range(K)])
    res.omega = np.array([xs[lay.s(k, "omega")] for k in range(K)])
    res.feet = np.array([[xs[lay.p(k, j)] for j in range(4)] for k in range(K)])
    forces = _force_scale() * np.array([[xs[lay.f(k, j)] for j in range(4)] for k in range(K)])
    forces[-1] = forces[-2] * contacts[-1][:, None]
    res.forces = forces
    return res
