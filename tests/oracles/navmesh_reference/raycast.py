"""The pre-numba vertical ray query, kept as the oracle of :class:`navmesh.raycast.SurfaceHeights`:
embree (through ``embreex``, trimesh's ``RayMeshIntersector``) and a vectorised numpy
barycentric test over all triangles.  ``backend="auto"`` is the old default: embree when
importable, else numpy."""

from __future__ import annotations

import numpy as np
import trimesh

from navmesh.meshio import SceneLike, to_triangles

#: lift of the ray origin above each query point, as the live query
_LIFT = 1e-6


class SurfaceHeights:
    """Heights of a scene's surfaces straight below points (embree or numpy)."""

    def __init__(self, scene: SceneLike, up_axis: str | None = None, backend: str = "auto"):
        if backend not in ("auto", "embree", "numpy"):
            raise ValueError(f"backend must be 'auto', 'embree' or 'numpy', got {backend!r}")
        v, f = to_triangles(scene, up_axis)
        self._tri = np.ascontiguousarray(v[f], dtype=np.float64)
        self._embree = None
        if backend in ("auto", "embree"):
            try:
                from trimesh.ray.ray_pyembree import RayMeshIntersector

                self._embree = RayMeshIntersector(trimesh.Trimesh(vertices=v, faces=f, process=False))
            except ImportError:
                if backend == "embree":
                    raise ImportError("embree ray queries need embreex: pip install embreex") from None
        self.backend = "embree" if self._embree is not None else "numpy"

    def below(self, points, max_distance: float = np.inf) -> np.ndarray:
        """(n,) height of the first surface at or below each point (n, 3) world, NaN
        when none lies within ``max_distance``."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        origins = p + np.array([0.0, 0.0, _LIFT])
        if self._embree is not None:
            z = self._first_hit_embree(origins)
        else:
            z = self._first_hit_numpy(origins)
        z[(p[:, 2] - z) > max_distance] = np.nan
        return z

    def _first_hit_embree(self, origins: np.ndarray) -> np.ndarray:
        n = len(origins)
        z = np.full(n, np.nan)
        if n == 0:
            return z
        dirs = np.tile([0.0, 0.0, -1.0], (n, 1))
        tri_idx = self._embree.intersects_first(origins, dirs)
        hit = tri_idx >= 0
        if hit.any():
            t = self._tri[tri_idx[hit]]
            z[hit] = _plane_z(t, origins[hit, :2])
        return z

    def _first_hit_numpy(self, origins: np.ndarray, chunk: int = 2048) -> np.ndarray:
        n = len(origins)
        z = np.full(n, np.nan)
        tri = self._tri
        a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
        for s in range(0, n, chunk):
            o = origins[s : s + chunk]
            # 2D point-in-triangle (barycentric) in xy, then the plane's z
            v0 = (c - a)[None, :, :2]
            v1 = (b - a)[None, :, :2]
            v2 = o[:, None, :2] - a[None, :, :2]
            d00 = (v0 * v0).sum(-1)
            d01 = (v0 * v1).sum(-1)
            d11 = (v1 * v1).sum(-1)
            d20 = (v2 * v0).sum(-1)
            d21 = (v2 * v1).sum(-1)
            den = d00 * d11 - d01 * d01
            ok = np.abs(den) > 1e-18
            den = np.where(ok, den, 1.0)
            u = (d11 * d20 - d01 * d21) / den
            v = (d00 * d21 - d01 * d20) / den
            inside = ok & (u >= -1e-12) & (v >= -1e-12) & (u + v <= 1 + 1e-12)
            zz = a[None, :, 2] + u * (c - a)[None, :, 2] + v * (b - a)[None, :, 2]
            zz = np.where(inside & (zz <= o[:, None, 2]), zz, -np.inf)
            best = zz.max(axis=1)
            z[s : s + chunk] = np.where(np.isfinite(best), best, np.nan)
        return z


def _plane_z(tri: np.ndarray, xy: np.ndarray) -> np.ndarray:
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    nz = np.where(np.abs(n[:, 2]) > 1e-12, n[:, 2], 1e-12)
    return tri[:, 0, 2] - (n[:, 0] * (xy[:, 0] - tri[:, 0, 0]) + n[:, 1] * (xy[:, 1] - tri[:, 0, 1])) / nz
