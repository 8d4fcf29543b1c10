"""A :class:`~armp_nav.scenes.procgen.layout.Plan` -> the z-up ``trimesh.Scene`` (one named,
coloured box per object, through :class:`armp_nav.scenes.builders._Builder`) and the exact
ground truth of the sidecar (floors, rooms, doorways, stairs, ramp, obstacles).

Colours per surface type (:data:`COLORS`): floors (slab tops), ceilings (slab bottoms),
walls, stairs, railings, ramp, obstacles and furniture (:data:`FURNITURE_COLORS`) are far
apart in RGB so an RGB agent tells them apart.
"""

from __future__ import annotations

import numpy as np
import trimesh

from armp_nav.scenes.builders import _Builder, _r
from armp_nav.scenes.procgen.layout import H2, SLAB, Plan, room_name, room_role

COLORS: dict[str, tuple[int, int, int, int]] = {
    "floor": (205, 195, 175, 255),
    "ceiling": (240, 240, 235, 255),
    "slab": (170, 150, 100, 255),  # slab edges
    "wall": (125, 125, 135, 255),
    "stairs": (180, 110, 50, 255),
    "railing": (40, 40, 50, 255),
    "ramp": (90, 170, 90, 255),
    "obstacle": (220, 50, 40, 255),
}
FURNITURE_COLORS: tuple[tuple[int, int, int, int], ...] = (
    (60, 100, 190, 255),
    (40, 150, 160, 255),
    (130, 70, 170, 255),
    (40, 50, 120, 255),
    (200, 90, 150, 255),
    (30, 95, 60, 255),
)


def slab_rects(outer, holes) -> list[tuple[float, float, float, float]]:
    """The rectangle ``outer`` (xmin, ymin, xmax, ymax) minus the union of ``holes``, as
    disjoint rectangles (x strips between the holes' x edges, merged runs along y)."""
    xs = sorted({outer[0], outer[2], *[min(max(v, outer[0]), outer[2]) for h in holes for v in (h[0], h[2])]})
    ys = sorted({outer[1], outer[3], *[min(max(v, outer[1]), outer[3]) for h in holes for v in (h[1], h[3])]})
    out = []
    for x0, x1 in zip(xs, xs[1:]):
        if x1 - x0 < 1e-9:
            continue
        run = None
        for y0, y1 in zip(ys, ys[1:]):
            if y1 - y0 < 1e-9:
                continue
            cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
            inside = any(h[0] < cx < h[2] and h[1] < cy < h[3] for h in holes)
            if inside:
                if run is not None:
                    out.append((x0, run, x1, y0))
                    run = None
            elif run is None:
                run = y0
        if run is not None:
            out.append((x0, run, x1, ys[-1]))
    return out


def _recolor_by_normal(mesh: trimesh.Trimesh, top, bottom, side) -> None:
    n = mesh.face_normals[:, 2]
    col = np.tile(np.array(side, np.uint8), (len(n), 1))
    col[n > 0.5] = top
    col[n < -0.5] = bottom
    mesh.visual.face_colors = col


def _slab(b: _Builder, name: str, rect, z0: float, z1: float, roof: bool = False) -> None:
    b.box(name, "slab", (rect[0], rect[1], z0), (rect[2], rect[3], z1), COLORS["slab"])
    m = b.meshes[name]
    _recolor_by_normal(m, COLORS["floor"], COLORS["ceiling"], COLORS["slab"])
    if roof:  # no walkable roof top: the navmesh would grow an island on it
        keep = m.face_normals[:, 2] < 0.5
        m.update_faces(keep)
        m.remove_unreferenced_vertices()


def _ramp_mesh(fr, u0: float, u1: float, v0: float, v1: float, rise: float) -> trimesh.Trimesh:
    """Prism rising along local +u from (u0, z=0) to (u1, z=rise), v in [v0, v1] (world via ``fr``)."""
    loc = [(u0, v0, 0.0), (u0, v1, 0.0), (u1, v0, 0.0), (u1, v1, 0.0), (u1, v0, rise), (u1, v1, rise)]
    verts = np.array([(*fr.point(u, v), fr.z0 + z) for u, v, z in loc], float)
    faces = np.array([[0, 2, 3], [0, 3, 1], [2, 4, 5], [2, 5, 3], [0, 1, 5], [0, 5, 4], [0, 4, 2], [1, 3, 5]])
    m = trimesh.Trimesh(np.round(verts, 6), faces, process=False)
    m.fix_normals()
    return m


def _ccw(poly: list) -> list:
    p = np.asarray(poly, float)
    area = 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))
    return poly if area > 0 else poly[::-1]


def build_scene(plan: Plan, name: str) -> tuple[trimesh.Scene, _Builder, dict]:
    """The scene, its builder (objects for the sidecar) and the ground-truth features."""
    b = _Builder(name)
    L, Y = plan.length, plan.depth
    n_floors = len(plan.storeys)
    heights = plan.heights
    outer = (-H2, -H2, L + H2, Y + H2)
    stairs_gt, rooms_gt = [], []
    nf = 0
    for f in range(n_floors):
        z, H = heights[f], plan.storeys[f]
        top = round(z + H - SLAB, 6)
        if f == 0:
            b.box("f0_floor", "floor", (outer[0], outer[1], -0.1), (outer[2], outer[3], 0.0), COLORS["floor"])
            _recolor_by_normal(b.meshes["f0_floor"], COLORS["floor"], COLORS["ceiling"], COLORS["slab"])
        else:
            holes = [plan.stairs[f - 1].slot.frame(plan).rect(h) for h in plan.stairs[f - 1].design.hole]
            for i, r in enumerate(slab_rects(outer, holes)):
                _slab(b, f"f{f}_slab_{i}", r, round(z - SLAB, 6), z)
        if f == n_floors - 1:
            _slab(b, "roof", outer, top, round(z + H, 6), roof=True)
        # exterior walls, corridor walls, partitions
        c = COLORS["wall"]
        b.box(f"f{f}_wall_south", "wall", (-H2, -H2, z), (L + H2, H2, top), c)
        b.box(f"f{f}_wall_north", "wall", (-H2, Y - H2, z), (L + H2, Y + H2, top), c)
        b.box(f"f{f}_wall_west", "wall", (-H2, H2, z), (H2, Y - H2, top), c)
        b.box(f"f{f}_wall_east", "wall", (L - H2, H2, z), (L + H2, Y - H2, top), c)
        doors = [d for d in plan.doors if d["floor"] == f]
        for tag, wy in (("south", plan.corridor_y0), ("north", plan.corridor_y1)):
            gaps = [tuple(d["gap"]) for d in doors if d["wall"] == "y" and abs(d["center"][1] - wy) < 1e-9]
            _wall(b, f"f{f}_corridor_wall_{tag}", "x", wy, H2, L - H2, z, top, gaps)
        for row in ("south", "north"):
            y0, y1 = plan.row_y(row)
            seq = [s for s in plan.slots if s.row == row]
            for i, s in enumerate(seq[:-1]):
                gaps = [tuple(d["gap"]) for d in doors if d["wall"] == "x" and abs(d["center"][0] - s.x1) < 1e-9
                        and y0 < d["center"][1] < y1]
                _wall(b, f"f{f}_partition_{row}_{i}", "y", s.x1, y0 + H2, y1 - H2, z, top, gaps)
        # rooms
        x_c = (H2, plan.corridor_y0 + H2, L - H2, plan.corridor_y1 - H2)
        rooms_gt.append(_room(f"f{f}_corridor", "corridor", f, x_c, z, "corridor"))
        for s in plan.slots:
            rooms_gt.append(_room(room_name(plan, s, f), room_role(plan, s, f), f, s.clear(plan), z, s.role))
    for stair in plan.stairs:
        stairs_gt.append(_stair(b, plan, stair))
    ramps_gt = []
    if plan.ramp is not None:
        ramps_gt.append(_ramp(b, plan))
    for i, o in enumerate(plan.obstacles):
        b.box(f"f{o['floor']}_obstacle_{i}", "obstacle", (o["x"][0], o["y"][0], o["z"][0]),
              (o["x"][1], o["y"][1], o["z"][1]), COLORS["obstacle"])
    for i, p in enumerate(plan.furniture):
        z = heights[p["floor"]]
        r = p["rect"]
        b.box(f"{p['room']}_{p['label']}_{i}", "furniture", (r[0], r[1], z), (r[2], r[3], round(z + p["height"], 6)),
              FURNITURE_COLORS[nf % len(FURNITURE_COLORS)])
        nf += 1
    features = {
        "rooms": rooms_gt,
        "doorways": [dict(d) for d in plan.doors],
        "stairs": stairs_gt,
        "ramps": ramps_gt,
        "obstacles": plan.obstacles,
        "furniture": [{"room": p["room"], "label": p["label"], "rect": list(p["rect"]), "height": p["height"]}
                      for p in plan.furniture],
        "interior": {"xmin": 0.0, "ymin": 0.0, "xmax": L, "ymax": Y},
        "corridor": {"y": [plan.corridor_y0 + H2, plan.corridor_y1 - H2], "width": round(plan.corridor_y1 - plan.corridor_y0 - 2 * H2, 6)},
        "wall_thickness": 2 * H2,
        "slab_thickness": SLAB,
        "storey_heights": plan.storeys,
        "colors": {k: list(v) for k, v in COLORS.items()} | {"furniture": [list(c) for c in FURNITURE_COLORS]},
    }
    sc = b.scene()
    return sc, b, features


def _wall(b: _Builder, name, along, at, start, end, z0, z1, gaps) -> None:
    """A wall along ``along`` centred on ``at`` minus the doorway ``gaps`` (the builders' kind colour
    of walls is :data:`COLORS`' wall colour)."""
    b.wall(name, along, at, start, end, z0, z1, gaps=gaps)


def _room(name: str, role: str, floor: int, rect, z: float, slot: str) -> dict:
    """``kind``: what the room is on this floor; ``slot``: what its place in the plan holds on some
    floor ("stair", "ramp": sized for that, not by ``room_width``; "room"; "corridor")."""
    return {"name": name, "kind": role, "slot": slot, "floor": floor, "height": z,
            "xmin": _r(rect[0]), "ymin": _r(rect[1]), "xmax": _r(rect[2]), "ymax": _r(rect[3])}


def _stair(b: _Builder, plan: Plan, stair) -> dict:
    d, k = stair.design, stair.index
    z0 = plan.heights[k]
    fr = stair.slot.frame(plan, z0)
    for suffix, kind, lo, hi in d.pieces:
        wlo, whi = fr.box(lo, hi)
        b.box(f"stair{k}_{suffix}", kind, wlo, whi, COLORS[kind])
    treads = []
    for t in d.treads:
        r = fr.rect(t["rect"])
        treads.append({"index": t["index"], "z": _r(z0 + t["z"]), "landing": t["landing"],
                       "rect": [_r(v) for v in r],
                       "center": [_r((r[0] + r[2]) / 2), _r((r[1] + r[3]) / 2), _r(z0 + t["z"])]})
    bx, by = fr.point(*d.bottom)
    tx, ty = fr.point(*d.top)
    return {
        "index": k, "kind": d.kind, "stairwell": d.stairwell, "from_floor": k, "to_floor": k + 1,
        "bottom_z": _r(z0), "top_z": _r(z0 + d.risers * d.riser), "risers": d.risers, "riser": d.riser,
        "tread": d.tread, "width": d.width, "room": room_name(plan, stair.slot, k),
        "footprint": _ccw([[_r(v) for v in fr.point(u, v)] for u, v in d.footprint]),
        "treads": treads,
        "landings": [t for t in treads if t["landing"]],
        "flights": [{"direction": list(fr.direction(*f["direction"])), "treads": f["treads"]} for f in d.flights],
        "opening": [[_r(v) for v in fr.rect(h)] for h in d.hole],
        "bottom": [_r(bx), _r(by), _r(z0)], "top": [_r(tx), _r(ty), _r(z0 + d.risers * d.riser)],
    }


def _ramp(b: _Builder, plan: Plan) -> dict:
    r = plan.ramp
    s = r.slot
    fr = s.frame(plan, 0.0)
    wu = s.x1 - s.x0 - 2 * H2
    dv = plan.row_depth(s.row)
    u1 = wu - r.platform_depth
    u0 = u1 - r.run
    vc = dv / 2
    v0, v1 = vc - r.width / 2, vc + r.width / 2
    plo, phi = fr.box((u1, 0.0, 0.0), (wu, dv, r.rise))
    b.box("f0_platform", "floor", plo, phi, COLORS["floor"])
    _recolor_by_normal(b.meshes["f0_platform"], COLORS["floor"], COLORS["ceiling"], COLORS["slab"])
    b.add("f0_ramp", "ramp", _ramp_mesh(fr, u0, u1, v0, v1, r.rise), COLORS["ramp"])
    fx, fy = fr.point(u0, vc)
    tx, ty = fr.point(u1, vc)
    return {"floor": 0, "room": room_name(plan, s, 0), "angle_deg": r.angle, "rise": r.rise, "run": _r(r.run),
            "width": r.width, "from": [_r(fx), _r(fy), 0.0], "to": [_r(tx), _r(ty), r.rise],
            "direction": list(fr.direction(1.0, 0.0)),
            "footprint": [_r(v) for v in fr.rect((u0, v0, u1, v1))],
            "platform": {"rect": [_r(v) for v in fr.rect((u1, 0.0, wu, dv))], "height": r.rise}}


__all__ = ["COLORS", "FURNITURE_COLORS", "build_scene", "slab_rects"]
