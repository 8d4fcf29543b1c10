"""Tests of ``armp_nav.scenes``: the shipped procedural scenes, their files and loading.

Checks go against the geometry (ray casts, mesh bounds, occupancy grids), not
against the builder's own bookkeeping wherever that is possible.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy import ndimage

from armp_nav import scenes
from armp_nav.errors import SceneFileError, UnknownSceneError

REQUIRED_KEYS = {
    "format_version", "name", "description", "bounds", "floors", "start", "goals",
    "objects", "features", "generator",
}
BLOCKING_KINDS = {"wall", "furniture", "stairs", "ramp", "obstacle", "railing", "slab"}
AGENT_RADIUS, AGENT_HEIGHT, MAX_CLIMB = 0.3, 0.5, 0.22


@pytest.fixture(scope="module")
def built():
    return {n: scenes.build(n) for n in scenes.SHIPPED_SCENES}


def _world_vertices(scene: trimesh.Scene) -> dict[str, np.ndarray]:
    out = {}
    for node in scene.graph.nodes_geometry:
        transform, geom_name = scene.graph[node]
        out[geom_name] = trimesh.transform_points(scene.geometry[geom_name].vertices, transform)
    return out


def _mesh(scene: trimesh.Scene) -> trimesh.Trimesh:
    return scene.to_geometry() if hasattr(scene, "to_geometry") else scene.dump(concatenate=True)


def _kind(info: dict) -> dict[str, str]:
    return {o["name"]: o["kind"] for o in info["objects"]}


def _cast_down(mesh: trimesh.Trimesh, xy, z_from: float) -> np.ndarray:
    """z of the first surface straight below each (x, y) from height z_from (nan: none)."""
    xy = np.atleast_2d(np.asarray(xy, dtype=float))
    origins = np.c_[xy, np.full(len(xy), z_from)]
    dirs = np.tile([0.0, 0.0, -1.0], (len(xy), 1))
    loc, ray_idx, _ = mesh.ray.intersects_location(origins, dirs, multiple_hits=False)
    z = np.full(len(xy), np.nan)
    z[ray_idx] = loc[:, 2]
    return z


def _cast_up(mesh: trimesh.Trimesh, xyz) -> np.ndarray:
    """distance to the first surface straight above each point (inf: none)."""
    xyz = np.atleast_2d(np.asarray(xyz, dtype=float))
    dirs = np.tile([0.0, 0.0, 1.0], (len(xyz), 1))
    loc, ray_idx, _ = mesh.ray.intersects_location(xyz, dirs, multiple_hits=False)
    d = np.full(len(xyz), np.inf)
    d[ray_idx] = loc[:, 2] - xyz[ray_idx, 2]
    return d


def _rect_point_dist(b: np.ndarray, p) -> float:
    dx = max(b[0][0] - p[0], p[0] - b[1][0], 0.0)
    dy = max(b[0][1] - p[1], p[1] - b[1][1], 0.0)
    return math.hypot(dx, dy)


def _points(info: dict):
    yield "start", info["start"]["position"]
    for name, p in info["goals"].items():
        yield name, p


# --------------------------------------------------------------------------- #
# building
# --------------------------------------------------------------------------- #


@pytest.mark.parametrize("name", scenes.SHIPPED_SCENES)
def test_builds_watertight_per_object(built, name):
    b = built[name]
    assert b.name == name
    assert isinstance(b.scene, trimesh.Scene)
    kinds = _kind(b.info)
    assert set(b.scene.geometry) == set(kinds), "one geometry per sidecar object"
    for gname, geom in b.scene.geometry.items():
        assert geom.is_watertight, gname
        assert geom.is_winding_consistent, gname
        assert geom.volume > 0, f"{gname} has inward normals"
        assert kinds[gname] in scenes.KINDS
    # identity node transforms: in-memory vertices are world z-up
    for node in b.scene.graph.nodes_geometry:
        assert np.allclose(b.scene.graph[node][0], np.eye(4))


def test_bounds_roughly_as_specified(built):
    a = built["apartment"].scene.bounds
    assert np.allclose(a[0][:2], [0, 0], atol=0.25) and np.allclose(a[1][:2], [20, 12], atol=0.25)
    assert a[1][2] <= 2.6
    c = built["obstacle_corridor"].scene.bounds
    assert np.allclose([c[0][0], c[1][0]], [0, 10], atol=0.25)
    h = built["two_story_house"].scene.bounds
    assert h[1][2] < 1.68 + 2.6  # nothing above the top floor's walls
    for b in built.values():
        assert np.allclose(b.info["bounds"], b.scene.bounds, atol=1e-6)


def test_deterministic():
    for name in scenes.SHIPPED_SCENES:
        a, b = scenes.build(name), scenes.build(name)
        va, vb = _world_vertices(a.scene), _world_vertices(b.scene)
        assert va.keys() == vb.keys()
        assert all(np.array_equal(va[k], vb[k]) for k in va)
        assert a.info == b.info


@pytest.mark.parametrize("name", scenes.SHIPPED_SCENES)
def test_sidecar_keys(built, name):
    info = built[name].info
    assert REQUIRED_KEYS <= set(info)
    assert info["format_version"] == 1 and info["name"] == name
    assert info["floors"] and all({"name", "height"} <= set(f) for f in info["floors"])
    assert len(info["start"]["position"]) == 3 and isinstance(info["start"]["yaw"], float)
    assert info["goals"]
    gen = info["generator"]
    assert gen["command"] == "armp-nav scenes build" and isinstance(gen["seed"], int)
    for o in info["objects"]:
        assert {"name", "kind", "color"} <= set(o)
        assert len(o["color"]) == 4 and all(0 <= c <= 255 for c in o["color"])
    feats = info["features"]
    assert "rooms" in feats and "doorways" in feats
    for r in feats["rooms"]:
        assert {"name", "xmin", "ymin", "xmax", "ymax", "floor"} <= set(r)
    json.dumps(info)  # plain JSON types


@pytest.mark.parametrize("name", scenes.SHIPPED_SCENES)
def test_start_and_goals_on_floor_and_clear(built, name):
    b = built[name]
    mesh = _mesh(b.scene)
    kinds = _kind(b.info)
    floor_heights = {f["height"] for f in b.info["floors"]}
    for label, p in _points(b.info):
        # the first surface below a point half a body height above it is the stated z
        z = _cast_down(mesh, p[:2], p[2] + AGENT_HEIGHT)[0]
        assert z == pytest.approx(p[2], abs=1e-4), f"{name}:{label} not on a surface"
        if not (name == "two_story_house" and label == "platform"):  # platform: 0.4 m
            assert any(abs(p[2] - h) < 1e-6 for h in floor_heights), f"{name}:{label} off the floors"
        # >= 0.4 m in xy from anything at body height
        for gname, geom in b.scene.geometry.items():
            lo, hi = geom.bounds
            if kinds[gname] not in BLOCKING_KINDS:
                continue
            if hi[2] <= p[2] + 0.05 or lo[2] >= p[2] + AGENT_HEIGHT:
                continue
            assert _rect_point_dist(geom.bounds, p) >= 0.4 - 1e-9, f"{name}:{label} near {gname}"


# --------------------------------------------------------------------------- #
# occupancy-grid reachability (independent of the navmesh package)
# --------------------------------------------------------------------------- #

RES = 0.05


def _free_grid(b: scenes.BuiltScene, level: float, radius: float, climb: float = MAX_CLIMB):
    """Cells (0.05 m) standable at height ``level`` and > radius from anything
    taller than ``climb`` at body height or any drop; returns (free, x0, y0)."""
    (x0, y0, _), (x1, y1, _) = b.scene.bounds
    nx, ny = int(round((x1 - x0) / RES)), int(round((y1 - y0) / RES))
    ground = np.zeros((nx, ny), bool)
    blocked = np.zeros((nx, ny), bool)

    def cells(bounds):
        i0 = int(math.floor((bounds[0][0] - x0) / RES + 1e-6))
        i1 = int(math.ceil((bounds[1][0] - x0) / RES - 1e-6))
        j0 = int(math.floor((bounds[0][1] - y0) / RES + 1e-6))
        j1 = int(math.ceil((bounds[1][1] - y0) / RES - 1e-6))
        return slice(max(i0, 0), i1), slice(max(j0, 0), j1)

    kinds = _kind(b.info)
    for gname, geom in b.scene.geometry.items():
        lo, hi = geom.bounds
        if abs(hi[2] - level) < 1e-6 and kinds[gname] in ("floor", "slab", "stairs"):
            ground[cells(geom.bounds)] = True
    for gname, geom in b.scene.geometry.items():
        lo, hi = geom.bounds
        if hi[2] > level + climb and lo[2] < level + AGENT_HEIGHT:
            blocked[cells(geom.bounds)] = True
    ok = ground & ~blocked
    dist = ndimage.distance_transform_edt(ok) * RES
    return dist > radius, x0, y0


def _cell(p, x0, y0):
    return int((p[0] - x0) / RES), int((p[1] - y0) / RES)


def _component_of(free, ij):
    labels, _ = ndimage.label(free)
    lab = labels[ij]
    assert lab != 0, f"point cell {ij} is not free"
    return labels == lab


def _assert_rooms_reached(reach, rooms, floor: str, x0, y0) -> None:
    """Every room of ``floor`` has a cell in the reachable set ``reach``."""
    for room in rooms:
        if room["floor"] != floor:
            continue
        i0, j0 = _cell((room["xmin"], room["ymin"]), x0, y0)
        i1, j1 = _cell((room["xmax"], room["ymax"]), x0, y0)
        assert reach[i0:i1, j0:j1].any(), room["name"]


@pytest.mark.parametrize("radius", [AGENT_RADIUS, 0.45])
def test_apartment_all_rooms_reachable(built, radius):
    """With the agent's 0.3 m radius, and with a 0.9 m wide body (>= 1 m passages
    less tolerance), every room and the goal connect to the start."""
    b = built["apartment"]
    free, x0, y0 = _free_grid(b, 0.0, radius)
    reach = _component_of(free, _cell(b.info["start"]["position"], x0, y0))
    assert reach[_cell(b.info["goals"]["simple_nav"], x0, y0)]
    for room in b.info["features"]["rooms"]:
        i0, j0 = _cell((room["xmin"], room["ymin"]), x0, y0)
        i1, j1 = _cell((room["xmax"], room["ymax"]), x0, y0)
        assert reach[i0:i1, j0:j1].sum() * RES**2 > 4.0, room["name"]
    assert len(b.info["features"]["rooms"]) >= 4


def test_apartment_passages_and_doorways(built):
    """Furniture pieces touch a wall / each other or keep >= 1 m; doorway gaps in
    the walls are 0.9-1.2 m wide."""
    b = built["apartment"]
    kinds = _kind(b.info)
    rects = {
        n: (g.bounds[0][0], g.bounds[0][1], g.bounds[1][0], g.bounds[1][1])
        for n, g in b.scene.geometry.items()
        if kinds[n] in ("wall", "furniture")
    }
    names = sorted(rects)
    furniture = [n for n in names if kinds[n] == "furniture"]
    def room_of(r):
        cx, cy = (r[0] + r[2]) / 2, (r[1] + r[3]) / 2
        rooms = b.info["features"]["rooms"]
        return next(m["name"] for m in rooms if m["xmin"] <= cx <= m["xmax"] and m["ymin"] <= cy <= m["ymax"])

    def touches_interior(r, room):  # room interior: wall centre lines moved in by half a wall
        return (r[0] < room["xmax"] - 0.04 and r[2] > room["xmin"] + 0.04
                and r[1] < room["ymax"] - 0.04 and r[3] > room["ymin"] + 0.04)

    rooms = {m["name"]: m for m in b.info["features"]["rooms"]}
    for i, a in enumerate(furniture):
        room = rooms[room_of(rects[a])]
        for c in names:
            if c == a or (kinds[c] == "furniture" and furniture.index(c) < i):
                continue
            if kinds[c] == "furniture" and room_of(rects[c]) != room["name"]:
                continue
            if kinds[c] == "wall" and not touches_interior(rects[c], room):
                continue
            ra, rc = rects[a], rects[c]
            gap = math.hypot(max(ra[0] - rc[2], rc[0] - ra[2], 0), max(ra[1] - rc[3], rc[1] - ra[3], 0))
            assert gap < 1e-6 or gap >= 1.0 - 1e-6, f"{a} - {c}: {gap:.2f} m"
    # every room has furniture in it
    for room in b.info["features"]["rooms"]:
        inside = [
            n for n in furniture
            if room["xmin"] <= (rects[n][0] + rects[n][2]) / 2 <= room["xmax"]
            and room["ymin"] <= (rects[n][1] + rects[n][3]) / 2 <= room["ymax"]
        ]
        assert len(inside) >= 2, room["name"]
    # doorway widths measured on the walls
    walls = [rects[n] for n in names if kinds[n] == "wall"]
    for d in b.info["features"]["doorways"]:
        cx, cy, _ = d["center"]
        s = np.arange(-1.0, 1.0, 0.01)
        pts = np.c_[cx + s, np.full_like(s, cy)] if d["axis"] == "y" else np.c_[np.full_like(s, cx), cy + s]
        in_wall = np.array([any(w[0] < x < w[2] and w[1] < y < w[3] for w in walls) for x, y in pts])
        assert not in_wall[len(s) // 2], d
        # contiguous free run through the centre
        mid = len(s) // 2
        lo = mid
        while lo > 0 and not in_wall[lo - 1]:
            lo -= 1
        hi = mid
        while hi < len(s) - 1 and not in_wall[hi + 1]:
            hi += 1
        width = (hi - lo + 1) * 0.01
        assert 0.9 - 0.015 <= width <= 1.2 + 0.015, (d, width)
        assert width == pytest.approx(d["width"], abs=0.015)


def test_house_floors_connected(built):
    b = built["two_story_house"]
    feats = b.info["features"]
    st = feats["stairs"]
    free0, x0, y0 = _free_grid(b, 0.0, AGENT_RADIUS)
    reach0 = _component_of(free0, _cell(b.info["start"]["position"], x0, y0))
    foot = (st["bottom_xy"][0] - 0.35, st["bottom_xy"][1])
    assert reach0[_cell(foot, x0, y0)], "stair foot not reachable on the ground floor"
    _assert_rooms_reached(reach0, feats["rooms"], "ground", x0, y0)
    up = b.info["floors"][1]["height"]
    free1, x0, y0 = _free_grid(b, up, AGENT_RADIUS)
    top = (st["top_xy"][0] + 0.1, st["top_xy"][1])
    reach1 = _component_of(free1, _cell(top, x0, y0))
    assert reach1[_cell(b.info["goals"]["upper_room"], x0, y0)]
    _assert_rooms_reached(reach1, feats["rooms"], "upper", x0, y0)


# --------------------------------------------------------------------------- #
# special geometry
# --------------------------------------------------------------------------- #


def test_house_stairs(built):
    b = built["two_story_house"]
    info, mesh = b.info, _mesh(b.scene)
    st = info["features"]["stairs"]
    up = next(f["height"] for f in info["floors"] if f["name"] == "upper")
    assert up == pytest.approx(8 * 0.21)
    kinds = _kind(info)
    steps = sorted(
        (g for n, g in b.scene.geometry.items() if kinds[n] == "stairs"), key=lambda g: g.bounds[1][2]
    )
    assert len(steps) == 8
    tops = np.array([g.bounds[1][2] for g in steps])
    assert np.allclose(tops, 0.21 * np.arange(1, 9))
    assert np.allclose(st["tread_heights"], tops)
    # geometry seen from above along the flight's centre line
    yc = 0.5 * (steps[0].bounds[0][1] + steps[0].bounds[1][1])
    xs = np.array([0.5 * (g.bounds[0][0] + g.bounds[1][0]) for g in steps])
    z = _cast_down(mesh, np.c_[xs, np.full(8, yc)], up + 3.0)
    assert np.allclose(z, 0.21 * np.arange(1, 9), atol=1e-4)
    assert np.all(np.diff(xs) > 0) and np.allclose(np.diff(xs), 0.3, atol=0.02)  # treads ~0.3 m
    width = steps[0].bounds[1][1] - steps[0].bounds[0][1]
    assert width == pytest.approx(1.2) and st["width"] == pytest.approx(width)
    # >= 0.6 m free above every tread
    assert np.all(_cast_up(mesh, np.c_[xs, np.full(8, yc), z + 1e-3]) >= 0.6)
    # the 8th tread is flush with the upper floor just past it
    past = _cast_down(mesh, [[steps[-1].bounds[1][0] + 0.2, yc]], up + 3.0)[0]
    assert past == pytest.approx(up, abs=1e-4)
    # guarded sides: something standing above the tread height on both sides of the flight
    for side_y in (steps[0].bounds[0][1] - 0.05, steps[0].bounds[1][1] + 0.05):
        zs = _cast_down(mesh, np.c_[xs, np.full(8, side_y)], up + 3.0)
        assert np.all(zs > up + 0.5), f"open stair side at y={side_y}"
    assert st["bottom_xy"][0] == pytest.approx(steps[0].bounds[0][0])
    assert st["top_xy"][0] == pytest.approx(steps[-1].bounds[1][0])


def test_house_upper_slab_clearance_and_edges(built):
    b = built["two_story_house"]
    mesh = _mesh(b.scene)
    kinds = _kind(b.info)
    slabs = [g for n, g in b.scene.geometry.items() if kinds[n] == "slab"]
    assert slabs
    for g in slabs:
        thick = g.bounds[1][2] - g.bounds[0][2]
        assert 0.1 - 1e-9 <= thick <= 0.15 + 1e-9
        assert g.bounds[0][2] >= 1.4
    # ground-floor clearance: the slab is >= 1.4 m above the floor everywhere in the
    # ground rooms, and nothing at all is above the start
    slab_mesh = trimesh.util.concatenate(slabs)
    for room in b.info["features"]["rooms"]:
        if room["floor"] == "ground":
            gx, gy = np.meshgrid(np.linspace(room["xmin"] + 0.1, room["xmax"] - 0.1, 9),
                                 np.linspace(room["ymin"] + 0.1, room["ymax"] - 0.1, 9))
            pts = np.c_[gx.ravel(), gy.ravel(), np.full(gx.size, 0.01)]
            assert np.all(_cast_up(slab_mesh, pts) >= 1.4 - 0.01 - 1e-9), room["name"]
    assert _cast_up(mesh, [np.add(b.info["start"]["position"], [0, 0, 0.01])])[0] >= 1.4
    # upper-floor edges: nothing walkable at 1.68 is next to a drop without a wall/railing
    up = b.info["floors"][1]["height"]
    stand, x0, y0 = _free_grid(b, up, 0.0)  # cells at 1.68 with no blocker at body height
    edge = np.zeros_like(stand)
    edge[:-1] |= stand[:-1] & ~stand[1:]
    edge[1:] |= stand[1:] & ~stand[:-1]
    edge[:, :-1] |= stand[:, :-1] & ~stand[:, 1:]
    edge[:, 1:] |= stand[:, 1:] & ~stand[:, :-1]
    ei, ej = np.nonzero(edge)
    pts = np.c_[x0 + (ei + 0.5) * RES, y0 + (ej + 0.5) * RES]
    for dx, dy in ((RES, 0), (-RES, 0), (0, RES), (0, -RES)):
        nb = pts + [dx, dy]
        z = _cast_down(mesh, nb, up + 3.0)
        # a neighbour of a standable cell is either standable, blocked above, or a step
        # of the staircase (climbable); never a bare drop
        drop = z < up - MAX_CLIMB - 1e-6
        assert not drop.any(), f"upper floor edge over a drop at {nb[drop][:3]}"


def test_house_ramp(built):
    b = built["two_story_house"]
    info, mesh = b.info, _mesh(b.scene)
    rp = info["features"]["ramp"]
    kinds = _kind(info)
    ramp = next(g for n, g in b.scene.geometry.items() if kinds[n] == "ramp")
    (rx0, ry0, _), (rx1, ry1, rz1) = ramp.bounds
    assert ry1 - ry0 >= 1.2 - 1e-9
    yc = 0.5 * (ry0 + ry1)
    xs = np.linspace(rx0 + 0.05, rx1 - 0.05, 25)
    z = _cast_down(mesh, np.c_[xs, np.full_like(xs, yc)], 3.0)
    slope = np.polyfit(xs, z, 1)[0]
    assert math.degrees(math.atan(slope)) == pytest.approx(15.0, abs=0.5)
    assert rp["angle_deg"] == pytest.approx(15.0)
    # continuous from the floor onto the platform: no step > 0.2 m along the line
    line = np.linspace(rx0 - 0.5, rx1 + 0.8, 200)
    zl = _cast_down(mesh, np.c_[line, np.full_like(line, yc)], 3.0)
    assert zl[0] == pytest.approx(0.0, abs=1e-6)
    assert zl[-1] == pytest.approx(0.4, abs=1e-6) == pytest.approx(rz1)
    assert np.max(np.abs(np.diff(zl))) < 0.05
    plat = info["goals"]["platform"]
    assert _cast_down(mesh, plat[:2], 3.0)[0] == pytest.approx(0.4)
    assert rp["from"][0] == pytest.approx(rx0) and rp["to"][0] == pytest.approx(rx1)
    assert rp["rise"] == pytest.approx(rz1)


def test_house_stair_path_estimate(built):
    """Hand estimate recorded in the sidecar: start -> stairs -> upper_room ~ 14.4 m;
    recompute it from the waypoints and check its ends and the stair leg."""
    info = built["two_story_house"].info
    f = info["features"]
    est = f["stair_path_length_estimate"]
    assert est == pytest.approx(14.38, abs=0.3)
    wp = np.array(f["stair_path_waypoints"])
    assert np.allclose(wp[0], info["start"]["position"])
    assert np.allclose(wp[-1], info["goals"]["upper_room"])
    poly = np.linalg.norm(np.diff(wp, axis=0), axis=1).sum()
    # the estimate rounds one polyline corner with a quarter circle of the agent radius
    assert poly - 0.2 < est < poly + 0.5
    # straight-line distance is a lower bound
    assert est > np.linalg.norm(wp[-1] - wp[0])


def test_corridor_obstacle_spans_inner_width(built):
    b = built["obstacle_corridor"]
    g = b.scene.geometry
    kinds = _kind(b.info)
    obstacle = next(v for n, v in g.items() if kinds[n] == "obstacle")
    walls = [v for n, v in g.items() if kinds[n] == "wall"]
    (ox0, oy0, oz0), (ox1, oy1, oz1) = obstacle.bounds
    # the long side walls: the ones spanning the corridor's length
    side = [w for w in walls if w.bounds[1][0] - w.bounds[0][0] > 5.0]
    assert len(side) == 2
    inner_lo = min(w.bounds[1][1] for w in side)
    inner_hi = max(w.bounds[0][1] for w in side)
    assert inner_hi - inner_lo == pytest.approx(1.5)
    assert (oy0, oy1) == (pytest.approx(inner_lo), pytest.approx(inner_hi))
    assert oz1 - oz0 == pytest.approx(0.2) and ox1 - ox0 == pytest.approx(0.4)
    assert 0.5 * (ox0 + ox1) == pytest.approx(5.0, abs=0.5)
    ob = b.info["features"]["obstacle"]
    assert ob["height"] == pytest.approx(0.2) and ob["depth"] == pytest.approx(0.4)
    s, goal = b.info["start"]["position"], b.info["goals"]["far_end"]
    assert s[0] < ox0 < ox1 < goal[0]
    # the obstacle (0.2 m) is below the 0.22 m climb limit: start and goal connect ...
    free, x0, y0 = _free_grid(b, 0.0, AGENT_RADIUS)
    labels, _ = ndimage.label(free)
    assert labels[_cell(s, x0, y0)] != 0
    assert labels[_cell(s, x0, y0)] == labels[_cell(goal, x0, y0)]
    # ... and only over it: an agent that cannot climb 0.2 m finds no way around
    free, x0, y0 = _free_grid(b, 0.0, AGENT_RADIUS, climb=0.1)
    labels, _ = ndimage.label(free)
    assert labels[_cell(s, x0, y0)] != labels[_cell(goal, x0, y0)]


# --------------------------------------------------------------------------- #
# files
# --------------------------------------------------------------------------- #


def _assert_same_geometry(loaded: trimesh.Scene, built: scenes.BuiltScene, atol=1e-5):
    lv, bv = _world_vertices(loaded), _world_vertices(built.scene)
    assert set(lv) == set(bv)
    for k in bv:
        assert lv[k].shape == bv[k].shape, k
        assert np.allclose(lv[k], bv[k], atol=atol), k


def test_glb_round_trip(tmp_path, built):
    for name in scenes.SHIPPED_SCENES:
        b = built[name]
        paths = scenes.write(b, tmp_path)
        assert paths["glb"].stat().st_size < 1_000_000
        loaded = scenes.load(paths["glb"])
        assert np.allclose(loaded.bounds, b.scene.bounds, atol=1e-5)
        _assert_same_geometry(loaded, b)
        colors = {o["name"]: o["color"] for o in b.info["objects"]}
        for gname, geom in loaded.geometry.items():
            vc = np.asarray(geom.visual.vertex_colors)
            assert np.all(vc == colors[gname]), gname
        # the file itself is y-up: read without conversion the height is on +y
        raw = scenes.load(paths["glb"], up_axis="z")
        assert raw.bounds[1][1] == pytest.approx(b.scene.bounds[1][2], abs=1e-5)
        assert raw.bounds[0][2] == pytest.approx(-b.scene.bounds[1][1], abs=1e-5)
        assert scenes.load_info(paths["glb"]) == b.info
        assert json.loads(paths["json"].read_text()) == b.info


def _strip_version(info: dict) -> dict:
    info = json.loads(json.dumps(info))
    info["generator"].pop("armp_nav_version", None)
    return info


@pytest.mark.parametrize("name", scenes.SHIPPED_SCENES)
def test_shipped_files_match_build(built, name):
    """Fails when the builders change without `armp-nav scenes build` being rerun."""
    glb = scenes.SCENES_DIR / f"{name}.glb"
    assert glb.is_file(), f"{glb} missing: run `armp-nav scenes build`"
    assert glb.stat().st_size < 1_000_000
    assert scenes.resolve(name) == glb
    _assert_same_geometry(scenes.load(name), built[name])
    assert _strip_version(scenes.load_info(name)) == _strip_version(built[name].info)


def test_load_in_memory_objects(built):
    b = built["obstacle_corridor"]
    sc = scenes.load(b.scene)
    assert sc is not b.scene and np.allclose(sc.bounds, b.scene.bounds)
    box = trimesh.creation.box(bounds=[[0, 0, 0], [1, 2, 3]])
    assert np.allclose(scenes.load(box).bounds, box.bounds)
    yup = scenes.load(box, up_axis="y")
    assert np.allclose(yup.bounds, [[0, -3, 0], [1, 0, 2]])
    assert np.allclose(box.bounds, [[0, 0, 0], [1, 2, 3]])  # input untouched


# --------------------------------------------------------------------------- #
# loading errors
# --------------------------------------------------------------------------- #


def test_resolve_unknown_name_lists_shipped():
    with pytest.raises(UnknownSceneError) as e:
        scenes.resolve("nope")
    for n in scenes.SHIPPED_SCENES:
        assert n in str(e.value)
    with pytest.raises(UnknownSceneError, match="did you mean 'apartment'"):
        scenes.resolve("apartmnt")
    with pytest.raises(UnknownSceneError):
        scenes.build("nope")
    with pytest.raises(UnknownSceneError):
        scenes.load("nope")


def test_missing_path_raises_file_not_found(tmp_path):
    missing = tmp_path / "no_such_scene.glb"
    for arg in (missing, str(missing), "no_such_dir/scene.obj"):
        with pytest.raises(FileNotFoundError) as e:
            scenes.load(arg)
        assert "no_such" in str(e.value)
    with pytest.raises(SceneFileError):
        scenes.resolve(tmp_path)  # a folder


@pytest.mark.parametrize("content", [b"", b"this is not a mesh\n\x00\x01garbage", b"v 0 0 0\n"])
def test_bad_obj_raises_value_error_with_path(tmp_path, content):
    p = tmp_path / "bad_scene.obj"
    p.write_bytes(content)
    with pytest.raises(ValueError) as e:
        scenes.load(p)
    assert str(p) in str(e.value)


def test_y_up_obj_comes_out_z_up(tmp_path):
    # a box 1 (x) by 2 (y, "left") by 3 (z, up) in z-up terms, written as y-up coordinates
    z_up = trimesh.creation.box(bounds=[[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]])
    y_up = z_up.copy()
    y_up.apply_transform(np.linalg.inv(scenes.Y_UP_TO_Z_UP))  # (x, y, z) -> (x, z, -y)
    assert np.allclose(y_up.bounds, [[0, 0, -2], [1, 3, 0]])
    p = tmp_path / "yup_box.obj"
    y_up.export(str(p))
    loaded = scenes.load(p, up_axis="y")
    assert np.allclose(loaded.bounds, z_up.bounds, atol=1e-6)
    as_z = scenes.load(p)  # OBJ defaults to z-up: no conversion
    assert np.allclose(as_z.bounds, y_up.bounds, atol=1e-6)


def test_load_info_fallbacks(tmp_path, built):
    box = trimesh.creation.box(bounds=[[0, 0, 0], [1, 1, 1]])
    p = tmp_path / "plain.obj"
    box.export(str(p))
    assert scenes.load_info(p) == {"name": "plain", "floors": [], "start": None, "goals": {}}
    (tmp_path / "plain.json").write_text(json.dumps({"name": "plain", "goals": {"g": [0, 0, 0]}}))
    assert scenes.load_info(p)["goals"] == {"g": [0, 0, 0]}
    (tmp_path / "plain.json").write_text("{not json")
    with pytest.raises(SceneFileError, match="plain.json"):
        scenes.load_info(p)


# --------------------------------------------------------------------------- #
# build_all and the command line
# --------------------------------------------------------------------------- #


def test_build_all_no_bake(tmp_path, built):
    out = scenes.build_all(tmp_path, names=["obstacle_corridor"], bake=False, progress=False)
    assert out == [tmp_path / "obstacle_corridor.glb", tmp_path / "obstacle_corridor.json"]
    _assert_same_geometry(scenes.load(out[0]), built["obstacle_corridor"])
    with pytest.raises(UnknownSceneError):
        scenes.build_all(tmp_path, names=["nope"], bake=False, progress=False)


def test_cli_scenes_build_and_list(tmp_path, capsys):
    from armp_nav.cli import scenes as cmd

    parser = argparse.ArgumentParser(prog="armp-nav")
    cmd.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(
        ["scenes", "build", "--out", str(tmp_path), "--names", "apartment", "--no-bake", "--quiet"]
    )
    assert args.func(args) == 0
    assert (tmp_path / "apartment.glb").is_file() and (tmp_path / "apartment.json").is_file()
    args = parser.parse_args(["scenes", "list", "--dir", str(tmp_path)])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "apartment" in out and "glb json" in out and "(not built)" in out
    args = parser.parse_args(["scenes"])
    assert args.func(args) == 2


def test_scenes_dir_env_override(tmp_path):
    env = dict(os.environ, ARMP_NAV_SCENES_DIR=str(tmp_path))
    code = (
        "from armp_nav import scenes\n"
        "print(scenes.SCENES_DIR); print(scenes.resolve('apartment'))\n"
        "try:\n    scenes.load('apartment')\nexcept FileNotFoundError as e:\n    print('missing', 'scenes build' in str(e))\n"
        "print(scenes.load_info('apartment') == scenes.build('apartment').info)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    lines = res.stdout.splitlines()
    assert Path(lines[0]) == tmp_path and Path(lines[1]) == tmp_path / "apartment.glb"
    assert lines[2] == "missing True"  # a shipped name whose file is absent says how to make it
    assert lines[3] == "True"  # the sidecar falls back to the in-memory build


def test_default_scenes_dir_is_repo_scenes():
    if os.environ.get("ARMP_NAV_SCENES_DIR"):
        pytest.skip("overridden")
    assert scenes.SCENES_DIR == Path(scenes.__file__).resolve().parents[2] / "scenes"  # armp_nav/scenes/__init__.py


def _shipped_navmesh(name: str):
    import navmesh

    p = scenes.SCENES_DIR / f"{name}.navmesh"
    assert p.is_file(), f"no baked {p}: run `armp-nav scenes build`"
    return navmesh.NavMesh.load(p)


@pytest.mark.parametrize("name", scenes.SHIPPED_SCENES)
def test_shipped_navmesh_connects_start_and_goals(name):
    nm = _shipped_navmesh(name)
    info = scenes.load_info(name)
    start = np.array(info["start"]["position"])
    assert nm.is_navigable(start)
    for goal, p in info["goals"].items():
        p = np.array(p)
        assert nm.is_navigable(p), goal
        d = nm.geodesic_distance(start, p)
        assert np.isfinite(d) and d >= np.linalg.norm(p - start) - 1e-6, goal
    if name == "two_story_house":
        d = nm.geodesic_distance(start, np.array(info["goals"]["upper_room"]))
        assert d == pytest.approx(info["features"]["stair_path_length_estimate"], abs=0.5)


@pytest.mark.parametrize("name", scenes.SHIPPED_SCENES)
def test_shipped_navmesh_matches_fresh_bake(built, name):
    """The shipped navmesh answers like a fresh bake of the current geometry
    (stale after a scene or bake change until `armp-nav scenes build` is rerun)."""
    import navmesh

    shipped = _shipped_navmesh(name)
    fresh = navmesh.bake(built[name].scene, navmesh.NavMeshSettings())
    rng = np.random.default_rng(0)
    pts = np.concatenate([fresh.sample_points(500, rng), shipped.sample_points(500, rng)])
    assert np.array_equal(fresh.is_navigable(pts), shipped.is_navigable(pts))


def test_build_all_bakes_plain_navmesh_name(tmp_path):
    import navmesh

    out = scenes.build_all(tmp_path, names=["obstacle_corridor"], bake=True, progress=False)
    assert out[-1] == tmp_path / "obstacle_corridor.navmesh" and out[-1].is_file()
    assert not list(tmp_path.glob("*.npz"))
    nm = navmesh.NavMesh.load(out[-1])
    info = scenes.load_info(out[0])
    d = nm.geodesic_distance(np.array(info["start"]["position"]), np.array(info["goals"]["far_end"]))
    assert d == pytest.approx(8.0, abs=0.3)  # straight over the 0.2 m obstacle


def test_scenes_reachable_right_after_import_armp_nav():
    """``armp_nav.scenes`` works after a bare ``import armp_nav`` and is imported on first use."""
    code = (
        "import sys, armp_nav\n"
        "print('armp_nav.scenes' in sys.modules)\n"
        "print(armp_nav.scenes.resolve('apartment').name, 'armp_nav.scenes' in sys.modules)\n"
        "print('scenes' in dir(armp_nav) or 'scenes' in armp_nav.__all__)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.splitlines() == ["False", "apartment.glb True", "True"]
