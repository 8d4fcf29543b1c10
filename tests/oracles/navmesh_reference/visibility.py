"""The pre-numba one-ray distance query (``ScalarIndex`` walks in plain floats, and the
``GoalDistance`` built on it), kept as the oracle of the compiled ``navmesh._kernels.goal_query``.
The numpy ray walk it builds its goal legs with is the frozen copy in
:mod:`oracles.navmesh_path.visibility` (what ``navmesh.visibility`` had then)."""

from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np

from navmesh.visibility import CornerGraph, RectIndex
from oracles.navmesh_path.visibility import (
    _TOL, ON_CORNER, TANGENT_HAIR, TANGENT_SLACK, locate_rect, nudged, tangent, walk,
)

__all__ = ["ScalarIndex", "GoalDistance"]


# --------------------------------------------------------------------------- one ray, plain floats


class ScalarIndex:
    """The rectangle index as Python lists, for walking one ray without numpy's
    per-call cost (what a per-step distance query needs)."""

    def __init__(self, nm):
        ix: RectIndex = nm._rect_index
        self.box = ix.box.tolist()
        self.org = (float(nm.grid.origin[0]), float(nm.grid.origin[1]))
        self.side: dict[int, tuple[list, list, list, list, list]] = {}
        for g in np.unique(ix.group).tolist():
            m = ix.group == g
            self.side[g] = (ix.lo[m].tolist(), ix.hi[m].tolist(), ix.nb[m].tolist(), ix.z0[m].tolist(), ix.dz[m].tolist())
        s = nm._spans
        self.col_start = s.col_start
        self.z = s.z
        self.rect = nm._rects.rect
        self.cs = float(nm.grid.cell_size)
        self.nx, self.ny = nm.grid.nx, nm.grid.ny
        # plain-list copies for the per-ray hot path
        self._col_start = s.col_start.tolist()
        self._z = s.z.tolist()
        self._rect = nm._rects.rect.tolist()
        self._island = nm._island.tolist()
        self._eps = 1e-6 * self.cs
        self._iters = 4 * len(self.box) + 8

    def locate(self, x: float, y: float, z: float) -> int:
        """Rectangle of the cell under (x, y) whose surface is nearest z within 0.5 m, -1 none."""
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

    def span_of(self, x: float, y: float, z: float, max_dz: float = 0.5) -> int:
        """Span under (x, y) whose surface is nearest z within ``max_dz``, -1 none: one
        point of ``NavMesh._locate`` (same rule: the first of equally near spans)."""
        qx = math.floor((x - self.org[0]) / self.cs)
        qy = math.floor((y - self.org[1]) / self.cs)
        if not (0 <= qx < self.nx and 0 <= qy < self.ny):
            return -1
        c = qy * self.nx + qx
        best, best_dz = -1, math.inf
        z_ = self._z
        for s in range(self._col_start[c], self._col_start[c + 1]):
            dz = abs(z_[s] - z)
            if dz <= max_dz and dz < best_dz:
                best, best_dz = s, dz
        return best

    def steady_rect(self, x: float, y: float, z: float) -> int | None:
        """The rectangle :meth:`locate` gives for every point within 1e-6 of a cell of
        (x, y, z) (the nudged end of any ray from or to it), or None when the point is too
        near a cell border for that to hold (then each ray locates its own end)."""
        fx = (x - self.org[0]) / self.cs
        fy = (y - self.org[1]) / self.cs
        fx -= math.floor(fx)
        fy -= math.floor(fy)
        if min(fx, fy, 1.0 - fx, 1.0 - fy) <= 5e-6:
            return None
        return self.locate(x, y, z)

    def walk(self, a, b, ra: int | None = None, rb: int | None = None) -> float:
        """Surface length of the straight segment a -> b (3,) if it stays on the navmesh
        (ends nudged 1e-6 of a cell inward, as :func:`walk`), else inf.  ``ra`` / ``rb``:
        the rectangles of the nudged ends when the caller knows them (:meth:`steady_rect`)."""
        a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
        b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
        eps = self._eps
        dx, dy = b0 - a0, b1 - a1
        L = (dx * dx + dy * dy) ** 0.5
        if L < 1e-12:
            return abs(b2 - a2)  # = hypot(0, dz)
        ux, uy = dx / L, dy / L
        ax, ay = a0 + eps * ux, a1 + eps * uy
        bx, by = b0 - eps * ux, b1 - eps * uy
        r = self.locate(ax, ay, a2) if ra is None else ra
        if r < 0:
            return math.inf
        if rb is None:
            rb = self.locate(bx, by, b2)
        if rb < 0:
            return math.inf
        dx, dy = bx - ax, by - ay
        movx, movy = dx != 0, dy != 0
        inv_x = 1.0 / dx if movx else 0.0
        inv_y = 1.0 / dy if movy else 0.0
        bcol_x = 1 if dx > 0 else 0
        bcol_y = 3 if dy > 0 else 2
        side_x = 0 if dx > 0 else 2
        side_y = 1 if dy > 0 else 3
        px, py, pz = a0, a1, a2
        length, t = 0.0, 0.0
        ox, oy = self.org
        box, sides, inf = self.box, self.side, math.inf
        for _ in range(self._iters):
            bx_ = box[r]
            tx = (bx_[bcol_x] - ax) * inv_x if movx else inf
            ty = (bx_[bcol_y] - ay) * inv_y if movy else inf
            te = tx if tx <= ty else ty
            if te >= 1.0:
                if r != rb:
                    return inf
                return length + ((b0 - px) ** 2 + (b1 - py) ** 2 + (b2 - pz) ** 2) ** 0.5
            if te < t:
                te = t
            ex, ey = ax + te * dx, ay + te * dy
            if tx <= ty:
                side, along = side_x, ey - oy
            else:
                side, along = side_y, ex - ox
            nb = -1
            entry = sides.get(r * 4 + side)
            if entry is not None:
                lo = entry[0]
                k = bisect_right(lo, along + _TOL) - 1
                if k >= 0 and not along > entry[1][k] + _TOL:
                    nb, z = entry[2][k], entry[3][k] + (along - lo[k]) * entry[4][k]
            if nb < 0 and abs(tx - ty) < 1e-12:
                nb, z = self._lookup(r, side_y if tx <= ty else side_x, (ex - ox) if tx <= ty else (ey - oy))
            if nb < 0:
                return inf
            length += ((ex - px) ** 2 + (ey - py) ** 2 + (z - pz) ** 2) ** 0.5
            px, py, pz, t, r = ex, ey, z, te, nb
        return inf

    def _lookup(self, rect: int, side: int, along: float) -> tuple[int, float]:
        entry = self.side.get(rect * 4 + side)
        if entry is None:
            return -1, 0.0
        lo, hi, nb, z0, dz = entry
        k = bisect_right(lo, along + _TOL) - 1
        if k < 0 or along > hi[k] + _TOL:
            return -1, 0.0
        return nb[k], z0[k] + (along - lo[k]) * dz[k]


class GoalDistance:
    """Exact geodesic distance from any point to one fixed goal (PointNav's
    ``distance_to_goal``), cheap for a robot that moves a little between queries.

    Built once per goal: the goal's distance ``dG`` to every reflex corner (its legs
    plus the all-pairs table).  A query ranks the goal and the corners by the lower
    bound ``|p c| + dG[c]`` and walks lines of sight (one ray at a time, plain
    floats) best-first until no remaining bound beats the best found; the previous
    answer plus a clear straight move since then bounds the search from above.
    Corner points, the goal and the query point locate their rectangles once
    (:meth:`ScalarIndex.steady_rect`), not once per ray.
    """

    def __init__(self, nm, graph: CornerGraph, goal: np.ndarray):
        self.nm, self.g = nm, graph
        self.sx = nm._scalar_index
        self.goal = np.asarray(goal, float)
        span = nm._locate(self.goal[None], 0.5)[0]
        self.island = int(nm._island[span]) if span >= 0 else -1
        dist = np.full(len(graph.xyz), np.inf)
        if self.island >= 0:
            idx = np.nonzero(graph.island == self.island)[0]
            c = graph.xyz[idx]
            idx, c = idx[tangent(graph.quad[idx], self.goal[:2] - c[:, :2])], c[tangent(graph.quad[idx], self.goal[:2] - c[:, :2])]
            if idx.size:
                eps = 1e-6 * nm.grid.cell_size
                s2, e2 = nudged(c, np.broadcast_to(self.goal, c.shape).copy(), eps)
                r1, r2 = locate_rect(nm._domain, s2), locate_rect(nm._domain, e2)
                vis, L, _ = walk(nm._rect_index, nm.grid, r1, r2, s2, e2)
                vis &= (r1 >= 0) & (r2 >= 0)
                legs = np.where(vis, L, np.inf)
                if vis.any():
                    dist = np.min(graph.dist[:, idx] + legs[None, :], axis=1)
                    dist[idx] = np.minimum(dist[idx], legs)
        self.cand = np.nonzero(np.isfinite(dist))[0]
        self.cxyz = graph.xyz[self.cand]
        self.cdist = dist[self.cand]
        self.cquad = graph.quad[self.cand]
        # per-query constants as plain floats / lists
        self._cxy = np.ascontiguousarray(self.cxyz[:, :2])
        self._qxy = self.cquad[:, 0] * self.cquad[:, 1]
        self._qx, self._qy = self.cquad[:, 0].copy(), self.cquad[:, 1].copy()
        self._cpts = self.cxyz.tolist()
        self._cd = self.cdist.tolist()
        self._crect = [self.sx.steady_rect(*c) for c in self._cpts]
        self._goal = self.goal.tolist()
        self._grect = self.sx.steady_rect(*self._goal)
        self._last: tuple[tuple, float, int | None] | None = None

    def __call__(self, p: np.ndarray) -> float:
        p = np.asarray(p, float)
        x, y, z = float(p[0]), float(p[1]), float(p[2])
        return self.query(x, y, z, self.sx.span_of(x, y, z))

    def query(self, x: float, y: float, z: float, span: int) -> float:
        """The distance of (x, y, z), which lies over ``span`` (``NavMesh._locate``'s answer
        for it, -1 none)."""
        sx = self.sx
        if span < 0 or self.island < 0 or sx._island[span] != self.island:
            self._last = None
            return math.inf
        p = (x, y, z)
        rp = sx.steady_rect(x, y, z)
        best = math.inf
        last = self._last
        if last is not None:
            q, dq, rq = last
            best = dq + sx.walk(q, p, rq, rp)  # a clear straight move from a point of known distance
        d = self._cxy - np.array((x, y))
        d2 = (d * d).sum(1)
        lb = np.sqrt(d2) + self.cdist
        # corners that could beat ``best`` and may be the path's first bend (tangent there)
        ok = (self._qx * d[:, 0]) * (self._qy * d[:, 1]) <= TANGENT_SLACK * d2 + TANGENT_HAIR * np.sqrt(d2) + 1e-15
        if best < math.inf:
            ok &= lb < best - 1e-12
        ks = np.nonzero(ok)[0]
        order = ks[np.argsort(lb[ks], kind="stable")].tolist()
        lbl = lb.tolist()
        goal = self._goal
        # the same walks in the same order as ever (the goal, then corners by bound),
        # so the same answer to the last bit
        if float(np.hypot(goal[0] - x, goal[1] - y)) < best:
            v = sx.walk(p, goal, rp, self._grect)
            if v < best:
                best = v
        cpts, cd, crect = self._cpts, self._cd, self._crect
        on = np.nonzero(d2 < ON_CORNER * ON_CORNER)[0]
        for k in on.tolist():  # standing on a corner (a robot at a path's bend): its distance, plus the hair
            c = cpts[k]
            v = math.sqrt(d2[k] + (c[2] - z) ** 2)
            if v < ON_CORNER:
                v += cd[k]
                if v < best:
                    best = v
        for k in order:
            if lbl[k] >= best - 1e-12:
                break
            v = sx.walk(p, cpts[k], rp, crect[k]) + cd[k]
            if v < best:
                best = v
        self._last = (p, best, rp) if best < math.inf else None
        return best
