"""Procedural builders of the shipped indoor scenes (deterministic, z-up, in memory).

Three scenes are generated here from axis-aligned ``trimesh.creation.box`` pieces
(plus one extruded triangle prism for the ramp):

``apartment``
    one floor, 20 x 12 m, five rooms joined by 1.0-1.2 m doorways, furniture in
    every room; the paper's simple-navigation episode (start (0.5, 1, 0), goal
    ``simple_nav`` at (19.5, 11, 0)).
``obstacle_corridor``
    a 10 m corridor, 1.5 m wide inside, blocked wall to wall by a 0.2 m high,
    0.4 m deep obstacle at x = 5: the only way to ``far_end`` is over it.
``two_story_house``
    four ground-floor rooms, an upper floor at z = 8 x 0.21 = 1.68 m reached by
    one straight staircase of 8 risers of 0.21 m, and a 15 degree ramp onto a
    0.4 m platform in the single-storey wing.

Each build returns the z-up ``trimesh.Scene`` and its sidecar (``info``: floors,
start, goals, objects and the special geometry under ``features``) so tests and
other modules read numbers from it instead of hard-coding them.  Writing the files
is :mod:`armp_nav.scenes.catalog`'s job.
"""

from __future__ import annotations

import difflib
import json
import math
from dataclasses import dataclass
from typing import Callable, Iterable, Sequence

import numpy as np
import trimesh

from armp_nav.errors import UnknownSceneError

FORMAT_VERSION = 1
WALL_THICKNESS = 0.1
FLOOR_THICKNESS = 0.1
GROUND_WALL_HEIGHT = 1.2
KINDS = ("floor", "wall", "furniture", "stairs", "ramp", "obstacle", "slab", "railing")

@dataclass(frozen=True)
class BuiltScene:
    """A procedurally built scene: ``scene`` is z-up with one named geometry per
    object (identity node transforms, per-object colours); ``info`` is the sidecar."""

    name: str
    scene: trimesh.Scene
    info: dict


# --------------------------------------------------------------------------- #
# building blocks
# --------------------------------------------------------------------------- #

_KIND_COLORS: dict[str, tuple[int, int, int, int]] = {
    "floor": (205, 195, 175, 255),
    "wall": (125, 125, 135, 255),
    "stairs": (175, 115, 60, 255),
    "ramp": (90, 165, 90, 255),
    "obstacle": (215, 60, 45, 255),
    "slab": (190, 175, 150, 255),
    "railing": (60, 60, 75, 255),
}

_FURNITURE_PALETTE: tuple[tuple[int, int, int, int], ...] = (
    (70, 110, 170, 255),
    (165, 85, 60, 255),
    (95, 150, 120, 255),
    (200, 165, 70, 255),
    (140, 90, 150, 255),
    (90, 90, 60, 255),
    (180, 120, 140, 255),
    (60, 140, 160, 255),
)


def _r(v: float) -> float:
    """Round a coordinate so sidecars and vertices carry no float noise."""
    return float(round(float(v), 6)) + 0.0


class _Builder:
    """Collects named objects (one mesh each) and their sidecar entries."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.meshes: dict[str, trimesh.Trimesh] = {}
        self.objects: list[dict] = []
        self._n_furniture = 0

    def add(self, name: str, kind: str, mesh: trimesh.Trimesh, color=None) -> None:
        if kind not in KINDS:
            raise ValueError(f"object kind {kind!r} not in {KINDS}")
        if name in self.meshes:
            raise ValueError(f"duplicate object name {name!r} in scene {self.name!r}")
        if color is None:
            if kind == "furniture":
                color = _FURNITURE_PALETTE[self._n_furniture % len(_FURNITURE_PALETTE)]
                self._n_furniture += 1
            else:
                color = _KIND_COLORS[kind]
        color = tuple(int(c) for c in color)
        mesh.visual.face_colors = np.array(color, dtype=np.uint8)
        self.meshes[name] = mesh
        b = mesh.bounds
        self.objects.append(
            {
                "name": name,
                "kind": kind,
                "color": list(color),
                "bounds": [[_r(v) for v in b[0]], [_r(v) for v in b[1]]],
            }
        )

    def box(self, name: str, kind: str, lo: Sequence[float], hi: Sequence[float], color=None) -> None:
        lo = np.array([_r(v) for v in lo])
        hi = np.array([_r(v) for v in hi])
        if np.any(hi - lo <= 0):
            raise ValueError(f"box {name!r} has empty extent {lo} .. {hi}")
        self.add(name, kind, trimesh.creation.box(bounds=np.stack([lo, hi])), color)

    def wall(
        self,
        name: str,
        along: str,
        at: float,
        start: float,
        end: float,
        z0: float,
        z1: float,
        gaps: Iterable[tuple[float, float]] = (),
        kind: str = "wall",
    ) -> None:
        """A 0.1 m thick wall centred on ``x = at`` (``along="y"``) or ``y = at``
        (``along="x"``), spanning ``[start, end]`` minus the ``gaps`` (doorways)."""
        h = WALL_THICKNESS / 2
        cuts = sorted(gaps)
        pieces = []
        s = start
        for g0, g1 in cuts:
            if g0 > s:
                pieces.append((s, g0))
            s = max(s, g1)
        if end > s:
            pieces.append((s, end))
        for i, (a, b) in enumerate(pieces):
            pname = name if len(pieces) == 1 else f"{name}_{i}"
            if along == "x":
                self.box(pname, kind, (a, at - h, z0), (b, at + h, z1))
            else:
                self.box(pname, kind, (at - h, a, z0), (at + h, b, z1))

    def slab_with_hole(self, name: str, kind: str, outer, hole, z0: float, z1: float) -> None:
        """A rectangular slab ``outer = (xmin, ymin, xmax, ymax)`` minus the
        rectangle ``hole``, as up to four boxes."""
        ox0, oy0, ox1, oy1 = outer
        hx0, hy0, hx1, hy1 = hole
        parts = [
            ("west", (ox0, oy0, hx0, oy1)),
            ("east", (hx1, oy0, ox1, oy1)),
            ("south", (hx0, oy0, hx1, hy0)),
            ("north", (hx0, hy1, hx1, oy1)),
        ]
        for suffix, (x0, y0, x1, y1) in parts:
            if x1 - x0 > 1e-9 and y1 - y0 > 1e-9:
                self.box(f"{name}_{suffix}", kind, (x0, y0, z0), (x1, y1, z1))

    def scene(self) -> trimesh.Scene:
        sc = trimesh.Scene()
        for name, mesh in self.meshes.items():
            sc.add_geometry(mesh, geom_name=name, node_name=name)
        return sc


def _ramp_prism(x0: float, x1: float, y0: float, y1: float, rise: float) -> trimesh.Trimesh:
    """Triangle prism rising along +x from (x0, z=0) to (x1, z=rise), y in [y0, y1]."""
    tri2d = np.array([[x0, 0.0], [x1, 0.0], [x1, rise]])  # (u, v) = (x, z)
    prism = trimesh.creation.extrude_triangulation(tri2d, np.array([[0, 1, 2]]), y1 - y0)
    # local (u, v, w) -> world (x, y, z) = (u, y1 - w, v): rotation about x by +90 deg
    rot = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, y1], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])
    prism.apply_transform(rot)
    prism.fix_normals()
    return prism


def _info(
    b: _Builder,
    description: str,
    seed: int,
    floors: list[dict],
    start: dict,
    goals: dict,
    features: dict,
    scene: trimesh.Scene,
) -> dict:
    from armp_nav import __version__

    lo, hi = scene.bounds
    info = {
        "format_version": FORMAT_VERSION,
        "name": b.name,
        "description": description,
        "bounds": [[_r(v) for v in lo], [_r(v) for v in hi]],
        "floors": floors,
        "start": start,
        "goals": goals,
        "objects": b.objects,
        "features": features,
        "generator": {
            "command": "armp-nav scenes build",
            "armp_nav_version": __version__,
            "seed": int(seed),
        },
    }
    # normalise to plain JSON types (lists, floats) so it equals a reloaded sidecar
    return json.loads(json.dumps(info))


def _room(name: str, x0: float, y0: float, x1: float, y1: float, floor: str = "ground") -> dict:
    return {"name": name, "xmin": _r(x0), "ymin": _r(y0), "xmax": _r(x1), "ymax": _r(y1), "floor": floor}


def _door(a: str, b: str, cx: float, cy: float, cz: float, width: float, axis: str) -> dict:
    """``axis``: the direction one walks through the doorway ("x" or "y")."""
    return {"between": [a, b], "center": [_r(cx), _r(cy), _r(cz)], "width": _r(width), "axis": axis}


def _rect_gap(a, b) -> float:
    """Euclidean gap between two xy rectangles (xmin, ymin, xmax, ymax); 0 if touching."""
    dx = max(a[0] - b[2], b[0] - a[2], 0.0)
    dy = max(a[1] - b[3], b[1] - a[3], 0.0)
    return math.hypot(dx, dy)


def _place_clutter(
    b: _Builder,
    rng: np.random.Generator,
    rooms: list[dict],
    keep_out: list[tuple[float, float, float, float]],
    per_room: int,
    z: float = 0.0,
    clearance: float = 1.0,
    tries: int = 200,
) -> None:
    """Drop ``per_room`` small boxes in each room, each at least ``clearance`` from
    the room's walls, from every rectangle in ``keep_out`` (furniture, doorways,
    start / goal discs) and from each other."""
    kinds = (("crate", (0.3, 0.6), (0.3, 0.5)), ("plant", (0.3, 0.4), (0.5, 0.9)))
    for room in rooms:
        placed = 0
        for _ in range(tries):
            if placed >= per_room:
                break
            label, (smin, smax), (hmin, hmax) = kinds[placed % len(kinds)]
            sx, sy = rng.uniform(smin, smax, size=2)
            sx, sy = round(sx / 0.05) * 0.05, round(sy / 0.05) * 0.05
            h = round(rng.uniform(hmin, hmax) / 0.05) * 0.05
            lo_x, hi_x = room["xmin"] + 0.05 + clearance, room["xmax"] - 0.05 - clearance - sx
            lo_y, hi_y = room["ymin"] + 0.05 + clearance, room["ymax"] - 0.05 - clearance - sy
            if hi_x <= lo_x or hi_y <= lo_y:
                break
            x0 = round(rng.uniform(lo_x, hi_x) / 0.05) * 0.05
            y0 = round(rng.uniform(lo_y, hi_y) / 0.05) * 0.05
            rect = (x0, y0, x0 + sx, y0 + sy)
            if any(_rect_gap(rect, k) < clearance for k in keep_out):
                continue
            b.box(f"{room['name']}_{label}_{placed}", "furniture", (x0, y0, z), (x0 + sx, y0 + sy, z + h))
            keep_out.append(rect)
            placed += 1


def _furniture(b: _Builder, name: str, x0, y0, x1, y1, h, z: float = 0.0) -> tuple:
    b.box(name, "furniture", (x0, y0, z), (x1, y1, z + h))
    return (x0, y0, x1, y1)


# --------------------------------------------------------------------------- #
# apartment
# --------------------------------------------------------------------------- #


def _build_apartment() -> BuiltScene:
    seed = 7
    b = _Builder("apartment")
    H, t = GROUND_WALL_HEIGHT, WALL_THICKNESS
    X, Y = 20.0, 12.0
    b.box("floor", "floor", (-t, -t, -FLOOR_THICKNESS), (X + t, Y + t, 0.0))
    # exterior walls: inner faces on x = 0, x = 20, y = 0, y = 12
    b.box("wall_west", "wall", (-t, -t, 0), (0, Y + t, H))
    b.box("wall_east", "wall", (X, -t, 0), (X + t, Y + t, H))
    b.box("wall_south", "wall", (0, -t, 0), (X, 0, H))
    b.box("wall_north", "wall", (0, Y, 0), (X, Y + t, H))
    # interior walls (centre lines y = 6, x = 10 (south), x = 7 and x = 12 (north))
    b.wall("wall_mid", "x", 6.0, 0.0, X, 0, H, gaps=[(3.0, 4.0), (8.5, 9.5), (15.5, 16.5)])
    b.wall("wall_living_kitchen", "y", 10.0, 0.0, 5.95, 0, H, gaps=[(2.4, 3.6)])
    b.wall("wall_bedroom_bathroom", "y", 7.0, 6.05, Y, 0, H, gaps=[(8.5, 9.5)])
    b.wall("wall_bathroom_study", "y", 12.0, 6.05, Y, 0, H, gaps=[(8.5, 9.5)])

    rooms = [
        _room("living_room", 0.0, 0.0, 10.0, 6.0),
        _room("kitchen", 10.0, 0.0, 20.0, 6.0),
        _room("bedroom", 0.0, 6.0, 7.0, 12.0),
        _room("bathroom", 7.0, 6.0, 12.0, 12.0),
        _room("study", 12.0, 6.0, 20.0, 12.0),
    ]
    doorways = [
        _door("living_room", "kitchen", 10.0, 3.0, 0.0, 1.2, "x"),
        _door("living_room", "bedroom", 3.5, 6.0, 0.0, 1.0, "y"),
        _door("living_room", "bathroom", 9.0, 6.0, 0.0, 1.0, "y"),
        _door("kitchen", "study", 16.0, 6.0, 0.0, 1.0, "y"),
        _door("bedroom", "bathroom", 7.0, 9.0, 0.0, 1.0, "x"),
        _door("bathroom", "study", 12.0, 9.0, 0.0, 1.0, "x"),
    ]

    # furniture: either touching a wall / another piece or >= 1 m clear of everything
    keep = []
    keep.append(_furniture(b, "living_sofa", 4.0, 0.0, 6.2, 0.9, 0.8))
    keep.append(_furniture(b, "living_tv_stand", 5.0, 5.5, 7.0, 5.95, 0.6))
    keep.append(_furniture(b, "living_coffee_table", 4.5, 2.0, 5.7, 2.6, 0.45))
    keep.append(_furniture(b, "kitchen_counter_south", 13.0, 0.0, 20.0, 0.6, 0.9))
    keep.append(_furniture(b, "kitchen_counter_east", 19.4, 0.6, 20.0, 4.0, 0.9))
    keep.append(_furniture(b, "kitchen_table", 14.5, 2.5, 16.0, 3.5, 0.75))
    keep.append(_furniture(b, "bedroom_bed", 0.0, 9.5, 2.0, 12.0, 0.5))
    keep.append(_furniture(b, "bedroom_nightstand", 2.0, 11.5, 2.5, 12.0, 0.55))
    keep.append(_furniture(b, "bedroom_wardrobe", 4.5, 11.4, 5.9, 12.0, 1.1))
    keep.append(_furniture(b, "bathroom_tub", 7.05, 11.2, 8.8, 12.0, 0.6))
    keep.append(_furniture(b, "bathroom_sink", 10.5, 6.05, 11.95, 6.6, 0.85))
    keep.append(_furniture(b, "study_desk", 12.05, 11.2, 13.5, 12.0, 0.75))
    keep.append(_furniture(b, "study_shelf", 18.4, 6.05, 20.0, 6.45, 1.1))
    keep.append(_furniture(b, "study_armchair", 14.0, 9.0, 15.0, 10.0, 0.8))

    start_xy, goal_xy = (0.5, 1.0), (19.5, 11.0)
    for d in doorways:  # keep the floor in front of every doorway clear
        cx, cy, _ = d["center"]
        w = d["width"] / 2
        keep.append((cx - w, cy - 0.05, cx + w, cy + 0.05) if d["axis"] == "y" else (cx - 0.05, cy - w, cx + 0.05, cy + w))
    for px, py in (start_xy, goal_xy):
        keep.append((px - 0.3, py - 0.3, px + 0.3, py + 0.3))
    _place_clutter(b, np.random.default_rng(seed), rooms, keep, per_room=2)

    scene = b.scene()
    info = _info(
        b,
        "One-floor apartment, 20 x 12 m, five rooms joined by 1.0-1.2 m doorways, furniture "
        "in every room; the paper's simple navigation episode (start -> simple_nav: 19 m, 10 m).",
        seed,
        floors=[{"name": "ground", "height": 0.0}],
        start={"position": [start_xy[0], start_xy[1], 0.0], "yaw": 0.0},
        goals={"simple_nav": [goal_xy[0], goal_xy[1], 0.0]},
        features={
            "rooms": rooms,
            "doorways": doorways,
            "interior": {"xmin": 0.0, "ymin": 0.0, "xmax": X, "ymax": Y},
            "wall_height": H,
            "wall_thickness": t,
            "min_passage_width": 1.0,
        },
        scene=scene,
    )
    return BuiltScene("apartment", scene, info)


# --------------------------------------------------------------------------- #
# obstacle corridor
# --------------------------------------------------------------------------- #


def _build_obstacle_corridor() -> BuiltScene:
    seed = 0
    b = _Builder("obstacle_corridor")
    H, t = GROUND_WALL_HEIGHT, WALL_THICKNESS
    L, W = 10.0, 1.5
    y0, y1 = -W / 2, W / 2
    ox0, ox1, oh = 4.8, 5.2, 0.2
    b.box("floor", "floor", (-t, y0 - t, -FLOOR_THICKNESS), (L + t, y1 + t, 0.0))
    b.box("wall_south", "wall", (-t, y0 - t, 0), (L + t, y0, H))
    b.box("wall_north", "wall", (-t, y1, 0), (L + t, y1 + t, H))
    b.box("wall_west_end", "wall", (-t, y0, 0), (0.0, y1, H))
    b.box("wall_east_end", "wall", (L, y0, 0), (L + t, y1, H))
    b.box("obstacle", "obstacle", (ox0, y0, 0.0), (ox1, y1, oh))
    scene = b.scene()
    info = _info(
        b,
        "Straight 10 m corridor, 1.5 m wide inside, blocked wall to wall by a 0.2 m high, "
        "0.4 m deep obstacle at x = 5: the only way from start to far_end is over it.",
        seed,
        floors=[{"name": "ground", "height": 0.0}],
        start={"position": [1.0, 0.0, 0.0], "yaw": 0.0},
        goals={"far_end": [9.0, 0.0, 0.0]},
        features={
            "corridor": {
                "xmin": 0.0, "xmax": L, "ymin": y0, "ymax": y1,
                "inner_width": W, "wall_height": H, "wall_thickness": t,
            },
            "obstacle": {
                "height": oh, "depth": _r(ox1 - ox0), "x": [ox0, ox1], "y": [y0, y1],
                "width": W, "center": [_r((ox0 + ox1) / 2), 0.0, _r(oh / 2)],
            },
            "rooms": [_room("corridor", 0.0, y0, L, y1)],
            "doorways": [],
        },
        scene=scene,
    )
    return BuiltScene("obstacle_corridor", scene, info)


# --------------------------------------------------------------------------- #
# two-story house
# --------------------------------------------------------------------------- #

STEP_RISE = 0.21
STEP_RUN = 0.3
N_STEPS = 8
UPPER_Z = N_STEPS * STEP_RISE  # 1.68
SLAB_THICKNESS = 0.12


def _polyline_length(points: Sequence[Sequence[float]]) -> float:
    p = np.asarray(points, dtype=float)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def _build_two_story_house() -> BuiltScene:
    seed = 11
    b = _Builder("two_story_house")
    t = WALL_THICKNESS
    up = _r(UPPER_Z)
    slab_bottom = _r(UPPER_Z - SLAB_THICKNESS)
    H_low = slab_bottom          # ground walls of the two-storey part reach the slab
    H_wing = GROUND_WALL_HEIGHT  # single-storey wing
    H_up = GROUND_WALL_HEIGHT    # upper-floor walls stand 1.2 m on the slab
    MX, X, Y = 10.0, 16.0, 10.0  # main block x in [0, 10], wing x in [10, 16]

    # ---- ground floor --------------------------------------------------------
    b.box("floor", "floor", (-t, -t, -FLOOR_THICKNESS), (X + t, Y + t, 0.0))
    b.box("wall_west", "wall", (-t, -t, 0), (0, Y + t, H_low))
    b.box("wall_south_main", "wall", (0, -t, 0), (MX - 0.05, 0, H_low))
    b.box("wall_north_main", "wall", (0, Y, 0), (MX - 0.05, Y + t, H_low))
    b.wall("wall_main_wing", "y", MX, -t, Y + t, 0, H_low, gaps=[(2.0, 3.0), (7.0, 8.0)])
    b.box("wall_south_wing", "wall", (MX + 0.05, -t, 0), (X, 0, H_wing))
    b.box("wall_north_wing", "wall", (MX + 0.05, Y, 0), (X, Y + t, H_wing))
    b.box("wall_east", "wall", (X, -t, 0), (X + t, Y + t, H_wing))
    b.wall("wall_ground_mid", "x", 5.0, 0.0, MX - 0.05, 0, H_low, gaps=[(2.0, 3.0), (7.0, 8.0)])
    b.wall("wall_entrance_kitchen", "y", 5.0, 0.0, 4.95, 0, H_low, gaps=[(2.0, 3.0)])

    # ---- staircase: 8 solid steps along +x against the north wall -----------
    sx0, sy0, sy1 = 3.0, 8.8, 10.0           # first riser at x = 3.0, width 1.2 in y
    sx1 = _r(sx0 + N_STEPS * STEP_RUN)       # 5.4: the 8th tread ends flush with the landing
    tread_heights = []
    for i in range(N_STEPS):
        z = _r((i + 1) * STEP_RISE)
        tread_heights.append(z)
        b.box(f"stair_step_{i + 1}", "stairs", (sx0 + i * STEP_RUN, sy0, 0.0), (sx0 + (i + 1) * STEP_RUN, sy1, z))
    rail_top = _r(up + 0.9)
    # open (south) side of the flight: a railing from the floor to 0.9 m above the landing
    b.box("stair_railing_south", "railing", (sx0, sy0 - t, 0.0), (sx1, sy0, rail_top))
    # stairwell opening over every step (free sky above each tread)
    hole = (sx0, sy0 - t, sx1, Y)

    # ---- upper slab with the stairwell opening -------------------------------
    b.slab_with_hole("upper_slab", "slab", (-t, -t, MX + 0.05, Y + t), hole, slab_bottom, up)
    # railing on the upper floor along the opening's west edge (drop to the stair foot)
    b.box("stairwell_railing_west", "railing", (sx0 - t, sy0 - t, up), (sx0, Y, rail_top))

    # ---- upper-floor walls (every slab edge is walled) -----------------------
    b.box("upper_wall_west", "wall", (-t, -t, up), (0, Y + t, up + H_up))
    b.box("upper_wall_east", "wall", (MX - 0.05, -t, up), (MX + 0.05, Y + t, up + H_up))
    b.box("upper_wall_south", "wall", (0, -t, up), (MX - 0.05, 0, up + H_up))
    b.box("upper_wall_north", "wall", (0, Y, up), (MX - 0.05, Y + t, up + H_up))
    b.wall("upper_wall_mid", "x", 5.0, 0.0, MX - 0.05, up, up + H_up, gaps=[(2.0, 3.0), (5.3, 6.3)])
    b.wall("upper_wall_study_bath", "y", 5.0, 0.0, 4.95, up, up + H_up)
    b.wall("upper_wall_landing_room", "y", 6.5, 5.05, Y, up, up + H_up, gaps=[(8.2, 9.2)])

    # ---- ramp and platform in the wing ----------------------------------------
    angle = 15.0
    p_h = 0.4
    run = p_h / math.tan(math.radians(angle))
    px0, py0, px1, py1 = 13.5, 1.0, X, 4.0
    rx0, ry0, ry1 = px0 - run, 1.75, 3.25
    b.box("platform", "floor", (px0, py0, 0.0), (px1, py1, p_h))
    b.add("ramp", "ramp", _ramp_prism(_r(rx0), px0, ry0, ry1, p_h))

    # ---- furniture -----------------------------------------------------------
    _furniture(b, "entrance_cabinet", 3.5, 0.0, 4.7, 0.4, 0.9)
    _furniture(b, "kitchen_counter", 5.05, 0.0, 9.95, 0.6, 0.9)
    _furniture(b, "kitchen_island", 6.8, 2.2, 8.2, 3.0, 0.9)
    _furniture(b, "living_sofa", 7.0, 9.1, 9.0, 10.0, 0.8)
    _furniture(b, "living_table", 7.3, 7.3, 8.7, 8.0, 0.45)
    _furniture(b, "sunroom_table", 12.5, 7.0, 14.0, 8.5, 0.75)
    _furniture(b, "upper_bed", 8.0, 5.05, 9.95, 6.65, 0.5, z=up)
    _furniture(b, "upper_wardrobe", 9.35, 8.5, 9.95, 9.9, 1.1, z=up)
    _furniture(b, "upper_desk", 0.0, 4.2, 1.4, 4.95, 0.75, z=up)
    _furniture(b, "upper_bath_tub", 8.3, 0.0, 9.95, 0.8, 0.6, z=up)

    rooms = [
        _room("entrance", 0.0, 0.0, 5.0, 5.0),
        _room("kitchen", 5.0, 0.0, MX, 5.0),
        _room("living_room", 0.0, 5.0, MX, Y),
        _room("sunroom", MX, 0.0, X, Y),
        _room("landing", 0.0, 5.0, 6.5, Y, "upper"),
        _room("upper_room", 6.5, 5.0, MX, Y, "upper"),
        _room("upper_study", 0.0, 0.0, 5.0, 5.0, "upper"),
        _room("upper_bath", 5.0, 0.0, MX, 5.0, "upper"),
    ]
    doorways = [
        _door("entrance", "living_room", 2.5, 5.0, 0.0, 1.0, "y"),
        _door("entrance", "kitchen", 5.0, 2.5, 0.0, 1.0, "x"),
        _door("kitchen", "living_room", 7.5, 5.0, 0.0, 1.0, "y"),
        _door("kitchen", "sunroom", MX, 2.5, 0.0, 1.0, "x"),
        _door("living_room", "sunroom", MX, 7.5, 0.0, 1.0, "x"),
        _door("landing", "upper_study", 2.5, 5.0, up, 1.0, "y"),
        _door("landing", "upper_bath", 5.8, 5.0, up, 1.0, "y"),
        _door("landing", "upper_room", 6.5, 8.7, up, 1.0, "x"),
    ]

    # ---- start, goals and the hand-computed stair path -----------------------
    start = (1.0, 1.0, 0.0)
    goal_upper = (8.2, 8.2, up)
    r = 0.3  # agent radius: the path keeps this far from corners
    # start -> west jamb of the entrance/living doorway (2.0 + r) -> past the west end of
    # the stair railing (3.0 - r, 8.7) -> around it onto the centre-line y = 8.8 + r
    # -> up the flight (3D) -> straight through the landing/upper_room doorway to the goal
    door_x = 2.0 + r
    waypoints = [
        list(start),
        [door_x, 4.95, 0.0],
        [door_x, 5.05, 0.0],
        [sx0 - r, sy0, 0.0],
    ]
    arc = 0.5 * math.pi * r  # quarter turn around the railing end (radius r)
    after_arc = [sx0, sy0 + r, 0.0]
    top = [sx1, sy0 + r, up]
    path_len = _polyline_length(waypoints) + arc + _polyline_length([after_arc, top, list(goal_upper)])
    waypoints += [after_arc, top, list(goal_upper)]

    scene = b.scene()
    info = _info(
        b,
        "Two-storey house: four ground-floor rooms, an upper floor at 1.68 m reached by one "
        "straight staircase of 8 x 0.21 m risers, and a 15 degree ramp onto a 0.4 m platform "
        "in the single-storey sunroom wing.",
        seed,
        floors=[{"name": "ground", "height": 0.0}, {"name": "upper", "height": up}],
        start={"position": list(start), "yaw": _r(math.pi / 2)},
        goals={"upper_room": list(goal_upper), "platform": [_r((px0 + px1) / 2), _r((py0 + py1) / 2), p_h]},
        features={
            "rooms": rooms,
            "doorways": doorways,
            "stairs": {
                "steps": N_STEPS,
                "rise": STEP_RISE,
                "run": STEP_RUN,
                "width": _r(sy1 - sy0),
                "direction": [1.0, 0.0],
                "bottom_xy": [sx0, _r((sy0 + sy1) / 2)],
                "top_xy": [sx1, _r((sy0 + sy1) / 2)],
                "bottom_z": 0.0,
                "top_z": up,
                "x_range": [sx0, sx1],
                "y_range": [sy0, sy1],
                "tread_heights": tread_heights,
                "tread_x_ranges": [[_r(sx0 + i * STEP_RUN), _r(sx0 + (i + 1) * STEP_RUN)] for i in range(N_STEPS)],
                "stairwell_opening": {"xmin": hole[0], "ymin": hole[1], "xmax": hole[2], "ymax": hole[3]},
                "railings": ["stair_railing_south", "stairwell_railing_west"],
            },
            "upper_slab": {"top": up, "bottom": slab_bottom, "thickness": SLAB_THICKNESS,
                           "xmin": -t, "ymin": -t, "xmax": _r(MX + 0.05), "ymax": _r(Y + t)},
            "ramp": {
                "angle_deg": angle,
                "rise": p_h,
                "run": _r(run),
                "length": _r(p_h / math.sin(math.radians(angle))),
                "width": _r(ry1 - ry0),
                "direction": [1.0, 0.0],
                "from": [_r(rx0), _r((ry0 + ry1) / 2), 0.0],
                "to": [px0, _r((ry0 + ry1) / 2), p_h],
                "x_range": [_r(rx0), px0],
                "y_range": [ry0, ry1],
            },
            "platform": {"xmin": px0, "ymin": py0, "xmax": px1, "ymax": py1, "height": p_h},
            "stair_path_length_estimate": _r(path_len),
            "stair_path_waypoints": [[_r(v) for v in w] for w in waypoints],
        },
        scene=scene,
    )
    return BuiltScene("two_story_house", scene, info)


_BUILDERS: dict[str, Callable[[], BuiltScene]] = {
    "apartment": _build_apartment,
    "obstacle_corridor": _build_obstacle_corridor,
    "two_story_house": _build_two_story_house,
}


#: the names :func:`build` knows, in catalogue order
NAMES: tuple[str, ...] = tuple(_BUILDERS)


def unknown_scene_message(name: str) -> str:
    """"unknown scene ..." listing the shipped names, with a did-you-mean."""
    msg = f"unknown scene {name!r}; shipped scenes: {', '.join(NAMES)}"
    close = difflib.get_close_matches(str(name), NAMES, n=1)
    if close:
        msg += f" (did you mean {close[0]!r}?)"
    return msg + "; or pass the path of a mesh file"


def build(name: str) -> BuiltScene:
    """Build shipped scene ``name`` procedurally (deterministic, z-up, in memory)."""
    if name not in _BUILDERS:
        raise UnknownSceneError(unknown_scene_message(name))
    return _BUILDERS[name]()


__all__ = [
    "NAMES",
    "KINDS",
    "BuiltScene",
    "build",
    "unknown_scene_message",
    "FORMAT_VERSION",
    "WALL_THICKNESS",
    "FLOOR_THICKNESS",
    "GROUND_WALL_HEIGHT",
    "STEP_RISE",
    "STEP_RUN",
    "N_STEPS",
    "UPPER_Z",
    "SLAB_THICKNESS",
]
