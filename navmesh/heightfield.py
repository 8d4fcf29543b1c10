"""Recast-style multi-layer heightfield: voxelise triangles, keep walkable spans,
link neighbours, erode by the agent radius, split into islands.

The heightfield is a grid of columns of ``cell_size`` x ``cell_size`` in xy.  Each
column holds any number of *spans* (floors over floors, the space under a loft).
Pipeline (each step a vectorised numpy pass):

1. **Voxelise.**  Every triangle is sampled on a lattice finer than half a cell
   (Recast clips triangles against cells; sampling densely enough gives the same
   columns).  Samples are shifted 1e-5 m against the face normal and toward their
   triangle's centroid in xy, so a face or an edge lying exactly on a cell border
   lands on its solid's side.  Samples are binned into ``(column, z / cell_height)``
   voxels.  Only up-facing triangles (normal z >= cos(agent_max_slope)) make
   walkable tops, as in Recast: the "floor" inside a closed solid is its bottom
   face, which faces down.
2. **Spans.**  In each column, voxels separated by less than ``merge_gap`` merge into
   one solid span.  A span is *walkable* when its top is made by a triangle no
   steeper than ``agent_max_slope`` (within one ``cell_height``) and the next span
   above starts at least ``agent_height`` higher.
3. **Links.**  A span links to a span of each 4-neighbour column when the rise is
   ``<= agent_max_climb`` and the opening between them is ``>= agent_height`` tall
   (as ``rcBuildCompactHeightfield``).  Links are kept only when symmetric.
4. **Erode.**  Cell edges without a link are the walkable boundary (walls, drops,
   the grid border).  The distance from each span's cell centre to the nearest
   boundary edge is propagated along links (vector propagation of the nearest edge,
   8 neighbours), and spans closer than ``agent_radius`` are removed.
5. **Islands.**  Connected components over links; components smaller than
   ``region_min_size`` m^2 are dropped; the rest are numbered by area, largest first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from navmesh.settings import NavMeshSettings

#: triangles are sampled at most this many cells apart in xy, and this many cell heights apart in z
SAMPLE_SPACING = 0.7
SAMPLE_SPACING_Z = 2.0

#: direction index -> (dx, dy): 0 = +x, 1 = +y, 2 = -x, 3 = -y
DIRS = np.array([[1, 0], [0, 1], [-1, 0], [0, -1]], dtype=np.int64)
OPPOSITE = np.array([2, 3, 0, 1], dtype=np.int64)


@dataclass(frozen=True)
class Grid:
    """The xy grid of columns.  Column ``c = iy * nx + ix``; cell (ix, iy) covers
    ``[origin + (ix, iy) * cell_size, origin + (ix + 1, iy + 1) * cell_size)``."""

    origin: tuple[float, float]
    cell_size: float
    nx: int
    ny: int

    @property
    def ncols(self) -> int:
        return self.nx * self.ny

    def cell_of(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """xy (n, 2) world -> (ix, iy, inside) with inside False outside the grid."""
        q = (np.asarray(xy, dtype=np.float64) - np.asarray(self.origin)) / self.cell_size
        ix = np.floor(q[:, 0]).astype(np.int64)
        iy = np.floor(q[:, 1]).astype(np.int64)
        inside = (ix >= 0) & (ix < self.nx) & (iy >= 0) & (iy < self.ny)
        return ix, iy, inside

    def centers(self, col: np.ndarray) -> np.ndarray:
        """column ids (n,) -> cell centres (n, 2) world xy."""
        ix = col % self.nx
        iy = col // self.nx
        o = np.asarray(self.origin)
        return np.stack([o[0] + (ix + 0.5) * self.cell_size, o[1] + (iy + 0.5) * self.cell_size], axis=1)


@dataclass
class Spans:
    """Walkable spans, sorted by column then height.

    col : (S,) int64 column id;  z : (S,) float64 surface height, world;
    ceil : (S,) float64 bottom of the next solid above (inf if none);
    links : (S, 4) int64 neighbour span per direction (-1 none);
    col_start : (ncols + 1,) int64 CSR offsets of each column's spans.
    """

    col: np.ndarray
    z: np.ndarray
    ceil: np.ndarray
    links: np.ndarray
    col_start: np.ndarray


# --------------------------------------------------------------------------- voxelise


def _corners(tri: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each triangle's corners (A, B, C) (m, 3), A the vertex opposite the longest edge,
    B and C the next ones in the triangle's order."""
    e = np.stack(
        [
            np.linalg.norm(tri[:, 2] - tri[:, 1], axis=1),  # opposite vertex 0
            np.linalg.norm(tri[:, 0] - tri[:, 2], axis=1),  # opposite vertex 1
            np.linalg.norm(tri[:, 1] - tri[:, 0], axis=1),  # opposite vertex 2
        ],
        axis=1,
    )
    a_idx = np.argmax(e, axis=1)
    r = np.arange(len(tri))
    return tri[r, a_idx], tri[r, (a_idx + 1) % 3], tri[r, (a_idx + 2) % 3]


def sample_triangles(tri: np.ndarray, spacing: float, spacing_z: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Points covering each triangle with gaps no larger than ``spacing`` in xy and
    ``spacing_z`` in z (default: ``spacing``) between lattice neighbours.

    tri : (m, 3, 3) float world.  The lattice runs along the two edges meeting at the
    vertex opposite the longest edge, each subdivided on its own (so a long low wall
    is not sampled finely in height), plus samples on the third edge.
    Returns points (N, 3) and their triangle index (N,).
    """
    if spacing_z is None:
        spacing_z = spacing
    r = np.arange(len(tri))
    A, B, C = _corners(tri)
    u, v = B - A, C - A
    w = C - B
    k1, k2, kb = (k.astype(np.int64) for k in _edge_parts(tri, spacing, spacing_z))
    # parallelogram lattice, keep the half inside the triangle
    n_t = (k1 + 1) * (k2 + 1)
    owner = np.repeat(r, n_t)
    offs = np.concatenate([[0], np.cumsum(n_t)[:-1]])
    local = np.arange(int(n_t.sum())) - np.repeat(offs, n_t)
    k2r = np.repeat(k2 + 1, n_t)
    fi = (local // k2r) / np.repeat(k1, n_t)
    fj = (local % k2r) / np.repeat(k2, n_t)
    inside = fi + fj <= 1.0 + 1e-9
    owner, fi, fj = owner[inside], fi[inside], fj[inside]
    pts = A[owner] + fi[:, None] * u[owner] + fj[:, None] * v[owner]
    # the third edge B -> C
    nb = kb + 1
    owner_b = np.repeat(r, nb)
    offs_b = np.concatenate([[0], np.cumsum(nb)[:-1]])
    t = (np.arange(int(nb.sum())) - np.repeat(offs_b, nb)) / np.repeat(kb, nb)
    pts_b = B[owner_b] + t[:, None] * w[owner_b]
    return np.concatenate([pts, pts_b]), np.concatenate([owner, owner_b])


@dataclass(frozen=True)
class BakeSize:
    """A bake's size, estimated before anything large is allocated (floats: no overflow).

    columns : xy columns of the grid (nx * ny);  nx, ny : its extent in cells;
    layers : height bins (z extent / cell_height);  samples : points the voxeliser
    generates (the parallelogram lattice of every triangle, before halving, plus its third edge).
    """

    columns: float
    nx: float
    ny: float
    layers: float
    samples: float


def _edge_parts(tri: np.ndarray, spacing: float, spacing_z: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Subdivisions (k1, k2, kb) (m,) int64 of the lattice :func:`sample_triangles` lays on each triangle."""
    A, B, C = _corners(tri)
    u, v, w = B - A, C - A, C - B

    def parts(d: np.ndarray) -> np.ndarray:
        return np.maximum(np.linalg.norm(d[:, :2], axis=1) / spacing, np.abs(d[:, 2]) / spacing_z)

    return np.maximum(1, np.ceil(parts(u))), np.maximum(1, np.ceil(parts(v))), np.maximum(1, np.ceil(parts(w)))


def estimate(vertices: np.ndarray, faces: np.ndarray, s: NavMeshSettings) -> BakeSize:
    """:class:`BakeSize` of baking these triangles with ``s`` (O(triangles) work and memory)."""
    lo = vertices.min(axis=0)
    hi = vertices.max(axis=0)
    with np.errstate(over="ignore", invalid="ignore"):
        nx = float(np.ceil((hi[0] - lo[0]) / s.cell_size)) + 4.0
        ny = float(np.ceil((hi[1] - lo[1]) / s.cell_size)) + 4.0
        layers = float(np.ceil((hi[2] - lo[2]) / s.cell_height)) + 3.0
        k1, k2, kb = _edge_parts(vertices[faces], SAMPLE_SPACING * s.cell_size, SAMPLE_SPACING_Z * s.cell_height)
        samples = float(((k1 + 1) * (k2 + 1)).sum() + (kb + 1).sum())
    return BakeSize(nx * ny, nx, ny, layers, samples)


def _stable_order(key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(``argsort(key, kind="stable")``, ``key`` sorted) of non-negative int64 keys: one
    plain sort of ``key * n + index`` (unique values, so the order is the stable one;
    several times faster than the stable argsort), or the stable argsort when that
    product could overflow."""
    n = len(key)
    if n == 0 or int(key.max()) >= (np.iinfo(np.int64).max - n) // max(n, 1):
        order = np.argsort(key, kind="stable")
        return order, key[order]
    comb = key * n
    comb += np.arange(n, dtype=np.int64)
    comb.sort()
    key_sorted, order = np.divmod(comb, n)
    return order, key_sorted


def make_grid(vertices: np.ndarray, cell_size: float) -> Grid:
    lo = vertices[:, :2].min(axis=0)
    hi = vertices[:, :2].max(axis=0)
    origin = np.floor(lo / cell_size) * cell_size - cell_size
    n = np.ceil((hi - origin) / cell_size).astype(np.int64) + 2
    return Grid(origin=(float(origin[0]), float(origin[1])), cell_size=float(cell_size), nx=int(n[0]), ny=int(n[1]))


def voxel_spans(
    vertices: np.ndarray, faces: np.ndarray, grid: Grid, s: NavMeshSettings
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Solid spans of the scene.

    Returns (col (K,), bottom (K,), top (K,), walkable_top (K,)) sorted by column then
    height; ``walkable_top`` is the height of the walkable surface at the span's top,
    or NaN where the top is not walkable.  It is the plane of the top's triangle at
    the cell centre (exact on flat floors and planar ramps), kept within one cell's
    rise below the sampled maximum.
    """
    tri = vertices[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    walk_tri = normal[:, 2] >= np.cos(np.radians(s.agent_max_slope)) - 1e-9  # up-facing only, as Recast
    spacing = SAMPLE_SPACING * s.cell_size  # < one cell: every column a triangle crosses by a fair share gets a sample
    spacing_z = SAMPLE_SPACING_Z * s.cell_height  # vertical gaps below the merge gap keep a wall one solid span
    pts, owner = sample_triangles(tri, spacing, spacing_z)
    # nudge samples 1e-5 m into the solid (against the normal) and toward their
    # triangle's centroid, so edges lying on cell borders bin on the owning side
    to_c = tri.mean(axis=1)[owner, :2] - pts[:, :2]
    to_c /= np.maximum(np.linalg.norm(to_c, axis=1, keepdims=True), 1e-12)
    xy = pts[:, :2] - 1e-5 * normal[owner, :2] + 1e-5 * to_c
    ix, iy, inside = grid.cell_of(xy)
    pts, owner, ix, iy = pts[inside], owner[inside], ix[inside], iy[inside]
    z = pts[:, 2]
    z0 = z.min() - s.cell_height
    iz = np.floor((z - z0) / s.cell_height).astype(np.int64)
    nz = int(iz.max()) + 2
    col = iy * grid.nx + ix
    key = col * nz + iz
    order, key = _stable_order(key)
    z, owner = z[order], owner[order]
    walk = walk_tri[owner]
    starts = np.concatenate([[0], np.nonzero(np.diff(key))[0] + 1])
    vkey = key[starts]
    vzmax = np.maximum.reduceat(z, starts)
    vzmin = np.minimum.reduceat(z, starts)
    zw = np.where(walk, z, -np.inf)
    vzwalk = np.maximum.reduceat(zw, starts)
    vcol = vkey // nz
    viz = vkey % nz
    gap_vox = int(np.ceil(max(spacing, spacing_z) / s.cell_height)) + 1
    new_span = np.ones(len(vkey), dtype=bool)
    new_span[1:] = (vcol[1:] != vcol[:-1]) | (viz[1:] - viz[:-1] > gap_vox)
    sstart = np.nonzero(new_span)[0]
    scol = vcol[sstart]
    sbottom = np.minimum.reduceat(vzmin, sstart)
    stop = np.maximum.reduceat(vzmax, sstart)
    swalk = np.maximum.reduceat(vzwalk, sstart)
    walkable = np.isfinite(swalk) & (stop - swalk <= s.cell_height + 1e-9)
    # the surface height at the cell centre: the plane of the triangle that made the
    # span's walkable top (sampled maxima are biased by up to a cell's rise on ramps)
    vox_of_sample = np.repeat(np.arange(len(starts)), np.diff(np.concatenate([starts, [len(key)]])))
    span_of_vox = np.repeat(np.arange(len(sstart)), np.diff(np.concatenate([sstart, [len(vkey)]])))
    span_of_sample = span_of_vox[vox_of_sample]
    hit = np.nonzero(walk & (zw == swalk[span_of_sample]))[0]
    top_tri = np.full(len(sstart), -1, dtype=np.int64)
    top_tri[span_of_sample[hit[::-1]]] = owner[hit[::-1]]
    sel = np.nonzero(walkable & (top_tri >= 0))[0]
    c = grid.centers(scol[sel])
    t = top_tri[sel]
    n = normal[t]
    p0 = tri[t, 0]
    zc = p0[:, 2] - (n[:, 0] * (c[:, 0] - p0[:, 0]) + n[:, 1] * (c[:, 1] - p0[:, 1])) / n[:, 2]
    rise = s.cell_size * np.tan(np.radians(s.agent_max_slope))
    height = swalk.copy()
    height[sel] = np.clip(zc, swalk[sel] - rise, swalk[sel])
    walk_top = np.where(walkable, height, np.nan)
    return scol, sbottom, stop, walk_top


# --------------------------------------------------------------------------- spans & links


def walkable_spans(
    scol: np.ndarray, sbottom: np.ndarray, stop: np.ndarray, walk_top: np.ndarray, grid: Grid, s: NavMeshSettings
) -> Spans:
    """Keep spans with a walkable top and ``agent_height`` of clearance; link them."""
    nxt_same = np.zeros(len(scol), dtype=bool)
    nxt_same[:-1] = scol[1:] == scol[:-1]
    ceil = np.full(len(scol), np.inf)
    ceil[:-1] = np.where(nxt_same[:-1], sbottom[1:], np.inf)
    keep = np.isfinite(walk_top) & (ceil - walk_top >= s.agent_height)
    col = scol[keep]
    z = walk_top[keep]
    ceil = ceil[keep]
    col_start = np.searchsorted(col, np.arange(grid.ncols + 1)).astype(np.int64)
    links = link_spans(col, z, ceil, col_start, grid, s.agent_max_climb, s.agent_height)
    return Spans(col=col, z=z, ceil=ceil, links=links, col_start=col_start)


def link_spans(
    col: np.ndarray,
    z: np.ndarray,
    ceil: np.ndarray,
    col_start: np.ndarray,
    grid: Grid,
    max_climb: float,
    agent_height: float,
) -> np.ndarray:
    """(S, 4) neighbour span per direction, -1 where none qualifies; symmetric."""
    n = len(col)
    links = np.full((n, 4), -1, dtype=np.int64)
    if n == 0:
        return links
    ix = col % grid.nx
    iy = col // grid.nx
    counts = np.diff(col_start)
    max_per_col = int(counts.max())
    for d, (dx, dy) in enumerate(DIRS):
        jx, jy = ix + dx, iy + dy
        ok = (jx >= 0) & (jx < grid.nx) & (jy >= 0) & (jy < grid.ny)
        ncol = np.where(ok, jy * grid.nx + jx, 0)
        base = col_start[ncol]
        cnt = np.where(ok, counts[ncol], 0)
        best = np.full(n, -1, dtype=np.int64)
        best_dz = np.full(n, np.inf)
        for j in range(max_per_col):
            has = j < cnt
            cand = np.where(has, base + j, 0)
            dz = np.abs(z[cand] - z)
            opening = np.minimum(ceil[cand], ceil) - np.maximum(z[cand], z)
            good = has & (dz <= max_climb + 1e-9) & (opening >= agent_height - 1e-9) & (dz < best_dz)
            best = np.where(good, cand, best)
            best_dz = np.where(good, dz, best_dz)
        links[:, d] = best
    # keep symmetric links only
    for d in range(4):
        nb = links[:, d]
        has = nb >= 0
        back = np.full(n, -1, dtype=np.int64)
        back[has] = links[nb[has], OPPOSITE[d]]
        links[:, d] = np.where(has & (back == np.arange(n)), nb, -1)
    return links


def diagonal_neighbours(links: np.ndarray) -> np.ndarray:
    """(S, 4) diagonal neighbour for (+x+y, -x+y, -x-y, +x-y), reached through either
    orthogonal neighbour (both must be linked for the diagonal to count), -1 none."""
    n = len(links)
    out = np.full((n, 4), -1, dtype=np.int64)
    pairs = [(0, 1), (2, 1), (2, 3), (0, 3)]
    for k, (a, b) in enumerate(pairs):
        na = links[:, a]
        nb = links[:, b]
        via_a = np.where(na >= 0, links[np.maximum(na, 0), b], -1)
        via_b = np.where(nb >= 0, links[np.maximum(nb, 0), a], -1)
        out[:, k] = np.where((via_a >= 0) & (via_a == via_b), via_a, -1)
    return out


# --------------------------------------------------------------------------- erosion


def boundary_edges(spans: Spans, grid: Grid, keep: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cell edges of spans that have no link (restricted to ``keep`` spans, whose links
    to spans outside ``keep`` also count as missing).

    Returns (span index (E,), segment start (E, 2), segment end (E, 2)) world xy.
    """
    links = spans.links
    if keep is not None:
        links = np.where((links >= 0) & keep[np.maximum(links, 0)], links, -1)
        links = np.where(keep[:, None], links, 0)  # spans outside keep have no edges
    miss_s, miss_d = np.nonzero(links < 0)
    c = grid.centers(spans.col[miss_s])
    h = 0.5 * grid.cell_size
    d = DIRS[miss_d].astype(np.float64)
    perp = np.stack([-d[:, 1], d[:, 0]], axis=1)
    mid = c + h * d
    return miss_s, mid - h * perp, mid + h * perp


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0.0, 1.0)
    q = a + t[:, None] * ab
    return np.linalg.norm(p - q, axis=1)


def boundary_distance(spans: Spans, grid: Grid, max_distance: float) -> np.ndarray:
    """Distance (S,) from each span's cell centre to the nearest boundary edge.

    Vector propagation (each span keeps its nearest boundary segment and offers it to
    its 8 neighbours) pushed from a frontier of spans that just improved, so only the
    band within ``max_distance`` (+ 1.5 cells) of the boundary is visited; spans
    beyond it keep inf.
    """
    n = len(spans.col)
    edge_span, ea, eb = boundary_edges(spans, grid)
    best = np.full(n, -1, dtype=np.int64)
    best[edge_span[::-1]] = np.arange(len(edge_span))[::-1]  # each boundary span's first edge
    centers = grid.centers(spans.col)
    dist = np.full(n, np.inf)
    frontier = np.nonzero(best >= 0)[0]
    dist[frontier] = 0.5 * grid.cell_size
    nbrs = np.concatenate([spans.links, diagonal_neighbours(spans.links)], axis=1)
    limit = max_distance + 1.5 * grid.cell_size
    while frontier.size:
        improved = []
        for k in range(nbrs.shape[1]):
            nb = nbrs[frontier, k]
            ok = nb >= 0
            src = frontier[ok]
            nb = nb[ok]  # distinct for one direction: links are one-to-one
            seg = best[src]
            dd = _point_segment_distance(centers[nb], ea[seg], eb[seg])
            better = dd < dist[nb] - 1e-12
            nb, dd, seg = nb[better], dd[better], seg[better]
            dist[nb] = dd
            best[nb] = seg
            improved.append(nb[dd <= limit])
        frontier = np.unique(np.concatenate(improved)) if improved else np.zeros(0, dtype=np.int64)
    return dist


# --------------------------------------------------------------------------- islands


def subset(spans: Spans, keep: np.ndarray, grid: Grid) -> Spans:
    """Spans restricted to ``keep`` (S,) bool, links remapped (links leaving the set dropped)."""
    new_index = np.full(len(keep) + 1, -1, dtype=np.int64)
    new_index[:-1][keep] = np.arange(int(keep.sum()))
    links = spans.links[keep]
    links = np.where(links >= 0, new_index[links], -1)
    col = spans.col[keep]
    return Spans(
        col=col,
        z=spans.z[keep],
        ceil=spans.ceil[keep],
        links=links,
        col_start=np.searchsorted(col, np.arange(grid.ncols + 1)).astype(np.int64),
    )


def islands(spans: Spans) -> tuple[int, np.ndarray]:
    """(count, label (S,)) of the link graph's connected components."""
    n = len(spans.col)
    src, d = np.nonzero(spans.links >= 0)
    dst = spans.links[src, d]
    graph = coo_matrix((np.ones(len(src), dtype=np.int8), (src, dst)), shape=(n, n)).tocsr()
    return connected_components(graph, directed=False)


def build(vertices: np.ndarray, faces: np.ndarray, s: NavMeshSettings) -> tuple[Grid, Spans, np.ndarray, int]:
    """Run the whole pipeline.  Returns (grid, navigable spans, island (S,), walkable count).

    Islands are numbered by area, largest first; ties broken by lowest span index.
    """
    grid = make_grid(vertices, s.cell_size)
    scol, sbottom, stop, walk_top = voxel_spans(vertices, faces, grid, s)
    walk = walkable_spans(scol, sbottom, stop, walk_top, grid, s)
    n_walk = len(walk.col)
    if n_walk == 0:
        return grid, walk, np.zeros(0, dtype=np.int64), 0
    if s.agent_radius > 0:
        dist = boundary_distance(walk, grid, s.agent_radius)
        keep = dist >= s.agent_radius - 1e-9
        nav = subset(walk, keep, grid)
    else:
        nav = walk
    if len(nav.col) == 0:
        return grid, nav, np.zeros(0, dtype=np.int64), n_walk
    count, label = islands(nav)
    area = np.bincount(label, minlength=count) * s.cell_size**2
    big = area >= s.region_min_size - 1e-12
    keep = big[label]
    if not keep.all():
        nav = subset(nav, keep, grid)
        label = label[keep]
    if len(nav.col) == 0:
        return grid, nav, np.zeros(0, dtype=np.int64), n_walk
    kept, first_idx = np.unique(label, return_index=True)
    sizes = np.bincount(label)[kept]
    order = np.lexsort((first_idx, -sizes))
    remap = np.full(label.max() + 1, -1, dtype=np.int64)
    remap[kept[order]] = np.arange(len(kept))
    return grid, nav, remap[label], n_walk
