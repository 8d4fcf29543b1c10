"""The :class:`NavMesh` facade: queries named after habitat-sim's ``PathFinder``.

Coordinates are z-up world metres.  Points are ``(3,)`` or ``(n, 3)``; vectorised
queries return ``(n,)`` answers for ``(n, 3)`` input and scalars for ``(3,)``.
Every argument is checked first by :mod:`navmesh.validate` (typed errors naming the
argument).  The class mostly delegates: :mod:`navmesh.heightfield` (the baked data),
:mod:`navmesh.pathfind` (rectangles, corridor, funnel), :mod:`navmesh.visibility`
(exact geodesics), :mod:`navmesh.fileio` (save / load); the point queries and
``try_step`` run as compiled batch kernels (:mod:`navmesh._kernels`, numba), one
call per query, and :attr:`NavMesh.kernel_view` (:mod:`navmesh.kernels`) is the
public view of the arrays they read, for other compiled code.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import trimesh
from scipy.ndimage import distance_transform_cdt

from navmesh import _kernels as K
from navmesh import _path_kernels as PK
from navmesh import fileio, pathfind, validate, visibility
from navmesh.errors import InvalidArgumentError, InvalidPointError
from navmesh.heightfield import Grid, Spans, boundary_edges
from navmesh.kernels import (
    MAX_Y_DELTA,
    LinkArrays,
    NavMeshArrays,
    ObstacleArrays,
    SpanArrays,
    as_kernel_array,
)
from navmesh.settings import NavMeshSettings

#: boundary edges are bucketed for distance_to_closest_obstacle in square blocks about this wide (m)
OBSTACLE_BLOCK = 0.25

#: vertical tolerance of ``is_navigable`` and of locating a point on a surface (habitat's max_y_delta)
DEFAULT_MAX_Y_DELTA = MAX_Y_DELTA

#: the longest step (m, in xy) ``try_step`` / ``try_step_no_sliding`` / ``segments_navigable``
#: take: a longer one is refused before any work (Habitat's steps are 0.25 m)
MAX_STEP_LENGTH = 1000.0

#: the most points ``sample_points`` draws in one call
MAX_SAMPLES = 10_000_000

#: the most pixels ``get_topdown_view`` renders
MAX_TOPDOWN_PIXELS = 1 << 26


@dataclass(frozen=True)
class ShortestPath:
    """Result of :meth:`NavMesh.find_path`.

    points : (m, 3) float world, start to goal on the surface (empty when unreachable);
    geodesic_distance : sum of the 3D segment lengths of ``points``, inf when unreachable.
    """

    requested_start: np.ndarray
    requested_end: np.ndarray
    points: np.ndarray
    geodesic_distance: float

    @property
    def found(self) -> bool:
        return bool(np.isfinite(self.geodesic_distance))


def _c_points(pts: np.ndarray) -> np.ndarray:
    """(n, 3) float64 C-contiguous writeable (an internal caller's points, unchecked)."""
    pts = np.asarray(pts, dtype=np.float64).reshape(-1, 3)
    if not pts.flags.carray:
        pts = np.array(pts, dtype=np.float64, order="C")
    return pts


#: a length-0 output: the kernels skip an output they are given empty
_NO_INT = np.zeros(0, dtype=np.int64)
_NO_FLOAT = np.zeros(0, dtype=np.float64)
_NO_BOOL = np.zeros(0, dtype=np.bool_)


class NavMesh:
    """A baked navigation mesh (multi-layer heightfield + polygon corridor index).

    Build with :func:`navmesh.bake`; read with :meth:`NavMesh.load`.
    """

    def __init__(self, grid: Grid, spans: Spans, island: np.ndarray, settings: NavMeshSettings, source: str = ""):
        self.grid = grid
        self._spans = spans
        self._island = np.asarray(island, dtype=np.int64)
        self.settings = settings
        self.source = source

    # ------------------------------------------------------------------ basics
    def __repr__(self) -> str:
        return (
            f"NavMesh(cells={self.num_cells}, area={self.navigable_area:.2f} m^2, islands={self.num_islands}, "
            f"cell_size={self.grid.cell_size})"
        )

    @property
    def num_cells(self) -> int:
        return len(self._spans.col)

    @property
    def cell_size(self) -> float:
        return self.grid.cell_size

    @property
    def navigable_area(self) -> float:
        """Navigable area in m^2 (xy projection)."""
        return self.num_cells * self.grid.cell_size**2

    @property
    def num_islands(self) -> int:
        return int(self._island.max()) + 1 if len(self._island) else 0

    @property
    def is_loaded(self) -> bool:
        return self.num_cells > 0

    @cached_property
    def _centers(self) -> np.ndarray:
        c = self.grid.centers(self._spans.col)
        return np.column_stack([c, self._spans.z])

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) min and max corner of the navigable surface, world."""
        c = self._centers
        h = 0.5 * self.grid.cell_size
        return np.array([c.min(axis=0) - [h, h, 0], c.max(axis=0) + [h, h, 0]])

    def cell_centers(self) -> np.ndarray:
        """(S, 3) centre of every navigable cell on its surface, world."""
        return self._centers.copy()

    def cell_islands(self) -> np.ndarray:
        """(S,) island of every navigable cell (same order as :meth:`cell_centers`)."""
        return self._island.copy()

    # ------------------------------------------------------------------ the compiled kernels' view
    @cached_property
    def kernel_view(self) -> NavMeshArrays:
        """The arrays the compiled queries read (:class:`navmesh.kernels.NavMeshArrays`,
        world frame, z-up metres): what other compiled code (the motion planner's step)
        takes instead of this object.  Built once per navmesh."""
        return NavMeshArrays(self._span_arrays, self._link_arrays, self._obstacle_arrays,
                             bool(len(self._boundary[0]) > 0), float(self.settings.agent_height))

    @cached_property
    def _span_arrays(self) -> SpanArrays:
        return SpanArrays(*self._kd, self._snap_cheb)

    @cached_property
    def _kd(self) -> tuple:
        """The first seven :class:`SpanArrays` fields (ox, oy, cs, nx, ny, col_start, z): what
        locating a point needs, splatted into the kernel calls."""
        s, g = self._spans, self.grid
        return (float(g.origin[0]), float(g.origin[1]), float(g.cell_size), int(g.nx), int(g.ny),
                as_kernel_array(s.col_start, np.int64), as_kernel_array(s.z, np.float64))

    @cached_property
    def _link_arrays(self) -> LinkArrays:
        s = self._spans
        return LinkArrays(as_kernel_array(s.col, np.int64), as_kernel_array(s.links.reshape(-1, 4), np.int64))

    # ------------------------------------------------------------------ locating
    def _locate(self, pts: np.ndarray, max_dz: float) -> np.ndarray:
        """Span containing each point's xy whose surface is nearest its z within max_dz; -1 none."""
        pts = _c_points(pts)
        span = np.empty(len(pts), dtype=np.int64)
        K.locate(pts, float(max_dz), span, _NO_FLOAT, _NO_BOOL, *self._kd)
        return span

    def is_navigable(self, p, max_y_delta: float = DEFAULT_MAX_Y_DELTA):
        """Whether each point lies over a navigable cell with the surface within
        ``max_y_delta`` m (>= 0, inf allowed) vertically.  (3,) -> bool; (n, 3) -> (n,) bool."""
        pts, single = validate.points(p, "p")
        max_y_delta = validate.non_negative(max_y_delta, "max_y_delta")
        if single:
            h = K.locate(pts, float(max_y_delta), _NO_INT, _NO_FLOAT, _NO_BOOL, *self._kd)
            return h == h
        out = np.empty(len(pts), dtype=np.bool_)
        K.locate(pts, float(max_y_delta), _NO_INT, _NO_FLOAT, out, *self._kd)
        return out

    def height_at(self, p, max_y_delta: float = DEFAULT_MAX_Y_DELTA):
        """Surface height under each point (the navigable surface nearest its z within
        ``max_y_delta`` m, >= 0, inf allowed); NaN where there is none.  (3,) -> float; (n, 3) -> (n,)."""
        pts, single = validate.points(p, "p")
        max_y_delta = validate.non_negative(max_y_delta, "max_y_delta")
        if single:
            return K.locate(pts, float(max_y_delta), _NO_INT, _NO_FLOAT, _NO_BOOL, *self._kd)
        out = np.empty(len(pts))
        K.locate(pts, float(max_y_delta), _NO_INT, out, _NO_BOOL, *self._kd)
        return out

    @cached_property
    def _snap_cheb(self) -> np.ndarray:
        """(ncols,) int32 Chebyshev distance in cells from each column to the nearest one with a span."""
        g = self.grid
        empty = (np.diff(self._spans.col_start) == 0).reshape(g.ny, g.nx)
        if empty.all():
            return np.zeros(g.ncols, dtype=np.int32)
        return as_kernel_array(distance_transform_cdt(empty, metric="chessboard").ravel(), np.int32)

    def _snap(self, pts: np.ndarray, max_search_radius: float) -> tuple[np.ndarray, np.ndarray]:
        """(nearest navigable point (n, 3), NaN none; its span (n,), -1 none), see :meth:`snap_point`."""
        pts = _c_points(pts)
        out = np.empty((len(pts), 3))
        span = np.empty(len(pts), dtype=np.int64)
        K.snap(pts, float(max_search_radius), DEFAULT_MAX_Y_DELTA, out, span, *self._kd, self._snap_cheb)
        return out, span

    def snap_point(self, p, max_search_radius: float = 2.0):
        """Nearest navigable point (its surface height), NaN where nothing is within
        ``max_search_radius`` m (>= 0, inf allowed).  A point over a navigable cell keeps its xy."""
        pts, single = validate.points(p, "p")
        max_search_radius = validate.non_negative(max_search_radius, "max_search_radius")
        out = np.empty((len(pts), 3))
        K.snap(pts, float(max_search_radius), DEFAULT_MAX_Y_DELTA, out, np.empty(len(pts), dtype=np.int64), *self._kd,
               self._snap_cheb)
        return out[0] if single else out

    def get_island(self, p):
        """Island id of the cell under each point, -1 off the navmesh."""
        pts, single = validate.points(p, "p")
        s = self._locate(pts, DEFAULT_MAX_Y_DELTA)
        isl = np.where(s >= 0, self._island[np.maximum(s, 0)], -1)
        return int(isl[0]) if single else isl

    # ------------------------------------------------------------------ sampling
    def sample_points(self, n: int, rng: np.random.Generator, island: int | None = None) -> np.ndarray:
        """(n, 3) points uniform by navigable area (all islands, or one island).

        n : int in [0, MAX_SAMPLES];  rng : numpy.random.Generator;  island : None or an
        int in [0, num_islands)."""
        n = validate.count(n, "n", MAX_SAMPLES)
        validate.rng(rng)
        if island is None:
            pool = np.arange(self.num_cells)
        else:
            if isinstance(island, (bool, np.bool_)) or not (
                    isinstance(island, (int, np.integer)) and 0 <= island < self.num_islands):
                raise InvalidArgumentError(f"island must be an int in [0, {self.num_islands}), got {island!r}")
            pool = np.nonzero(self._island == island)[0]
        if len(pool) == 0:
            raise InvalidPointError("the navmesh has no navigable cell to sample from")
        pick = pool[rng.integers(0, len(pool), size=n)]
        c = self._centers[pick]
        jitter = (rng.random((n, 2)) - 0.5) * self.grid.cell_size * (1 - 1e-6)
        return np.column_stack([c[:, :2] + jitter, c[:, 2]])

    def get_random_navigable_point(self, rng: np.random.Generator, island: int | None = None) -> np.ndarray:
        """(3,) one point uniform by navigable area."""
        return self.sample_points(1, rng, island)[0]

    # ------------------------------------------------------------------ stepping
    def _two_point_sets(self, a, b) -> tuple[np.ndarray, np.ndarray, bool]:
        pa, pb, single = validate.point_pairs(a, b)
        validate.step_lengths(pa, pb, MAX_STEP_LENGTH)
        return pa, pb, single

    def _try_step(self, a, b, slide: bool):
        pa, pb, single = self._two_point_sets(a, b)
        out = np.empty((len(pa), 3))
        K.move(pa, pb, slide, DEFAULT_MAX_Y_DELTA, out, *self._kd, *self._link_arrays)
        return out[0] if single else out

    def try_step(self, start, end):
        """Move from ``start`` toward ``end`` along the surface, sliding along the
        boundary (habitat-sim ``try_step``).  A start off the navmesh is returned unchanged.

        The walk (:func:`navmesh._kernels.move`) goes in sub-steps shorter than half a
        cell, each crossing at most one cell edge per axis, and crosses an edge only
        through a span link (climbable rise, head room), so a result never passes
        through a wall or drops off a ledge.  Where a sub-step is blocked, the blocked
        axis is clamped to the cell edge and the free axis keeps its motion (Detour's
        ``moveAlongSurface`` on an axis-aligned boundary gives the same point).  An
        unblocked move ends exactly at ``end``'s xy; z is the surface of the span it
        ends on.  Steps are at most :data:`MAX_STEP_LENGTH` m in xy (longer ones raise
        :class:`~navmesh.errors.InvalidArgumentError` before any work)."""
        return self._try_step(start, end, slide=True)

    def try_step_no_sliding(self, start, end):
        """Like :meth:`try_step` but stop where the segment meets the boundary."""
        return self._try_step(start, end, slide=False)

    def segments_navigable(self, start, end, max_y_delta: float = DEFAULT_MAX_Y_DELTA):
        """Whether each straight segment ``start -> end`` stays on the navmesh and ends
        on the surface under ``end`` (within ``max_y_delta``, so a segment cannot
        "reach" a point on the floor above): the answer of ``try_step_no_sliding``
        reaching ``end``, from one link lookup per cell edge crossed (what planners
        need, several times faster).  False for a start off the navmesh.  Segments are
        at most :data:`MAX_STEP_LENGTH` m in xy.  (3,) -> bool; (n, 3) -> (n,) bool."""
        pa, pb, single = self._two_point_sets(start, end)
        max_y_delta = validate.non_negative(max_y_delta, "max_y_delta")
        if single:
            return K.segments(pa, pb, max_y_delta, DEFAULT_MAX_Y_DELTA, _NO_BOOL, *self._kd, *self._link_arrays)
        out = np.empty(len(pa), dtype=np.bool_)
        K.segments(pa, pb, max_y_delta, DEFAULT_MAX_Y_DELTA, out, *self._kd, *self._link_arrays)
        return out

    # ------------------------------------------------------------------ paths
    @cached_property
    def _rects(self) -> pathfind.Rects:
        return pathfind.decompose(
            self.grid, self._spans.col, self._spans.z, self._spans.links, 0.5 * self.settings.cell_height
        )

    def find_path(self, start, end) -> ShortestPath:
        """Geodesic shortest path across floors, stairs and ramps, string-pulled."""
        a = validate.one_point(start, "start")
        b = validate.one_point(end, "end")
        snapped, span = self._snap(np.vstack([a, b]), 2.0)
        none = ShortestPath(a[0], b[0], np.zeros((0, 3)), float("inf"))
        if (span < 0).any():
            return none
        sa, sb = int(span[0]), int(span[1])
        if self._island[sa] != self._island[sb]:
            return none
        pa, pb = snapped[0], snapped[1]
        rects = self._rects
        ra, rb = int(rects.rect[sa]), int(rects.rect[sb])
        if ra == rb:  # one rectangle is convex: the straight segment
            pts = np.vstack([pa, pb])
        else:
            pts = None
            graph = self._corner_graph
            if graph is not None:
                pts = visibility.corner_path(self._domain, self._path_arrays, graph, pa, pb, ra, rb)
            if pts is None:  # too many corners for the visibility graph: Detour's corridor + funnel
                found = pathfind.corridor(rects, pa, pb, ra, rb)
                if found is None:
                    return none
                pts = self._pull(pa, pb, ra, found[0])
        length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
        return ShortestPath(a[0], b[0], pts, length)

    #: above this many reflex corners find_path keeps the corridor's path alone
    MAX_VISIBILITY_CORNERS = 2500

    @cached_property
    def _rect_index(self) -> visibility.RectIndex:
        return visibility.rect_index(self.grid, self._spans.col, self._rects)

    @cached_property
    def _domain(self) -> visibility.Domain:
        return visibility.Domain(self.grid, self._spans, self._island, self._rects, self._rect_index, self._locate)

    @cached_property
    def _path_arrays(self) -> tuple:
        return visibility.path_arrays(self._domain)

    @cached_property
    def _corner_graph(self) -> visibility.CornerGraph | None:
        return visibility.build_graph(self._domain, self.MAX_VISIBILITY_CORNERS, self._path_arrays)

    def _pull(self, pa: np.ndarray, pb: np.ndarray, ra: int, seq: list[int]) -> np.ndarray:
        por = self._rects.portals
        lefts, rights, crossing = [], [], []
        current = ra
        for p in seq:
            forward = current == por.rect_a[p]  # travelling toward +axis
            axis = por.axis[p]
            # ends pulled 1e-4 of a cell inside the portal, so corners lie strictly
            # inside navigable cells (a path may still run along the boundary)
            shrink = 1e-4 * self.grid.cell_size * np.sign(por.p1[p] - por.p0[p])
            shrink[2] = 0.0
            lo, hi = por.p0[p] + shrink, por.p1[p] - shrink
            # left of travel: +x travel -> higher y is left; +y travel -> lower x is left
            if axis == 0:
                left, right = (hi, lo) if forward else (lo, hi)
            else:
                left, right = (lo, hi) if forward else (hi, lo)
            lefts.append(left)
            rights.append(right)
            crossing.append(p)
            current = por.rect_b[p] if forward else por.rect_a[p]
        corners = pathfind.funnel(pa, pb, lefts, rights)
        # add the points where each straight piece crosses the corridor's portals that
        # lie between its two corners (the corridor may pass one xy on two floors)
        cross = np.asarray(crossing, dtype=np.int64)
        axis = por.axis[cross]
        other = 1 - axis
        line = por.p0[cross, axis]
        lo, hi = por.p0[cross, other], por.p1[cross, other]
        z0, z1 = por.p0[cross, 2], por.p1[cross, 2]
        pts = [corners[0][1]]
        for (i0, c0), (i1, c1) in zip(corners[:-1], corners[1:]):
            sel = np.arange(i0, i1 - 1)  # portal list index k <-> corridor position k + 1
            if sel.size:
                d = c1[:2] - c0[:2]
                da = d[axis[sel]]
                ok = np.abs(da) > 1e-12
                t = np.where(ok, (line[sel] - c0[axis[sel]]) / np.where(ok, da, 1.0), -1.0)
                u = c0[other[sel]] + t * d[other[sel]]
                ok &= (t > 1e-9) & (t < 1 - 1e-9) & (u >= lo[sel] - 1e-9) & (u <= hi[sel] + 1e-9)
                k = sel[ok]
                if k.size:
                    f = (u[ok] - lo[k]) / np.maximum(hi[k] - lo[k], 1e-12)
                    q = np.column_stack([c0[0] + t[ok] * d[0], c0[1] + t[ok] * d[1], z0[k] + f * (z1[k] - z0[k])])
                    pts.extend(q[np.argsort(t[ok], kind="stable")])
            pts.append(c1)
        return np.array(pts, dtype=np.float64)

    def geodesic_distance(self, start, end) -> float:
        """Length of :meth:`find_path`'s path; inf when unreachable."""
        return self.find_path(start, end).geodesic_distance

    def distance_to(self, goal):
        """A callable ``f(p) -> float``: the geodesic distance from ``p`` (3,) to this
        fixed ``goal`` (3,), equal to :meth:`geodesic_distance` but built once and
        much cheaper per call for a point that moves a little between calls (what
        PointNav's ``distance_to_goal`` needs every step)."""
        g = validate.one_point(goal, "goal")
        snapped, span = self._snap(g, 2.0)
        graph = self._corner_graph if span[0] >= 0 else None
        if graph is None:
            target = g[0]
            return lambda p: self.geodesic_distance(p, target)
        field = visibility.GoalDistance(self._domain, self._walk_index, graph, snapped[0], self._path_arrays)
        query, args = field._query, field._args

        def f(p) -> float:
            q = validate.one_point(p, "p")
            d = query(q, True, *args)  # on the navmesh: _snap keeps its xy and puts it on that span's surface
            if d == d:
                return d
            s, sp = self._snap(q, 2.0)
            return field(s[0]) if sp[0] >= 0 else float("inf")

        return f

    def geodesic_distances(self, start, points) -> np.ndarray:
        """(m,) geodesic distance from ``start`` (3,) to each of ``points`` (m, 3) (or a
        float for one (3,) point), inf where unreachable: :meth:`geodesic_distance`'s
        answers (within 1e-6 relative on the peer and shipped meshes; on a noisy scan a
        few points differ by up to 1e-3, see docs/benchmarks.md; both ends snapped as
        there) through one
        distance field -- ``start``'s distances to every reflex corner, built once --
        and a compiled best-first search per point, so thousands of points cost about
        as much as a few path queries (what an episode generator sampling many
        candidate starts for one goal needs).  Above ``MAX_VISIBILITY_CORNERS`` corners
        it is one :meth:`find_path` per point."""
        a = validate.one_point(start, "start")
        pts, single = validate.points(points, "points")
        out = np.full(len(pts), np.inf)
        snapped, span = self._snap(a, 2.0)
        graph = self._corner_graph if span[0] >= 0 else None
        if span[0] < 0:
            pass
        elif graph is None:
            out = np.array([self.geodesic_distance(a[0], p) for p in pts], dtype=np.float64)
        else:
            field = visibility.GoalDistance(self._domain, self._walk_index, graph, snapped[0], self._path_arrays)
            q, qspan = self._snap(pts, 2.0)
            on = np.nonzero(qspan >= 0)[0]
            if on.size:
                d = np.empty(on.size)
                PK.goal_distances(np.ascontiguousarray(q[on]), d, *field._args)
                out[on] = d
        return float(out[0]) if single else out

    @cached_property
    def _walk_index(self) -> visibility.WalkIndex:
        return visibility.WalkIndex(self._domain)

    # ------------------------------------------------------------------ obstacles, islands
    @cached_property
    def _boundary(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Boundary edges: (span (E,), start (E, 2), end (E, 2), height (E,))."""
        es, ea, eb = boundary_edges(self._spans, self.grid)
        return es, ea, eb, self._spans.z[es]

    @cached_property
    def _obstacle_arrays(self) -> ObstacleArrays:
        """Boundary edges bucketed by blocks of cells for :func:`_kernels.obstacle_distance`
        (see :class:`navmesh.kernels.ObstacleArrays`)."""
        es, ea, eb, ez = self._boundary
        g = self.grid
        B = max(1, int(round(OBSTACLE_BLOCK / g.cell_size)))
        nbx, nby = -(-g.nx // B), -(-g.ny // B)
        c = self._spans.col[es]
        blk = (c // g.nx) // B * nbx + (c % g.nx) // B
        order = np.argsort(blk, kind="stable")
        counts = np.bincount(blk, minlength=nbx * nby)
        start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        cheb = distance_transform_cdt((counts == 0).reshape(nby, nbx), metric="chessboard").ravel()
        return ObstacleArrays(float(g.origin[0]), float(g.origin[1]), B * float(g.cell_size), nbx, nby, start,
                              as_kernel_array(ea[order], np.float64), as_kernel_array(eb[order], np.float64),
                              as_kernel_array(ez[order], np.float64), as_kernel_array(cheb, np.int32))

    def distance_to_closest_obstacle(self, p, max_search_radius: float = 2.0):
        """Horizontal distance from each point to the navmesh boundary (walls, drops and
        other non-navigable area are ``agent_radius`` beyond it) at its own level (edges
        within ``agent_height`` of the point's height), capped at ``max_search_radius`` m
        (>= 0, inf allowed); exact (boundary edges are bucketed on the grid and searched
        ring by ring until no unsearched one can be nearer).  (3,) -> float; (n, 3) -> (n,)."""
        pts, single = validate.points(p, "p")
        max_search_radius = validate.non_negative(max_search_radius, "max_search_radius")
        if len(self._boundary[0]) == 0:
            res = np.full(len(pts), max_search_radius)
            return float(res[0]) if single else res
        res = _NO_FLOAT if single else np.empty(len(pts))
        d = K.obstacle_distance(pts, max_search_radius, float(self.settings.agent_height), res,
                                *self._obstacle_arrays)
        return d if single else res

    @cached_property
    def _island_radii(self) -> np.ndarray:
        c = self._centers
        out = np.zeros(self.num_islands)
        for i in range(self.num_islands):
            m = c[self._island == i]
            center = m.mean(axis=0)
            out[i] = np.linalg.norm(m - center, axis=1).max() + 0.5 * self.grid.cell_size * np.sqrt(2)
        return out

    def island_radius(self, p):
        """Radius (m) of the island under each point: the largest distance of its cells
        from the island's centroid; 0 off the navmesh."""
        isl = self.get_island(p)
        radii = self._island_radii
        isl_a = np.atleast_1d(isl)
        r = np.where(isl_a >= 0, radii[np.maximum(isl_a, 0)] if len(radii) else 0.0, 0.0)
        return float(r[0]) if np.ndim(isl) == 0 else r

    # ------------------------------------------------------------------ pictures & geometry
    def _topdown_size(self, meters_per_pixel) -> tuple[float, int, int]:
        mpp = validate.positive_finite(meters_per_pixel, "meters_per_pixel")
        (x0, y0, _), (x1, y1, _) = self.bounds
        with np.errstate(over="ignore"):  # a tiny scale overflows to inf: refused below
            fx, fy = np.ceil((x1 - x0) / mpp), np.ceil((y1 - y0) / mpp)
            too_many = not fx * fy <= MAX_TOPDOWN_PIXELS
        if too_many:
            raise InvalidArgumentError(
                f"meters_per_pixel={meters_per_pixel!r} makes a {fx:.3g} x {fy:.3g} pixel image of this navmesh, "
                f"over the cap of {MAX_TOPDOWN_PIXELS} pixels (navmesh.navmesh.MAX_TOPDOWN_PIXELS); use a larger one")
        return mpp, max(1, int(fx)), max(1, int(fy))

    def get_topdown_view(self, meters_per_pixel: float, height: float, eps: float = DEFAULT_MAX_Y_DELTA) -> np.ndarray:
        """Bool image of navigability at a floor height: ``[row, col]`` with row 0 at the
        navmesh's min y and col 0 at its min x (show with ``imshow(origin="lower",
        extent=nm.topdown_extent(meters_per_pixel))``).

        meters_per_pixel : finite > 0, at most MAX_TOPDOWN_PIXELS pixels in all;
        height : finite, m;  eps : >= 0 (inf allowed), the vertical tolerance, m."""
        mpp, nxp, nyp = self._topdown_size(meters_per_pixel)
        height = validate.finite(height, "height")
        eps = validate.non_negative(eps, "eps")
        (x0, y0, _), _ = self.bounds
        xs = x0 + (np.arange(nxp) + 0.5) * mpp
        ys = y0 + (np.arange(nyp) + 0.5) * mpp
        gx, gy = np.meshgrid(xs, ys)
        pts = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, height)])
        return (self._locate(pts, eps) >= 0).reshape(nyp, nxp)

    def topdown_extent(self, meters_per_pixel: float) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of :meth:`get_topdown_view`'s image, for imshow
        (``meters_per_pixel`` as there)."""
        mpp, nxp, nyp = self._topdown_size(meters_per_pixel)
        (x0, y0, _), _ = self.bounds
        return (x0, x0 + nxp * mpp, y0, y0 + nyp * mpp)

    def floor_heights(self, min_area: float = 1.0) -> np.ndarray:
        """Heights (sorted) of the flat levels holding at least ``min_area`` m^2 (>= 0) of cells."""
        min_area = validate.non_negative(min_area, "min_area")
        zq = np.round(self._spans.z / self.settings.cell_height).astype(np.int64)
        vals, counts = np.unique(zq, return_counts=True)
        keep = counts * self.grid.cell_size**2 >= min_area
        return vals[keep] * self.settings.cell_height

    @cached_property
    def mesh(self) -> trimesh.Trimesh:
        """The navigable surface as a triangle mesh: one flat quad per rectangle of
        equal-height cells (ramps become 1-cell strips)."""
        s = self._spans
        rect = pathfind.rectangles(self.grid, s.col, pathfind.level_links(s.z, s.links, 1e-6))
        nrect = int(rect.max()) + 1 if len(rect) else 0
        X0, X1, Y0, Y1 = pathfind.rect_bounds(self.grid, s.col, rect, nrect).T
        zr = np.zeros(nrect)
        zr[rect] = s.z
        v = np.stack(
            [np.stack([X0, Y0, zr], 1), np.stack([X1, Y0, zr], 1), np.stack([X1, Y1, zr], 1), np.stack([X0, Y1, zr], 1)],
            axis=1,
        ).reshape(-1, 3)
        base = 4 * np.arange(nrect)[:, None]
        f = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]])
        return trimesh.Trimesh(vertices=v, faces=f, process=False)

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path) -> Path:
        """Write the navmesh to a versioned file (an ``.npz`` archive; the shipped ones are
        named ``<scene>.navmesh``), settings included.  Returns the path written."""
        return fileio.write(path, self.grid, self._spans, self._island, self.settings, self.source)

    @classmethod
    def load(cls, path: str | Path) -> "NavMesh":
        """Read a file written by :meth:`save`.  Nothing is unpickled; the file's arrays
        must hold the invariants a bake leaves (:func:`navmesh.fileio.check_invariants`).
        A missing file raises :class:`~navmesh.errors.SceneNotFoundError`; a foreign,
        truncated, corrupt or Detour/habitat-sim file :class:`~navmesh.errors.NavMeshFileError`
        naming the file and the reason."""
        return cls(*fileio.read(path))
