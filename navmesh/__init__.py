"""navmesh: bake navigation meshes from trimesh scenes and query them.

Geometry only (no robot).  Queries follow habitat-sim's ``PathFinder``; coordinates
are z-up metres::

    import navmesh
    nm = navmesh.bake("scene.glb", navmesh.NavMeshSettings(agent_radius=0.3))
    nm.find_path(a, b).geodesic_distance

Layout: :mod:`~navmesh.settings` (what a bake takes, ranges and caps), :mod:`~navmesh.meshio`
(scene files -> z-up triangles), :mod:`~navmesh.heightfield` (the bake), :mod:`~navmesh.bake`,
:mod:`~navmesh.navmesh` (the :class:`NavMesh` facade over :mod:`~navmesh.pathfind`,
:mod:`~navmesh.visibility` and :mod:`~navmesh.fileio`), :mod:`~navmesh.validate` (the argument
checks every query makes), :mod:`~navmesh.raycast` (vertical rays into a scene),
:mod:`~navmesh.kernels` (the public array views and compiled queries for other compiled code,
over the private numba kernels of :mod:`~navmesh._kernels`), :mod:`~navmesh.errors`.
"""

from navmesh.bake import bake
from navmesh.errors import (
    BakeTooLargeError,
    DetourNavMeshFileError,
    InvalidArgumentError,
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



def _version() -> str:
    """The installed distribution's version (navmesh ships inside ``armp_nav``, whose
    ``armp_nav.__version__`` is the one place it is written)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("armp_nav")
    except PackageNotFoundError:  # a source checkout on sys.path, not installed
        return "0+unknown"


__version__ = _version()

__all__ = [
    "bake",
    "NavMesh",
    "NavMeshSettings",
    "ShortestPath",
    "load_scene",
    "to_triangles",
    "NavMeshError",
    "BakeTooLargeError",
    "DetourNavMeshFileError",
    "InvalidArgumentError",
    "InvalidPointError",
    "InvalidSettingsError",
    "NavMeshFileError",
    "NothingWalkableError",
    "SceneLoadError",
    "SceneNotFoundError",
]
