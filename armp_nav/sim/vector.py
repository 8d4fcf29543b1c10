"""``PointNavVectorEnv``: ``num_envs`` PointNav agents in one process, stepped in one batch.

``gymnasium.make_vec("armp_nav/PointNav-v0", num_envs=16, motion="armp")`` builds it (the
registered ``vector_entry_point``); ``vectorization_mode="sync" | "async"`` gives
gymnasium's own vector envs over :class:`~armp_nav.sim.env.PointNavEnv` instead.

Why our own: with the ARMP backend every robot's planner frame is one row of a single
batched forward pass, and the teleport backend's navmesh ``try_step`` is batched too,
which gymnasium's Sync/Async vector envs (one env object per agent) cannot share.

Semantics follow gymnasium's vector API with ``AutoresetMode.NEXT_STEP``: after a
sub-env terminates or truncates, its next ``step`` resets it (its action is ignored,
reward 0, both flags False).  The time limit (``max_episode_steps``, 500 by default from
the registration) truncates here, as ``TimeLimit`` does for a single env.  ``infos`` is
gymnasium's dict of arrays with ``_key`` masks.

With ``dataset=`` the sub-envs share the dataset's scenes as habitat-baselines' vector
env does (:mod:`armp_nav.sim.episode_source`): at a seeded (or the first) reset the
scenes are shuffled with the seed and dealt round robin over the sub-envs (all of
them to each when there are fewer scenes than sub-envs), and sub-env ``i`` iterates
its scenes' episodes with habitat-lab's iterator seeded ``seed + i``; a sub-env's reset
loads its next episode's scene.  All robots of all scenes still step in one batch (ARMP:
one network pass per frame).  ``scene_splits`` holds each sub-env's scenes.

Without a dataset, ``scenes=[a, b, ...]`` puts sub-env ``i`` on ``scenes[i % len(scenes)]``
(each with its scene's episode set, or generated episodes), in one batch likewise.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from armp_nav.errors import EnvStateError, InvalidConfigError
from armp_nav.sim.actions import ActionBox
from armp_nav.sim.config import EnvConfig
from armp_nav.sim.core import PointNavSim
from armp_nav.sim.env import check_reset_options


class PointNavVectorEnv(VectorEnv):
    """``num_envs`` agents; other keyword arguments are :class:`EnvConfig`'s fields."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, num_envs: int = 1, max_episode_steps: int | None = 500, scenes: list[str] | None = None,
                 **kwargs: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise InvalidConfigError(f"num_envs must be an int >= 1, got {num_envs!r}")
        if max_episode_steps is not None and (not isinstance(max_episode_steps, (int, np.integer)) or max_episode_steps < 1):
            raise InvalidConfigError(f"max_episode_steps must be an int >= 1 or None, got {max_episode_steps!r}")
        self.config = EnvConfig.from_kwargs(**kwargs)
        self.num_envs = int(num_envs)
        self.max_episode_steps = max_episode_steps
        self.render_mode = self.config.render_mode
        per_env = None
        if scenes is not None:
            if isinstance(scenes, (str, bytes)) or not isinstance(scenes, (list, tuple)) or not scenes \
                    or not all(isinstance(s, str) and s for s in scenes):
                raise InvalidConfigError(f"scenes must be a non-empty list of scene names or paths, got {scenes!r}")
            if self.config.dataset is not None:
                raise InvalidConfigError("give dataset= or scenes=, not both: a dataset's sub-envs take its scenes")
            per_env = [scenes[i % len(scenes)] for i in range(self.num_envs)]
        self.sim = PointNavSim(self.config, n=self.num_envs, scenes=per_env)
        # one rendered frame per step: ``time_step`` simulated seconds apart (velocity / waypoint actions)
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / self.config.time_step}
        self.single_action_space = self.sim.actions.space
        self.single_observation_space = self.sim.observation_space
        if isinstance(self.single_action_space, ActionBox):  # batch_space's Box, with the cheaper sample()
            self.action_space = ActionBox.batched(self.single_action_space, self.num_envs)
        else:
            self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._rngs: list[np.random.Generator] = [np.random.default_rng() for _ in range(self.num_envs)]
        self._autoreset = np.zeros(self.num_envs, bool)
        self._elapsed = np.zeros(self.num_envs, np.int64)
        self._started = False
        self._iterators: list | None = None  # a dataset's episode iterator per sub-env
        self.scene_splits: list[list[str]] | None = None

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        """Reset every sub-env.  ``seed`` int seeds sub-env i with ``seed + i``;
        ``options={"episode": [...]}`` gives one episode choice per sub-env."""
        super().reset(seed=seed if isinstance(seed, int) or seed is None else None)
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise EnvStateError(f"reset(seed=...) got {len(seeds)} seeds for {self.num_envs} sub-envs")
        for i, s in enumerate(seeds):
            if s is not None or not self._started:
                self._rngs[i] = np.random.default_rng(s)
        options = check_reset_options(options)
        choices = options.get("episode")
        if choices is None:
            choices = [None] * self.num_envs
        elif not isinstance(choices, (list, tuple)) or len(choices) != self.num_envs:
            raise InvalidConfigError(f"options['episode'] must be a list of {self.num_envs} choices (one per sub-env)")
        if self.sim.dataset is not None and (self._iterators is None or seed is not None):
            self._split_scenes(seed)
        if self._iterators is not None:
            choices = [next(self._iterators[i]) if c is None else c for i, c in enumerate(choices)]
        eps = [self.sim.pick_episode(self._rngs[i], c, agent=i) for i, c in enumerate(choices)]
        self.sim.reset_agents(np.arange(self.num_envs), eps)
        self._autoreset[:] = False
        self._elapsed[:] = 0
        self._started = True
        return self._obs(), self._infos()

    def step(self, actions):
        if not self._started:
            raise EnvStateError("step() called before reset(); call envs.reset() first")
        a = self.sim.actions.validate(actions, n=self.num_envs)
        resetting = np.nonzero(self._autoreset)[0]
        if resetting.size:
            if self._iterators is not None:
                eps = [self.sim.pick_episode(self._rngs[i], next(self._iterators[i]), agent=i) for i in resetting]
            else:
                eps = [self.sim.pick_episode(self._rngs[i], agent=i) for i in resetting]
            self.sim.reset_agents(resetting, eps)
            self._elapsed[resetting] = 0
            # those agents stand still this step (their action is ignored, as gymnasium's NEXT_STEP)
            a = a.copy()
            a[resetting] = self._stop_action()
        reward, terminated = self.sim.step(a)
        if self._iterators is not None:
            for it in self._iterators:
                it.step_taken()
        self._elapsed += 1
        truncated = np.zeros(self.num_envs, bool)
        if self.max_episode_steps is not None:
            truncated = (self._elapsed >= self.max_episode_steps) & ~terminated
        if resetting.size:
            # undo the placeholder step's bookkeeping: the reset state is what they report
            reward[resetting] = 0.0
            terminated[resetting] = False
            truncated[resetting] = False
            eps = [self.sim.current[i] for i in resetting]
            self.sim.reset_agents(resetting, eps)
            self._elapsed[resetting] = 0
        self._autoreset = terminated | truncated
        return self._obs(), reward.astype(np.float64), terminated, truncated, self._infos()

    def _split_scenes(self, seed) -> None:
        """The dataset's scenes over the sub-envs and their iterators (module docstring)."""
        from armp_nav.sim import episode_source as es

        ds = self.sim.dataset
        base = int(seed) if isinstance(seed, (int, np.integer)) else es.draw_seed(self.np_random)
        self.scene_splits = es.scene_splits(ds.scene_ids, self.num_envs, np.random.default_rng(base))
        opts = es.iterator_options(dict(self.config.iterator_options or ()))
        self._iterators = [es.make_iterator(ds, s, base + i, opts) for i, s in enumerate(self.scene_splits)]

    def _stop_action(self):
        mode = self.sim.actions.name
        if mode == "discrete":
            return 0
        if mode == "velocity":
            return np.zeros(3)
        return np.zeros(2)

    def _obs(self) -> dict[str, np.ndarray]:
        return self.sim.observations()

    def _infos(self) -> dict[str, Any]:
        info = self.sim.batched_info()
        out: dict[str, Any] = {}
        mask = np.ones(self.num_envs, bool)
        for k, v in info.items():
            out[k] = v
            out[f"_{k}"] = mask.copy()
        return out

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return tuple(self.sim.composite(i) for i in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        self.sim.close()


__all__ = ["PointNavVectorEnv"]
