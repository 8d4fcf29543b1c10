"""Action modes: a gymnasium space each, and the batched :class:`BodyCommand` an action becomes.

Every backend receives the same :class:`BodyCommand`, so a mode means the same thing
whether the robot teleports or walks.  An action is checked before anything moves:
a wrong shape, a non-numeric, boolean or complex array, NaN or inf raises
:class:`~armp_nav.errors.InvalidCommandError` naming the action and the space.

* ``velocity`` — Habitat's ``VelocityAction``: a ``Box(-1, 1, (3,), float32)`` of
  (forward, lateral, yaw rate).  Each input ``u`` is first clipped to [-1, 1] (finite
  values outside the box are clipped, as Habitat does) and then mapped as
  ``v = lo + (u + 1) / 2 * (hi - lo)`` onto ``EnvConfig.lin_vel_range``,
  ``lat_vel_range`` and ``ang_vel_range``.  So ``u = -1`` is the range's low end and
  ``u = 0`` its middle: with the defaults ``[0, 0, 0]`` walks forward at 0.25 m/s and
  does not turn.  When every ``|v|`` is below its threshold (``min_abs_lin_speed``,
  ``min_abs_ang_speed``) the action is STOP, which ends the episode.  With the default
  ranges ((-0.5, 1.0) m/s, (-0.4, 0.4) m/s, (-1, 1) rad/s; thresholds 0.025 m/s and
  1 degree/s) STOP is ``u = (-1/3, 0, 0)`` (v = 0) and every input with
  ``|u0 + 1/3| < 1/30``, ``|u1| < 1/16`` and ``|u2| < pi/180``.  Motion lasts
  ``time_step`` seconds.
* ``discrete`` — ``Discrete(4)``: 0 STOP, 1 MOVE_FORWARD (``forward_step_size``),
  2 TURN_LEFT, 3 TURN_RIGHT (``turn_angle``), expressed as the body velocity that
  covers them in ``time_step``.  Integers (or integral floats) only.
* ``waypoint`` — a ``Box(-1, 1, (2,), float32)``: a target ``(dx, dy)`` in the robot
  frame (x forward, y left), each input clipped to [-1, 1] and multiplied by
  ``waypoint_range`` metres; a target within ``min_waypoint_distance`` is STOP.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from gymnasium import spaces

from armp_nav.errors import InvalidCommandError
from armp_nav.sim import _kernels as K
from armp_nav.sim.config import EnvConfig

STOP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT = 0, 1, 2, 3
DISCRETE_ACTIONS: tuple[str, ...] = ("STOP", "MOVE_FORWARD", "TURN_LEFT", "TURN_RIGHT")


class BodyCommand(NamedTuple):
    """What ``n`` robots are asked to do during one env step (arrays; :func:`body_command`
    builds one and fills ``bearing``).

    velocity : (n, 3) float, robot frame: forward m/s, lateral (left) m/s, yaw rate rad/s;
        zero where ``waypoint`` is used.
    waypoint : (n, 2) float, robot frame, metres; NaN where ``velocity`` is used.
    stop : (n,) bool, the agent called STOP (it does not move).
    duration : seconds of motion.
    bearing : (n,) the waypoint's direction in the robot frame, rad (numpy's
        ``arctan2(dy, dx)``; NaN where no waypoint is used).
    """

    velocity: np.ndarray
    waypoint: np.ndarray
    stop: np.ndarray
    duration: float
    bearing: np.ndarray

    @property
    def n(self) -> int:
        return len(self.stop)

    @property
    def uses_waypoint(self) -> np.ndarray:
        return ~np.isnan(self.waypoint[:, 0])


def body_command(velocity: np.ndarray, waypoint: np.ndarray, stop: np.ndarray, duration: float) -> BodyCommand:
    """A :class:`BodyCommand` from its arrays, ``bearing`` computed from ``waypoint``."""
    waypoint = np.asarray(waypoint, float)
    return BodyCommand(np.asarray(velocity, float), waypoint, np.asarray(stop, np.bool_), float(duration),
                       np.arctan2(waypoint[:, 1], waypoint[:, 0]))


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


_KERNEL_DTYPES = (np.dtype(np.float32), np.dtype(np.float64))


def _numeric(action, what: str, bad) -> np.ndarray:
    """``action`` as an array of real numbers (ints or floats, not bool / complex / str)."""
    try:
        a = np.asarray(action)
    except (TypeError, ValueError) as exc:
        raise bad(f"must be numbers, could not convert {action!r}") from exc
    if a.dtype.kind not in "fiu":
        kind = {"b": "booleans", "c": "complex numbers", "O": "Python objects", "U": "strings", "S": "bytes"}
        raise bad(f"must be real numbers ({what}), got {kind.get(a.dtype.kind, a.dtype.name)}: {action!r}")
    return a


class ActionMode:
    """One action mode: its space and ``validate`` (action(s) -> checked (n, d) array)
    then ``to_command`` (checked array -> :class:`BodyCommand`)."""

    name = ""

    def __init__(self, cfg: EnvConfig) -> None:
        self.cfg = cfg
        self.space = self._space()
        self._nan: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def _space(self) -> spaces.Space:  # pragma: no cover - abstract
        raise NotImplementedError

    def validate(self, action, n: int | None = None) -> np.ndarray:
        """One action (``n`` None) or a batch of ``n`` -> (n or 1, ...) array; bad input
        raises :class:`InvalidCommandError` naming the action space."""
        raise NotImplementedError

    def to_command(self, actions: np.ndarray) -> BodyCommand:
        raise NotImplementedError

    def _bad(self, what: str) -> InvalidCommandError:
        return InvalidCommandError(f"{self.name} action {what}; the action space is {self.space}")

    def _unused(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Read-only NaN ``(n, 2)`` waypoints and ``(n,)`` bearings for commands without waypoints."""
        got = self._nan.get(n)
        if got is None:
            w, b = np.full((n, 2), np.nan), np.full(n, np.nan)
            w.flags.writeable = b.flags.writeable = False
            got = self._nan[n] = (w, b)
        return got


class _BoxMode(ActionMode):
    dims = 0

    def _space(self) -> spaces.Box:
        return ActionBox(-1.0, 1.0, shape=(self.dims,), dtype=np.float32)

    def validate(self, action, n: int | None = None) -> np.ndarray:
        a = _numeric(action, f"{self.dims} per action", self._bad)
        want = (self.dims,) if n is None else (n, self.dims)
        if a.shape != want:
            raise self._bad(f"must have shape {want}, got {a.shape}")
        a = a.reshape(-1, self.dims)
        if a.dtype not in _KERNEL_DTYPES:  # other ints, float16, non-native byte order
            a = a.astype(np.float64)
        out = np.empty(a.shape)
        if K.clip_unit(a, out) >= 0:
            raise self._bad(f"holds NaN or inf: {np.round(a, 4).tolist()}")
        return out


class VelocityMode(_BoxMode):
    name = "velocity"
    dims = 3

    def __init__(self, cfg: EnvConfig) -> None:
        super().__init__(cfg)
        ranges = (cfg.lin_vel_range, cfg.lat_vel_range, cfg.ang_vel_range)
        self._lo = np.array([lo for lo, _ in ranges])
        self._span = np.array([hi - lo for lo, hi in ranges])
        self._min_speed = np.array([cfg.min_abs_lin_speed, cfg.min_abs_lin_speed, cfg.min_abs_ang_speed])

    def to_command(self, actions: np.ndarray) -> BodyCommand:
        n = len(actions)
        v, stop = np.empty((n, 3)), np.empty(n, np.bool_)
        K.velocity_command(actions, self._lo, self._span, self._min_speed, v, stop)
        w, b = self._unused(n)
        return BodyCommand(v, w, stop, self.cfg.time_step, b)


class WaypointMode(_BoxMode):
    name = "waypoint"
    dims = 2

    def to_command(self, actions: np.ndarray) -> BodyCommand:
        c = self.cfg
        n = len(actions)
        w, stop = np.empty((n, 2)), np.empty(n, np.bool_)
        K.waypoint_command(actions, c.waypoint_range, c.min_waypoint_distance, w, stop)
        # numpy's arctan2 (its SIMD loops and libm's atan2 differ in the last bit)
        return BodyCommand(np.zeros((n, 3)), w, stop, c.time_step, np.arctan2(w[:, 1], w[:, 0]))


class DiscreteMode(ActionMode):
    name = "discrete"

    def _space(self) -> spaces.Discrete:
        return spaces.Discrete(len(DISCRETE_ACTIONS))

    def validate(self, action, n: int | None = None) -> np.ndarray:
        a = _numeric(action, f"an int in 0..3: {', '.join(DISCRETE_ACTIONS)}", self._bad)
        want = () if n is None else (n,)
        if a.shape != want:
            raise self._bad(f"must have shape {want} (an int in 0..3: {', '.join(DISCRETE_ACTIONS)}), got {a.shape}")
        if a.dtype.kind == "f":
            if not np.isfinite(a).all():
                raise self._bad(f"holds NaN or inf: {a.tolist()}")
            if not np.all(a == np.round(a)):
                raise self._bad(f"must be integers, got {a.tolist()}")
        if ((a < 0) | (a >= len(DISCRETE_ACTIONS))).any():
            raise self._bad(f"must be in 0..3 ({', '.join(DISCRETE_ACTIONS)}), got {a.tolist()}")
        return a.astype(np.int64).reshape(-1)

    def to_command(self, actions: np.ndarray) -> BodyCommand:
        c = self.cfg
        n = len(actions)
        v, stop = np.empty((n, 3)), np.empty(n, np.bool_)
        K.discrete_command(actions, c.forward_step_size / c.time_step, c.turn_angle / c.time_step, v, stop)
        w, b = self._unused(n)
        return BodyCommand(v, w, stop, c.time_step, b)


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
    "body_command",
    "DISCRETE_ACTIONS",
    "STOP",
    "MOVE_FORWARD",
    "TURN_LEFT",
    "TURN_RIGHT",
    "make_action_mode",
]
