"""``PointNavSim``: ``n`` PointNav episodes on one scene, stepped together.

The gymnasium facades are thin: :class:`~armp_nav.sim.env.PointNavEnv` is one agent
(``n = 1``), :class:`~armp_nav.sim.vector.PointNavVectorEnv` is ``n`` agents whose
motion backend advances all robots in one batched call.  This module owns the shared
work: scene and navmesh, episodes, actions -> body commands, the backend, the task's
measures, and the observations.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from typing import Any

import numpy as np
from gymnasium import spaces

from armp_nav.errors import EpisodeFileError
from armp_nav.sim import episodes as ep
from armp_nav.sim.actions import make_action_mode
from armp_nav.sim.backends import RobotState, StepOutcome, make_backend
from armp_nav.sim.config import EnvConfig
from armp_nav.sim.tasks import PointNavTask, pointgoal_polar

#: layout of the ``proprio`` observation, (23,) float32
PROPRIO_SLICES: dict[str, slice] = {
    "base_height": slice(0, 1),  # trunk origin above the navmesh surface, m
    "orientation_6d": slice(1, 7),  # first two columns of the trunk's world rotation
    "joint_angles": slice(7, 19),  # rad, FR FL RR RL x hip thigh knee
    "contacts": slice(19, 23),  # 1.0 in contact
}
PROPRIO_DIM = 23
MAX_GOAL_RANGE = 1000.0  # upper bound of rho in pointgoal_with_gps_compass, m


def _quat_to_6d(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(q.shape[:-1] + (6,), np.result_type(q.dtype, float))
    out[..., 0] = 1 - 2 * (y * y + z * z)
    out[..., 1] = 2 * (x * y + z * w)
    out[..., 2] = 2 * (x * z - y * w)
    out[..., 3] = 2 * (x * y - z * w)
    out[..., 4] = 1 - 2 * (x * x + z * z)
    out[..., 5] = 2 * (y * z + x * w)
    return out


class PointNavSim:
    """``n`` PointNav episodes on ``cfg.scene`` with ``cfg.motion``."""

    def __init__(self, cfg: EnvConfig, n: int = 1) -> None:
        from armp_nav.scenes import load_navmesh, scene_floors

        self.cfg = cfg
        self.n = int(n)
        self.navmesh, self.info = load_navmesh(cfg.scene)
        self.floors = scene_floors(self.navmesh, self.info)
        self.actions = make_action_mode(cfg)
        self.episodes = self._episode_list()
        self.backend = make_backend(cfg.motion, self.navmesh, self.n, cfg)
        self.task = PointNavTask(self.navmesh, self.n, cfg.success_distance, cfg.success_reward, cfg.slack_reward)
        self.current: list[ep.Episode | None] = [None] * self.n
        self.guard_totals: dict[str, np.ndarray] = {}
        self._outcome: StepOutcome | None = None
        self._outcome_one: tuple[bool, int, float] | None = None  # step_one's, built into a StepOutcome on demand
        self._renderer = None
        self._topdown = None
        self._generated = 0
        self.observation_space = self._observation_space()
        self._floor_heights = [float(h) for _, h in self.floors]
        self._floor_names = [name for name, _ in self.floors]
        self._pointgoal = "pointgoal_with_gps_compass" in cfg.sensors
        self._proprio = "proprio" in cfg.sensors
        if self._proprio:
            box = self.observation_space["proprio"]
            self._proprio_bounds = (box.low, box.high)
            self._proprio_bounds64 = (box.low.astype(np.float64), box.high.astype(np.float64))
            # the bounds as float64 pairs (np.clip's values in observations()), per entry
            self._proprio_lohi = list(zip(box.low.astype(float).tolist(), box.high.astype(float).tolist()))
            self._proprio_tail: tuple[bytes, list[float]] = (b"", [])
            head = self._proprio_lohi[:7]  # base height and the 6D orientation
            self._proprio_head = (max(lo for lo, _ in head), min(hi for _, hi in head))

    @property
    def last_outcome(self) -> StepOutcome | None:
        """The last :meth:`step`'s (or :meth:`step_one`'s) :class:`StepOutcome`; None after a reset."""
        if self._outcome is None and self._outcome_one is not None:
            collided, frames, walked = self._outcome_one
            self._outcome = StepOutcome(collided=np.array([collided]), frames=np.array([frames], np.int64),
                                        walked=np.array([walked]))
        return self._outcome

    @last_outcome.setter
    def last_outcome(self, out: StepOutcome | None) -> None:
        self._outcome = out
        self._outcome_one = None

    @property
    def last_trajectory(self) -> list[RobotState]:
        """The last step's recorded per-frame states (``backend.record``), else []."""
        out = self._outcome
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
        if "rgb" in c.sensors:
            d["rgb"] = spaces.Box(0, 255, (c.height, c.width, 3), np.uint8)
        if "depth" in c.sensors:
            d["depth"] = spaces.Box(0.0, c.max_depth, (c.height, c.width, 1), np.float32)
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
            self._renderer = SceneRenderer(scenes.load(c.scene), c.width, c.height, c.hfov, c.max_depth, c.renderer)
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
        episode id or an index into the set) or one drawn with ``rng``."""
        if choice is not None:
            if isinstance(choice, ep.Episode):
                e = choice
            elif isinstance(choice, dict):
                e = ep.Episode.from_habitat(choice)
            elif isinstance(choice, (int, np.integer)) and not isinstance(choice, bool):
                if self.episodes is None or not 0 <= int(choice) < len(self.episodes):
                    size = 0 if self.episodes is None else len(self.episodes)
                    raise EpisodeFileError(f"episode index {choice} is out of range; the set has {size} episodes")
                return self.episodes[int(choice)]
            elif isinstance(choice, str):
                found = [x for x in (self.episodes or []) if x.episode_id == choice]
                if not found:
                    ids = [x.episode_id for x in (self.episodes or [])][:10]
                    raise EpisodeFileError(f"no episode with id {choice!r}; ids include {ids}")
                return found[0]
            else:
                raise EpisodeFileError(
                    f"options['episode'] must be an Episode, a Habitat episode dict, an id or an index, got {type(choice).__name__}"
                )
            ep.validate([e], self.navmesh, self.cfg.scene, source="options['episode']")
            return e
        if self.episodes is not None:
            return self.episodes[int(rng.integers(len(self.episodes)))]
        self._generated += 1
        return ep.generate(self.navmesh, 1, rng, self.cfg.scene, self.cfg.split, max_tries=2000,
                           first_id=self._generated - 1)[0]

    def reset_agents(self, index: np.ndarray, episodes: list[ep.Episode]) -> None:
        index = np.asarray(index, np.int64)
        pos = np.array([e.start_position for e in episodes], float)
        pos = np.asarray(self.navmesh.snap_point(pos), float).reshape(-1, 3)
        yaw = np.array([e.start_yaw for e in episodes], float)
        goal = np.array([e.goal for e in episodes], float)
        if len(index) == self.n and np.array_equal(index, np.arange(self.n)):
            self.backend.reset(pos, yaw)
        else:
            self.backend.reset(pos, yaw, index)
        self.task.reset(index, self.backend.state.position[index], goal)
        for k, i in enumerate(index):
            self.current[int(i)] = episodes[k]
        for v in self.guard_totals.values():
            v[index] = 0
        self.last_outcome = None

    # ------------------------------------------------------------------ stepping
    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance all agents with validated ``actions`` -> ((n,) reward, (n,) terminated)."""
        cmd = self.actions.to_command(actions)
        out = self.backend.step(cmd)
        self.last_outcome = out
        for k, v in out.guard.items():
            self.guard_totals.setdefault(k, np.zeros(self.n, np.int64))
            self.guard_totals[k] += np.asarray(v, np.int64)
        r = self.task.update(self.backend.state.position, cmd.stop, out.collided, out.frames, out.walked)
        return r, cmd.stop.copy()

    def step_one(self, action) -> tuple[float, bool]:
        """:meth:`step` of a one-agent sim (``n == 1``) given one :meth:`ActionMode.validate_one`
        value -> (reward, terminated), in plain floats where numpy's per-call cost on
        (1, k) arrays dominated (the same numbers: tests/test_env.py checks it against
        the batched path bit for bit)."""
        cmd = self.actions.command_one(action)
        collided, frames, walked, out = self.backend.step_one(cmd)
        if out is None:
            self._outcome, self._outcome_one = None, (collided, frames, walked)
        else:
            self.last_outcome = out
            for k, v in out.guard.items():
                self.guard_totals.setdefault(k, np.zeros(self.n, np.int64))
                self.guard_totals[k] += np.asarray(v, np.int64)
        r = self.task.update_one(self.backend.state.position, cmd.stop, collided, frames, walked)
        return r, cmd.stop

    # ------------------------------------------------------------------ observations
    def observations(self, index: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Batched observations of agents ``index`` (default all): each key (k, ...)."""
        idx = slice(None) if index is None else np.asarray(index)
        st: RobotState = self.backend.state
        c = self.cfg
        obs: dict[str, np.ndarray] = {}
        if c.renders:
            rgbs, depths = [], []
            for i in (range(self.n) if index is None else idx):
                rgb, depth = self.renderer.egocentric(st, int(i), depth="depth" in c.sensors)
                rgbs.append(rgb)
                depths.append(depth)
            if "rgb" in c.sensors:
                obs["rgb"] = np.stack(rgbs)
            if "depth" in c.sensors:
                obs["depth"] = np.stack(depths)
        if self._pointgoal:
            obs["pointgoal_with_gps_compass"] = pointgoal_polar(st.position[idx], st.yaw[idx], self.task.goal[idx])
        if self._proprio:
            base_z = st.base_pos[idx, 2]
            p = np.empty((len(base_z), PROPRIO_DIM))
            np.subtract(base_z, st.position[idx, 2], out=p[:, 0])
            p[:, 1:7] = _quat_to_6d(st.base_quat[idx])
            p[:, 7:19] = st.joint_angles[idx]
            p[:, 19:23] = st.contacts[idx]
            lo, hi = self._proprio_bounds64
            # np.clip(p, lo, hi)'s values (NaN stays NaN), cast to float32 as astype does
            obs["proprio"] = np.minimum(np.maximum(p, lo, out=p), hi, out=p).astype(np.float32)
        return obs

    def observations_one(self) -> dict[str, np.ndarray]:
        """``{k: v[0] for k, v in observations().items()}`` of a one-agent sim: the same
        values (float64 arithmetic in plain floats, numpy's arctan2), without the (1, k) arrays."""
        st: RobotState = self.backend.state
        c = self.cfg
        obs: dict[str, np.ndarray] = {}
        if c.renders:
            rgb, depth = self.renderer.egocentric(st, 0, depth="depth" in c.sensors)
            if "rgb" in c.sensors:
                obs["rgb"] = np.array(rgb)  # a copy, as np.stack made
            if "depth" in c.sensors:
                obs["depth"] = np.array(depth)
        px, py, pz = st.position[0].tolist()
        if self._pointgoal:
            yaw = st.yaw.item(0)
            gx, gy, _ = self.task.goal.tolist()[0]
            dx, dy = gx - px, gy - py
            phi = (float(np.arctan2(dy, dx)) - yaw + math.pi) % (2 * math.pi) - math.pi
            obs["pointgoal_with_gps_compass"] = np.array([math.sqrt(dx * dx + dy * dy), phi], np.float32)
        if self._proprio:
            x, y, z, w = st.base_quat[0].tolist()
            p = [st.base_pos.item(0, 2) - pz,  # base height, then _quat_to_6d
                 1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w),
                 2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w)]
            lohi = self._proprio_lohi
            # np.clip's values: nothing to do when all lie inside the head's tightest bounds
            # (a NaN may pass this test: it stays NaN either way), else per entry (max/min
            # return their first argument for a NaN, as np.clip keeps it)
            if not (self._proprio_head[0] <= min(p) and max(p) <= self._proprio_head[1]):
                p = [min(max(v, lo), hi) for v, (lo, hi) in zip(p, lohi)]
            joints, contacts = st.joint_angles[0], st.contacts[0]
            key = joints.tobytes() + contacts.tobytes()
            if key != self._proprio_tail[0]:  # joints and contacts, clipped (constant while teleporting)
                tail = joints.tolist() + [1.0 if k else 0.0 for k in contacts.tolist()]
                self._proprio_tail = (key, [min(max(v, lo), hi) for v, (lo, hi) in zip(tail, lohi[7:])])
            obs["proprio"] = np.array(p + self._proprio_tail[1], np.float32)
        return obs

    def floor_name(self, z: float) -> str:
        # topdown.floor_index for one height: the highest floor at or below z + 0.3
        h = self._floor_heights
        k = bisect_right(h, float(z) + 0.3) - 1
        return self._floor_names[min(max(k, 0), len(h) - 1)]

    def agent_info(self, i: int) -> dict[str, Any]:
        t = self.task
        e = self.current[i]
        spl, soft_spl = t.measures_one(i)
        info: dict[str, Any] = {
            "distance_to_goal": t.distance.item(i),
            "success": t.success.item(i),
            "spl": spl,
            "soft_spl": soft_spl,
            "collisions": t.collisions.item(i),
            "floor": self.floor_name(self.backend.state.position.item(i, 2)),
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
        floor = self.floor_name  # topdown.floor_index per height
        info: dict[str, np.ndarray] = {
            "distance_to_goal": t.distance.copy(),
            "success": t.success.copy(),
            "spl": t.spl,
            "soft_spl": t.soft_spl,
            "collisions": t.collisions.copy(),
            "floor": np.array([floor(z) for z in self.backend.state.position[:, 2].tolist()], dtype=object),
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

        st = state or self.backend.state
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
        self.backend.close()


__all__ = ["PointNavSim", "PROPRIO_SLICES", "PROPRIO_DIM"]
