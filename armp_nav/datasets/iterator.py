"""``EpisodeIterator``: habitat-lab's episode iterator (``habitat.core.dataset``), seeded.

The same semantics as habitat-lab's, option for option: ``shuffle`` shuffles the
episodes once at the start and again on every cycle; ``group_by_scene`` then orders
them so each scene's episodes are consecutive, scenes in the order of their first
episode; ``max_scene_repeat_episodes`` / ``max_scene_repeat_steps`` force a scene switch
(the current scene's remaining episodes move to the end of the queue) after that many
episodes / steps in one scene (the step cap drawn from
``[1 - step_repetition_range, 1 + step_repetition_range] * max_scene_repeat_steps`` at
each switch); ``num_episode_sample`` keeps that many episodes drawn without replacement;
``cycle`` starts over instead of stopping.

The one difference: randomness comes from a ``numpy.random.Generator`` built from
``seed`` (habitat-lab seeds Python's global ``random`` and ``numpy.random``, and only
for a truthy seed), so the order depends on the seed alone; ``seed`` is required
whenever anything is drawn.
"""

from __future__ import annotations

from collections import deque
from typing import Any, Iterator, Sequence

import numpy as np

from armp_nav.errors import InvalidConfigError


def _int(name: str, v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise InvalidConfigError(f"{name} must be an int (-1 for no limit), got {v!r}")
    return int(v)


class EpisodeIterator(Iterator[Any]):
    """Iterate ``episodes`` (objects with a ``scene_id``) as habitat-lab does (module docstring)."""

    def __init__(
        self,
        episodes: Sequence[Any],
        cycle: bool = True,
        shuffle: bool = False,
        group_by_scene: bool = True,
        max_scene_repeat_episodes: int = -1,
        max_scene_repeat_steps: int = -1,
        num_episode_sample: int = -1,
        step_repetition_range: float = 0.2,
        seed: int | np.random.Generator | None = None,
    ) -> None:
        for name, v in (("cycle", cycle), ("shuffle", shuffle), ("group_by_scene", group_by_scene)):
            if not isinstance(v, bool):
                raise InvalidConfigError(f"{name} must be a bool, got {v!r}")
        max_scene_repeat_episodes = _int("max_scene_repeat_episodes", max_scene_repeat_episodes)
        max_scene_repeat_steps = _int("max_scene_repeat_steps", max_scene_repeat_steps)
        num_episode_sample = _int("num_episode_sample", num_episode_sample)
        if isinstance(step_repetition_range, bool) or not isinstance(step_repetition_range, (int, float)) \
                or not 0.0 <= step_repetition_range <= 1.0:
            raise InvalidConfigError(f"step_repetition_range must be a number in [0, 1], got {step_repetition_range!r}")
        episodes = list(episodes)
        if not episodes:
            raise InvalidConfigError("EpisodeIterator needs at least one episode")
        draws = shuffle or num_episode_sample >= 0 or max_scene_repeat_steps > 0
        if isinstance(seed, np.random.Generator):
            self._rng = seed
        elif seed is None:
            if draws:
                raise InvalidConfigError("EpisodeIterator draws random numbers here (shuffle, num_episode_sample or "
                                         "max_scene_repeat_steps); pass seed= (an int or a numpy Generator)")
            self._rng = np.random.default_rng(0)  # never used
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0:
            self._rng = np.random.default_rng(int(seed))
        else:
            raise InvalidConfigError(f"seed must be an int >= 0, a numpy Generator or None, got {seed!r}")
        if num_episode_sample >= 0:
            if num_episode_sample > len(episodes):
                raise InvalidConfigError(f"num_episode_sample={num_episode_sample} is more than the "
                                         f"{len(episodes)} episodes")
            pick = self._rng.choice(len(episodes), num_episode_sample, replace=False)
            episodes = [episodes[int(i)] for i in pick]
        self.episodes = episodes
        self.cycle = cycle
        self.group_by_scene = group_by_scene
        self.shuffle = shuffle
        if shuffle:
            self.episodes = self._shuffled(self.episodes)
        if group_by_scene:
            self.episodes = self._group_scenes(self.episodes)
        self.max_scene_repetition_episodes = max_scene_repeat_episodes
        self.max_scene_repetition_steps = max_scene_repeat_steps
        self._rep_count = -1  # 0: the first episode has been returned
        self._step_count = 0
        self._prev_scene_id: str | None = None
        self._queue: deque = deque(self.episodes)  # habitat-lab's self._iterator, as a deque
        self.step_repetition_range = float(step_repetition_range)
        self._set_shuffle_intervals()

    def __iter__(self) -> "EpisodeIterator":
        return self

    def __next__(self) -> Any:
        self._forced_scene_switch_if()
        nxt = self._queue.popleft() if self._queue else None
        if nxt is None:
            if not self.cycle:
                raise StopIteration
            self._queue = deque(self.episodes)
            if self.shuffle:
                self._shuffle()
            nxt = self._queue.popleft()
        if self._prev_scene_id != nxt.scene_id and self._prev_scene_id is not None:
            self._rep_count = 0
            self._step_count = 0
        self._prev_scene_id = nxt.scene_id
        return nxt

    def set_next_episode_by_index(self, episode_index: int) -> None:
        """The next episode returned is ``self.episodes[episode_index]`` (then the queue is empty)."""
        if isinstance(episode_index, bool) or not isinstance(episode_index, (int, np.integer)) \
                or not 0 <= episode_index < len(self.episodes):
            raise InvalidConfigError(f"episode index {episode_index!r} is out of bounds [0, {len(self.episodes)})")
        self._queue = deque([self.episodes[int(episode_index)]])

    def set_next_episode_by_id(self, episode_id: str) -> None:
        """Continue the queue from the first episode with ``episode_id``."""
        for i, e in enumerate(self.episodes):
            if e.episode_id == episode_id:
                self._queue = deque(self.episodes[i:])
                return
        raise InvalidConfigError(f"no episode with id {episode_id!r}")

    def step_taken(self) -> None:
        """Count one step in the current scene (for ``max_scene_repeat_steps``)."""
        self._step_count += 1

    # ------------------------------------------------------------------ internals (habitat-lab's)
    def _shuffled(self, episodes: list) -> list:
        return [episodes[int(i)] for i in self._rng.permutation(len(episodes))]

    def _forced_scene_switch(self) -> None:
        """habitat-lab's: the leading run of one scene in the queue moves to its end (when
        another scene follows), in O(run length) instead of rebuilding the queue."""
        q = self._queue
        if not q:
            return
        first = q[0].scene_id
        k = 0
        for e in q:
            if e.scene_id != first:
                break
            k += 1
        if k < len(q):
            q.rotate(-k)

    def _shuffle(self) -> None:
        episodes = self._shuffled(list(self._queue))
        if self.group_by_scene:
            episodes = self._group_scenes(episodes)
        self._queue = deque(episodes)

    def _group_scenes(self, episodes: list) -> list:
        keys: dict[str, int] = {}
        for e in episodes:
            keys.setdefault(e.scene_id, len(keys))
        return sorted(episodes, key=lambda e: keys[e.scene_id])

    def _randomize_value(self, value: int, value_range: float) -> int:
        return int(self._rng.integers(int(value * (1 - value_range)), int(value * (1 + value_range)) + 1))

    def _set_shuffle_intervals(self) -> None:
        self._max_rep_episode = self.max_scene_repetition_episodes if self.max_scene_repetition_episodes > 0 else None
        if self.max_scene_repetition_steps > 0:
            self._max_rep_step = self._randomize_value(self.max_scene_repetition_steps, self.step_repetition_range)
        else:
            self._max_rep_step = None

    def _forced_scene_switch_if(self) -> None:
        do_switch = False
        self._rep_count += 1
        if self._max_rep_episode is not None and self._rep_count >= self._max_rep_episode:
            do_switch = True
        if self._max_rep_step is not None and self._step_count >= self._max_rep_step:
            do_switch = True
        if do_switch:
            self._forced_scene_switch()
            self._set_shuffle_intervals()


__all__ = ["EpisodeIterator"]
