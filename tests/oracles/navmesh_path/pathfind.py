"""Frozen copy of ``navmesh/pathfind.py`` (commit fe4be04): the rectangle decomposition,
portal graph, corridor and funnel as ``find_path`` used them before the compiled path
kernels, kept as the oracle of its answers.

Shortest paths over the navmesh, the Detour way: a polygon corridor, then string pulling.

Polygons.  The navigable spans are cut into axis-aligned rectangles: maximal runs
along +x (spans joined by links), merged with the run above when it has the same
extent and every span links up into it.  A rectangle is convex in xy and holds one
span per column, so a straight xy segment inside it stays on the surface.

Corridor.  Portals are the shared edges of neighbouring rectangles.  A graph has a
node at both ends and the middle of every portal and an edge between every two
nodes of one rectangle (3D length).  Dijkstra from the start (joined to its
rectangle's nodes) to the goal (joined likewise) gives a rectangle corridor whose
bends lie where shortest paths bend, at portal ends (obstacle corners).

Rectangles hold no rise larger than half a ``cell_height`` between neighbours, so a
staircase is cut at every riser (and a steep ramp into strips).

String pulling.  The simple stupid funnel algorithm (Mononen) pulls the path tight
through the corridor's portals in xy.  Points where the taut path crosses portals
are added with the portal's height (the mean of the two cells: half-way up a
riser), so the length follows stairs and ramps:
``geodesic_distance`` is the sum of the 3D segment lengths of ``points``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from navmesh.heightfield import Grid


@dataclass
class Portals:
    """Shared edges between rectangles.

    rect_a, rect_b : (P,) rectangle on the low / high side; axis : (P,) 0 = edge at
    constant x, 1 = constant y; p0, p1 : (P, 3) end points (low, high along the edge)
    with surface heights; z_a, z_b : (P, 2) heights at the two ends on each side.
    """

    rect_a: np.ndarray
    rect_b: np.ndarray
    axis: np.ndarray
    p0: np.ndarray
    p1: np.ndarray


@dataclass
class PathGraph:
    """The corridor-search graph over portal nodes (see module docstring)."""

    node_xyz: np.ndarray  # (V, 3)
    node_portal: np.ndarray  # (V,)
    rect_nodes: list  # rect id -> (k,) node ids
    indptr: np.ndarray
    indices: np.ndarray
    data: np.ndarray


@dataclass
class Rects:
    rect: np.ndarray  # (S,) rectangle of each span
    count: int
    portals: Portals
    graph: PathGraph = field(repr=False)


def _pointer_jump(ptr: np.ndarray) -> np.ndarray:
    ptr = ptr.copy()
    while True:
        nxt = ptr[ptr]
        if np.array_equal(nxt, ptr):
            return ptr
        ptr = nxt


def rectangles(grid: Grid, col: np.ndarray, links: np.ndarray) -> np.ndarray:
    """Rectangle id (S,) of each span: +x runs merged with equal-extent runs above."""
    n = len(col)
    idx = np.arange(n)
    ix = col % grid.nx
    left = links[:, 2]
    head = _pointer_jump(np.where(left >= 0, left, idx))
    x1 = np.full(n, -1, dtype=np.int64)
    np.maximum.at(x1, head, ix)
    is_head = head == idx
    runs = np.nonzero(is_head)[0]
    up = links[:, 1]
    up_head = np.where(up >= 0, head[np.maximum(up, 0)], -1)
    cand_up = np.full(n, -1, dtype=np.int64)
    cand_up[runs] = up_head[runs]
    member_ok = (up >= 0) & (up_head == cand_up[head])
    bad_count = np.bincount(head[~member_ok], minlength=n)
    ok_run = is_head & (bad_count == 0) & (cand_up >= 0)
    cu = np.maximum(cand_up, 0)
    ok_run &= (ix[cu] == ix) & (x1[cu] == x1)
    down = idx.copy()  # run -> the run below that merges into it
    down[cu[ok_run]] = np.nonzero(ok_run)[0]
    chain = _pointer_jump(down)
    _, rect = np.unique(chain[head], return_inverse=True)
    return rect.astype(np.int64)


def rect_bounds(grid: Grid, col: np.ndarray, rect: np.ndarray, count: int) -> np.ndarray:
    """(count, 4) world box ``x0, x1, y0, y1`` of each rectangle of cells."""
    ix = col % grid.nx
    iy = col // grid.nx
    lo = np.full((count, 2), np.iinfo(np.int64).max)
    hi = np.full((count, 2), -1)
    np.minimum.at(lo, rect, np.column_stack([ix, iy]))
    np.maximum.at(hi, rect, np.column_stack([ix, iy]))
    cs = grid.cell_size
    ox, oy = grid.origin
    return np.column_stack([ox + lo[:, 0] * cs, ox + (hi[:, 0] + 1) * cs, oy + lo[:, 1] * cs, oy + (hi[:, 1] + 1) * cs])


def level_links(z: np.ndarray, links: np.ndarray, tol: float) -> np.ndarray:
    """Links whose rise is at most ``tol`` (others -1): rectangles cut at steps."""
    nb = np.maximum(links, 0)
    return np.where((links >= 0) & (np.abs(z[nb] - z[:, None]) <= tol), links, -1)


def decompose(grid: Grid, col: np.ndarray, z: np.ndarray, links: np.ndarray, level_tol: float) -> Rects:
    """Cut spans into rectangles (no rise above ``level_tol`` inside one, so stairs are
    cut at every riser) and build the portal graph."""
    rect = rectangles(grid, col, level_links(z, links, level_tol))
    count = int(rect.max()) + 1 if len(rect) else 0
    ix = col % grid.nx
    iy = col // grid.nx
    portals = _portals(grid, col, z, links, rect, ix, iy)
    graph = _graph(portals, count)
    return Rects(rect=rect, count=count, portals=portals, graph=graph)


def _portals(grid: Grid, col, z, links, rect, ix, iy) -> Portals:
    cs = grid.cell_size
    ox, oy = grid.origin
    out = {k: [] for k in ("ra", "rb", "axis", "p0", "p1")}
    for d, axis in ((0, 0), (1, 1)):
        nb = links[:, d]
        s = np.nonzero((nb >= 0) & (rect[np.maximum(nb, 0)] != rect))[0]
        if len(s) == 0:
            continue
        t = nb[s]
        ra, rb = rect[s], rect[t]
        line = (ix[s] + 1) if axis == 0 else (iy[s] + 1)
        along = iy[s] if axis == 0 else ix[s]
        order = np.lexsort((along, line, rb, ra))
        s, t, ra, rb, line, along = s[order], t[order], ra[order], rb[order], line[order], along[order]
        brk = np.ones(len(s), dtype=bool)
        brk[1:] = (ra[1:] != ra[:-1]) | (rb[1:] != rb[:-1]) | (line[1:] != line[:-1]) | (along[1:] != along[:-1] + 1)
        starts = np.nonzero(brk)[0]
        ends = np.concatenate([starts[1:], [len(s)]]) - 1
        zmid = 0.5 * (z[s] + z[t])
        lo_along = along[starts]
        hi_along = along[ends] + 1
        fixed = line[starts]
        if axis == 0:
            x = ox + fixed * cs
            p0 = np.stack([x, oy + lo_along * cs, zmid[starts]], axis=1)
            p1 = np.stack([x, oy + hi_along * cs, zmid[ends]], axis=1)
        else:
            y = oy + fixed * cs
            p0 = np.stack([ox + lo_along * cs, y, zmid[starts]], axis=1)
            p1 = np.stack([ox + hi_along * cs, y, zmid[ends]], axis=1)
        out["ra"].append(ra[starts])
        out["rb"].append(rb[starts])
        out["axis"].append(np.full(len(starts), axis))
        out["p0"].append(p0)
        out["p1"].append(p1)
    if not out["ra"]:
        e = np.zeros(0, dtype=np.int64)
        return Portals(e, e, e, np.zeros((0, 3)), np.zeros((0, 3)))
    return Portals(
        rect_a=np.concatenate(out["ra"]),
        rect_b=np.concatenate(out["rb"]),
        axis=np.concatenate(out["axis"]),
        p0=np.concatenate(out["p0"]),
        p1=np.concatenate(out["p1"]),
    )


def _graph(portals: Portals, nrects: int, midpoints: bool = True) -> PathGraph:
    P = len(portals.rect_a)
    ends = [portals.p0, 0.5 * (portals.p0 + portals.p1), portals.p1] if midpoints else [portals.p0, portals.p1]
    node_xyz = np.concatenate(ends) if P else np.zeros((0, 3))
    node_portal = np.tile(np.arange(P), len(ends))
    node_ids = np.arange(len(ends) * P)
    memb_rect = np.concatenate([portals.rect_a[node_portal], portals.rect_b[node_portal]])
    memb_node = np.concatenate([node_ids, node_ids])
    order = np.argsort(memb_rect, kind="stable")
    memb_rect, memb_node = memb_rect[order], memb_node[order]
    bounds = np.searchsorted(memb_rect, np.arange(nrects + 1))
    rect_nodes = [memb_node[bounds[r] : bounds[r + 1]] for r in range(nrects)]
    src, dst = [], []
    for nodes in rect_nodes:
        k = len(nodes)
        if k < 2:
            continue
        a, b = np.meshgrid(nodes, nodes, indexing="ij")
        m = a != b
        src.append(a[m])
        dst.append(b[m])
    V = len(node_xyz)
    if src:
        src_a = np.concatenate(src)
        dst_a = np.concatenate(dst)
        w = np.linalg.norm(node_xyz[src_a] - node_xyz[dst_a], axis=1) + 1e-9
        mat = csr_matrix((w, (src_a, dst_a)), shape=(V, V))
        mat.sum_duplicates()
    else:
        mat = csr_matrix((V, V))
    return PathGraph(
        node_xyz=node_xyz,
        node_portal=node_portal,
        rect_nodes=rect_nodes,
        indptr=mat.indptr.astype(np.int64),
        indices=mat.indices.astype(np.int64),
        data=mat.data,
    )


def _triarea2(a, b, c) -> float:
    ax, ay = b[0] - a[0], b[1] - a[1]
    bx, by = c[0] - a[0], c[1] - a[1]
    return bx * ay - ax * by


def funnel(start: np.ndarray, goal: np.ndarray, lefts: list, rights: list) -> list[tuple[int, np.ndarray]]:
    """Simple stupid funnel algorithm (Mononen) over portals in xy.

    start, goal : (3,) points; lefts, rights : portal end points (3,) as seen when
    walking through.  Returns the taut path's corners as ``(index, point)`` with the
    index into ``[start] + portals + [goal]`` where the corner lies (0 = start,
    ``len(lefts) + 1`` = goal).
    """
    pl = [start] + lefts + [goal]
    pr = [start] + rights + [goal]
    path = [(0, start)]
    apex, left, right = start, pl[0], pr[0]
    apex_i = left_i = right_i = 0
    i = 1
    npts = len(pl)
    while i < npts:
        l, r = pl[i], pr[i]
        corner = None  # (index, point) where the funnel closes, if it does at portal i
        if _triarea2(apex, right, r) <= 0.0:
            if _same(apex, right) or _triarea2(apex, left, r) > 0.0:
                right, right_i = r, i
            else:
                corner = (left_i, left)
        if corner is None and _triarea2(apex, left, l) >= 0.0:
            if _same(apex, left) or _triarea2(apex, right, l) < 0.0:
                left, left_i = l, i
            else:
                corner = (right_i, right)
        if corner is None:
            i += 1
            continue
        # the corner becomes the new apex; the funnel restarts from the portal after it
        path.append(corner)
        apex_i, apex = corner
        left = right = apex
        left_i = right_i = apex_i
        i = apex_i + 1
    if not _same(path[-1][1], goal):
        path.append((npts - 1, goal))
    return path


def _same(a, b) -> bool:
    return abs(a[0] - b[0]) < 1e-9 and abs(a[1] - b[1]) < 1e-9


def corridor(rects: Rects, start: np.ndarray, goal: np.ndarray, ra: int, rb: int) -> tuple[list[int], float] | None:
    """Portal sequence (indices, with the side of travel) from rectangle ``ra`` to ``rb``.

    Returns (list of portal ids in travel order, graph cost) or None when unreachable.
    """
    g = rects.graph
    V = len(g.node_xyz)
    na = g.rect_nodes[ra]
    nb = g.rect_nodes[rb]
    if len(na) == 0 or len(nb) == 0:
        return None
    wa = np.linalg.norm(g.node_xyz[na] - start, axis=1) + 1e-9
    indptr = np.concatenate([g.indptr, [g.indptr[-1] + len(na)]])
    indices = np.concatenate([g.indices, na])
    data = np.concatenate([g.data, wa])
    mat = csr_matrix((data, indices, indptr), shape=(V + 1, V + 1))
    dist, pred = dijkstra(mat, directed=True, indices=V, return_predecessors=True)
    total = dist[nb] + np.linalg.norm(g.node_xyz[nb] - goal, axis=1)
    k = int(np.argmin(total))
    if not np.isfinite(total[k]):
        return None
    nodes = [int(nb[k])]
    while True:
        p = int(pred[nodes[-1]])
        if p < 0 or p == V:
            break
        nodes.append(p)
    nodes.reverse()
    pa, pb = rects.portals.rect_a, rects.portals.rect_b
    seq: list[int] = []
    current = ra
    portal_of = g.node_portal
    for i, node in enumerate(nodes):
        p = int(portal_of[node])
        if current not in (pa[p], pb[p]):
            continue
        other = int(pb[p]) if current == pa[p] else int(pa[p])
        if i + 1 < len(nodes):
            q = int(portal_of[nodes[i + 1]])
            common = {int(pa[p]), int(pb[p])} & {int(pa[q]), int(pb[q])}
            nxt = current if current in common else (min(common) if common else current)
        else:
            nxt = rb
        if nxt == other:
            seq.append(p)
            current = other
    return seq, float(total[k])
