"""The run-time ARMP planner: command -> target on the navmesh -> blend -> network -> IK.

    planner = armp_nav.ARMP.load()                       # the shipped model
    planner.reset(position=(x, y, z), yaw=0.0, navmesh=nm)
    frame = planner.step(armp_nav.VelocityCommand(0.3, 0.0, 0.0))   # one 30 Hz frame

``reset`` with ``position (n, 3)`` and ``yaw (n,)`` steps n robots in one forward
pass; ``step`` then takes one command for all, a list of n, or n velocity commands
as one array (``VelocityCommands(v (n, 3))``: no per-robot objects, the same frames),
and the frame's arrays gain a leading n. One step:

1. the command's target trajectory (:mod:`.commands`) at the 6 future samples -- timed
   to the library's mean jump where the forward probes see a box like the library's
   (:mod:`.jump`, ``ARMPConfig.jump``) -- held on the navmesh from the base's last
   navigable point by ``try_step`` (slide) or ``try_step_no_sliding`` (stop);
2. blended with the network's previous prediction (:mod:`.blending`);
3. features in the local frame (:mod:`.features` layout; terrain heights from the
   navmesh under every sample and at the forward probes), the network, the next local
   frame from its delta;
4. world state; the network is fed its own (guarded) state back, as PFNN / MANN do;
5. the guard: non-finite outputs, frame jumps, base height out of range, excessive
   tilt and feet out of the legs' reach are pulled back and counted (``frame.guard``);
6. the displayed frame: stance feet locked in place (released, and then visible as
   not ``locked``, only if the network's foot drifts ``lock_release`` away) and put on
   the terrain (the navmesh, or the scene's real surface with ``reset(scene=...)``),
   swing feet kept above it (with the scene surface, landing toes moved off risers and
   box faces beside them and swing toes lifted over edges, ``ARMPConfig.toe_clearance``);
   on stairs the trunk is raised (rate-limited) to stay
   ``min_stance_clearance`` above its highest stance foot and the remaining height
   difference is taken up by the leg IK -> 12 joint angles within the URDF limits.

Without a navmesh (``navmesh=None``) the ground is the flat plane under the start
and nothing constrains the target.

Steps 1-3 and 4-6 each run as one compiled kernel (:mod:`._kernels`, numba:
``pre_step`` and ``post_step``) over the planner's state, held in named groups of
arrays (:mod:`._kernels.groups`: ``RobotState``, ``TrajectoryWindow``, ``DisplayState``,
``GuardState``, ``Clearance``; the network input ``StepInputs``; the navmesh as
``NavView``), the navmesh and scene-surface queries included (the navmesh's own
kernels); the network between them is the compiled float32 MANN for up to
``ARMPConfig.compiled_max_batch`` robots and torch for larger batches.
``tests/test_motion_kernels.py`` replays fixed scenarios against frames the numpy
implementation of this step recorded.

A ``PathCommand`` is followed from the robot's progress along it (arc length, searched
``ARMPConfig.path_search`` m ahead each frame); each query reads only the points near
that progress, so a step costs the same for a path of 4 or 4,000 points.
``Frame.path_unreachable`` says when a path's end cannot be reached on the navmesh.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from navmesh import kernels as nmk

from armp_nav.errors import InvalidCommandError, InvalidConfigError, InvalidStartError
from armp_nav.geometry import matrix_to_quat
from armp_nav.motion import _kernels as _k
from armp_nav.motion import frames as fr
from armp_nav.motion.blending import BlendSigmas, blend_weight
from armp_nav.motion.commands import (
    HORIZON, HeadingCommand, PathCommand, VelocityCommand, VelocityCommands, as_commands, heading_targets,
    path_targets,
)
from armp_nav.motion.jump import MIN_RISE, JumpTemplate, plan_jumps
from armp_nav.motion.validate import check_optional, check_reset
from armp_nav.motion.features import (
    DT, FUTURE_OFFSETS, FUTURE_Z, GROUND_SAMPLES, N_PAST, OUTPUT, PROBE_AHEAD, SAMPLE_OFFSETS, SMOOTH_FRAMES, STATE,
    TERRAIN_LATERAL, heading_vec, input_layout,
)
from armp_nav.robot import aliengo, leg_ik, leg_ik_reachable

DATA_DIR = Path(__file__).resolve().parent.parent / "data"
SHIPPED_MODEL = DATA_DIR / "armp_model.safetensors"
GUARD_KINDS = ("nan", "step", "height", "tilt", "reach", "recover", "restep")
_SEVERE = ("nan", "step", "height", "tilt")  # kinds whose streak triggers a recovery
_HIST = int(-SAMPLE_OFFSETS[0]) + SMOOTH_FRAMES // 2 + 1  # frames of history kept (35)
_NF = len(FUTURE_OFFSETS)
_RAY_ABOVE = 0.3  # feet rays start this far above the trunk (a trunk may sit below the next tread)
_FB_FRAMES = 15  # velocity feedback averages this many frames
_CENTRE = int(np.argmin(np.abs(GROUND_SAMPLES)))  # the ground sample under the base
_SNAP_GROUND = 0.3  # m: terrain samples off the navmesh take the height of its nearest point this close
_FOLDED = 0.45  # of thigh + calf: the closest a stance foot may come to its hip when the trunk is lowered
_SLOT_OFFSETS = SAMPLE_OFFSETS[:N_PAST]  # history slots of the past samples (+ frame count, mod _HIST)
_SMOOTH_OFFSETS = SAMPLE_OFFSETS[:N_PAST, None] + np.arange(-(SMOOTH_FRAMES // 2), SMOOTH_FRAMES // 2 + 1)
_NO_NAV = tuple(nmk.SpanArrays.empty())  # stand-ins of the navmesh kernel views (as plain tuples)
_NO_SURF = tuple(nmk.SurfaceArrays.empty())
_DZ = float(FUTURE_Z[1] - FUTURE_Z[0])  # s between future samples (finite-difference velocities)
_NO_OBST = tuple(nmk.ObstacleArrays.empty())
_NO_LINKS = tuple(nmk.LinkArrays.empty())
_CLEARANCE_SEARCH = 2.0  # m: NavMesh.distance_to_closest_obstacle's default max_search_radius
_FUTURE_T = FUTURE_OFFSETS * DT  # s: the future samples' times in the command's target (its frames 1..F)
_OUT_OFF = _k.output_offsets()
PATH_END_TOLERANCE = 0.1  # m: a PathCommand's end counts as reached on the navmesh this close (Frame.path_unreachable)


#: torch's CPU matmuls (MKL) take other paths for a batch of 1 or 2 rows, whose last bits
#: differ from the same rows' in a larger batch; batches are padded to this many rows, so
#: a robot's network output never depends on which other robots share its batch
#: (``tests/test_multiscene.py`` checks the property on every batch size it uses)
MIN_TORCH_ROWS = 3


def torch_forward(model, X: np.ndarray) -> np.ndarray:
    """The torch ``model`` on ``X (B, n_in)`` (float64 or float32; cast to float32 as
    ``X.astype(np.float32)``) -> (B, n_out) float64, padded to :data:`MIN_TORCH_ROWS` rows."""
    import torch

    m = X.shape[0]
    if m >= MIN_TORCH_ROWS and X.dtype == np.float32 and X.flags.c_contiguous:
        x = X
    else:
        x = np.empty((max(m, MIN_TORCH_ROWS), X.shape[1]), np.float32)
        x[:m] = X
        x[m:] = 0.0
    with torch.inference_mode():
        y = model(torch.from_numpy(x)).numpy()
    return y[:m].astype(np.float64)


def _straight_speed(cmd) -> float:
    """The speed at which ``cmd`` walks straight on (NaN: it turns or sidesteps, or is a
    HeadingCommand): what a jump is timed with (``ARMPConfig.jump``)."""
    if isinstance(cmd, VelocityCommand):
        return cmd.vx if abs(cmd.vy) <= 0.1 and abs(cmd.yaw_rate) <= 0.3 else np.nan
    return cmd.speed if isinstance(cmd, PathCommand) else np.nan


@dataclass(frozen=True)
class ARMPConfig:
    """Run-time settings of the planner (defaults in one place).

    sigmas : blending responsiveness (position, direction, velocity).
    constraint : "slide" or "stop" at the navmesh boundary.
    contact_threshold : network contact output above which a foot is in stance.
    foot_lock : keep stance feet fixed in the world (no skating) in the displayed frame.
    lock_release : a locked foot is let go when the network's foot is this far (m) from it.
    height_range : allowed base height above the frame's ground, m (guard).
    max_tilt_deg : allowed trunk tilt from upright (guard).
    min_stance_clearance : the displayed trunk is kept at least this far (m) above the ground
        of its highest stance foot (stairs: the IK height compensation; the network's own
        trunk height is left alone); the lift changes by at most ``max_lift_rate`` m/s.
    max_speed, max_yaw_rate : largest frame motion (m/s, rad/s) accepted from the network (guard).
    compiled_max_batch : batches of up to this many robots run the compiled float32 network
        (numba, ``_kernels.NumbaMANN``), larger ones the torch model (which is faster from 2
        rows on with this BLAS).
    path_search : m of path ahead of the current progress searched for the nearest point (> 0).
    velocity_feedback : gain on a velocity command's tracking error added to its target
        (0: the paper's open-loop target).
    restep_lift : a stance foot the network carries ``lock_release`` away is shown lifted this
        high (m) for that frame and set down where the network has it (a quick re-step,
        guard kind "restep"), rather than dragged along the ground.
    recover_after : a robot whose network output needed a nan / step / height / tilt
        correction in this many consecutive frames has left the training distribution
        for good: it is stood up again, still, at its last navigable point and heading
        (guard kind "recover"; a visible reset, counted, never silent). 0 disables.
    jump : when the forward probes see a box like the library's ahead of a robot walking
        straight at it (a VelocityCommand with |vy| <= 0.1 m/s and |yaw_rate| <= 0.3
        rad/s, or a PathCommand), time its target to the library's mean jump (the
        model's ``manifest["jump"]``, :mod:`armp_nav.motion.jump`) so that the network
        takes the jump instead of climbing the box like a stair. Needs a model with the
        probes and the template (else off). ``Frame.jumping`` says which robots are in one.
    toe_clearance : with a scene surface (``reset(scene=...)``), a landing or swinging
        foot whose toe sphere would reach into a riser or box face beside it is moved
        away from it, a swing foot lifted over its edge (``_kernels.clear_toes``).
    """

    sigmas: BlendSigmas = field(default_factory=BlendSigmas)
    constraint: str = "slide"
    contact_threshold: float = 0.5
    foot_lock: bool = True
    lock_release: float = 0.08
    height_range: tuple[float, float] = (0.22, 0.55)
    max_tilt_deg: float = 35.0
    max_speed: float = 2.0
    min_stance_clearance: float = 0.28
    max_lift_rate: float = 0.6
    max_yaw_rate: float = 4.0
    compiled_max_batch: int = 1
    path_search: float = 1.0
    velocity_feedback: float = 0.0
    recover_after: int = 15
    restep_lift: float = 0.03
    jump: bool = True
    toe_clearance: bool = True

    def __post_init__(self) -> None:
        for name in ("jump", "toe_clearance"):
            if not isinstance(getattr(self, name), bool):
                raise InvalidConfigError(f"ARMPConfig.{name} must be True or False, got {getattr(self, name)!r}")
        if self.constraint not in ("slide", "stop"):
            raise InvalidConfigError(f"ARMPConfig.constraint must be 'slide' or 'stop', got {self.constraint!r}")
        if not (isinstance(self.restep_lift, (int, float)) and 0.0 <= self.restep_lift <= 0.2):
            raise InvalidConfigError(f"ARMPConfig.restep_lift must be in [0, 0.2] m, got {self.restep_lift!r}")
        if not 0 < self.contact_threshold < 1:
            raise InvalidConfigError(f"ARMPConfig.contact_threshold must be in (0, 1), got {self.contact_threshold}")
        lo, hi = self.height_range
        if not 0 < lo < hi:
            raise InvalidConfigError(f"ARMPConfig.height_range must be (lo, hi) with 0 < lo < hi, got {self.height_range}")
        if not 0 < self.max_tilt_deg < 90:
            raise InvalidConfigError(f"ARMPConfig.max_tilt_deg must be in (0, 90), got {self.max_tilt_deg}")
        if not 0.0 <= self.velocity_feedback <= 2.0:
            raise InvalidConfigError(f"ARMPConfig.velocity_feedback must be in [0, 2], got {self.velocity_feedback}")
        if not (self.max_speed > 0 and self.max_yaw_rate > 0):
            raise InvalidConfigError("ARMPConfig.max_speed and max_yaw_rate must be > 0, "
                                     f"got {self.max_speed}, {self.max_yaw_rate}")
        if isinstance(self.recover_after, bool) or not isinstance(self.recover_after, (int, np.integer)) \
                or self.recover_after < 0:
            raise InvalidConfigError(f"ARMPConfig.recover_after must be an int >= 0 (0: never), got {self.recover_after!r}")
        if isinstance(self.compiled_max_batch, bool) or not isinstance(self.compiled_max_batch, (int, np.integer)) \
                or self.compiled_max_batch < 0:
            raise InvalidConfigError("ARMPConfig.compiled_max_batch must be an int >= 0 (0: always torch), "
                                     f"got {self.compiled_max_batch!r}")
        if not (isinstance(self.path_search, (int, float)) and np.isfinite(self.path_search) and self.path_search > 0):
            raise InvalidConfigError(f"ARMPConfig.path_search must be a finite number > 0 (m), got {self.path_search!r}")
        if not isinstance(self.sigmas, BlendSigmas):
            raise InvalidConfigError(f"ARMPConfig.sigmas must be a BlendSigmas, got {type(self.sigmas).__name__}")


@dataclass
class Frame:
    """One 30 Hz motion frame (arrays gain a leading n for a batch).

    base_pos (3,) world trunk origin; base_quat (4,) (x, y, z, w); base_vel (3,),
    base_angvel (3,) world; feet_pos (4, 3) world toe centres; contacts (4,) bool;
    joint_angles (12,) rad (FR, FL, RR, RL x hip, thigh, knee); t s since reset;
    trajectory (6, 2) the blended future the network saw, world xy; target (6, 2) the
    command's target after the navmesh constraint, world xy; guard {kind: events
    since reset}; guard_events events in this frame; reach_guarded (4,) bool the feet
    the reach guard moved in this frame (they may leave the ground or slip); locked (4,)
    bool the stance feet held exactly where they were in the previous frame (a stance foot
    in both frames that is not locked slipped: the network's foot drifted more than
    ``ARMPConfig.lock_release`` from it); jumping bool whether the robot's target follows
    the library's jump (``ARMPConfig.jump``); path_unreachable bool whether the robot follows
    a PathCommand it cannot follow to its end on the navmesh -- the end is off the navmesh,
    on a floor the path does not reach or behind a wall (``ARMP._check_paths``, once per
    command when a robot first steps with it): following it then stops short of the end.
    """

    t: float
    base_pos: np.ndarray
    base_quat: np.ndarray
    base_vel: np.ndarray
    base_angvel: np.ndarray
    feet_pos: np.ndarray
    contacts: np.ndarray
    joint_angles: np.ndarray
    trajectory: np.ndarray
    target: np.ndarray
    guard: dict
    guard_events: np.ndarray | int
    reach_guarded: np.ndarray
    locked: np.ndarray
    jumping: np.ndarray | bool = False
    path_unreachable: np.ndarray | bool = False


def _mean_ground(h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ground samples (n, G) -> (mean of the known ones (n,), NaN if none; centre known (n,))."""
    ok = np.isfinite(h)
    cnt = ok.sum(1)
    ground = np.where(cnt > 0, np.where(ok, h, 0.0).sum(1) / np.maximum(cnt, 1), np.nan)
    return ground, ok[:, _CENTRE]


class _Ground:
    """Heights from a navmesh (or a flat plane without one) and the scene surface, and the
    same as the compiled step queries them: ``nav`` (a ``NavView``), ``surf`` (a
    ``SurfaceView``) and the target constraint's clearance cache ``clearance`` (see
    ``_kernels.constrain``, which keeps ``CLEARANCE_MARGIN`` to the boundary)."""

    CLEARANCE_MARGIN = 0.08

    def __init__(self, navmesh, z0: np.ndarray, surface=None):
        self.nm = navmesh
        self.z0 = z0
        self.surface = surface
        # the same queries as the compiled step takes them (see _kernels.post_step)
        view = navmesh.kernel_view if navmesh is not None else None  # navmesh.kernels.NavMeshArrays
        self.kd = tuple(view.spans) if view is not None else _NO_NAV
        self.agent_height = view.agent_height if view is not None else 1.0
        self.has_boundary = view is not None and view.has_boundary
        self.buckets = tuple(surface.kernel_view) if surface is not None else _NO_SURF
        obstacles = tuple(view.obstacles) if view is not None else _NO_OBST
        links = tuple(view.links) if view is not None else _NO_LINKS
        self.nav = _k.NavView(navmesh is not None, self.kd, obstacles, links, self.has_boundary, self.agent_height,
                              _CLEARANCE_SEARCH)
        self.surf = _k.SurfaceView(surface is not None, self.buckets)
        n = len(z0)
        self.clearance = _k.Clearance(np.full(n, -np.inf), np.zeros((n, 2)))  # the constraint's cache

    def heights(self, xy: np.ndarray, zq: np.ndarray, plane: np.ndarray | None = None) -> np.ndarray:
        """(m, 2) world xy, (m,) query heights -> (m,) surface height, NaN off the navmesh.
        Without a navmesh the surface is the plane under each point's robot: ``plane (m,)``
        (the robots' ground heights), or ``zq`` where the query is made at that ground."""
        if self.nm is None:
            src = zq if plane is None else plane
            return np.broadcast_to(src, xy.shape[:1]).astype(float).copy()
        return self.nm.height_at(np.column_stack([xy, zq]))

    def off_mesh(self, xy: np.ndarray, zq: np.ndarray, h: np.ndarray, radius: float = 0.5,
                 fallback: np.ndarray | None = None) -> np.ndarray:
        """Fill heights ``h (m,)`` that are NaN (points off the navmesh, e.g. feet in the
        margin the bake erodes next to walls and stair sides) with the height of the
        navigable point nearest ``(xy, zq)`` within ``radius``, else with ``fallback``
        (default ``zq``)."""
        bad = ~np.isfinite(h)
        fallback = zq if fallback is None else fallback
        if not bad.any():
            return h
        h = h.copy()
        if self.nm is not None:
            snap = self.nm.snap_point(np.column_stack([xy[bad], zq[bad]]), max_search_radius=radius)
            h[bad] = snap[:, 2]
        return np.where(np.isfinite(h), h, fallback)

    def feet(self, xy: np.ndarray, ray_z: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Scene surface under feet ``xy (m, 2)`` (rays down from ``ray_z (m,)``) where a
        scene is given and hit; else the navmesh heights ``h (m,)``."""
        if self.surface is None:
            return h
        z = self.surface.below(np.column_stack([xy, ray_z]), max_distance=1.0)
        return np.where(np.isfinite(z), z, h)


class ARMP:
    """Autoregressive motion planner over a trained :class:`~armp_nav.motion.model.MANN`."""

    def __init__(self, model, manifest: dict | None = None, config: ARMPConfig | None = None):
        check_optional("config", config, ARMPConfig)
        self.model = model.eval()
        try:
            self.input_layout = input_layout(model.cfg.n_in)
        except ValueError as exc:
            from armp_nav.errors import FeatureLayoutError

            raise FeatureLayoutError(f"model: {exc}") from None
        probe = PROBE_AHEAD.copy() if "probe_terrain" in self.input_layout else np.zeros(0)
        self._layout = _k.StepLayout(_k.input_offsets(self.input_layout), _OUT_OFF, TERRAIN_LATERAL.astype(float),
                                     GROUND_SAMPLES.astype(float), _CENTRE, probe, _DZ)
        self.manifest = manifest or {}
        self.config = config or ARMPConfig()
        jt = self.manifest.get("jump")
        self.jump_template = (JumpTemplate.from_dict(jt) if jt and self.config.jump and len(probe)
                              else None)
        if self.jump_template is not None:
            tpl = self.jump_template
            self._jump_limits = tpl.box_limits()
            self._jump_timing = (tpl.first, tpl.last, tpl.takeoff_m, tpl.run_up_m)
        self._np_net = _k.NumbaMANN(model)  # small batches; larger ones run the torch model
        self.robot = r = aliengo()
        f = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
        self._legs = _k.LegModel(f(r.hip_offsets), float(r.hip_length), float(r.thigh_length), float(r.calf_length),
                                 f(r.side_sign), f(r.joint_lower), f(r.joint_upper), f(r.nominal_feet),
                                 float(r.foot_radius))
        self._step_cfg = (None, None)  # (the ARMPConfig, its StepConfig): see _step_config
        self._n = 0

    # ------------------------------------------------------------------ construction
    @classmethod
    def load(cls, path: str | os.PathLike | None = None, config: ARMPConfig | None = None, *,
             trust_pickle: bool = False) -> "ARMP":
        """Planner from a model file (None: the shipped model in ``armp_nav/data/``), read
        without running code (:func:`~armp_nav.motion.model.load_model`; ``trust_pickle``:
        also unpickle an old ``torch.save`` file, which can run code — see there)."""
        from armp_nav.motion.model import load_model

        check_optional("config", config, ARMPConfig)
        model, manifest = load_model(SHIPPED_MODEL if path is None else path, trust_pickle=trust_pickle)
        return cls(model, manifest, config)

    @property
    def batch_size(self) -> int:
        return self._n

    def reset(self, position=(0.0, 0.0, 0.0), yaw=0.0, navmesh=None, scene=None, index=None) -> Frame:
        """Stand the robot(s) at ``position`` ((3,) or (n, 3) world, on the ground) facing
        ``yaw`` ((,) or (n,) rad). Raises :class:`InvalidStartError` for non-finite or
        misshapen input or a start off ``navmesh``. Returns the standing frame.

        scene : optional scene geometry (a mesh path, a trimesh, or a
        :class:`navmesh.raycast.SurfaceHeights`; anything else raises InvalidStartError):
        feet are then put on the real surface under them (a vertical ray from 0.3 m
        above the trunk) instead of the navmesh's, which is eroded by the agent radius
        next to walls and stair sides. The network's terrain view stays the navmesh's.

        index : re-stand only these robots of the current batch (``position (k, 3)``,
        ``yaw (k,)``) on the navmesh and scene already given; the others keep walking
        (a vector env's autoreset). Their guard counts restart from zero; ``t`` does not."""
        check_reset(position, yaw, navmesh, scene, index)
        partial = index is not None
        if partial:
            if self._n == 0:
                raise InvalidStartError("reset(index=...) needs a full reset(position=..., ...) first")
            if navmesh is not None or scene is not None:
                raise InvalidStartError("reset(index=...) keeps the navmesh and scene; pass them to a full reset")
            try:
                idx = np.array(index, dtype=np.int64).reshape(-1)
            except (TypeError, ValueError) as exc:
                raise InvalidStartError(f"index must be robot indices (ints), got {index!r}") from exc
            if idx.size == 0 or idx.min() < 0 or idx.max() >= self._n or len(np.unique(idx)) != idx.size:
                raise InvalidStartError(f"index must hold distinct robot indices in [0, {self._n}), got {idx.tolist()}")
        try:
            p = np.array(position, dtype=float)
            y = np.array(yaw, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidStartError(f"position must be (3,) or (n, 3) numbers and yaw numbers: {exc}") from exc
        single = p.ndim == 1
        p = p.reshape(1, -1) if single else p
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 1:
            raise InvalidStartError(f"position must have shape (3,) or (n, 3), got {np.shape(position)}")
        n = p.shape[0]
        if partial and n != idx.size:
            raise InvalidStartError(f"reset(index=...) got {idx.size} indices and {n} positions; give one per index")
        y = np.broadcast_to(y, (n,)).copy() if y.ndim == 0 or y.shape == (n,) else None
        if y is None:
            raise InvalidStartError(f"yaw must be a number or shape ({n},), got {np.shape(yaw)}")
        if not (np.isfinite(p).all() and np.isfinite(y).all()):
            raise InvalidStartError("position / yaw hold NaN or inf; expected finite world coordinates")
        nm = self._ground.nm if partial else navmesh
        if nm is not None:
            h = nm.height_at(p)
            off = np.nonzero(~np.isfinite(h))[0]
            if off.size:
                i = int(off[0])
                raise InvalidStartError(f"start {p[i].round(3).tolist()} (robot {i}) is off the navmesh "
                                        f"(no navigable surface within 0.5 m); snap it with navmesh.snap_point")
            p = np.column_stack([p[:, :2], h])
        if partial:
            for k in GUARD_KINDS:
                self._guard[k][idx] = 0
            self._guards.streak[idx] = 0
            self._jump_t0[idx] = np.nan
            self._jump_on[idx] = False
            self._inputs.probes[idx] = np.nan
            self._display.joints[idx] = self._stand(idx, p, y)
            return self._frame(self._display.joints.copy(), np.zeros(self._n, dtype=np.int64), self._last_traj,
                               self._last_target)
        self._single = single
        self._n = n
        self._ground = _Ground(navmesh, p[:, 2].copy(), self._surface(scene))
        self.t = 0.0
        K, L, P = len(SAMPLE_OFFSETS), len(TERRAIN_LATERAL), len(self._layout.probe)
        # every array the compiled step reads and updates in place, by group (_kernels.groups)
        self._robots = _k.RobotState(
            origin=np.zeros((n, 3)), yaw=np.zeros(n), anchor=np.zeros((n, 3)), base_pos=np.zeros((n, 3)),
            base_rot=np.zeros((n, 3, 3)), base_vel=np.zeros((n, 3)), base_angvel=np.zeros((n, 3)),
            feet_pos=np.zeros((n, 4, 3)), feet_vel=np.zeros((n, 4, 3)), contacts=np.ones((n, 4)))
        self._window = _k.TrajectoryWindow(
            pred_pos=np.zeros((n, _NF, 2)), pred_dir=np.zeros((n, _NF, 2)), pred_vel=np.zeros((n, _NF, 2)),
            hist_xy=np.zeros((n, _HIST, 2)), hist_yaw=np.zeros((n, _HIST)), hist_vel=np.zeros((n, _HIST, 2)))
        self._display = _k.DisplayState(
            feet=np.zeros((n, 4, 3)), contacts=np.ones((n, 4), dtype=bool), base=np.zeros((n, 3)),
            quat=np.zeros((n, 4)), joints=np.zeros((n, 12)), lift=np.zeros(n),
            reach_guarded=np.zeros((n, 4), dtype=bool), locked=np.zeros((n, 4), dtype=bool))
        self._guards = _k.GuardState(counts=np.zeros((len(GUARD_KINDS), n), dtype=np.int64),
                                     events=np.zeros(n, dtype=np.int64), streak=np.zeros(n, dtype=np.int64),
                                     recover=np.zeros(n, dtype=bool))
        self._guard = {k: self._guards.counts[j] for j, k in enumerate(GUARD_KINDS)}  # views by kind
        self._state = _k.PlannerState(self._robots, self._window, self._display, self._guards,
                                      self._ground.clearance)
        self._inputs = _k.StepInputs(
            target=np.empty((n, _NF, 2)), pos=np.empty((n, K, 2)), dirs=np.empty((n, K, 2)), vel=np.empty((n, K, 2)),
            pts=np.empty((n, K, L, 2)), terrain=np.empty((n, K, L)), X=np.empty((n, self.input_layout.size)),
            probes=np.full((n, P), np.nan))
        self._count = 0  # frames since reset; slot of frame k is k % _HIST
        self._path_cmd: list = [None] * n
        self._path_s = np.zeros(n)
        self._path_bad = np.zeros(n, dtype=bool)  # its PathCommand's end is unreachable (_check_paths)
        self._on_path = np.zeros(n, dtype=bool)  # following a PathCommand in this frame
        self._jump_t0 = np.full(n, np.nan)  # frame of the (planned) take-off, NaN: none
        self._jump_on = np.zeros(n, dtype=bool)  # committed to it
        # the groups as the entry kernels take them (plain tuples of the same arrays, _kernels.args)
        self._state_args, self._inputs_args = _k.args(self._state), _k.args(self._inputs)
        self._nav_args, self._surf_args = _k.args(self._ground.nav), _k.args(self._ground.surf)
        self._fixed_args = _k.args(self._layout), _k.args(self._legs)
        self._no_bad = np.zeros(n, dtype=bool)
        joints = self._stand(np.arange(n), p, y)
        self._display.joints[:] = joints
        tgt = self._window.pred_pos.copy()
        self._last_traj, self._last_target = tgt, tgt
        return self._frame(joints, np.zeros(n, dtype=np.int64), tgt, tgt)

    def _spawn(self) -> "ARMP":
        """A planner with no robots sharing this one's model, compiled network and constants
        (:class:`~armp_nav.motion.multiscene.MultiSceneARMP` keeps one per scene)."""
        import copy

        other = copy.copy(self)
        other._n = 0
        other.__dict__.pop("_surfaces", None)
        return other

    def _regroup(self, keep: np.ndarray, position: np.ndarray, yaw: np.ndarray) -> None:
        """Keep robots ``keep (k,)`` (in that order, undisturbed) and append robots standing
        at ``position (m, 3)`` (on this planner's navmesh) facing ``yaw (m,)``, as
        ``reset(index=...)`` stands them (guards from zero, no clearance cached).  The
        batch must stay non-empty; the frame count ``t`` goes on."""
        keep = np.asarray(keep, np.int64).reshape(-1)
        m = len(position)
        n = keep.size + m
        if n == 0 or self._n == 0:
            raise InvalidStartError("_regroup needs robots before and after; use reset() for a new batch")
        src = np.concatenate([keep, np.zeros(m, np.int64)])  # new rows: any row, then stood up

        def take(group, axis=0):
            return type(group)(*(np.take(a, src, axis=axis) for a in group))

        self._robots, self._window, self._display = take(self._robots), take(self._window), take(self._display)
        self._guards = _k.GuardState(np.take(self._guards.counts, src, axis=1),
                                     *(np.take(a, src, axis=0) for a in self._guards[1:]))
        self._guard = {k: self._guards.counts[j] for j, k in enumerate(GUARD_KINDS)}
        self._ground.clearance = take(self._ground.clearance)
        self._state = _k.PlannerState(self._robots, self._window, self._display, self._guards,
                                      self._ground.clearance)
        self._inputs = take(self._inputs)
        self._path_cmd = [self._path_cmd[i] for i in keep.tolist()] + [None] * m
        self._path_s, self._path_bad, self._on_path = self._path_s[src], self._path_bad[src], self._on_path[src]
        self._jump_t0, self._jump_on = self._jump_t0[src], self._jump_on[src]
        self._last_traj, self._last_target = self._last_traj[src], self._last_target[src]
        self._n, self._single = n, False
        self._no_bad = np.zeros(n, dtype=bool)
        self._state_args, self._inputs_args = _k.args(self._state), _k.args(self._inputs)
        if m:
            new = np.arange(keep.size, n)
            p = np.asarray(position, float).reshape(m, 3)
            y = np.asarray(yaw, float).reshape(m)
            for k in GUARD_KINDS:
                self._guard[k][new] = 0
            self._guards.events[new] = 0
            self._guards.streak[new] = 0
            self._guards.recover[new] = False
            self._ground.clearance.clear[new] = -np.inf
            self._ground.clearance.clear_at[new] = 0.0
            self._jump_t0[new] = np.nan
            self._jump_on[new] = False
            self._inputs.probes[new] = np.nan
            self._display.joints[new] = self._stand(new, p, y)
            self._last_traj[new] = self._window.pred_pos[new]
            self._last_target[new] = self._window.pred_pos[new]

    def _stand(self, idx: np.ndarray, p: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Put robots ``idx`` standing still at ``p (k, 3)`` (on the ground) facing ``y (k,)``:
        world state, predicted future, history and display; returns their joints (k, 12)."""
        r, k = self.robot, len(idx)
        rb, wn, ds = self._robots, self._window, self._display
        ground, _ = self._ground_ref(p[:, :2], y, p[:, 2])
        ground = np.where(np.isfinite(ground), ground, p[:, 2])
        rb.origin[idx] = np.column_stack([p[:, :2], ground])
        rb.yaw[idx] = y
        rb.anchor[idx] = p
        base = rb.origin[idx] + np.array([0.0, 0.0, r.standing_height + r.foot_radius])
        feet = base[:, None, :] + fr.rot3(np.broadcast_to(r.nominal_feet, (k, 4, 3)), y)
        nav = self._foot_ground(feet[..., :2].reshape(-1, 2), np.repeat(ground, 4)).reshape(k, 4)
        fz = self._ground.feet(feet[..., :2].reshape(-1, 2), np.repeat(base[:, 2] + _RAY_ABOVE, 4),
                               nav.reshape(-1)).reshape(k, 4)
        feet[..., 2] = fz + r.foot_radius
        R = fr.rotz(y)
        body = np.einsum("nji,nkj->nki", R, feet - base[:, None, :])
        ok = leg_ik_reachable(body, r)
        if not ok.all():  # a scene ray hit a surface out of reach (a tread above, a ledge): the navmesh's
            feet[..., 2] = np.where(ok, feet[..., 2], nav + r.foot_radius)
            body = np.einsum("nji,nkj->nki", R, feet - base[:, None, :])
            ok = leg_ik_reachable(body, r)
            if not ok.all():  # still out of reach: toward the nominal stance
                body = self._pull_feet_back(body, ok)
                feet = base[:, None, :] + np.einsum("nij,nkj->nki", R, body)
        rb.base_pos[idx], rb.base_rot[idx] = base, R
        rb.base_vel[idx], rb.base_angvel[idx], rb.feet_vel[idx] = 0.0, 0.0, 0.0
        rb.feet_pos[idx], rb.contacts[idx] = feet, 1.0
        # predicted future: standing still
        wn.pred_pos[idx] = p[:, None, :2]
        wn.pred_dir[idx] = heading_vec(y)[:, None]
        wn.pred_vel[idx] = 0.0
        wn.hist_xy[idx] = p[:, None, :2]
        wn.hist_yaw[idx] = y[:, None]
        wn.hist_vel[idx] = 0.0
        for i in idx:
            self._path_cmd[i] = None
        self._path_s[idx] = 0.0
        self._path_bad[idx] = False
        self._on_path[idx] = False
        ds.reach_guarded[idx] = False
        ds.feet[idx] = feet
        ds.contacts[idx] = True
        ds.locked[idx] = False
        ds.base[idx] = base
        ds.quat[idx] = matrix_to_quat(R)
        ds.lift[idx] = 0.0
        return leg_ik(fr.rot3(feet - base[:, None, :], -y))

    # ------------------------------------------------------------------ helpers
    def _surface(self, scene):
        """The scene surface (:class:`navmesh.raycast.SurfaceHeights`) for ``scene``: a path,
        trimesh or SurfaceHeights (cached per scene object)."""
        from navmesh.raycast import SurfaceHeights

        if scene is None or isinstance(scene, SurfaceHeights):
            return scene
        if hasattr(scene, "below"):
            raise InvalidStartError(f"scene must be a mesh path, a trimesh or a navmesh.raycast.SurfaceHeights, "
                                    f"got {type(scene).__name__}")
        cache = self.__dict__.setdefault("_surfaces", {})
        if id(scene) not in cache:
            cache.clear()
            cache[id(scene)] = (scene, SurfaceHeights(scene))
        return cache[id(scene)][1]

    def _ground_ref(self, xy: np.ndarray, yaw: np.ndarray, zq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(ground_ref (n,), NaN where no sample is known; centre_ok (n,) whether the
        navmesh is under the base itself)."""
        pts = xy[:, None, :] + GROUND_SAMPLES[None, :, None] * heading_vec(yaw)[:, None, :]
        h = self._ground.heights(pts.reshape(-1, 2), np.repeat(zq, len(GROUND_SAMPLES))).reshape(len(xy), -1)
        return _mean_ground(h)

    def _foot_ground(self, xy: np.ndarray, zq: np.ndarray, plane: np.ndarray | None = None) -> np.ndarray:
        """(m,) terrain height under feet at ``xy (m, 2)`` looked up near ``zq``; off the
        navmesh, see :meth:`_Ground.off_mesh`; ``plane`` see :meth:`_Ground.heights`."""
        return self._ground.off_mesh(xy, zq, self._ground.heights(xy, zq, plane))

    def _targets(self, cmds: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World targets at the future samples: pos (n, 6, 2), yaw (n, 6), vel (n, 6, 2)."""
        n = self._n
        xy, yaw = self._robots.origin[:, :2], self._robots.yaw
        pos = np.empty((n, _NF, 2))
        tyaw = np.empty((n, _NF))
        vel = np.empty((n, _NF, 2))
        at = FUTURE_OFFSETS - 1
        first = cmds[0]
        if isinstance(first, VelocityCommand) and all(c is first for c in cmds):
            self._on_path[:] = False
            vx, vy = self._feedback(np.full(n, first.vx), np.full(n, first.vy), slice(None))
            _k.velocity_targets(xy, yaw, vx, vy, np.full(n, first.yaw_rate), _FUTURE_T, pos, tyaw, vel)
            if self.jump_template is not None:
                self._jump_targets(cmds, pos, tyaw, vel)
            return pos, tyaw, vel
        kinds = np.array([0 if isinstance(c, VelocityCommand) else 1 if isinstance(c, HeadingCommand) else 2
                          for c in cmds])
        idx = np.nonzero(kinds == 0)[0]
        if idx.size:
            vx, vy, wz = (np.array([getattr(cmds[i], a) for i in idx]) for a in ("vx", "vy", "yaw_rate"))
            vx, vy = self._feedback(vx, vy, idx)
            p, w, v = np.empty((idx.size, _NF, 2)), np.empty((idx.size, _NF)), np.empty((idx.size, _NF, 2))
            _k.velocity_targets(xy[idx], yaw[idx], vx, vy, wz, _FUTURE_T, p, w, v)
            pos[idx], tyaw[idx], vel[idx] = p, w, v
        idx = np.nonzero(kinds == 1)[0]
        if idx.size:
            p, w, v = heading_targets(xy[idx], yaw[idx], *(np.array([getattr(cmds[i], a) for i in idx])
                                                           for a in ("heading", "speed", "max_turn_rate")))
            pos[idx], tyaw[idx], vel[idx] = p[:, at], w[:, at], v[:, at]
        on_path = kinds == 2
        self._on_path[:] = on_path
        new = [i for i in np.nonzero(on_path)[0] if self._path_cmd[i] is not cmds[i]]
        for i in new:
            c = cmds[i]
            self._path_cmd[i] = c
            self._path_s[i] = c.project(xy[i], 0.0, c.length)
        if new:
            self._check_paths(np.array(new))
        for i in np.nonzero(on_path)[0]:
            c = cmds[i]
            s = self._path_s[i]
            self._path_s[i] = s = max(s, c.project(xy[i], s, s + self.config.path_search))
            p, w, v = path_targets(c, float(yaw[i]), s)
            pos[i], tyaw[i], vel[i] = p[0, at], w[0, at], v[0, at]
        if self.jump_template is not None:
            self._jump_targets(cmds, pos, tyaw, vel)
        return pos, tyaw, vel

    def _velocity_array_targets(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`_targets` for :class:`VelocityCommands` ``v (n, 3)``: its columns go straight
        to the compiled ``velocity_targets`` (the values the n VelocityCommand objects give)."""
        n = self._n
        xy, yaw = self._robots.origin[:, :2], self._robots.yaw
        pos = np.empty((n, _NF, 2))
        tyaw = np.empty((n, _NF))
        vel = np.empty((n, _NF, 2))
        self._on_path[:] = False
        cvx, cvy, wz = (np.ascontiguousarray(v[:, j]) for j in range(3))
        vx, vy = self._feedback(cvx, cvy, slice(None))
        _k.velocity_targets(xy, yaw, vx, vy, wz, _FUTURE_T, pos, tyaw, vel)
        if self.jump_template is not None:
            # _straight_speed, per row: walking straight on at vx, else NaN
            cruise = np.where((np.abs(cvy) <= 0.1) & (np.abs(wz) <= 0.3), cvx, np.nan)
            self._jump_targets(None, pos, tyaw, vel, cruise)
        return pos, tyaw, vel

    def _check_paths(self, idx: np.ndarray) -> None:
        """``Frame.path_unreachable`` of robots ``idx``, which have just taken up a new
        PathCommand (at progress ``_path_s``): its end has no navigable surface within 0.5 m
        of its height (``NavMesh.height_at``), or a walk on the navmesh from the robot's anchor to its
        point on the path and on through the path's later points (``try_step``, sliding)
        stops more than ``PATH_END_TOLERANCE`` (3D) from the navmesh's point under the end:
        the end is on a floor the path does not reach, or behind a wall. Without a navmesh
        nothing is unreachable."""
        nm = self._ground.nm
        if nm is None:
            self._path_bad[idx] = False
            return
        cmds = [self._path_cmd[i] for i in idx]
        end = np.array([c.points[-1] for c in cmds])
        h = nm.height_at(end)
        legs = []
        for i, c in zip(idx, cmds):
            s = float(self._path_s[i])
            legs.append(np.vstack([c.at(np.array([s])), c.points[np.searchsorted(c.cum, s, "right"):, :2]]))
        n_legs = np.array([len(w) for w in legs])
        way = np.zeros((len(idx), n_legs.max(), 3))
        for k, w in enumerate(legs):
            way[k, :len(w), :2] = w
        walk = self._robots.anchor[idx].copy()
        for j in range(way.shape[1]):
            act = n_legs > j
            walk[act] = nm.try_step(walk[act], way[act, j])
        miss = np.linalg.norm(walk - np.column_stack([end[:, :2], h]), axis=1)
        self._path_bad[idx] = ~(np.isfinite(h) & (miss <= PATH_END_TOLERANCE))

    def _jump_targets(self, cmds: list | None, pos: np.ndarray, tyaw: np.ndarray, vel: np.ndarray,
                      cruise: np.ndarray | None = None) -> None:
        """The jump (``ARMPConfig.jump``): robots walking straight at a box the probes see
        get their take-off frame planned from the distance to its edge, their commanded
        speed up to the template's first frame and the template's run-up after it
        (replanned each frame until the template starts, then kept; ``jump.plan_jumps``)
        and, while the template's frames reach into the 1 s horizon, targets at its
        speeds along the heading (VelocityCommand) or the path. ``cmds`` None: every
        robot has a velocity command, ``cruise (n,)`` their straight-on speeds."""
        tpl = self.jump_template
        c = self._count
        t0, on = self._jump_t0, self._jump_on
        if cmds is not None:
            first = cmds[0]
            if all(cmd is first for cmd in cmds):
                cruise = np.full(self._n, _straight_speed(first))
            else:
                cruise = np.array([_straight_speed(cmd) for cmd in cmds])
        if not plan_jumps(self._inputs.probes, PROBE_AHEAD, MIN_RISE, self._jump_limits, cruise, t0, on, c,
                          *self._jump_timing, DT, HORIZON):
            return
        rel = np.arange(1, HORIZON + 1)
        at = FUTURE_OFFSETS - 1
        rb = self._robots
        for i in np.nonzero(np.isfinite(t0) & (t0 + tpl.first - c <= HORIZON))[0]:
            sp = tpl.speeds(c + rel - t0[i], float(cruise[i]))
            cmd = cmds[i] if cmds is not None else None
            if isinstance(cmd, PathCommand):
                p, w, v = path_targets(cmd, float(rb.yaw[i]), float(self._path_s[i]), speeds=sp)
                pos[i], tyaw[i], vel[i] = p[0, at], w[0, at], v[0, at]
            else:
                h = np.array([np.cos(rb.yaw[i]), np.sin(rb.yaw[i])])
                x = np.cumsum(sp) * DT
                pos[i] = rb.origin[i, :2] + x[at, None] * h
                tyaw[i] = rb.yaw[i]
                vel[i] = sp[at, None] * h

    def _feedback(self, vx: np.ndarray, vy: np.ndarray, idx) -> tuple[np.ndarray, np.ndarray]:
        """Commanded local velocity plus ``velocity_feedback`` x its error over the last
        0.5 s (clipped to +-0.15 m/s): the target leads a robot that lags its command."""
        k = self.config.velocity_feedback
        if k == 0.0 or self._count < _FB_FRAMES:
            return vx, vy
        c = self._count
        slots = (c - np.arange(_FB_FRAMES)) % _HIST
        v = fr.rot2(self._window.hist_vel[idx][:, slots].mean(1)[:, None, :], -self._robots.yaw[idx])[:, 0]
        ex = np.clip(k * (vx - v[:, 0]), -0.15, 0.15)
        ey = np.clip(k * (vy - v[:, 1]), -0.15, 0.15)
        return vx + ex, vy + ey

    def _network(self, X: np.ndarray) -> np.ndarray:
        if X.shape[0] <= self.config.compiled_max_batch:
            return self._np_net(X)
        return torch_forward(self.model, X)

    # ------------------------------------------------------------------ the step
    def step(self, command) -> Frame:
        """Advance every robot one frame (1/30 s) under ``command``: one command for all, a
        list of n, or a :class:`VelocityCommands` of n rows (the array form: no per-robot
        objects, the same frames as the list of n VelocityCommand)."""
        return self._finish(self._network(self._prepare(command)))

    def _prepare(self, command) -> np.ndarray:
        """Steps 1-3 of :meth:`step`: the network input (n, n_in) float64 (the planner's own
        scratch array, valid until the next step)."""
        if self._n == 0:
            raise InvalidStartError("call reset(position=..., yaw=..., navmesh=...) before step()")
        # 1. the command's target at the future samples
        if isinstance(command, VelocityCommands):
            if len(command) != self._n:
                raise InvalidCommandError(f"got VelocityCommands of {len(command)} rows for {self._n} robots; "
                                          f"give one row per robot")
            targets = self._velocity_array_targets(command.v)
        else:
            targets = self._targets(as_commands(command, self._n))
        return self._pre(targets)

    def _pre(self, targets: tuple) -> np.ndarray:
        """The first kernel on the command's ``targets`` (pos, yaw, vel) -> the network input."""
        cfg = self._step_config()
        layout, _ = self._fixed_args
        c = self._count

        # 1. (cont.) the target held on the navmesh (slide or stop at its boundary), 2. blended with the previous prediction, 3. the features (past
        # samples from the history, terrain heights from the navmesh): one kernel
        _k.pre_step(self._state_args, self._inputs_args, targets, (c + _SLOT_OFFSETS) % _HIST,
                    (c + _SMOOTH_OFFSETS) % _HIST, cfg, layout, self._nav_args)
        return self._inputs.X

    def _finish(self, Y: np.ndarray, frame: bool = True) -> Frame | None:
        """Steps 4-6 of :meth:`step` from the network's output ``Y (n, n_out)`` float64 for
        the input :meth:`_prepare` made (``Y`` may be changed in place); the frame unless
        ``frame`` is False (a caller that reads the state itself)."""
        X = self._inputs.X
        cfg = self._step_config()
        layout, legs = self._fixed_args
        c = self._count

        # 4. (+ the NaN guard: a standing-still output, counted)
        bad = self._no_bad
        if not np.isfinite(Y).all():
            bad = ~np.isfinite(Y).all(1)
            Y[bad] = self._still_output(X[bad, :STATE.size])

        # 5. the frame-jump guard, the next frame and its world state on the new ground
        # (navmesh and scene surface), the height / tilt / reach guards; 6. the displayed
        # frame (stance feet locked and on the terrain, the stairs' trunk lift, leg IK);
        # the prediction to the world, history, anchor, guard counts: one kernel
        self._count = c + 1
        nrec = _k.post_step(Y, bad, self._state_args, cfg, layout, legs, self._nav_args, self._surf_args,
                            self._count % _HIST)
        self.t += DT

        # recovery: a streak of severe corrections re-stands the robot where it last stood
        gs, rb, ds = self._guards, self._robots, self._display
        if nrec:
            rec = np.nonzero(gs.recover)[0]
            ds.joints[rec] = self._stand(rec, rb.anchor[rec].copy(), rb.yaw[rec].copy())
            self._guard["recover"][rec] += 1
            gs.events[rec] += 1
            gs.streak[rec] = 0
        self._last_traj, self._last_target = self._inputs.pos[:, N_PAST:].copy(), self._inputs.target.copy()
        if not frame:
            return None
        return self._frame(ds.joints.copy(), gs.events.copy(), self._last_traj, self._last_target)

    def _step_config(self) -> tuple:
        """``self.config`` as the kernels take it (a ``StepConfig`` as a plain tuple),
        made again only when the config object changes."""
        cfg = self.config
        if self._step_cfg[0] is not cfg:
            sg = cfg.sigmas
            blend_w = np.stack([blend_weight(FUTURE_Z, x) for x in (sg.position, sg.direction, sg.velocity)])
            sc = _k.StepConfig(
                blend_w=blend_w, slide=cfg.constraint == "slide", margin=_Ground.CLEARANCE_MARGIN, snap_r=_SNAP_GROUND,
                ray_above=_RAY_ABOVE, max_step=float(cfg.max_speed * DT), max_dyaw=float(cfg.max_yaw_rate * DT),
                contact_threshold=float(cfg.contact_threshold), foot_lock=bool(cfg.foot_lock),
                lock_release=float(cfg.lock_release), h_lo=float(cfg.height_range[0]), h_hi=float(cfg.height_range[1]),
                cos_tilt=float(np.cos(np.radians(cfg.max_tilt_deg))), restep_lift=float(cfg.restep_lift),
                min_clear=float(cfg.min_stance_clearance), lift_rate=float(cfg.max_lift_rate * DT), folded=_FOLDED,
                recover_after=int(cfg.recover_after), toes=bool(cfg.toe_clearance))
            self._step_cfg = (cfg, _k.args(sc))
        return self._step_cfg[1]

    # ------------------------------------------------------------------ guard helpers
    def _pull_feet_back(self, body: np.ndarray, ok: np.ndarray) -> np.ndarray:
        """Move unreachable feet (body frame) toward the nominal stance until IK reaches them."""
        r = self.robot
        out = body.copy()
        rows = np.nonzero(~ok.all(1))[0]  # only robots with an unreachable foot change
        sub = body[rows]
        nominal = np.broadcast_to(r.nominal_feet, sub.shape)
        todo = ~ok[rows]
        res = sub.copy()
        for f in (0.2, 0.4, 0.6, 0.8, 1.0):
            trial = (1 - f) * sub + f * nominal
            good = leg_ik_reachable(trial, r) & todo
            res[good] = trial[good]
            todo &= ~good
            if not todo.any():
                break
        out[rows] = res
        return out

    @staticmethod
    def _still_output(state: np.ndarray) -> np.ndarray:
        """A standing-still output for rows whose network output was not finite."""
        m = state.shape[0]
        Y = np.zeros((m, OUTPUT.size))
        Y[:, :STATE.size] = np.nan_to_num(state)
        for name in ("root_vel", "root_angvel", "feet_vel"):
            Y[:, OUTPUT.slices[name]] = 0.0
        Y[:, OUTPUT.slices["future_dir"]] = np.tile([1.0, 0.0], _NF)
        return Y

    def _frame(self, joints, events, traj, target) -> Frame:
        w, ds = self._robots, self._display
        s = (lambda a: a[0]) if self._single else (lambda a: a)
        unreach = self._path_bad & self._on_path
        return Frame(t=self.t, base_pos=s(ds.base.copy()), base_quat=s(ds.quat.copy()), base_vel=s(w.base_vel.copy()),
                     base_angvel=s(w.base_angvel.copy()), feet_pos=s(ds.feet.copy()),
                     contacts=s(ds.contacts.copy()), joint_angles=s(joints),
                     trajectory=s(traj), target=s(target),
                     guard={k: (int(v[0]) if self._single else v.copy()) for k, v in self._guard.items()},
                     guard_events=int(events[0]) if self._single else events,
                     reach_guarded=s(ds.reach_guarded.copy()), locked=s(ds.locked.copy()),
                     jumping=bool(self._jump_on[0]) if self._single else self._jump_on.copy(),
                     path_unreachable=bool(unreach[0]) if self._single else unreach)


__all__ = ["ARMP", "ARMPConfig", "Frame", "SHIPPED_MODEL", "GUARD_KINDS", "MIN_TORCH_ROWS", "torch_forward"]
