"""PointNav as Habitat defines it: measures, reward and success as pure array functions,
and :class:`PointNavTask`, the per-episode bookkeeping for ``n`` agents.

* ``distance_to_goal`` — geodesic distance on the navmesh (``find_path``) from the
  agent's point to the goal (Habitat's ``DistanceToGoal``).
* success — STOP called within ``success_distance`` of the goal (``Success``).
* SPL — ``success * l / max(p, l)`` with ``l`` the start's geodesic distance and ``p``
  the path length the agent walked (``SPL``); soft SPL replaces success by
  ``max(0, 1 - d / l)`` (``SoftSPL``).
* reward — ``slack_reward + (previous distance - distance) + success_reward * success``
  (habitat-baselines' ``NavRLEnv``).
* STOP ends the episode (``terminated``); the time limit is ``register(max_episode_steps)``.
* A position the navmesh cannot connect to the goal (only ARMP can put the body there)
  keeps the previous distance and counts in ``unreachable``, so rewards stay finite.
"""

from __future__ import annotations

import math

import numpy as np

from armp_nav.sim import _kernels as K


def _elementwise(kernel, a, start_distance, path_length) -> np.ndarray:
    """Runs ``kernel(a, l, p, out)`` over the three inputs as float, broadcast together."""
    a, l, p = np.broadcast_arrays(np.asarray(a, float), np.asarray(start_distance, float),
                                  np.asarray(path_length, float))
    out = np.empty(a.shape)
    kernel(a.ravel(), l.ravel(), p.ravel(), out.reshape(-1))
    return out


def spl(success: np.ndarray, start_distance: np.ndarray, path_length: np.ndarray) -> np.ndarray:
    """Success weighted by path length (Anderson et al. 2018): ``success * l / max(p, l)``
    (``l`` floored at 1e-12); arrays broadcast."""
    return _elementwise(K.spl, success, start_distance, path_length)


def soft_spl(distance: np.ndarray, start_distance: np.ndarray, path_length: np.ndarray) -> np.ndarray:
    """Habitat's SoftSPL: ``max(0, 1 - d / l) * l / max(l, p)`` (``l`` floored at 1e-12)."""
    return _elementwise(K.soft_spl, distance, start_distance, path_length)


def pointgoal_polar(position: np.ndarray, yaw: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Habitat's ``pointgoal_with_gps_compass`` in z-up: (n, 2) float32 ``(rho, phi)`` with
    ``rho`` the horizontal distance to the goal and ``phi`` its bearing from the robot's
    heading, counter-clockwise positive (goal to the left is phi > 0), in [-pi, pi).
    position, goal : (n, 3) world; yaw : (n,) rad."""
    p, g = np.asarray(position, float), np.asarray(goal, float)
    lead = np.broadcast_shapes(p.shape[:-1], np.shape(yaw), g.shape[:-1])
    p, g = np.broadcast_to(p, lead + (3,)).reshape(-1, 3), np.broadcast_to(g, lead + (3,)).reshape(-1, 3)
    y = np.broadcast_to(np.asarray(yaw, float), lead).reshape(-1)
    return polar(p, y, g).reshape(lead + (2,))


def polar(position: np.ndarray, yaw: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """:func:`pointgoal_polar` of (n, 3) positions, (n,) yaws and (n, 3) goals -> (n, 2) float32."""
    d = goal[:, :2] - position[:, :2]
    out = np.empty((len(d), 2), np.float32)
    K.pointgoal(d, np.arctan2(d[:, 1], d[:, 0]), yaw, out)
    return out


def reward(prev_distance: np.ndarray, distance: np.ndarray, success: np.ndarray, slack: float,
           success_reward: float) -> np.ndarray:
    """habitat-baselines' PointNav reward for one step (:func:`armp_nav.sim._kernels.step_reward`,
    the formula's one home): ``slack + (prev_distance - distance) + success_reward * success``."""
    a, b, c = np.broadcast_arrays(np.asarray(prev_distance, float), np.asarray(distance, float),
                                  np.asarray(success, bool))
    out = np.empty(a.shape)
    K.rewards(a.ravel(), b.ravel(), c.ravel(), float(slack), float(success_reward), out.reshape(-1))
    return out


class PointNavTask:
    """Measures of ``n`` concurrent episodes (one navmesh, or with a many-scene
    :class:`~armp_nav.sim.world.World` each robot's own scene's navmesh).

    All arrays are ``(n,)`` and updated in place (``distance``, ``path_length``,
    ``success``, ``spl``, ``soft_spl``, counters); :meth:`reset` starts episodes at
    ``index``, :meth:`update` takes the agents' new positions and whether they called STOP.
    """

    def __init__(self, navmesh, n: int, success_distance: float, success_reward: float, slack_reward: float,
                 world=None) -> None:
        self.nm = navmesh
        self.world = world if world is not None and world.multi else None
        self.n = n
        self.success_distance = success_distance
        self.success_reward = success_reward
        self.slack_reward = slack_reward
        self.goal = np.zeros((n, 3))
        self.start_distance = np.ones(n)
        self.distance = np.zeros(n)
        self.path_length = np.zeros(n)
        self.collisions = np.zeros(n, np.int64)
        self.steps = np.zeros(n, np.int64)
        self.motion_frames = np.zeros(n, np.int64)
        self.success = np.zeros(n, bool)
        self.stopped = np.zeros(n, bool)
        self.unreachable = np.zeros(n, np.int64)
        self.spl = np.zeros(n)  # the measures after the last update / reset
        self.soft_spl = np.zeros(n)
        self._last = np.zeros((n, 3))
        self._to_goal: dict[tuple, object] = {}
        self._keys: list[tuple | None] = [None] * n  # each agent's goal key, set on reset
        # each agent's _to_goal entry as (generation, callable); the generation counts
        # clears of _to_goal, so a held callable is the one the dict would give
        self._held: list[tuple | None] = [None] * n
        self._generation = 0

    def geodesic(self, positions: np.ndarray, goals: np.ndarray, index=None) -> np.ndarray:
        """Geodesic distance of each position to its goal, through a per-goal
        ``navmesh.distance_to`` (exact, cheap for a robot that moves a little); ``index``
        the robots (their scenes' navmeshes with a many-scene world)."""
        out = np.empty(len(positions))
        rows = [None] * len(positions) if index is None else np.asarray(index).reshape(-1).tolist()
        for k, (p, g) in enumerate(zip(positions, goals)):
            out[k] = self._field(self._goal_key(g, rows[k]), g)(p)
        return out

    def _goal_key(self, g, i: int | None = None) -> tuple:
        key = tuple(np.round(np.asarray(g, float), 9))
        if self.world is not None and i is not None:  # the scene too: the same point on two scenes
            key = key + (self.world.scene_of[i],)
        return key

    def _field(self, key: tuple, g):
        f = self._to_goal.get(key)
        if f is None:
            if len(self._to_goal) > 64:
                self._to_goal.clear()
                self._generation += 1
            nm = self.nm if len(key) == 3 else self.world.scene(key[3]).navmesh
            f = self._to_goal[key] = nm.distance_to(g)
        return f

    def _agent_field(self, i: int):
        """Agent ``i``'s ``_field(self._keys[i], self.goal[i])``, without hashing its key every step."""
        held = self._held[i]
        if held is not None and held[0] == self._generation:
            return held[1]
        key = self._keys[i]
        if key is None:
            key = self._keys[i] = self._goal_key(self.goal[i], i)
        f = self._field(key, self.goal[i])
        self._held[i] = (self._generation, f)
        return f

    def reset(self, index: np.ndarray, positions: np.ndarray, goals: np.ndarray, start_distance: np.ndarray | None = None) -> None:
        index = np.asarray(index)
        positions = np.asarray(positions, float).reshape(-1, 3)
        goals = np.asarray(goals, float).reshape(-1, 3)
        rows = np.arange(self.n)[index]
        d = self.geodesic(positions, goals, rows)
        self.goal[index] = goals
        for i in rows.tolist():
            self._keys[i] = self._goal_key(self.goal[i], i)
            self._held[i] = None
        self.distance[index] = d
        self.start_distance[index] = d if start_distance is None else np.asarray(start_distance, float)
        self.path_length[index] = 0.0
        self.collisions[index] = 0
        self.steps[index] = 0
        self.motion_frames[index] = 0
        self.success[index] = False
        self.stopped[index] = False
        self.unreachable[index] = 0
        self._last[index] = positions
        self._measures()

    def _measures(self) -> None:
        K.spl(self.success.astype(float), self.start_distance, self.path_length, self.spl)
        K.soft_spl(self.distance, self.start_distance, self.path_length, self.soft_spl)

    def update(self, positions: np.ndarray, stop: np.ndarray, collided: np.ndarray, frames: np.ndarray,
               walked: np.ndarray | None = None) -> np.ndarray:
        """Advance every episode one step -> (n,) reward.  ``walked`` (n,) is the
        distance the body moved during the step (default: the straight displacement)."""
        positions = np.asarray(positions, float)
        d = self.distance.copy()
        last = self._last
        field = self._agent_field
        for i, (p, q) in enumerate(zip(positions.tolist(), last.tolist())):
            if p != q:  # moved
                new = field(i)(positions[i])
                # a point the navmesh cannot connect to the goal (a robot pushed off its
                # island) keeps the last distance, and the event is counted
                if math.isfinite(new):
                    d[i] = new
                else:
                    self.unreachable[i] += 1
        if walked is None:
            walked = np.empty(self.n)
            K.distances(positions, last, walked)
        out = np.empty(self.n)
        K.task_update(d, np.asarray(stop, np.bool_), np.asarray(collided, np.bool_), np.asarray(frames, np.int64),
                      np.asarray(walked, float), positions, self.success_distance, self.slack_reward,
                      self.success_reward, self.distance, self.start_distance, self.path_length, self._last,
                      self.collisions, self.steps, self.motion_frames, self.stopped, self.success, self.spl,
                      self.soft_spl, out)
        return out


__all__ = ["PointNavTask", "spl", "soft_spl", "pointgoal_polar", "reward"]
