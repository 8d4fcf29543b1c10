"""A house's floor plan as numbers (no meshes): footprint, rooms, corridor, doorways,
staircases, ramp, obstacles and furniture, drawn from a ``numpy.random.Generator``.

The plan (world z-up, metres): a corridor runs the house's length along x between two
rows of rooms (south row ``y in [0, ys]``, north row beyond the corridor).  Walls are
0.1 m thick and centred on the plan's lines; every rectangle stored here is a *clear*
rectangle (walls' inner faces).  Stair rooms and the ramp room sit at the ends of the
rows (their width follows from what they hold); plain rooms fill the rest, each with a
doorway onto the corridor (and sometimes one to its neighbour).  Every floor has the
same walls' lines; doorways, furniture and what a stair room holds differ per floor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from armp_nav.scenes.procgen import stairs as st
from armp_nav.scenes.procgen.params import HouseParams

T = 0.1  # wall thickness
H2 = T / 2
SLAB = 0.12  # upper slabs' thickness
#: clearance (m) every free-standing piece of furniture keeps from walls, doorways and other pieces
FURNITURE_CLEARANCE = 0.9
#: the clear floor (m) kept free in front of a doorway, on each side
DOOR_APPROACH = 1.2
#: what furniture is drawn from: (label, (min, max) length, (min, max) depth, (min, max) height, on a wall)
FURNITURE = (
    ("bed", (1.4, 2.0), (1.9, 2.1), (0.45, 0.6), True),
    ("sofa", (1.6, 2.2), (0.8, 0.95), (0.75, 0.9), True),
    ("wardrobe", (0.9, 1.6), (0.5, 0.65), (1.6, 1.9), True),
    ("shelf", (0.8, 1.6), (0.3, 0.45), (1.2, 1.8), True),
    ("desk", (1.0, 1.4), (0.55, 0.7), (0.72, 0.78), True),
    ("table", (0.8, 1.4), (0.6, 1.0), (0.72, 0.78), False),
    ("crate", (0.35, 0.6), (0.35, 0.6), (0.35, 0.5), False),
    ("plant", (0.3, 0.4), (0.3, 0.4), (0.6, 0.9), False),
)


def _mm(x: float) -> float:
    return round(float(x), 3)


def draw(rng: np.random.Generator, lo: float, hi: float, q: float = 0.001) -> float:
    """Uniform in [lo, hi], rounded to ``q`` and kept inside [lo, hi] (``hi`` a rounding error
    below ``lo`` counts as ``lo``)."""
    if hi < lo:
        if hi < lo - 1e-6:
            raise ValueError(f"empty range [{lo}, {hi}]")
        hi = lo
    v = round(float(rng.uniform(lo, hi)) / q) * q
    return round(min(max(v, lo), hi), 6)


@dataclass
class Slot:
    """One room's place in a row, on every floor: ``x0..x1`` between wall centre lines."""

    row: str  # "south" | "north"
    x0: float
    x1: float
    role: str = "room"  # "room" | "stair" | "ramp"
    index: int = -1  # the stair's index, for role "stair"
    flip: bool = False  # local u runs -x

    def frame(self, plan: "Plan", z0: float = 0.0) -> st.Frame:
        v0 = plan.corridor_y0 - H2 if self.row == "south" else plan.corridor_y1 + H2
        sy = -1 if self.row == "south" else 1
        u0 = self.x1 - H2 if self.flip else self.x0 + H2
        return st.Frame(u0, v0, -1 if self.flip else 1, sy, z0)

    def clear(self, plan: "Plan") -> tuple[float, float, float, float]:
        y0, y1 = plan.row_y(self.row)
        return (self.x0 + H2, y0 + H2, self.x1 - H2, y1 - H2)


@dataclass
class Stair:
    index: int  # connects floor index -> index + 1
    design: st.StairDesign
    slot: Slot


@dataclass
class Ramp:
    angle: float
    rise: float
    width: float
    run: float
    platform_depth: float
    slot: Slot


@dataclass
class Plan:
    length: float
    corridor_y0: float
    corridor_y1: float
    depth: float  # y extent (centre lines)
    south_depth: float  # clear
    north_depth: float
    storeys: list  # floor-to-floor height of each floor (the top one: its ceiling height + slab)
    slots: list = field(default_factory=list)
    stairs: list = field(default_factory=list)
    ramp: Ramp | None = None
    doors: list = field(default_factory=list)  # dicts
    obstacles: list = field(default_factory=list)  # dicts
    furniture: list = field(default_factory=list)  # dicts: floor, label, rect, height, room

    @property
    def heights(self) -> list[float]:
        return [round(sum(self.storeys[:k]), 6) for k in range(len(self.storeys))]

    def row_y(self, row: str) -> tuple[float, float]:
        return (0.0, self.corridor_y0) if row == "south" else (self.corridor_y1, self.depth)

    def row_depth(self, row: str) -> float:
        return self.south_depth if row == "south" else self.north_depth


def _split(rng: np.random.Generator, total: float, k: int, lo: float, hi: float) -> list[float]:
    """k widths in [lo, hi] summing to ``total`` (k * lo <= total <= k * hi)."""
    for _ in range(50):
        w = lo + (total - k * lo) * rng.dirichlet(np.ones(k))
        if np.all(w <= hi + 1e-9):
            return [float(x) for x in w]
    return [total / k] * k


def _counts(total: float, lo: float, hi: float) -> tuple[int, int]:
    return int(math.ceil(total / hi - 1e-9)), int(math.floor(total / lo + 1e-9))


def make_plan(rng: np.random.Generator, p: HouseParams, n_floors: int) -> Plan:
    """Draw a floor plan (module docstring) with ``n_floors`` floors."""
    cw = draw(rng, *p.corridor_width)
    depth = {"south": draw(rng, *p.room_depth), "north": draw(rng, *p.room_depth)}
    # ---- stairs: kind, dimensions, which end of which row -----------------------
    ends = [("north", 0), ("north", 1), ("south", 0), ("south", 1)]
    order = rng.permutation(len(ends))
    specs = []
    storeys = []
    for k in range(n_floors - 1):
        kind = p.stair_kinds[int(rng.integers(len(p.stair_kinds)))]
        well = "walled" if rng.random() < p.walled_probability else "open"
        r, t, w = draw(rng, *p.riser), draw(rng, *p.tread), draw(rng, *p.stair_width)
        target = float(rng.uniform(*p.storey_height))
        n = max(2, int(round(target / r)))
        while n * r > p.storey_height[1] + 1e-9 and n > 2:
            n -= 1
        while n * r < p.storey_height[0] - 1e-9:
            n += 1
        storeys.append(round(n * r, 6))
        row, end = ends[int(order[k])]
        depth[row] = max(depth[row], round(st.min_depth(kind, w, t, well), 3))
        specs.append((kind, well, n, r, t, w, row, end, bool(rng.random() < 0.5)))
    storeys.append(round(draw(rng, *p.storey_height, q=0.01), 6))
    plan = Plan(0.0, depth["south"] + T, depth["south"] + T + cw + T, depth["south"] + cw + depth["north"] + 3 * T,
                depth["south"], depth["north"], storeys)
    fixed: dict[tuple[str, int], Slot] = {}
    for k, (kind, well, n, r, t, w, row, end, flip) in enumerate(specs):
        d = st.design(kind, well, n, r, t, w, depth[row], storeys[k], SLAB)
        slot = Slot(row, 0.0, d.width_u + T, "stair", k, flip)
        plan.stairs.append(Stair(k, d, slot))
        fixed[(row, end)] = slot
    # ---- the ramp onto a platform, in a free row end of the ground floor --------
    if rng.random() < p.ramp_probability:
        free = [e for e in ends if e not in fixed]
        row, end = free[int(rng.integers(len(free)))]
        angle, rise, rw = draw(rng, *p.ramp_angle, q=0.1), draw(rng, *p.ramp_rise, q=0.01), draw(rng, *p.ramp_width)
        run = rise / math.tan(math.radians(angle))
        pd = draw(rng, 1.3, 2.0, q=0.01)
        width = max(p.room_width[0], pd + run + 1.6)
        slot = Slot(row, 0.0, width + T, "ramp", -1, bool(rng.random() < 0.5))
        plan.ramp = Ramp(angle, rise, rw, run, pd, slot)
        fixed[(row, end)] = slot
    # ---- the house's length: long enough that each row's rest splits into rooms -
    lo_c, hi_c = p.room_width[0] + T, p.room_width[1] + T
    length = draw(rng, *p.house_length, q=0.01)
    rows = {row: sum(s.x1 for (r_, _), s in fixed.items() if r_ == row) for row in ("south", "north")}
    length = max(length, max(rows.values()) + lo_c)
    for _ in range(2000):
        if all(_counts(length - used, lo_c, hi_c)[0] <= _counts(length - used, lo_c, hi_c)[1] for used in rows.values()):
            break
        length = round(length + 0.01, 6)
    plan.length = length
    for row in ("south", "north"):
        rest = length - rows[row]
        k_lo, k_hi = _counts(rest, lo_c, hi_c)
        widths = _split(rng, rest, int(rng.integers(k_lo, k_hi + 1)), lo_c, hi_c)
        seq = ([fixed[(row, 0)]] if (row, 0) in fixed else []) + [Slot(row, 0.0, w) for w in widths]
        seq += [fixed[(row, 1)]] if (row, 1) in fixed else []
        x = 0.0
        for s in seq:
            wdt = s.x1
            s.x0, s.x1 = round(x, 6), round(x + wdt, 6)
            x += wdt
        seq[-1].x1 = length
        plan.slots += seq
    _doors(rng, p, plan, n_floors)
    _obstacles(rng, p, plan, n_floors)
    _furniture(rng, p, plan, n_floors)
    return plan


def _door_gap(rng, p: HouseParams, lo: float, hi: float) -> tuple[float, float]:
    """A doorway (start, width) in local u with start >= lo and start + width <= hi."""
    dw = draw(rng, *p.door_width)
    dw = min(dw, hi - lo) if hi - lo >= p.door_width[0] else dw
    return draw(rng, lo, max(lo, hi - dw)), dw


def room_role(plan: Plan, slot: Slot, floor: int) -> str:
    if slot.role == "stair" and slot.index in (floor, floor - 1):
        return "stair_hall"
    if slot.role == "ramp" and floor == 0:
        return "ramp_room"
    return "room"


def room_name(plan: Plan, slot: Slot, floor: int) -> str:
    return f"f{floor}_{slot.row}_{plan.slots.index(slot)}"


def _doors(rng, p: HouseParams, plan: Plan, n_floors: int) -> None:
    for f in range(n_floors):
        z = plan.heights[f]
        for s in plan.slots:
            role = room_role(plan, s, f)
            fr = s.frame(plan, z)
            wu = s.x1 - s.x0 - T
            if role == "stair_hall":
                d = plan.stairs[s.index].design
                lo, hi = d.lower_door if s.index == f else d.upper_door
            elif role == "ramp_room":
                lo, hi = 0.15, wu - plan.ramp.platform_depth - plan.ramp.run - 0.15
            else:
                lo, hi = 0.15, wu - 0.15
            u0, dw = _door_gap(rng, p, lo, hi)
            x0, _ = fr.point(u0, 0.0)
            x1, _ = fr.point(u0 + dw, 0.0)
            wall_y = plan.corridor_y0 if s.row == "south" else plan.corridor_y1
            plan.doors.append({"between": [room_name(plan, s, f), f"f{f}_corridor"], "floor": f,
                               "center": [round((x0 + x1) / 2, 6), wall_y, z], "width": dw, "axis": "y",
                               "wall": "y", "gap": [min(x0, x1), max(x0, x1)]})
        for row in ("south", "north"):
            seq = [s for s in plan.slots if s.row == row]
            for a, b in zip(seq, seq[1:]):
                if room_role(plan, a, f) != "room" or room_role(plan, b, f) != "room":
                    continue
                if rng.random() >= p.side_door_probability:
                    continue
                y0, y1 = plan.row_y(row)
                g0, dw = _door_gap(rng, p, y0 + H2 + 0.15, y1 - H2 - 0.15)
                plan.doors.append({"between": [room_name(plan, a, f), room_name(plan, b, f)], "floor": f,
                                   "center": [a.x1, round(g0 + dw / 2, 6), z], "width": dw, "axis": "x",
                                   "wall": "x", "gap": [g0, round(g0 + dw, 6)]})


def _obstacles(rng, p: HouseParams, plan: Plan, n_floors: int) -> None:
    for f in range(n_floors):
        if rng.random() >= p.obstacle_probability:
            continue
        h, dep = draw(rng, *p.obstacle_height), draw(rng, *p.obstacle_depth)
        bad = [(d["gap"][0] - 0.6, d["gap"][1] + 0.6) for d in plan.doors if d["floor"] == f and d["wall"] == "y"]
        for _ in range(50):
            x0 = draw(rng, 1.0, plan.length - 1.0 - dep, q=0.01)
            if all(x0 + dep <= a or x0 >= b for a, b in bad):
                z = plan.heights[f]
                y0, y1 = plan.corridor_y0 + H2, plan.corridor_y1 - H2
                plan.obstacles.append({"floor": f, "height": h, "depth": dep, "width": round(y1 - y0, 6),
                                       "x": [x0, round(x0 + dep, 6)], "y": [y0, y1], "z": [z, round(z + h, 6)],
                                       "across": "y"})
                break


def rect_gap(a, b) -> float:
    """Euclidean gap between two xy rectangles (xmin, ymin, xmax, ymax); 0 if they touch or overlap."""
    dx = max(a[0] - b[2], b[0] - a[2], 0.0)
    dy = max(a[1] - b[3], b[1] - a[3], 0.0)
    return math.hypot(dx, dy)


def _keep_out(plan: Plan, slot: Slot, floor: int) -> list:
    out = []
    for d in plan.doors:
        if d["floor"] != floor:
            continue
        g0, g1 = d["gap"]
        if d["wall"] == "y":
            wy = d["center"][1]
            out.append((g0 - 0.3, wy - DOOR_APPROACH, g1 + 0.3, wy + DOOR_APPROACH))
        else:
            wx = d["center"][0]
            out.append((wx - DOOR_APPROACH, g0 - 0.3, wx + DOOR_APPROACH, g1 + 0.3))
    if slot.role == "ramp" and floor == 0:
        r = plan.ramp
        fr = slot.frame(plan)
        wu = slot.x1 - slot.x0 - T
        out.append(fr.rect((wu - r.platform_depth - r.run - 1.0, 0.0, wu, plan.row_depth(slot.row))))
    return out


def _furniture(rng, p: HouseParams, plan: Plan, n_floors: int) -> None:
    for f in range(n_floors):
        for s in plan.slots:
            if room_role(plan, s, f) == "stair_hall":
                continue
            room = s.clear(plan)
            keep = _keep_out(plan, s, f)
            placed: list = []
            want = int(rng.integers(p.furniture_per_room[0], p.furniture_per_room[1] + 1))
            for _ in range(30 * max(want, 1)):
                if len(placed) >= want:
                    break
                label, (l0, l1), (d0, d1), (h0, h1), on_wall = FURNITURE[int(rng.integers(len(FURNITURE)))]
                a, b, h = draw(rng, l0, l1, 0.05), draw(rng, d0, d1, 0.05), draw(rng, h0, h1, 0.05)
                rect = _place(rng, room, a, b, on_wall)
                if rect is None:
                    continue
                if any(rect_gap(rect, k) < FURNITURE_CLEARANCE for k in keep + [q["rect"] for q in placed]):
                    continue
                placed.append({"floor": f, "room": room_name(plan, s, f), "label": label, "rect": rect,
                               "height": h})
            plan.furniture += placed


def _place(rng, room, a: float, b: float, on_wall: bool):
    """A rect of sides a (along its wall) x b in the clear room rect: against a random wall
    (snapped into the corner when it would leave less than the clearance to the next wall),
    or free-standing at least the clearance from every wall; None if it does not fit."""
    x0, y0, x1, y1 = room
    c = FURNITURE_CLEARANCE
    if not on_wall:
        if x1 - x0 < a + 2 * c or y1 - y0 < b + 2 * c:
            return None
        x = draw(rng, x0 + c, x1 - c - a, 0.05)
        y = draw(rng, y0 + c, y1 - c - b, 0.05)
        return (x, y, round(x + a, 6), round(y + b, 6))
    side = int(rng.integers(4))
    along_x = side in (0, 1)
    sx, sy = (a, b) if along_x else (b, a)
    if sx > x1 - x0 or sy > y1 - y0:
        return None
    x = draw(rng, x0, x1 - sx, 0.05)
    y = draw(rng, y0, y1 - sy, 0.05)
    if side == 0:
        y = y0
    elif side == 1:
        y = y1 - sy
    elif side == 2:
        x = x0
    else:
        x = x1 - sx
    if x - x0 < c:
        x = x0
    if x1 - (x + sx) < c:
        x = x1 - sx
    if y - y0 < c:
        y = y0
    if y1 - (y + sy) < c:
        y = y1 - sy
    if x < x0 - 1e-9 or y < y0 - 1e-9 or x + sx > x1 + 1e-9 or y + sy > y1 + 1e-9:
        return None
    return (round(x, 6), round(y, 6), round(x + sx, 6), round(y + sy, 6))


__all__ = ["Plan", "Slot", "Stair", "Ramp", "make_plan", "room_role", "room_name", "rect_gap", "draw", "T", "SLAB"]
