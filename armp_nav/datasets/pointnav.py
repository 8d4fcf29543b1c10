"""``PointNavDataset``: a habitat-lab PointNav v1 dataset, as habitat-lab lays it out.

Layout (habitat-lab's ``PointNavDatasetV1``)::

    data/datasets/pointnav/<name>/v1/{split}/{split}.json.gz      episodes, or {"episodes": []}
    data/datasets/pointnav/<name>/v1/{split}/content/<scene>.json.gz   one per scene (train splits)

``path`` may hold ``{split}`` (habitat's ``DATA_PATH`` template), filled with ``split``.
When the top file's folder has the content folder (``content_scenes_path``, default
``{data_path}/content/{scene}.json.gz``, a top file may name another), every content
file is read, scenes in sorted order, after the top file's own episodes; else the top
file's episodes are all.  ``content_scenes`` keeps only the scenes named (``"*"``: all).

``scene_id`` resolution is habitat-lab's: with ``scenes_dir``, a leading
``data/scene_datasets/`` (:data:`DEFAULT_SCENE_PATH_PREFIX`) is dropped and the rest
joined onto ``scenes_dir`` (an absolute ``scene_id`` stays itself); without it the id is
taken as it is.  A shipped scene name (``armp_nav.scenes.SHIPPED_SCENES``) that is no file
under ``scenes_dir`` stays the name.  Positions are converted to the project's z-up frame
on reading (:mod:`armp_nav.datasets.habitat_frame`); ``Episode.extra`` keeps the file's
dict, the resolved id and the source file.
"""

from __future__ import annotations

import dataclasses
import os
import warnings
from pathlib import Path
from typing import Any, Iterable, Sequence

from armp_nav.datasets.iterator import EpisodeIterator
from armp_nav.datasets.stage import stage_up_axis
from armp_nav.errors import DatasetError, EpisodeFileError
from armp_nav.sim import episodes as ep

DEFAULT_SCENE_PATH_PREFIX = "data/scene_datasets/"
CONTENT_SCENES_PATH = "{data_path}/content/{scene}.json.gz"
ALL_SCENES_MASK = "*"
#: accepted ``scene_up_axis`` options (as :func:`armp_nav.scenes.load`'s ``up_axis``)
UP_AXIS_OPTIONS: tuple[str | None, ...] = (None, "y", "z", "auto")


class DatasetWarning(UserWarning):
    """Something in a dataset could not be used as habitat would (e.g. a named config is missing)."""


def resolve_scene_id(scene_id: str, scenes_dir: str | Path | None) -> str:
    """habitat-lab's ``PointNavDatasetV1.from_json`` resolution of ``scene_id`` (module docstring)."""
    if scenes_dir is None:
        return scene_id
    sid = scene_id[len(DEFAULT_SCENE_PATH_PREFIX):] if scene_id.startswith(DEFAULT_SCENE_PATH_PREFIX) else scene_id
    return os.path.join(str(scenes_dir), sid)


def _shipped() -> tuple[str, ...]:
    from armp_nav.scenes import catalog

    return tuple(catalog.SHIPPED_SCENES)


def _fill_split(path: str | Path, split: str | None) -> Path:
    text = str(path)
    if "{split}" in text:
        if not isinstance(split, str) or not split or "/" in split or os.sep in split:
            raise DatasetError(f"dataset path {text!r} holds '{{split}}': pass split= (e.g. 'train', 'val'), "
                               f"got {split!r}")
        text = text.replace("{split}", split)
    return Path(text)


class PointNavDataset:
    """Episodes of a Habitat PointNav dataset in the project's frame.

    episodes : list of :class:`armp_nav.sim.episodes.Episode` (z-up; ``scene_id`` resolved).
    path : the top file; scenes_dir : as given; files : every file read, in order.
    """

    def __init__(self, episodes: Sequence[ep.Episode], path: str | Path | None = None,
                 scenes_dir: str | Path | None = None, scene_up_axis: str | None = None,
                 files: Sequence[Path] = ()) -> None:
        if scene_up_axis not in UP_AXIS_OPTIONS:
            raise DatasetError(f"scene_up_axis must be None, 'y', 'z' or 'auto', got {scene_up_axis!r}")
        self.episodes: list[ep.Episode] = list(episodes)
        self.path = None if path is None else Path(path)
        self.scenes_dir = None if scenes_dir is None else Path(scenes_dir)
        self.files = list(files)
        self._up_option = scene_up_axis
        self._up_cache: dict[str, str | None] = {}
        self._by_scene: dict[str, list[ep.Episode]] = {}
        for e in self.episodes:
            self._by_scene.setdefault(e.scene_id, []).append(e)

    # ------------------------------------------------------------------ reading
    @classmethod
    def from_habitat(cls, path: str | Path, scenes_dir: str | Path | None = None, split: str | None = None,
                     scene_up_axis: str | None = None,
                     content_scenes: Iterable[str] = (ALL_SCENES_MASK,)) -> "PointNavDataset":
        """Read the dataset whose top file is ``path`` (module docstring).

        Raises :class:`~armp_nav.errors.DatasetError` for a missing top file or scenes
        folder, a missing scene file, a content scene asked for that has no file, or an
        empty dataset; :class:`~armp_nav.errors.EpisodeFileError` (naming the file and the
        episode) for unreadable gzip / JSON and malformed episodes, and for a file in the
        project's old z-up dialect (naming the converter).
        """
        if scene_up_axis not in UP_AXIS_OPTIONS:
            raise DatasetError(f"scene_up_axis must be None, 'y', 'z' or 'auto', got {scene_up_axis!r}")
        top = _fill_split(path, split)
        if not top.is_file():
            raise DatasetError(f"dataset file {str(top)!r} does not exist (expected habitat-lab's "
                               "data/datasets/pointnav/<name>/v1/<split>/<split>.json.gz)")
        if scenes_dir is not None and not Path(scenes_dir).is_dir():
            raise DatasetError(f"scenes_dir {str(scenes_dir)!r} is not a folder (expected the folder scene_ids "
                               "are relative to, e.g. data/scene_datasets)")
        wanted = list(content_scenes) if not isinstance(content_scenes, str) else [content_scenes]
        if not wanted or not all(isinstance(s, str) and s for s in wanted):
            raise DatasetError(f"content_scenes must be scene names or '*', got {content_scenes!r}")
        doc = ep.read_document(top)
        template = doc.get("content_scenes_path", CONTENT_SCENES_PATH)
        if not isinstance(template, str) or template.count("{scene}") != 1:
            raise DatasetError(f"dataset file {str(top)!r}: content_scenes_path must be a string with one "
                               f"'{{scene}}', got {template!r}")
        data_path = str(top.parent)
        files = [top]
        eps = _resolve(ep.parse(doc["episodes"], top), top, scenes_dir)
        head, ext = template.split("{scene}")
        content_dir = Path(head.format(data_path=data_path))
        if content_dir.is_dir():
            present = sorted(f.name[: -len(ext)] for f in content_dir.iterdir() if f.name.endswith(ext) and f.is_file())
            scenes = present if ALL_SCENES_MASK in wanted else wanted
            missing = [s for s in scenes if s not in present]
            if missing:
                raise DatasetError(f"dataset {str(top)!r}: no content file for scene(s) {missing} in "
                                   f"{str(content_dir)!r}; it has {present[:20]}")
            for scene in scenes:
                f = Path(template.format(data_path=data_path, scene=scene))
                files.append(f)
                eps += _resolve(ep.read(f), f, scenes_dir)
        elif ALL_SCENES_MASK not in wanted:
            keep = set(wanted)
            eps = [e for e in eps if _scene_name(e.extra["habitat"]["scene_id"]) in keep]
        if not eps:
            raise DatasetError(f"dataset {str(top)!r} holds no episodes (content folder {str(content_dir)!r} "
                               f"{'has none' if content_dir.is_dir() else 'does not exist'})")
        ds = cls(eps, path=top, scenes_dir=scenes_dir, scene_up_axis=scene_up_axis, files=files)
        ds._check_scene_files()
        return ds

    def _check_scene_files(self) -> None:
        shipped = _shipped()
        for sid, eps in self._by_scene.items():
            if sid in shipped or Path(sid).is_file():
                continue
            e = eps[0]
            raw = e.extra.get("habitat", {}).get("scene_id", sid)
            where = f" (scene_id {raw!r} joined onto scenes_dir {str(self.scenes_dir)!r})" if self.scenes_dir else ""
            raise DatasetError(
                f"episode file {e.extra.get('source', str(self.path))!r}: scene file {sid!r} of episodes "
                f"{[x.episode_id for x in eps][:10]} does not exist{where}; expected a mesh file or a shipped "
                f"scene name ({', '.join(shipped)})")

    # ------------------------------------------------------------------ queries
    @property
    def scene_ids(self) -> list[str]:
        """The resolved scene ids, sorted and unique (habitat-lab's ``Dataset.scene_ids``)."""
        return sorted(self._by_scene)

    @property
    def num_episodes(self) -> int:
        return len(self.episodes)

    def __len__(self) -> int:
        return len(self.episodes)

    def episodes_for(self, scene_id: str) -> list[ep.Episode]:
        """The episodes on ``scene_id`` (a resolved id from :attr:`scene_ids`), in file order."""
        self._known(scene_id)
        return list(self._by_scene[scene_id])

    def _known(self, scene_id: str) -> None:
        if scene_id not in self._by_scene:
            raise DatasetError(f"dataset {str(self.path)!r} has no scene {scene_id!r}; its scenes: "
                               f"{self.scene_ids[:20]}")

    def scene_up_axis(self, scene_id: str) -> str | None:
        """The ``up_axis`` to load ``scene_id`` with (``armp_nav.scenes.load``): ``"y"`` / ``"z"``
        from the scene's habitat stage config or scene dataset config
        (:func:`armp_nav.datasets.stage.stage_up_axis`) where the dataset has them, else the
        ``scene_up_axis`` option (None, ``"y"``, ``"z"`` or ``"auto"``)."""
        self._known(scene_id)
        if scene_id not in self._up_cache:
            axis = None
            if scene_id not in _shipped() or Path(scene_id).is_file():
                axis = stage_up_axis(scene_id, self.scenes_dir, self._dataset_config(scene_id))
            self._up_cache[scene_id] = axis if axis is not None else self._up_option
        return self._up_cache[scene_id]

    def _dataset_config(self, scene_id: str) -> Path | None:
        """The scene dataset config the episodes of ``scene_id`` name (``scene_dataset_config``,
        habitat-lab's field; ``"default"``: none), found as written or, like ``scene_id``,
        under ``scenes_dir``; a named config that is nowhere warns (:class:`DatasetWarning`)."""
        named = sorted({str(e.extra.get("habitat", {}).get("scene_dataset_config", "default"))
                        for e in self._by_scene[scene_id]} - {"default", ""})
        if not named:
            return None
        if len(named) > 1:
            raise DatasetError(f"dataset {str(self.path)!r}: the episodes of scene {scene_id!r} name different "
                               f"scene dataset configs {named}; expected one")
        given = named[0]
        tries = [Path(given)]
        if self.scenes_dir is not None:
            rel = given[2:] if given.startswith("./") else given
            tries.append(Path(resolve_scene_id(rel, self.scenes_dir)))
        for t in tries:
            if t.is_file():
                return t
        warnings.warn(f"dataset {str(self.path)!r}: scene dataset config {given!r} named by the episodes of "
                      f"{scene_id!r} is not at {[str(t) for t in tries]}; the scene's up axis comes from stage "
                      "configs beside it or the scene_up_axis option instead", DatasetWarning, stacklevel=3)
        return None

    def validate_scene(self, scene_id: str, navmesh: Any) -> None:
        """Every episode on ``scene_id`` must start and end on ``navmesh``, start and goal on
        one island; else :class:`~armp_nav.errors.DatasetError` naming the file, the
        episodes and what was expected (episodes are never moved)."""
        eps = self.episodes_for(scene_id)
        by_file: dict[str, list[ep.Episode]] = {}
        for e in eps:
            by_file.setdefault(str(e.extra.get("source", self.path)), []).append(e)
        for source, group in by_file.items():
            try:
                ep.validate(group, navmesh, scene_id, source=f"episode file {source!r}")
            except DatasetError:
                raise
            except EpisodeFileError as exc:
                raise DatasetError(str(exc)) from exc

    def get_episode_iterator(self, seed: int | Any = None, shuffle: bool = True, group_by_scene: bool = True,
                             max_scene_repeat_episodes: int = -1, cycle: bool = True,
                             **kwargs: Any) -> EpisodeIterator:
        """habitat-lab's episode iterator over :attr:`episodes`
        (:class:`~armp_nav.datasets.iterator.EpisodeIterator`; also ``max_scene_repeat_steps``,
        ``num_episode_sample``, ``step_repetition_range``); the dataset's list is not reordered."""
        return EpisodeIterator(list(self.episodes), cycle=cycle, shuffle=shuffle, group_by_scene=group_by_scene,
                               max_scene_repeat_episodes=max_scene_repeat_episodes, seed=seed, **kwargs)

    # ------------------------------------------------------------------ writing
    def save(self, path: str | Path) -> Path:
        """Write every episode to one Habitat ``.json.gz`` (Habitat's frame, scene ids as read)."""
        return ep.save(path, self.episodes)

    def __repr__(self) -> str:
        return (f"PointNavDataset({str(self.path)!r}, {len(self.episodes)} episodes, "
                f"{len(self._by_scene)} scenes)")


def _scene_name(scene_id: str) -> str:
    """habitat-lab's ``Dataset.scene_from_scene_path``: the file name without its extension."""
    return os.path.splitext(os.path.basename(scene_id))[0]


def _resolve(eps: list[ep.Episode], source: Path, scenes_dir: str | Path | None) -> list[ep.Episode]:
    shipped = _shipped()
    out = []
    for e in eps:
        raw = e.scene_id
        sid = resolve_scene_id(raw, scenes_dir)
        if scenes_dir is not None and raw in shipped and not Path(sid).is_file():
            sid = raw
        extra = dict(e.extra)
        extra.update(resolved_scene_id=sid, source=str(source))
        out.append(dataclasses.replace(e, scene_id=sid, extra=extra))
    return out


__all__ = ["PointNavDataset", "DatasetWarning", "resolve_scene_id", "DEFAULT_SCENE_PATH_PREFIX", "CONTENT_SCENES_PATH",
           "ALL_SCENES_MASK", "UP_AXIS_OPTIONS"]
