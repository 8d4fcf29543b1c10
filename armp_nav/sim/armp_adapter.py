"""The ``armp`` motion backend: the command executed by the ARMP planner
(:mod:`armp_nav.motion.planner`) at 30 Hz for the step's duration
(``round(duration * MOTION_HZ)`` frames).

One planner steps all ``n`` robots of a (vector) env in one batched forward pass per
frame.  A :class:`~armp_nav.sim.actions.BodyCommand` becomes:

* velocity / discrete / STOP, as arrays: ``VelocityCommands(velocity)`` with zero rows
  for STOP, held for the step's frames -- the (n, 3) array goes straight to the planner's
  target computation, no per-robot command objects;
* waypoint -> per robot ``PathCommand([here, waypoint], waypoint_speed)`` (each carries
  its own path geometry and progress), and ``VelocityCommand(0, 0, 0)`` for a robot that
  called STOP, in one list.

The planner holds its target on the navmesh itself (``ARMPConfig.constraint``, from
``EnvConfig.allow_sliding``) and puts the feet on the scene's real surfaces.  The
robot's navmesh point is the trunk projected onto the surface under it (snapped when
it is over an edge).  Collisions are Habitat's rule on the commanded step (as the
teleport backend counts them), not contacts of the walking body.

When only some sub-envs of a vector env start a new episode, only their robots are
stood up again (``ARMP.reset(index=...)``); the others keep walking undisturbed.

On a many-scene :class:`~armp_nav.sim.world.World` the planner is a
:class:`~armp_nav.motion.multiscene.MultiSceneARMP`: each scene's robots are one group
(its navmesh, its surfaces), the network still runs once per frame over every robot; a
robot re-stood on another scene moves to that scene's group.  Ground points and the
collision rule use each robot's own navmesh.

The planner is the simulator here: its internal state (history, predicted future,
stance feet) advances with each step, so :class:`ArmpParams` holds it; the
:class:`~armp_nav.sim.state.RobotState` the env sees is read from its frames.
"""

from __future__ import annotations

import numpy as np

from armp_nav.sim import _kernels as K
from armp_nav.sim.actions import BodyCommand
from armp_nav.sim.state import COLLISION_EPS, MOTION_HZ, RobotState, StepOutcome, quat_yaw

_SNAP_RADIUS = 1.0


class ArmpParams:
    """``n`` robots driven by one :class:`armp_nav.motion.planner.ARMP`: the planner,
    the navmesh, the scene's surfaces, the last frame and the robots' last ground points."""

    def __init__(self, navmesh, n: int, cfg, world=None) -> None:
        from armp_nav.motion.planner import ARMP, ARMPConfig
        from armp_nav.robot import aliengo

        self.nm = navmesh
        self.n = int(n)
        self.waypoint_speed = float(cfg.waypoint_speed)
        self.sliding = bool(cfg.allow_sliding)
        self.step_fn = None if navmesh is None else navmesh.try_step if cfg.allow_sliding else navmesh.try_step_no_sliding
        planner = ARMP.load(cfg.armp_model, config=ARMPConfig(constraint=cfg.resolved_constraint))
        self.world = world if world is not None and world.multi else None
        if self.world is not None:
            from armp_nav.motion.multiscene import MultiSceneARMP

            self.planner = MultiSceneARMP(planner)
            self.surface = None
        else:
            self.planner = planner
            # the scene's real surfaces for the feet: the navmesh is eroded beside walls and stair sides
            self.surface = world.groups[0].entry.surface if world is not None else _surface(cfg.scene)
        self.frame = None
        self.position = np.zeros((self.n, 3))  # the robots' last ground points
        r = aliengo()
        self.ground_offset = np.array([0.0, 0.0, r.standing_height + r.foot_radius])  # trunk origin -> ground


def _surface(scene):
    from armp_nav.sim.world import scene_surface

    return scene_surface(scene)


def init(navmesh, n: int, cfg, world=None) -> ArmpParams:
    return ArmpParams(navmesh, n, cfg, world)


def _ground(nm, base_pos: np.ndarray, offset: np.ndarray, last: np.ndarray) -> np.ndarray:
    q = base_pos - offset
    h = np.asarray(nm.height_at(q), float).reshape(-1)
    ok = np.isfinite(h)
    if ok.all():  # the common case: every trunk above the navmesh
        q[:, 2] = h
        return q
    out = q.copy()
    out[ok, 2] = h[ok]
    snapped = np.asarray(nm.snap_point(q[~ok], max_search_radius=_SNAP_RADIUS), float).reshape(-1, 3)
    good = np.isfinite(snapped).all(axis=1)
    fix = np.nonzero(~ok)[0]
    out[fix[good]] = snapped[good]
    out[fix[~good]] = last[fix[~good]]  # keep the last known point
    return out


def ground_points(p: ArmpParams, base_pos: np.ndarray) -> np.ndarray:
    """(n, 3) the navmesh points under the trunks ``base_pos`` (n, 3): the surface height
    below, else the nearest navmesh point within 1 m, else the last known point (each
    robot on its own scene's navmesh)."""
    if p.world is None:
        return _ground(p.nm, base_pos, p.ground_offset, p.position)
    out = np.empty((p.n, 3))
    for g in p.world.groups:
        m = g.members
        out[m] = _ground(g.entry.navmesh, base_pos[m], p.ground_offset, p.position[m])
    return out


def _state(p: ArmpParams, f) -> RobotState:
    """The robots' state in frame ``f`` with ``p.position`` as their ground points."""
    n = p.n
    quat = np.asarray(f.base_quat, float).reshape(n, 4).copy()
    return RobotState(
        position=p.position.copy(), yaw=quat_yaw(quat), base_pos=np.asarray(f.base_pos, float).reshape(n, 3).copy(),
        base_quat=quat, joint_angles=np.asarray(f.joint_angles, float).reshape(n, 12).copy(),
        contacts=np.asarray(f.contacts, bool).reshape(n, 4).copy(),
    )


def reset(p: ArmpParams, positions: np.ndarray, yaws: np.ndarray, state: RobotState | None = None,
          index: np.ndarray | None = None) -> RobotState:
    """Stand every robot (``state`` None) or robots ``index`` at ``positions (k, 3)`` /
    ``yaws (k,)``; the others keep walking (see the module docstring)."""
    positions = np.asarray(positions, float).reshape(-1, 3)
    yaws = np.asarray(yaws, float).reshape(-1)
    w = p.world
    if state is None or index is None or p.frame is None:
        if len(positions) != p.n:
            raise ValueError("the first ARMP reset must place every robot")
        p.position = positions.copy()
        if w is None:
            p.frame = p.planner.reset(position=positions.copy(), yaw=yaws.copy(), navmesh=p.nm, scene=p.surface)
        else:
            p.frame = p.planner.reset(positions.copy(), yaws.copy(), w.scene_of, w.navmeshes(), _surfaces(w))
    else:
        index = np.asarray(index, np.int64)
        p.position[index] = positions
        if w is None:
            p.frame = p.planner.reset(position=positions, yaw=yaws, index=index)
        else:
            p.frame = p.planner.reset(positions, yaws, [w.scene_of[i] for i in index.tolist()], w.navmeshes(),
                                      _surfaces(w), index=index)
    p.position = ground_points(p, np.asarray(p.frame.base_pos, float).reshape(p.n, 3))
    return _state(p, p.frame)


def _surfaces(w) -> dict:
    return {g.entry.key: g.entry.surface for g in w.groups}


def planner_commands(p: ArmpParams, cmd: BodyCommand, state: RobotState):
    """The planner's command for ``cmd`` (module docstring): a ``VelocityCommands`` of the
    (n, 3) velocities (zero where ``stop``) unless a moving robot uses a waypoint; then
    the per-robot list of ``PathCommand`` / ``VelocityCommand``."""
    from armp_nav.motion.commands import PathCommand, VelocityCommand, VelocityCommands

    wp = cmd.uses_waypoint
    if not (wp & ~cmd.stop).any():
        return VelocityCommands(np.where(cmd.stop[:, None], 0.0, cmd.velocity))
    out = []
    stop = cmd.stop.tolist()
    vel = cmd.velocity.tolist()
    for i in range(p.n):
        if wp[i] and not stop[i]:
            c, s = np.cos(state.yaw[i]), np.sin(state.yaw[i])
            w = cmd.waypoint[i]
            target = state.position[i] + np.array([c * w[0] - s * w[1], s * w[0] + c * w[1], 0.0])
            out.append(PathCommand(np.stack([state.position[i], target]), speed=p.waypoint_speed))
        else:
            v = (0.0, 0.0, 0.0) if stop[i] else vel[i]
            out.append(VelocityCommand(float(v[0]), float(v[1]), float(v[2])))
    return out


def step(p: ArmpParams, state: RobotState, cmd: BodyCommand, record: bool = False
         ) -> tuple[RobotState, StepOutcome]:
    """Execute ``cmd`` for ``round(duration * MOTION_HZ)`` frames (at least one)."""
    n = p.n
    target, new_yaw = np.empty((n, 3)), np.empty(n)
    K.commanded_target(state.position, state.yaw, cmd.velocity, cmd.waypoint, cmd.bearing, cmd.stop, cmd.duration,
                       p.waypoint_speed, target, new_yaw)
    moving = ~cmd.stop
    collided = np.zeros(n, np.bool_)
    if moving.any():
        start, goal = state.position[moving], target[moving]
        if p.world is None:
            filtered = np.asarray(p.step_fn(start, goal), float).reshape(-1, 3)
        else:
            filtered = p.world.try_step(start, goal, np.nonzero(moving)[0], p.sliding)
        col = np.zeros(len(start), np.bool_)
        K.collided(start, goal, filtered, COLLISION_EPS, col)
        collided[moving] = col
    frames = int(round(cmd.duration * MOTION_HZ))
    cmds = planner_commands(p, cmd, state)
    before = {k: np.array(v, np.int64).reshape(n) for k, v in p.frame.guard.items()}
    traj: list[RobotState] = []
    points = [p.position.copy()]
    for _ in range(max(1, frames)):
        p.frame = p.planner.step(cmds)
        p.position = ground_points(p, np.asarray(p.frame.base_pos, float).reshape(n, 3))
        points.append(p.position)
        if record:
            traj.append(_state(p, p.frame))
    # the ground point's 3D travel: on stairs it climbs as the navmesh path does; the
    # frames' distances summed in frame order, as one += per frame would
    pts = np.stack(points)
    walked = np.cumsum(np.linalg.norm(pts[1:] - pts[:-1], axis=2), axis=0)[-1]
    guard = {k: np.asarray(v, np.int64).reshape(n) - before.get(k, 0) for k, v in p.frame.guard.items()}
    new = _state(p, p.frame)
    return new, StepOutcome(collided=collided, frames=np.full(n, frames), walked=walked, guard=guard,
                            trajectory=traj)


def close(p: ArmpParams) -> None:
    p.planner = None


__all__ = ["ArmpParams", "init", "reset", "step", "close", "ground_points", "planner_commands"]
