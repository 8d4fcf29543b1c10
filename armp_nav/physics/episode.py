"""A navigation episode's motion, tracked: the env's recorded 30 Hz robot states -> a plan
-> :func:`~armp_nav.physics.track` -> the navigation benchmark's physics figures.

The env (``armp_nav/PointNav-v0`` with ARMP motion and ``sim.record`` on) keeps each
step's per-frame :class:`~armp_nav.sim.state.RobotState`; :func:`frames_from_states`
stacks one robot's states into the dict of arrays :func:`~armp_nav.physics.plan.make_plan`
takes (feet by forward kinematics of the planned joint angles, the frames 1/30 s apart).
:func:`episode_figures` says whether the tracked robot reached the goal without a fall.
"""

from __future__ import annotations

import numpy as np

from armp_nav.errors import InvalidPlanError
from armp_nav.geometry import quat_to_matrix
from armp_nav.motion.features import FPS
from armp_nav.robot import leg_fk

#: the figures :func:`episode_figures` returns (``physics_`` + name), in table order
FIGURES = ("success", "no_fall", "feasible", "com_err_max_m", "com_err_mean_m", "foot_err_mean_m",
           "stance_foot_err_mean_m", "yaw_err_max_deg", "goal_distance_m", "start_body_penetration_m", "fall_time_s", "fall_reason",
           "frames", "seconds", "steps_per_cpu_s", "steps_per_wall_s", "plan_flight_frames",
           "plan_flight_before_fall", "plan_torque_ratio_before_fall", "plan_force_residual_before_fall_N",
           "plan_torque_residual_before_fall_Nm")


def frames_from_states(states, robot: int = 0) -> dict:
    """Robot ``robot``'s recorded states (a list of RobotState, consecutive 30 Hz frames)
    -> ``{"t", "base_pos", "base_quat", "feet_pos", "contacts", "joint_angles"}`` arrays.

    Raises :class:`InvalidPlanError` for fewer than 2 states or a robot index the states
    do not hold."""
    try:
        states = list(states)
    except TypeError:
        raise InvalidPlanError(f"states must be a list of RobotState, got {type(states).__name__}") from None
    if len(states) < 2:
        raise InvalidPlanError(f"states: need at least 2 recorded frames to track, got {len(states)}")
    try:
        n = len(states[0].base_pos)
    except (AttributeError, TypeError):
        raise InvalidPlanError(f"states: every item must be a RobotState, got {type(states[0]).__name__}") from None
    if isinstance(robot, bool) or not isinstance(robot, (int, np.integer)) or not 0 <= robot < n:
        raise InvalidPlanError(f"robot must be an int in [0, {n}), got {robot!r}")
    try:
        base = np.array([np.asarray(s.base_pos, float)[robot] for s in states])
        quat = np.array([np.asarray(s.base_quat, float)[robot] for s in states])
        joints = np.array([np.asarray(s.joint_angles, float)[robot] for s in states])
        contacts = np.array([np.asarray(s.contacts)[robot] for s in states], bool)
    except (AttributeError, IndexError, ValueError) as exc:
        raise InvalidPlanError(f"states: not a list of RobotState of {n} robot(s): {exc}") from None
    if base.shape != (len(states), 3) or quat.shape != (len(states), 4) or joints.shape != (len(states), 12):
        raise InvalidPlanError(f"states: base_pos {base.shape}, base_quat {quat.shape}, joint_angles "
                               f"{joints.shape}; expected (T, 3), (T, 4), (T, 12)")
    if not (np.isfinite(base).all() and np.isfinite(quat).all() and np.isfinite(joints).all()):
        raise InvalidPlanError("states hold NaN or inf")
    quat = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    feet = np.einsum("tij,tkj->tki", quat_to_matrix(quat), leg_fk(joints)) + base[:, None, :]
    return dict(t=np.arange(len(states)) / FPS, base_pos=base, base_quat=quat, feet_pos=feet, contacts=contacts,
                joint_angles=joints)


def episode_figures(result, goal, success_distance: float) -> dict:
    """The navigation benchmark's physics figures of a :class:`~armp_nav.physics.TrackResult`.

    ``physics_success``: the robot tracked every planned frame without a fall and its
    trunk ended within ``success_distance`` (horizontally) of ``goal`` and within 0.5 m
    of the plan's final height (the same floor): the tracked robot reached the goal.
    ``physics_no_fall``: no fall over the whole plan. ``physics_feasible``: the
    tracker's own verdict (no fall, COM within ``TrackConfig.com_tol``)."""
    rep = result.report
    g = np.asarray(goal, float)
    n = len(result.t)
    if n:
        end = result.base_pos[-1]
        dist = float(np.hypot(*(end[:2] - g[:2])))
        same_floor = abs(float(end[2] - result.plan.base_pos[-1, 2])) <= 0.5
    else:
        dist, same_floor = float("inf"), False
    no_fall = (not rep["fall"]) and rep["frames_tracked"] == rep["frames_planned"]
    out = dict(success=float(no_fall and same_floor and dist <= success_distance), no_fall=float(no_fall),
               feasible=float(rep["feasible"]), com_err_max_m=rep["com_err_max_m"],
               com_err_mean_m=rep["com_err_mean_m"], foot_err_mean_m=rep["foot_err_mean_m"],
               stance_foot_err_mean_m=rep["stance_foot_err_mean_m"], yaw_err_max_deg=rep["yaw_err_max_deg"],
               goal_distance_m=dist, start_body_penetration_m=rep["start_body_penetration_m"], fall_time_s=float("nan") if rep["fall_time_s"] is None else rep["fall_time_s"],
               fall_reason=rep["fall_reason"], frames=rep["frames_planned"], seconds=float(result.plan.duration),
               steps_per_cpu_s=rep["steps_per_cpu_s"], steps_per_wall_s=rep["steps_per_wall_s"])
    # the plan itself in the second before the fall (armp_nav.physics.audit): what it asks of any tracker
    out["plan_flight_frames"] = int((~result.plan.contacts.any(1)).sum())
    if rep["fall"]:
        from armp_nav.physics.audit import audit

        t = rep["fall_time_s"]
        s = audit(result.plan, window=(t - 1.0, t + 0.1)).summary(t - 1.0, t + 0.1)
        out.update(plan_flight_before_fall=s["flight_frames"], plan_torque_ratio_before_fall=s["torque_ratio_max"],
                   plan_force_residual_before_fall_N=s["force_residual_max_N"],
                   plan_torque_residual_before_fall_Nm=s["torque_residual_max_Nm"])
    else:
        out.update(plan_flight_before_fall=0, plan_torque_ratio_before_fall=float("nan"),
                   plan_force_residual_before_fall_N=float("nan"), plan_torque_residual_before_fall_Nm=float("nan"))
    return {f"physics_{k}": out[k] for k in FIGURES}


def track_states(states, scene, goal, success_distance: float, config=None, robot: int = 0):
    """Track robot ``robot``'s recorded states in ``scene``; -> (TrackResult, figures)."""
    from armp_nav.physics.track import track

    res = track(frames_from_states(states, robot), scene=scene, config=config)
    return res, episode_figures(res, goal, success_distance)
