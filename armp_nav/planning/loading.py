"""Navmesh and floors for a scene argument (shipped name, mesh file, or ``.navmesh`` file)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["load_navmesh", "scene_floors"]


def load_navmesh(scene: str | Path) -> tuple[Any, dict]:
    """``(navmesh.NavMesh, scene info)`` for ``scene``.

    A shipped name uses ``scenes/<name>.navmesh`` when it exists, else bakes the
    scene (its ``.glb`` if written, else the procedural build, both z-up) with the
    default ``navmesh.NavMeshSettings``.  A ``.navmesh`` path is loaded; any other
    path is baked.  Raises the scene module's typed errors for unknown names/paths.
    """
    import navmesh

    from armp_nav import scenes

    if isinstance(scene, (str, Path)) and Path(scene).suffix == ".navmesh":
        return navmesh.NavMesh.load(scene), {"name": Path(scene).stem, "floors": [], "start": None, "goals": {}}
    if isinstance(scene, str) and scene in scenes.SHIPPED_SCENES:
        baked = scenes.SCENES_DIR / f"{scene}.navmesh"
        info = scenes.load_info(scene)
        if baked.is_file():
            return navmesh.NavMesh.load(baked), info
        glb = scenes.SCENES_DIR / f"{scene}.glb"
        mesh = scenes.load(scene) if glb.is_file() else scenes.build(scene).scene
        return navmesh.bake(mesh, navmesh.NavMeshSettings()), info
    info = scenes.load_info(scene)
    return navmesh.bake(scenes.load(scene), navmesh.NavMeshSettings()), info


def scene_floors(nm: Any, info: dict | None = None) -> list[tuple[str, float]]:
    """``[(name, height)]`` sorted by height: the scene's storeys (:func:`armp_nav.topdown.storeys`)."""
    from armp_nav.topdown import storeys

    return storeys(nm, info)
