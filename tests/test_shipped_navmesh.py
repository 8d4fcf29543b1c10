"""The shipped scenes' navmeshes: what the paper's scenarios need of them."""

from __future__ import annotations

import numpy as np
import pytest

import navmesh
from armp_nav import scenes


@pytest.fixture(scope="module", params=scenes.SHIPPED_SCENES)
def shipped(request):
    name = request.param
    return name, navmesh.NavMesh.load(scenes.SCENES_DIR / f"{name}.navmesh"), scenes.load_info(name)


def test_one_main_island_holds_start_goals_and_nearly_all_area(shipped):
    name, nm, info = shipped
    isl = nm.cell_islands()
    main_area = (isl == 0).sum() * nm.cell_size**2
    assert main_area >= 0.95 * nm.navigable_area, name
    # the rest are furniture tops and the floor under a bed, each small
    other = np.bincount(isl)[1:] * nm.cell_size**2
    assert (other < 3.0).all(), (name, other)
    assert nm.get_island(info["start"]["position"]) == 0
    for goal, p in info["goals"].items():
        assert nm.get_island(p) == 0, (name, goal)


def test_every_room_is_on_the_main_island(shipped):
    name, nm, info = shipped
    floors = {f["name"]: f["height"] for f in info["floors"]}
    for room in info["features"].get("rooms", []):
        c = [(room["xmin"] + room["xmax"]) / 2, (room["ymin"] + room["ymax"]) / 2, floors[room["floor"]]]
        # some point of the room within 1 m of its centre is on the main island
        rng = np.random.default_rng(0)
        pts = np.asarray(c) + np.column_stack([rng.uniform(-1, 1, (200, 2)), np.zeros(200)])
        assert (nm.get_island(pts) == 0).any(), (name, room["name"])


def test_house_stairs_connect_the_floors():
    nm = navmesh.NavMesh.load(scenes.SCENES_DIR / "two_story_house.navmesh")
    info = scenes.load_info("two_story_house")
    start = np.array(info["start"]["position"])
    goal = np.array(info["goals"]["upper_room"])
    p = nm.find_path(start, goal)
    assert p.found
    assert p.points[0, 2] == pytest.approx(0.0, abs=1e-6) and p.points[-1, 2] == pytest.approx(1.68, abs=1e-6)
    # the paper's stair scenario: about 14.4 m, and the climb happens on the stairs
    assert p.geodesic_distance == pytest.approx(14.4, abs=0.4)
    st = info["features"]["stairs"]
    climbing = (p.points[:, 2] > 0.05) & (p.points[:, 2] < 1.63)
    assert climbing.sum() >= 6  # a point at (nearly) every riser
    heights = nm.height_at(np.column_stack([p.points[climbing, :2], p.points[climbing, 2]]))
    assert np.all(np.isfinite(heights))
    assert st["steps"] == 8 and st["rise"] == pytest.approx(0.21)


def test_house_ramp_reaches_the_platform():
    nm = navmesh.NavMesh.load(scenes.SCENES_DIR / "two_story_house.navmesh")
    info = scenes.load_info("two_story_house")
    p = nm.find_path(info["start"]["position"], info["goals"]["platform"])
    assert p.found and p.points[-1, 2] == pytest.approx(0.4, abs=1e-6)


def test_corridor_obstacle_is_the_only_way_on():
    info = scenes.load_info("obstacle_corridor")
    start, goal = np.array(info["start"]["position"]), np.array(info["goals"]["far_end"])
    nm = navmesh.NavMesh.load(scenes.SCENES_DIR / "obstacle_corridor.navmesh")
    p = nm.find_path(start, goal)
    assert p.found
    t = np.linspace(0, 1, 400)[:, None]
    dense = np.concatenate([a * (1 - t) + b * t for a, b in zip(p.points[:-1], p.points[1:])])
    assert nm.height_at(dense).max() == pytest.approx(0.2, abs=0.01)  # over the top
    # with a climb below the obstacle's height the corridor is cut in two
    low = navmesh.bake(scenes.load("obstacle_corridor"), navmesh.NavMeshSettings(agent_max_climb=0.15))
    assert not low.find_path(start, goal).found
    assert low.get_island(start) != low.get_island(goal)


def test_apartment_simple_navigation_goal():
    info = scenes.load_info("apartment")
    start, goal = np.array(info["start"]["position"]), np.array(info["goals"]["simple_nav"])
    np.testing.assert_allclose(goal - start, [19.0, 10.0, 0.0])
    nm = navmesh.NavMesh.load(scenes.SCENES_DIR / "apartment.navmesh")
    assert nm.find_path(start, goal).geodesic_distance >= np.hypot(19, 10)


@pytest.mark.parametrize("scene", ["two_story_house", "apartment"])
def test_geodesics_from_reflex_corners_and_wall_edges_are_consistent(scene):
    """A robot that walks to a path's bend stands on a reflex corner, or on the navmesh's
    edge beside it: find_path and distance_to must agree there and stay 1-Lipschitz.
    (Regression: at a corner of the house's stair top find_path doubled back to a
    neighbouring corner, 7.54 m instead of 7.32, and distance_to said inf 1 cm away,
    which left the oracle agent turning on the spot.)"""
    nm = navmesh.NavMesh.load(scenes.SCENES_DIR / f"{scene}.navmesh")
    g = nm._corner_graph
    rng = np.random.default_rng(0)
    main = np.bincount(g.island).argmax()
    corners = g.xyz[g.island == main]
    goals = nm.sample_points(3, rng=rng)
    pts = [corners[rng.choice(len(corners), 25, replace=False)]]
    for scale in (1e-7, 1e-3, 1e-2):  # around the corners, onto their edges and off them
        off = rng.normal(size=(25, 3)) * scale
        off[:, 2] = 0.0
        pts.append(corners[rng.choice(len(corners), 25, replace=False)] + off)
    pts = np.vstack(pts)
    cs = nm.grid.cell_size
    edge = pts.copy()  # exactly on the cell border beside the corner
    edge[:, 1] = nm.grid.origin[1] + np.round((edge[:, 1] - nm.grid.origin[1]) / cs) * cs
    pts = np.vstack([pts, edge])
    pts = pts[np.isfinite(nm.height_at(pts))]
    assert len(pts) > 100
    for goal in goals:
        f = nm.distance_to(goal)
        for p in pts:
            fp = nm.find_path(p, goal)
            d = f(p)
            assert np.isfinite(fp.geodesic_distance) and np.isfinite(d), (p, goal)
            assert d == pytest.approx(fp.geodesic_distance, abs=1e-6), (p, goal)
            # no doubling back: the path never returns to the start once it has left it
            q = fp.points
            for k in range(2, len(q)):
                assert np.linalg.norm(q[k, :2] - q[0, :2]) > 1e-6 or np.allclose(q[:k, :2], q[0, :2]), (p, goal)
        # the triangle inequality between nearby points (a corner's two sides included)
        nb = pts + np.array([3e-3, -2e-3, 0.0])
        ok = np.isfinite(nm.height_at(nb)) & (np.abs(nm.height_at(nb) - nm.height_at(pts)) < 1e-3)
        for p, q in zip(pts[ok], nb[ok]):
            assert abs(f(p) - f(q)) <= nm.geodesic_distance(p, q) + 1e-9, (p, q, goal)


@pytest.mark.parametrize("scene", ["two_story_house", "apartment"])
def test_distance_to_closest_obstacle_is_exact(scene):
    """Against every boundary edge of the point's level (the constraint shortcut in the
    ARMP planner relies on it as a lower bound; the 6-nearest-midpoint version was 5 cm
    over on 3 of 400 apartment points)."""
    nm = navmesh.NavMesh.load(scenes.SCENES_DIR / f"{scene}.navmesh")
    pts = nm.sample_points(400, rng=np.random.default_rng(1))
    d = nm.distance_to_closest_obstacle(pts)
    _, ea, eb, ez = nm._boundary
    ab = eb - ea
    for p, got in zip(pts, d):
        t = np.clip(((p[:2] - ea) * ab).sum(1) / (ab * ab).sum(1), 0, 1)
        dd = np.linalg.norm(ea + t[:, None] * ab - p[:2], axis=1)
        dd = np.where(np.abs(ez - p[2]) <= nm.settings.agent_height, dd, np.inf)
        assert got == pytest.approx(min(dd.min(), 2.0), abs=1e-12)


# ----------------------------------------------------------------------------- the numba kernels against the old code


def test_queries_match_the_old_implementation(shipped):
    """Every point query (height_at, is_navigable, get_island, snap_point,
    distance_to_closest_obstacle, try_step, try_step_no_sliding, segments_navigable, the
    distance_to callable) gives the pre-numba code's answer to the last bit on 4000
    awkward points (near and on walls, on stairs, between layers, off the grid, on cell
    borders) -- except snap_point, which may now find a nearer point than the old k=8
    candidates (checked against brute force over every cell), and the distance of such
    a point."""
    from oracles.navmesh_reference import compare, probe_ends, probe_points, reference

    name, nm, info = shipped
    ref = reference(nm)
    rng = np.random.default_rng(7)
    pts = probe_points(nm, 4000, rng)
    ends = probe_ends(nm, pts, rng)
    goals = [info["start"]["position"], *list(info["goals"].values())[:2]]
    assert compare(nm, ref, pts, ends, goals, walk_n=250) == [], name
    # the corner graph (built with the new _locate) is the old one
    g, h = nm._corner_graph, ref._corner_graph
    assert np.array_equal(g.xyz, h.xyz) and np.array_equal(g.dist, h.dist), name


def test_surface_heights_match_embree_and_the_numpy_test(shipped):
    """SurfaceHeights.below (numba, bucketed) gives embree's heights on random points and,
    on triangle edges (box scenes: round coordinates), where embree's float32 test may
    fall through a closed face's edge, the exact numpy test's."""
    from navmesh.kernels import SurfaceArrays
    from navmesh.raycast import SurfaceHeights
    from oracles.navmesh_reference.raycast import SurfaceHeights as OldSurfaceHeights

    name, nm, _ = shipped
    sc = scenes.load(name)
    new = SurfaceHeights(sc)
    assert isinstance(new.kernel_view, SurfaceArrays)  # the compiled bucketed test
    exact = OldSurfaceHeights(sc, backend="numpy")
    rng = np.random.default_rng(3)
    lo, hi = nm.bounds
    n = 6000
    p = np.column_stack([rng.uniform(lo[0] - 0.5, hi[0] + 0.5, n), rng.uniform(lo[1] - 0.5, hi[1] + 0.5, n),
                         rng.uniform(lo[2] - 0.3, hi[2] + 1.5, n)])
    edges = p.copy()
    edges[:, :2] = np.round(edges[:, :2], 2)
    edges[: n // 2, 0] = p[: n // 2, 0]  # on one edge line, or on a corner
    z = new.below(p)
    try:
        embree = OldSurfaceHeights(sc, backend="embree").below(p)  # the pre-numba default
    except ImportError:
        embree = None
    for ref in ([embree] if embree is not None else []) + [exact.below(p)]:
        np.testing.assert_array_equal(np.isnan(z), np.isnan(ref))
        assert np.nanmax(np.abs(z - ref)) <= 1e-9
    if embree is not None:
        np.testing.assert_array_equal(z, embree)  # the same triangle, the same plane formula
    ze, re = new.below(edges), exact.below(edges)
    np.testing.assert_array_equal(np.isnan(ze), np.isnan(re))
    assert np.nanmax(np.abs(ze - re)) <= 1e-9
    for d in (0.0, 0.3, 1.0):
        a, b = new.below(p, max_distance=d), exact.below(p, max_distance=d)
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
    # a point over nothing, and few points (the per-call path)
    assert np.isnan(new.below([[lo[0] - 5.0, lo[1], 0.0]])).all()
    np.testing.assert_array_equal(new.below(p[:3]), z[:3])
