"""The pre-numba :class:`NavMesh` queries (commit 456a977), verbatim: ``height_at``,
``is_navigable``, ``snap_point``, ``get_island``, ``distance_to_closest_obstacle``,
``try_step*``, ``segments_navigable`` and ``distance_to`` in numpy / plain floats over
the same data. Everything else (path finding, sampling, files, views) is the live
class's, unchanged, which this one extends.
"""

from __future__ import annotations

import math
from functools import cached_property

import numpy as np
from scipy.spatial import cKDTree

from navmesh import navmesh as _live
from oracles.navmesh_reference import visibility
from navmesh.errors import InvalidPointError
from navmesh.heightfield import Grid, Spans, boundary_edges
from navmesh.settings import NavMeshSettings
from oracles.navmesh_stepping import move_along_surface, move_one, segment_clear

#: batches up to this size step in plain Python floats (same answers, less per-call cost)
SMALL_BATCH = 64

#: up to this many points are located in plain Python floats (the same answers)
_FEW_LOCATE = 16

DEFAULT_MAX_Y_DELTA = _live.DEFAULT_MAX_Y_DELTA


def as_points(p, name: str = "point") -> tuple[np.ndarray, bool]:
    """Validate a ``(3,)`` or ``(n, 3)`` point argument -> ((n, 3) float64, was_single)."""
    try:
        arr = np.asarray(p, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidPointError(f"{name} must be numbers of shape (3,) or (n, 3); could not convert: {exc}") from exc
    single = arr.ndim == 1
    if single:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InvalidPointError(f"{name} must have shape (3,) or (n, 3), got {np.shape(p)}")
    if not np.isfinite(arr).all():
        bad = np.nonzero(~np.isfinite(arr).all(axis=1))[0][:5].tolist()
        raise InvalidPointError(f"{name} holds NaN or inf (rows {bad}); expected finite coordinates")
    return arr, single

class NavMesh(_live.NavMesh):
    """The live navmesh with its point queries as they were before the numba kernels."""

    def __init__(self, grid: Grid, spans: Spans, island: np.ndarray, settings: NavMeshSettings, source: str = ""):
        super().__init__(grid, spans, island, settings, source)
        self._max_per_col = int(np.diff(spans.col_start).max()) if len(spans.col) else 0

    def _locate(self, pts: np.ndarray, max_dz: float) -> np.ndarray:
        """Span containing each point's xy whose surface is nearest its z within max_dz; -1 none."""
        n = len(pts)
        if 0 < n <= _FEW_LOCATE:  # plain floats: the same answers without numpy's per-call cost
            return np.array(self._locate_few(pts, max_dz), dtype=np.int64)
        out = np.full(n, -1, dtype=np.int64)
        if self.num_cells == 0 or n == 0:
            return out
        ix, iy, inside = self.grid.cell_of(pts[:, :2])
        colid = np.where(inside, iy * self.grid.nx + ix, 0)
        base = self._spans.col_start[colid]
        cnt = np.where(inside, self._spans.col_start[colid + 1] - base, 0)
        best_dz = np.full(n, np.inf)
        for j in range(self._max_per_col):
            has = j < cnt
            cand = np.where(has, base + j, 0)
            dz = np.abs(self._spans.z[cand] - pts[:, 2])
            good = has & (dz <= max_dz) & (dz < best_dz)
            out = np.where(good, cand, out)
            best_dz = np.where(good, dz, best_dz)
        return out

    @cached_property
    def _span_lists(self) -> tuple[list, list, float, float, float, int, int]:
        s, g = self._spans, self.grid
        return (s.col_start.tolist(), s.z.tolist(), float(g.origin[0]), float(g.origin[1]), float(g.cell_size),
                int(g.nx), int(g.ny))

    @cached_property
    def _move_lists(self) -> tuple[list, list, list]:
        """Span columns, links and heights as plain lists for :func:`move_one`."""
        s = self._spans
        return s.col.tolist(), s.links.tolist(), s.z.tolist()

    def _locate_few(self, pts: np.ndarray, max_dz: float) -> list[int]:
        """:meth:`_locate` in plain floats (the same answers), for a few points."""
        col_start, zs, ox, oy, cs, nx, ny = self._span_lists
        out = []
        for x, y, z in pts.tolist():
            ix = math.floor((x - ox) / cs)
            iy = math.floor((y - oy) / cs)
            best = -1
            if 0 <= ix < nx and 0 <= iy < ny and self.num_cells:
                c = iy * nx + ix
                best_dz = math.inf
                for j in range(col_start[c], col_start[c + 1]):
                    dz = abs(zs[j] - z)
                    if dz <= max_dz and dz < best_dz:
                        best, best_dz = j, dz
            out.append(best)
        return out

    def is_navigable(self, p, max_y_delta: float = DEFAULT_MAX_Y_DELTA):
        """Whether each point lies over a navigable cell with the surface within
        ``max_y_delta`` m vertically.  (3,) -> bool; (n, 3) -> (n,) bool."""
        pts, single = as_points(p, "p")
        res = self._locate(pts, max_y_delta) >= 0
        return bool(res[0]) if single else res

    def height_at(self, p, max_y_delta: float = DEFAULT_MAX_Y_DELTA):
        """Surface height under each point (the navigable surface nearest its z within
        ``max_y_delta``); NaN where there is none.  (3,) -> float; (n, 3) -> (n,)."""
        pts, single = as_points(p, "p")
        s = self._locate(pts, max_y_delta)
        h = np.where(s >= 0, self._spans.z[np.maximum(s, 0)], np.nan)
        return float(h[0]) if single else h

    @cached_property
    def _center_tree(self) -> cKDTree:
        return cKDTree(self._centers)

    def _snap(self, pts: np.ndarray, max_search_radius: float) -> tuple[np.ndarray, np.ndarray]:
        span = self._locate(pts, DEFAULT_MAX_Y_DELTA)
        out = np.full_like(pts, np.nan)
        on = span >= 0
        out[on, :2] = pts[on, :2]
        out[on, 2] = self._spans.z[span[on]]
        off = np.nonzero(~on)[0]
        if off.size and self.num_cells:
            k = min(8, self.num_cells)
            h = 0.5 * self.grid.cell_size
            d, idx = self._center_tree.query(pts[off], k=k, distance_upper_bound=max_search_radius + 2 * h)
            d = d.reshape(len(off), k)
            idx = idx.reshape(len(off), k)
            valid = np.isfinite(d)
            idx_c = np.where(valid, idx, 0)
            c = self._centers[idx_c]
            eps = 1e-6 * self.grid.cell_size
            q = np.clip(pts[off, None, :2], c[..., :2] - h + eps, c[..., :2] + h - eps)
            qd = np.sqrt(((q - pts[off, None, :2]) ** 2).sum(-1) + (c[..., 2] - pts[off, None, 2]) ** 2)
            qd = np.where(valid, qd, np.inf)
            best = np.argmin(qd, axis=1)
            r = np.arange(len(off))
            ok = qd[r, best] <= max_search_radius
            sel = off[ok]
            out[sel, :2] = q[r, best][ok]
            out[sel, 2] = c[r, best, 2][ok]
            span[sel] = idx_c[r, best][ok]
        return out, span

    def snap_point(self, p, max_search_radius: float = 2.0):
        """Nearest navigable point (its surface height), NaN where nothing is within
        ``max_search_radius`` m.  A point over a navigable cell keeps its xy."""
        pts, single = as_points(p, "p")
        out, _ = self._snap(pts, max_search_radius)
        return out[0] if single else out

    def get_island(self, p):
        """Island id of the cell under each point, -1 off the navmesh."""
        pts, single = as_points(p, "p")
        s = self._locate(pts, DEFAULT_MAX_Y_DELTA)
        isl = np.where(s >= 0, self._island[np.maximum(s, 0)], -1)
        return int(isl[0]) if single else isl

    # ------------------------------------------------------------------ sampling

    def _try_step(self, a, b, slide: bool):
        pa, single_a = as_points(a, "start")
        pb, single_b = as_points(b, "end")
        if len(pa) != len(pb):
            raise InvalidPointError(f"start and end must have the same number of points, got {len(pa)} and {len(pb)}")
        out = pa.copy()
        if len(pa) <= SMALL_BATCH:  # plain floats beat numpy's per-call cost for a few queries
            col, links, z = self._move_lists
            a_l, b_l = pa.tolist(), pb.tolist()
            for i, sp in enumerate(self._locate_few(pa, DEFAULT_MAX_Y_DELTA)):
                if sp >= 0:
                    x, y, s = move_one(self.grid, col, links, sp, a_l[i], b_l[i], slide)
                    out[i] = (x, y, z[s])
            return out[0] if (single_a and single_b) else out
        span = self._locate(pa, DEFAULT_MAX_Y_DELTA)
        on = np.nonzero(span >= 0)[0]
        if on.size:
            xy, end_span = move_along_surface(
                self.grid, self._spans.col, self._spans.z, self._spans.links, span[on], pa[on, :2], pb[on, :2], slide
            )
            out[on, :2] = xy
            out[on, 2] = self._spans.z[end_span]
        return out[0] if (single_a and single_b) else out

    def segments_navigable(self, start, end, max_y_delta: float = DEFAULT_MAX_Y_DELTA):
        """Whether each straight segment ``start -> end`` stays on the navmesh and ends
        on the surface under ``end`` (within ``max_y_delta``, so a segment cannot
        "reach" a point on the floor above): the answer of ``try_step_no_sliding``
        reaching ``end``, from one link lookup per cell edge crossed (what planners
        need, several times faster).  False for a start off the navmesh.
        (3,) -> bool; (n, 3) -> (n,) bool."""
        pa, single_a = as_points(start, "start")
        pb, single_b = as_points(end, "end")
        if len(pa) != len(pb):
            raise InvalidPointError(f"start and end must have the same number of points, got {len(pa)} and {len(pb)}")
        span = self._locate(pa, DEFAULT_MAX_Y_DELTA)
        out = np.zeros(len(pa), dtype=bool)
        on = np.nonzero(span >= 0)[0]
        if on.size:
            ok, end_span = segment_clear(self.grid, self._spans.col, self._spans.links, span[on], pa[on, :2], pb[on, :2])
            zs = self._spans.z[np.maximum(end_span, 0)]
            out[on] = ok & (np.abs(zs - pb[on, 2]) <= max_y_delta)
        return bool(out[0]) if (single_a and single_b) else out

    # ------------------------------------------------------------------ paths

    def distance_to(self, goal):
        """A callable ``f(p) -> float``: the geodesic distance from ``p`` (3,) to this
        fixed ``goal`` (3,), equal to :meth:`geodesic_distance` but built once and
        much cheaper per call for a point that moves a little between calls (what
        PointNav's ``distance_to_goal`` needs every step)."""
        g, _ = as_points(goal, "goal")
        if len(g) != 1:
            raise InvalidPointError("distance_to takes one goal point of shape (3,)")
        snapped, span = self._snap(g, 2.0)
        graph = self._corner_graph if span[0] >= 0 else None
        if graph is None:
            target = g[0]
            return lambda p: self.geodesic_distance(p, target)
        field = visibility.GoalDistance(self, graph, snapped[0])

        sx = self._scalar_index
        z = sx._z

        def f(p) -> float:
            q, _ = as_points(p, "p")
            if len(q) != 1:
                raise InvalidPointError("the distance callable takes one point of shape (3,)")
            x, y, h = q[0].tolist()
            span = sx.span_of(x, y, h, DEFAULT_MAX_Y_DELTA)
            if span >= 0:  # on the navmesh: _snap keeps its xy and puts it on that span's surface
                return field.query(x, y, z[span], span)
            s, sp = self._snap(q, 2.0)
            return field(s[0]) if sp[0] >= 0 else float("inf")

        return f

    @cached_property
    def _scalar_index(self) -> visibility.ScalarIndex:
        return visibility.ScalarIndex(self)

    # ------------------------------------------------------------------ obstacles, islands

    @cached_property
    def _boundary(self) -> tuple[cKDTree, np.ndarray, np.ndarray, np.ndarray]:
        es, ea, eb = boundary_edges(self._spans, self.grid)
        z = self._spans.z[es]
        mid = np.column_stack([0.5 * (ea + eb), z])
        return cKDTree(mid), ea, eb, z

    @cached_property
    def _boundary_xy(self) -> cKDTree:
        _, ea, eb, _ = self._boundary
        return cKDTree(0.5 * (ea + eb))

    def distance_to_closest_obstacle(self, p, max_search_radius: float = 2.0):
        """Horizontal distance from each point to the navmesh boundary (walls, drops and
        other non-navigable area are ``agent_radius`` beyond it) at its own level (edges
        within ``agent_height`` of the point's height), capped at ``max_search_radius``;
        exact (boundary edges are searched by midpoint until no unsearched one can be
        nearer).  (3,) -> float; (n, 3) -> (n,)."""
        pts, single = as_points(p, "p")
        tree, ea, eb, ez = self._boundary
        if len(ea) == 0:
            res = np.full(len(pts), max_search_radius)
        else:
            res = np.full(len(pts), float(max_search_radius))
            todo = np.arange(len(pts))
            k = min(8, len(ea))
            H = self.settings.agent_height
            half = 0.5 * self.grid.cell_size * (1 + 1e-9)  # a boundary edge is one cell long
            tree2 = self._boundary_xy
            while todo.size:
                q3 = pts[todo]
                r, idx = tree2.query(q3[:, :2], k=k)
                r, idx = r.reshape(len(todo), k), idx.reshape(len(todo), k)
                a, b = ea[idx], eb[idx]
                ab = b - a
                t = np.clip(((q3[:, None, :2] - a) * ab).sum(-1) / (ab * ab).sum(-1), 0, 1)
                q = a + t[..., None] * ab
                d = np.linalg.norm(q - q3[:, None, :2], axis=-1)
                d = np.where(np.abs(ez[idx] - q3[:, None, 2]) <= H, d, np.inf).min(axis=1)
                res[todo] = np.minimum(d, max_search_radius)
                # an edge whose midpoint is not among the k nearest (xy distance >= r_k) is at
                # least r_k - half a cell away: stop once the best found is that close
                unseen = r[:, -1] - half
                done = (d <= unseen) | (unseen >= max_search_radius) | (k >= len(ea))
                todo = todo[~done]
                k = min(4 * k, len(ea))
        return float(res[0]) if single else res
