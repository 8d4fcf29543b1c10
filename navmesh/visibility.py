"""Exact geodesics: a visibility graph over the navmesh's reflex corners.

A shortest path in a polygonal domain bends only at reflex corners of the free
space, and only where it is tangent to the obstacle there.  The navigable cells of
one layer form such a domain; links carry it across stairs and ramps.  So:

* **corners** — a cell corner where three navigable cells meet and the fourth
  (diagonal) is not reachable is a reflex corner; the missing quadrant is its
  obstacle;
* **line of sight** — a straight xy segment is walked rectangle by rectangle
  (the decomposition of :mod:`navmesh.pathfind`): from the rectangle it is in, to the
  neighbour across the portal where it leaves, until it ends (visible) or leaves
  through an edge with no portal (blocked).  Its length adds the 3D pieces between
  the portal crossings (portal heights), as ``find_path`` measures paths;
* **graph** — every pair of corners that see each other and are tangent at both
  ends is an edge; all-pairs shortest distances are computed once (lazily);
* **query** — the start and goal connect to the corners they see (only corners in
  the ellipse that could beat a known path are tried) and the best
  ``d(s, c_i) + D[i, j] + d(c_j, g)`` wins.

Rays start and end a hair (1e-6 of a cell) inside their segment, so a ray from a
corner starts in the cell it enters, not in the obstacle beside it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from navmesh import _path_kernels as PK
from navmesh._kernels import PRM_SIZE, goal_query
from navmesh.heightfield import Grid, Spans, diagonal_neighbours
from navmesh.kernels import as_kernel_array
from navmesh.pathfind import Rects, rect_bounds

_TOL = 1e-7  # m, slack when matching an exit point to a portal
ON_CORNER = 1e-4  # m (3D): a path end this close to a reflex corner stands on it
TANGENT_SLACK = 1e-4  # rad (about): see tangent()
TANGENT_HAIR = 2e-6  # m: see tangent()
_QUADS = ((0, 1, 1, 1), (2, 1, -1, 1), (2, 3, -1, -1), (0, 3, 1, -1))  # (x link, y link, sx, sy)


@dataclass
class RectIndex:
    """Rectangle boxes and the portals on each of their sides, for walking rays."""

    box: np.ndarray  # (R, 4) x0, x1, y0, y1 world
    stride: float  # key stride between (rect, side) groups: the grid's extent + 1 m
    group: np.ndarray  # (E,) rect * 4 + side
    key: np.ndarray  # (E,) sorted group * stride + lo
    lo: np.ndarray  # (E,) along-coordinate range of the portal (relative to the grid origin)
    hi: np.ndarray
    nb: np.ndarray  # (E,) rectangle across
    z0: np.ndarray  # (E,) heights at lo / hi
    z1: np.ndarray
    dz: np.ndarray  # (E,) height change per metre along the portal


@dataclass(frozen=True)
class Domain:
    """The navigable area as this module reads it (a :class:`~navmesh.NavMesh` builds one).

    grid, spans : the navmesh's heightfield;  island : (S,) island of each span;
    rects : the rectangle decomposition (:func:`navmesh.pathfind.decompose`);
    index : :func:`rect_index` of it;
    locate : ``locate(pts (n, 3), max_dz) -> (n,)`` span under each point whose surface
        is nearest its z within max_dz, -1 none.
    """

    grid: Grid
    spans: Spans
    island: np.ndarray
    rects: Rects
    index: RectIndex
    locate: Callable[[np.ndarray, float], np.ndarray]


def rect_index(grid: Grid, col: np.ndarray, rects: Rects) -> RectIndex:
    box = rect_bounds(grid, col, rects.rect, rects.count)
    cs = grid.cell_size
    ox, oy = grid.origin
    p = rects.portals
    other = 1 - p.axis
    org = np.array([ox, oy])
    lo = p.p0[np.arange(len(p.axis)), other] - org[other]
    hi = p.p1[np.arange(len(p.axis)), other] - org[other]
    # low-side rect sees the portal on its + side (0 / 1), the high-side rect on its - side (2 / 3)
    rect = np.concatenate([p.rect_a, p.rect_b])
    side = np.concatenate([p.axis, p.axis + 2])
    nb = np.concatenate([p.rect_b, p.rect_a])
    lo2, hi2 = np.concatenate([lo, lo]), np.concatenate([hi, hi])
    z0, z1 = np.concatenate([p.p0[:, 2], p.p0[:, 2]]), np.concatenate([p.p1[:, 2], p.p1[:, 2]])
    stride = float(max(grid.nx, grid.ny) * cs + 1.0)
    group = rect * 4 + side
    key = group * stride + lo2
    order = np.argsort(key, kind="stable")
    lo2, hi2, z0, z1 = lo2[order], hi2[order], z0[order], z1[order]
    dz = (z1 - z0) / np.maximum(hi2 - lo2, 1e-12)
    return RectIndex(box, stride, group[order], key[order], lo2, hi2, nb[order], z0, z1, dz)


def path_arrays(dom: "Domain") -> tuple:
    """The index as :mod:`navmesh._path_kernels` takes it, after ``eps`` (the ray nudge):
    (grid [ox, oy, cs, nx, ny], col_start, z, rect of each span, island of each span, box,
    key, group, gstart (the CSR of the groups), lo, hi, nb, z0, dz, stride)."""
    g, s, ix = dom.grid, dom.spans, dom.index
    f8 = np.float64
    return (np.array([g.origin[0], g.origin[1], g.cell_size, g.nx, g.ny], dtype=f8),
            as_kernel_array(s.col_start, np.int64), as_kernel_array(s.z, f8),
            as_kernel_array(dom.rects.rect, np.int64), as_kernel_array(dom.island, np.int64),
            as_kernel_array(ix.box.reshape(-1, 4), f8), as_kernel_array(ix.key, f8),
            as_kernel_array(ix.group, np.int64),
            as_kernel_array(np.searchsorted(ix.group, np.arange(4 * len(ix.box) + 1)), np.int64),
            as_kernel_array(ix.lo, f8), as_kernel_array(ix.hi, f8),
            as_kernel_array(ix.nb, np.int64), as_kernel_array(ix.z0, f8), as_kernel_array(ix.dz, f8),
            float(ix.stride))


def _without_island(arrays: tuple) -> tuple:
    """:func:`path_arrays` less the span islands (what the ray kernels take)."""
    return arrays[:4] + arrays[5:]


def rays(dom: "Domain", arrays: tuple, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(visible (n,), length (n,)) of the segments a -> b (n, 3), each nudged 1e-6 of a
    cell inward and walked from the rectangle its start lies in (see module docstring)."""
    eps = 1e-6 * dom.grid.cell_size
    vis = np.empty(len(a), dtype=np.bool_)
    length = np.empty(len(a))
    PK.rays(np.ascontiguousarray(a, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64), eps, vis, length,
            *_without_island(arrays))
    return vis, length


@dataclass
class CornerGraph:
    xyz: np.ndarray  # (C, 3) corner points on their surface
    quad: np.ndarray  # (C, 2) obstacle quadrant signs (sx, sy)
    island: np.ndarray  # (C,)
    dist: np.ndarray  # (C, C) geodesic distances over the graph (inf where none)
    pred: np.ndarray  # (C, C) predecessors
    rect_start: np.ndarray  # (R + 1,) CSR offsets: corners on each rectangle's boundary
    rect_corner: np.ndarray  # corner ids
    edge_row: np.ndarray  # (C + 1,) CSR offsets of the edges (i, j), i < j, by i
    edge_dst: np.ndarray  # (E,) j of each edge, ascending within a row
    edge_start: np.ndarray  # (E + 1,) CSR offsets into edge_pts
    edge_pts: np.ndarray  # (K, 3) portal crossings of each edge walked from i to j

    def edge(self, i: int, j: int) -> int:
        """Index of the edge (i, j), i < j (it must exist)."""
        lo, hi = int(self.edge_row[i]), int(self.edge_row[i + 1])
        return lo + int(np.searchsorted(self.edge_dst[lo:hi], j))


def corners(grid: Grid, col: np.ndarray, z: np.ndarray, links: np.ndarray, island: np.ndarray):
    """Reflex corners: (xyz (C, 3), quadrant (C, 2), island (C,))."""
    diag = diagonal_neighbours(links)
    c = grid.centers(col)
    h = 0.5 * grid.cell_size
    pts, quad, isl = [], [], []
    for k, (lx, ly, sx, sy) in enumerate(_QUADS):
        m = (links[:, lx] >= 0) & (links[:, ly] >= 0) & (diag[:, k] < 0)
        s = np.nonzero(m)[0]
        # a hair (1e-5 of a cell) off the obstacle, so paths touching it stay on navigable cells
        inset = h * (1 - 2e-5)
        pts.append(np.column_stack([c[s, 0] + sx * inset, c[s, 1] + sy * inset, z[s]]))
        quad.append(np.tile([sx, sy], (len(s), 1)))
        isl.append(island[s])
    return np.concatenate(pts), np.concatenate(quad), np.concatenate(isl)


def tangent(quad: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Whether a line through a corner in direction u (n, 2) keeps its obstacle quadrant on
    one side, to within ``TANGENT_SLACK`` rad or ``TANGENT_HAIR`` m across: corners sit a
    hair (1e-5 of a cell) off their obstacle, so a ray along the obstacle's edge from a
    point on that edge (a robot against a wall) leans into the quadrant by that hair.  Tangency only prunes the search;
    the walk decides visibility, so a little slack never gives a wrong length."""
    u2 = u[:, 0] ** 2 + u[:, 1] ** 2
    return (quad[:, 0] * u[:, 0]) * (quad[:, 1] * u[:, 1]) <= TANGENT_SLACK * u2 + TANGENT_HAIR * np.sqrt(u2) + 1e-15


def locate_rect(dom: Domain, p: np.ndarray) -> np.ndarray:
    """Rectangle (n,) of the cell under each point (its own surface within 0.5 m), -1 none."""
    s = dom.locate(p, 0.5)
    return np.where(s >= 0, dom.rects.rect[np.maximum(s, 0)], -1)


def nudged(p: np.ndarray, q: np.ndarray, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """Segment ends moved ``eps`` toward each other (xy), for locating their rectangles."""
    d = q[:, :2] - p[:, :2]
    L = np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
    u = d / L
    p2, q2 = p.copy(), q.copy()
    p2[:, :2] += eps * u
    q2[:, :2] -= eps * u
    return p2, q2


def build_graph(dom: Domain, max_corners: int, arrays: tuple | None = None) -> CornerGraph | None:
    """The corner visibility graph and its all-pairs distances; None above ``max_corners``.
    ``arrays``: :func:`path_arrays` of ``dom`` (built when None)."""
    s = dom.spans
    xyz, quad, isl = corners(dom.grid, s.col, s.z, s.links, dom.island)
    C = len(xyz)
    if C > max_corners:
        return None
    arrays = path_arrays(dom) if arrays is None else arrays
    eps = 1e-6 * dom.grid.cell_size
    xyz = as_kernel_array(xyz, np.float64)
    quad = as_kernel_array(quad, np.float64)
    isl = as_kernel_array(isl, np.int64)
    src, dst, w, edge_start, edge_pts = PK.graph_edges(xyz, quad, isl, eps, *_without_island(arrays))
    # both directions, in CSR: the all-pairs Dijkstra (scipy's distances, compiled)
    w = np.maximum(w, 1e-12)
    u, v = np.concatenate([src, dst]), np.concatenate([dst, src])
    order = np.lexsort((v, u))
    indptr = np.searchsorted(u[order], np.arange(C + 1)).astype(np.int64)
    dist, pred = PK.all_pairs(indptr, as_kernel_array(v[order], np.int64),
                              as_kernel_array(np.concatenate([w, w])[order], np.float64))
    # the rectangles each corner bounds (it sees all of them: they are convex)
    owner_r, owner_c = [], []
    for qx, qy in ((-1, -1), (1, -1), (-1, 1)):
        p = xyz.copy()
        p[:, 0] += qx * quad[:, 0] * 1e3 * eps
        p[:, 1] += qy * quad[:, 1] * 1e3 * eps
        r = locate_rect(dom, p)
        owner_r.append(r)
        owner_c.append(np.arange(C))
    owner_r, owner_c = np.concatenate(owner_r), np.concatenate(owner_c)
    keep = owner_r >= 0
    order = np.argsort(owner_r[keep], kind="stable")
    rc = owner_c[keep][order]
    rs = np.searchsorted(owner_r[keep][order], np.arange(dom.rects.count + 1))
    edge_row = np.searchsorted(src, np.arange(C + 1))  # edges come sorted by (src, dst)
    return CornerGraph(xyz, quad, isl, as_kernel_array(dist, np.float64), pred, as_kernel_array(rs, np.int64),
                       as_kernel_array(rc, np.int64), edge_row, dst, edge_start.astype(np.int64), edge_pts)


def corner_path(dom: Domain, arrays: tuple, g: CornerGraph, a: np.ndarray, b: np.ndarray, ra: int,
                rb: int) -> np.ndarray | None:
    """The shortest a -> b path (m, 3) through the corner graph, every portal crossing
    included, or None when the corner search finds none (``find_path`` then takes the
    corridor).  ``a`` on rectangle ``ra``, ``b`` on ``rb`` (different ones).

    The straight segment first; else the best ``leg + D[i, j] + leg`` over the corners
    the two ends see and are tangent to, within the bound of the ends' own rectangles'
    corners (each such leg lies in one convex rectangle, so it is clear)."""
    eps = 1e-6 * dom.grid.cell_size
    kind, _, i, j, on_i, on_j = PK.shortest(a, b, ra, rb, g.xyz, g.quad, g.island, g.dist, g.rect_start,
                                            g.rect_corner, eps, *arrays)
    rays_ = _without_island(arrays)
    if kind == 0:
        return None
    if kind == 1:
        return np.vstack([a[None], PK.walk_points(*a, *b, eps, *rays_), b[None]])
    seq = [j]
    while seq[-1] != i:
        p = int(g.pred[i, seq[-1]])
        if p < 0:
            return None
        seq.append(p)
    seq = seq[::-1]
    out = [a[None], np.zeros((0, 3)) if on_i else PK.walk_points(*a, *g.xyz[i], eps, *rays_)]
    for u, v in zip(seq[:-1], seq[1:]):
        out.append(g.xyz[u][None])
        e = g.edge(min(u, v), max(u, v))
        piece = g.edge_pts[g.edge_start[e] : g.edge_start[e + 1]]
        out.append(piece if u < v else piece[::-1])
    out += [g.xyz[j][None], np.zeros((0, 3)) if on_j else PK.walk_points(*g.xyz[j], *b, eps, *rays_), b[None]]
    return np.vstack(out)


# --------------------------------------------------------------------------- one ray at a time, compiled


class WalkIndex:
    """The rectangle index as the ray-walking kernel (:func:`navmesh._kernels.goal_query`)
    takes it: rectangle boxes, the portals of each (rectangle, side) group sorted along
    the side (CSR ``gstart``), and each span's rectangle and island."""

    def __init__(self, dom: Domain):
        ix: RectIndex = dom.index
        self.org = (float(dom.grid.origin[0]), float(dom.grid.origin[1]))
        self.cs = float(dom.grid.cell_size)
        self.nx, self.ny = int(dom.grid.nx), int(dom.grid.ny)
        R = len(ix.box)
        group = ix.group
        if len(group) and np.any(np.diff(group) < 0):  # rect_index sorts by group, then along the side
            order = np.argsort(group, kind="stable")
        else:
            order = np.arange(len(group))
        s = dom.spans
        gstart = np.searchsorted(group[order], np.arange(4 * R + 1))
        ints = [s.col_start, dom.rects.rect, dom.island, gstart, ix.nb[order]]
        floats = [s.z, ix.box.reshape(-1), np.column_stack([ix.lo[order], ix.hi[order], ix.z0[order], ix.dz[order]]).ravel()]
        # the goal kernel's packed inputs (see navmesh._kernels): I, F and the ends of their pieces
        self.I = as_kernel_array(np.concatenate([np.asarray(a, np.int64).ravel() for a in ints]), np.int64)
        self.F = as_kernel_array(np.concatenate([np.asarray(a, np.float64).ravel() for a in floats]), np.float64)
        self.i_ends = np.cumsum([len(np.ravel(a)) for a in ints]).tolist()
        self.f_ends = np.cumsum([len(np.ravel(a)) for a in floats]).tolist()
        # plain-list copies for steady_rect (a goal's corners, once per goal)
        self._col_start = s.col_start.tolist()
        self._z = s.z.tolist()
        self._rect = dom.rects.rect.tolist()

    def locate(self, x: float, y: float, z: float) -> int:
        """Rectangle of the cell under (x, y) whose surface is nearest z within 0.5 m (the
        last of equally near ones), -1 none (how a walk locates its nudged ends)."""
        ix = math.floor((x - self.org[0]) / self.cs)
        iy = math.floor((y - self.org[1]) / self.cs)
        if not (0 <= ix < self.nx and 0 <= iy < self.ny):
            return -1
        c = iy * self.nx + ix
        best, best_dz = -1, 0.5
        cs_, z_ = self._col_start, self._z
        for s in range(cs_[c], cs_[c + 1]):
            dz = abs(z_[s] - z)
            if dz <= best_dz:
                best, best_dz = s, dz
        return self._rect[best] if best >= 0 else -1

    def steady_rect(self, x: float, y: float, z: float) -> int:
        """The rectangle :meth:`locate` gives for every point within 1e-6 of a cell of
        (x, y, z) (the nudged end of any ray from or to it), or -2 when the point is too
        near a cell border for that to hold (then each ray locates its own end)."""
        fx = (x - self.org[0]) / self.cs
        fy = (y - self.org[1]) / self.cs
        fx -= math.floor(fx)
        fy -= math.floor(fy)
        if min(fx, fy, 1.0 - fx, 1.0 - fy) <= 5e-6:
            return -2
        return self.locate(x, y, z)


class GoalDistance:
    """Exact geodesic distance from any point to one fixed goal (PointNav's
    ``distance_to_goal``), cheap for a robot that moves a little between queries.

    Built once per goal: the goal's distance ``dG`` to every reflex corner (its legs
    plus the all-pairs table).  A query ranks the goal and the corners by the lower
    bound ``|p c| + dG[c]`` and walks lines of sight (one ray at a time, in the
    compiled :func:`navmesh._kernels.goal_query`) best-first until no remaining bound
    beats the best found; the previous answer plus a clear straight move since then
    bounds the search from above.  Corner points, the goal and the query point locate
    their rectangles once (:meth:`WalkIndex.steady_rect`), not once per ray.
    """

    def __init__(self, dom: Domain, wx: WalkIndex, graph: CornerGraph, goal: np.ndarray, arrays: tuple):
        self.dom, self.g = dom, graph
        self.wx = wx
        self.goal = np.asarray(goal, float)
        span = dom.locate(self.goal[None], 0.5)[0]
        self.island = int(dom.island[span]) if span >= 0 else -1
        dist = np.full(len(graph.xyz), np.inf)
        if self.island >= 0:
            idx = np.nonzero(graph.island == self.island)[0]
            c = graph.xyz[idx]
            idx, c = idx[tangent(graph.quad[idx], self.goal[:2] - c[:, :2])], c[tangent(graph.quad[idx], self.goal[:2] - c[:, :2])]
            if idx.size:
                vis, L = rays(dom, arrays, c, np.broadcast_to(self.goal, c.shape))
                legs = np.where(vis, L, np.inf)
                if vis.any():
                    dist = np.min(graph.dist[:, idx] + legs[None, :], axis=1)
                    dist[idx] = np.minimum(dist[idx], legs)
        self.cand = np.nonzero(np.isfinite(dist))[0]
        self.cxyz = graph.xyz[self.cand]
        self.cdist = dist[self.cand]
        self.cquad = graph.quad[self.cand]
        crect = [wx.steady_rect(*c) for c in self.cxyz.tolist()]
        # kernel inputs: corners (x, y, z, dG, quadrant sx, sy, steady rect), constants, last answer
        self._crn = np.ascontiguousarray(
            np.column_stack([self.cxyz, self.cdist, self.cquad[:, 0], self.cquad[:, 1], crect]).reshape(-1, 7),
            dtype=np.float64)
        g = self.goal.tolist()
        # pow's exponents ride in the array so they stay pow (Python's x ** 2, x ** 0.5)
        self._prm = np.array([wx.org[0], wx.org[1], wx.cs, 1e-6 * wx.cs, _TOL, 0.5, 2.0, TANGENT_SLACK, TANGENT_HAIR,
                              ON_CORNER, g[0], g[1], g[2], wx.steady_rect(*g), self.island, 0.5, wx.nx, wx.ny,
                              *wx.i_ends, *wx.f_ends], dtype=np.float64)
        if len(self._prm) != PRM_SIZE:  # the kernel's packing and this list must agree
            raise RuntimeError(f"goal_query parameters: {len(self._prm)} != {PRM_SIZE}")
        self._last = np.zeros(6)  # valid, x, y, z, distance, rect of the last finite answer
        self._args = (self._prm, self._last, self._crn, wx.I, wx.F)
        self._query = goal_query

    def __call__(self, p: np.ndarray) -> float:
        """The distance of ``p`` (3,) over the span ``Domain.locate`` finds it on (inf off it)."""
        q = np.array(p, dtype=np.float64).reshape(1, 3)
        return self._query(q, False, *self._args)

    def on_mesh(self, p: np.ndarray) -> float:
        """The distance of ``p`` (3,) put on the surface of its span; NaN (state
        untouched) where ``p`` is off the navmesh."""
        q = np.array(p, dtype=np.float64).reshape(1, 3)
        return self._query(q, True, *self._args)
