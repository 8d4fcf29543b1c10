"""The named groups of arrays and scalars the compiled planner step works on.

Every kernel takes a few of these groups instead of dozens of positional arrays. They
are ``NamedTuple`` s: Python code reads their fields by name, and so does compiled
code. Across the Python -> numba boundary they travel as plain tuples (:func:`args`),
because numba types a plain tuple in C but a named one in Python, at every call (about
4x the call cost); each entry kernel rebuilds the named groups first thing.

Frames: world is z up, x forward, m, rad, s (DESIGN.md); "body" is the trunk's frame.
Sizes: n robots, F = 6 future samples, K = 12 trajectory samples (6 past, 6 future),
L = 3 lateral terrain samples, H = 35 history frames, G = 9 ground samples, P = 21
forward probes (0 for a model without them), n_in / n_out the network's widths.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from armp_nav.motion.features import INPUT, OUTPUT


class RobotState(NamedTuple):
    """The network's own state of each robot (world frame; what the next input is made of)."""

    origin: np.ndarray  # (n, 3) the local frame's origin: base xy and the frame's ground height
    yaw: np.ndarray  # (n,) rad, the local frame's heading
    anchor: np.ndarray  # (n, 3) the base's last navigable point; targets are held on the navmesh from it
    base_pos: np.ndarray  # (n, 3) trunk origin
    base_rot: np.ndarray  # (n, 3, 3) trunk rotation, body -> world
    base_vel: np.ndarray  # (n, 3) m/s
    base_angvel: np.ndarray  # (n, 3) rad/s
    feet_pos: np.ndarray  # (n, 4, 3) toe centres, legs FR, FL, RR, RL
    feet_vel: np.ndarray  # (n, 4, 3) m/s
    contacts: np.ndarray  # (n, 4) float, the network's contact outputs clipped to [0, 1]


class TrajectoryWindow(NamedTuple):
    """The trajectory around now (world xy): the network's predicted future and the history."""

    pred_pos: np.ndarray  # (n, F, 2) predicted positions at the future samples
    pred_dir: np.ndarray  # (n, F, 2) predicted unit headings
    pred_vel: np.ndarray  # (n, F, 2) m/s predicted velocities
    hist_xy: np.ndarray  # (n, H, 2) ring buffer of the local frame's origin, frame k in slot k % H
    hist_yaw: np.ndarray  # (n, H) rad, its heading
    hist_vel: np.ndarray  # (n, H, 2) m/s, the base's planar velocity


class DisplayState(NamedTuple):
    """The displayed frame (what ``planner.Frame`` shows), world frame."""

    feet: np.ndarray  # (n, 4, 3) toe centres: stance feet locked and on the terrain
    contacts: np.ndarray  # (n, 4) bool, feet shown in stance
    base: np.ndarray  # (n, 3) trunk origin, raised by ``lift``
    quat: np.ndarray  # (n, 4) trunk orientation (x, y, z, w)
    joints: np.ndarray  # (n, 12) rad, leg IK (FR, FL, RR, RL x hip, thigh, knee)
    lift: np.ndarray  # (n,) m the trunk is shown above the network's (stairs)
    reach_guarded: np.ndarray  # (n, 4) bool, feet the reach guard moved in this frame
    locked: np.ndarray  # (n, 4) bool, stance feet held where they were in the previous frame


class GuardState(NamedTuple):
    """The guard's counts (``planner.GUARD_KINDS`` order)."""

    counts: np.ndarray  # (7, n) int64 events of each kind since reset
    events: np.ndarray  # (n,) int64 events in this frame
    streak: np.ndarray  # (n,) int64 consecutive frames with a severe (nan / step / height / tilt) event
    recover: np.ndarray  # (n,) bool, robots to be stood up again (``ARMPConfig.recover_after``)


class Clearance(NamedTuple):
    """The target constraint's cache of each anchor's distance to the navmesh boundary."""

    clear: np.ndarray  # (n,) m clearance at clear_at (-inf: not known)
    clear_at: np.ndarray  # (n, 2) world xy where it was measured


class PlannerState(NamedTuple):
    """Everything a step reads and updates in place, by group."""

    robots: RobotState
    window: TrajectoryWindow
    display: DisplayState
    guard: GuardState
    clearance: Clearance


class Targets(NamedTuple):
    """The command's target at the F future samples (world), before the navmesh."""

    pos: np.ndarray  # (n, F, 2) xy
    yaw: np.ndarray  # (n, F) rad
    vel: np.ndarray  # (n, F, 2) m/s


class StepInputs(NamedTuple):
    """What the first kernel makes for the network (scratch, rewritten every step)."""

    target: np.ndarray  # (n, F, 2) world xy, the target held on the navmesh
    pos: np.ndarray  # (n, K, 2) world xy, the blended trajectory at the K samples (past from the history)
    dirs: np.ndarray  # (n, K, 2) unit headings
    vel: np.ndarray  # (n, K, 2) m/s
    pts: np.ndarray  # (n, K, L, 2) world xy of the terrain samples across each sample's heading
    terrain: np.ndarray  # (n, K, L) world z of the terrain there
    X: np.ndarray  # (n, n_in) the network input, local frame (``features.INPUT`` layout)
    probes: np.ndarray  # (n, P) world z of the forward probes (NaN before the first step)


class StepLayout(NamedTuple):
    """The feature layout and sample geometry of the step (constants of the model)."""

    in_off: np.ndarray  # (13,) int64 start column of each input block (:func:`input_offsets`), -1: absent
    out_off: np.ndarray  # (11,) int64 start column of each output block (:func:`output_offsets`)
    lateral: np.ndarray  # (L,) m across the heading of the terrain samples (features.TERRAIN_LATERAL)
    ground_samples: np.ndarray  # (G,) m along the heading averaged into the ground (features.GROUND_SAMPLES)
    centre: int  # the ground sample under the base
    probe: np.ndarray  # (P,) m ahead of the base of the forward probes
    dz: float  # s between future samples (finite-difference velocities)


class StepConfig(NamedTuple):
    """``ARMPConfig`` as the kernels read it (per-frame limits, m and rad per frame)."""

    blend_w: np.ndarray  # (3, F) blend weights z^sigma of position, direction, velocity
    slide: bool  # the navmesh constraint slides (else stops) at the boundary
    margin: float  # m, the constraint's clearance margin (``_Ground.CLEARANCE_MARGIN``)
    snap_r: float  # m, terrain samples off the navmesh take the nearest navigable height this close
    ray_above: float  # m above the trunk where the feet's rays to the scene surface start
    max_step: float  # m, largest frame motion accepted from the network
    max_dyaw: float  # rad, largest frame turn accepted
    contact_threshold: float
    foot_lock: bool
    lock_release: float  # m
    h_lo: float  # m, allowed base height above the frame's ground
    h_hi: float
    cos_tilt: float  # cosine of the largest trunk tilt
    restep_lift: float  # m
    min_clear: float  # m, the trunk's least height above its highest stance foot's ground
    lift_rate: float  # m per frame
    folded: float  # of thigh + calf: the closest a stance foot may come to its hip
    recover_after: int  # severe frames in a row that re-stand a robot (0: never)
    toes: bool  # toe clearance against the scene surface


class LegModel(NamedTuple):
    """The Aliengo's legs for IK (body frame, legs FR, FL, RR, RL)."""

    hip: np.ndarray  # (4, 3) m hip positions
    l1: float  # m hip (abduction) link
    l2: float  # m thigh
    l3: float  # m calf
    side: np.ndarray  # (4,) +1 left, -1 right
    lo: np.ndarray  # (12,) rad joint lower limits
    hi: np.ndarray  # (12,) rad joint upper limits
    nominal: np.ndarray  # (4, 3) m nominal stance feet
    foot_radius: float  # m


class NavView(NamedTuple):
    """The navmesh as the kernels query it (dummies of the same types and ``has_nav``
    False without one)."""

    has_nav: bool
    kd: tuple  # the spans' lookup: ox, oy, cs, nx, ny, col_start, zs, snap distances (navmesh kernels)
    obstacles: tuple  # the boundary-edge index for obstacle distances (navmesh kernels)
    links: tuple  # the spans' links across cell edges (try_step)
    has_boundary: bool
    agent_height: float  # m
    max_r: float  # m, largest clearance searched


class SurfaceView(NamedTuple):
    """The scene surface under the feet (``navmesh.raycast.SurfaceHeights``' buckets)."""

    has_surf: bool
    buckets: tuple  # x0, y0, size, nx, ny, start, triangle ids, triangles (m, 3, 3), normals (m, 3)


class NextFrame(NamedTuple):
    """The second kernel's scratch: the next frame before it is committed."""

    big: np.ndarray  # (n,) bool, the frame-jump guard cut the network's delta
    new_xy: np.ndarray  # (n, 2) world xy of the next local frame
    new_yaw: np.ndarray  # (n,) rad
    new_ground: np.ndarray  # (n,) world z of its ground
    lock: np.ndarray  # (n, 4) bool, stance feet held
    restep: np.ndarray  # (n, 4) bool, stance feet shown as a quick re-step
    shown: np.ndarray  # (n, 4) bool, feet shown in stance
    disp_xy: np.ndarray  # (n, 4, 2) world xy of the displayed feet before the guards
    qxy: np.ndarray  # (n, G + 4, 2) world xy of the ground queries: G ground samples, then the feet
    qz: np.ndarray  # (n, G + 4) world z they are looked up near
    qplane: np.ndarray  # (n, G + 4) world z of the plane without a navmesh
    out_h: np.ndarray  # (n,) bool, height guard
    tilt: np.ndarray  # (n,) bool, tilt guard
    ok: np.ndarray  # (n, 4) bool, the network's foot is within reach
    hit: np.ndarray  # (n,) bool, some foot was not
    feet: np.ndarray  # (n, 4, 3) world, the displayed feet
    fg: np.ndarray  # (n, 4) world z of the terrain under them
    moved: np.ndarray  # (n, 4) bool, the reach guard moved the foot off its queried xy
    dok: np.ndarray  # (n, 4) bool, the displayed foot is within reach
    anchor_new: np.ndarray  # (n, 3) world, the next anchor
    centre_ok: np.ndarray  # (n,) bool, the navmesh is under the next base
    snapped: np.ndarray  # (n,) bool, the next anchor was snapped onto the navmesh


def args(group) -> tuple:
    """A group (nested groups included) as the plain tuples the entry kernels take."""
    return tuple(args(v) if isinstance(v, tuple) and hasattr(v, "_fields") else v for v in group)


_IN_NAMES = ("root_height", "root_vel", "root_rot6d", "root_angvel", "feet_pos", "feet_vel", "contacts",
             "traj_pos", "traj_dir", "traj_vel", "traj_speed", "traj_terrain", "probe_terrain")
_IN_OPTIONAL = ("probe_terrain",)  # absent from INPUT_V1 (offset -1)
_OUT_NAMES = ("root_height", "root_vel", "root_rot6d", "root_angvel", "feet_pos", "feet_vel", "contacts",
              "delta", "future_pos", "future_dir", "future_vel")


def input_offsets(layout=INPUT) -> np.ndarray:
    """Start column of each ``_IN_NAMES`` block in ``layout`` (checked to be all of it;
    -1 for an optional block it lacks)."""
    names = [b.name for b in layout.blocks]
    need = [n for n in _IN_NAMES if n not in _IN_OPTIONAL]
    if any(n not in _IN_NAMES for n in names) or any(n not in names for n in need):  # pragma: no cover
        raise RuntimeError(f"planner kernels know blocks {_IN_NAMES}, the layout is {layout.describe()}")
    return np.array([layout.slices[n].start if n in layout else -1 for n in _IN_NAMES], dtype=np.int64)


def output_offsets() -> np.ndarray:
    """Start column of each ``_OUT_NAMES`` block in ``OUTPUT``."""
    if sorted(_OUT_NAMES) != sorted(b.name for b in OUTPUT.blocks):  # pragma: no cover - layout guard
        raise RuntimeError(f"planner kernels know blocks {_OUT_NAMES}, the layout is {OUTPUT.describe()}")
    return np.array([OUTPUT.slices[n].start for n in _OUT_NAMES], dtype=np.int64)


@njit(cache=True)
def planner_state(t):
    """The :class:`PlannerState` of its plain tuples (:func:`args`), inside compiled code."""
    return PlannerState(RobotState(*t[0]), TrajectoryWindow(*t[1]), DisplayState(*t[2]), GuardState(*t[3]),
                        Clearance(*t[4]))
