"""Terrains for trajectory optimization: a plane plus steps along world x.

Height ``h(x, y) = a x + b y + sum_i rise_i * [x >= edge_i]``. Flat is no steps;
a slope sets ``a``/``b``; stairs are equal steps of ``rise`` (0.21 m, the shipped
house's) every ``run``; the jump box is a +0.2 step at ``x0`` and a -0.2 step at
``x0 + 0.4``. Stance feet are kept ``edge_margin`` from edges and on a level fixed
per stance phase; swing feet stay above a smoothed envelope whose steps are moved
outward by ``edge_pad`` so a foot clears edges instead of clipping corners.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from armp_nav.errors import InvalidConfigError

TERRAIN_KINDS = ("flat", "slope", "stairs_up", "stairs_down", "box")
STAIR_RISE = 0.21
STAIR_RUN = 0.30
BOX_HEIGHT = 0.2
BOX_DEPTH = 0.4


@dataclass(frozen=True)
class Terrain:
    """kind, plane slope (a, b), step edges (n,) world x and rises (n,) m."""

    kind: str
    slope: tuple[float, float] = (0.0, 0.0)
    edges: tuple[float, ...] = ()
    rises: tuple[float, ...] = ()
    forbidden: tuple[tuple[float, float], ...] = field(default=())  # x ranges with no stance

    def __post_init__(self) -> None:
        if self.kind not in TERRAIN_KINDS:
            raise InvalidConfigError(f"terrain kind must be one of {TERRAIN_KINDS}, got {self.kind!r}")
        if len(self.edges) != len(self.rises):
            raise InvalidConfigError("terrain edges and rises must have the same length")
        if any(np.diff(self.edges) <= 0):
            raise InvalidConfigError("terrain edges must be strictly increasing")

    @property
    def n_edges(self) -> int:
        return len(self.edges)

    def height(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) world xy -> (...,) exact terrain height."""
        xy = np.asarray(xy, dtype=float)
        h = self.slope[0] * xy[..., 0] + self.slope[1] * xy[..., 1]
        for e, r in zip(self.edges, self.rises):
            h = h + r * (xy[..., 0] >= e)
        return h

    def level_at(self, x: float) -> float:
        """Step level (height without the plane) of the segment containing x."""
        return float(sum(r for e, r in zip(self.edges, self.rises) if x >= e))

    def segment(self, x: float, margin: float) -> tuple[float, float, float]:
        """(lo, hi, level) of the stance zone nearest x, shrunk by ``margin`` from edges.

        Zones inside ``forbidden`` ranges are skipped (the box top is not stood on).
        """
        bounds = [-np.inf, *self.edges, np.inf]
        zones = []
        for lo, hi in zip(bounds[:-1], bounds[1:]):
            mid = 0.5 * (max(lo, -1e6) + min(hi, 1e6))
            if any(a <= mid <= b for a, b in self.forbidden):
                continue
            zl, zh = lo + margin, hi - margin
            if zh > zl:
                zones.append((zl, zh, self.level_at(lo if np.isfinite(lo) else -1e9)))
        best = min(zones, key=lambda z: 0.0 if z[0] <= x <= z[1] else min(abs(x - z[0]), abs(x - z[1])))
        return best

    def normal_frame(self) -> np.ndarray:
        """(3, 3) rows: surface normal n, tangent t1 (along x), tangent t2 (plane part)."""
        a, b = self.slope
        n = np.array([-a, -b, 1.0])
        n /= np.linalg.norm(n)
        t1 = np.array([1.0, 0.0, a])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        return np.stack([n, t1, t2])

    def padded_edges(self, pad: float) -> np.ndarray:
        """Edges moved outward (up-steps earlier, down-steps later) by ``pad``."""
        return np.array([e - pad * np.sign(r) for e, r in zip(self.edges, self.rises)], dtype=float)

    def envelope(self, xy: np.ndarray, pad: float, width: float) -> np.ndarray:
        """Smoothed, padded height (numpy twin of the casadi expression)."""
        xy = np.asarray(xy, dtype=float)
        h = self.slope[0] * xy[..., 0] + self.slope[1] * xy[..., 1]
        for e, r in zip(self.padded_edges(pad), self.rises):
            h = h + r * 0.5 * (1.0 + np.tanh((xy[..., 0] - e) / (2 * width)))
        return h


def make_terrain(kind: str, *, x0: float = 0.0, n_steps: int = 1, slope_deg: float = 0.0,
                 run: float = STAIR_RUN, rise: float = STAIR_RISE) -> Terrain:
    """Build a terrain of ``kind``; steps/box start at world x = ``x0``."""
    if kind == "flat":
        return Terrain("flat")
    if kind == "slope":
        if not -25.0 <= slope_deg <= 25.0:
            raise InvalidConfigError(f"slope_deg must be within [-25, 25], got {slope_deg}")
        return Terrain("slope", slope=(float(np.tan(np.radians(slope_deg))), 0.0))
    if kind in ("stairs_up", "stairs_down"):
        if n_steps < 1:
            raise InvalidConfigError(f"n_steps must be >= 1, got {n_steps}")
        sign = 1.0 if kind == "stairs_up" else -1.0
        edges = tuple(float(x0 + i * run) for i in range(n_steps))
        return Terrain(kind, edges=edges, rises=tuple(sign * rise for _ in edges))
    if kind == "box":
        return Terrain("box", edges=(float(x0), float(x0 + BOX_DEPTH)),
                       rises=(BOX_HEIGHT, -BOX_HEIGHT), forbidden=((x0, x0 + BOX_DEPTH),))
    raise InvalidConfigError(f"terrain kind must be one of {TERRAIN_KINDS}, got {kind!r}")
