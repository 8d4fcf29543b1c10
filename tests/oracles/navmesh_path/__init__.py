"""``NavMesh.find_path`` as it was before the compiled path kernels (commit fe4be04),
kept as the oracle of its answers: the numpy ray walk over the rectangle index, the
corner visibility graph with all-pairs distances, and Detour's corridor + funnel
above ``MAX_VISIBILITY_CORNERS`` corners (or where the corner search finds nothing).

:class:`OldPaths` takes a live navmesh and rebuilds everything path finding needs
from its grid, spans and islands with the frozen copies in this package
(:mod:`oracles.navmesh_path.pathfind`, :mod:`oracles.navmesh_path.visibility`); only
the snap of the two ends (``NavMesh._snap``, a numba kernel that path finding does
not own) and locating points (``NavMesh._locate``) are the live navmesh's.
Not part of any installed package.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from oracles.navmesh_path import pathfind, visibility

MAX_VISIBILITY_CORNERS = 2500


class OldPaths:
    """The pre-kernel ``find_path`` over the data of the navmesh ``nm``."""

    def __init__(self, nm, max_corners: int = MAX_VISIBILITY_CORNERS):
        self.nm = nm
        self.grid = nm.grid
        self.spans = nm._spans
        self.island = nm._island
        self.max_corners = max_corners

    @cached_property
    def rects(self) -> pathfind.Rects:
        s = self.spans
        return pathfind.decompose(self.grid, s.col, s.z, s.links, 0.5 * self.nm.settings.cell_height)

    @cached_property
    def rect_index(self) -> visibility.RectIndex:
        return visibility.rect_index(self.grid, self.spans.col, self.rects)

    @cached_property
    def domain(self) -> visibility.Domain:
        return visibility.Domain(self.grid, self.spans, self.island, self.rects, self.rect_index, self.nm._locate)

    @cached_property
    def corner_graph(self) -> visibility.CornerGraph | None:
        return visibility.build_graph(self.domain, self.max_corners)

    def find_path(self, start, end) -> tuple[np.ndarray, float]:
        """(points (m, 3), geodesic distance) of the old ``find_path``; ((0, 3), inf) when unreachable."""
        a = np.asarray(start, dtype=np.float64).reshape(1, 3)
        b = np.asarray(end, dtype=np.float64).reshape(1, 3)
        none = (np.zeros((0, 3)), float("inf"))
        snapped, span = self.nm._snap(np.vstack([a, b]), 2.0)
        if (span < 0).any():
            return none
        sa, sb = int(span[0]), int(span[1])
        if self.island[sa] != self.island[sb]:
            return none
        pa, pb = snapped[0], snapped[1]
        rects = self.rects
        ra, rb = int(rects.rect[sa]), int(rects.rect[sb])
        if ra == rb:
            pts = np.vstack([pa, pb])
        else:
            pts = None
            graph = self.corner_graph
            if graph is not None:
                bound = visibility.upper_bound(graph, ra, rb, pa, pb) * (1 + 1e-6) + 1e-6
                best = visibility.shortest(self.domain, graph, pa, pb, bound)
                if best is not None:
                    pts = best[0]
            if pts is None:
                found = pathfind.corridor(rects, pa, pb, ra, rb)
                if found is None:
                    return none
                pts = self._pull(pa, pb, ra, found[0])
        return pts, float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())

    def _pull(self, pa: np.ndarray, pb: np.ndarray, ra: int, seq: list[int]) -> np.ndarray:
        por = self.rects.portals
        lefts, rights, crossing = [], [], []
        current = ra
        for p in seq:
            forward = current == por.rect_a[p]
            axis = por.axis[p]
            shrink = 1e-4 * self.grid.cell_size * np.sign(por.p1[p] - por.p0[p])
            shrink[2] = 0.0
            lo, hi = por.p0[p] + shrink, por.p1[p] - shrink
            if axis == 0:
                left, right = (hi, lo) if forward else (lo, hi)
            else:
                left, right = (lo, hi) if forward else (hi, lo)
            lefts.append(left)
            rights.append(right)
            crossing.append(p)
            current = por.rect_b[p] if forward else por.rect_a[p]
        corners = pathfind.funnel(pa, pb, lefts, rights)
        cross = np.asarray(crossing, dtype=np.int64)
        axis = por.axis[cross]
        other = 1 - axis
        line = por.p0[cross, axis]
        lo, hi = por.p0[cross, other], por.p1[cross, other]
        z0, z1 = por.p0[cross, 2], por.p1[cross, 2]
        pts = [corners[0][1]]
        for (i0, c0), (i1, c1) in zip(corners[:-1], corners[1:]):
            sel = np.arange(i0, i1 - 1)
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
