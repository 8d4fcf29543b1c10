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

    def _bad(self, what: str) -> InvalidCommandError:
        return InvalidCommandError(f"{self.name} action {what}; the action space is {self.space}")


class _BoxMode(ActionMode):
    dims = 0

    def _space(self) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, shape=(self.dims,), dtype=np.float32)

    def validate(self, action, n: int | None = None) -> np.ndarray:
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise self._bad(f"must be numbers, could not convert {action!r}") from exc
        want = (self.dims,) if n is None else (n, self.dims)
        if a.shape != want:
            raise self._bad(f"must have shape {want}, got {a.shape}")
        if not np.isfinite(a).all():
            raise self._bad(f"holds NaN or inf: {np.round(a, 4).tolist()}")
        return np.clip(a, -1.0, 1.0).reshape(-1, self.dims)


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

    def to_command(self, actions: np.ndarray) -> BodyCommand:
        c = self.cfg
        v = self._lo + (actions[:, :3] + 1.0) * 0.5 * self._span
        stop = (np.abs(v) < self._min_speed).all(axis=1)
        v[stop] = 0.0
        n = len(actions)
        return BodyCommand(v, np.full((n, 2), np.nan), stop, c.time_step)


class WaypointMode(_BoxMode):
    name = "waypoint"
    dims = 2

    def to_command(self, actions: np.ndarray) -> BodyCommand:
        c = self.cfg
        w = actions * c.waypoint_range
        stop = np.linalg.norm(w, axis=1) < c.min_waypoint_distance
        w = np.where(stop[:, None], np.nan, w)
        return BodyCommand(np.zeros((len(actions), 3)), w, stop, c.time_step)


class DiscreteMode(ActionMode):
    name = "discrete"

    def _space(self) -> spaces.Discrete:
        return spaces.Discrete(len(DISCRETE_ACTIONS))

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
    "ActionMode",
    "BodyCommand",
    "DISCRETE_ACTIONS",
    "STOP",
    "MOVE_FORWARD",
    "TURN_LEFT",
    "TURN_RIGHT",
    "make_action_mode",
]
