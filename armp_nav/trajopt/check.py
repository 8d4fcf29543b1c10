"""Independent numpy re-check of optimized motion at 30 fps.

It reads only the library's frame arrays (base pose as a quaternion, velocities,
feet, forces, contacts) and the terrain, rebuilds rotations from the quaternions
itself and evaluates, per frame:

* dynamics residuals: ``M (c[k+1] - 2 c[k] + c[k-1]) / dt^2 - (sum f[k] - M g)``
  (N) and ``I (w[k+1] - w[k]) / dt + w[k] x I w[k] - R[k]^T sum (p - c) x f`` (N m),
  with c = base + R com_offset and w the body-frame angular velocity;
* orientation consistency: angle of ``R[k]^T R[k+1]`` against ``|w[k+1]| dt``;
* friction pyramid in the terrain frame, pushing-only and bounded normal force,
  zero force in swing;
* kinematic box around the nominal body-frame foot, and leg IK reachability;
* stance slip (motion of a foot during one contact run);
* terrain contact: stance toes at ``height + foot_radius``, swing toes not below;
* on a box terrain (the jump box), the whole robot's clearance to the box: thighs, calves
  (capsules around the URDF's boxes), hips (spheres around their cylinders), the trunk (its
  collision box, surface sampled at 2.5 cm at most) and swing toes, by the exact signed distance
  of :mod:`armp_nav.trajopt.legs` (not the NLP's smooth under-estimate).

A :class:`CheckReport` lists each measure's worst value and which limits failed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from armp_nav.geometry import quat_to_matrix
from armp_nav.robot import aliengo, leg_ik_reachable
from armp_nav.trajopt.legs import box_sdf, leg_clearances, obstacle_box
from armp_nav.trajopt.terrain import Terrain

GRAVITY = 9.81


@dataclass(frozen=True)
class CheckLimits:
    force_residual: float = 1.0  # N
    torque_residual: float = 0.2  # N m
    rotation_mismatch: float = 0.02  # rad per frame
    friction: float = 0.5  # N beyond the pyramid
    box: float = 2e-3  # m beyond the box
    slip: float = 1e-3  # m
    contact: float = 3e-3  # m
    leg_clearance: float | None = None  # m, least clearance of legs and trunk to a box obstacle; None: unchecked
    toe_clearance: float | None = None  # m, least clearance of swing toes to it


@dataclass
class CheckReport:
    ok: bool
    worst: dict[str, float]
    violations: list[str] = field(default_factory=list)


def check_motion(frames: dict[str, np.ndarray], terrain: Terrain, *, fps: float, mu: float,
                 max_force: float, foot_box: np.ndarray,
                 limits: CheckLimits | None = None) -> CheckReport:
    """Re-check one trajectory's frames (keys as in the library file, (T, ...) arrays)."""
    lim = limits or CheckLimits()
    rob = aliengo()
    dt = 1.0 / fps
    R = quat_to_matrix(frames["base_quat"])
    base = np.asarray(frames["base_pos"], dtype=float)
    feet = np.asarray(frames["feet_pos"], dtype=float)
    f = np.asarray(frames["feet_force"], dtype=float)
    con = np.asarray(frames["contacts"], dtype=bool)
    w_b = np.einsum("tji,tj->ti", R, np.asarray(frames["base_angvel"], dtype=float))
    com = base + R @ rob.com_offset
    M, I = rob.mass, rob.inertia
    worst: dict[str, float] = {}
    bad: list[str] = []

    def record(name: str, value: float, limit: float) -> None:
        worst[name] = float(value)
        if not value <= limit:
            bad.append(f"{name} {value:.4g} > {limit:.4g}")

    T = base.shape[0]
    if T >= 3:
        acc = (com[2:] - 2 * com[1:-1] + com[:-2]) / dt**2
        res_f = M * acc - (f[1:-1].sum(1) - np.array([0, 0, M * GRAVITY]))
        record("force_residual", np.abs(res_f).max(), lim.force_residual)
    if T >= 2:
        tau_w = np.cross(feet[:-1] - com[:-1, None], f[:-1]).sum(1)
        tau_b = np.einsum("tji,tj->ti", R[:-1], tau_w)
        wdot = (w_b[1:] - w_b[:-1]) / dt
        res_t = wdot @ I.T + np.cross(w_b[:-1], w_b[:-1] @ I.T) - tau_b
        record("torque_residual", np.abs(res_t).max(), lim.torque_residual)
        rel = np.einsum("tji,tjk->tik", R[:-1], R[1:])
        ang = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1))
        record("rotation_mismatch", np.abs(ang - np.linalg.norm(w_b[1:], axis=1) * dt).max(),
               lim.rotation_mismatch)
    frame = terrain.normal_frame()
    fn, ft1, ft2 = (f @ frame[i] for i in range(3))
    fric = np.maximum(np.abs(ft1) - mu * fn, np.abs(ft2) - mu * fn)
    fric = np.maximum(fric, -fn)
    fric = np.maximum(fric, fn - max_force)
    fric_st = np.where(con, fric, np.linalg.norm(f, axis=-1))
    record("friction", fric_st.max(initial=0.0), lim.friction)
    body = np.einsum("tji,tkj->tki", R, feet - base[:, None])
    over = np.abs(body - rob.nominal_feet) - np.asarray(foot_box)
    record("box", over.max(), lim.box)
    unreachable = int((~leg_ik_reachable(body)).sum())
    worst["ik_unreachable"] = float(unreachable)
    if unreachable:
        bad.append(f"ik_unreachable {unreachable} foot frames")
    slip = 0.0
    for j in range(4):
        c = con[:, j]
        k = 0
        while k < T:
            if c[k]:
                e = k
                while e < T and c[e]:
                    e += 1
                run = feet[k:e, j]
                slip = max(slip, float(np.linalg.norm(run - run[0], axis=-1).max()))
                k = e
            else:
                k += 1
    record("slip", slip, lim.slip)
    gap = feet[..., 2] - (terrain.height(feet[..., :2]) + rob.foot_radius)
    contact_err = np.where(con, np.abs(gap), np.maximum(-gap, 0.0))
    record("contact", contact_err.max(), lim.contact)
    if lim.leg_clearance is not None or lim.toe_clearance is not None:
        _check_legs(worst, bad, base, R, feet, con, terrain, lim)
    return CheckReport(ok=not bad, worst=worst, violations=bad)


def _trunk_surface(spacing: float = 0.025) -> np.ndarray:
    """(n, 3) points on the trunk collision box's surface, body frame, at most ``spacing`` apart."""
    size = np.asarray(aliengo().trunk_size, dtype=float)
    axes = [np.linspace(-0.5, 0.5, int(np.ceil(s / spacing)) + 1) * s for s in size]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    return g[np.any(np.isclose(np.abs(g), 0.5 * size), axis=1)]


def _check_legs(worst, bad, base, R, feet, con, terrain: Terrain, lim: CheckLimits) -> None:
    box = obstacle_box(terrain)
    if box is None:
        return
    lo, hi = box
    cl = leg_clearances(base, R, feet, lo, hi)
    trunk = base[:, None] + np.einsum("tij,kj->tki", R, _trunk_surface())
    legs = min(float(cl["thigh"].min()), float(cl["calf"].min()), float(cl["hip"].min()),
               float(box_sdf(trunk, lo, hi).min()))
    toes = float(np.where(con, np.inf, cl["toe"]).min(initial=np.inf))
    for name, value, limit in (("leg_clearance", legs, lim.leg_clearance), ("toe_clearance", toes, lim.toe_clearance)):
        if limit is None:
            continue
        worst[name] = value
        if not value >= limit:
            bad.append(f"{name} {value:.4g} < {limit:.4g}")
