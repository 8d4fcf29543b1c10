"""Vertical ray queries against a scene's triangles: the height of the first surface
below (or above) points.

The default answer is a compiled vertical-ray test (:func:`navmesh._kernels.first_below`)
over the triangles bucketed on an xy grid: the highest triangle whose xy projection
holds the point (edges included, evaluated watertight) at or below it, its plane's
height taken as ever.  It needs no ray library and costs about a microsecond per
call.  Embree (through ``embreex``, via trimesh) and a vectorised numpy test over all
triangles remain as backends; all sit behind one interface, as trimesh does with its
intersectors.
"""

from __future__ import annotations

import numpy as np
import trimesh

from navmesh import _kernels as K
from navmesh.errors import InvalidPointError
from navmesh.meshio import SceneLike, to_triangles


#: lift of the ray origin above each query point (a surface at the point's own height is below it)
_LIFT = 1e-6


class SurfaceHeights:
    """Heights of a scene's surfaces straight below points.

    scene : path, trimesh.Trimesh or trimesh.Scene (z-up; see :mod:`navmesh.meshio`).
    backend : "auto" or "numba" (the compiled bucketed test), "embree" (needs embreex)
    or "numpy".
    """

    def __init__(self, scene: SceneLike, up_axis: str | None = None, backend: str = "auto"):
        if backend not in ("auto", "numba", "embree", "numpy"):
            raise InvalidPointError(f"backend must be 'auto', 'numba', 'embree' or 'numpy', got {backend!r}")
        v, f = to_triangles(scene, up_axis)
        self._tri = np.ascontiguousarray(v[f], dtype=np.float64)
        self._embree = None
        if backend == "embree":
            try:
                from trimesh.ray.ray_pyembree import RayMeshIntersector

                self._embree = RayMeshIntersector(trimesh.Trimesh(vertices=v, faces=f, process=False))
            except ImportError as exc:
                raise ImportError("embree ray queries need embreex: pip install embreex") from exc
        self.backend = "numba" if backend == "auto" else backend
        if self.backend == "numba":
            self._buckets = _bucket_triangles(self._tri)

    def below(self, points, max_distance: float = np.inf) -> np.ndarray:
        """(n,) height of the first surface at or below each point (n, 3) world, NaN
        when none lies within ``max_distance``."""
        p = np.asarray(points, dtype=np.float64)
        if p.ndim == 2 and p.shape[1] == 3 and not p.flags.carray:
            p = np.array(p, order="C")
        if p.ndim != 2 or p.shape[1] != 3 or not K.all_finite(p):
            raise InvalidPointError(f"points must be finite with shape (n, 3), got shape {p.shape}")
        if self.backend == "numba":
            z = np.empty(len(p))
            K.first_below(p, _LIFT, float(max_distance), z, *self._buckets)
            return z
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


def _bucket_triangles(tri: np.ndarray, max_buckets: int = 1 << 22) -> tuple:
    """The triangles a vertical ray can hit (non-zero xy area), bucketed by xy box on a
    grid of about 4 buckets per triangle: (x0, y0, bucket size, nbx, nby, CSR offsets,
    triangle ids, triangles, plane normals) for :func:`_kernels.first_below`."""
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # as _plane_z
    keep = np.nonzero(nrm[:, 2] != 0)[0]
    if keep.size == 0:
        e = np.zeros(1, dtype=np.int64)
        return 0.0, 0.0, 1.0, 1, 1, e, np.zeros(0, dtype=np.int64), tri, np.ascontiguousarray(nrm)
    xy = tri[keep, :, :2]
    lo, hi = xy.min(axis=1), xy.max(axis=1)
    x0, y0 = lo.min(axis=0)
    ext = np.maximum(hi.max(axis=0) - lo.min(axis=0), 1e-9)
    size = float(max(np.sqrt(ext[0] * ext[1] / (4.0 * keep.size)), np.sqrt(ext[0] * ext[1] / max_buckets), 1e-3))
    span = hi.max(axis=0) - np.array([x0, y0])  # the kernel's (x - x0) / size of any hit point is at most this / size
    nbx, nby = int(np.floor(span[0] / size)) + 1, int(np.floor(span[1] / size)) + 1
    # each triangle into every bucket its xy box touches (the same floor as the kernel's lookup)
    ix0 = np.floor((lo[:, 0] - x0) / size).astype(np.int64)
    ix1 = np.minimum(np.floor((hi[:, 0] - x0) / size).astype(np.int64), nbx - 1)
    iy0 = np.floor((lo[:, 1] - y0) / size).astype(np.int64)
    iy1 = np.minimum(np.floor((hi[:, 1] - y0) / size).astype(np.int64), nby - 1)
    wx, wy = ix1 - ix0 + 1, iy1 - iy0 + 1
    cnt = wx * wy
    owner = np.repeat(np.arange(keep.size), cnt)
    local = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    bx = ix0[owner] + local % wx[owner]
    by = iy0[owner] + local // wx[owner]
    bucket = by * nbx + bx
    order = np.argsort(bucket, kind="stable")
    start = np.concatenate([[0], np.cumsum(np.bincount(bucket, minlength=nbx * nby))]).astype(np.int64)
    return (float(x0), float(y0), size, nbx, nby, start, keep[owner[order]].astype(np.int64), tri,
            np.ascontiguousarray(nrm))
