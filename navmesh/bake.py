"""``bake(scene, settings) -> NavMesh``: the Recast-style pipeline of
:mod:`navmesh.heightfield` behind one call, after a size check that refuses (before
allocating anything large) a bake over the caps of :mod:`navmesh.settings`."""

from __future__ import annotations

from pathlib import Path

from navmesh import heightfield
from navmesh.errors import BakeTooLargeError, InvalidSettingsError, NothingWalkableError
from navmesh.meshio import SceneLike, to_triangles
from navmesh.navmesh import NavMesh
from navmesh.settings import MAX_GRID_COLUMNS, MAX_SURFACE_SAMPLES, RANGES, NavMeshSettings

#: the largest product of grid columns and height bins (the voxel keys are int64)
_MAX_VOXEL_KEYS = float(1 << 62)


def check_size(size: heightfield.BakeSize, settings: NavMeshSettings, name: str) -> None:
    """Raise :class:`BakeTooLargeError` naming the setting to change when ``size`` is over a cap."""
    cs, ch = settings.cell_size, settings.cell_height
    if not size.columns <= MAX_GRID_COLUMNS:
        ext = (size.nx - 4) * cs, (size.ny - 4) * cs
        need = cs * (size.columns / MAX_GRID_COLUMNS) ** 0.5
        fix = (f"raise cell_size (to at least {need:.3g} m)" if need <= RANGES["cell_size"][1]
               else "bake a smaller part of the scene (no cell_size in range is coarse enough)")
        raise BakeTooLargeError(
            f"baking {name} ({ext[0]:.4g} m x {ext[1]:.4g} m in xy) at cell_size={cs:g} m needs a grid of "
            f"{size.columns:.3g} columns, over the cap of {MAX_GRID_COLUMNS} (navmesh.settings.MAX_GRID_COLUMNS); "
            f"{fix}")
    if not size.samples <= MAX_SURFACE_SAMPLES:
        raise BakeTooLargeError(
            f"baking {name} at cell_size={cs:g} m, cell_height={ch:g} m samples its triangles at {size.samples:.3g} "
            f"points, over the cap of {MAX_SURFACE_SAMPLES} (navmesh.settings.MAX_SURFACE_SAMPLES); raise cell_size "
            "(or cell_height, for tall walls), or split the scene's largest triangles")
    if not size.columns * size.layers <= _MAX_VOXEL_KEYS:
        raise BakeTooLargeError(
            f"baking {name} at cell_height={ch:g} m spans {size.layers:.3g} height bins over {size.columns:.3g} "
            "columns, more voxels than the bake can index; raise cell_height or bake a smaller scene")


def bake(scene: SceneLike, settings: NavMeshSettings | None = None, up_axis: str | None = None) -> NavMesh:
    """Bake a navmesh from a scene.

    scene : a mesh file path (.glb/.gltf/.obj/.ply/.stl/.off), a ``trimesh.Trimesh``
        or a ``trimesh.Scene``, in metres (glTF converted from y-up; see
        :mod:`navmesh.meshio`).
    settings : :class:`NavMeshSettings`; the Aliengo defaults when None.
    up_axis : "y" for a y-up file other than glTF (Recast's OBJ meshes).
    Raises :class:`NothingWalkableError` when no surface survives and
    :class:`BakeTooLargeError` (before any large allocation) when the grid or the
    surface sampling would exceed ``MAX_GRID_COLUMNS`` / ``MAX_SURFACE_SAMPLES``.
    """
    if settings is None:
        settings = NavMeshSettings()
    if not isinstance(settings, NavMeshSettings):
        raise InvalidSettingsError(f"settings must be a NavMeshSettings, got {type(settings).__name__}")
    vertices, faces = to_triangles(scene, up_axis)
    name = str(scene) if isinstance(scene, (str, Path)) else type(scene).__name__
    check_size(heightfield.estimate(vertices, faces, settings), settings, name)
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
