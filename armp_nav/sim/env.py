"""``PointNavEnv``: the gymnasium face of one agent (``armp_nav/PointNav-v0``).

>>> import gymnasium as gym, armp_nav
>>> env = gym.make("armp_nav/PointNav-v0", scene="two_story_house", motion="teleport")
>>> obs, info = env.reset(seed=0)
>>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

Observations (a Dict, Habitat's names): ``rgb (H, W, 3) uint8``, ``depth (H, W, 1)
float32`` metres, ``pointgoal_with_gps_compass (2,)`` (rho m, phi rad CCW) and
``proprio (23,)`` (see :data:`~armp_nav.sim.core.PROPRIO_SLICES`).  STOP ends the
episode (``terminated``); the step limit comes from ``register(max_episode_steps=500)``
(``truncated``).  ``reset(options={"episode": ...})`` picks an episode (an
:class:`~armp_nav.sim.episodes.Episode`, a Habitat episode dict, an id or an index);
``episode`` is the only option.  ``info["floor"]`` names the storey the robot is on
(:func:`armp_nav.topdown.storeys`).

Actions (:mod:`armp_nav.sim.actions`): velocity mode maps each input ``u`` in [-1, 1]
as Habitat does, ``v = lo + (u + 1) / 2 * (hi - lo)``, so ``[0, 0, 0]`` walks at the
middle of each range (0.25 m/s forward with the defaults) and STOP (which ends the
episode) is ``u = (-1/3, 0, 0)`` with the default ranges.

A Habitat dataset: ``gym.make(ENV_ID, dataset=".../v1/{split}/{split}.json.gz",
scenes_dir="data/scene_datasets", split="val")`` iterates the dataset's episodes as
habitat-lab's ``Env`` does (:mod:`armp_nav.sim.episode_source`: habitat-lab's episode
iterator, seeded with the reset's seed, ``iterator_options`` as habitat's); each
``reset`` starts the next episode and loads its scene when it is another one (the ARMP
model stays loaded).

Guarantees: every :class:`~armp_nav.sim.config.EnvConfig` field is checked against
its documented range at construction (``InvalidConfigError``); an action of the wrong
shape, a non-real (bool, complex, string) array, NaN or inf raises
``InvalidCommandError`` naming the action and the space, and finite inputs outside
[-1, 1] are clipped to it; reset options and episodes are checked (unknown option keys
``InvalidConfigError``, a malformed episode, a start or goal off the navmesh, or a
``start_rotation`` that is not a unit quaternion about +z within 1e-3:
``EpisodeFileError``).  The same seed gives the same episode (a generated episode's
id is derived from its content) and the same rollout, bit for bit.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from armp_nav.errors import EnvStateError, InvalidConfigError
from armp_nav.sim.config import EnvConfig, did_you_mean
from armp_nav.sim.core import PointNavSim


RESET_OPTIONS: tuple[str, ...] = ("episode",)


def check_reset_options(options: Any) -> dict[str, Any]:
    """``reset(options=...)`` as a dict: None or a dict whose keys are among
    :data:`RESET_OPTIONS`; anything else raises InvalidConfigError naming the key."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise InvalidConfigError(f"reset(options=...) must be a dict or None, got {type(options).__name__}")
    unknown = [k for k in options if k not in RESET_OPTIONS]
    if unknown:
        raise InvalidConfigError(
            f"reset options {sorted(map(repr, unknown))} are unknown{did_you_mean(unknown[0], RESET_OPTIONS)}; "
            f"the only option is 'episode'"
        )
    return options


class PointNavEnv(gym.Env):
    """PointNav for one Aliengo; keyword arguments are :class:`EnvConfig`'s fields."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, **kwargs: Any) -> None:
        self.config = EnvConfig.from_kwargs(**kwargs)
        self.render_mode = self.config.render_mode
        self.sim = PointNavSim(self.config, n=1)
        # one rendered frame per step: ``time_step`` simulated seconds apart (velocity / waypoint actions)
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / self.config.time_step}
        self.action_space = self.sim.actions.space
        self.observation_space = self.sim.observation_space
        self._needs_reset = True
        self._trajectory: list[np.ndarray] = []
        self._iterator = None  # a dataset's episode iterator (made on the first / a seeded reset)

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = check_reset_options(options)
        choice = options.get("episode")
        if self.sim.dataset is not None:
            from armp_nav.sim import episode_source as es

            if self._iterator is None or seed is not None:
                opts = es.iterator_options(dict(self.config.iterator_options or ()))
                self._iterator = es.make_iterator(self.sim.dataset, None,
                                                  es.draw_seed(self.np_random) if seed is None else seed, opts)
            if choice is None:
                choice = next(self._iterator)
        episode = self.sim.pick_episode(self.np_random, choice)
        self.sim.reset_agents(np.array([0]), [episode])
        self._needs_reset = False
        self._trajectory = [self.sim.state.position[0].copy()]
        return self._obs(), self.sim.agent_info(0)

    def step(self, action):
        if self._needs_reset:
            raise EnvStateError(
                "step() called before reset() (or after the episode ended); call env.reset() first"
            )
        sim = self.sim
        reward, done = sim.step(sim.actions.validate(action))
        if self._iterator is not None:
            self._iterator.step_taken()
        recorded = sim.last_outcome.trajectory
        if recorded:
            self._trajectory += [s.position[0].copy() for s in recorded]
        else:
            self._trajectory.append(sim.state.position[0].copy())
        done = done.item(0)
        if done:
            self._needs_reset = True
        return self._obs(), reward.item(0), done, False, sim.agent_info(0)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self.sim.current[0] is None:
            raise EnvStateError("render() needs an episode; call env.reset() first")
        return self.sim.composite(0, trajectory=np.array(self._trajectory))

    def close(self) -> None:
        self.sim.close()

    # ------------------------------------------------------------------ helpers
    def _obs(self) -> dict[str, np.ndarray]:
        return {k: v[0] for k, v in self.sim.observations().items()}

    @property
    def episode(self):
        """The current :class:`~armp_nav.sim.episodes.Episode`."""
        return self.sim.current[0]

    @property
    def trajectory(self) -> np.ndarray:
        """(m, 3) the robot's ground points so far this episode (per motion frame when recording)."""
        return np.array(self._trajectory)


__all__ = ["PointNavEnv"]
