"""``track(frames, scene=..., config=...)``: a planned motion executed by the Aliengo in pybullet.

The robot starts in the plan's first frame (pose, joints, velocity) and is then moved
only by its 12 joint motors (:mod:`.world` states the physics; :mod:`.controller` the
controllers). The run is sampled at the plan's frame times; a fall stops it (unless
``TrackConfig.stop_on_fall`` is off). A plan the tracker cannot follow without falling
or without leaving ``com_tol`` of the planned COM is reported infeasible
(``report.feasible``): nothing helps the robot stay up.

Falls: the trunk more than ``fall_height`` below the planned trunk, tilted more than
``fall_tilt_deg`` from upright, or any link other than the four toes on the ground (a
contact whose scene normal is within 45 degrees of vertical: floor, stair tread, box
top). A non-foot link against a wall, riser or box side is not a fall but a body
contact: the report counts them (``body_contact_fraction``, ``body_contact_links``,
``body_contact_first_s``).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np

from armp_nav.errors import InvalidConfigError
from armp_nav.geometry import quat_to_matrix, wrap_angle
from armp_nav.motion.frames import heading_of
from armp_nav.physics.controller import CONTROLLERS
from armp_nav.physics.plan import Plan, make_plan
from armp_nav.physics.world import World
from armp_nav.robot import aliengo


def _vec(x, n):
    return isinstance(x, (tuple, list)) and len(x) == n and all(isinstance(v, (int, float)) and v >= 0 for v in x)


@dataclass(frozen=True)
class TrackConfig:
    """Physics and controller settings (defaults in one place).

    dt : physics step, s (1 ms; 2 ms allowed). friction : lateral friction of ground and
    robot in the simulation. controller : "qp" (stance-force QP + joint PD) or "pd"
    (joint PD on the planned angles only). qp_friction : friction coefficient of the QP's
    pyramid (below ``friction``: a margin). qp_weights : (fx, fy, fz, tx, ty, tz) weights
    of the wrench residual; qp_reg : weight on the pyramid coefficients.
    com_kp / com_kd : COM PD gains per axis (1/s^2, 1/s); ori_kp / ori_kd : trunk
    orientation gains; foot_placement : s, a swing foot's target moves by this x the COM's
    horizontal velocity error (capture-point feedback, at most foot_placement_max m;
    0: the planned feet exactly); contact_gate : only planned stance feet that touch the
    scene carry QP forces (else every planned stance foot); max_pos_error : COM error the PD sees at most, m (a controller
    saturation, not a change of the plan). swing_kp/kd, stance_kp/kd : joint PD gains
    (N m/rad, N m s/rad); pd_kp/kd : the "pd" controller's gains.
    fall_height : m the trunk may sink below the plan; fall_tilt_deg : largest tilt;
    com_tol : largest COM error of a feasible plan, m; stop_on_fall : end at a fall.
    control_every : physics steps per controller update (1: the controller runs at 1/dt).
    """

    dt: float = 1e-3
    friction: float = 0.6
    controller: str = "qp"
    qp_friction: float = 0.5
    qp_weights: tuple = (1.0, 1.0, 1.0, 20.0, 20.0, 20.0)
    qp_reg: float = 1e-4
    com_kp: tuple = (150.0, 150.0, 250.0)
    com_kd: tuple = (25.0, 25.0, 30.0)
    ori_kp: float = 120.0
    ori_kd: float = 16.0
    max_pos_error: float = 0.15
    foot_placement: float = 0.15
    contact_gate: bool = False
    foot_placement_max: float = 0.1
    swing_kp: float = 60.0
    swing_kd: float = 1.5
    stance_kp: float = 5.0
    stance_kd: float = 0.5
    pd_kp: float = 150.0
    pd_kd: float = 3.0
    fall_height: float = 0.15
    fall_tilt_deg: float = 40.0
    com_tol: float = 0.10
    stop_on_fall: bool = True
    control_every: int = 1

    def __post_init__(self) -> None:
        if not (isinstance(self.dt, float) and 2e-4 <= self.dt <= 2e-3):
            raise InvalidConfigError(f"TrackConfig.dt must be a float in [0.0002, 0.002] s, got {self.dt!r}")
        if self.controller not in CONTROLLERS:
            raise InvalidConfigError(f"TrackConfig.controller must be one of {sorted(CONTROLLERS)}, "
                                     f"got {self.controller!r}")
        for name in ("friction", "qp_friction", "qp_reg", "ori_kp", "ori_kd", "max_pos_error", "foot_placement", "foot_placement_max", "swing_kp", "swing_kd",
                     "stance_kp", "stance_kd", "pd_kp", "pd_kd", "fall_height", "fall_tilt_deg", "com_tol"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v < 0:
                raise InvalidConfigError(f"TrackConfig.{name} must be a finite number >= 0, got {v!r}")
        if not 0 < self.qp_friction <= self.friction:
            raise InvalidConfigError(f"TrackConfig.qp_friction must be in (0, friction={self.friction}], "
                                     f"got {self.qp_friction}")
        if not _vec(self.qp_weights, 6):
            raise InvalidConfigError(f"TrackConfig.qp_weights must be 6 numbers >= 0, got {self.qp_weights!r}")
        for name in ("com_kp", "com_kd"):
            if not _vec(getattr(self, name), 3):
                raise InvalidConfigError(f"TrackConfig.{name} must be 3 numbers >= 0, got {getattr(self, name)!r}")
        if not 0 < self.fall_tilt_deg < 90:
            raise InvalidConfigError(f"TrackConfig.fall_tilt_deg must be in (0, 90), got {self.fall_tilt_deg}")
        if isinstance(self.control_every, bool) or not isinstance(self.control_every, int) or self.control_every < 1:
            raise InvalidConfigError(f"TrackConfig.control_every must be an int >= 1, got {self.control_every!r}")
        if not isinstance(self.contact_gate, bool):
            raise InvalidConfigError(f"TrackConfig.contact_gate must be True or False, got {self.contact_gate!r}")
        if not isinstance(self.stop_on_fall, bool):
            raise InvalidConfigError(f"TrackConfig.stop_on_fall must be True or False, got {self.stop_on_fall!r}")


@dataclass
class TrackResult:
    """The simulated trajectory at the plan's frame times (up to a fall) and its report.

    t (n,) s; base_pos (n, 3), base_quat (n, 4) trunk link frame, world; joint_angles
    (n, 12) rad; torques (n, 12) N m applied in the step at that time; torque_peak
    (n, 12) largest |torque| applied since the previous sample; feet_pos (n, 4, 3) toe
    centres, world; contacts (n, 4) bool toes touching the scene; toe_force (n, 4) N
    normal; com (n, 3) the trunk-frame nominal COM (as the plan's); com_body (n, 3) the
    whole-body COM from every link; qp_forces (n, 4, 3) N the QP's ground forces.
    report: dict of figures (see :func:`summarise`). plan: the validated plan.
    """

    t: np.ndarray
    base_pos: np.ndarray
    base_quat: np.ndarray
    joint_angles: np.ndarray
    torques: np.ndarray
    torque_peak: np.ndarray
    feet_pos: np.ndarray
    contacts: np.ndarray
    toe_force: np.ndarray
    com: np.ndarray
    com_body: np.ndarray
    qp_forces: np.ndarray
    report: dict
    plan: Plan = field(repr=False)

    @property
    def fell(self) -> bool:
        return bool(self.report["fall"])


def track(frames, scene=None, config: TrackConfig | None = None, up_axis: str | None = None) -> TrackResult:
    """Execute planned ``frames`` (a list of one robot's planner Frames at 30 Hz, or a dict
    of their arrays, see :mod:`.plan`) on the Aliengo in pybullet.

    scene : None (a plane at z = 0) or any scene argument ``navmesh.meshio.to_triangles``
    takes (path, trimesh.Scene / Trimesh), z-up unless ``up_axis="y"``.
    Raises :class:`~armp_nav.errors.InvalidPlanError` for bad frames and
    :class:`~armp_nav.errors.PhysicsSceneError` for a scene that does not load.
    """
    cfg = config or TrackConfig()
    if not isinstance(cfg, TrackConfig):
        raise InvalidConfigError(f"config must be a TrackConfig, got {type(cfg).__name__}")
    plan = make_plan(frames)
    r = aliengo()
    with World(scene, dt=cfg.dt, friction=cfg.friction, up_axis=up_axis) as world:
        world.place(plan.base_pos[0], plan.base_quat[0], plan.joint_angles[0], plan.com_vel[0], plan.angvel[0])
        start_depth = world.body_penetration()
        out = _run(world, plan, cfg, r)
    out.report["start_body_penetration_m"] = start_depth
    return out


def _run(world: World, plan: Plan, cfg: TrackConfig, r) -> TrackResult:
    from armp_nav.physics.controller import CompiledController

    comp = CompiledController(cfg, plan, world.inv_inertial)
    T = len(plan)
    n_steps = int(round(plan.duration / cfg.dt))
    sample_step = np.round(plan.t / cfg.dt).astype(int)
    rec = {k: [] for k in ("t", "base_pos", "base_quat", "joint_angles", "torques", "torque_peak", "feet_pos",
                           "contacts", "toe_force", "com", "com_body", "qp_forces")}
    cos_tilt = np.cos(np.radians(cfg.fall_tilt_deg))
    tau = np.zeros(12)
    forces = np.zeros((4, 3))
    peak = np.zeros(12)
    effort = world.effort
    saturated = 0
    fall, fall_t, fall_why = False, None, ""
    slip_now = np.zeros(4)
    slips: list[float] = []
    prev_xy, prev_touch = None, None
    other_links: set[str] = set()
    contact_steps, contact_first = 0, None
    all_feet = np.ones(4, bool)
    j = 0  # next sample
    wall0, cpu0 = time.perf_counter(), time.process_time()
    step = 0
    for step in range(n_steps + 1):
        t = step * cfg.dt
        com_in, orn_in, v_in, w, q, dq = world.raw_state()
        toe_f, _, others, ground = world.contacts()
        touching = toe_f > 1e-6
        gate = touching if cfg.contact_gate else all_feet
        cmd, f_qp, p, quat, R, feet_w, planned_z = comp.update(t, com_in, orn_in, v_in, w, q, dq, gate)
        # foot slip: horizontal travel of a toe while it touches the scene
        xy = feet_w[:, :2].copy()
        if prev_xy is not None:
            both = touching & prev_touch
            slip_now += np.where(both, np.sqrt(((xy - prev_xy) ** 2).sum(1)), 0.0)
            ended = prev_touch & ~touching
            if ended.any():
                slips.extend(slip_now[ended].tolist())
                slip_now[ended] = 0.0
        prev_xy, prev_touch = xy, touching
        if j < T and step >= sample_step[j]:
            rec["t"].append(t)
            rec["base_pos"].append(p)
            rec["base_quat"].append(quat)
            rec["joint_angles"].append(q)
            rec["feet_pos"].append(feet_w)
            rec["contacts"].append(touching)
            rec["toe_force"].append(toe_f)
            rec["com"].append(p + R @ r.com_offset)
            rec["com_body"].append(world.whole_body_com()[0])
            rec["torques"].append(tau.copy())
            rec["torque_peak"].append(peak.copy())
            rec["qp_forces"].append(forces.copy())
            peak[:] = 0.0
            j += 1
        # falls
        why = ""
        if R[2, 2] < cos_tilt:
            why = f"trunk tilted {np.degrees(np.arccos(np.clip(R[2, 2], -1, 1))):.0f} deg"
        elif p[2] < planned_z - cfg.fall_height:
            why = f"trunk {planned_z - p[2]:.2f} m below the plan"
        elif ground:
            why = f"{', '.join(sorted(ground))} on the ground"
        if others:
            other_links.update(others)
            contact_steps += 1
            if contact_first is None:
                contact_first = t
        if why and not fall:
            fall, fall_t, fall_why = True, t, why
        if step == n_steps or (fall and cfg.stop_on_fall):
            break
        if step % cfg.control_every == 0:
            saturated += int(np.count_nonzero(np.abs(cmd) > effort))
            forces = f_qp
            tau = world.step(cmd)
        else:
            world.step(tau)
        np.maximum(peak, np.abs(tau), out=peak)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    slips.extend(slip_now[slip_now > 0].tolist())
    res = {k: np.asarray(v) for k, v in rec.items()}
    report = summarise(res, plan, cfg, dict(
        fall=fall, fall_time=fall_t, fall_reason=fall_why, other_links=sorted(other_links),
        contact_steps=contact_steps, contact_first=contact_first,
        steps=step, saturated=saturated, slips=np.asarray(slips), wall_s=wall, cpu_s=cpu,
        effort=world.effort, max_velocity=world.max_velocity))
    return TrackResult(**res, report=report, plan=plan)


def physics_statement(cfg: TrackConfig, effort, max_velocity) -> dict:
    """What the simulation used (the report repeats it)."""
    return dict(engine="pybullet DIRECT", step_s=cfg.dt, gravity=9.81,
                urdf="pybullet_data aliengo/aliengo.urdf, URDF_USE_INERTIA_FROM_FILE, floating base",
                actuation="12 joint motors, TORQUE_CONTROL only; default velocity motors off",
                torque_limit_Nm=float(np.max(effort)), joint_speed_limit_rad_s=float(np.max(max_velocity)),
                friction=cfg.friction, contact="pybullet defaults (no stiffness/damping override, restitution 0)",
                link_damping=0.0, external_forces="none", base_constraints="none",
                controller=cfg.controller, controller_rate_hz=1.0 / (cfg.dt * cfg.control_every))


def summarise(res: dict, plan: Plan, cfg: TrackConfig, run: dict) -> dict:
    """Tracking figures over the samples reached (up to a fall)."""
    n = len(res["t"])
    com_err = np.linalg.norm(res["com"] - plan.com[:n], axis=1)
    yaw_t = heading_of(quat_to_matrix(res["base_quat"]))
    yaw_p = heading_of(plan.R[:n])
    yaw_err = np.abs(wrap_angle(yaw_t - yaw_p))
    Rt = quat_to_matrix(res["base_quat"])
    rel = np.einsum("tji,tjk->tik", plan.R[:n], Rt)
    ori_err = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1))
    foot_err = np.linalg.norm(res["feet_pos"] - plan.feet_pos[:n], axis=2)
    st = plan.contacts[:n]
    slips = run["slips"]
    steps = max(run["steps"], 1)
    com_max = float(com_err.max()) if n else float("nan")
    feasible = (not run["fall"]) and n == len(plan) and com_max <= cfg.com_tol
    return dict(
        feasible=bool(feasible),
        fall=bool(run["fall"]), fall_time_s=run["fall_time"], fall_reason=run["fall_reason"],
        body_contact_links=run["other_links"], body_contact_first_s=run["contact_first"],
        body_contact_fraction=float(run["contact_steps"] / (run["steps"] + 1)),
        frames_planned=len(plan), frames_tracked=n, seconds_tracked=float(res["t"][-1]) if n else 0.0,
        com_err_mean_m=float(com_err.mean()), com_err_max_m=com_max,
        com_err_xy_max_m=float(np.linalg.norm((res["com"] - plan.com[:n])[:, :2], axis=1).max()),
        yaw_err_max_deg=float(np.degrees(yaw_err.max())), yaw_err_mean_deg=float(np.degrees(yaw_err.mean())),
        orientation_err_max_deg=float(np.degrees(ori_err.max())),
        foot_err_mean_m=float(foot_err.mean()), foot_err_max_m=float(foot_err.max()),
        stance_foot_err_mean_m=float(foot_err[st].mean()) if st.any() else 0.0,
        swing_foot_err_mean_m=float(foot_err[~st].mean()) if (~st).any() else 0.0,
        torque_saturation=float(run["saturated"] / (12 * steps)),
        torque_max_abs_Nm=float(np.max(res["torque_peak"])) if n else 0.0,
        slip_max_m=float(slips.max()) if len(slips) else 0.0,
        slip_mean_m=float(slips.mean()) if len(slips) else 0.0,
        contact_agreement=float((res["contacts"] == st).mean()),
        physics_steps=int(run["steps"]), wall_s=run["wall_s"], cpu_s=run["cpu_s"],
        steps_per_wall_s=run["steps"] / max(run["wall_s"], 1e-9),
        steps_per_cpu_s=run["steps"] / max(run["cpu_s"], 1e-9),
        physics=physics_statement(cfg, run["effort"], run["max_velocity"]),
        config=asdict(cfg),
    )
