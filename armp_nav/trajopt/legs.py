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
