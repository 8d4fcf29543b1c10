"""``PointNavSim``: ``n`` PointNav episodes on one scene, stepped together.

The gymnasium facades are thin: :class:`~armp_nav.sim.env.PointNavEnv` is one agent
(``n = 1``), :class:`~armp_nav.sim.vector.PointNavVectorEnv` is ``n`` agents.  Both run
the same step: actions -> a :class:`~armp_nav.sim.actions.BodyCommand` (arrays) -> the
motion backend's ``step(params, state, command)`` -> the task's measures -> the
observations, each piece an array function over the ``n`` agents (compiled where a
single agent would pay numpy's per-call cost: :mod:`armp_nav.sim._kernels`).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
from gymnasium import spaces

from armp_nav.errors import EpisodeFileError
from armp_nav.sim import _kernels as K
from armp_nav.sim import episodes as ep
from armp_nav.sim.actions import make_action_mode
from armp_nav.sim.backends import get_backend
from armp_nav.sim.config import EnvConfig
from armp_nav.sim.sensors import camera_spaces
from armp_nav.sim.state import RobotState, StepOutcome
from armp_nav.sim.tasks import PointNavTask, polar
from armp_nav.scenes.floors import floor_index, floor_of, storeys

#: layout of the ``proprio`` observation, (23,) float32
PROPRIO_SLICES: dict[str, slice] = {
    "base_height": slice(0, 1),  # trunk origin above the navmesh surface, m
    "orientation_6d": slice(1, 7),  # first two columns of the trunk's world rotation
    "joint_angles": slice(7, 19),  # rad, FR FL RR RL x hip thigh knee
    "contacts": slice(19, 23),  # 1.0 in contact
}
PROPRIO_DIM = 23
MAX_GOAL_RANGE = 1000.0  # upper bound of rho in pointgoal_with_gps_compass, m


class PointNavSim:
    """``n`` PointNav episodes on ``cfg.scene`` with ``cfg.motion``.

    ``state`` is the robots' :class:`~armp_nav.sim.state.RobotState`; set ``record`` to
    have each step keep its per-motion-frame states in ``last_outcome.trajectory``.
    """

    def __init__(self, cfg: EnvConfig, n: int = 1) -> None:
        from armp_nav.scenes import load_navmesh

        self.cfg = cfg
        self.n = int(n)
        self.navmesh, self.info = load_navmesh(cfg.scene)
        self.floors = storeys(self.navmesh, self.info)
        self.actions = make_action_mode(cfg)
        self.episodes = self._episode_list()
        self.motion = get_backend(cfg.motion)
        self.params = self.motion.init(self.navmesh, self.n, cfg)
        self.state: RobotState | None = None
        self.record = False
        self.task = PointNavTask(self.navmesh, self.n, cfg.success_distance, cfg.success_reward, cfg.slack_reward)
        self.current: list[ep.Episode | None] = [None] * self.n
        self.guard_totals: dict[str, np.ndarray] = {}
        self.last_outcome: StepOutcome | None = None
        self._renderer = None
        self._topdown = None
        self.observation_space = self._observation_space()
        self._floor_heights = np.array([h for _, h in self.floors], float)
        self._floor_list = self._floor_heights.tolist()
        self._floor_names = [name for name, _ in self.floors]
        self._pointgoal = "pointgoal_with_gps_compass" in cfg.sensors
        self._proprio = "proprio" in cfg.sensors
        if self._proprio:
            box = self.observation_space["proprio"]
            self._proprio_bounds = (box.low.astype(np.float64), box.high.astype(np.float64))

    @property
    def last_trajectory(self) -> list[RobotState]:
        """The last step's recorded per-frame states (``record``), else []."""
        out = self.last_outcome
        return out.trajectory if out is not None else []

    # ------------------------------------------------------------------ setup
    def _episode_list(self) -> list[ep.Episode] | None:
        cfg = self.cfg
        if cfg.episodes is not None:
            return ep.load(cfg.episodes, self.navmesh, cfg.scene)
        from armp_nav import scenes

        if cfg.scene in scenes.SHIPPED_SCENES:
            path = ep.shipped_path(cfg.scene, cfg.split)
            if path.is_file():
                return ep.load(path, self.navmesh, cfg.scene)
        return None  # generated on reset

    def _observation_space(self) -> spaces.Dict:
        c = self.cfg
        d: dict[str, spaces.Space] = {}
        d.update(camera_spaces(c))  # rgb, depth (armp_nav.sim.sensors)
        if "pointgoal_with_gps_compass" in c.sensors:
            d["pointgoal_with_gps_compass"] = spaces.Box(
                np.array([0.0, -math.pi], np.float32), np.array([MAX_GOAL_RANGE, math.pi], np.float32), dtype=np.float32
            )
        if "proprio" in c.sensors:
            lo = np.concatenate([[-2.0], -np.ones(6), np.full(12, -2 * math.pi), np.zeros(4)]).astype(np.float32)
            hi = np.concatenate([[2.0], np.ones(6), np.full(12, 2 * math.pi), np.ones(4)]).astype(np.float32)
            d["proprio"] = spaces.Box(lo, hi, dtype=np.float32)
        return spaces.Dict(d)

    @property
    def renderer(self):
        if self._renderer is None:
            from armp_nav import scenes
            from armp_nav.sim.render import SceneRenderer

            c = self.cfg
            self._renderer = SceneRenderer(scenes.load(c.scene), c.width, c.height, c.hfov, c.max_depth, c.renderer,
                                           min_depth=c.min_depth, normalize_depth=c.normalize_depth)
        return self._renderer

    @property
    def topdown(self):
        if self._topdown is None:
            from armp_nav.sim.render import TopDownMap

            self._topdown = TopDownMap(self.navmesh, self.floors)
        return self._topdown

    # ------------------------------------------------------------------ episodes
    def pick_episode(self, rng: np.random.Generator, choice: Any = None) -> ep.Episode:
        """The episode for one reset: ``choice`` (an Episode, a Habitat episode dict, an
        episode id or an index into the set) or one drawn with ``rng``.  A scene without
        an episode set generates one from ``rng``; its id is derived from its content
        (:func:`~armp_nav.sim.episodes.content_id`), so the same seed gives the same
        episode, id included."""
        if choice is not None:
            if isinstance(choice, ep.Episode):
                e = choice
            elif isinstance(choice, dict):
                e = ep.Episode.from_habitat(choice)
            elif isinstance(choice, (int, np.integer)) and not isinstance(choice, (bool, np.bool_)):
                if self.episodes is None or not 0 <= int(choice) < len(self.episodes):
                    size = 0 if self.episodes is None else len(self.episodes)
                    raise EpisodeFileError(f"options['episode'] index {choice} is out of range; the set has {size} episodes")
                return self.episodes[int(choice)]
            elif isinstance(choice, str):
                found = [x for x in (self.episodes or []) if x.episode_id == choice]
                if not found:
                    ids = [x.episode_id for x in (self.episodes or [])][:10]
                    raise EpisodeFileError(f"options['episode']: no episode with id {choice!r}; ids include {ids}")
                return found[0]
            else:
                raise EpisodeFileError(
                    "options['episode'] must be an Episode, a Habitat episode dict, an id or an index, "
                    f"got {type(choice).__name__}"
                )
            ep.check_episode(e, source="options['episode']")
            ep.validate([e], self.navmesh, self.cfg.scene, source="options['episode']")
            return e
        if self.episodes is not None:
            return self.episodes[int(rng.integers(len(self.episodes)))]
        e = ep.generate(self.navmesh, 1, rng, self.cfg.scene, self.cfg.split, max_tries=2000)[0]
        return replace(e, episode_id=ep.content_id(e))

    def reset_agents(self, index: np.ndarray, episodes: list[ep.Episode]) -> None:
        """Start ``episodes`` for agents ``index`` (k,); the other agents keep going."""
        index = np.asarray(index, np.int64)
        pos = np.array([e.start_position for e in episodes], float)
        pos = np.asarray(self.navmesh.snap_point(pos), float).reshape(-1, 3)
        yaw = np.array([e.start_yaw for e in episodes], float)
        goal = np.array([e.goal for e in episodes], float)
        everyone = self.state is None or (len(index) == self.n and np.array_equal(index, np.arange(self.n)))
        if everyone:
            self.state = self.motion.reset(self.params, pos, yaw)
        else:
            self.state = self.motion.reset(self.params, pos, yaw, self.state, index)
        self.task.reset(index, self.state.position[index], goal)
        for k, i in enumerate(index.tolist()):
            self.current[i] = episodes[k]
        for v in self.guard_totals.values():
            v[index] = 0
        self.last_outcome = None

    # ------------------------------------------------------------------ stepping
    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance all agents with validated ``actions`` (``ActionMode.validate``'s (n, ...)
        array) -> ((n,) reward, (n,) terminated)."""
        cmd = self.actions.to_command(actions)
        self.state, out = self.motion.step(self.params, self.state, cmd, self.record)
        self.last_outcome = out
        if out.guard:
            for k, v in out.guard.items():
                total = self.guard_totals.get(k)
                if total is None:
                    total = self.guard_totals[k] = np.zeros(self.n, np.int64)
                total += v
        r = self.task.update(self.state.position, cmd.stop, out.collided, out.frames, out.walked)
        return r, cmd.stop

    # ------------------------------------------------------------------ observations
    def observations(self, index: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Observations of agents ``index`` (default all): each key (k, ...)."""
        st = self.state
        c = self.cfg
        obs: dict[str, np.ndarray] = {}
        if index is None:
            rows = range(self.n)
            position, yaw = st.position, st.yaw
        else:
            rows = np.asarray(index).reshape(-1).tolist()
            position, yaw = st.position[rows], st.yaw[rows]
        if c.renders:
            rgb, depth = self.renderer.egocentric_many(st, list(rows), depth="depth" in c.sensors)
            if "rgb" in c.sensors:
                obs["rgb"] = rgb
            if "depth" in c.sensors:
                obs["depth"] = depth
        k = len(position)
        if self._pointgoal:
            goal = self.task.goal if index is None else self.task.goal[rows]
            obs["pointgoal_with_gps_compass"] = polar(position, yaw, goal)
        if self._proprio:
            if index is None:
                parts = (st.base_pos, st.base_quat, st.joint_angles, st.contacts)
            else:
                parts = (st.base_pos[rows], st.base_quat[rows], st.joint_angles[rows], st.contacts[rows])
            out = np.empty((k, PROPRIO_DIM), np.float32)
            K.proprio(position, *parts, *self._proprio_bounds, out)
            obs["proprio"] = out
        return obs

    def floor_name(self, z: float) -> str:
        """The storey a ground height ``z`` is on (:func:`armp_nav.topdown.floor_index`)."""
        return self._floor_names[floor_of(z, self._floor_list)]

    def floor_names(self, z: np.ndarray) -> np.ndarray:
        """(n,) object array of storey names for ground heights ``z`` (n,)."""
        names = self._floor_names
        return np.array([names[k] for k in floor_index(np.asarray(z, float), self._floor_heights).tolist()], object)

    def agent_info(self, i: int) -> dict[str, Any]:
        t = self.task
        e = self.current[i]
        info: dict[str, Any] = {
            "distance_to_goal": t.distance.item(i),
            "success": t.success.item(i),
            "spl": t.spl.item(i),
            "soft_spl": t.soft_spl.item(i),
            "collisions": t.collisions.item(i),
            "floor": self.floor_name(self.state.position.item(i, 2)),
            "path_length": t.path_length.item(i),
            "motion_frames": t.motion_frames.item(i),
            "unreachable_steps": t.unreachable.item(i),
            "episode_id": e.episode_id if e is not None else "",
        }
        for k, v in self.guard_totals.items():
            info[f"guard_{k}"] = v.item(i)
        return info

    def batched_info(self) -> dict[str, np.ndarray]:
        t = self.task
        info: dict[str, np.ndarray] = {
            "distance_to_goal": t.distance.copy(),
            "success": t.success.copy(),
            "spl": t.spl.copy(),
            "soft_spl": t.soft_spl.copy(),
            "collisions": t.collisions.copy(),
            "floor": self.floor_names(self.state.position[:, 2]),
            "path_length": t.path_length.copy(),
            "motion_frames": t.motion_frames.copy(),
            "unreachable_steps": t.unreachable.copy(),
            "episode_id": np.array([e.episode_id if e is not None else "" for e in self.current], dtype=object),
        }
        for k, v in self.guard_totals.items():
            info[f"guard_{k}"] = v.copy()
        return info

    # ------------------------------------------------------------------ pictures for people
    def composite(self, i: int = 0, trajectory: np.ndarray | None = None, path: np.ndarray | None = None,
                  state: RobotState | None = None, height: int = 240) -> np.ndarray:
        """Egocentric | third-person | top-down side by side, (height, w, 3) uint8."""
        from armp_nav.sim.video import side_by_side

        st = state or self.state
        r = self.renderer
        ego, _ = r.egocentric(st, i, depth=False)
        third = r.third_person(st, i, width=int(height * 4 / 3), height=height, pose=False)
        top = self.topdown.draw(st.position[i], float(st.yaw[i]), goal=self.task.goal[i], path=path,
                                trajectory=trajectory)
        return side_by_side([ego, third, top], height)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self.motion.close(self.params)


__all__ = ["PointNavSim", "PROPRIO_SLICES", "PROPRIO_DIM"]
