"""The ``teleport`` motion backend: Habitat's behaviour.

The body velocity is integrated over the step (translation in the current heading,
then the turn, as habitat-sim's ``VelocityControl``; a waypoint is approached at
``waypoint_speed`` and faced), and the end point is filtered by the navmesh's
``try_step`` (sliding) or ``try_step_no_sliding``.  The pose jumps; the joints stay
at the nominal stance.  Collisions use Habitat's rule on the commanded step
(``step_filter`` in habitat-sim), measured horizontally (the navmesh moves the point
onto stairs vertically, which is no collision).

``init(navmesh, n, cfg, world=None) -> params``, ``reset(params, positions, yaws, state,
index) -> state`` and ``step(params, state, command, record) -> (state, outcome)``: the
backend interface of :mod:`armp_nav.sim.backends`.  With a many-scene
:class:`~armp_nav.sim.world.World` each scene's robots are filtered by their own
navmesh (one batched ``try_step`` per scene); a robot's result is the one-scene step's.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

import numpy as np

from armp_nav.sim import _kernels as K
from armp_nav.sim.actions import BodyCommand
from armp_nav.sim.state import COLLISION_EPS, RobotState, StepOutcome


class TeleportParams(NamedTuple):
    """What a teleport step needs besides the state: the navmesh filter
    (``try_step`` or ``try_step_no_sliding``), the trunk height over the ground at the
    nominal stance, the nominal joints (12,) and the waypoint speed (m/s)."""

    step_fn: Callable[[np.ndarray, np.ndarray], Any]
    base_height: float
    nominal_joints: np.ndarray
    waypoint_speed: float
    world: Any = None  # a many-scene World (its groups' navmeshes filter), else None
    sliding: bool = True


def init(navmesh, n: int, cfg, world=None) -> TeleportParams:
    from armp_nav.robot import aliengo

    r = aliengo()
    step_fn = None if navmesh is None else navmesh.try_step if cfg.allow_sliding else navmesh.try_step_no_sliding
    return TeleportParams(step_fn,
                          float(r.standing_height + r.foot_radius), np.asarray(r.nominal_joints, float),
                          float(cfg.waypoint_speed), world if world is not None and world.multi else None,
                          bool(cfg.allow_sliding))


def _filter(params: TeleportParams, pos: np.ndarray, target: np.ndarray, rows: np.ndarray | None) -> np.ndarray:
    """The navmesh-filtered ends (k, 3) of the steps ``pos -> target`` of robots ``rows``
    (None: all n): one ``try_step`` call per scene."""
    if params.world is None:
        return np.asarray(params.step_fn(pos, target), float).reshape(-1, 3)
    return params.world.try_step(pos, target, rows, params.sliding)


def _blank(n: int) -> RobotState:
    return RobotState(position=None, yaw=None, base_pos=np.empty((n, 3)), base_quat=np.empty((n, 4)),
                      joint_angles=np.empty((n, 12)), contacts=np.empty((n, 4), np.bool_))


def stance(params: TeleportParams, position: np.ndarray, yaw: np.ndarray) -> RobotState:
    """Robots standing at the nominal stance on ground points ``position`` (n, 3) facing ``yaw`` (n,)."""
    st = _blank(len(position))
    st.position, st.yaw = position, yaw
    K.stance_pose(position, yaw, params.base_height, params.nominal_joints, st.base_pos, st.base_quat,
                  st.joint_angles, st.contacts)
    return st


def reset(params: TeleportParams, positions: np.ndarray, yaws: np.ndarray, state: RobotState | None = None,
          index: np.ndarray | None = None) -> RobotState:
    """Stand robots at ``positions (k, 3)`` / ``yaws (k,)``: every robot (``state`` None),
    else rows ``index`` of ``state``."""
    new = stance(params, np.array(positions, float).reshape(-1, 3), np.array(yaws, float).reshape(-1))
    return new if state is None or index is None else state.put(index, new)


def step(params: TeleportParams, state: RobotState, cmd: BodyCommand, record: bool = False
         ) -> tuple[RobotState, StepOutcome]:
    n = len(state.yaw)
    pos = state.position
    target, new_yaw = np.empty((n, 3)), np.empty(n)
    stopped = K.commanded_target(pos, state.yaw, cmd.velocity, cmd.waypoint, cmd.bearing, cmd.stop, cmd.duration,
                                 params.waypoint_speed, target, new_yaw)
    stop = cmd.stop
    if not stopped:
        filtered = _filter(params, pos, target, None)
    else:  # STOP: the robot stays; only the others are filtered
        filtered = pos.copy()
        moving = ~stop
        if moving.any():
            filtered[moving] = _filter(params, pos[moving], target[moving], np.nonzero(moving)[0])
    new = _blank(n)
    new.position, new.yaw = filtered, new_yaw
    collided, walked, frames = np.empty(n, np.bool_), np.empty(n), np.empty(n, np.int64)
    K.teleport_land(pos, target, filtered, stop, new_yaw, params.base_height, params.nominal_joints, COLLISION_EPS,
                    new.base_pos, new.base_quat, new.joint_angles, new.contacts, collided, walked, frames)
    return new, StepOutcome(collided, frames, walked, {}, [new.copy()] if record else [])


def close(params: TeleportParams) -> None:
    pass


__all__ = ["TeleportParams", "init", "reset", "step", "stance", "close"]
