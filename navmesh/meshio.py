"""Turn a scene argument (a path, a ``trimesh.Trimesh`` or a ``trimesh.Scene``) into
one triangle soup in the z-up world frame.

Up-axis rules: glTF (``.glb`` / ``.gltf``) is y-up by specification and is always
converted; every other format is taken as z-up unless ``up_axis="y"`` is passed
(Recast's OBJ test meshes are y-up).  In-memory trimesh objects are taken as z-up.
"""

from __future__ import annotations

from pathlib import Path
from typing import Union

import numpy as np
import trimesh

from navmesh.errors import SceneLoadError, SceneNotFoundError

SceneLike = Union[str, Path, trimesh.Trimesh, trimesh.Scene]

GLTF_SUFFIXES = (".glb", ".gltf")
MESH_SUFFIXES = (".glb", ".gltf", ".obj", ".ply", ".stl", ".off")

#: rotation taking y-up coordinates (x right, y up, z toward the viewer) to z-up
#: (x forward, y left, z up): (x, y, z)_yup -> (x, -z, y)_zup.  Right-handed, det = +1.
Y_UP_TO_Z_UP = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)


def _check_up_axis(up_axis: str | None) -> None:
    if up_axis not in (None, "y", "z"):
        raise SceneLoadError(f"up_axis must be None, 'y' or 'z', got {up_axis!r}")


def load_scene(source: str | Path, up_axis: str | None = None) -> trimesh.Scene:
    """Read a mesh file as a ``trimesh.Scene`` in the z-up frame, materials kept.

    source : path to a trimesh-readable file (.glb/.gltf/.obj/.ply/.stl/.off).
    up_axis : None (glTF -> "y", everything else -> "z"), "y" or "z".
    """
    _check_up_axis(up_axis)
    path = Path(source)
    if not path.exists():
        raise SceneNotFoundError(f"scene file {str(path)!r} does not exist")
    if not path.is_file():
        raise SceneLoadError(f"scene path {str(path)!r} is not a file")
    suffix = path.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise SceneLoadError(
            f"scene file {str(path)!r} has suffix {suffix!r}; expected one of {', '.join(MESH_SUFFIXES)}"
        )
    try:
        loaded = trimesh.load(str(path), force="scene", process=False)
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise SceneLoadError(f"could not read scene file {str(path)!r} as a mesh: {exc}") from exc
    if not isinstance(loaded, trimesh.Scene):
        raise SceneLoadError(f"scene file {str(path)!r} did not load as a trimesh scene")
    if up_axis is None:
        up_axis = "y" if suffix in GLTF_SUFFIXES else "z"
    if up_axis == "y":
        loaded = loaded.copy()
        loaded.apply_transform(Y_UP_TO_Z_UP)
    if _triangle_count(loaded) == 0:
        raise SceneLoadError(f"scene file {str(path)!r} holds no triangles")
    return loaded


def _triangle_count(scene: trimesh.Scene) -> int:
    total = 0
    for geom in scene.geometry.values():
        faces = getattr(geom, "faces", None)
        if faces is not None:
            total += len(faces)
    return total


def to_triangles(source: SceneLike, up_axis: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Flatten a scene argument into ``(vertices (n, 3) float64 world z-up, faces (m, 3) int64)``.

    Degenerate and non-finite triangles are dropped; an input with no triangle
    left raises :class:`SceneLoadError` naming it.
    """
    _check_up_axis(up_axis)
    name = repr(source) if not isinstance(source, (str, Path)) else repr(str(source))
    if isinstance(source, (str, Path)):
        scene = load_scene(source, up_axis)
        mesh = _scene_to_mesh(scene, name)
    elif isinstance(source, trimesh.Scene):
        if up_axis == "y":
            source = source.copy()
            source.apply_transform(Y_UP_TO_Z_UP)
        mesh = _scene_to_mesh(source, "the trimesh.Scene argument")
    elif isinstance(source, trimesh.Trimesh):
        mesh = source
        if up_axis == "y":
            mesh = source.copy()
            mesh.apply_transform(Y_UP_TO_Z_UP)
    else:
        raise SceneLoadError(
            f"scene must be a path, trimesh.Trimesh or trimesh.Scene, got {type(source).__name__}"
        )
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
        raise SceneLoadError(f"scene {name} holds no triangles")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise SceneLoadError(f"scene {name} has face indices outside its {len(vertices)} vertices")
    tri = vertices[faces]
    finite = np.isfinite(tri).all(axis=(1, 2))
    area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    keep = finite & (area2 > 1e-12)
    if not keep.any():
        raise SceneLoadError(f"scene {name} holds no non-degenerate finite triangle")
    faces = faces[keep]
    if not np.isfinite(vertices).all():  # keep only the vertices the finite triangles use
        used, inverse = np.unique(faces, return_inverse=True)
        vertices, faces = vertices[used], inverse.reshape(faces.shape).astype(np.int64)
    return vertices, faces


def _scene_to_mesh(scene: trimesh.Scene, name: str) -> trimesh.Trimesh:
    meshes = []
    for node in scene.graph.nodes_geometry:
        transform, geom_name = scene.graph[node]
        geom = scene.geometry[geom_name]
        if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
            continue
        m = trimesh.Trimesh(vertices=geom.vertices, faces=geom.faces, process=False)
        m.apply_transform(transform)
        meshes.append(m)
    if not meshes:
        raise SceneLoadError(f"scene {name} holds no triangle meshes")
    return trimesh.util.concatenate(meshes)
