"""Staircases in a stair room's local frame, and the frame that puts them in the world.

A stair room's local frame (:class:`Frame`): ``u`` along the corridor from the room's
start wall, ``v`` away from the corridor, both from the walls' inner faces, ``z`` from
the lower floor's surface; ``Wu`` x ``Dv`` is the room's clear size.  Every flight lies
against the far wall (``v = Dv``); a straight flight climbs along +u, an L turns onto -v
(toward the corridor) after a square landing in the far corner, a U (switchback) turns
back onto -u beside the first flight, past a landing the width of both flights.

Steps are counted as risers: ``n`` risers of exactly ``riser`` m reach the storey height
``n * riser``; tread ``i`` (1..n) is at height ``i * riser``, tread ``n`` is flush with the
upper floor, and on L and U stairs one tread is the landing.  Everything under a tread is
solid.  An *open* stairwell has railings (0.9 m balustrades beside every open side of a
flight and around the opening above); a *walled* one has walls from the lower floor to the
upper ceiling beside the flights.  Each design returns boxes (stairs, railings, walls),
the opening to cut from the upper slab, where the doorways of the room may go on each of
the two floors, and the exact ground truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

#: clear floor before the first riser (m): a doorway up to 1.2 m wide fits beside it
BOTTOM_CLEARANCE = 1.5
#: clear floor past the top of a straight flight (m)
TOP_CLEARANCE = 1.5
#: clear floor (m) an L stair's second flight leaves between its top and the corridor wall
ARRIVAL_CLEARANCE = 1.2
RAIL_HEIGHT = 0.9
RAIL_THICKNESS = 0.05
STAIR_WALL_THICKNESS = 0.1
#: the wall between a U stair's two flights (m)
NEWEL_GAP = 0.1


@dataclass(frozen=True)
class Frame:
    """Local (u, v) -> world (x, y): ``x = ox + sx * u``, ``y = oy + sy * v`` (sx, sy = +-1);
    ``z0`` the lower floor's height."""

    ox: float
    oy: float
    sx: int
    sy: int
    z0: float = 0.0

    def point(self, u: float, v: float) -> tuple[float, float]:
        return (self.ox + self.sx * u, self.oy + self.sy * v)

    def rect(self, r) -> tuple[float, float, float, float]:
        """(u0, v0, u1, v1) -> world (xmin, ymin, xmax, ymax)."""
        x0, y0 = self.point(r[0], r[1])
        x1, y1 = self.point(r[2], r[3])
        return (min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1))

    def direction(self, du: float, dv: float) -> tuple[float, float]:
        return (float(self.sx * du), float(self.sy * dv))

    def box(self, lo, hi) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """Local (u, v, z) corners -> world (lo, hi), z offset by ``z0``."""
        x0, y0, x1, y1 = self.rect((lo[0], lo[1], hi[0], hi[1]))
        return (x0, y0, self.z0 + lo[2]), (x1, y1, self.z0 + hi[2])


@dataclass
class StairDesign:
    """A staircase in local coordinates (module docstring).  Rects are (u0, v0, u1, v1)."""

    kind: str
    stairwell: str
    risers: int
    riser: float
    tread: float
    width: float
    width_u: float  # the room's clear width Wu the design needs
    pieces: list = field(default_factory=list)  # (suffix, kind, (u, v, z) lo, (u, v, z) hi)
    treads: list = field(default_factory=list)  # {"index", "rect", "z", "landing"}
    flights: list = field(default_factory=list)  # {"direction" (du, dv), "treads": [indices]}
    hole: list = field(default_factory=list)  # rects cut from the upper slab
    footprint: list = field(default_factory=list)  # polygon (u, v), counter-clockwise in local
    lower_door: tuple = (0.0, 0.0)  # u interval the lower floor's doorway must lie in
    upper_door: tuple = (0.0, 0.0)  # ... the upper floor's
    bottom: tuple = (0.0, 0.0)  # (u, v) in front of the first riser
    top: tuple = (0.0, 0.0)  # (u, v) past the last riser, on the upper floor


def min_depth(kind: str, width: float, tread: float, stairwell: str) -> float:
    """The least clear room depth ``Dv`` (m) a stair of this kind needs."""
    bt = _bt(stairwell)
    if kind == "straight":
        return width + 2 * bt + 1.0
    if kind == "L":
        return width + 2 * tread + ARRIVAL_CLEARANCE
    if kind == "U":
        return 2 * width + NEWEL_GAP + 2 * bt + 0.1
    raise ValueError(f"unknown stair kind {kind!r}")


def _bt(stairwell: str) -> float:
    return RAIL_THICKNESS if stairwell == "open" else STAIR_WALL_THICKNESS


def design(kind: str, stairwell: str, risers: int, riser: float, tread: float, width: float, depth: float,
           storey: float, slab: float, a: float = BOTTOM_CLEARANCE) -> StairDesign:
    """A staircase of ``risers`` x ``riser`` m (``storey = risers * riser``) in a room of clear
    depth ``depth``, its first riser ``a`` m from the room's start wall.  ``slab``: the slabs'
    thickness (walled stairwells reach the upper ceiling, ``2 * storey - slab``)."""
    if depth < min_depth(kind, width, tread, stairwell) - 1e-9:
        raise ValueError(f"{kind} stair of width {width} needs a room depth of {min_depth(kind, width, tread, stairwell)}")
    d = StairDesign(kind, stairwell, int(risers), float(riser), float(tread), float(width), 0.0)
    {"straight": _straight, "L": _l_stair, "U": _u_stair}[kind](d, depth, storey, slab, a)
    return d


def _z(i: int, r: float) -> float:
    return round(i * r, 6)


def _tread(d: StairDesign, i: int, rect, landing: bool = False) -> None:
    z = _z(i, d.riser)
    d.treads.append({"index": i, "rect": rect, "z": z, "landing": landing})
    d.pieces.append((f"step_{i}", "stairs", (rect[0], rect[1], 0.0), (rect[2], rect[3], z)))


def _side(d: StairDesign, name: str, rect, i_lo: int, i_hi: int, storey: float, slab: float, per_step) -> None:
    """The barrier in band ``rect`` beside treads ``i_lo..i_hi``: balusters (one per tread,
    ``per_step(i)`` its u-v rect, from the tread below to 0.9 m above) or one wall from the
    lower floor to the upper ceiling."""
    if d.stairwell == "walled":
        d.pieces.append((f"{name}_wall", "wall", (rect[0], rect[1], 0.0), (rect[2], rect[3], 2 * storey - slab)))
        return
    for i in range(i_lo, i_hi + 1):
        r = per_step(i)
        d.pieces.append((f"{name}_rail_{i}", "railing", (r[0], r[1], _z(i - 1, d.riser)),
                         (r[2], r[3], _z(i, d.riser) + RAIL_HEIGHT)))


def _upper(d: StairDesign, name: str, rect, storey: float, slab: float, walled_too: bool = True) -> None:
    """A barrier on the upper floor beside the opening (railing, or wall to the ceiling)."""
    if d.stairwell == "walled" and not walled_too:
        return
    top = 2 * storey - slab if d.stairwell == "walled" else storey + RAIL_HEIGHT
    kind = "wall" if d.stairwell == "walled" else "railing"
    d.pieces.append((f"{name}_upper", kind, (rect[0], rect[1], storey), (rect[2], rect[3], top)))


def _straight(d: StairDesign, D: float, H: float, slab: float, a: float) -> None:
    n, t, w, bt = d.risers, d.tread, d.width, _bt(d.stairwell)
    end = a + n * t
    d.width_u = end + TOP_CLEARANCE
    for i in range(1, n + 1):
        _tread(d, i, (a + (i - 1) * t, D - w, a + i * t, D))
    d.flights.append({"direction": (1.0, 0.0), "treads": list(range(1, n + 1))})
    _side(d, "side", (a, D - w - bt, end, D - w), 1, n, H, slab,
          lambda i: (a + (i - 1) * t, D - w - bt, a + i * t, D - w))
    d.hole = [(a, D - w - bt, end, D)]
    _upper(d, "bottom_edge", (a - bt, D - w - bt, a, D), H, slab)
    _upper(d, "side_edge", (a - bt, D - w - 2 * bt, end, D - w - bt), H, slab, walled_too=False)
    d.footprint = [(a, D - w), (end, D - w), (end, D), (a, D)]
    d.lower_door = (0.15, a - 0.15)
    d.upper_door = (end + 0.15, d.width_u - 0.15)
    d.bottom = (a - 0.6, D - w / 2)
    d.top = (end + 0.6, D - w / 2)


def _l_stair(d: StairDesign, D: float, H: float, slab: float, a: float) -> None:
    n, t, w, bt = d.risers, d.tread, d.width, _bt(d.stairwell)
    cap = int(math.floor((D - w - ARRIVAL_CLEARANCE) / t + 1e-9))
    n2 = max(2, min(cap, n // 2))
    n1 = n - n2
    uL = a + (n1 - 1) * t
    d.width_u = uL + w
    for i in range(1, n1):
        _tread(d, i, (a + (i - 1) * t, D - w, a + i * t, D))
    _tread(d, n1, (uL, D - w, uL + w, D), landing=True)
    for j in range(1, n2 + 1):
        _tread(d, n1 + j, (uL, D - w - j * t, uL + w, D - w - (j - 1) * t))
    d.flights.append({"direction": (1.0, 0.0), "treads": list(range(1, n1))})
    d.flights.append({"direction": (0.0, -1.0), "treads": list(range(n1 + 1, n + 1))})
    _side(d, "side1", (a, D - w - bt, uL, D - w), 1, n1 - 1, H, slab,
          lambda i: (a + (i - 1) * t, D - w - bt, a + i * t, D - w))
    _side(d, "side2", (uL - bt, D - w - n2 * t, uL, D - w), n1 + 1, n, H, slab,
          lambda i: (uL - bt, D - w - (i - n1) * t, uL, D - w - (i - n1 - 1) * t))
    d.hole = [(a, D - w - bt, uL, D), (uL - bt, D - w - n2 * t, d.width_u, D)]
    _upper(d, "bottom_edge", (a - bt, D - w - bt, a, D), H, slab)
    _upper(d, "side1_edge", (a - bt, D - w - 2 * bt, uL - bt, D - w - bt), H, slab, walled_too=False)
    _upper(d, "side2_edge", (uL - 2 * bt, D - w - n2 * t, uL - bt, D - w - bt), H, slab, walled_too=False)
    d.footprint = [(a, D - w), (uL, D - w), (uL, D - w - n2 * t), (d.width_u, D - w - n2 * t), (d.width_u, D), (a, D)]
    d.lower_door = (0.15, a - 0.15)
    d.upper_door = (max(0.15, uL - 0.6), d.width_u - 0.15)
    d.bottom = (a - 0.6, D - w / 2)
    d.top = (uL + w / 2, D - w - n2 * t - 0.6)


def _u_stair(d: StairDesign, D: float, H: float, slab: float, a: float) -> None:
    n, t, w, bt, g = d.risers, d.tread, d.width, _bt(d.stairwell), NEWEL_GAP
    n1 = (n + 2) // 2  # the least n1 with n1 - 1 >= n - n1: flight 2 ends at or past flight 1's start
    n2 = n - n1
    uL = a + (n1 - 1) * t
    u2e = uL - n2 * t
    d.width_u = uL + w
    W = d.width_u
    v2 = D - 2 * w - g  # flight 2's outer side
    for i in range(1, n1):
        _tread(d, i, (a + (i - 1) * t, D - w, a + i * t, D))
    _tread(d, n1, (uL, v2, W, D), landing=True)
    for j in range(1, n2 + 1):
        _tread(d, n1 + j, (uL - j * t, v2, uL - (j - 1) * t, D - w - g))
    d.flights.append({"direction": (1.0, 0.0), "treads": list(range(1, n1))})
    d.flights.append({"direction": (-1.0, 0.0), "treads": list(range(n1 + 1, n + 1))})
    newel_top = 2 * H - slab if d.stairwell == "walled" else H + RAIL_HEIGHT
    d.pieces.append(("newel", "wall" if d.stairwell == "walled" else "railing", (a, D - w - g, 0.0),
                     (uL, D - w, newel_top)))

    def outer(i: int):
        if i == n1:  # the landing's open side
            return (uL, v2 - bt, W, v2)
        j = i - n1
        return (uL - j * t, v2 - bt, uL - (j - 1) * t, v2)

    _side(d, "side2", (u2e, v2 - bt, W, v2), n1, n, H, slab, outer)
    d.hole = [(a, D - w - g, W, D), (u2e, v2 - bt, W, D - w - g)]
    _upper(d, "bottom_edge", (a - bt, D - w - g, a, D), H, slab)
    _upper(d, "side2_edge", (u2e, v2 - 2 * bt, W, v2 - bt), H, slab, walled_too=False)
    fp = [(a, D), (a, D - w - g), (u2e, D - w - g), (u2e, v2), (W, v2), (W, D)]
    if abs(u2e - a) < 1e-9:
        fp = [fp[0], fp[3], fp[4], fp[5]]
    d.footprint = fp[::-1]  # counter-clockwise in (u, v)
    d.lower_door = (0.15, a - 0.15)
    d.upper_door = (0.15, a - 0.15)
    d.bottom = (a - 0.6, D - w / 2)
    d.top = (min(a, u2e) - 0.6, v2 + w / 2)


__all__ = ["Frame", "StairDesign", "design", "min_depth", "BOTTOM_CLEARANCE", "RAIL_HEIGHT"]
