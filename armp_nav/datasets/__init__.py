"""Habitat datasets as habitat-lab lays them out, read into the project's z-up world.

Modules: :mod:`~armp_nav.datasets.habitat_frame` (Habitat's y-up frame <-> ours: the
matrix and the yaw rule, the one place they are written), :mod:`~armp_nav.datasets.pointnav`
(:class:`PointNavDataset`, habitat-lab's ``PointNavDatasetV1`` layout and ``scene_id``
resolution), :mod:`~armp_nav.datasets.iterator` (:class:`EpisodeIterator`, habitat-lab's
episode iterator with a seeded ``numpy.random.Generator``), :mod:`~armp_nav.datasets.stage`
(a scene's up axis from habitat stage / scene dataset configs).

Importing this package loads none of them; the names below load on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

_NAMES = {
    "PointNavDataset": "armp_nav.datasets.pointnav",
    "DatasetWarning": "armp_nav.datasets.pointnav",
    "resolve_scene_id": "armp_nav.datasets.pointnav",
    "DEFAULT_SCENE_PATH_PREFIX": "armp_nav.datasets.pointnav",
    "CONTENT_SCENES_PATH": "armp_nav.datasets.pointnav",
    "EpisodeIterator": "armp_nav.datasets.iterator",
    "stage_up_axis": "armp_nav.datasets.stage",
    "position_from_habitat": "armp_nav.datasets.habitat_frame",
    "position_to_habitat": "armp_nav.datasets.habitat_frame",
    "yaw_from_habitat": "armp_nav.datasets.habitat_frame",
    "yaw_to_habitat": "armp_nav.datasets.habitat_frame",
    "HABITAT_TO_WORLD": "armp_nav.datasets.habitat_frame",
}


def __getattr__(name: str) -> Any:
    mod = _NAMES.get(name)
    if mod is None:
        raise AttributeError(f"module 'armp_nav.datasets' has no attribute {name!r}")
    return getattr(importlib.import_module(mod), name)


def __dir__() -> list[str]:
    return sorted(list(globals()) + list(_NAMES))


__all__ = list(_NAMES)
