"""Scene arguments (a shipped name, a mesh file, a ``.navmesh`` file, a trimesh object) ->
the z-up scene, its navmesh and its floors.

Up axis: glTF (``.glb`` / ``.gltf``) is y-up by specification and other formats are
taken as z-up, unless ``up_axis`` says otherwise.  A z-up model exported to glTF
without the +Y-up conversion is a common trap (the rooms then stand on their side):
when a file read with its format's default looks like the other convention (see
:func:`guess_up_axis`), :func:`load` warns with an :class:`UpAxisWarning` naming the
file and the fix; ``up_axis="auto"`` takes the guess instead.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any, Union

import numpy as np
import trimesh

from armp_nav.errors import SceneFileError
from armp_nav.scenes import catalog
from armp_nav.scenes.builders import build
from armp_nav.scenes.floors import storeys
from navmesh.meshio import GLTF_SUFFIXES, Y_UP_TO_Z_UP, load_scene

SceneArg = Union[str, Path, trimesh.Scene, trimesh.Trimesh]

#: accepted ``up_axis`` values: None (the format's convention), "y", "z", "auto"
UP_AXES: tuple[str | None, ...] = (None, "y", "z", "auto")

#: the vertical extent of a scene is at most this fraction of each horizontal one for
#: :func:`guess_up_axis` to name an axis (indoor scenes are wide and low)
FLAT_RATIO = 0.5


class UpAxisWarning(UserWarning):
    """A mesh file looks like it uses the other up-axis convention than it was read with."""


def _check_up_axis(up_axis: str | None) -> None:
    if up_axis not in UP_AXES:
        raise SceneFileError(f"up_axis must be None, 'y', 'z' or 'auto', got {up_axis!r}")


def guess_up_axis(scene: trimesh.Scene | trimesh.Trimesh) -> str | None:
    """``"y"`` or ``"z"``: the axis (in the coordinates as stored) along which the scene is
    flattest, when that extent is at most :data:`FLAT_RATIO` of each of the other two;
    None when no axis stands out so (a cube, a tower, a corridor about as high as wide)
    or when the flattest axis is x (neither convention's up)."""
    lo, hi = np.asarray(scene.bounds, float)
    ext = hi - lo
    k = int(np.argmin(ext))
    others = np.delete(ext, k)
    if k == 0 or not np.all(np.isfinite(ext)) or ext[k] > FLAT_RATIO * others.min():
        return None
    return "yz"[k - 1]


def _up_axis_message(path: Path, stored: np.ndarray, default: str, guess: str) -> str:
    ext = ", ".join(f"{a} {e:.2f} m" for a, e in zip("xyz", stored))
    if path.suffix.lower() in GLTF_SUFFIXES:
        why = ("glTF is y-up by specification, but this file looks z-up (its flattest axis is z): "
               "probably a z-up model exported without the +Y-up conversion, so its floors would stand upright")
        fix = "Re-export it with +Y up (Blender: glTF export 'Y up'), or load it with up_axis='z'"
    else:
        why = (f"{path.suffix or 'this'} files are read z-up, but this file looks {guess}-up "
               f"(its flattest axis is {guess})")
        fix = f"Load it with up_axis='{guess}'"
    return (f"scene file {str(path)!r}: {why} (extents as stored: {ext}). {fix} "
            f"(armp_nav.scenes.load / load_navmesh), or up_axis='auto' to take the guess; "
            f"read it {default}-up as the format says.")


def load(scene: SceneArg, up_axis: str | None = None) -> trimesh.Scene:
    """Any scene argument -> a z-up ``trimesh.Scene``.

    up_axis : None (glTF files y-up, other files and in-memory objects z-up; a file that
        looks like the other convention gets an :class:`UpAxisWarning`), ``"y"``, ``"z"``,
        or ``"auto"`` (:func:`guess_up_axis`, falling back to the format's convention).

    Files go through :func:`navmesh.meshio.load_scene`; in-memory objects are copied
    (the input is never modified).
    """
    _check_up_axis(up_axis)
    if isinstance(scene, trimesh.Scene):
        out = scene.copy()
    elif isinstance(scene, trimesh.Trimesh):
        out = trimesh.Scene()
        out.add_geometry(scene.copy(), geom_name="mesh", node_name="mesh")
    else:
        path = catalog.resolve(scene)
        if isinstance(scene, str) and scene in catalog.SHIPPED_SCENES and not path.is_file():
            raise catalog.MissingSceneFileError(
                f"shipped scene {scene!r} has no file at {str(path)!r}; run `armp-nav scenes build`"
            )
        out = load_scene(path, "z")  # as stored: no conversion yet
        default = "y" if path.suffix.lower() in GLTF_SUFFIXES else "z"
        axis = up_axis
        if axis in (None, "auto"):
            guess = guess_up_axis(out)
            if axis == "auto":
                axis = guess or default
            else:
                axis = default
                if guess is not None and guess != default:
                    stored = np.ptp(np.asarray(out.bounds, float), axis=0)
                    warnings.warn(_up_axis_message(path, stored, default, guess), UpAxisWarning, stacklevel=2)
        if axis == "y":
            out.apply_transform(Y_UP_TO_Z_UP)
        return out
    if up_axis == "auto":
        up_axis = guess_up_axis(out) or "z"
    if up_axis == "y":
        out.apply_transform(Y_UP_TO_Z_UP)
    return out


#: part of every navmesh cache key of :func:`load_navmesh`: bump when :func:`load` changes what
#: a file turns into (the up-axis rules, the conversion)
LOADER_VERSION = "armp_nav.scenes.load/1"


def load_navmesh(scene: str | Path, up_axis: str | None = None, *, settings: Any = None,
                 cache_dir: str | Path | bool | None = None) -> tuple[Any, dict]:
    """``(navmesh.NavMesh, scene info)`` for ``scene``.

    A shipped name uses ``SCENES_DIR/<name>.navmesh`` when it exists, else bakes the
    scene (its ``.glb`` if written, else the procedural build, both z-up).  A ``.navmesh``
    path is loaded.  Any other path is a mesh file: read with :func:`load` (``up_axis`` as
    there) and baked once per (file bytes, settings, up_axis, bake code) into the navmesh
    cache (:mod:`navmesh.cache`: ``cache_dir`` if given, else ``$ARMP_NAV_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/armp_nav/navmesh``; ``cache_dir=False`` or ``ARMP_NAV_CACHE_DIR=off``
    bakes every time).  A cache hit reads no mesh, so it gives no :class:`UpAxisWarning`.

    settings : ``navmesh.NavMeshSettings`` (default: the Aliengo defaults).
    Raises the scene modules' typed errors for unknown names/paths; an unusable cache
    entry is rebaked with a ``navmesh.cache.NavMeshCacheWarning``, never an error.
    """
    import navmesh

    _check_up_axis(up_axis)
    settings = navmesh.NavMeshSettings() if settings is None else settings
    if not isinstance(settings, navmesh.NavMeshSettings):
        raise SceneFileError(f"settings must be a navmesh.NavMeshSettings, got {type(settings).__name__}")
    if isinstance(scene, (str, Path)) and Path(scene).suffix == ".navmesh":
        return navmesh.NavMesh.load(scene), {"name": Path(scene).stem, "floors": [], "start": None, "goals": {}}
    if isinstance(scene, str) and scene in catalog.SHIPPED_SCENES:
        baked = catalog.SCENES_DIR / f"{scene}.navmesh"
        info = catalog.load_info(scene)
        if baked.is_file():
            return navmesh.NavMesh.load(baked), info
        glb = catalog.SCENES_DIR / f"{scene}.glb"
        mesh = load(scene) if glb.is_file() else build(scene).scene
        return navmesh.bake(mesh, settings), info
    info = catalog.load_info(scene)
    nm, _ = cached_navmesh(catalog.resolve(scene), up_axis, settings, cache_dir)
    return nm, info


def cached_navmesh(path: str | Path, up_axis: str | None = None, settings: Any = None,
                   cache_dir: str | Path | bool | None = None) -> tuple[Any, bool]:
    """``(navmesh, hit)`` for the mesh file ``path`` through the navmesh cache (as
    :func:`load_navmesh`; ``hit`` False when it was baked, also when the cache is off)."""
    import navmesh
    from navmesh.cache import NavMeshCache, file_digest, resolve_dir

    _check_up_axis(up_axis)
    settings = navmesh.NavMeshSettings() if settings is None else settings
    path = Path(path)
    directory = resolve_dir(cache_dir)
    if directory is None:
        return navmesh.bake(load(path, up_axis), settings), False
    return NavMeshCache(directory).get_or_bake(
        file_digest(path), settings, up_axis, lambda: navmesh.bake(load(path, up_axis), settings), extra=LOADER_VERSION)


def scene_floors(nm: Any, info: dict | None = None) -> list[tuple[str, float]]:
    """``[(name, height)]`` sorted by height: the scene's storeys (:func:`armp_nav.scenes.floors.storeys`)."""
    return storeys(nm, info)


__all__ = [
    "LOADER_VERSION",
    "SceneArg",
    "UP_AXES",
    "UpAxisWarning",
    "cached_navmesh",
    "guess_up_axis",
    "load",
    "load_navmesh",
    "scene_floors",
]
