"""habitat-lab's ``EpisodeIterator``, verbatim (habitat-lab/habitat/core/dataset.py at
facebookresearch/habitat-lab 0fb6f43ffe806a8088a171b036336c093bcf604e, MIT License,
Copyright (c) Meta Platforms, Inc. and its affiliates): the reference
``armp_nav.datasets.EpisodeIterator`` is checked against (test-only).

Only its sources of randomness are swapped: ``random`` and ``np.random`` below are
stand-ins drawing from one ``numpy.random.Generator`` (:func:`use_generator`), the way
``armp_nav``'s iterator draws (``shuffle`` -> ``permutation``, ``randint(a, b)`` ->
``integers(a, b + 1)``, ``choice`` -> ``choice``), so both can be compared draw for draw.
"""
# flake8: noqa
from itertools import groupby
from typing import Dict, Iterator, List, Optional, Sequence, TypeVar, Union

import numpy as _np
from numpy import ndarray

T = TypeVar("T")
Episode = object


class _Random:
    rng = _np.random.default_rng(0)

    def seed(self, seed):  # the swapped iterator is seeded through use_generator instead
        pass

    def shuffle(self, x):
        x[:] = [x[int(i)] for i in self.rng.permutation(len(x))]

    def randint(self, a, b):
        return int(self.rng.integers(a, b + 1))

    def choice(self, a, size, replace=True):
        return [a[int(i)] for i in self.rng.choice(len(a), size, replace=replace)]


random = _Random()


class _NpRandom:
    random = random

    @staticmethod
    def seed(seed):
        pass

    @staticmethod
    def choice(a, size, replace=True):
        return random.choice(a, size, replace=replace)


class np:  # the iterator's only numpy uses: np.random.seed / np.random.choice
    random = _NpRandom


def use_generator(rng):
    """Draw every random number of the iterator from ``rng``."""
    random.rng = rng


class EpisodeIterator(Iterator[T]):
    """Episode Iterator class that gives options for how a list of episodes
    should be iterated.

    Some options are desirable for better internal simulator performance.

    More context: simulator suffers overhead when switching
    between scenes, therefore episodes of the same scene should be consecutively loaded. However, if too many consecutive episodes from same scene
    are feed into RL model, the model will risk overfitting that scene.
    Therefore it's better to load same scene consecutively and switch once a
    number threshold is reached.

    Currently supports the following features:

    - **Cycling:** when all episodes are iterated, cycle back to start instead of throwing StopIteration.
    - **Cycling with shuffle:** when cycling back, shuffle episodes groups grouped by scene.
    - **Group by scene:** episodes of same scene will be grouped and loaded consecutively.
    - **Set max scene repeat:** set a number threshold on how many episodes from the same scene can be loaded consecutively.
    - **Sample episodes:** sample the specified number of episodes.
    """

    def __init__(
        self,
        episodes: Sequence[T],
        cycle: bool = True,
        shuffle: bool = False,
        group_by_scene: bool = True,
        max_scene_repeat_episodes: int = -1,
        max_scene_repeat_steps: int = -1,
        num_episode_sample: int = -1,
        step_repetition_range: float = 0.2,
        seed: int = None,
    ) -> None:
        """..

        :param episodes: list of episodes.
        :param cycle: if :py:`True`, cycle back to first episodes when
            StopIteration.
        :param shuffle: if :py:`True`, shuffle scene groups when cycle. No
            effect if cycle is set to :py:`False`. Will shuffle grouped scenes
            if :p:`group_by_scene` is :py:`True`.
        :param group_by_scene: if :py:`True`, group episodes from same scene.
        :param max_scene_repeat_episodes: threshold of how many episodes from the same
            scene can be loaded consecutively. :py:`-1` for no limit
        :param max_scene_repeat_steps: threshold of how many steps from the same
            scene can be taken consecutively. :py:`-1` for no limit
        :param num_episode_sample: number of episodes to be sampled. :py:`-1`
            for no sampling.
        :param step_repetition_range: The maximum number of steps within each scene is uniformly drawn from [1 - step_repeat_range, 1 + step_repeat_range] * max_scene_repeat_steps on each scene switch.  This stops all workers from swapping scenes at the same time
        :param seed: Provide an option random seed (for numpy and random module) to make shuffling behavior deterministic.
        """
        if seed:
            random.seed(seed)
            np.random.seed(seed)

        # sample episodes
        if num_episode_sample >= 0:
            episodes = np.random.choice(  # type: ignore[assignment]
                episodes, num_episode_sample, replace=False  # type: ignore[arg-type]
            )

        if not isinstance(episodes, list):
            episodes = list(episodes)

        self.episodes = episodes
        self.cycle = cycle
        self.group_by_scene = group_by_scene
        self.shuffle = shuffle

        if shuffle:
            random.shuffle(self.episodes)

        if group_by_scene:
            self.episodes = self._group_scenes(self.episodes)

        self.max_scene_repetition_episodes = max_scene_repeat_episodes
        self.max_scene_repetition_steps = max_scene_repeat_steps

        self._rep_count = -1  # 0 corresponds to first episode already returned
        self._step_count = 0
        self._prev_scene_id: Optional[str] = None

        self._iterator = iter(self.episodes)

        self.step_repetition_range = step_repetition_range
        self._set_shuffle_intervals()

    def __iter__(self) -> "EpisodeIterator":
        return self

    def __next__(self) -> Episode:
        """Main logic for handling how episodes iterate.

        :return: next episode.
        """
        self._forced_scene_switch_if()

        next_episode = next(self._iterator, None)
        if next_episode is None:
            if not self.cycle:
                raise StopIteration

            self._iterator = iter(self.episodes)

            if self.shuffle:
                self._shuffle()

            next_episode = next(self._iterator)

        if (
            self._prev_scene_id != next_episode.scene_id
            and self._prev_scene_id is not None
        ):
            self._rep_count = 0
            self._step_count = 0

        self._prev_scene_id = next_episode.scene_id
        return next_episode

    def set_next_episode_by_index(self, episode_index: int) -> None:
        """
        Set the next episode to run by episode index. The new episode will be loading upon resetting the simulator.

        :param episode_index: The desired index for the next Episode queued by the iterator.
        """
        if episode_index < 0 or episode_index >= len(self.episodes):
            raise ValueError(
                f"Episode index is out of bounds: {episode_index}."
            )
        self._iterator = iter([self.episodes[episode_index]])

    def set_next_episode_by_id(self, episode_id: str) -> None:
        """
        Set the next episode to run by episode ID. The new episode will be loading upon resetting the simulator.

        :param episode_id: The desired id string for the next Episode queued by the iterator.
        """
        self._iterator = iter(self.episodes)
        for episode in self.episodes:
            if episode.episode_id == episode_id:
                break
            next(self._iterator, None)
        else:
            raise ValueError(f"Episode with ID {episode_id} not found.")

    def _forced_scene_switch(self) -> None:
        """
        Internal method to switch the scene. Moves remaining episodes from current scene to the end and switch to next scene episodes.
        """
        grouped_episodes = [
            list(g)
            for k, g in groupby(self._iterator, key=lambda x: x.scene_id)
        ]

        if len(grouped_episodes) > 1:
            # Ensure we swap by moving the current group to the end
            grouped_episodes = grouped_episodes[1:] + grouped_episodes[0:1]

        self._iterator = iter(sum(grouped_episodes, []))

    def _shuffle(self) -> None:
        """
        Internal method that shuffles the remaining episodes. If :py:`self.group_by_scene` is true, then shuffle groups of scenes.
        """
        assert self.shuffle
        episodes = list(self._iterator)

        random.shuffle(episodes)

        if self.group_by_scene:
            episodes = self._group_scenes(episodes)

        self._iterator = iter(episodes)

    def _group_scenes(
        self, episodes: Union[Sequence[Episode], List[Episode], ndarray]
    ) -> List[T]:
        """Internal method that groups episodes by scene
        Groups will be ordered by the order their first episode's appearance
        in the list of episodes.

        :param episodes: The Episodes to group and re-order.
        :return: The Episodes grouped and re-orderd by scene.

        So if the episodes list shuffled before calling this method,
        the scenes will be in a random order.
        """
        assert self.group_by_scene

        scene_sort_keys: Dict[str, int] = {}
        for e in episodes:
            if e.scene_id not in scene_sort_keys:
                scene_sort_keys[e.scene_id] = len(scene_sort_keys)

        return sorted(episodes, key=lambda e: scene_sort_keys[e.scene_id])  # type: ignore[arg-type]

    def step_taken(self) -> None:
        """
        Increments the step counter.
        """
        self._step_count += 1

    @staticmethod
    def _randomize_value(value: int, value_range: float) -> int:
        """
        Generates a random int from a uniform distribution centered at value within the provided range of variance.

        :param value: The int mean of the distribution for the sample.
        :param value_range: The float [0,1] which indicates the range of the sampling distribution as a ratio of the mean. For example, value_range==0.1 would produce a uniformly sampled value with a maximum 10% deviation of the mean [value*0.9, value*1.1].
        :return: The randomly sampled value from the distribution.
        """
        return random.randint(
            int(value * (1 - value_range)), int(value * (1 + value_range))
        )

    def _set_shuffle_intervals(self) -> None:
        """
        Sets or samples the maximum number of repeated episodes for a scene before shuffling.
        """
        if self.max_scene_repetition_episodes > 0:
            self._max_rep_episode = self.max_scene_repetition_episodes
        else:
            self._max_rep_episode = None

        if self.max_scene_repetition_steps > 0:
            self._max_rep_step = self._randomize_value(
                self.max_scene_repetition_steps, self.step_repetition_range
            )
        else:
            self._max_rep_step = None

    def _forced_scene_switch_if(self) -> None:
        """
        Triggers switching scenes and re-organizes the Episode queue if the maximum number of repetitions or steps per-scene has been reached.
        """
        do_switch = False
        self._rep_count += 1

        # Shuffle if a scene has been selected more than _max_rep_episode times in a row
        if (
            self._max_rep_episode is not None
            and self._rep_count >= self._max_rep_episode
        ):
            do_switch = True

        # Shuffle if a scene has been used for more than _max_rep_step steps in a row
        if (
            self._max_rep_step is not None
            and self._step_count >= self._max_rep_step
        ):
            do_switch = True

        if do_switch:
            self._forced_scene_switch()
            self._set_shuffle_intervals()
