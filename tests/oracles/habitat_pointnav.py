"""habitat-lab's ``PointNavDatasetV1`` reading logic (habitat-lab/habitat/datasets/pointnav/
pointnav_dataset.py at facebookresearch/habitat-lab 0fb6f43ffe806a8088a171b036336c093bcf604e,
MIT License, Copyright (c) Meta Platforms, Inc. and its affiliates), the reference the
project's reader and writer are checked against (test-only).

The method bodies are habitat-lab's, line for line; only its imports are replaced:
``NavigationEpisode`` / ``NavigationGoal`` / ``ShortestPathPoint`` are keyword-only
dataclasses with habitat-lab's fields (its attrs classes refuse unknown keys and missing
required ones the same way), and the omegaconf config is a ``SimpleNamespace`` with
``data_path``, ``split``, ``scenes_dir`` and ``content_scenes``.
"""
# flake8: noqa
import gzip
import json
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

ALL_SCENES_MASK = "*"
CONTENT_SCENES_PATH_FIELD = "content_scenes_path"
DEFAULT_SCENE_PATH_PREFIX = "data/scene_datasets/"


@dataclass(kw_only=True)
class NavigationGoal:
    position: List[float]
    radius: Optional[float] = None


@dataclass(kw_only=True)
class ShortestPathPoint:
    position: List[Any]
    rotation: List[Any]
    action: Optional[int] = None


@dataclass(kw_only=True)
class NavigationEpisode:
    episode_id: str
    scene_id: str
    scene_dataset_config: str = "default"
    additional_obj_config_paths: List[str] = field(default_factory=list)
    start_position: List[float]
    start_rotation: List[float]
    info: Optional[Dict[str, Any]] = None
    goals: List[NavigationGoal]
    start_room: Optional[str] = None
    shortest_paths: Optional[List[List[ShortestPathPoint]]] = None


class PointNavDatasetV1:
    episodes: List[NavigationEpisode]
    content_scenes_path: str = "{data_path}/content/{scene}.json.gz"

    @staticmethod
    def scene_from_scene_path(scene_path: str) -> str:
        return os.path.splitext(os.path.basename(scene_path))[0]

    @staticmethod
    def _get_scenes_from_folder(content_scenes_path: str, dataset_dir: str) -> List[str]:
        scenes: List[str] = []
        content_dir = content_scenes_path.split("{scene}")[0]
        scene_dataset_ext = content_scenes_path.split("{scene}")[1]
        content_dir = content_dir.format(data_path=dataset_dir)
        if not os.path.exists(content_dir):
            return scenes

        for filename in os.listdir(content_dir):
            if filename.endswith(scene_dataset_ext):
                scene = filename[: -len(scene_dataset_ext)]
                scenes.append(scene)
        scenes.sort()
        return scenes

    def _load_from_file(self, fname: str, scenes_dir: str) -> None:
        with gzip.open(fname, "rt") as f:
            self.from_json(f.read(), scenes_dir=scenes_dir)

    def build_content_scenes_filter(self, config):
        scenes_to_load = set(config.content_scenes)

        def _filter(ep):
            return (
                ALL_SCENES_MASK in scenes_to_load
                or self.scene_from_scene_path(ep.scene_id) in scenes_to_load
            )

        return _filter

    def __init__(self, config=None) -> None:
        self.episodes = []

        if config is None:
            return

        datasetfile_path = config.data_path.format(split=config.split)

        self._load_from_file(datasetfile_path, config.scenes_dir)

        # Read separate file for each scene
        dataset_dir = os.path.dirname(datasetfile_path)
        has_individual_scene_files = os.path.exists(
            self.content_scenes_path.split("{scene}")[0].format(
                data_path=dataset_dir
            )
        )
        if has_individual_scene_files:
            scenes = config.content_scenes
            if ALL_SCENES_MASK in scenes:
                scenes = self._get_scenes_from_folder(
                    content_scenes_path=self.content_scenes_path,
                    dataset_dir=dataset_dir,
                )

            for scene in scenes:
                scene_filename = self.content_scenes_path.format(
                    data_path=dataset_dir, scene=scene
                )

                self._load_from_file(scene_filename, config.scenes_dir)

        else:
            self.episodes = list(
                filter(self.build_content_scenes_filter(config), self.episodes)
            )

    def from_json(self, json_str: str, scenes_dir: Optional[str] = None) -> None:
        deserialized = json.loads(json_str)
        if CONTENT_SCENES_PATH_FIELD in deserialized:
            self.content_scenes_path = deserialized[CONTENT_SCENES_PATH_FIELD]

        for episode in deserialized["episodes"]:
            episode = NavigationEpisode(**episode)

            if scenes_dir is not None:
                if episode.scene_id.startswith(DEFAULT_SCENE_PATH_PREFIX):
                    episode.scene_id = episode.scene_id[
                        len(DEFAULT_SCENE_PATH_PREFIX) :
                    ]

                episode.scene_id = os.path.join(scenes_dir, episode.scene_id)

            for g_index, goal in enumerate(episode.goals):
                episode.goals[g_index] = NavigationGoal(**goal)
            if episode.shortest_paths is not None:
                for path in episode.shortest_paths:
                    for p_index, point in enumerate(path):
                        path[p_index] = ShortestPathPoint(**point)
            self.episodes.append(episode)

    @property
    def scene_ids(self) -> List[str]:
        return sorted({episode.scene_id for episode in self.episodes})
