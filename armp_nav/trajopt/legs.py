"""Leg geometry against the jump box: the thigh joint, knee and toe of each leg from the feet
and base pose (closed-form IK), the URDF collision shapes as conservative capsules, and the
signed distance of those capsules to an axis-aligned box.

Shapes (pybullet_data ``aliengo.urdf``, read from the XML):

* thigh (``*_upper``): a 0.25 x 0.0374 x 0.043 m box from the thigh joint to the knee; here a
  capsule on the thigh-joint -> knee segment whose radius is the half diagonal of the box's
  cross-section (2.85 cm), so the capsule contains the box;
* calf (``*_lower``): a 0.25 x 0.0208 x 0.016 m box, knee -> toe; capsule radius 1.31 cm;
* hip (``*_hip``): a cylinder (radius 4.6 cm, 4.18 cm long along y) centred on the thigh
  joint; here the sphere around it (radius 5.05 cm);
* toe: the 2.65 cm sphere.

Knee from the feet (Aliengo: thigh and calf both 0.25 m, knee bending backward, q2 < 0): the
hip roll q0 puts the thigh joint ``T = hip + Rx(q0) (0, s l1, 0)`` and the leg plane's normal
``n = Rx(q0) y``; with ``d = F - T`` (in that plane), ``|d| = L``, the knee sits at
``T + a d/L + h (n x d)/L``, ``a = (l2^2 - l3^2 + L^2) / 2L``, ``h = sqrt(l2^2 - a^2)`` -- the
same point as :func:`armp_nav.robot.leg_fk` of :func:`armp_nav.robot.leg_ik`, written without
inverse trigonometry so that casadi can differentiate it (:func:`ca_leg_points`).

Signed distance of a point to the box: ``|max(q, 0)| + min(max_i q_i, 0)`` with
``q = |p - centre| - half``; of a capsule: the minimum along its segment (sampled finely,
:func:`capsule_box_distance`) less its radius. The NLP (:mod:`armp_nav.trajopt.srbd`) uses a
smooth, *conservative* under-estimate on sample points instead (:func:`ca_box_clearance`).
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from armp_nav.robot import aliengo, urdf_path

SEGMENTS = ("thigh", "calf")
LEG_CLEARANCE_MARGIN = 0.02  # m beyond the shapes' radii


@dataclass(frozen=True)
class LegShapes:
    thigh_radius: float
    calf_radius: float
    hip_radius: float
    toe_radius: float


@functools.lru_cache(maxsize=1)
def leg_shapes() -> LegShapes:
    """Conservative capsule / sphere radii of the URDF's leg collision shapes (see module doc)."""
    root = ET.parse(urdf_path()).getroot()
    links = {lk.get("name"): lk for lk in root.findall("link")}

    def half_diag(link: str) -> float:
        size = [float(v) for v in links[link].find("collision/geometry/box").get("size").split()]
        return float(0.5 * np.hypot(size[1], size[2]))  # the box's long side (size[0]) is the segment

    cyl = links["FR_hip"].find("collision/geometry/cylinder")
    hip_r = float(np.hypot(float(cyl.get("radius")), 0.5 * float(cyl.get("length"))))
    toe = float(links["FR_toe"].find("collision/geometry/sphere").get("radius"))
    return LegShapes(half_diag("FR_upper"), half_diag("FR_lower"), hip_r, toe)


def leg_points(feet_body: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(..., 4, 3) toe centres, body frame -> (thigh joint, knee, toe), each (..., 4, 3), body
    frame, by the closed form in the module docstring (feet must be IK-reachable)."""
    rob = aliengo()
    F = np.asarray(feet_body, dtype=float)
    p = F - rob.hip_offsets
    py, pz = p[..., 1], p[..., 2]
    l1, l2, l3 = rob.hip_length, rob.thigh_length, rob.calf_length
    r2 = py**2 + pz**2
    w = np.sqrt(np.maximum(r2 - l1**2, 0.0))
    s = rob.side_sign
    # thigh-joint direction u in the y-z plane: |u| = 1, p_yz . u = l1, on the leg's side
    uy = (l1 * py - s * w * pz) / r2
    uz = (l1 * pz + s * w * py) / r2
    zero = np.zeros_like(uy)
    T = rob.hip_offsets + l1 * np.stack([zero, uy, uz], -1)
    n = s[..., None] * np.stack([zero, uy, uz], -1)  # leg-plane normal Rx(q0) y
    d = F - T
    L = np.linalg.norm(d, axis=-1, keepdims=True)
    a = (l2**2 - l3**2 + L**2) / (2 * L)
    h = np.sqrt(np.maximum(l2**2 - a**2, 0.0))
    K = T + a * d / L + h * np.cross(n, d) / L
    return T, K, F


def box_sdf(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(..., 3) points -> (...,) signed distance to the box [lo, hi] (negative inside)."""
    c = 0.5 * (np.asarray(lo, float) + np.asarray(hi, float))
    half = 0.5 * (np.asarray(hi, float) - np.asarray(lo, float))
    q = np.abs(np.asarray(p, float) - c) - half
    return np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(-1), 0.0)


def capsule_box_distance(a: np.ndarray, b: np.ndarray, radius: float, lo, hi, samples: int = 101) -> np.ndarray:
    """(..., 3) segment ends -> (...,) signed distance of the capsule (a, b, radius) to the box:
    the (convex) point distance minimised over ``samples`` points along the segment (at 2.5 mm
    spacing on a 0.25 m leg segment the error is below 0.1 mm), less the radius."""
    t = np.linspace(0.0, 1.0, samples)
    a = np.asarray(a, float)[..., None, :]
    b = np.asarray(b, float)[..., None, :]
    pts = a + t[:, None] * (b - a)
    return box_sdf(pts, lo, hi).min(-1) - radius


def obstacle_box(terrain, y_half: float = 50.0, floor: float = -1.0) -> tuple[np.ndarray, np.ndarray] | None:
    """(lo, hi) of a box terrain's obstacle (unbounded in y, down into the ground), None for
    other terrains."""
    if terrain.kind != "box":
        return None
    x0, x1 = terrain.edges
    top = float(terrain.rises[0]) + terrain.slope[0] * 0.5 * (x0 + x1)
    return np.array([x0, -y_half, floor]), np.array([x1, y_half, top])


def leg_clearances(base: np.ndarray, R: np.ndarray, feet: np.ndarray, lo, hi) -> dict[str, np.ndarray]:
    """Per frame and leg, the signed clearance (m) of each shape to the box [lo, hi]:
    {"thigh", "calf", "hip", "toe"} -> (T, 4). base (T, 3), R (T, 3, 3), feet (T, 4, 3) world."""
    shp = leg_shapes()
    body = np.einsum("tji,tkj->tki", R, feet - base[:, None])
    T, K, F = leg_points(body)

    def world(x):
        return base[:, None] + np.einsum("tij,tkj->tki", R, x)

    Tw, Kw, Fw = world(T), world(K), world(F)
    return {"thigh": capsule_box_distance(Tw, Kw, shp.thigh_radius, lo, hi),
            "calf": capsule_box_distance(Kw, Fw, shp.calf_radius, lo, hi),
            "hip": box_sdf(Tw, lo, hi) - shp.hip_radius,
            "toe": box_sdf(Fw, lo, hi) - shp.toe_radius}


# ----------------------------------------------------------------------------- casadi

def ca_leg_points(ca, d_hip, j: int):
    """casadi twin of :func:`leg_points` for leg ``j``: ``d_hip`` = toe - hip offset (3,), body
    frame. Returns (T, K) body frame (3,) each, the thigh joint and the knee."""
    rob = aliengo()
    l1, l2, l3 = rob.hip_length, rob.thigh_length, rob.calf_length
    s = float(rob.side_sign[j])
    hip = ca.DM(rob.hip_offsets[j])
    py, pz = d_hip[1], d_hip[2]
    r2 = py**2 + pz**2
    w = ca.sqrt(ca.fmax(r2 - l1**2, 1e-8))
    uy = (l1 * py - s * w * pz) / r2
    uz = (l1 * pz + s * w * py) / r2
    u = ca.vertcat(0, uy, uz)
    T = hip + l1 * u
    n = s * u
    d = d_hip + hip - T
    L = ca.sqrt(ca.sumsqr(d))
    a = (l2**2 - l3**2 + L**2) / (2 * L)
    h = ca.sqrt(ca.fmax(l2**2 - a**2, 1e-8))
    K = T + a * d / L + h * ca.cross(n, d) / L
    return T, K


def ca_box_clearance(ca, p, x0, x1, top, beta: float):
    """Smooth conservative clearance of a world point ``p`` to the box x in [x0, x1], z <= top
    (unbounded in y): the log-sum-exp of the three face distances less ``log(3)/beta``, which
    never exceeds ``max(x0 - x, z - top, x - x1)``, itself a lower bound of the Euclidean
    distance outside the box."""
    a = ca.vertcat(x0 - p[0], p[2] - top, p[0] - x1)
    m = ca.mmax(a)
    return m + ca.log(ca.sum1(ca.exp(beta * (a - m)))) / beta - np.log(3.0) / beta


# ----------------------------------------------------------------------------- library report

JUMP_PHASES = ("take-off", "flight 1 (front legs over)", "straddle (mid stance)", "flight 2 (hind legs over)",
               "landing")


def jump_phase_labels(contacts: np.ndarray, is_jump: np.ndarray) -> np.ndarray:
    """(T,) str: the jump phase of each frame (from the contact runs inside the jump frames),
    "approach" before the jump and "after" it."""
    T = contacts.shape[0]
    lab = np.full(T, "approach", dtype=object)
    idx = np.flatnonzero(is_jump)
    if not idx.size:
        return lab
    lab[idx[-1] + 1:] = "after"
    down = contacts[idx].all(1)
    run = np.r_[0, np.cumsum(down[1:] != down[:-1])]  # 0 stance, 1 flight, 2 stance, 3 flight, 4 stance
    for i, k in enumerate(idx):
        lab[k] = JUMP_PHASES[min(int(run[i]), len(JUMP_PHASES) - 1)]
    return lab


def library_leg_report(path: str, kinds: tuple[str, ...] = ("jump",), pybullet_check: bool = True) -> dict:
    """Per box trajectory of the library at ``path``: the worst clearance of each shape (thigh,
    calf, hip, toe; analytic capsules, see the module docstring) to the box and where (frame,
    phase, leg); with ``pybullet_check`` also the URDF posed by IK in pybullet at that frame
    (:class:`armp_nav.collision.CollisionChecker`, the box as a mesh), its smallest clearance
    over trunk/hips/thighs/calves and over the toes, minimised over the frames whose base is
    within 1.2 m of the box's centre (posed by ``CollisionChecker.pose``, trunk link frame at the base)."""
    from armp_nav.robot import LEG_NAMES, leg_ik
    from armp_nav.trajopt.check import quat_to_matrix
    from armp_nav.trajopt.gaits import GAIT_NAMES
    from armp_nav.trajopt.library import load_library

    lib = load_library(path)
    jump_idx = list(lib.arrays["gait_names"]).index("jump") if "jump" in lib.arrays["gait_names"] \
        else GAIT_NAMES.index("jump")
    rows = []
    for i, m in enumerate(lib.meta):
        if m["kind"] not in kinds or m["terrain"]["kind"] != "box":
            continue
        fr = lib.trajectory(i)
        terrain = lib.terrain(i)
        lo, hi = obstacle_box(terrain)
        R = quat_to_matrix(fr["base_quat"])
        cl = leg_clearances(fr["base_pos"], R, fr["feet_pos"], lo, hi)
        phase = jump_phase_labels(fr["contacts"], fr["gait"] == jump_idx)
        row = dict(traj_id=i, mirrored=bool(m.get("mirrored")), x_box=float(lo[0]))
        for shape, c in cl.items():
            if shape == "toe":  # stance toes stand on the ground next to the box by design
                c = np.where(fr["contacts"], np.inf, c)
            t, j = np.unravel_index(np.argmin(c), c.shape)
            row[shape] = dict(clearance_cm=float(100 * c[t, j]), frame=int(t), phase=str(phase[t]),
                              leg=LEG_NAMES[j])
        legs = np.minimum(cl["thigh"], cl["calf"])
        t = int(np.unravel_index(np.argmin(legs), legs.shape)[0])
        row["worst_leg_frame"] = t
        if pybullet_check:
            import trimesh

            from armp_nav.collision import CollisionChecker

            checker = CollisionChecker(trimesh.creation.box(bounds=np.array([[lo[0], -2.0, 0.0],
                                                                             [hi[0], 2.0, hi[2]]])))
            near = np.flatnonzero(np.abs(fr["base_pos"][:, 0] - 0.5 * (lo[0] + hi[0])) < 1.2)
            body = np.einsum("tji,tkj->tki", R, fr["feet_pos"] - fr["base_pos"][:, None])
            best = dict(body_cm=np.inf, body_link="", body_frame=-1, toe_cm=np.inf, swing_toe_cm=np.inf)
            for t in near:
                checker.pose(fr["base_pos"][t], fr["base_quat"][t], leg_ik(body[t]))
                b_cl, b_link = checker.clearance(max_distance=0.5, toes=False)
                t_cl, _ = checker.clearance(max_distance=0.5, body=False)
                if 100 * b_cl < best["body_cm"]:
                    best.update(body_cm=100 * b_cl, body_link=b_link, body_frame=int(t), body_phase=str(phase[t]))
                best["toe_cm"] = min(best["toe_cm"], 100 * t_cl)
                if not fr["contacts"][t].all():
                    best["swing_toe_cm"] = min(best["swing_toe_cm"], 100 * t_cl)
            checker.close()
            best["frames"] = int(near.size)
            row["pybullet"] = best
        rows.append(row)
    return dict(library=path, trajectories=rows)


def main(argv=None) -> int:
    import argparse
    import json

    ap = argparse.ArgumentParser(description="leg/toe clearance of a library's box trajectories")
    ap.add_argument("library")
    ap.add_argument("--kinds", nargs="+", default=["jump"])
    ap.add_argument("--json", default=None, help="write the full report here")
    ap.add_argument("--no-pybullet", action="store_true")
    a = ap.parse_args(argv)
    rep = library_leg_report(a.library, tuple(a.kinds), pybullet_check=not a.no_pybullet)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rep, f, indent=1)
    print("| traj | mirrored | thigh cm (phase, leg) | calf cm (phase, leg) | hip cm | swing toe cm (phase, leg) "
          "| pybullet: trunk/hips/thighs/calves cm (link, phase) | pybullet: toes cm (swing) |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rep["trajectories"]:
        def f(s):
            return f"{r[s]['clearance_cm']:.1f} ({r[s]['phase']}, {r[s]['leg']})"
        pb = r.get("pybullet")
        pbs = (f"{pb['body_cm']:.1f} ({pb['body_link']}, {pb.get('body_phase', '')}) | {pb['toe_cm']:.1f} "
               f"({pb['swing_toe_cm']:.1f})") if pb else "- | -"
        print(f"| {r['traj_id']} | {r['mirrored']} | {f('thigh')} | {f('calf')} | {r['hip']['clearance_cm']:.1f} "
              f"| {f('toe')} | {pbs} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
