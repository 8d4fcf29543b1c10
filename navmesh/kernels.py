"""The navmesh and the scene surface as compiled code takes them: public, documented
array views plus the compiled per-point queries that read them.

Other compiled code (the motion planner's numba step, for one) reads the navmesh
through these views and these functions only, never through private attributes::

    from navmesh import kernels
    view = nm.kernel_view                     # NavMeshArrays
    spans = tuple(view.spans)                 # what the compiled functions take
    s = kernels.locate1(x, y, z, kernels.MAX_Y_DELTA, *spans[:7])

Every view is a ``NamedTuple`` whose field order is the argument order of the
compiled functions below; pass ``tuple(view)`` (or ``*view``) to compiled code:
numba dispatches a plain tuple about twice as fast as a NamedTuple.  Arrays are
C-contiguous and writeable (one numba type per argument); treat them as read-only.
The frame is the navmesh's world frame: z-up metres.  Columns of the grid are
``c = iy * nx + ix``; cell ``(ix, iy)`` covers ``[ox + ix * cs, ox + (ix + 1) * cs)``
in x (and likewise in y).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from navmesh import _kernels as _K

#: vertical tolerance (m) of locating a point on a surface (habitat's ``max_y_delta``)
MAX_Y_DELTA = 0.5

#: lift (m) of a vertical ray's origin above its query point (a surface at the point's own height is below it)
RAY_LIFT = 1e-6

# the compiled queries (numba dispatchers; callable from Python and from other njit code)
#: ``locate1(x, y, z, max_dz, ox, oy, cs, nx, ny, col_start, z_spans) -> span``: the span
#: under (x, y) whose surface is nearest z within max_dz (the first of equals), -1 none
locate1 = _K._locate1
#: ``locate(pts (n, 3), max_dz, span_out, h_out, nav_out, *SpanArrays[:7])``: see :func:`navmesh._kernels.locate`
locate = _K.locate
#: ``snap(pts (n, 3), max_r, max_dz, out (n, 3), span (n,), *SpanArrays)``: nearest navigable point
snap = _K.snap
#: ``move(pa (n, 3), pb (n, 3), slide, max_dz, out (n, 3), *SpanArrays[:7], *LinkArrays)``: try_step
move = _K.move
#: ``segments(pa, pb, max_dz, start_dz, out (n,) bool, *SpanArrays[:7], *LinkArrays)``: segments_navigable
segments = _K.segments
#: ``obstacle_distance(pts (n, 3), max_r, max_dz, res (n,), *ObstacleArrays)``: distance to the boundary
obstacle_distance = _K.obstacle_distance
#: ``first_below(pts (n, 3), lift, max_distance, out (n,), *SurfaceArrays)``: the scene surface below
first_below = _K.first_below


def as_kernel_array(a, dtype) -> np.ndarray:
    """A C-contiguous writeable copy-if-needed of ``a`` (one numba type per argument)."""
    return np.require(a, dtype=dtype, requirements=["C", "W"])


class SpanArrays(NamedTuple):
    """The grid and the spans' surfaces: what locating a point needs.

    ox, oy : float, world xy of the grid's lower corner (m);  cs : float, cell size (m);
    nx, ny : int, columns along x and y;
    col_start : (nx * ny + 1,) int64, CSR offsets: column c holds spans
        ``col_start[c] : col_start[c + 1]``;
    z : (S,) float64, surface height of each span, world (m);
    snap_cheb : (nx * ny,) int32, Chebyshev distance in cells from each column to the
        nearest column holding a span (0 there), for the ring search of :data:`snap`.
    """

    ox: float
    oy: float
    cs: float
    nx: int
    ny: int
    col_start: np.ndarray
    z: np.ndarray
    snap_cheb: np.ndarray

    @classmethod
    def empty(cls) -> "SpanArrays":
        """A stand-in of the same numba types (no navmesh)."""
        return cls(0.0, 0.0, 1.0, 0, 0, np.zeros(1, dtype=np.int64), np.zeros(1), np.zeros(1, dtype=np.int32))


class LinkArrays(NamedTuple):
    """The spans' neighbours: what walking along the surface needs.

    col : (S,) int64, column of each span;
    links : (S, 4) int64, the span across each cell edge (0 = +x, 1 = +y, 2 = -x,
        3 = -y), -1 where the edge is the navmesh boundary.
    """

    col: np.ndarray
    links: np.ndarray

    @classmethod
    def empty(cls) -> "LinkArrays":
        return cls(np.zeros(1, dtype=np.int64), np.zeros((1, 4), dtype=np.int64))


class ObstacleArrays(NamedTuple):
    """The navmesh boundary edges bucketed in square blocks, for :data:`obstacle_distance`.

    ox, oy : float, world xy of the block grid's lower corner (the span grid's);
    block : float, block size (m);  nbx, nby : int, blocks along x and y;
    start : (nbx * nby + 1,) int64, CSR offsets of each block's edges;
    a, b : (E, 2) float64, world xy of each edge's ends;  z : (E,) float64, its height;
    cheb : (nbx * nby,) int32, Chebyshev distance in blocks to the nearest block with an edge.
    """

    ox: float
    oy: float
    block: float
    nbx: int
    nby: int
    start: np.ndarray
    a: np.ndarray
    b: np.ndarray
    z: np.ndarray
    cheb: np.ndarray

    @classmethod
    def empty(cls) -> "ObstacleArrays":
        return cls(0.0, 0.0, 1.0, 0, 0, np.zeros(1, dtype=np.int64), np.zeros((1, 2)), np.zeros((1, 2)),
                   np.zeros(1), np.zeros(1, dtype=np.int32))


class NavMeshArrays(NamedTuple):
    """Everything compiled code reads of a :class:`~navmesh.NavMesh` (``nm.kernel_view``).

    spans : :class:`SpanArrays`;  links : :class:`LinkArrays`;
    obstacles : :class:`ObstacleArrays`;
    has_boundary : bool, whether the navmesh has any boundary edge (False: every
        obstacle distance is the search radius);
    agent_height : float, the bake's ``agent_height`` (m): the vertical window within
        which a boundary edge counts for ``distance_to_closest_obstacle``.
    """

    spans: SpanArrays
    links: LinkArrays
    obstacles: ObstacleArrays
    has_boundary: bool
    agent_height: float


class SurfaceArrays(NamedTuple):
    """A scene's triangles bucketed on an xy grid, for :data:`first_below`
    (``SurfaceHeights.kernel_view``).

    x0, y0 : float, world xy of the bucket grid's lower corner;  size : float, bucket size (m);
    nbx, nby : int, buckets along x and y;
    start : (nbx * nby + 1,) int64, CSR offsets of each bucket's triangles;
    tri_ids : (K,) int64, triangle of each bucket entry;
    tri : (m, 3, 3) float64, the triangles' corners, world;
    normals : (m, 3) float64, each triangle's (unnormalised) normal ``(v1 - v0) x (v2 - v0)``.
    """

    x0: float
    y0: float
    size: float
    nbx: int
    nby: int
    start: np.ndarray
    tri_ids: np.ndarray
    tri: np.ndarray
    normals: np.ndarray

    @classmethod
    def empty(cls) -> "SurfaceArrays":
        return cls(0.0, 0.0, 1.0, 0, 0, np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64),
                   np.zeros((1, 3, 3)), np.zeros((1, 3)))
