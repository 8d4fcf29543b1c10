"""navmesh: bake navigation meshes from trimesh scenes and query them.

Geometry only (no robot).  Queries follow habitat-sim's ``PathFinder``; coordinates
are z-up metres::

    import navmesh
    nm = navmesh.bake("scene.glb", navmesh.NavMeshSettings(agent_radius=0.3))
    nm.find_path(a, b).geodesic_distance
"""

from navmesh.bake import bake
from navmesh.errors import (
    InvalidPointError,
    InvalidSettingsError,
    NavMeshError,
    NavMeshFileError,
    NothingWalkableError,
    SceneLoadError,
    SceneNotFoundError,
)
from navmesh.meshio import load_scene, to_triangles
from navmesh.navmesh import NavMesh, ShortestPath
from navmesh.settings import NavMeshSettings

__version__ = "0.1.0"

__all__ = [
    "bake",
    "NavMesh",
    "NavMeshSettings",
    "ShortestPath",
    "load_scene",
    "to_triangles",
    "NavMeshError",
    "InvalidPointError",
    "InvalidSettingsError",
    "NavMeshFileError",
    "NothingWalkableError",
    "SceneLoadError",
    "SceneNotFoundError",
]
