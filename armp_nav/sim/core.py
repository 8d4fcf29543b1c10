"""``PointNavSim``: ``n`` PointNav episodes on one scene or many, stepped together.

The gymnasium facades are thin: :class:`~armp_nav.sim.env.PointNavEnv` is one agent
(``n = 1``), :class:`~armp_nav.sim.vector.PointNavVectorEnv` is ``n`` agents.  Both run
the same step: actions -> a :class:`~armp_nav.sim.actions.BodyCommand` (arrays) -> the
motion backend's ``step(params, state, command)`` -> the task's measures -> the
observations, each piece an array function over the ``n`` agents (compiled where a
single agent would pay numpy's per-call cost: :mod:`armp_nav.sim._kernels`).

Many scenes: ``PointNavSim(cfg, n, scenes=[key per robot])`` puts robot ``i`` on scene
``scenes[i]`` (a shipped name or a mesh / ``.navmesh`` path) in a
:class:`~armp_nav.sim.world.World`; each scene's robots are a group with their own
navmesh, scene surface, episode set and camera scene, and the motion backend steps all
groups together (ARMP: one network pass per frame over every robot).  An episode whose
``scene_id`` names another scene moves its robot there on reset (the scene is loaded
then, through :func:`armp_nav.scenes.load_navmesh`; the ARMP model stays loaded).
Without ``scenes`` the sim is the one-scene sim of ``cfg.scene``, and an episode's
``scene_id`` is not read.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
from gymnasium import spaces

from armp_nav.errors import EpisodeFileError, InvalidConfigError
from armp_nav.sim import _kernels as K
from armp_nav.sim import episodes as ep
from armp_nav.sim.actions import make_action_mode
from armp_nav.sim.backends import get_backend
from armp_nav.sim.config import EnvConfig
from armp_nav.sim.sensors import camera_spaces
from armp_nav.sim.state import RobotState, StepOutcome
from armp_nav.sim.tasks import PointNavTask, polar
from armp_nav.sim.world import SceneEntry, World
from armp_nav.scenes.floors import floor_index, floor_of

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
    """``n`` PointNav episodes on ``cfg.scene`` (or robot ``i`` on ``scenes[i]``) with
    ``cfg.motion``.

    ``state`` is the robots' :class:`~armp_nav.sim.state.RobotState`; set ``record`` to
    have each step keep its per-motion-frame states in ``last_outcome.trajectory``.
    ``navmesh``, ``info``, ``floors`` and ``episodes`` are robot 0's scene's
    (``world.entry(i)`` any robot's).
    """

    def __init__(self, cfg: EnvConfig, n: int = 1, scenes: list[str] | None = None) -> None:
        self.cfg = cfg
        self.n = int(n)
        if scenes is not None:
            scenes = [str(k) for k in scenes]
            if len(scenes) != self.n:
                raise InvalidConfigError(f"scenes must name one scene per robot: {len(scenes)} for {self.n} robots")
        self.dataset = None
        if cfg.dataset is not None:
            from armp_nav.datasets import PointNavDataset

            self.dataset = PointNavDataset.from_habitat(cfg.dataset, scenes_dir=cfg.scenes_dir, split=cfg.split,
                                                        scene_up_axis=cfg.scene_up_axis)
            if scenes is None:  # placeholders: nothing loads before the first reset's episodes
                scenes = [self.dataset.scene_ids[0]] * self.n
        self._multi = scenes is not None
        self._file_episodes: list[ep.Episode] | None = None
        self.world = World(self.n, [self._key(k) for k in scenes] if scenes else [cfg.scene] * self.n,
                           self._load_scene, multi=self._multi)
        self.actions = make_action_mode(cfg)
        self.motion = get_backend(cfg.motion)
        nm0 = None if self._multi else self.navmesh  # many scenes: each group's own
        self.params = self.motion.init(nm0, self.n, cfg, self.world)
        self.state: RobotState | None = None
        self.record = False
        self.task = PointNavTask(nm0, self.n, cfg.success_distance, cfg.success_reward, cfg.slack_reward,
                                 self.world)
        self.current: list[ep.Episode | None] = [None] * self.n
        self.guard_totals: dict[str, np.ndarray] = {}
        self.last_outcome: StepOutcome | None = None
        self._renderers: dict[str, Any] = {}
        self._topdowns: dict[str, Any] = {}
        self.observation_space = self._observation_space()
        if not self._multi:
            e = self.world.entry(0)
            self._floor_heights, self._floor_list, self._floor_names = e.floor_heights, e.floor_list, e.floor_names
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

    @property
    def navmesh(self):
        return self.world.entry(0).navmesh

    @property
    def info(self) -> dict:
        return self.world.entry(0).info

    @property
    def floors(self) -> list:
        return self.world.entry(0).floors

    @property
    def episodes(self) -> list[ep.Episode] | None:
        return self.world.entry(0).episodes

    # ------------------------------------------------------------------ setup
    def _load_scene(self, key: str) -> SceneEntry:
        """Scene ``key`` loaded (navmesh through :func:`armp_nav.scenes.load_navmesh`) with
        its episode set."""
        from armp_nav.scenes import load_navmesh

        if self.dataset is not None:
            up = self.dataset.scene_up_axis(key)
            entry = SceneEntry(key, *load_navmesh(key, up_axis=up), up_axis=up)
            self.dataset.validate_scene(key, entry.navmesh)
            entry.episodes = self.dataset.episodes_for(key)
            return entry
        up = self.cfg.scene_up_axis
        entry = SceneEntry(key, *(load_navmesh(key) if up is None else load_navmesh(key, up_axis=up)), up_axis=up)
        entry.episodes = self._episode_list(entry)
        return entry

    def _key(self, scene_id: str) -> str:
        """The world's key of an episode's ``scene_id``: the dataset's resolved id as it is,
        else a shipped name or the resolved path (:func:`~armp_nav.sim.episodes.validate`'s)."""
        return str(scene_id) if self.dataset is not None else ep._scene_key(str(scene_id))

    def _episode_list(self, entry: SceneEntry) -> list[ep.Episode] | None:
        cfg = self.cfg
        if cfg.episodes is not None:
            if not self._multi:
                return ep.load(cfg.episodes, entry.navmesh, entry.key)
            # many scenes: this scene's episodes of the file (the others wait for their scenes)
            if self._file_episodes is None:
                self._file_episodes = ep.read(cfg.episodes)
            mine = [e for e in self._file_episodes if ep._scene_key(e.scene_id) == entry.key]
            if mine:
                ep.validate(mine, entry.navmesh, entry.key, source=f"episode file {cfg.episodes!r}")
                return mine
            return None
        from armp_nav import scenes

        if entry.key in scenes.SHIPPED_SCENES:
            path = ep.shipped_path(entry.key, cfg.split)
            if path.is_file():
                return ep.load(path, entry.navmesh, entry.key)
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
        """Robot 0's scene's renderer (:meth:`renderer_of` any robot's)."""
        return self.renderer_of(0)

    def renderer_of(self, i: int):
        """The camera's renderer of robot ``i``'s scene (made on first use)."""
        key = self.world.scene_of[i]
        r = self._renderers.get(key)
        if r is None:
            from armp_nav.sim.render import SceneRenderer

            c = self.cfg
            for k in [k for k in self._renderers if k not in self.world.scenes]:  # scenes no robot is on
                self._renderers.pop(k).close()
            mesh = self.world.scene(key).mesh if self._multi else _scene_mesh(c.scene)
            r = self._renderers[key] = SceneRenderer(mesh, c.width, c.height, c.hfov, c.max_depth, c.renderer,
                                                      min_depth=c.min_depth, normalize_depth=c.normalize_depth)
        return r

    @property
    def _renderer(self):  # the one-scene sim's renderer, if made (closed by close())
        return self._renderers.get(self.world.scene_of[0])

    @property
    def topdown(self):
        return self.topdown_of(0)

    def topdown_of(self, i: int):
        key = self.world.scene_of[i]
        t = self._topdowns.get(key)
        if t is None:
            from armp_nav.sim.render import TopDownMap

            e = self.world.scene(key)
            self._topdowns = {k: v for k, v in self._topdowns.items() if k in self.world.scenes}
            t = self._topdowns[key] = TopDownMap(e.navmesh, e.floors)
        return t

    # ------------------------------------------------------------------ episodes
    def pick_episode(self, rng: np.random.Generator, choice: Any = None, agent: int = 0) -> ep.Episode:
        """The episode for one reset of robot ``agent``: ``choice`` (an Episode, a Habitat
        episode dict, an episode id or an index into its scene's set) or one drawn with
        ``rng`` from its scene's set.  A scene without an episode set generates one from
        ``rng``; its id is derived from its content
        (:func:`~armp_nav.sim.episodes.content_id`), so the same seed gives the same
        episode, id included.  In a many-scene sim an Episode / dict choice may name
        another scene (``scene_id``): it is checked against that scene's navmesh."""
        entry = self.world.entry(agent)
        episodes, navmesh, scene = entry.episodes, entry.navmesh, entry.key
        if choice is not None:
            if isinstance(choice, ep.Episode):
                e = choice
            elif isinstance(choice, dict):
                e = ep.Episode.from_habitat(choice)
            elif isinstance(choice, (int, np.integer)) and not isinstance(choice, (bool, np.bool_)):
                if episodes is None or not 0 <= int(choice) < len(episodes):
                    size = 0 if episodes is None else len(episodes)
                    raise EpisodeFileError(f"options['episode'] index {choice} is out of range; the set has {size} episodes")
                return episodes[int(choice)]
            elif isinstance(choice, str):
                found = [x for x in (episodes or []) if x.episode_id == choice]
                if not found:
                    ids = [x.episode_id for x in (episodes or [])][:10]
                    raise EpisodeFileError(f"options['episode']: no episode with id {choice!r}; ids include {ids}")
                return found[0]
            else:
                raise EpisodeFileError(
                    "options['episode'] must be an Episode, a Habitat episode dict, an id or an index, "
                    f"got {type(choice).__name__}"
                )
            ep.check_episode(e, source="options['episode']")
            if self._multi and self._key(e.scene_id) != scene:
                other = self.world.scene(self._key(e.scene_id))
                navmesh, scene = other.navmesh, other.key
            ep.validate([e], navmesh, scene if self._multi else self.cfg.scene, source="options['episode']")
            return e
        if episodes is not None:
            return episodes[int(rng.integers(len(episodes)))]
        e = ep.generate(navmesh, 1, rng, scene, self.cfg.split, max_tries=2000)[0]
        return replace(e, episode_id=ep.content_id(e))

    def reset_agents(self, index: np.ndarray, episodes: list[ep.Episode]) -> None:
        """Start ``episodes`` for agents ``index`` (k,); the other agents keep going."""
        index = np.asarray(index, np.int64)
        if self._multi:  # each robot to its episode's scene
            self.world.assign(index, [self._key(e.scene_id) for e in episodes])
        pos = np.array([e.start_position for e in episodes], float)
        pos = self._snap(pos, index)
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

    def _snap(self, pos: np.ndarray, index: np.ndarray) -> np.ndarray:
        """``pos (k, 3)`` of robots ``index`` snapped onto their scenes' navmeshes."""
        if not self._multi:
            return np.asarray(self.navmesh.snap_point(pos), float).reshape(-1, 3)
        out = np.empty((len(pos), 3))
        keys = [self.world.scene_of[i] for i in index.tolist()]
        for key in dict.fromkeys(keys):
            at = np.array([k for k, x in enumerate(keys) if x == key])
            out[at] = np.asarray(self.world.scene(key).navmesh.snap_point(pos[at]), float).reshape(-1, 3)
        return out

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
            # one batched call per scene's renderer (the rows of robots on that scene)
            groups: dict[int, list[int]] = {}
            for j, i in enumerate(rows):
                groups.setdefault(self.world.scene_of[int(i)], []).append(j)
            rgb = depth = None
            for js in groups.values():
                g_rgb, g_depth = self.renderer_of(int(rows[js[0]])).egocentric_many(
                    st, [rows[j] for j in js], depth="depth" in c.sensors)
                if rgb is None:
                    rgb = np.empty((len(rows),) + g_rgb.shape[1:], g_rgb.dtype)
                    if g_depth is not None:
                        depth = np.empty((len(rows),) + g_depth.shape[1:], g_depth.dtype)
                rgb[js] = g_rgb
                if g_depth is not None:
                    depth[js] = g_depth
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

    def floor_name(self, z: float, agent: int = 0) -> str:
        """The storey a ground height ``z`` is on in robot ``agent``'s scene
        (:func:`armp_nav.topdown.floor_index`)."""
        if self._multi:
            e = self.world.entry(agent)
            return e.floor_names[floor_of(z, e.floor_list)]
        return self._floor_names[floor_of(z, self._floor_list)]

    def floor_names(self, z: np.ndarray) -> np.ndarray:
        """(n,) object array of storey names for the robots' ground heights ``z`` (n,)."""
        z = np.asarray(z, float)
        if not self._multi:
            names = self._floor_names
            return np.array([names[k] for k in floor_index(z, self._floor_heights).tolist()], object)
        out = np.empty(len(z), object)
        for g in self.world.groups:
            e, m = g.entry, g.members
            out[m] = [e.floor_names[k] for k in floor_index(z[m], e.floor_heights).tolist()]
        return out

    def agent_info(self, i: int) -> dict[str, Any]:
        t = self.task
        e = self.current[i]
        info: dict[str, Any] = {
            "distance_to_goal": t.distance.item(i),
            "success": t.success.item(i),
            "spl": t.spl.item(i),
            "soft_spl": t.soft_spl.item(i),
            "collisions": t.collisions.item(i),
            "floor": self.floor_name(self.state.position.item(i, 2), i),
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
        r = self.renderer_of(i)
        ego, _ = r.egocentric(st, i, depth=False)
        third = r.third_person(st, i, width=int(height * 4 / 3), height=height, pose=False)
        top = self.topdown_of(i).draw(st.position[i], float(st.yaw[i]), goal=self.task.goal[i], path=path,
                                trajectory=trajectory)
        return side_by_side([ego, third, top], height)

    def close(self) -> None:
        for r in self._renderers.values():
            r.close()
        self._renderers = {}
        self.motion.close(self.params)


def _scene_mesh(scene: str):
    from armp_nav import scenes

    return scenes.load(scene)


__all__ = ["PointNavSim", "PROPRIO_SLICES", "PROPRIO_DIM"]
