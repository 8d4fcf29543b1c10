"""``EnvConfig``: every option of the PointNav environment, validated, defaults in one place.

``gymnasium.make("armp_nav/PointNav-v0", **kwargs)`` passes its keyword arguments
here; an unknown name or value raises :class:`~armp_nav.errors.InvalidConfigError`
listing the valid ones (with a "did you mean" where one is close).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from armp_nav.errors import InvalidConfigError

MOTIONS: tuple[str, ...] = ("armp", "teleport")
ACTION_MODES: tuple[str, ...] = ("velocity", "discrete", "waypoint")
SENSORS: tuple[str, ...] = ("rgb", "depth", "pointgoal_with_gps_compass", "proprio")
RENDERERS: tuple[str, ...] = ("raster", "tiny", "egl")
SPLITS: tuple[str, ...] = ("same_floor", "cross_floor")
RENDER_MODES: tuple[str, ...] = ("rgb_array",)
#: ``scene_up_axis`` values: None (the format's convention; glTF y-up), "y", "z", "auto"
SCENE_UP_AXES: tuple[str | None, ...] = (None, "y", "z", "auto")


def did_you_mean(value: Any, choices: tuple[str, ...] | list[str]) -> str:
    close = difflib.get_close_matches(str(value), list(choices), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def check_choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    """``value`` if it is one of ``choices``, else InvalidConfigError listing them."""
    if not isinstance(value, str) or value not in choices:
        raise InvalidConfigError(
            f"{name}={value!r} is not valid; choose one of {', '.join(map(repr, choices))}{did_you_mean(value, choices)}"
        )
    return value


#: the fastest body velocity (m/s) and yaw rate (rad/s) an action may ask for
MAX_SPEED = 5.0
MAX_YAW_RATE = 2 * math.pi

#: every numeric field's closed range; a value outside it raises InvalidConfigError
RANGES: dict[str, tuple[float, float]] = {
    "time_step": (1.0 / 30.0, 10.0),  # at least one 30 Hz motion frame, at most 300
    "forward_step_size": (1e-3, 5.0),
    "turn_angle": (0.0, math.pi),
    "min_abs_lin_speed": (0.0, MAX_SPEED),
    "min_abs_ang_speed": (0.0, MAX_YAW_RATE),
    "waypoint_range": (1e-3, 10.0),
    "min_waypoint_distance": (0.0, 10.0),
    "waypoint_speed": (1e-3, MAX_SPEED),
    "success_distance": (1e-3, 100.0),
    "success_reward": (-1e6, 1e6),
    "slack_reward": (-1e6, 1e6),
    "hfov": (1e-3, 180.0),  # and below 180
    "max_depth": (1e-2, 1e4),
    "min_depth": (0.0, 1e4),  # and below max_depth
}
UNITS: dict[str, str] = {
    "time_step": "s", "forward_step_size": "m", "turn_angle": "rad", "min_abs_lin_speed": "m/s",
    "min_abs_ang_speed": "rad/s", "waypoint_range": "m", "min_waypoint_distance": "m", "waypoint_speed": "m/s",
    "success_distance": "m", "success_reward": "", "slack_reward": "", "hfov": "degrees (below 180)",
    "max_depth": "m", "min_depth": "m",
}


@dataclass(frozen=True)
class EnvConfig:
    """Options of ``armp_nav/PointNav-v0`` (metres, radians, seconds; z-up world).

    scene : shipped scene name or mesh path (``armp_nav.scenes.resolve``).
    motion : ``"armp"`` (full-body ARMP motion at 30 Hz, the default) or ``"teleport"`` (Habitat).
    action_mode : ``"velocity"`` (Habitat VelocityAction, 3 inputs in [-1, 1]: forward,
        lateral, yaw rate), ``"discrete"`` (STOP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT) or
        ``"waypoint"`` (a target (dx, dy) in the robot frame, inputs in [-1, 1] scaled by
        ``waypoint_range``).
    allow_sliding : filter positions with ``try_step`` (slide) or ``try_step_no_sliding`` (stop).
    time_step : seconds of motion per ``env.step`` (velocity and waypoint modes, and the
        duration ARMP gets for a discrete action).
    forward_step_size, turn_angle : the discrete actions (Habitat: 0.25 m, 10 degrees).
    lin_vel_range, lat_vel_range, ang_vel_range : velocity-mode ranges (m/s, m/s, rad/s)
        that inputs -1 .. 1 map onto.
    min_abs_lin_speed, min_abs_ang_speed : below both, a velocity action is STOP.
    waypoint_range : metres a waypoint input of 1 stands for; waypoints closer than
        ``min_waypoint_distance`` are STOP.  The robot walks toward a waypoint at
        ``waypoint_speed`` m/s (teleport: at most ``waypoint_speed * time_step`` per step,
        never past it; ARMP: a two-point ``PathCommand`` at that speed).
    success_distance, success_reward, slack_reward : Habitat PointNav reward/success.
    width, height, hfov : egocentric camera (pixels, degrees); ``max_depth`` metres.
    min_depth, normalize_depth : Habitat's depth sensor: depth clipped to
        ``[min_depth, max_depth]`` and, with ``normalize_depth``, mapped to [0, 1]
        (:mod:`armp_nav.sim.sensors`).
    sensors : observation keys to produce (subset of :data:`SENSORS`).
    renderer : ``"raster"`` (the compiled rasteriser :mod:`armp_nav.sim.raster`, TinyRenderer's
        frames several times faster), ``"tiny"`` (pybullet TinyRenderer, CPU) or ``"egl"``
        (plugin, falls back to TinyRenderer).  The third-person view is pybullet's always.
    episodes : an episode file (Habitat PointNav ``.json.gz``); None uses the scene's
        shipped set for ``split`` if there is one, else generates episodes on reset.
    split : ``"same_floor"`` or ``"cross_floor"`` (shipped sets and generated episodes); with
        ``dataset``, the dataset's split (``"train"``, ``"val"``, ...) that fills ``{split}``.
    dataset : a Habitat PointNav v1 dataset's top file (``.../v1/{split}/{split}.json.gz``,
        ``{split}`` filled with ``split``), read by ``armp_nav.datasets.PointNavDataset``;
        its episodes and scenes replace ``scene`` / ``episodes`` (give at most one of
        ``dataset`` and ``episodes``).
    scenes_dir : the folder the dataset's ``scene_id`` s are relative to, as habitat-lab's
        ``SCENES_DIR`` (a leading ``data/scene_datasets/`` is dropped); None takes them as written.
    scene_up_axis : how scene meshes are read where no habitat stage / scene dataset
        config says: None (glTF y-up by the spec, other formats z-up), ``"y"``, ``"z"``
        (Gibson / MP3D scans stored z-up) or ``"auto"`` (the flattest axis).
    iterator_options : with ``dataset``, habitat-lab's ``environment.iterator_options``
        for the episode order (a dict: ``cycle``, ``shuffle``, ``group_by_scene``,
        ``num_episode_sample``, ``max_scene_repeat_episodes``, ``max_scene_repeat_steps``,
        ``step_repetition_range``; habitat-lab's defaults for the rest,
        :data:`armp_nav.sim.episode_source.ITERATOR_DEFAULTS`); stored as sorted pairs.
    armp_model : ARMP weights path (None = the shipped model).
    constraint : how ARMP holds its target trajectory on the navmesh (``"slide" | "stop"``),
        derived from ``allow_sliding`` when None.
    render_mode : ``"rgb_array"`` or None.

    Ranges (closed; anything outside, NaN, inf, a bool or a non-number raises
    :class:`~armp_nav.errors.InvalidConfigError` at construction, before any work):
    ``time_step`` [1/30, 10] s (at least one 30 Hz motion frame); ``forward_step_size``
    [0.001, 5] m; ``turn_angle`` [0, pi] rad; ``forward_step_size / time_step`` at most
    5 m/s and ``turn_angle / time_step`` at most 2 pi rad/s; each end of
    ``lin_vel_range`` / ``lat_vel_range`` in [-5, 5] m/s and of ``ang_vel_range`` in
    [-2 pi, 2 pi] rad/s (low <= high); ``min_abs_lin_speed`` [0, 5] m/s;
    ``min_abs_ang_speed`` [0, 2 pi] rad/s; ``waypoint_range`` [0.001, 10] m;
    ``min_waypoint_distance`` [0, 10] m; ``waypoint_speed`` [0.001, 5] m/s;
    ``success_distance`` [0.001, 100] m; ``success_reward``, ``slack_reward``
    [-1e6, 1e6]; ``hfov`` (0, 180) degrees; ``max_depth`` [0.01, 10000] m;
    ``min_depth`` [0, max_depth) m; ``normalize_depth`` a bool;
    ``width``, ``height`` integers in [8, 4096] pixels.  See :data:`RANGES`.
    """

    scene: str = "two_story_house"
    motion: str = "armp"
    action_mode: str = "velocity"
    allow_sliding: bool = True
    time_step: float = 0.5
    forward_step_size: float = 0.25
    turn_angle: float = math.radians(10.0)
    lin_vel_range: tuple[float, float] = (-0.5, 1.0)
    lat_vel_range: tuple[float, float] = (-0.4, 0.4)
    ang_vel_range: tuple[float, float] = (-1.0, 1.0)
    min_abs_lin_speed: float = 0.025
    min_abs_ang_speed: float = math.radians(1.0)
    waypoint_range: float = 1.0
    min_waypoint_distance: float = 0.05
    waypoint_speed: float = 0.5
    success_distance: float = 0.2
    success_reward: float = 2.5
    slack_reward: float = -0.01
    width: int = 128
    height: int = 128
    hfov: float = 90.0
    max_depth: float = 10.0
    min_depth: float = 0.0
    normalize_depth: bool = False
    sensors: tuple[str, ...] = SENSORS
    renderer: str = "raster"
    episodes: str | None = None
    split: str = "same_floor"
    dataset: str | None = None
    scenes_dir: str | None = None
    scene_up_axis: str | None = None
    iterator_options: Any = None
    armp_model: str | None = None
    constraint: str | None = None
    render_mode: str | None = None

    def __post_init__(self) -> None:
        if isinstance(self.scene, Path):
            object.__setattr__(self, "scene", str(self.scene))
        if not isinstance(self.scene, str) or not self.scene:
            raise InvalidConfigError(f"scene must be a shipped scene name or a mesh path, got {self.scene!r}")
        check_choice("motion", self.motion, MOTIONS)
        check_choice("action_mode", self.action_mode, ACTION_MODES)
        check_choice("renderer", self.renderer, RENDERERS)
        for name in ("dataset", "scenes_dir"):
            v = getattr(self, name)
            if v is not None and (not isinstance(v, (str, Path)) or not str(v)):
                raise InvalidConfigError(f"{name} must be a path or None, got {type(v).__name__} {v!r}")
            if v is not None:
                object.__setattr__(self, name, str(v))
        if self.dataset is None:
            check_choice("split", self.split, SPLITS)
            if self.scenes_dir is not None:
                raise InvalidConfigError(f"scenes_dir={self.scenes_dir!r} is given without dataset=; it says where "
                                         "a Habitat dataset's scene_ids are, so pass dataset= too")
        elif not isinstance(self.split, str) or not self.split or "/" in self.split or "\\" in self.split:
            raise InvalidConfigError(f"split={self.split!r} must name the dataset's split (e.g. 'train', 'val'), "
                                     "a non-empty string without path separators")
        elif self.episodes is not None:
            raise InvalidConfigError(f"give dataset= or episodes=, not both (got dataset={self.dataset!r}, "
                                     f"episodes={self.episodes!r})")
        if self.iterator_options is not None:
            from armp_nav.sim.episode_source import iterator_options

            opts = self.iterator_options
            iterator_options(dict(opts) if isinstance(opts, (tuple, list)) else opts)  # unknown keys
            if self.dataset is None:
                raise InvalidConfigError("iterator_options order a dataset's episodes; pass dataset= too")
            object.__setattr__(self, "iterator_options", tuple(sorted(dict(opts).items())))
        if self.scene_up_axis not in SCENE_UP_AXES:
            raise InvalidConfigError(f"scene_up_axis={self.scene_up_axis!r} is not valid; choose one of None, 'y', "
                                     f"'z', 'auto'{did_you_mean(self.scene_up_axis, ('y', 'z', 'auto'))}")
        if self.render_mode is not None:
            check_choice("render_mode", self.render_mode, RENDER_MODES)
        if self.constraint is not None:
            check_choice("constraint", self.constraint, ("slide", "stop"))
        if not isinstance(self.allow_sliding, bool):
            raise InvalidConfigError(f"allow_sliding must be a bool, got {self.allow_sliding!r}")
        for name, (lo, hi) in RANGES.items():
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InvalidConfigError(f"{name} must be a finite number in [{lo:g}, {hi:g}], got {v!r}")
            if not lo <= v <= hi:
                raise InvalidConfigError(f"{name}={v!r} is out of range; expected [{lo:g}, {hi:g}] {UNITS[name]}")
            object.__setattr__(self, name, float(v))
        if not self.min_depth < self.max_depth:
            raise InvalidConfigError(
                f"min_depth={self.min_depth!r} must be below max_depth={self.max_depth!r} m")
        if not isinstance(self.normalize_depth, bool):
            raise InvalidConfigError(f"normalize_depth must be a bool, got {self.normalize_depth!r}")
        if not self.hfov < 180:
            raise InvalidConfigError(f"hfov must be in (0, 180) degrees, got {self.hfov!r}")
        for name in ("lin_vel_range", "lat_vel_range", "ang_vel_range"):
            v = getattr(self, name)
            bound = MAX_YAW_RATE if name == "ang_vel_range" else MAX_SPEED
            try:
                lo, hi = (float(x) for x in v)
            except (TypeError, ValueError) as exc:
                raise InvalidConfigError(f"{name} must be a pair (low, high), got {v!r}") from exc
            if isinstance(v, (str, bytes)) or any(isinstance(x, bool) for x in v):
                raise InvalidConfigError(f"{name} must be a pair of numbers (low, high), got {v!r}")
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise InvalidConfigError(f"{name} must be finite with low <= high, got {v!r}")
            if not -bound <= lo <= hi <= bound:
                raise InvalidConfigError(f"{name}={v!r} is out of range; each end must lie in [{-bound:g}, {bound:g}] "
                                         f"{'rad/s' if name == 'ang_vel_range' else 'm/s'}")
            object.__setattr__(self, name, (lo, hi))
        if self.forward_step_size / self.time_step > MAX_SPEED:
            raise InvalidConfigError(
                f"forward_step_size / time_step = {self.forward_step_size / self.time_step:g} m/s is faster than "
                f"{MAX_SPEED:g} m/s; take a shorter step or a longer time_step")
        if self.turn_angle / self.time_step > MAX_YAW_RATE:
            raise InvalidConfigError(
                f"turn_angle / time_step = {self.turn_angle / self.time_step:g} rad/s is faster than "
                f"{MAX_YAW_RATE:g} rad/s; turn less per step or take a longer time_step")
        for name in ("episodes", "armp_model"):
            v = getattr(self, name)
            if v is not None and not isinstance(v, (str, Path)):
                raise InvalidConfigError(f"{name} must be a file path or None, got {type(v).__name__} {v!r}")
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 8 <= v <= 4096:
                raise InvalidConfigError(f"{name} must be an int in [8, 4096] pixels, got {v!r}")
        sensors = (self.sensors,) if isinstance(self.sensors, str) else tuple(self.sensors)
        for s in sensors:
            check_choice("sensors entry", s, SENSORS)
        if not sensors:
            raise InvalidConfigError(f"sensors must name at least one of {', '.join(map(repr, SENSORS))}")
        if len(set(sensors)) != len(sensors):
            raise InvalidConfigError(f"sensors lists a sensor twice: {sensors}")
        object.__setattr__(self, "sensors", sensors)
        if self.episodes is not None:
            object.__setattr__(self, "episodes", str(self.episodes))
        if self.armp_model is not None:
            object.__setattr__(self, "armp_model", str(self.armp_model))

    @property
    def renders(self) -> bool:
        """Whether the observations need the camera."""
        return "rgb" in self.sensors or "depth" in self.sensors

    @property
    def resolved_constraint(self) -> str:
        return self.constraint or ("slide" if self.allow_sliding else "stop")

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> "EnvConfig":
        """Build from keyword arguments; unknown names list the valid ones."""
        names = [f.name for f in fields(cls)]
        unknown = [k for k in kwargs if k not in names]
        if unknown:
            hint = did_you_mean(unknown[0], names)
            raise InvalidConfigError(
                f"unknown PointNav option(s) {unknown}{hint}; valid options: {', '.join(names)}"
            )
        return cls(**kwargs)


__all__ = ["EnvConfig", "RANGES", "MAX_SPEED", "MAX_YAW_RATE", "MOTIONS", "ACTION_MODES", "SENSORS", "RENDERERS", "SPLITS", "SCENE_UP_AXES", "check_choice", "did_you_mean"]
