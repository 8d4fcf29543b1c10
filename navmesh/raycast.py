"""Vertical ray queries against a scene's triangles: the height of the first surface
below points.

A compiled vertical-ray test (:func:`navmesh.kernels.first_below`) over the triangles
bucketed on an xy grid: the highest triangle whose xy projection holds the point
(edges included, evaluated watertight) at or below it, its plane's height taken as
ever.  It needs no ray library and costs about a microsecond per call.  (The embree
and numpy tests it replaced are kept as the tests' oracle.)
"""

from __future__ import annotations

import numpy as np

from navmesh import _kernels as K
from navmesh import validate
from navmesh.kernels import RAY_LIFT, SurfaceArrays
from navmesh.meshio import SceneLike, to_triangles


class SurfaceHeights:
    """Heights of a scene's surfaces straight below points.

    scene : path, trimesh.Trimesh or trimesh.Scene (z-up; see :mod:`navmesh.meshio`).
    up_axis : as :func:`navmesh.meshio.to_triangles`.

    The triangles are bucketed once at construction; :attr:`kernel_view` is that index
    as compiled code takes it (:class:`navmesh.kernels.SurfaceArrays`).
    """

    def __init__(self, scene: SceneLike, up_axis: str | None = None):
        v, f = to_triangles(scene, up_axis)
        tri = np.ascontiguousarray(v[f], dtype=np.float64)
        self.kernel_view: SurfaceArrays = bucket_triangles(tri)

    @classmethod
    def from_arrays(cls, kernel_view: SurfaceArrays) -> "SurfaceHeights":
        """A SurfaceHeights over an index :func:`bucket_triangles` made (e.g. read back from
        the navmesh cache, which checks it first)."""
        out = cls.__new__(cls)
        out.kernel_view = kernel_view
        return out

    @property
    def num_triangles(self) -> int:
        return len(self.kernel_view.tri)

    def below(self, points, max_distance: float = np.inf) -> np.ndarray:
        """(n,) height of the first surface at or below each point (n, 3) world, NaN
        when none lies within ``max_distance`` m (>= 0, inf allowed)."""
        p, _ = validate.points(points, "points", single_ok=False)
        max_distance = validate.non_negative(max_distance, "max_distance")
        z = np.empty(len(p))
        K.first_below(p, RAY_LIFT, max_distance, z, *self.kernel_view)
        return z


def bucket_triangles(tri: np.ndarray, max_buckets: int = 1 << 22) -> SurfaceArrays:
    """The triangles a vertical ray can hit (non-zero xy area), bucketed by xy box on a
    grid of about 4 buckets per triangle, for :func:`navmesh.kernels.first_below`.

    tri : (m, 3, 3) float64 C-contiguous, world.  Vertical faces are left out of the
    buckets (a vertical ray cannot hit them)."""
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    keep = np.nonzero(nrm[:, 2] != 0)[0]
    if keep.size == 0:
        e = np.zeros(1, dtype=np.int64)
        return SurfaceArrays(0.0, 0.0, 1.0, 1, 1, e, np.zeros(0, dtype=np.int64), tri, np.ascontiguousarray(nrm))
    xy = tri[keep, :, :2]
    lo, hi = xy.min(axis=1), xy.max(axis=1)
    x0, y0 = lo.min(axis=0)
    ext = np.maximum(hi.max(axis=0) - lo.min(axis=0), 1e-9)
    # about 4 buckets per triangle if the triangles tiled the footprint once; never below the
    # median triangle's xy box (a multi-floor scan covers its footprint several times over, and
    # smaller buckets would put each triangle into dozens of them)
    side = float(np.median(np.max(hi - lo, axis=1)))
    size = float(max(np.sqrt(ext[0] * ext[1] / (4.0 * keep.size)), side, np.sqrt(ext[0] * ext[1] / max_buckets), 1e-3))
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
    return SurfaceArrays(float(x0), float(y0), size, nbx, nby, start, keep[owner[order]].astype(np.int64), tri,
                         np.ascontiguousarray(nrm))
