"""Where a dataset env's next episode comes from: habitat-lab's episode iterator per
(sub-)env over that env's share of the scenes.

* One env (``gym.make(..., dataset=...)``): habitat-lab's ``Env`` -- an
  :class:`~armp_nav.datasets.iterator.EpisodeIterator` over every episode of the dataset,
  seeded with the env's seed, its options ``EnvConfig.iterator_options`` (habitat-lab's
  ``environment.iterator_options``, the same defaults); each ``reset`` takes the next
  episode, and the sim loads its scene when it is another one.
* A vector env: habitat-baselines' ``HabitatVectorEnvFactory.construct_envs`` -- the
  dataset's scenes shuffled (seeded), dealt round robin over the ``num_envs``
  sub-envs (:func:`scene_splits`; with fewer scenes than sub-envs each sub-env gets all
  of them, habitat's default), and sub-env ``i`` iterates the episodes of its scenes
  with seed ``seed + i`` as its own ``Env`` would.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from armp_nav.errors import InvalidConfigError

#: habitat-lab's defaults of ``habitat.environment.iterator_options``
ITERATOR_DEFAULTS: dict[str, Any] = {
    "cycle": True, "shuffle": True, "group_by_scene": True, "num_episode_sample": -1,
    "max_scene_repeat_episodes": -1, "max_scene_repeat_steps": 10_000, "step_repetition_range": 0.2,
}


def iterator_options(given: dict | None) -> dict[str, Any]:
    """:data:`ITERATOR_DEFAULTS` updated with ``given``; an unknown key raises
    InvalidConfigError naming the known ones (the values are the iterator's to check)."""
    if given is None:
        return dict(ITERATOR_DEFAULTS)
    if not isinstance(given, dict):
        raise InvalidConfigError(f"iterator_options must be a dict of habitat-lab's iterator options, "
                                 f"got {type(given).__name__}")
    unknown = sorted(set(given) - set(ITERATOR_DEFAULTS))
    if unknown:
        raise InvalidConfigError(f"iterator_options {unknown} are unknown; the options are {list(ITERATOR_DEFAULTS)}")
    return {**ITERATOR_DEFAULTS, **given}


def scene_splits(scene_ids: list[str], num_envs: int, rng: np.random.Generator) -> list[list[str]]:
    """habitat-baselines' split of the scenes over ``num_envs`` sub-envs: shuffled with
    ``rng``, then scene ``k`` to sub-env ``k % num_envs``; fewer scenes than sub-envs:
    every sub-env gets every scene (in the shuffled order)."""
    scenes = list(scene_ids)
    if not scenes:
        raise InvalidConfigError("the dataset has no scenes to split over the sub-envs")
    scenes = [scenes[int(i)] for i in rng.permutation(len(scenes))]
    if len(scenes) < num_envs:
        return [list(scenes) for _ in range(num_envs)]
    splits: list[list[str]] = [[] for _ in range(num_envs)]
    for k, s in enumerate(scenes):
        splits[k % num_envs].append(s)
    return splits


def make_iterator(dataset, scenes: list[str] | None, seed: int, options: dict[str, Any]):
    """The episode iterator of an env whose dataset holds ``scenes`` (None: all), seeded with ``seed``."""
    from armp_nav.datasets.iterator import EpisodeIterator

    keep = None if scenes is None else set(scenes)
    eps = [e for e in dataset.episodes if keep is None or e.scene_id in keep]
    return EpisodeIterator(eps, seed=int(seed), **options)


def draw_seed(rng: np.random.Generator) -> int:
    """A seed for an iterator of an env reset without one (from the env's own generator)."""
    return int(rng.integers(2**31 - 1))


__all__ = ["ITERATOR_DEFAULTS", "iterator_options", "scene_splits", "make_iterator", "draw_seed"]
