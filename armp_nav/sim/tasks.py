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


def _np_max(a: float, b: float) -> float:
    """``np.maximum`` of two floats (NaN from either side propagates), without numpy."""
    return a if (a >= b or a != a) else b


def spl(success: np.ndarray, start_distance: np.ndarray, path_length: np.ndarray) -> np.ndarray:
    """Success weighted by path length (Anderson et al. 2018); arrays broadcast."""
    l = np.asarray(start_distance, float)
    p = np.asarray(path_length, float)
    return np.asarray(success, float) * l / np.maximum(np.maximum(p, l), 1e-12)


def soft_spl(distance: np.ndarray, start_distance: np.ndarray, path_length: np.ndarray) -> np.ndarray:
    """Habitat's SoftSPL: ``max(0, 1 - d / l) * l / max(l, p)``."""
    l = np.maximum(np.asarray(start_distance, float), 1e-12)
    soft = np.maximum(0.0, 1.0 - np.asarray(distance, float) / l)
    return soft * l / np.maximum(l, np.asarray(path_length, float))


def pointgoal_polar(position: np.ndarray, yaw: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Habitat's ``pointgoal_with_gps_compass`` in z-up: (n, 2) float32 ``(rho, phi)`` with
    ``rho`` the horizontal distance to the goal and ``phi`` its bearing from the robot's
    heading, counter-clockwise positive (goal to the left is phi > 0), in (-pi, pi]."""
    d = np.asarray(goal, float)[..., :2] - np.asarray(position, float)[..., :2]
    phi = np.arctan2(d[..., 1], d[..., 0]) - np.asarray(yaw, float)
    out = np.empty(phi.shape + (2,), np.float32)  # float64 -> float32 on assignment, as astype
    out[..., 0] = np.sqrt((d * d).sum(-1))  # np.linalg.norm(d, axis=-1)'s sum of squares
    out[..., 1] = (phi + np.pi) % (2 * np.pi) - np.pi
    return out


def reward(prev_distance: np.ndarray, distance: np.ndarray, success: np.ndarray, slack: float, success_reward: float) -> np.ndarray:
    """habitat-baselines' PointNav reward for one step."""
    return slack + (np.asarray(prev_distance) - np.asarray(distance)) + success_reward * np.asarray(success, float)


class PointNavTask:
    """Measures of ``n`` concurrent episodes (one navmesh).

    All arrays are ``(n,)``; :meth:`reset` starts episodes at ``index``,
    :meth:`update` takes the agents' new positions and whether they called STOP.
    """

    def __init__(self, navmesh, n: int, success_distance: float, success_reward: float, slack_reward: float) -> None:
        self.nm = navmesh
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
        self._last = np.zeros((n, 3))
        self._to_goal: dict[tuple, object] = {}
        self._keys: list[tuple | None] = [None] * n  # each agent's goal key, set on reset
        # each agent's _to_goal entry as (generation, callable); the generation counts
        # clears of _to_goal, so a held callable is the one the dict would give
        self._held: list[tuple | None] = [None] * n
        self._generation = 0

    def geodesic(self, positions: np.ndarray, goals: np.ndarray) -> np.ndarray:
        """Geodesic distance of each position to its goal, through a per-goal
        ``navmesh.distance_to`` (exact, cheap for a robot that moves a little)."""
        out = np.empty(len(positions))
        for k, (p, g) in enumerate(zip(positions, goals)):
            out[k] = self._field(self._goal_key(g), g)(p)
        return out

    @staticmethod
    def _goal_key(g) -> tuple:
        return tuple(np.round(np.asarray(g, float), 9))

    def _field(self, key: tuple, g):
        f = self._to_goal.get(key)
        if f is None:
            if len(self._to_goal) > 64:
                self._to_goal.clear()
                self._generation += 1
            f = self._to_goal[key] = self.nm.distance_to(g)
        return f

    def _agent_field(self, i: int):
        """Agent ``i``'s ``_field(self._keys[i], self.goal[i])``, without hashing its key every step."""
        held = self._held[i]
        if held is not None and held[0] == self._generation:
            return held[1]
        key = self._keys[i]
        if key is None:
            key = self._keys[i] = self._goal_key(self.goal[i])
        f = self._field(key, self.goal[i])
        self._held[i] = (self._generation, f)
        return f

    def reset(self, index: np.ndarray, positions: np.ndarray, goals: np.ndarray, start_distance: np.ndarray | None = None) -> None:
        index = np.asarray(index)
        positions = np.asarray(positions, float).reshape(-1, 3)
        goals = np.asarray(goals, float).reshape(-1, 3)
        d = self.geodesic(positions, goals)
        self.goal[index] = goals
        for i in np.arange(self.n)[index].tolist():
            self._keys[i] = self._goal_key(self.goal[i])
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

    def update(self, positions: np.ndarray, stop: np.ndarray, collided: np.ndarray, frames: np.ndarray,
               walked: np.ndarray | None = None) -> np.ndarray:
        """Advance every episode one step -> (n,) reward.  ``walked`` (n,) is the
        distance the body moved during the step (default: the straight displacement)."""
        positions = np.asarray(positions, float)
        moved = np.any(positions != self._last, axis=1)
        d = self.distance.copy()
        if moved.any():
            idx = np.nonzero(moved)[0]
            # as geodesic(positions[idx], self.goal[idx]), with the goal keys kept from reset
            field = self._agent_field
            new = np.array([field(i)(p) for i, p in zip(idx.tolist(), positions[idx])], float)
            # a point the navmesh cannot connect to the goal (a robot pushed off its island)
            # keeps the last distance, and the event is counted
            bad = ~np.isfinite(new)
            if bad.any():
                self.unreachable[idx[bad]] += 1
                d[idx[~bad]] = new[~bad]
            else:
                d[idx] = new
        if walked is None:
            walked = np.linalg.norm(positions - self._last, axis=1)
        self.path_length += walked
        self._last = positions.copy()
        self.collisions += np.asarray(collided, np.int64)
        self.steps += 1
        self.motion_frames += np.asarray(frames, np.int64)
        self.stopped = np.asarray(stop, bool).copy()
        self.success = self.stopped & (d < self.success_distance)
        r = reward(self.distance, d, self.success, self.slack_reward, self.success_reward)
        self.distance = d
        return r

    def update_one(self, positions: np.ndarray, stop: bool, collided: bool, frames: int, walked: float) -> float:
        """:meth:`update` of a one-agent task (``positions`` (1, 3)) in plain floats ->
        the reward (the same operations, so the same numbers)."""
        p = positions[0]
        prev = d = self.distance.item(0)
        if p.tolist() != self._last[0].tolist():
            new = float(self._agent_field(0)(p))
            if math.isfinite(new):
                d = new
            else:
                self.unreachable[0] += 1
        self.path_length[0] += walked
        self._last[0] = p
        self.collisions[0] += collided
        self.steps[0] += 1
        self.motion_frames[0] += frames
        self.stopped[0] = stop
        success = bool(stop) and d < self.success_distance
        self.success[0] = success
        self.distance[0] = d
        return self.slack_reward + (prev - d) + self.success_reward * (1.0 if success else 0.0)

    def measures_one(self, i: int) -> tuple[float, float]:
        """(spl, soft_spl) of agent ``i`` as floats: :func:`spl` / :func:`soft_spl` of its entries."""
        l, p = self.start_distance.item(i), self.path_length.item(i)
        s = 1.0 if self.success.item(i) else 0.0
        spl_i = s * l / _np_max(_np_max(p, l), 1e-12)
        l = _np_max(l, 1e-12)
        soft = _np_max(0.0, 1.0 - self.distance.item(i) / l)
        return spl_i, soft * l / _np_max(l, p)

    @property
    def spl(self) -> np.ndarray:
        return spl(self.success, self.start_distance, self.path_length)

    @property
    def soft_spl(self) -> np.ndarray:
        return soft_spl(self.distance, self.start_distance, self.path_length)


__all__ = ["PointNavTask", "spl", "soft_spl", "pointgoal_polar", "reward"]
