"""``bake(scene, settings) -> NavMesh``: the Recast-style pipeline of
:mod:`navmesh.heightfield` behind one call."""

from __future__ import annotations

from pathlib import Path

from navmesh import heightfield
from navmesh.errors import InvalidSettingsError, NothingWalkableError
from navmesh.meshio import SceneLike, to_triangles
from navmesh.navmesh import NavMesh
from navmesh.settings import NavMeshSettings


def bake(scene: SceneLike, settings: NavMeshSettings | None = None, up_axis: str | None = None) -> NavMesh:
    """Bake a navmesh from a scene.

    scene : a mesh file path (.glb/.gltf/.obj/.ply/.stl/.off), a ``trimesh.Trimesh``
        or a ``trimesh.Scene``, in metres (glTF converted from y-up; see
        :mod:`navmesh.meshio`).
    settings : :class:`NavMeshSettings`; the Aliengo defaults when None.
    up_axis : "y" for a y-up file other than glTF (Recast's OBJ meshes).
    Raises :class:`NothingWalkableError` when no surface survives.
    """
    if settings is None:
        settings = NavMeshSettings()
    if not isinstance(settings, NavMeshSettings):
        raise InvalidSettingsError(f"settings must be a NavMeshSettings, got {type(settings).__name__}")
    vertices, faces = to_triangles(scene, up_axis)
    name = str(scene) if isinstance(scene, (str, Path)) else type(scene).__name__
    grid, spans, island, n_walk = heightfield.build(vertices, faces, settings)
    if len(spans.col) == 0:
        why = (
            "no surface is flat and clear enough to stand on"
            if n_walk == 0
            else f"{n_walk} walkable cells, none left after eroding by agent_radius={settings.agent_radius} m "
            f"and dropping islands under region_min_size={settings.region_min_size} m^2"
        )
        raise NothingWalkableError(f"scene {name} has nothing navigable: {why}")
    return NavMesh(grid, spans, island, settings, source=name)
