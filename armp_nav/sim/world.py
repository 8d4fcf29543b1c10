"""The scenes ``n`` robots are on: :class:`World` (robot ``i`` on ``scene_of[i]``).

A :class:`~armp_nav.sim.core.PointNavSim` holds one.  Each loaded scene is a
:class:`SceneEntry` (its navmesh through :func:`armp_nav.scenes.load_navmesh`, its
storeys, its episode set, and on first use the scene mesh's surface for ARMP's feet);
:attr:`World.groups` lists the robots of each scene, in robot order, which is what the
motion backends step (the teleport backend's ``try_step`` per scene, the ARMP backend's
kernels per scene around one network pass).  :meth:`World.assign` moves robots to other
scenes (loading a scene on first use and dropping one no robot is on any more).

A one-scene world (``multi=False``, the env without a dataset) has one group whose
``members`` is None: the backends then take their single-scene path, with no
gathers.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from armp_nav.errors import InvalidConfigError
from armp_nav.scenes.floors import storeys


class SceneEntry:
    """One loaded scene: ``key`` (the scene argument it was loaded from), ``navmesh``,
    ``info``, ``floors`` ((name, height) per storey), ``episodes`` (its episode set, or
    None: generated on reset) and, loaded on first use, ``surface`` (the scene mesh's
    :class:`navmesh.raycast.SurfaceHeights`) and ``mesh``."""

    def __init__(self, key: str, navmesh, info: dict, up_axis: str | None = None) -> None:
        self.key = key
        self.navmesh = navmesh
        self.info = info
        self.up_axis = up_axis
        self.floors = storeys(navmesh, info)
        self.floor_heights = np.array([h for _, h in self.floors], float)
        self.floor_list = self.floor_heights.tolist()
        self.floor_names = [name for name, _ in self.floors]
        self.episodes: list | None = None
        self._mesh = None
        self._surface = None

    @property
    def mesh(self):
        if self._mesh is None:
            from armp_nav import scenes

            self._mesh = scenes.load(self.key, self.up_axis) if self.up_axis else scenes.load(self.key)
        return self._mesh

    @property
    def surface(self):
        if self._surface is None:
            self._surface = scene_surface(self.key, self.up_axis, self._mesh)
        return self._surface

    def step_fn(self, sliding: bool) -> Callable:
        return self.navmesh.try_step if sliding else self.navmesh.try_step_no_sliding


class Group:
    """The robots on one scene: ``entry`` and ``members (k,)`` robot indices ascending
    (None: all ``n`` robots, a one-scene world)."""

    __slots__ = ("entry", "members")

    def __init__(self, entry: SceneEntry, members: np.ndarray | None) -> None:
        self.entry, self.members = entry, members


class World:
    """``n`` robots on loaded scenes; ``loader(key) -> SceneEntry`` loads one."""

    def __init__(self, n: int, keys: list[str], loader: Callable[[str], SceneEntry], multi: bool = True) -> None:
        if len(keys) != n:
            raise InvalidConfigError(f"World needs one scene key per robot: {len(keys)} keys for {n} robots")
        if not multi and len(set(keys)) > 1:
            raise InvalidConfigError("a one-scene World (multi=False) needs every robot on one scene")
        self.n = n
        self.loader = loader
        self.scenes: dict[str, SceneEntry] = {}
        self.scene_of: list[str] = list(keys)
        self.multi = bool(multi)
        if not multi:  # many scenes load on first use (a dataset env's first reset picks them)
            self.scenes[keys[0]] = loader(keys[0])
        self.version = 0  # counts assignments that changed a robot's scene
        self._groups: list[Group] | None = None

    @property
    def groups(self) -> list[Group]:
        if self._groups is None:
            if not self.multi:
                self._groups = [Group(self.scenes[self.scene_of[0]], None)]
            else:
                keys = list(dict.fromkeys(self.scene_of))
                of = np.array([keys.index(k) for k in self.scene_of])
                self._groups = [Group(self.scene(k), np.nonzero(of == j)[0]) for j, k in enumerate(keys)]
        return self._groups

    def scene(self, key: str) -> SceneEntry:
        """Scene ``key`` (loaded on first use)."""
        e = self.scenes.get(key)
        if e is None:
            e = self.scenes[key] = self.loader(key)
        return e

    def entry(self, i: int) -> SceneEntry:
        """Robot ``i``'s scene (loaded on first use)."""
        return self.scene(self.scene_of[i])

    def assign(self, index, keys: list[str]) -> list[int]:
        """Put robots ``index`` on scenes ``keys`` (loaded on first use); a scene no robot
        is on any more is dropped.  Returns the robots whose scene changed."""
        changed = [int(i) for i, k in zip(np.asarray(index).reshape(-1).tolist(), keys) if self.scene_of[i] != k]
        if not changed:
            return []
        if not self.multi:
            raise InvalidConfigError("a one-scene World (multi=False) cannot move robots to another scene")
        for i, k in zip(np.asarray(index).reshape(-1).tolist(), keys):
            self.scene_of[i] = k
        used = set(self.scene_of)
        for k in [k for k in self.scenes if k not in used]:
            del self.scenes[k]
        self._groups = None
        self.version += 1
        return changed

    def navmeshes(self) -> dict[str, Any]:
        """Scene key -> navmesh of every scene a robot is on."""
        return {g.entry.key: g.entry.navmesh for g in self.groups}

    def try_step(self, pos: np.ndarray, target: np.ndarray, rows: np.ndarray | None, sliding: bool) -> np.ndarray:
        """The navmesh-filtered ends (k, 3) of the steps ``pos (k, 3) -> target (k, 3)`` of
        robots ``rows (k,)`` (None: all n), each on its own scene's navmesh (``try_step``
        when ``sliding``, else ``try_step_no_sliding``): one batched call per scene."""
        out = np.empty((len(pos), 3))
        for g in self.groups:
            at = (np.arange(self.n) if g.members is None else g.members) if rows is None else \
                np.nonzero(np.isin(rows, np.arange(self.n) if g.members is None else g.members))[0]
            if at.size:
                out[at] = np.asarray(g.entry.step_fn(sliding)(pos[at], target[at]), float).reshape(-1, 3)
        return out


__all__ = ["World", "SceneEntry", "Group", "scene_surface"]


def scene_surface(scene: str, up_axis: str | None = None, mesh=None):
    """The ARMP planner's scene surface (``navmesh.raycast.SurfaceHeights``) of ``scene``: a
    mesh file's through the navmesh cache (:func:`armp_nav.scenes.load_surface`, so a warm
    scene switch neither reads the mesh nor rebuckets it), a shipped scene's (or an already
    loaded ``mesh``'s) built from the mesh."""
    from pathlib import Path

    from navmesh.raycast import SurfaceHeights

    from armp_nav import scenes

    if mesh is None and scene not in scenes.SHIPPED_SCENES and Path(scene).is_file():
        return scenes.load_surface(scene, up_axis)
    if mesh is None:
        mesh = scenes.load(scene, up_axis) if up_axis else scenes.load(scene)
    return SurfaceHeights(mesh)
