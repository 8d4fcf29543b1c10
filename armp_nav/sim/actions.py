"""Action modes: a gymnasium space each, and the batched :class:`BodyCommand` an action becomes.

Every backend receives the same :class:`BodyCommand`, so a mode means the same thing
whether the robot teleports or walks:

* ``velocity`` — Habitat's ``VelocityAction``: inputs in [-1, 1] are rescaled to the
  linear / lateral / angular ranges; when every speed is below its threshold the action
  is STOP.  Motion lasts ``time_step`` seconds.
* ``discrete`` — STOP, MOVE_FORWARD (``forward_step_size``), TURN_LEFT, TURN_RIGHT
  (``turn_angle``), expressed as the body velocity that covers them in ``time_step``.
* ``waypoint`` — a target ``(dx, dy)`` in the robot frame (inputs in [-1, 1] times
  ``waypoint_range`` metres); within ``min_waypoint_distance`` it is STOP.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from armp_nav.errors import InvalidCommandError
from armp_nav.sim.config import EnvConfig

STOP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT = 0, 1, 2, 3
DISCRETE_ACTIONS: tuple[str, ...] = ("STOP", "MOVE_FORWARD", "TURN_LEFT", "TURN_RIGHT")


@dataclass(frozen=True)
class BodyCommand:
    """What ``n`` robots are asked to do during one env step.

    velocity : (n, 3) float, robot frame: forward m/s, lateral (left) m/s, yaw rate rad/s;
        zero where ``waypoint`` is used.
    waypoint : (n, 2) float, robot frame, metres; NaN where ``velocity`` is used.
    stop : (n,) bool, the agent called STOP (it does not move).
    duration : seconds of motion.
    """

    velocity: np.ndarray
    waypoint: np.ndarray
    stop: np.ndarray
    duration: float

    @property
    def n(self) -> int:
        return len(self.stop)

    @property
    def uses_waypoint(self) -> np.ndarray:
        return ~np.isnan(self.waypoint[:, 0])


class AgentCommand:
    """:class:`BodyCommand` for one robot in plain floats (the single env's fast path).

    vx, vy, wz : robot frame m/s, m/s, rad/s (zero where ``waypoint`` is used or on STOP);
    waypoint : (dx, dy) robot frame metres, or None; stop : bool; duration : seconds.
    """

    __slots__ = ("vx", "vy", "wz", "waypoint", "stop", "duration")

    def __init__(self, vx: float, vy: float, wz: float, waypoint: tuple[float, float] | None, stop: bool,
                 duration: float) -> None:
        self.vx, self.vy, self.wz, self.waypoint, self.stop, self.duration = vx, vy, wz, waypoint, stop, duration

    def batched(self) -> BodyCommand:
        """The same command as a one-robot :class:`BodyCommand`."""
        wp = (math.nan, math.nan) if self.waypoint is None else self.waypoint
        return BodyCommand(np.array([[self.vx, self.vy, self.wz]]), np.array([wp], float),
                           np.array([self.stop]), self.duration)


class ActionBox(spaces.Box):
    """gymnasium's ``Box`` whose :meth:`sample` skips ``Box.sample``'s per-call masks for
    a float box bounded on every side: the same single ``uniform`` draw, so the same
    samples from the same seed (random-action loops paid ~20 us a step for it)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        ok = self.dtype.kind == "f" and bool(np.all(self.bounded_below & self.bounded_above))
        # Box.sample passes low/high to uniform, which converts them to float64 and draws
        # low + (high - low) * u per entry; equal bounds everywhere go in as two floats
        lo, hi = self.low.astype(np.float64), self.high.astype(np.float64)
        if ok and lo.size and (lo == lo.flat[0]).all() and (hi == hi.flat[0]).all():
            lo, hi = float(lo.flat[0]), float(hi.flat[0])
        self._uniform_bounds = (lo, hi) if ok else None

    def sample(self, mask: None = None, probability: None = None) -> np.ndarray:
        b = getattr(self, "_uniform_bounds", None)
        if b is None or mask is not None or probability is not None:
            return super().sample(mask, probability)
        return self.np_random.uniform(low=b[0], high=b[1], size=self.shape).astype(self.dtype)

    @classmethod
    def batched(cls, space: "ActionBox", n: int) -> "ActionBox":
        """``gymnasium.vector.utils.batch_space(space, n)`` as an ActionBox (same bounds, same seed state)."""
        from copy import deepcopy

        repeats = tuple([n] + [1] * space.low.ndim)
        return cls(low=np.tile(space.low, repeats), high=np.tile(space.high, repeats), dtype=space.dtype,
                   seed=deepcopy(space.np_random))


def _rescale(u: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return lo + (u + 1.0) * 0.5 * (hi - lo)


class ActionMode:
    """One action mode: its space and the batched conversion ``actions -> BodyCommand``."""

    name = ""

    def __init__(self, cfg: EnvConfig) -> None:
        self.cfg = cfg
        self.space = self._space()

    def _space(self) -> spaces.Space:  # pragma: no cover - abstract
        raise NotImplementedError

    def validate(self, action, n: int | None = None) -> np.ndarray:
        """One action (``n`` None) or a batch of ``n`` -> array; bad input raises
        :class:`InvalidCommandError` naming the action space."""
        raise NotImplementedError

    def to_command(self, actions: np.ndarray) -> BodyCommand:
        raise NotImplementedError

    def validate_one(self, action):
        """One action -> plain Python values (a tuple of floats, or an int), exactly the
        row :meth:`validate` gives; bad input raises as :meth:`validate` does."""
        raise NotImplementedError

    def command_one(self, a) -> AgentCommand:
        """:meth:`to_command` of one :meth:`validate_one` value, in plain floats (the same numbers)."""
        raise NotImplementedError

    def _bad(self, what: str) -> InvalidCommandError:
        return InvalidCommandError(f"{self.name} action {what}; the action space is {self.space}")


class _BoxMode(ActionMode):
    dims = 0

    def _space(self) -> spaces.Box:
        return ActionBox(-1.0, 1.0, shape=(self.dims,), dtype=np.float32)

    def _as_array(self, action, n: int | None) -> np.ndarray:
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise self._bad(f"must be numbers, could not convert {action!r}") from exc
        want = (self.dims,) if n is None else (n, self.dims)
        if a.shape != want:
            raise self._bad(f"must have shape {want}, got {a.shape}")
        return a

    def validate(self, action, n: int | None = None) -> np.ndarray:
        a = self._as_array(action, n)
        if not np.isfinite(a).all():
            raise self._bad(f"holds NaN or inf: {np.round(a, 4).tolist()}")
        # np.clip's values (the input is finite), without its Python-level dispatch
        return np.minimum(np.maximum(a, -1.0), 1.0).reshape(-1, self.dims)

    def validate_one(self, action) -> tuple[float, ...]:
        a = self._as_array(action, None)
        u = a.tolist()
        for x in u:
            if not math.isfinite(x):
                raise self._bad(f"holds NaN or inf: {np.round(a, 4).tolist()}")
        return tuple([min(max(x, -1.0), 1.0) for x in u])


class VelocityMode(_BoxMode):
    name = "velocity"
    dims = 3

    def __init__(self, cfg: EnvConfig) -> None:
        super().__init__(cfg)
        ranges = (cfg.lin_vel_range, cfg.lat_vel_range, cfg.ang_vel_range)
        # _rescale's lo + (u + 1) * 0.5 * (hi - lo) per column, in one broadcast
        self._lo = np.array([lo for lo, _ in ranges])
        self._span = np.array([hi - lo for lo, hi in ranges])
        self._min_speed = np.array([cfg.min_abs_lin_speed, cfg.min_abs_lin_speed, cfg.min_abs_ang_speed])
        self._one = tuple(zip(self._lo.tolist(), self._span.tolist(), self._min_speed.tolist()))

    def to_command(self, actions: np.ndarray) -> BodyCommand:
        c = self.cfg
        v = self._lo + (actions[:, :3] + 1.0) * 0.5 * self._span
        stop = (np.abs(v) < self._min_speed).all(axis=1)
        v[stop] = 0.0
        n = len(actions)
        return BodyCommand(v, np.full((n, 2), np.nan), stop, c.time_step)

    def command_one(self, a: tuple[float, ...]) -> AgentCommand:
        v = [lo + (u + 1.0) * 0.5 * span for u, (lo, span, _) in zip(a, self._one)]
        stop = abs(v[0]) < self._one[0][2] and abs(v[1]) < self._one[1][2] and abs(v[2]) < self._one[2][2]
        if stop:
            return AgentCommand(0.0, 0.0, 0.0, None, True, self.cfg.time_step)
        return AgentCommand(v[0], v[1], v[2], None, False, self.cfg.time_step)


class WaypointMode(_BoxMode):
    name = "waypoint"
    dims = 2

    def to_command(self, actions: np.ndarray) -> BodyCommand:
        c = self.cfg
        w = actions * c.waypoint_range
        stop = np.linalg.norm(w, axis=1) < c.min_waypoint_distance
        w = np.where(stop[:, None], np.nan, w)
        return BodyCommand(np.zeros((len(actions), 3)), w, stop, c.time_step)

    def command_one(self, a: tuple[float, ...]) -> AgentCommand:
        c = self.cfg
        x, y = a[0] * c.waypoint_range, a[1] * c.waypoint_range
        stop = math.sqrt(x * x + y * y) < c.min_waypoint_distance  # np.linalg.norm's sum of squares
        return AgentCommand(0.0, 0.0, 0.0, None if stop else (x, y), stop, c.time_step)


class DiscreteMode(ActionMode):
    name = "discrete"

    def _space(self) -> spaces.Discrete:
        return spaces.Discrete(len(DISCRETE_ACTIONS))

    def __init__(self, cfg: EnvConfig) -> None:
        super().__init__(cfg)
        t = cfg.time_step
        # (vx, wz) per action, the numbers to_command writes
        self._one = ((0.0, 0.0), (cfg.forward_step_size / t, 0.0), (0.0, cfg.turn_angle / t), (0.0, -cfg.turn_angle / t))

    def validate_one(self, action) -> int:
        if type(action) is int or type(action) is np.int64:  # the common valid inputs, as validate() takes them
            if 0 <= action < len(DISCRETE_ACTIONS):
                return int(action)
        return int(self.validate(action)[0])

    def command_one(self, a: int) -> AgentCommand:
        vx, wz = self._one[a]
        return AgentCommand(vx, 0.0, wz, None, a == STOP, self.cfg.time_step)

    def validate(self, action, n: int | None = None) -> np.ndarray:
        a = np.asarray(action)
        want = () if n is None else (n,)
        if a.shape != want:
            raise self._bad(f"must have shape {want} (an int in 0..3: {', '.join(DISCRETE_ACTIONS)}), got {a.shape}")
        if a.dtype.kind == "f":
            if not np.isfinite(a).all():
                raise self._bad(f"holds NaN or inf: {a.tolist()}")
            if not np.all(a == np.round(a)):
                raise self._bad(f"must be integers, got {a.tolist()}")
        elif a.dtype.kind not in "iub":
            raise self._bad(f"must be integers, got {action!r}")
        a = a.astype(np.int64).reshape(-1)
        if ((a < 0) | (a >= len(DISCRETE_ACTIONS))).any():
            raise self._bad(f"must be in 0..3 ({', '.join(DISCRETE_ACTIONS)}), got {a.tolist()}")
        return a

    def to_command(self, actions: np.ndarray) -> BodyCommand:
        c = self.cfg
        n = len(actions)
        v = np.zeros((n, 3))
        v[actions == MOVE_FORWARD, 0] = c.forward_step_size / c.time_step
        v[actions == TURN_LEFT, 2] = c.turn_angle / c.time_step
        v[actions == TURN_RIGHT, 2] = -c.turn_angle / c.time_step
        return BodyCommand(v, np.full((n, 2), np.nan), actions == STOP, c.time_step)


ACTION_MODE_CLASSES: dict[str, type[ActionMode]] = {
    "velocity": VelocityMode,
    "discrete": DiscreteMode,
    "waypoint": WaypointMode,
}


def make_action_mode(cfg: EnvConfig) -> ActionMode:
    return ACTION_MODE_CLASSES[cfg.action_mode](cfg)


__all__ = [
    "ActionBox",
    "ActionMode",
    "BodyCommand",
    "DISCRETE_ACTIONS",
    "STOP",
    "MOVE_FORWARD",
    "TURN_LEFT",
    "TURN_RIGHT",
    "make_action_mode",
]
