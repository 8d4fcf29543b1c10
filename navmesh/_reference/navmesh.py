"""The :class:`NavMesh` facade: queries named after habitat-sim's ``PathFinder``.

Coordinates are z-up world metres.  Points are ``(3,)`` or ``(n, 3)``; vectorised
queries return ``(n,)`` answers for ``(n, 3)`` input and scalars for ``(3,)``.
The heavy lifting lives in topic modules: :mod:`navmesh.heightfield` (bake),
:mod:`navmesh.stepping` (try_step), :mod:`navmesh.pathfind` (find_path),
:mod:`navmesh.fileio` (save / load).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from navmesh import pathfind
from navmesh._reference import visibility
from navmesh.errors import InvalidPointError
from navmesh.heightfield import Grid, boundary_edges, Spans
from navmesh.settings import NavMeshSettings
from navmesh._reference.stepping import move_along_surface, move_one, segment_clear

#: batches up to this size step in plain Python floats (same answers, less per-call cost)
SMALL_BATCH = 64

#: up to this many points are located in plain Python floats (the same answers)
_FEW_LOCATE = 16

#: vertical tolerance of ``is_navigable`` and of locating a point on a surface (habitat's max_y_delta)
DEFAULT_MAX_Y_DELTA = 0.5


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
        self._max_per_col = int(np.diff(spans.col_start).max()) if len(spans.col) else 0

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

    # ------------------------------------------------------------------ locating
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
    def sample_points(self, n: int, rng: np.random.Generator, island: int | None = None) -> np.ndarray:
        """(n, 3) points uniform by navigable area (all islands, or one island)."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise InvalidPointError(f"n must be a non-negative int, got {n!r}")
        if not isinstance(rng, np.random.Generator):
            raise InvalidPointError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        if island is None:
            pool = np.arange(self.num_cells)
        else:
            if not (isinstance(island, (int, np.integer)) and 0 <= island < self.num_islands):
                raise InvalidPointError(f"island must be an int in [0, {self.num_islands}), got {island!r}")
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

    def try_step(self, start, end):
        """Move from ``start`` toward ``end`` along the surface, sliding along the
        boundary (habitat-sim ``try_step``).  A start off the navmesh is returned unchanged."""
        return self._try_step(start, end, slide=True)

    def try_step_no_sliding(self, start, end):
        """Like :meth:`try_step` but stop where the segment meets the boundary."""
        return self._try_step(start, end, slide=False)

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
    @cached_property
    def _rects(self) -> pathfind.Rects:
        return pathfind.decompose(
            self.grid, self._spans.col, self._spans.z, self._spans.links, 0.5 * self.settings.cell_height
        )

    def find_path(self, start, end) -> ShortestPath:
        """Geodesic shortest path across floors, stairs and ramps, string-pulled."""
        a, _ = as_points(start, "start")
        b, _ = as_points(end, "end")
        if len(a) != 1 or len(b) != 1:
            raise InvalidPointError("find_path takes one start and one end point, each of shape (3,)")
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
                bound = visibility.upper_bound(graph, ra, rb, pa, pb) * (1 + 1e-6) + 1e-6
                best = visibility.shortest(self, graph, pa, pb, bound)
                if best is not None:
                    pts = best[0]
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
    def _corner_graph(self) -> visibility.CornerGraph | None:
        return visibility.build_graph(self, self.MAX_VISIBILITY_CORNERS)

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
    def get_topdown_view(self, meters_per_pixel: float, height: float, eps: float = DEFAULT_MAX_Y_DELTA) -> np.ndarray:
        """Bool image of navigability at a floor height: ``[row, col]`` with row 0 at the
        navmesh's min y and col 0 at its min x (show with ``imshow(origin="lower",
        extent=nm.topdown_extent(meters_per_pixel))``)."""
        if not (isinstance(meters_per_pixel, (int, float)) and np.isfinite(meters_per_pixel) and meters_per_pixel > 0):
            raise InvalidPointError(f"meters_per_pixel must be a positive number, got {meters_per_pixel!r}")
        if not (isinstance(height, (int, float, np.floating)) and np.isfinite(height)):
            raise InvalidPointError(f"height must be a finite number, got {height!r}")
        (x0, y0, _), (x1, y1, _) = self.bounds
        nxp = max(1, int(np.ceil((x1 - x0) / meters_per_pixel)))
        nyp = max(1, int(np.ceil((y1 - y0) / meters_per_pixel)))
        xs = x0 + (np.arange(nxp) + 0.5) * meters_per_pixel
        ys = y0 + (np.arange(nyp) + 0.5) * meters_per_pixel
        gx, gy = np.meshgrid(xs, ys)
        pts = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, float(height))])
        return (self._locate(pts, eps) >= 0).reshape(nyp, nxp)

    def topdown_extent(self, meters_per_pixel: float) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of :meth:`get_topdown_view`'s image, for imshow."""
        (x0, y0, _), (x1, y1, _) = self.bounds
        nxp = max(1, int(np.ceil((x1 - x0) / meters_per_pixel)))
        nyp = max(1, int(np.ceil((y1 - y0) / meters_per_pixel)))
        return (x0, x0 + nxp * meters_per_pixel, y0, y0 + nyp * meters_per_pixel)

    def floor_heights(self, min_area: float = 1.0) -> np.ndarray:
        """Heights (sorted) of the flat levels holding at least ``min_area`` m^2 of cells."""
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
        from navmesh.fileio import save

        return save(self, path)

    @classmethod
    def load(cls, path: str | Path) -> "NavMesh":
        """Read a file written by :meth:`save`; a foreign or corrupt file raises
        :class:`~navmesh.errors.NavMeshFileError`."""
        from navmesh.fileio import load

        return load(path)
