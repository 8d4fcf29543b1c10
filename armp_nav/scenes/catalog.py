"""The shipped scenes as files: their names, where they live, their sidecars, and writing them.

The files (``<name>.glb`` y-up as glTF requires, ``<name>.json`` sidecar, ``<name>.navmesh``
and ``episodes/<name>/<split>.json.gz``) live in the repository's top-level ``scenes/``
folder.  A wheel ships that folder as the data package ``armp_nav._scenes`` (setuptools
``package-dir``), read through :mod:`importlib.resources`, so a ``pip install``,
``pip install --user`` or ``pip install --target`` finds them with no checkout around;
a source checkout (or an editable install) reads the folder itself.
``ARMP_NAV_SCENES_DIR`` overrides both.
"""

from __future__ import annotations

import importlib.resources
import json
import os
import sys
from pathlib import Path
from typing import Sequence

import numpy as np
import trimesh

from armp_nav.errors import ArmpNavError, SceneFileError, UnknownSceneError
from armp_nav.scenes.builders import NAMES, BuiltScene, build, unknown_scene_message
from navmesh.errors import SceneNotFoundError
from navmesh.fileio import atomic_path
from navmesh.meshio import MESH_SUFFIXES, Y_UP_TO_Z_UP

#: the shipped scene names
SHIPPED_SCENES: tuple[str, ...] = NAMES

#: the data package a wheel installs the top-level ``scenes/`` folder as
DATA_PACKAGE = "armp_nav._scenes"


class MissingSceneFileError(UnknownSceneError, SceneNotFoundError):
    """A scene path (or a shipped scene's file) does not exist.

    Both an :class:`UnknownSceneError` (``ValueError``) and a
    :class:`navmesh.errors.SceneNotFoundError` (``FileNotFoundError``).
    """


def _checkout_scenes_dir() -> Path | None:
    """``<root>/scenes`` when this package sits in a source checkout (``<root>/pyproject.toml``
    beside ``<root>/armp_nav`` and the ``scenes/`` data package), else None."""
    root = Path(__file__).resolve().parents[2]
    folder = root / "scenes"
    if (root / "pyproject.toml").is_file() and (folder / "__init__.py").is_file():
        return folder
    return None


def _installed_scenes_dir() -> Path:
    """The installed ``armp_nav._scenes`` data package's folder."""
    try:
        where = importlib.resources.files(DATA_PACKAGE)
    except ModuleNotFoundError as exc:
        raise ArmpNavError(
            f"the shipped scenes are missing: no {DATA_PACKAGE!r} package (reinstall armp_nav, "
            "or set ARMP_NAV_SCENES_DIR to a folder of scenes)"
        ) from exc
    if not isinstance(where, Path):  # a zip import: meshes must be real files for pybullet and trimesh
        raise ArmpNavError(f"armp_nav's scenes are inside an archive ({where}); install armp_nav unzipped")
    return where


def default_scenes_dir() -> Path:
    """Where the shipped scene files are: ``ARMP_NAV_SCENES_DIR`` if set, else the checkout's
    top-level ``scenes/``, else the installed data package ``armp_nav._scenes``."""
    env = os.environ.get("ARMP_NAV_SCENES_DIR")
    if env:
        return Path(env)
    return _checkout_scenes_dir() or _installed_scenes_dir()


#: the folder of the shipped scene files (see :func:`default_scenes_dir`)
SCENES_DIR: Path = default_scenes_dir()


def _looks_like_path(s: str) -> bool:
    return "/" in s or os.sep in s or Path(s).suffix.lower() in MESH_SUFFIXES


def resolve(scene: str | Path) -> Path:
    """A shipped scene name -> ``SCENES_DIR/<name>.glb``; an existing file -> itself.

    A path-like argument that does not exist raises :class:`MissingSceneFileError`
    (a ``FileNotFoundError``); anything else raises :class:`UnknownSceneError`
    listing the shipped names.
    """
    if isinstance(scene, str) and scene in SHIPPED_SCENES:
        return SCENES_DIR / f"{scene}.glb"
    if not isinstance(scene, (str, Path)):
        raise UnknownSceneError(f"scene must be a name or a path, got {type(scene).__name__}")
    path = Path(scene)
    if path.is_file():
        return path
    if path.exists():
        raise SceneFileError(f"scene path {str(path)!r} is not a file")
    if isinstance(scene, Path) or _looks_like_path(str(scene)):
        raise MissingSceneFileError(
            f"scene file {str(path)!r} does not exist (shipped scenes: {', '.join(SHIPPED_SCENES)})"
        )
    raise UnknownSceneError(unknown_scene_message(str(scene)))


def _minimal_info(name: str) -> dict:
    return {"name": name, "floors": [], "start": None, "goals": {}}


def _read_json(path: Path) -> dict:
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except (OSError, json.JSONDecodeError) as exc:
        raise SceneFileError(f"could not read scene sidecar {str(path)!r}: {exc}") from exc
    if not isinstance(data, dict):
        raise SceneFileError(f"scene sidecar {str(path)!r} does not hold a JSON object")
    return data


def load_info(scene: str | Path) -> dict:
    """The JSON sidecar of a scene: ``SCENES_DIR/<name>.json`` for a shipped name
    (built in memory if that file is missing), ``<stem>.json`` beside a file if
    present, else ``{name, floors: [], start: None, goals: {}}``."""
    if isinstance(scene, str) and scene in SHIPPED_SCENES:
        path = SCENES_DIR / f"{scene}.json"
        return _read_json(path) if path.is_file() else build(scene).info
    path = resolve(scene)
    side = path.with_suffix(".json")
    if side.is_file():
        return _read_json(side)
    return _minimal_info(path.stem)


def to_y_up(scene: trimesh.Scene) -> trimesh.Scene:
    """A copy of a z-up scene with every geometry's vertices (world, via node
    transforms) expressed y-up, identity node transforms: what glTF files hold."""
    inv = np.linalg.inv(Y_UP_TO_Z_UP)
    out = trimesh.Scene()
    for node in scene.graph.nodes_geometry:
        transform, geom_name = scene.graph[node]
        geom = scene.geometry[geom_name].copy()
        geom.apply_transform(inv @ transform)
        out.add_geometry(geom, geom_name=geom_name, node_name=node)
    return out


def write(built: BuiltScene, out_dir: Path) -> dict[str, Path]:
    """Write ``<name>.glb`` (y-up) and ``<name>.json`` into ``out_dir``, each atomically."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    glb = out_dir / f"{built.name}.glb"
    side = out_dir / f"{built.name}.json"
    with atomic_path(glb) as tmp:  # an interrupted build leaves the old file or none, never half of one
        to_y_up(built.scene).export(str(tmp), file_type="glb")
    with atomic_path(side) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        json.dump(built.info, fh, indent=1)
        fh.write("\n")
    return {"glb": glb, "json": side}


def build_all(
    out_dir: Path | None = None,
    names: Sequence[str] | None = None,
    bake: bool = True,
    progress: bool = True,
) -> list[Path]:
    """Build, write (and with ``bake`` bake the navmesh of) each scene; returns the
    written paths.

    out_dir : folder to write into (default :data:`SCENES_DIR`).
    names : scene names (default :data:`SHIPPED_SCENES`).
    bake : also bake ``<name>.navmesh`` (an ``.npz`` that ``navmesh.NavMesh.load`` reads)
        with the default :class:`navmesh.NavMeshSettings`.
    progress : one line per file on stderr.
    """
    out = Path(out_dir) if out_dir is not None else SCENES_DIR
    names = list(names) if names else list(SHIPPED_SCENES)
    for n in names:
        if n not in SHIPPED_SCENES:
            raise UnknownSceneError(unknown_scene_message(n))
    if bake:
        import navmesh

        if not hasattr(navmesh, "bake"):
            raise ArmpNavError("navmesh.bake is not available yet; build with bake=False (--no-bake)")
    written: list[Path] = []
    for n in names:
        built = build(n)
        paths = write(built, out)
        written += [paths["glb"], paths["json"]]
        if progress:
            print(f"scenes: wrote {paths['glb']} and {paths['json'].name}", file=sys.stderr)
        if bake:
            nm = navmesh.bake(built.scene, navmesh.NavMeshSettings())
            nm_path = out / f"{n}.navmesh"
            saved = Path(nm.save(nm_path) or nm_path)
            if saved != nm_path:  # NavMesh.save appends ``.npz``; ship the plain name
                os.replace(saved, nm_path)
            written.append(nm_path)
            if progress:
                print(f"scenes: baked {nm_path}", file=sys.stderr)
    return written


__all__ = [
    "SHIPPED_SCENES",
    "SCENES_DIR",
    "DATA_PACKAGE",
    "MissingSceneFileError",
    "default_scenes_dir",
    "resolve",
    "load_info",
    "to_y_up",
    "write",
    "build_all",
]
