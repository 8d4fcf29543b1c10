"""Motion backends: how a :class:`~armp_nav.sim.actions.BodyCommand` moves ``n`` robots.

Each backend has the same tiny interface (picked from :data:`BACKENDS` by name):

``reset(positions (n, 3) world on the navmesh, yaws (n,))`` and
``step(command) -> StepOutcome``; afterwards ``state`` holds every robot's pose.

* ``teleport`` — Habitat's behaviour: the body velocity is integrated over the step
  (translation in the current heading, then the turn, as habitat-sim's
  ``VelocityControl``), and the end point is filtered by ``try_step`` (sliding) or
  ``try_step_no_sliding``.  The pose jumps; joints stay at the nominal stance.
* ``armp`` — the same command executed by the ARMP planner at 30 Hz for the step's
  duration (``round(duration * 30)`` frames), which holds its target trajectory on the
  navmesh itself.  All robots advance in one batched forward pass.

Collisions use Habitat's rule on the commanded step (``step_filter`` in habitat-sim):
the step collided when ``|filtered - start|^2 + 1e-5 < |target - start|^2``, measured
horizontally (the navmesh moves the point onto stairs vertically, which is no collision).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from armp_nav.errors import InvalidConfigError
from armp_nav.geometry import wrap_angle
from armp_nav.sim.actions import AgentCommand, BodyCommand
from armp_nav.sim.config import EnvConfig, did_you_mean

MOTION_HZ = 30.0
COLLISION_EPS = 1e-5  # habitat-sim's EPS in step_filter (on squared distances)
_PI, _TWO_PI = math.pi, 2 * math.pi


def yaw_quat(yaw: np.ndarray) -> np.ndarray:
    """(n,) yaw -> (n, 4) quaternion (x, y, z, w) about +z."""
    yaw = np.asarray(yaw, float)
    half = yaw / 2
    out = np.zeros(yaw.shape + (4,))
    out[..., 2] = np.sin(half)
    out[..., 3] = np.cos(half)
    return out


def quat_yaw(q: np.ndarray) -> np.ndarray:
    """(n, 4) quaternion (x, y, z, w) -> (n,) heading of the body x axis about +z."""
    x, y, z, w = np.moveaxis(np.asarray(q, float), -1, 0)
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


@dataclass
class RobotState:
    """Poses of ``n`` robots (world frame).

    position : (n, 3) the robot's point on the navmesh (base projected on the ground).
    yaw : (n,) heading, rad.
    base_pos : (n, 3) trunk link origin; base_quat : (n, 4) (x, y, z, w).
    joint_angles : (n, 12) rad (FR, FL, RR, RL x hip, thigh, knee); contacts : (n, 4) bool.
    """

    position: np.ndarray
    yaw: np.ndarray
    base_pos: np.ndarray
    base_quat: np.ndarray
    joint_angles: np.ndarray
    contacts: np.ndarray

    def copy(self) -> "RobotState":
        return RobotState(*(np.array(getattr(self, f)) for f in self.__dataclass_fields__))


@dataclass
class StepOutcome:
    """What one ``step`` did: ``collided (n,)`` bool (Habitat's rule), ``frames (n,)`` int
    motion frames executed, ``guard (name -> (n,) int)`` planner guard events this step,
    ``walked (n,)`` metres the robot's ground point travelled (summed over frames), and
    (when the backend records) ``trajectory``: per motion frame a :class:`RobotState`."""

    collided: np.ndarray
    frames: np.ndarray
    walked: np.ndarray
    guard: dict[str, np.ndarray] = field(default_factory=dict)
    trajectory: list[RobotState] = field(default_factory=list)


class MotionBackend:
    """Shared parts: the Habitat integration of a command and its collision test."""

    name = ""

    def __init__(self, navmesh, n: int, cfg: EnvConfig) -> None:
        from armp_nav.robot import aliengo

        self.nm = navmesh
        self.n = int(n)
        self.cfg = cfg
        self.robot = aliengo()
        self.record = False
        self.state: RobotState | None = None
        self._step_fn = navmesh.try_step if cfg.allow_sliding else navmesh.try_step_no_sliding
        self._stance_joints: dict[int, np.ndarray] = {}  # nominal joints tiled for n robots
        self._contacts_one = np.ones((1, 4), bool)  # step_one's stance contacts (copied into each state)

    # ------------------------------------------------------------------ shared
    @property
    def base_height(self) -> float:
        """Trunk origin above the ground at the nominal stance."""
        return self.robot.standing_height + self.robot.foot_radius

    def commanded_target(self, cmd: BodyCommand, position: np.ndarray, yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Where the command would put each robot without obstacles: ((n, 3) target with the
        start's z, (n,) new yaw).  Velocity: translate in the current heading, then turn;
        waypoint: move toward it at most ``waypoint_speed * duration`` and face it."""
        t = cmd.duration
        c, s = np.cos(yaw), np.sin(yaw)
        local = cmd.velocity[:, :2] * t
        new_yaw = yaw + cmd.velocity[:, 2] * t
        wp = cmd.uses_waypoint
        if wp.any():
            w = cmd.waypoint[wp]
            dist = np.linalg.norm(w, axis=1)
            reach = self.cfg.waypoint_speed * t
            scale = np.minimum(1.0, reach / np.maximum(dist, 1e-12))
            local = local.copy()
            local[wp] = w * scale[:, None]
            new_yaw = new_yaw.copy()
            new_yaw[wp] = yaw[wp] + np.arctan2(w[:, 1], w[:, 0])
        step = np.zeros_like(position, dtype=float)  # (dx, dy, 0)
        step[:, 0] = c * local[:, 0] - s * local[:, 1]
        step[:, 1] = s * local[:, 0] + c * local[:, 1]
        target = position + step
        stop = cmd.stop
        if stop.any():
            target[stop] = position[stop]
            new_yaw = np.where(stop, yaw, new_yaw)
        return target, wrap_angle(new_yaw)

    def filter_and_collide(self, position: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Habitat's ``step_filter``: (filtered (n, 3), collided (n,) bool)."""
        filtered = np.asarray(self._step_fn(position, target), float).reshape(-1, 3)
        before = ((target[:, :2] - position[:, :2]) ** 2).sum(1)
        after = ((filtered[:, :2] - position[:, :2]) ** 2).sum(1)
        return filtered, (after + COLLISION_EPS) < before

    def stance_state(self, position: np.ndarray, yaw: np.ndarray) -> RobotState:
        n = len(position)
        base = np.array(position, float)
        base[:, 2] += self.base_height
        joints = self._stance_joints.get(n)
        if joints is None:
            joints = self._stance_joints[n] = np.tile(self.robot.nominal_joints, (n, 1))
        return RobotState(
            position=np.array(position, float), yaw=np.array(yaw, float), base_pos=base, base_quat=yaw_quat(yaw),
            joint_angles=joints.copy(), contacts=np.ones((n, 4), bool),
        )

    # ------------------------------------------------------------------ interface
    def reset(self, positions: np.ndarray, yaws: np.ndarray, index: np.ndarray | None = None) -> None:
        raise NotImplementedError

    def step(self, cmd: BodyCommand) -> StepOutcome:
        raise NotImplementedError

    def step_one(self, cmd: AgentCommand) -> tuple[bool, int, float, StepOutcome | None]:
        """:meth:`step` for a one-robot backend given an :class:`AgentCommand` ->
        (collided, frames, walked, the :class:`StepOutcome` or None when the caller may
        build it from those three: no guard events, no trajectory)."""
        out = self.step(cmd.batched())
        return bool(out.collided[0]), int(out.frames[0]), float(out.walked[0]), out

    def close(self) -> None:
        pass


class TeleportBackend(MotionBackend):
    """Habitat's discrete / velocity motion: the pose jumps to the filtered target."""

    name = "teleport"

    def reset(self, positions: np.ndarray, yaws: np.ndarray, index: np.ndarray | None = None) -> None:
        positions = np.asarray(positions, float).reshape(-1, 3)
        yaws = np.asarray(yaws, float).reshape(-1)
        if index is None or self.state is None:
            self.state = self.stance_state(positions, yaws)
            return
        new = self.stance_state(positions, yaws)
        for f in new.__dataclass_fields__:
            getattr(self.state, f)[index] = getattr(new, f)

    def step(self, cmd: BodyCommand) -> StepOutcome:
        st = self.state
        target, new_yaw = self.commanded_target(cmd, st.position, st.yaw)
        moving = ~cmd.stop
        if moving.all():  # the same query as below, without the masked copies
            filtered, collided = self.filter_and_collide(st.position, target)
        else:
            filtered = st.position.copy()
            collided = np.zeros(self.n, bool)
            if moving.any():
                f, col = self.filter_and_collide(st.position[moving], target[moving])
                filtered[moving] = f
                collided[moving] = col
        walked = np.linalg.norm(filtered - st.position, axis=1)
        self.state = self.stance_state(filtered, new_yaw)
        return StepOutcome(
            collided=collided, frames=np.where(moving, 1, 0), walked=walked,
            trajectory=[self.state.copy()] if self.record else [],
        )

    def step_one(self, cmd: AgentCommand) -> tuple[bool, int, float, StepOutcome | None]:
        """:meth:`step` for one robot in plain floats: the same operations in the same
        order (IEEE doubles either way; the one ``arctan2`` stays numpy's), so the same
        bits, without numpy's per-call cost on (1, k) arrays."""
        st = self.state
        px, py, pz = st.position[0].tolist()
        yaw = st.yaw.item(0)
        t = cmd.duration
        # commanded_target
        if cmd.stop:
            tx, ty, tz = px, py, pz
            new_yaw = yaw
        else:
            c, s = math.cos(yaw), math.sin(yaw)
            w = cmd.waypoint
            if w is None:
                lx, ly = cmd.vx * t, cmd.vy * t
                new_yaw = yaw + cmd.wz * t
            else:
                dist = math.sqrt(w[0] * w[0] + w[1] * w[1])
                scale = min(1.0, self.cfg.waypoint_speed * t / max(dist, 1e-12))
                lx, ly = w[0] * scale, w[1] * scale
                new_yaw = yaw + float(np.arctan2(w[1], w[0]))
            tx = px + (c * lx - s * ly)
            ty = py + (s * lx + c * ly)
            tz = pz + 0.0
        new_yaw = (new_yaw + _PI) % _TWO_PI - _PI
        # filter_and_collide
        if cmd.stop:
            fx, fy, fz = px, py, pz
            collided = False
        else:
            # the (1, 3) query filter_and_collide makes
            fx, fy, fz = np.asarray(self._step_fn(st.position, np.array([[tx, ty, tz]])), float).reshape(3).tolist()
            bx, by, ax, ay = tx - px, ty - py, fx - px, fy - py
            collided = (ax * ax + ay * ay) + COLLISION_EPS < (bx * bx + by * by)
        dx, dy, dz = fx - px, fy - py, fz - pz
        walked = math.sqrt(dx * dx + dy * dy + dz * dz)
        # stance_state
        half = new_yaw / 2
        joints = self._stance_joints.get(1)
        if joints is None:
            joints = self._stance_joints[1] = np.tile(self.robot.nominal_joints, (1, 1))
        self.state = RobotState(
            position=np.array([[fx, fy, fz]]), yaw=np.array([new_yaw]),
            base_pos=np.array([[fx, fy, fz + self.base_height]]),
            base_quat=np.array([[0.0, 0.0, math.sin(half), math.cos(half)]]),
            joint_angles=joints.copy(), contacts=self._contacts_one.copy(),
        )
        if self.record:
            return collided, 0 if cmd.stop else 1, walked, StepOutcome(
                collided=np.array([collided]), frames=np.array([0 if cmd.stop else 1]), walked=np.array([walked]),
                trajectory=[self.state.copy()])
        return collided, 0 if cmd.stop else 1, walked, None


class ArmpBackend(MotionBackend):
    """The command executed as ARMP full-body motion at 30 Hz (see module docstring)."""

    name = "armp"

    def __init__(self, navmesh, n: int, cfg: EnvConfig) -> None:
        super().__init__(navmesh, n, cfg)
        from armp_nav.sim import armp_adapter

        self.adapter = armp_adapter.BatchedArmp(navmesh, n, cfg)

    def reset(self, positions: np.ndarray, yaws: np.ndarray, index: np.ndarray | None = None) -> None:
        positions = np.asarray(positions, float).reshape(-1, 3)
        yaws = np.asarray(yaws, float).reshape(-1)
        idx = np.arange(self.n) if index is None else np.asarray(index)
        self.adapter.reset(idx, positions, yaws)
        self.state = self.adapter.state()

    def step(self, cmd: BodyCommand) -> StepOutcome:
        st = self.state
        target, _ = self.commanded_target(cmd, st.position, st.yaw)
        moving = ~cmd.stop
        collided = np.zeros(self.n, bool)
        if moving.any():
            _, col = self.filter_and_collide(st.position[moving], target[moving])
            collided[moving] = col
        frames = int(round(cmd.duration * MOTION_HZ))
        trajectory, guard, walked = self.adapter.run(cmd, st, frames, record=self.record)
        self.state = self.adapter.state(ground=False)
        return StepOutcome(collided=collided, frames=np.full(self.n, frames), walked=walked, guard=guard,
                           trajectory=trajectory)

    def close(self) -> None:
        self.adapter = None


BACKENDS: dict[str, type[MotionBackend]] = {"teleport": TeleportBackend, "armp": ArmpBackend}


def make_backend(name: str, navmesh, n: int, cfg: EnvConfig) -> MotionBackend:
    """The backend called ``name`` for ``n`` robots; an unknown name lists the choices."""
    if name not in BACKENDS:
        raise InvalidConfigError(
            f"unknown motion backend {name!r}; choose one of {', '.join(map(repr, BACKENDS))}{did_you_mean(name, list(BACKENDS))}"
        )
    return BACKENDS[name](navmesh, n, cfg)


__all__ = ["BACKENDS", "MotionBackend", "TeleportBackend", "ArmpBackend", "RobotState", "StepOutcome",
           "make_backend", "yaw_quat", "quat_yaw", "MOTION_HZ"]
