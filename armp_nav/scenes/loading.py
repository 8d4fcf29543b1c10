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

import hashlib
import json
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


_SURFACE_ARRAYS = ("header", "start", "tri_ids", "tri", "normals")


def _check_surface(a: dict) -> Any:
    """Cached surface arrays -> ``SurfaceArrays``; ValueError when they are not an index
    :func:`navmesh.raycast.bucket_triangles` could have made (the kernel trusts them)."""
    from navmesh.kernels import SurfaceArrays

    header, start, ids, tri, nrm = (a[k] for k in _SURFACE_ARRAYS)
    if header.shape != (5,) or header.dtype != np.float64 or not np.isfinite(header).all():
        raise ValueError("header must be 5 finite float64")
    x0, y0, size, nbx, nby = header.tolist()
    if not (size > 0 and nbx >= 1 and nby >= 1 and nbx == int(nbx) and nby == int(nby)):
        raise ValueError("bad grid")
    nbx, nby = int(nbx), int(nby)
    m = len(tri)
    if (tri.dtype != np.float64 or tri.shape != (m, 3, 3) or nrm.dtype != np.float64 or nrm.shape != (m, 3)
            or start.dtype != np.int64 or start.shape != (nbx * nby + 1,) or ids.dtype != np.int64 or ids.ndim != 1):
        raise ValueError("arrays of the wrong dtype or shape")
    if start[0] != 0 or start[-1] != len(ids) or np.any(np.diff(start) < 0):
        raise ValueError("bucket offsets not 0..len(tri_ids), rising")
    if len(ids) and (ids.min() < 0 or ids.max() >= m):
        raise ValueError("triangle ids outside the triangles")
    return SurfaceArrays(float(x0), float(y0), float(size), nbx, nby, np.ascontiguousarray(start),
                         np.ascontiguousarray(ids), np.ascontiguousarray(tri), np.ascontiguousarray(nrm))


def load_surface(path: str | Path, up_axis: str | None = None,
                 cache_dir: str | Path | bool | None = None) -> Any:
    """``navmesh.raycast.SurfaceHeights`` of the mesh file ``path`` (read with :func:`load`,
    ``up_axis`` as there): the scene surface the ARMP planner puts the feet on.  Its
    triangle index is kept in the navmesh cache beside the navmesh (key: the file's bytes,
    up_axis, the raycast code), so a warm scene switch neither reads the mesh nor rebuckets
    it; an unusable entry is rebuilt with a ``NavMeshCacheWarning``."""
    import warnings

    from navmesh.cache import NavMeshCache, NavMeshCacheWarning, file_digest, resolve_dir, source_version
    from navmesh.raycast import SurfaceHeights

    _check_up_axis(up_axis)
    path = Path(path)
    directory = resolve_dir(cache_dir)
    if directory is None:
        return SurfaceHeights(load(path, up_axis))
    cache = NavMeshCache(directory)
    digest = file_digest(path)
    parts = {"what": "surface", "mesh_sha256": digest, "up_axis": up_axis, "loader": LOADER_VERSION,
             "code": source_version("raycast.py", "kernels.py", "meshio.py")}
    key = "surface-" + hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:32]
    got = cache.get_arrays(key, parts, _SURFACE_ARRAYS)
    if got is not None:
        try:
            return SurfaceHeights.from_arrays(_check_surface(got))
        except ValueError as exc:
            warnings.warn(f"navmesh cache entry {str(cache.array_path(key))!r} is corrupt ({exc}); rebuilding the "
                          "scene surface", NavMeshCacheWarning, stacklevel=2)
    surf = SurfaceHeights(load(path, up_axis))
    kv = surf.kernel_view
    cache.put_arrays(key, parts, {"header": np.array([kv.x0, kv.y0, kv.size, kv.nbx, kv.nby], np.float64),
                                  "start": kv.start, "tri_ids": kv.tri_ids, "tri": kv.tri, "normals": kv.normals})
    return surf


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
    "load_surface",
    "scene_floors",
]
