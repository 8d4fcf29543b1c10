"""High-level commands and the target trajectories they make.

Every command turns, per robot, into a target over the next second at 30 Hz:
heading ``yaw (n, F)`` and planar velocity ``vel (n, F, 2)`` world, plus positions
``pos (n, F, 2)`` world, for frames 1..F = 30 after now. The planner samples them at
``features.FUTURE_OFFSETS``, holds them on the navmesh and blends them with ARMP's
predicted future (:mod:`armp_nav.motion.blending`).

* :class:`VelocityCommand` (vx, vy, yaw_rate): local-frame velocity, integrated as a
  unicycle (exactly: the arc's chord).
* :class:`VelocityCommands` (v (n, 3)): n velocity commands as one array (no
  per-robot objects; the same targets as the n :class:`VelocityCommand`).
* :class:`HeadingCommand` (heading, speed): face a world heading (turning at most
  ``max_turn_rate``) and walk forward at ``speed``.
* :class:`PathCommand` (points (m, 3), speed): follow a polyline (e.g. RRT* or
  ``NavMesh.find_path``) at ``speed``, slowing to a stop at its end.

Commands validate on construction and raise :class:`InvalidCommandError` for
NaN / inf, wrong shapes or negative speeds. Velocity and heading commands take real
numbers only (``int`` / ``float`` / numpy scalars; not bool, complex or strings) within
documented ranges (:mod:`armp_nav.motion.validate`), refused, never clipped, outside them:

=====================================  ==========================================
``VelocityCommand.vx``, ``vy``         ``hypot(vx, vy) <= MAX_SPEED`` (2 m/s)
``VelocityCommand.yaw_rate``           ``|yaw_rate| <= MAX_YAW_RATE`` (pi rad/s)
``VelocityCommands.v`` (n, 3)          the same, per row (the error names the row)
``HeadingCommand.heading``             ``|heading| <= MAX_ANGLE`` (1e6 rad)
``HeadingCommand.speed``               ``0 <= speed <= MAX_SPEED`` (2 m/s)
``HeadingCommand.max_turn_rate``       ``0 < max_turn_rate <= MAX_YAW_RATE`` (pi rad/s)
=====================================  ==========================================

(The motion library covers up to 0.8 m/s forward, 0.25 m/s sideways and 0.8 rad/s.)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from armp_nav.errors import InvalidCommandError
from armp_nav.motion.features import DT, FPS
from armp_nav.motion.validate import MAX_ANGLE, MAX_SPEED, MAX_YAW_RATE, real

HORIZON = int(round(FPS))  # frames in the 1 s target horizon
_Z = np.arange(1, HORIZON + 1) * DT  # (F,) s


def _finite_scalar(name: str, v) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError) as exc:
        raise InvalidCommandError(f"{name} must be a real number, got {v!r}") from exc
    if not np.isfinite(f):
        raise InvalidCommandError(f"{name} must be finite, got {f!r}")
    return f


@dataclass(frozen=True)
class VelocityCommand:
    """Body-frame planar velocity ``vx`` (forward), ``vy`` (left), m/s, and ``yaw_rate``, rad/s.

    Ranges: ``hypot(vx, vy) <= MAX_SPEED`` (2 m/s), ``|yaw_rate| <= MAX_YAW_RATE`` (pi rad/s);
    outside them, or for NaN / inf / a non-real value, :class:`InvalidCommandError`."""

    vx: float = 0.0
    vy: float = 0.0
    yaw_rate: float = 0.0

    def __post_init__(self) -> None:
        for n in ("vx", "vy"):
            object.__setattr__(self, n, real(f"VelocityCommand.{n}", getattr(self, n), -MAX_SPEED, MAX_SPEED,
                                             unit="m/s"))
        object.__setattr__(self, "yaw_rate", real("VelocityCommand.yaw_rate", self.yaw_rate, -MAX_YAW_RATE,
                                                  MAX_YAW_RATE, unit="rad/s"))
        if np.hypot(self.vx, self.vy) > MAX_SPEED:
            raise InvalidCommandError(f"VelocityCommand planar speed hypot(vx, vy) must be <= {MAX_SPEED:g} m/s, "
                                      f"got {np.hypot(self.vx, self.vy):g} (vx={self.vx}, vy={self.vy})")


@dataclass(frozen=True, eq=False)
class VelocityCommands:
    """``n`` body-frame velocity commands as one array: ``v (n, 3)`` float, per robot
    (vx forward m/s, vy left m/s, yaw_rate rad/s), robot frame. What ``[VelocityCommand(*row)
    for row in v]`` asks, without the per-robot objects: :meth:`ARMP.step` feeds the
    columns straight to the target computation (the same frames, bit for bit).

    The ranges of :class:`VelocityCommand`, checked for every row at once; a bad row gives
    :class:`InvalidCommandError` naming the first such robot index. ``v`` is copied
    (float64, read-only)."""

    v: np.ndarray

    def __post_init__(self) -> None:
        try:
            a = np.asarray(self.v)
        except (TypeError, ValueError) as exc:
            raise InvalidCommandError(f"VelocityCommands.v must be numbers of shape (n, 3): {exc}") from None
        if a.dtype.kind not in "iuf":
            raise InvalidCommandError(f"VelocityCommands.v must hold real numbers (int or float), got dtype {a.dtype}")
        if a.ndim != 2 or a.shape[1] != 3:
            raise InvalidCommandError(f"VelocityCommands.v must have shape (n, 3) (vx, vy, yaw_rate per robot), "
                                      f"got {a.shape}")
        a = np.array(a, dtype=np.float64)
        bad = ~np.isfinite(a).all(1)
        if bad.any():
            i = int(np.argmax(bad))
            raise InvalidCommandError(f"VelocityCommands.v[{i}] must be finite, got {a[i].tolist()}")
        checks = (
            (np.abs(a[:, 0]) > MAX_SPEED, 0, "vx", MAX_SPEED, "m/s"),
            (np.abs(a[:, 1]) > MAX_SPEED, 1, "vy", MAX_SPEED, "m/s"),
            (np.abs(a[:, 2]) > MAX_YAW_RATE, 2, "yaw_rate", MAX_YAW_RATE, "rad/s"),
        )
        for bad, j, name, hi, unit in checks:
            if bad.any():
                i = int(np.argmax(bad))
                raise InvalidCommandError(f"VelocityCommands.v[{i}] {name} must be >= {-hi:g} and <= {hi:g} {unit}, "
                                          f"got {a[i, j]!r} (robot {i})")
        speed = np.hypot(a[:, 0], a[:, 1])
        bad = speed > MAX_SPEED
        if bad.any():
            i = int(np.argmax(bad))
            raise InvalidCommandError(f"VelocityCommands.v[{i}] planar speed hypot(vx, vy) must be <= {MAX_SPEED:g} "
                                      f"m/s, got {speed[i]:g} (vx={a[i, 0]}, vy={a[i, 1]}, robot {i})")
        a.setflags(write=False)
        object.__setattr__(self, "v", a)

    def __len__(self) -> int:
        return len(self.v)

    @classmethod
    def of(cls, commands) -> "VelocityCommands":
        """The array form of a sequence of :class:`VelocityCommand`."""
        return cls(np.array([(c.vx, c.vy, c.yaw_rate) for c in commands], dtype=np.float64).reshape(-1, 3))


@dataclass(frozen=True)
class HeadingCommand:
    """Turn to world ``heading`` (rad, 0 = +x) at up to ``max_turn_rate`` rad/s and walk
    forward at ``speed`` m/s.

    Ranges: ``|heading| <= MAX_ANGLE`` (1e6 rad), ``0 <= speed <= MAX_SPEED`` (2 m/s),
    ``0 < max_turn_rate <= MAX_YAW_RATE`` (pi rad/s); else :class:`InvalidCommandError`."""

    heading: float
    speed: float = 0.0
    max_turn_rate: float = 0.8

    def __post_init__(self) -> None:
        object.__setattr__(self, "heading", real("HeadingCommand.heading", self.heading, -MAX_ANGLE, MAX_ANGLE,
                                                 unit="rad"))
        object.__setattr__(self, "speed", real("HeadingCommand.speed", self.speed, 0.0, MAX_SPEED, unit="m/s"))
        rate = real("HeadingCommand.max_turn_rate", self.max_turn_rate, 0.0, MAX_YAW_RATE, unit="rad/s")
        if rate <= 0:
            raise InvalidCommandError(f"HeadingCommand.max_turn_rate must be > 0 rad/s, got {rate}")
        object.__setattr__(self, "max_turn_rate", rate)


@dataclass(frozen=True, eq=False)
class PathCommand:
    """Follow the polyline ``points`` (m, 3) world (m >= 2, or 1 to walk to a point) at
    ``speed`` m/s, facing along it; stop at its end.

    The heading turns toward the path's at most ``max_turn_rate`` rad/s (0.8, the
    library's fastest turn) and the walk slows with the heading error, to a turn in
    place beyond ``turn_in_place`` rad: a path that starts behind the robot is a turn
    and then a walk, not a backward dash with an instant about-face (which the motion
    library never shows)."""

    points: np.ndarray
    speed: float = 0.3
    max_turn_rate: float = 0.8
    turn_in_place: float = float(np.radians(60.0))
    cum: np.ndarray = field(init=False, repr=False)  # (m,) arc length at each point (xy)
    # per segment j (points j -> j + 1), computed once so that a query touches only the
    # segments near it: start xy, direction b - a, squared length (>= 1e-12), its root, and
    # the running max of where each segment ends (cum_j + length_j), for the binary searches
    _seg: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        try:
            p = np.array(self.points, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidCommandError(f"PathCommand.points must be numbers of shape (m, 3): {exc}") from exc
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 1:
            raise InvalidCommandError(f"PathCommand.points must have shape (m, 3) with m >= 1, got {p.shape}")
        if not np.isfinite(p).all():
            raise InvalidCommandError("PathCommand.points holds NaN or inf; expected finite world coordinates")
        speed = _finite_scalar("PathCommand.speed", self.speed)
        if speed < 0:
            raise InvalidCommandError(f"PathCommand.speed must be >= 0 m/s, got {speed}")
        keep = np.r_[True, np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1) > 1e-9]
        p = p[keep]
        p.setflags(write=False)
        object.__setattr__(self, "points", p)
        object.__setattr__(self, "speed", speed)
        rate = _finite_scalar("PathCommand.max_turn_rate", self.max_turn_rate)
        if rate <= 0:
            raise InvalidCommandError(f"PathCommand.max_turn_rate must be > 0 rad/s, got {rate}")
        tip = _finite_scalar("PathCommand.turn_in_place", self.turn_in_place)
        if not 0 < tip <= np.pi:
            raise InvalidCommandError(f"PathCommand.turn_in_place must be in (0, pi] rad, got {tip}")
        object.__setattr__(self, "max_turn_rate", rate)
        object.__setattr__(self, "turn_in_place", tip)
        cum = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1))]
        cum.setflags(write=False)
        object.__setattr__(self, "cum", cum)
        a = np.ascontiguousarray(p[:-1, :2])
        ab = np.ascontiguousarray(p[1:, :2] - a)
        L2 = np.maximum((ab ** 2).sum(1), 1e-12)
        seg_len = np.sqrt(L2)
        seg_hi = np.maximum.accumulate(cum[:-1] + seg_len) if len(a) else np.zeros(0)
        cols = (np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1]))
        object.__setattr__(self, "_seg", (a, ab, L2, seg_len, seg_hi, np.ascontiguousarray(cum[:-1])) + cols)

    @property
    def length(self) -> float:
        return float(self.cum[-1])

    def at(self, s: np.ndarray) -> np.ndarray:
        """(..., 2) xy at arc lengths ``s`` (clamped to the path): linear interpolation
        between the points around them (only those: the cost does not grow with m)."""
        if len(self.points) == 1:
            return np.broadcast_to(self.points[0, :2], np.shape(s) + (2,)).copy()
        s = np.clip(s, 0.0, self.length)
        cum, px, py = self.cum, self._seg[6], self._seg[7]
        lo = max(int(np.searchsorted(cum, np.min(s), "right")) - 1, 0)  # last point at or before min(s)
        hi = int(np.searchsorted(cum, np.max(s), "left")) + 1  # past the first point at or after max(s)
        x = np.interp(s, cum[lo:hi], px[lo:hi])
        y = np.interp(s, cum[lo:hi], py[lo:hi])
        return np.stack([x, y], -1)

    def project(self, xy: np.ndarray, s_lo: float, s_hi: float) -> float:
        """Arc length of the point of the path within [s_lo, s_hi] nearest ``xy (2,)``
        (the first such point in the path's order on a tie).

        Each segment's nearest point, clipped to [s_lo, s_hi], is a candidate; a segment
        that ends by ``s_lo`` can only give ``s_lo`` and one that starts at ``s_hi`` or later
        only ``s_hi``, so those stand in as one candidate each, in the same order, and only
        the segments between them (binary search) are measured: the answer is that of all
        segments, at a cost that grows with the window, not with the path."""
        if len(self.points) == 1:
            return 0.0
        if s_hi <= s_lo:  # every candidate is clipped to s_hi
            return float(s_hi)
        a, ab, L2, seg_len, seg_hi, seg_lo = self._seg[:6]
        m = len(a)
        j0 = int(np.searchsorted(seg_hi, s_lo, "right"))  # segments before j0 end by s_lo
        j1 = int(np.searchsorted(seg_lo, s_hi, "left"))  # segments from j1 on start at s_hi or later
        u = np.clip(((xy - a[j0:j1]) * ab[j0:j1]).sum(1) / L2[j0:j1], 0.0, 1.0)
        s = seg_lo[j0:j1] + u * seg_len[j0:j1]
        if j0 > 0 or j1 < m:
            s = np.concatenate([[s_lo] if j0 > 0 else [], s, [s_hi] if j1 < m else []])
        s = np.clip(s, s_lo, s_hi)
        d = np.linalg.norm(self.at(s) - xy, axis=1)
        return float(s[int(np.argmin(d))])


Command = VelocityCommand | HeadingCommand | PathCommand
COMMAND_TYPES = (VelocityCommand, HeadingCommand, PathCommand)


def as_commands(command, n: int) -> list:
    """One command for all ``n`` robots, or a sequence of ``n`` commands -> list of n."""
    if isinstance(command, COMMAND_TYPES):
        return [command] * n
    if isinstance(command, (list, tuple)):
        for c in command:
            if not isinstance(c, COMMAND_TYPES):
                raise InvalidCommandError(f"a command must be one of {[t.__name__ for t in COMMAND_TYPES]}, "
                                          f"got {type(c).__name__} in a {type(command).__name__}")
        if len(command) != n:
            raise InvalidCommandError(f"got {len(command)} commands for {n} robots; give one command or {n}")
        return list(command)
    raise InvalidCommandError(f"command must be one of {[t.__name__ for t in COMMAND_TYPES]} or a list of them, "
                              f"got {type(command).__name__}")


def _integrate(xy0: np.ndarray, yaw: np.ndarray, vel: np.ndarray) -> np.ndarray:
    """Positions (n, F, 2) from start (n, 2) and world velocities (n, F, 2) (one step per frame)."""
    return xy0[:, None, :] + np.cumsum(vel, axis=1) * DT


def velocity_targets(xy0: np.ndarray, yaw0: np.ndarray, vx: np.ndarray, vy: np.ndarray, wz: np.ndarray,
                     frames: np.ndarray | None = None):
    """Unicycle target for velocity commands, exact: the chord of the arc.

    xy0 (n, 2), yaw0 (n,) world; vx, vy, wz (n,). Returns pos, yaw, vel: (n, F, 2), (n, F), (n, F, 2).
    frames : optional (F',) indices into the F horizon frames (0 = frame 1): only those
    are computed (each sample is independent of the others, so the values are the same).
    """
    z = (_Z if frames is None else _Z[frames])[None, :]
    yaw = yaw0[:, None] + wz[:, None] * z
    half = 0.5 * wz[:, None] * z
    chord = z * np.sinc(half / np.pi)  # z * sin(half) / half
    mid = yaw0[:, None] + half
    c, s = np.cos(mid), np.sin(mid)
    pos = xy0[:, None, :] + chord[..., None] * np.stack([c * vx[:, None] - s * vy[:, None],
                                                         s * vx[:, None] + c * vy[:, None]], -1)
    cy, sy = np.cos(yaw), np.sin(yaw)
    vel = np.stack([cy * vx[:, None] - sy * vy[:, None], sy * vx[:, None] + cy * vy[:, None]], -1)
    return pos, yaw, vel


def heading_targets(xy0, yaw0, heading, speed, max_rate):
    """Turn toward ``heading (n,)`` at up to ``max_rate (n,)`` while walking forward at ``speed (n,)``."""
    d = (heading - yaw0 + np.pi) % (2 * np.pi) - np.pi
    yaw = yaw0[:, None] + np.sign(d)[:, None] * np.minimum(np.abs(d)[:, None], max_rate[:, None] * _Z[None, :])
    vel = speed[:, None, None] * np.stack([np.cos(yaw), np.sin(yaw)], -1)
    return _integrate(xy0, yaw, vel), yaw, vel


def _ease(cmd: PathCommand, s: float, x: np.ndarray, brake: float) -> np.ndarray:
    """Arc length advanced for nominal advances ``x`` from progress ``s``, easing into the
    end (see :func:`path_targets`)."""
    r = max(cmd.length - s, 0.0)
    if r <= 1e-6:
        return np.zeros_like(x)
    b = min(brake, r)
    knee = r - b
    return np.where(x <= knee, x, r - b * np.exp(-(x - knee) / b))


def _path_yaw(cmd: PathCommand, sk: np.ndarray, yaw0: float, lookahead: float) -> np.ndarray:
    """Path heading (looking ``lookahead`` m ahead) at arc lengths ``sk``, unwrapped near ``yaw0``."""
    ahead = cmd.at(sk + lookahead) - cmd.at(np.maximum(sk - 0.05, 0.0))
    ok = np.linalg.norm(ahead, axis=-1) > 1e-6
    yaw = np.where(ok, np.arctan2(ahead[:, 1], ahead[:, 0]), yaw0)
    return yaw0 + np.unwrap(np.r_[0.0, (yaw - yaw0 + np.pi) % (2 * np.pi) - np.pi])[1:]


def path_targets(cmd: PathCommand, yaw0: float, s: float, lookahead: float = 0.35, brake: float = 0.3,
                 speeds: np.ndarray | None = None):
    """One robot on ``cmd``'s path from progress ``s`` (arc length): pos, yaw, vel (1, F, ...).

    speeds : optional (F,) speed at each frame of the horizon instead of ``cmd.speed``
    (a jump's profile, :mod:`armp_nav.motion.jump`).

    Arc length advances at ``speed`` times a heading factor; within ``brake`` m of the
    end it eases in, ``ds = r - b exp(-(x - (r - b)) / b)`` past the knee ``x = r - b``
    (``x`` the nominal advance, ``r`` the remaining length, ``b = min(brake, r)``), so the
    target slows smoothly to a stop at the end. Headings look ``lookahead`` m along the
    path; the target heading turns toward it at most ``cmd.max_turn_rate`` and the
    heading factor, ``clip((cos e - cos e0) / (1 - cos e0), 0, 1)`` for the remaining
    heading error ``e`` (``e0 = cmd.turn_in_place``), holds the robot in place while it
    turns round.
    """
    speed = cmd.speed if speeds is None else np.asarray(speeds, dtype=float)
    ahead = cmd.speed * _Z if speeds is None else np.cumsum(speed * DT)
    nominal = _path_yaw(cmd, s + _ease(cmd, s, ahead, brake), yaw0, lookahead)
    lim = cmd.max_turn_rate * _Z
    yaw = yaw0 + np.clip(nominal - yaw0, -lim, lim)
    c0 = np.cos(cmd.turn_in_place)
    factor = np.clip((np.cos(nominal - yaw) - c0) / max(1.0 - c0, 1e-9), 0.0, 1.0)
    x = np.cumsum(speed * factor * DT)
    sk = s + _ease(cmd, s, x, brake)
    pos = cmd.at(sk)
    if not np.all(factor == 1.0):  # heading along the slower progress, still rate-limited
        nominal = _path_yaw(cmd, sk, yaw0, lookahead)
        yaw = yaw0 + np.clip(nominal - yaw0, -lim, lim)
    vel = np.diff(np.vstack([cmd.at(np.array([s])), pos]), axis=0) / DT
    return pos[None], yaw[None], vel[None]


__all__ = ["VelocityCommand", "VelocityCommands", "HeadingCommand", "PathCommand", "Command", "COMMAND_TYPES", "as_commands",
           "velocity_targets", "heading_targets", "path_targets", "HORIZON"]
