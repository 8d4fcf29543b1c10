"""The house generator's parameters: one frozen, validated dataclass (:class:`HouseParams`)
with the defaults and the allowed range of every field in one place (:data:`ALLOWED`).

Every range field is a ``(low, high)`` pair the generator draws from uniformly; a bad value
raises :class:`HouseParamsError` naming the field, the value and the allowed range.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

from armp_nav.errors import ArmpNavError, InvalidConfigError

#: bumped whenever the same seed and parameters would give other geometry or files
GENERATOR_VERSION = 1

#: the largest rise (m) the robot climbs (the navmesh's default ``agent_max_climb``):
#: a stair riser above it is refused
ROBOT_MAX_CLIMB = 0.22

STAIR_KINDS: tuple[str, ...] = ("straight", "L", "U")
STAIRWELL_KINDS: tuple[str, ...] = ("open", "walled")


class HouseParamsError(InvalidConfigError):
    """A :class:`HouseParams` field is of the wrong type or outside its allowed range."""


class HouseRejectedError(ArmpNavError):
    """Every attempt at a house (its sub-seeds) failed a check; ``reasons`` says why, one per attempt."""

    def __init__(self, message: str, reasons: list[str]):
        super().__init__(message)
        self.reasons = reasons


#: field -> (allowed low, allowed high, unit): each drawn range must lie inside it
ALLOWED: dict[str, tuple[float, float, str]] = {
    "floors": (1, 3, "floors"),
    "storey_height": (2.0, 3.5, "m"),
    "riser": (0.10, ROBOT_MAX_CLIMB, "m"),
    "tread": (0.25, 0.32, "m"),
    "stair_width": (0.9, 1.4, "m"),
    "door_width": (0.8, 1.2, "m"),
    "corridor_width": (1.2, 2.0, "m"),
    "room_width": (2.8, 6.0, "m"),
    "room_depth": (3.5, 6.0, "m"),
    "house_length": (8.0, 30.0, "m"),
    "furniture_per_room": (0, 6, "pieces"),
    "ramp_angle": (5.0, 15.0, "degrees"),
    "ramp_rise": (0.3, 0.6, "m"),
    "ramp_width": (0.9, 1.4, "m"),
    "obstacle_height": (0.15, 0.25, "m"),
    "obstacle_depth": (0.3, 0.5, "m"),
}
#: the range fields that hold whole numbers
INT_FIELDS = ("floors", "furniture_per_room")
#: probability fields, each in [0, 1]
PROBABILITIES = ("ramp_probability", "obstacle_probability", "walled_probability", "side_door_probability")


@dataclass(frozen=True)
class HouseParams:
    """What the generator draws a house from (all lengths in m, angles in degrees).

    floors : (low, high) number of floors, in [1, 3].
    storey_height : floor-to-floor height aimed at; the real one is a whole number of risers.
    riser, tread, stair_width : every staircase's riser height (at most the robot's climb,
        :data:`ROBOT_MAX_CLIMB`), tread depth and clear width.
    stair_kinds : the kinds drawn from (:data:`STAIR_KINDS`); stairwell open (railings) or walled
        with probability ``walled_probability``.
    door_width : clear width of every doorway.  corridor_width / room_depth : clear widths.
    room_width : clear width of the plain rooms along the corridor.  house_length : along x.
    furniture_per_room : pieces per plain room.
    ramp_probability : chance that a house has a ramp onto a raised platform (ramp_angle,
        ramp_rise, ramp_width).
    obstacle_probability : chance, per floor, of a jumpable obstacle wall to wall across the
        corridor (obstacle_height, obstacle_depth along the corridor).
    side_door_probability : chance of a doorway between two neighbouring plain rooms.
    max_attempts : sub-seeds tried before a house is rejected.
    episodes : PointNav episodes per house.
    """

    floors: tuple[int, int] = (1, 3)
    storey_height: tuple[float, float] = (2.4, 2.9)
    riser: tuple[float, float] = (0.12, 0.21)
    tread: tuple[float, float] = (0.25, 0.32)
    stair_width: tuple[float, float] = (0.9, 1.4)
    stair_kinds: tuple[str, ...] = STAIR_KINDS
    walled_probability: float = 0.5
    door_width: tuple[float, float] = (0.8, 1.2)
    corridor_width: tuple[float, float] = (1.2, 1.8)
    room_width: tuple[float, float] = (2.8, 5.0)
    room_depth: tuple[float, float] = (3.5, 5.0)
    house_length: tuple[float, float] = (10.0, 18.0)
    furniture_per_room: tuple[int, int] = (1, 4)
    ramp_probability: float = 0.5
    ramp_angle: tuple[float, float] = (8.0, 15.0)
    ramp_rise: tuple[float, float] = (0.3, 0.5)
    ramp_width: tuple[float, float] = (0.9, 1.4)
    obstacle_probability: float = 0.4
    obstacle_height: tuple[float, float] = (0.15, 0.25)
    obstacle_depth: tuple[float, float] = (0.3, 0.5)
    side_door_probability: float = 0.3
    max_attempts: int = 8
    episodes: int = 20

    def __post_init__(self) -> None:
        for name, (lo_ok, hi_ok, unit) in ALLOWED.items():
            object.__setattr__(self, name, _range(name, getattr(self, name), lo_ok, hi_ok, unit, name in INT_FIELDS))
        for name in PROBABILITIES:
            v = _number(name, getattr(self, name))
            if not 0.0 <= v <= 1.0:
                raise HouseParamsError(f"HouseParams.{name} must be a probability in [0, 1], got {v!r}")
            object.__setattr__(self, name, v)
        for name, lo in (("max_attempts", 1), ("episodes", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise HouseParamsError(f"HouseParams.{name} must be an int >= {lo}, got {v!r}")
        kinds = self.stair_kinds
        if isinstance(kinds, str) or not isinstance(kinds, (tuple, list)) or not kinds:
            raise HouseParamsError(f"HouseParams.stair_kinds must be a non-empty tuple of {STAIR_KINDS}, got {kinds!r}")
        bad = [k for k in kinds if k not in STAIR_KINDS]
        if bad or len(set(kinds)) != len(kinds):
            raise HouseParamsError(
                f"HouseParams.stair_kinds must name distinct kinds from {STAIR_KINDS}, got {tuple(kinds)!r}")
        object.__setattr__(self, "stair_kinds", tuple(kinds))

    def to_dict(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: dict) -> "HouseParams":
        if not isinstance(data, dict):
            raise HouseParamsError(f"HouseParams.from_dict expects a dict, got {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise HouseParamsError(f"HouseParams got unknown field(s) {unknown}; expected a subset of {sorted(known)}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})

    def navmesh_settings(self):
        """The bake settings of a generated house: the defaults, with ``agent_max_climb`` raised
        just over the highest obstacle so the navmesh crosses the jumpable obstacles (ARMP
        jumps them); the risers stay under :data:`ROBOT_MAX_CLIMB` either way."""
        import navmesh

        climb = max(navmesh.NavMeshSettings().agent_max_climb, round(self.obstacle_height[1] + 0.01, 6))
        return navmesh.NavMeshSettings(agent_max_climb=climb)


def _number(name: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise HouseParamsError(f"HouseParams.{name} must be a finite number, got {v!r}")
    return float(v)


def _range(name: str, value: Any, lo_ok: float, hi_ok: float, unit: str, integer: bool) -> tuple:
    allowed = f"[{lo_ok:g}, {hi_ok:g}] {unit}"
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
        raise HouseParamsError(f"HouseParams.{name} must be a (low, high) pair within {allowed}, got {value!r}")
    out = []
    for v in value:
        if integer:
            if isinstance(v, bool) or not isinstance(v, int):
                raise HouseParamsError(f"HouseParams.{name} must hold whole numbers within {allowed}, got {value!r}")
            out.append(int(v))
        else:
            out.append(_number(name, v))
    lo, hi = out
    if lo > hi:
        raise HouseParamsError(f"HouseParams.{name} = {tuple(value)!r}: low is above high (allowed {allowed})")
    if lo < lo_ok or hi > hi_ok:
        extra = " (the robot's climb, ROBOT_MAX_CLIMB)" if name == "riser" else ""
        raise HouseParamsError(f"HouseParams.{name} = {tuple(value)!r} is outside the allowed range {allowed}{extra}")
    return (lo, hi)


__all__ = ["HouseParams", "HouseParamsError", "HouseRejectedError", "ALLOWED", "STAIR_KINDS", "STAIRWELL_KINDS",
           "ROBOT_MAX_CLIMB", "GENERATOR_VERSION"]
