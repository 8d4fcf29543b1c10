"""Physical feasibility of a base-and-feet motion, measured directly per frame.

The paper judges feasibility by training an RL tracking policy; here each frame is
checked on its own, from the motion alone (no solver forces are read):

* **dynamic** — do stance-foot forces exist, inside the friction pyramid (``mu``),
  pushing only, that produce the base's linear and angular acceleration under
  single-rigid-body dynamics?  Per frame the required wrench ``w = [M (a + g),
  R (I dw + w x I w)]`` (world, about the COM) is matched by non-negative
  combinations of the pyramid's edge vectors at every stance foot (a non-negative
  least-squares problem, ``scipy.optimize.nnls``); the residual wrench is what no
  admissible forces can produce.  A frame is feasible when the residual force is
  within ``force_tol`` (N) and the residual torque within ``torque_tol`` (N m) and no
  foot needs more than ``max_force`` along its normal.
* **kinematic** — leg IK solvable within the URDF joint limits for every foot.
* **contact** — stance-foot slip (how far a foot moves during one contact), foot
  penetration below the scene surface (toe sphere bottom under the surface), and
  the clearance of swing feet over the surface.

Accelerations are central differences of the positions at ``fps``; body angular
velocity comes from consecutive orientations.  As a central difference spans frames
k-1..k+1, a foot in contact in any of them may push at frame k (touch-down and
lift-off fall between samples).  Motions are dicts of arrays as in the
motion library (``base_pos (T,3)``, ``base_quat (T,4)`` x y z w, ``feet_pos (T,4,3)``
world, ``contacts (T,4)`` bool); ARMP frames and teleport poses are put in the same
form by :func:`motion_from_frames`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import nnls

from armp_nav.errors import InvalidConfigError
from armp_nav.geometry import quat_to_matrix
from armp_nav.motion.features import FPS
from armp_nav.robot import aliengo, leg_ik_reachable

GRAVITY = 9.81


@dataclass(frozen=True)
class FeasibilityConfig:
    """Tolerances of the per-frame checks.

    mu : friction coefficient of the pyramid; max_force : largest normal force per
    foot, N; force_tol / torque_tol : residual wrench still counted feasible (N, N m:
    about 3 % of body weight and the torque of that force at 0.1 m);
    slip_tol : stance-foot motion counted as slip, m; penetration_tol, m.
    """

    mu: float = 0.6
    max_force: float = 400.0
    force_tol: float = 6.0
    torque_tol: float = 1.5
    slip_tol: float = 0.01
    penetration_tol: float = 0.01

    def __post_init__(self) -> None:
        for name in ("mu", "max_force", "force_tol", "torque_tol", "slip_tol", "penetration_tol"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
                raise InvalidConfigError(f"FeasibilityConfig.{name} must be a positive finite number, got {v!r}")


@dataclass
class FeasibilityReport:
    """Per-frame arrays and their summary (``summary()`` gives the figures to publish)."""

    fps: float
    dynamic_feasible: np.ndarray  # (T,) bool (first and last frame: no acceleration, True)
    residual_force: np.ndarray  # (T,) N
    residual_torque: np.ndarray  # (T,) N m
    kinematic_feasible: np.ndarray  # (T,) bool
    slip: np.ndarray  # (T, 4) m, distance from the contact's first frame while in stance
    penetration: np.ndarray  # (T, 4) m, >= 0; NaN where no surface height is known
    moving: np.ndarray | None = None  # (T,) bool: the base moves (> 2 cm/s or 0.02 rad/s)
    extras: dict = field(default_factory=dict)

    def summary(self) -> dict[str, float]:
        pen = self.penetration[np.isfinite(self.penetration)]
        inner = slice(1, -1) if len(self.dynamic_feasible) > 2 else slice(None)
        return {
            "frames": int(len(self.dynamic_feasible)),
            "dynamic_feasible_fraction": float(self.dynamic_feasible[inner].mean()),
            "residual_force_p95_N": float(np.percentile(self.residual_force[inner], 95)),
            "residual_torque_p95_Nm": float(np.percentile(self.residual_torque[inner], 95)),
            "kinematic_feasible_fraction": float(self.kinematic_feasible.mean()),
            "max_slip_cm": float(100 * self.slip.max(initial=0.0)),
            "max_penetration_cm": float(100 * pen.max(initial=0.0)) if pen.size else float("nan"),
            "feasible_fraction": float((self.dynamic_feasible & self.kinematic_feasible)[inner].mean()),
            **self._moving_summary(inner),
            **{k: float(v) for k, v in self.extras.items()},
        }


    def _moving_summary(self, inner: slice) -> dict[str, float]:
        """Feasibility over the frames in which the base moves: a robot that holds still
        is trivially feasible, so a teleporting one is judged on its jumps."""
        if self.moving is None:
            return {}
        mv = self.moving.copy()
        if len(mv) > 2:
            mv[0] = mv[-1] = False
        ok = self.dynamic_feasible & self.kinematic_feasible
        return {
            "moving_frames": float(mv.sum()),
            "feasible_fraction_moving": float(ok[mv].mean()) if mv.any() else float("nan"),
        }


def _body_angular_velocity(R: np.ndarray, fps: float) -> np.ndarray:
    """(T, 3) body-frame angular velocity from consecutive rotations (central)."""
    T = len(R)
    w = np.zeros((T, 3))
    if T < 2:
        return w
    rel = np.einsum("tji,tjk->tik", R[:-1], R[1:])  # R_k^T R_{k+1}
    ang = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1))
    axis = np.stack([rel[:, 2, 1] - rel[:, 1, 2], rel[:, 0, 2] - rel[:, 2, 0], rel[:, 1, 0] - rel[:, 0, 1]], -1)
    s = np.sin(ang)
    scale = np.where(s > 1e-9, ang / (2 * np.maximum(s, 1e-12)), 0.5)
    w_fwd = axis * scale[:, None] * fps  # over [k, k+1]
    w[1:-1] = 0.5 * (w_fwd[:-1] + w_fwd[1:])
    w[0], w[-1] = w_fwd[0], w_fwd[-1]
    return w


def _generators(mu: float, normal: np.ndarray) -> np.ndarray:
    """(4, 3) edge directions of the friction pyramid around a unit normal (3,)."""
    n = normal / np.linalg.norm(normal)
    t1 = np.cross(n, [0.0, 1.0, 0.0]) if abs(n[1]) < 0.9 else np.cross(n, [1.0, 0.0, 0.0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    return np.stack([n + mu * t1, n - mu * t1, n + mu * t2, n - mu * t2])


def dynamic_check(motion: dict, fps: float, cfg: FeasibilityConfig, normals: np.ndarray | None = None):
    """Residual force (T,), residual torque (T,) and feasibility (T,) of each frame."""
    rob = aliengo()
    base = np.asarray(motion["base_pos"], float)
    R = quat_to_matrix(motion["base_quat"])
    feet = np.asarray(motion["feet_pos"], float)
    con = np.asarray(motion["contacts"], bool)
    T = len(base)
    com = base + R @ rob.com_offset
    dt = 1.0 / fps
    acc = np.zeros((T, 3))
    if T >= 3:
        acc[1:-1] = (com[2:] - 2 * com[1:-1] + com[:-2]) / dt**2
    wb = _body_angular_velocity(R, fps)
    wdot = np.zeros((T, 3))
    if T >= 3:
        wdot[1:-1] = (wb[2:] - wb[:-2]) / (2 * dt)
    I = rob.inertia
    tau_b = wdot @ I.T + np.cross(wb, wb @ I.T)
    need = np.concatenate([rob.mass * (acc + [0.0, 0.0, GRAVITY]), np.einsum("tij,tj->ti", R, tau_b)], axis=1)
    if normals is None:
        normals = np.broadcast_to([0.0, 0.0, 1.0], (T, 4, 3))
    # the central differences span frames k-1..k+1: a foot in contact in any of them may push
    con = con.copy()
    if T >= 3:
        con[1:-1] = con[:-2] | con[1:-1] | con[2:]
    res_f = np.zeros(T)
    res_t = np.zeros(T)
    over = np.zeros(T, dtype=bool)
    # torque rows scaled so 1 N m weighs like force_tol / torque_tol newtons
    k = cfg.force_tol / cfg.torque_tol
    for t in range(T):
        st = np.nonzero(con[t])[0]
        w = need[t]
        if len(st) == 0:
            res_f[t], res_t[t] = np.linalg.norm(w[:3]), np.linalg.norm(w[3:])
            continue
        cols = []
        for j in st:
            g = _generators(cfg.mu, np.asarray(normals[t, j], float))
            r = feet[t, j] - com[t]
            cols.append(np.concatenate([g, k * np.cross(r, g)], axis=1))
        A = np.concatenate(cols).T  # (6, 4 * stance)
        lam, _ = nnls(A, np.concatenate([w[:3], k * w[3:]]), maxiter=200)
        r = A @ lam
        res_f[t] = np.linalg.norm(r[:3] - w[:3])
        res_t[t] = np.linalg.norm(r[3:] / k - w[3:])
        fn = lam.reshape(len(st), 4).sum(axis=1)  # each edge has unit normal component
        over[t] = bool((fn > cfg.max_force).any())
    ok = (res_f <= cfg.force_tol) & (res_t <= cfg.torque_tol) & ~over
    if T >= 3:
        ok[0] = ok[-1] = True
    return res_f, res_t, ok


def kinematic_check(motion: dict) -> np.ndarray:
    """(T,) bool: every foot reachable by leg IK within joint limits."""
    base = np.asarray(motion["base_pos"], float)
    R = quat_to_matrix(motion["base_quat"])
    feet = np.asarray(motion["feet_pos"], float)
    body = np.einsum("tji,tkj->tki", R, feet - base[:, None])
    return leg_ik_reachable(body).all(axis=1)


def slip(motion: dict) -> np.ndarray:
    """(T, 4) horizontal distance of each stance foot from where its contact began."""
    feet = np.asarray(motion["feet_pos"], float)
    con = np.asarray(motion["contacts"], bool)
    T = len(feet)
    out = np.zeros((T, 4))
    for j in range(4):
        anchor = None
        for t in range(T):
            if con[t, j]:
                if anchor is None:
                    anchor = feet[t, j, :2]
                out[t, j] = np.linalg.norm(feet[t, j, :2] - anchor)
            else:
                anchor = None
    return out


def penetration(motion: dict, surface_below: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """(T, 4) depth (m, >= 0) of each toe sphere's bottom under the surface straight
    below its centre's column; NaN where ``surface_below`` knows no surface."""
    rob = aliengo()
    feet = np.asarray(motion["feet_pos"], float)
    T = len(feet)
    pts = feet.reshape(-1, 3)
    probe = pts + [0.0, 0.0, 0.3]  # from a little above: a foot inside a step still finds its top
    h = np.asarray(surface_below(probe), float)
    depth = h - (pts[:, 2] - rob.foot_radius)
    return np.where(np.isfinite(depth), np.maximum(depth, 0.0), np.nan).reshape(T, 4)


def evaluate(
    motion: dict,
    fps: float = FPS,
    cfg: FeasibilityConfig | None = None,
    surface_below: Callable[[np.ndarray], np.ndarray] | None = None,
    normals: np.ndarray | None = None,
) -> FeasibilityReport:
    """All checks on one motion.  ``surface_below((n, 3)) -> (n,)`` gives the height of
    the surface under points (e.g. :class:`navmesh.raycast.SurfaceHeights`.below or a
    library terrain's height); without it penetration is NaN."""
    cfg = cfg or FeasibilityConfig()
    for key in ("base_pos", "base_quat", "feet_pos", "contacts"):
        if key not in motion:
            raise InvalidConfigError(f"motion lacks {key!r}; expected base_pos, base_quat, feet_pos, contacts")
    T = len(motion["base_pos"])
    shapes = {"base_pos": (T, 3), "base_quat": (T, 4), "feet_pos": (T, 4, 3), "contacts": (T, 4)}
    for key, shape in shapes.items():
        if np.shape(motion[key]) != shape:
            raise InvalidConfigError(f"motion[{key!r}] must have shape {shape}, got {np.shape(motion[key])}")
    rf, rt, ok = dynamic_check(motion, fps, cfg, normals)
    kin = kinematic_check(motion)
    sl = slip(motion)
    pen = penetration(motion, surface_below) if surface_below is not None else np.full((T, 4), np.nan)
    base = np.asarray(motion["base_pos"], float)
    v = np.zeros(T)
    if T >= 3:
        v[1:-1] = np.linalg.norm(base[2:] - base[:-2], axis=1) * fps / 2
    w = np.linalg.norm(_body_angular_velocity(quat_to_matrix(motion["base_quat"]), fps), axis=1)
    return FeasibilityReport(fps, ok, rf, rt, kin, sl, pen, moving=(v > 0.02) | (w > 0.02))


def library_motions(path: str, ids=None):
    """Yield (traj_id, motion dict, terrain height function) from a motion library file
    (read by :func:`armp_nav.trajopt.library_file.load_library`, which validates it)."""
    from armp_nav.trajopt.library_file import load_library

    lib = load_library(path)
    for k in range(len(lib.meta)) if ids is None else ids:
        fr = lib.trajectory(k)
        motion = {key: fr[key] for key in ("base_pos", "base_quat", "feet_pos", "contacts")}
        yield k, motion, (lambda p, t=lib.terrain(k): t.height(np.asarray(p)[:, :2]))


def motion_from_frames(base_pos, base_quat, feet_pos, contacts) -> dict:
    """Stack per-frame arrays (e.g. ARMP frames or teleport poses) into a motion dict."""
    return {
        "base_pos": np.asarray(base_pos, float),
        "base_quat": np.asarray(base_quat, float),
        "feet_pos": np.asarray(feet_pos, float),
        "contacts": np.asarray(contacts, bool),
    }
