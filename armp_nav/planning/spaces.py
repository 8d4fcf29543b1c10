"""State spaces the RRT* planner runs in.

The planner sees only the small :class:`PlanningSpace` protocol, so it is tested on
an analytic 2D map (:class:`GridMap2D`) and runs unchanged on a baked navmesh
(:class:`NavMeshSpace`).  Every method is vectorised over the leading axis.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from armp_nav.errors import InvalidConfigError

__all__ = [
    "PlanningSpace",
    "GridMap2D",
    "NavMeshSpace",
    "three_wall_map",
    "segment_rectangle_distance",
]


@runtime_checkable
class PlanningSpace(Protocol):
    """What RRT* needs from a state space.

    ``dim`` is the ambient dimension of a state (2 for a planar map, 3 for navmesh
    points ``(x, y, z)`` in the world frame).  ``manifold_dim`` is the dimension of
    the free set itself (2 for a navmesh surface) and ``measure`` its area / volume;
    both enter the Karaman-Frazzoli near radius.  ``ambient`` is True when the free
    set is a full-dimensional subset of R^dim, so informed samples may be drawn in
    the ambient ellipsoid and filtered with :meth:`is_valid`.
    """

    dim: int
    manifold_dim: int
    measure: float
    ambient: bool
    bounds: np.ndarray  # (2, dim) float: min row, max row

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, dim)`` valid states drawn uniformly from the free set."""
        ...

    def segments_valid(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``(n,)`` bool: is the straight segment ``a[i] -> b[i]`` free?  ``a, b: (n, dim)``."""
        ...

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``(n,)`` float: the metric between ``a[i]`` and ``b[i]`` (euclidean)."""
        ...

    def same_component(self, a: np.ndarray, b: np.ndarray) -> bool:
        """False when ``a`` and ``b`` (each ``(dim,)``) lie on disconnected islands."""
        ...

    def is_valid(self, p: np.ndarray) -> np.ndarray:
        """``(n,)`` bool: are the states ``p: (n, dim)`` free?"""
        ...


def _euclid(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sqrt(np.sum((np.asarray(a, float) - np.asarray(b, float)) ** 2, axis=-1))


# ----------------------------------------------------------------------------- 2D map


def _point_rect_distance(p: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """``(n, k)`` euclidean distance from points ``p: (n, 2)`` to rectangles ``(k, 4)``."""
    dx = np.maximum(np.maximum(rects[None, :, 0] - p[:, None, 0], 0.0), p[:, None, 0] - rects[None, :, 2])
    dy = np.maximum(np.maximum(rects[None, :, 1] - p[:, None, 1], 0.0), p[:, None, 1] - rects[None, :, 3])
    return np.hypot(dx, dy)


def segment_rectangle_distance(a: np.ndarray, b: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """Exact distance from segments ``a[i] -> b[i]`` to axis-aligned rectangles.

    Parameters
    ----------
    a, b : (n, 2) float
        Segment end points.
    rects : (k, 4) float
        ``[xmin, ymin, xmax, ymax]`` per rectangle.

    Returns
    -------
    (n, k) float
        0 where the segment meets the rectangle.  Otherwise the minimum over the
        segment's end points to the rectangle and the rectangle's corners to the
        segment (the distance between two disjoint convex polygons is attained at
        a vertex of one of them).
    """
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    n, k = len(a), len(rects)
    if n == 0 or k == 0:
        return np.full((n, k), np.inf)
    d = b - a  # (n, 2)
    # Liang-Barsky slab clipping: does the segment meet the closed rectangle?
    t0 = np.zeros((n, k))
    t1 = np.ones((n, k))
    hit = np.ones((n, k), bool)
    for ax in (0, 1):
        lo = rects[None, :, ax] - a[:, None, ax]
        hi = rects[None, :, ax + 2] - a[:, None, ax]
        da = d[:, None, ax]
        par = np.abs(da) < 1e-15
        hit &= ~(par & ((lo > 0) | (hi < 0)))
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = np.where(par, -np.inf, lo / np.where(par, 1.0, da))
            tb = np.where(par, np.inf, hi / np.where(par, 1.0, da))
        t0 = np.maximum(t0, np.minimum(ta, tb))
        t1 = np.minimum(t1, np.maximum(ta, tb))
    hit &= t0 <= t1
    dist = np.minimum(_point_rect_distance(a, rects), _point_rect_distance(b, rects))
    corners = np.stack(
        [rects[:, [0, 1]], rects[:, [2, 1]], rects[:, [2, 3]], rects[:, [0, 3]]], axis=1
    )  # (k, 4, 2)
    dd = np.sum(d * d, axis=1)  # (n,)
    rel = corners[None, :, :, :] - a[:, None, None, :]  # (n, k, 4, 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.sum(rel * d[:, None, None, :], axis=-1) / dd[:, None, None]
    t = np.clip(np.nan_to_num(t, nan=0.0), 0.0, 1.0)
    closest = a[:, None, None, :] + t[..., None] * d[:, None, None, :]
    cd = np.sqrt(np.sum((corners[None] - closest) ** 2, axis=-1)).min(axis=-1)  # (n, k)
    dist = np.minimum(dist, cd)
    return np.where(hit, 0.0, dist)


@dataclass(frozen=True)
class GridMap2D:
    """A planar occupancy map of axis-aligned rectangles and a disc robot.

    A state ``(x, y)`` is valid when the disc of ``radius`` around it lies inside
    ``bounds`` and touches no rectangle; a segment is valid when the disc swept
    along it does (an exact test against the rectangles inflated by ``radius``).

    Parameters
    ----------
    bounds : (4,) float
        ``[xmin, ymin, xmax, ymax]`` of the map, metres.
    rectangles : (k, 4) float
        Obstacles, ``[xmin, ymin, xmax, ymax]`` each.
    radius : float
        Robot radius, metres, >= 0.
    """

    bounds_xy: tuple[float, float, float, float]
    rectangles: np.ndarray
    radius: float = 0.0
    dim: int = field(default=2, init=False)
    manifold_dim: int = field(default=2, init=False)
    ambient: bool = field(default=True, init=False)

    def __post_init__(self) -> None:
        b = np.asarray(self.bounds_xy, float).reshape(-1)
        if b.shape != (4,) or not np.all(np.isfinite(b)) or b[2] <= b[0] or b[3] <= b[1]:
            raise InvalidConfigError(f"bounds_xy must be [xmin, ymin, xmax, ymax] with max > min, got {self.bounds_xy!r}")
        r = np.asarray(self.rectangles, float).reshape(-1, 4) if np.size(self.rectangles) else np.zeros((0, 4))
        if not np.all(np.isfinite(r)) or np.any(r[:, 2] < r[:, 0]) or np.any(r[:, 3] < r[:, 1]):
            raise InvalidConfigError("rectangles must be finite (k, 4) [xmin, ymin, xmax, ymax] with max >= min")
        if not (np.isfinite(self.radius) and self.radius >= 0):
            raise InvalidConfigError(f"radius must be a finite number >= 0, got {self.radius!r}")
        r.setflags(write=False)
        object.__setattr__(self, "rectangles", r)
        object.__setattr__(self, "bounds_xy", tuple(float(v) for v in b))

    @property
    def bounds(self) -> np.ndarray:
        """``(2, 2)`` float: the box the robot centre may occupy (map shrunk by the radius)."""
        x0, y0, x1, y1 = self.bounds_xy
        r = self.radius
        return np.array([[x0 + r, y0 + r], [x1 - r, y1 - r]])

    @property
    def measure(self) -> float:
        """Area of the map box (an upper bound of the free area: a larger gamma is safe)."""
        lo, hi = self.bounds
        return float(np.prod(hi - lo))

    def is_valid(self, p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, float).reshape(-1, 2)
        lo, hi = self.bounds
        inside = np.all((p >= lo) & (p <= hi), axis=1) & np.all(np.isfinite(p), axis=1)
        if len(self.rectangles):
            inside &= np.all(_point_rect_distance(p, self.rectangles) >= self.radius, axis=1)
        return inside

    def segments_valid(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        a = np.asarray(a, float).reshape(-1, 2)
        b = np.asarray(b, float).reshape(-1, 2)
        lo, hi = self.bounds
        ok = np.all((a >= lo) & (a <= hi) & (b >= lo) & (b <= hi), axis=1)  # the box is convex
        if len(self.rectangles) and len(a):
            ok &= np.all(segment_rectangle_distance(a, b, self.rectangles) >= self.radius, axis=1)
        return ok

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return _euclid(a, b)

    def same_component(self, a: np.ndarray, b: np.ndarray) -> bool:
        # Connectivity of a rectangle map is not tracked; the maps used here are connected.
        return True

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Uniform valid states by rejection from the bounding box."""
        lo, hi = self.bounds
        out: list[np.ndarray] = []
        got = 0
        for _ in range(1000):
            if got >= n:
                break
            cand = lo + (hi - lo) * rng.random((max(2 * (n - got), 16), 2))
            cand = cand[self.is_valid(cand)]
            out.append(cand)
            got += len(cand)
        pts = np.concatenate(out) if out else np.zeros((0, 2))
        return pts[:n]


def three_wall_map(radius: float = 0.3) -> tuple[GridMap2D, np.ndarray, np.ndarray]:
    """The reference map of the benchmark: 20 x 12 m, three staggered 0.4 m walls.

    Walls at x = 5 (from the bottom edge up to y = 8), x = 10 (from the top edge
    down to y = 4) and x = 15 (bottom edge up to y = 8); start ``(0.5, 0.5)``,
    goal ``(19, 10)``.

    Returns
    -------
    (GridMap2D, start (2,), goal (2,))
    """
    walls = np.array(
        [
            [4.8, 0.0, 5.2, 8.0],
            [9.8, 4.0, 10.2, 12.0],
            [14.8, 0.0, 15.2, 8.0],
        ]
    )
    return GridMap2D((0.0, 0.0, 20.0, 12.0), walls, radius), np.array([0.5, 0.5]), np.array([19.0, 10.0])


# ----------------------------------------------------------------------------- navmesh


class NavMeshSpace:
    """A :class:`PlanningSpace` over a baked navmesh (habitat-sim ``PathFinder`` names, z-up).

    States are navigable points ``(x, y, z)`` in the world frame on any floor.  A
    straight segment is valid when ``try_step_no_sliding(a, b)`` reaches ``b``:
    within ``xy_tolerance`` in the horizontal plane and ``z_tolerance`` vertically
    (the vertical check stops a segment from "reaching" a point on the floor above).
    A ``navmesh.NavMesh`` answers through its exact fast path ``segments_navigable``.

    Parameters
    ----------
    navmesh
        Any object with ``is_navigable``, ``sample_points``, ``try_step_no_sliding``,
        ``get_island``, ``snap_point`` and ``bounds`` (``navmesh.NavMesh`` or a fake).
    xy_tolerance, z_tolerance : float
        Metres.
    """

    dim = 3
    manifold_dim = 2
    ambient = False
    # try_step_no_sliding walks sub-steps of half a cell, so one call costs about the
    # same for one segment as for thousands and grows with the longest one: big
    # batches, moderate steps (measured on two_story_house, benchmarks/rrt_bench.py).
    preferred_batch_size = 256
    preferred_max_step = 1.5

    def __init__(self, navmesh: Any, xy_tolerance: float = 1e-4, z_tolerance: float = 0.25) -> None:
        missing = [
            m
            for m in ("is_navigable", "sample_points", "try_step_no_sliding", "get_island", "bounds")
            if not hasattr(navmesh, m)
        ]
        if missing:
            raise InvalidConfigError(f"navmesh lacks {', '.join(missing)}; pass a navmesh.NavMesh")
        if not (xy_tolerance > 0 and z_tolerance > 0):
            raise InvalidConfigError("xy_tolerance and z_tolerance must be > 0")
        self.navmesh = navmesh
        self.xy_tolerance = float(xy_tolerance)
        self.z_tolerance = float(z_tolerance)
        self._measure: float | None = None

    @property
    def bounds(self) -> np.ndarray:
        return np.asarray(self.navmesh.bounds, float).reshape(2, 3)

    @property
    def measure(self) -> float:
        """Walkable area if the navmesh reports one, else the xy bounding-box area (an upper bound per floor)."""
        if self._measure is None:
            area = getattr(self.navmesh, "navigable_area", None)
            if area is None:
                area = getattr(self.navmesh, "area", None)
            if callable(area):
                area = area()
            if area is None or not np.isfinite(area) or area <= 0:
                lo, hi = self.bounds
                area = float(np.prod(hi[:2] - lo[:2]))
            self._measure = float(area)
        return self._measure

    def is_valid(self, p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, float).reshape(-1, 3)
        if len(p) == 0:
            return np.zeros(0, bool)
        finite = np.all(np.isfinite(p), axis=1)
        out = np.zeros(len(p), bool)
        if finite.any():
            out[finite] = np.asarray(self.navmesh.is_navigable(p[finite]), bool).reshape(-1)
        return out

    def segments_valid(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        a = np.asarray(a, float).reshape(-1, 3)
        b = np.asarray(b, float).reshape(-1, 3)
        if len(a) == 0:
            return np.zeros(0, bool)
        fast = getattr(self.navmesh, "segments_navigable", None)
        if fast is not None:  # navmesh.NavMesh: one link lookup per cell edge crossed
            return np.asarray(fast(a, b, max_y_delta=self.z_tolerance), bool).reshape(-1)
        end = np.asarray(self.navmesh.try_step_no_sliding(a, b), float).reshape(-1, 3)
        dxy = np.hypot(end[:, 0] - b[:, 0], end[:, 1] - b[:, 1])
        return (dxy <= self.xy_tolerance) & (np.abs(end[:, 2] - b[:, 2]) <= self.z_tolerance)

    def distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return _euclid(a, b)

    def same_component(self, a: np.ndarray, b: np.ndarray) -> bool:
        ia = int(np.asarray(self.navmesh.get_island(np.asarray(a, float))).reshape(-1)[0])
        ib = int(np.asarray(self.navmesh.get_island(np.asarray(b, float))).reshape(-1)[0])
        return ia >= 0 and ia == ib

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return np.asarray(self.navmesh.sample_points(int(n), rng), float).reshape(-1, 3)

    def project(self, p: np.ndarray) -> np.ndarray:
        """``(n, 3)``: the nearest navigable points (``snap_point``), or ``p`` if the navmesh has none."""
        snap = getattr(self.navmesh, "snap_point", None)
        if snap is None:
            return np.asarray(p, float)
        return np.asarray(snap(np.asarray(p, float)), float).reshape(-1, 3)
