"""Shipped indoor scenes: procedural builders, the catalogue of files, and loading.

- :mod:`~armp_nav.scenes.builders`: the three scenes built in memory (z-up) with
  their sidecars (:func:`build`).
- :mod:`~armp_nav.scenes.catalog`: names, where the files live (:data:`SCENES_DIR`,
  package data), sidecars (:func:`load_info`), writing them (:func:`write`,
  :func:`build_all`).
- :mod:`~armp_nav.scenes.loading`: any scene argument -> z-up mesh (:func:`load`, with
  the up-axis check), navmesh (:func:`load_navmesh`) and floors (:func:`scene_floors`).

Frames: everything in memory is z-up (x forward, metres).  A ``.glb`` file is y-up as
glTF requires: :func:`write` exports a copy whose vertices are transformed by
``inv(Y_UP_TO_Z_UP)``; :func:`load` converts back.
"""

from __future__ import annotations

from armp_nav.scenes.builders import KINDS, BuiltScene, build
from armp_nav.scenes.catalog import (
    SCENES_DIR,
    SHIPPED_SCENES,
    MissingSceneFileError,
    build_all,
    default_scenes_dir,
    load_info,
    resolve,
    to_y_up,
    write,
)
from armp_nav.scenes.loading import (
    UP_AXES,
    SceneArg,
    UpAxisWarning,
    guess_up_axis,
    load,
    load_navmesh,
    load_surface,
    scene_floors,
)
from navmesh.meshio import Y_UP_TO_Z_UP

__all__ = [
    "SHIPPED_SCENES",
    "SCENES_DIR",
    "KINDS",
    "Y_UP_TO_Z_UP",
    "UP_AXES",
    "SceneArg",
    "BuiltScene",
    "MissingSceneFileError",
    "UpAxisWarning",
    "build",
    "build_all",
    "default_scenes_dir",
    "guess_up_axis",
    "load",
    "load_info",
    "load_navmesh",
    "load_surface",
    "resolve",
    "scene_floors",
    "to_y_up",
    "write",
]
