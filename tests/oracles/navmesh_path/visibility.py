"""Frozen copy of ``navmesh/visibility.py`` (commit fe4be04) up to the compiled one-ray
walk: the numpy ray walk, corner graph and shortest-path query that ``find_path``
used before the compiled path kernels, kept as the oracle of its answers."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from navmesh.heightfield import Grid, Spans, diagonal_neighbours
from oracles.navmesh_path.pathfind import Rects, rect_bounds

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


def walk(ix: RectIndex, grid: Grid, ra: np.ndarray, rb: np.ndarray, a: np.ndarray, b: np.ndarray, record: bool = False):
    """Walk segments a -> b (n, 3) from rectangle ``ra`` and see whether they end in ``rb``.

    Returns (visible (n,) bool, length (n,) m along the surface, crossings) where
    crossings, when ``record``, is ``(ray (k,), point (k, 3))``: every portal crossing,
    in walking order within each ray.
    """
    n = len(ra)
    org = np.asarray(grid.origin)
    a2 = a[:, :2]
    d = b[:, :2] - a2
    cur = ra.astype(np.int64).copy()
    t = np.zeros(n)
    prev = a.copy()
    length = np.zeros(n)
    visible = np.zeros(n, dtype=bool)
    rec_ray: list[np.ndarray] = []
    rec_pt: list[np.ndarray] = []
    movx, movy = d[:, 0] != 0, d[:, 1] != 0
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(d != 0, 1.0 / d, 0.0)
    colx = np.where(d[:, 0] > 0, 1, 0)  # which box bound each ray meets in x (x1 or x0), y (y1 or y0)
    coly = np.where(d[:, 1] > 0, 3, 2)
    sidex = np.where(d[:, 0] > 0, 0, 2)
    sidey = np.where(d[:, 1] > 0, 1, 3)
    active = np.nonzero(cur >= 0)[0]
    for _ in range(4 * len(ix.box) + 8):
        if active.size == 0:
            break
        r = cur[active]
        tx = np.where(movx[active], (ix.box[r, colx[active]] - a2[active, 0]) * inv[active, 0], np.inf)
        ty = np.where(movy[active], (ix.box[r, coly[active]] - a2[active, 1]) * inv[active, 1], np.inf)
        texit = np.minimum(tx, ty)
        done = texit >= 1.0
        if done.any():
            i = active[done]
            visible[i[cur[i] == rb[i]]] = True
            q = b[i] - prev[i]
            length[i] += np.sqrt(np.einsum("ij,ij->i", q, q))
            go = ~done
            active, r, tx, ty, texit = active[go], r[go], tx[go], ty[go], texit[go]
            if active.size == 0:
                break
        i = active
        texit = np.maximum(texit, t[i])
        xside = tx <= ty
        e = a2[i] + texit[:, None] * d[i]
        eo = e - org
        nb, z = _lookup(ix, r, np.where(xside, sidex[i], sidey[i]), np.where(xside, eo[:, 1], eo[:, 0]))
        # an exit exactly through a corner: the other side's portal may be the way on
        tie = (nb < 0) & (np.abs(tx - ty) < 1e-12)
        if tie.any():
            nb2, z2 = _lookup(ix, r, np.where(xside, sidey[i], sidex[i]), np.where(xside, eo[:, 0], eo[:, 1]))
            use = tie & (nb2 >= 0)
            nb = np.where(use, nb2, nb)
            z = np.where(use, z2, z)
        keep = nb >= 0
        j = i[keep]
        pt = np.empty((len(j), 3))
        pt[:, :2] = e[keep]
        pt[:, 2] = z[keep]
        q = pt - prev[j]
        length[j] += np.sqrt(np.einsum("ij,ij->i", q, q))
        prev[j] = pt
        t[j] = texit[keep]
        cur[j] = nb[keep]
        if record:
            rec_ray.append(j)
            rec_pt.append(pt)
        active = j
    if not record:
        return visible, length, None
    if rec_ray:
        ray, pts = np.concatenate(rec_ray), np.concatenate(rec_pt)
        order = np.argsort(ray, kind="stable")  # iterations are in walking order
        return visible, length, (ray[order], pts[order])
    return visible, length, (np.zeros(0, dtype=np.int64), np.zeros((0, 3)))


def _lookup(ix: RectIndex, rect: np.ndarray, side: np.ndarray, along: np.ndarray):
    """Portal of ``rect`` on ``side`` containing ``along``: (neighbour rect or -1, height)."""
    if len(ix.key) == 0:
        return np.full(len(rect), -1), np.zeros(len(rect))
    group = rect * 4 + side
    pos = np.searchsorted(ix.key, group * ix.stride + along + _TOL, side="right") - 1
    pos[pos < 0] = 0
    lo = ix.lo[pos]
    inside = (ix.group[pos] == group) & (lo - _TOL <= along) & (along <= ix.hi[pos] + _TOL)
    z0 = ix.z0[pos]
    z = z0 + (along - lo) * ix.dz[pos]
    return np.where(inside, ix.nb[pos], -1), z


@dataclass
class CornerGraph:
    xyz: np.ndarray  # (C, 3) corner points on their surface
    quad: np.ndarray  # (C, 2) obstacle quadrant signs (sx, sy)
    island: np.ndarray  # (C,)
    dist: np.ndarray  # (C, C) geodesic distances over the graph (inf where none)
    pred: np.ndarray  # (C, C) predecessors
    rect_start: np.ndarray  # (R + 1,) CSR offsets: corners on each rectangle's boundary
    rect_corner: np.ndarray  # corner ids
    edge_id: dict  # (i, j) with i < j -> edge index
    edge_start: np.ndarray  # (E + 1,) CSR offsets into edge_pts
    edge_pts: np.ndarray  # (K, 3) portal crossings of each edge walked from i to j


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


def build_graph(dom: Domain, max_corners: int, batch: int = 20000) -> CornerGraph | None:
    """The corner visibility graph and its all-pairs distances; None above ``max_corners``."""
    s = dom.spans
    xyz, quad, isl = corners(dom.grid, s.col, s.z, s.links, dom.island)
    C = len(xyz)
    if C > max_corners:
        return None
    ix = dom.index
    eps = 1e-6 * dom.grid.cell_size
    ii, jj = np.triu_indices(C, k=1)
    same = isl[ii] == isl[jj]
    ii, jj = ii[same], jj[same]
    u = xyz[jj, :2] - xyz[ii, :2]
    ok = tangent(quad[ii], u) & tangent(quad[jj], u) & (np.abs(u).sum(axis=1) > 0)
    ii, jj = ii[ok], jj[ok]
    src, dst, w, counts, pts = [], [], [], [], []
    for k in range(0, len(ii), batch):
        a, b = xyz[ii[k : k + batch]], xyz[jj[k : k + batch]]
        a2, b2 = nudged(a, b, eps)
        ra, rb = locate_rect(dom, a2), locate_rect(dom, b2)
        vis, length, (ray, cpts) = walk(ix, dom.grid, ra, rb, a2, b2, record=True)
        vis &= (ra >= 0) & (rb >= 0)
        src.append(ii[k : k + batch][vis])
        dst.append(jj[k : k + batch][vis])
        w.append(length[vis] + 2 * eps)
        keep = vis[ray]
        counts.append(np.bincount(ray[keep], minlength=len(a))[vis])
        pts.append(cpts[keep])
    src = np.concatenate(src) if src else np.zeros(0, dtype=np.int64)
    dst = np.concatenate(dst) if dst else np.zeros(0, dtype=np.int64)
    w = np.concatenate(w) if w else np.zeros(0)
    edge_start = np.concatenate([[0], np.cumsum(np.concatenate(counts))]) if counts else np.zeros(1, dtype=np.int64)
    edge_pts = np.concatenate(pts) if pts else np.zeros((0, 3))
    edge_id = {(int(i), int(j)): e for e, (i, j) in enumerate(zip(src.tolist(), dst.tolist()))}
    g = coo_matrix((np.maximum(w, 1e-12), (src, dst)), shape=(C, C)).tocsr()
    dist, pred = dijkstra(g, directed=False, return_predecessors=True)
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
    return CornerGraph(xyz, quad, isl, dist, pred, rs, rc, edge_id, edge_start.astype(np.int64), edge_pts)


def upper_bound(g: CornerGraph, ra: int, rb: int, a: np.ndarray, b: np.ndarray) -> float:
    """Length of the best path a -> corner of a's rectangle -> graph -> corner of b's
    rectangle -> b (each end leg lies in one convex rectangle, so it is clear)."""
    ca = g.rect_corner[g.rect_start[ra] : g.rect_start[ra + 1]]
    cb = g.rect_corner[g.rect_start[rb] : g.rect_start[rb + 1]]
    if ca.size == 0 or cb.size == 0:
        return np.inf
    la = np.linalg.norm(g.xyz[ca] - a, axis=1)
    lb = np.linalg.norm(g.xyz[cb] - b, axis=1)
    return float((la[:, None] + g.dist[np.ix_(ca, cb)] + lb[None, :]).min())


def shortest(dom: Domain, g: CornerGraph, a: np.ndarray, b: np.ndarray, bound: float = np.inf):
    """Corner sequence of the shortest a -> b path (no longer than ``bound``), or None.

    Returns (path points (m, 3) with every portal crossing, length); the straight
    segment and every start and goal leg are walked in one batch, and the corner to
    corner pieces come from the crossings stored with the graph.
    """
    ix = dom.index
    eps = 1e-6 * dom.grid.cell_size
    isl = dom.island[dom.locate(a[None], 0.5)[0]]
    da = np.linalg.norm(g.xyz[:, :2] - a[:2], axis=1)
    db = np.linalg.norm(g.xyz[:, :2] - b[:2], axis=1)
    cand = np.nonzero((g.island == isl) & (da + db <= bound + 1e-9))[0]
    c = g.xyz[cand]
    # an end that sits on a corner (a robot that walked to a path's bend) leaves it in any
    # direction: the degenerate direction to it says nothing about tangency
    on_a = np.linalg.norm(c - a, axis=1) < ON_CORNER
    on_b = np.linalg.norm(c - b, axis=1) < ON_CORNER
    tan_a = tangent(g.quad[cand], c[:, :2] - a[:2]) | on_a
    tan_b = tangent(g.quad[cand], b[:2] - c[:, :2]) | on_b
    ka, kb = cand[tan_a], cand[tan_b]
    starts = np.vstack([a[None], np.broadcast_to(a, (len(ka), 3)), g.xyz[kb]])
    ends = np.vstack([b[None], g.xyz[ka], np.broadcast_to(b, (len(kb), 3))])
    s2, e2 = nudged(starts, ends, eps)
    r1, r2 = locate_rect(dom, s2), locate_rect(dom, e2)
    vis, L, (ray, cpts) = walk(ix, dom.grid, r1, r2, s2, e2, record=True)
    vis &= (r1 >= 0) & (r2 >= 0)
    on = np.concatenate([[False], on_a[tan_a], on_b[tan_b]])
    if on.any():  # the hair between an end and its corner is clear
        vis |= on
        L = np.where(on, np.linalg.norm(ends - starts, axis=1), L)
        ray_keep = ~on[ray]
        ray, cpts = ray[ray_keep], cpts[ray_keep]
    starts_of = np.searchsorted(ray, np.arange(len(r1) + 1))

    def leg(k: int) -> np.ndarray:
        return cpts[starts_of[k] : starts_of[k + 1]]

    if vis[0]:
        return np.vstack([a[None], leg(0), b[None]]), float(L[0])
    va, vb = vis[1 : 1 + len(ka)], vis[1 + len(ka) :]
    ia, ib = ka[va], kb[vb]
    if ia.size == 0 or ib.size == 0:
        return None
    dA, dB = L[1 : 1 + len(ka)][va], L[1 + len(ka) :][vb]
    total = dA[:, None] + g.dist[np.ix_(ia, ib)] + dB[None, :]
    k = np.unravel_index(np.argmin(total), total.shape)
    best = float(total[k])
    if not np.isfinite(best) or best > bound + 1e-9:
        return None
    i, j = int(ia[k[0]]), int(ib[k[1]])
    seq = [j]
    while seq[-1] != i:
        p = int(g.pred[i, seq[-1]])
        if p < 0:
            return None
        seq.append(p)
    seq = seq[::-1]
    out = [a[None], leg(1 + int(np.nonzero(ka == i)[0][0]))]
    for u, v in zip(seq[:-1], seq[1:]):
        out.append(g.xyz[u][None])
        e = g.edge_id[(min(u, v), max(u, v))]
        piece = g.edge_pts[g.edge_start[e] : g.edge_start[e + 1]]
        out.append(piece if u < v else piece[::-1])
    out += [g.xyz[j][None], leg(1 + len(ka) + int(np.nonzero(kb == j)[0][0])), b[None]]
    return np.vstack(out), best
