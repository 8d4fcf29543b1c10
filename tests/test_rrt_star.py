"""RRT* planner: optimality against an independent visibility-graph optimum, validity
by dense sampling, determinism, errors, and the navmesh adapter on a fake navmesh."""

from __future__ import annotations

import heapq
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from armp_nav.errors import DifferentIslandsError, InvalidConfigError, InvalidPlanningQueryError
from armp_nav.planning import GridMap2D, NavMeshSpace, RRTStar, RRTStarConfig, path_cost, three_wall_map

# ----------------------------------------------------------------- independent geometry


def rect_dist(p: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """Point (n,2) -> (n,k) distance to rectangles, written independently of the package."""
    out = np.empty((len(p), len(rects)))
    for k, (x0, y0, x1, y1) in enumerate(rects):
        cx = np.clip(p[:, 0], x0, x1)
        cy = np.clip(p[:, 1], y0, y1)
        out[:, k] = np.sqrt((p[:, 0] - cx) ** 2 + (p[:, 1] - cy) ** 2)
    return out


def dense_path_clearance(points: np.ndarray, rects: np.ndarray, step: float = 0.005) -> float:
    """Smallest distance to any rectangle over a dense sampling of a polyline."""
    worst = np.inf
    for a, b in zip(points[:-1], points[1:]):
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / step)) + 1)
        t = np.linspace(0, 1, n)[:, None]
        worst = min(worst, rect_dist(a + t * (b - a), rects).min())
    return worst


def segment_clearance_golden(a: np.ndarray, b: np.ndarray, rects: np.ndarray, iters: int = 60) -> np.ndarray:
    """(n,) min distance segment->rectangles by golden-section search (distance to a convex set is convex in t)."""
    best = np.full(len(a), np.inf)
    g = (np.sqrt(5) - 1) / 2
    for rect in rects:
        lo = np.zeros(len(a))
        hi = np.ones(len(a))
        f = lambda t: rect_dist(a + t[:, None] * (b - a), rect[None])[:, 0]  # noqa: E731
        for _ in range(iters):
            m1 = hi - g * (hi - lo)
            m2 = lo + g * (hi - lo)
            left = f(m1) < f(m2)
            hi = np.where(left, m2, hi)
            lo = np.where(left, lo, m1)
        best = np.minimum(best, np.minimum(f((lo + hi) / 2), np.minimum(f(np.zeros(len(a))), f(np.ones(len(a))))))
    return best


def visibility_optimum(start, goal, rects, radius, box, per_corner: int = 48) -> float:
    """Shortest path around disc-inflated rectangles: Dijkstra on a visibility graph whose
    vertices are start, goal, and fine samples of each rounded corner's arc."""
    verts = [np.asarray(start, float), np.asarray(goal, float)]
    rr = radius * (1 + 1e-6)
    for x0, y0, x1, y1 in rects:
        for (cx, cy), a0 in (((x1, y1), 0.0), ((x0, y1), np.pi / 2), ((x0, y0), np.pi), ((x1, y0), 1.5 * np.pi)):
            ang = a0 + np.linspace(0, np.pi / 2, per_corner)
            verts.extend(np.stack([cx + rr * np.cos(ang), cy + rr * np.sin(ang)], axis=1))
    v = np.asarray(verts)
    lo, hi = np.asarray(box[:2]) + radius, np.asarray(box[2:]) - radius
    inside = np.all((v >= lo - 1e-9) & (v <= hi + 1e-9), axis=1)
    v = v[inside]
    n = len(v)
    ii, jj = np.triu_indices(n, 1)
    clear = segment_clearance_golden(v[ii], v[jj], rects, iters=40)
    # arc chords dip ~r(1 - cos(dtheta/2)) into the disc: allow that sliver
    ok = clear >= radius - 1e-4
    w = np.linalg.norm(v[ii] - v[jj], axis=1)
    adj: list[list[tuple[int, float]]] = [[] for _ in range(n)]
    for a, b, c in zip(ii[ok], jj[ok], w[ok]):
        adj[a].append((b, c))
        adj[b].append((a, c))
    dist = np.full(n, np.inf)
    dist[0] = 0.0
    pq = [(0.0, 0)]
    while pq:
        d, u = heapq.heappop(pq)
        if d > dist[u]:
            continue
        for x, c in adj[u]:
            if d + c < dist[x]:
                dist[x] = d + c
                heapq.heappush(pq, (d + c, x))
    return float(dist[1])


@pytest.fixture(scope="module")
def wall_map():
    return three_wall_map()


@pytest.fixture(scope="module")
def optimum(wall_map):
    space, start, goal = wall_map
    return visibility_optimum(start, goal, space.rectangles, space.radius, space.bounds_xy)


# ----------------------------------------------------------------- 2D map


def test_visibility_optimum_is_sane(wall_map, optimum):
    space, start, goal = wall_map
    assert np.linalg.norm(goal - start) < optimum < 40.0


def test_path_is_collision_free_and_near_optimal(wall_map, optimum):
    space, start, goal = wall_map
    res = RRTStar(space, seed=3).plan(start, goal, max_iterations=6000)
    assert res.success
    np.testing.assert_allclose(res.points[0], start)
    np.testing.assert_allclose(res.points[-1], goal)
    assert dense_path_clearance(res.points, space.rectangles) >= space.radius - 1e-6
    assert np.all((res.points >= 0.3 - 1e-9) & (res.points <= np.array([19.7, 11.7]) + 1e-9))
    np.testing.assert_allclose(res.cost, path_cost(res.points))
    assert res.cost >= optimum - 1e-3
    assert res.cost <= 1.10 * optimum
    assert res.raw_cost >= res.cost - 1e-9  # smoothing never lengthens
    assert res.raw_cost <= 1.15 * optimum


def test_tree_edges_are_valid_and_tree_is_a_tree(wall_map):
    space, start, goal = wall_map
    res = RRTStar(space, seed=5).plan(start, goal, max_iterations=1500)
    nodes, parents = res.tree_nodes, res.tree_parents
    assert parents[0] == -1 and np.all(parents[1:] >= 0) and np.all(parents < len(nodes))
    clear = segment_clearance_golden(nodes[parents[1:]], nodes[1:], space.rectangles)
    assert np.all(clear >= space.radius - 1e-6)
    # every node reaches the root without a cycle
    p = parents.copy()
    p[0] = 0
    for _ in range(len(nodes)):
        p = p[p]
    assert np.all(p == 0)


def test_deterministic_per_seed(wall_map):
    space, start, goal = wall_map
    a = RRTStar(space, seed=11).plan(start, goal, max_iterations=800)
    b = RRTStar(space, seed=11).plan(start, goal, max_iterations=800)
    c = RRTStar(space, seed=12).plan(start, goal, max_iterations=800)
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.tree_nodes, b.tree_nodes)
    assert a.iterations == b.iterations == 800
    assert not np.array_equal(a.tree_nodes, c.tree_nodes)


class _Slowed:
    """A planning space whose every segment check takes ``seconds`` longer (a slow or busy
    machine); everything else is the wrapped space's."""

    def __init__(self, space, seconds: float) -> None:
        self._space, self._seconds = space, seconds

    def __getattr__(self, name):
        return getattr(self._space, name)

    def segments_valid(self, a, b):
        import time

        time.sleep(self._seconds)
        return self._space.segments_valid(a, b)


def _slowed(space, seconds: float) -> _Slowed:
    return _Slowed(space, seconds)


def test_iteration_budget_gives_the_same_path_at_any_speed():
    space, start, goal = three_wall_map()
    fast = RRTStar(space, seed=4).plan(start, goal, max_iterations=600)
    slow_space = _slowed(three_wall_map()[0], 0.01)
    slow = RRTStar(slow_space, seed=4).plan(start, goal, max_iterations=600)
    assert fast.success and slow.iterations == fast.iterations == 600
    np.testing.assert_array_equal(slow.points, fast.points)
    np.testing.assert_array_equal(slow.tree_nodes, fast.tree_nodes)
    assert not fast.time_limited and not slow.time_limited
    # a time cap that never binds changes nothing ...
    loose = RRTStar(slow_space, seed=4).plan(start, goal, max_iterations=600, time_budget=600.0)
    np.testing.assert_array_equal(loose.points, fast.points)
    assert not loose.time_limited
    # ... one that binds (>= 20 batches of 10 ms checks against 45 ms of search) says so
    capped = RRTStar(slow_space, seed=4).plan(start, goal, max_iterations=600, time_budget=0.05)
    assert capped.time_limited and capped.iterations < 600


def test_iteration_budget_on_a_navmesh_is_reproducible(real_navmesh):
    s, g = np.array([1.0, 1.0, 0.0]), np.array([9.0, 1.0, 0.0])
    a = RRTStar(real_navmesh, seed=7).plan(s, g, max_iterations=400)
    b = RRTStar(_slowed(NavMeshSpace(real_navmesh), 0.005), seed=7).plan(s, g, max_iterations=400)
    assert a.success and not a.time_limited and not b.time_limited
    np.testing.assert_array_equal(a.points, b.points)


def test_segment_test_matches_golden_section(wall_map):
    space, _, _ = wall_map
    rng = np.random.default_rng(0)
    a = rng.uniform([0, 0], [20, 12], (3000, 2))
    b = rng.uniform([0, 0], [20, 12], (3000, 2))
    from armp_nav.planning import segment_rectangle_distance

    exact = segment_rectangle_distance(a, b, space.rectangles).min(axis=1)
    np.testing.assert_allclose(exact, segment_clearance_golden(a, b, space.rectangles), atol=1e-6)


@settings(max_examples=15, deadline=None)
@given(
    sx=st.floats(0.3, 19.7), sy=st.floats(0.3, 11.7), gx=st.floats(0.3, 19.7), gy=st.floats(0.3, 11.7),
    seed=st.integers(0, 2**16),
)
def test_cost_at_least_straight_line(sx, sy, gx, gy, seed):
    space, _, _ = three_wall_map()
    s, g = np.array([sx, sy]), np.array([gx, gy])
    if not (space.is_valid(s[None])[0] and space.is_valid(g[None])[0]):
        return
    res = RRTStar(space, seed=seed).plan(s, g, max_iterations=300)
    if res.success:
        assert res.cost >= np.linalg.norm(g - s) - 1e-9
        assert res.raw_cost >= res.cost - 1e-9
        assert dense_path_clearance(res.points, space.rectangles, step=0.02) >= space.radius - 1e-6
    else:
        assert res.cost == np.inf and res.iterations == 300 and len(res.points) == 0


def test_straight_line_returned_when_free():
    space = GridMap2D((0, 0, 10, 10), np.zeros((0, 4)), 0.2)
    res = RRTStar(space).plan([1, 1], [9, 8])
    assert res.success and res.iterations == 0
    np.testing.assert_allclose(res.cost, np.hypot(8, 7))


def test_exhausted_budget_reports_no_path():
    # a wall with a 0.7 m gap and a 0.3 m robot: a path exists but is hard to find in 20 samples
    space = GridMap2D((0, 0, 20, 12), np.array([[9.8, 0.0, 10.2, 5.65], [9.8, 6.35, 10.2, 12.0]]), 0.3)
    res = RRTStar(space, seed=0, batch_size=4).plan([1, 1], [19, 11], max_iterations=20)
    assert not res.success
    assert res.cost == np.inf and res.raw_cost == np.inf
    assert res.iterations == 20 and res.points.shape == (0, 2)
    assert res.time_to_first_solution == np.inf


def test_time_budget_respected(wall_map):
    space, start, goal = wall_map
    res = RRTStar(space, seed=0).plan(start, goal, time_budget=0.1)
    assert res.success and res.elapsed < 0.5 and res.iterations > 0


@pytest.mark.parametrize(
    "start, goal, match",
    [
        ([np.nan, 1.0], [19, 10], "start holds NaN"),
        ([1.0, 1.0, 0.0], [19, 10], r"start must have shape \(2,\)"),
        ([0.5, 0.5], [19, np.inf], "goal holds NaN or inf"),
        ([5.0, 4.0], [19, 10], "start .* is not a valid state"),
        ([0.5, 0.5], [25.0, 10.0], "goal .* is not a valid state"),
        ("abc", [19, 10], "start must be a"),
    ],
)
def test_bad_points_name_the_argument(wall_map, start, goal, match):
    space, _, _ = wall_map
    with pytest.raises(InvalidPlanningQueryError, match=match):
        RRTStar(space).plan(start, goal, max_iterations=10)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"time_budget": -1.0}, "time_budget must be"),
        ({"time_budget": float("nan")}, "time_budget must be"),
        ({"max_iterations": 0}, "max_iterations must be"),
        ({"max_iterations": 2.5}, "max_iterations must be"),
    ],
)
def test_bad_budgets(wall_map, kw, match):
    space, start, goal = wall_map
    with pytest.raises(InvalidPlanningQueryError, match=match):
        RRTStar(space).plan(start, goal, **kw)


def test_bad_config():
    space, _, _ = three_wall_map()
    with pytest.raises(InvalidConfigError, match="goal_bias"):
        RRTStarConfig(goal_bias=1.5)
    with pytest.raises(InvalidConfigError, match="batch_size"):
        RRTStar(space, batch_size=0)
    with pytest.raises(InvalidConfigError, match="unknown RRTStarConfig field"):
        RRTStar(space, nonsense=1)
    with pytest.raises(InvalidConfigError, match="PlanningSpace"):
        RRTStar(object())


# ----------------------------------------------------------------- navmesh adapter (fake)


class FakeNavMesh:
    """Two flat z = 0 islands made of rectangles; a 4 x 1 m pillar in the first.

    Mirrors the navmesh interface (z-up, (n, 3) vectorised); try_step_no_sliding
    walks the segment in 1 cm steps and stops before the first non-navigable one.
    """

    def __init__(self) -> None:
        self.islands = [np.array([0.0, 0.0, 10.0, 6.0]), np.array([12.0, 0.0, 14.0, 2.0])]
        self.holes = np.array([[3.0, 1.5, 4.0, 6.0], [6.0, 0.0, 7.0, 4.5]])
        self.bounds = np.array([[0.0, 0.0, 0.0], [14.0, 6.0, 0.0]])
        self.area = 60.0 - 4.5 - 4.5 + 4.0

    def get_island(self, p):
        p = np.asarray(p, float).reshape(-1, 3)
        out = np.full(len(p), -1)
        for k, (x0, y0, x1, y1) in enumerate(self.islands):
            inside = (p[:, 0] >= x0) & (p[:, 0] <= x1) & (p[:, 1] >= y0) & (p[:, 1] <= y1) & (np.abs(p[:, 2]) < 0.5)
            out[inside] = k
        for x0, y0, x1, y1 in self.holes:
            out[(p[:, 0] > x0) & (p[:, 0] < x1) & (p[:, 1] > y0) & (p[:, 1] < y1)] = -1
        return out

    def is_navigable(self, p):
        return self.get_island(p) >= 0

    def snap_point(self, p):
        q = np.asarray(p, float).copy().reshape(-1, 3)
        q[:, 2] = 0.0
        return q

    def sample_points(self, n, rng):
        out = []
        got = 0
        while got < n:
            c = np.column_stack([rng.uniform(0, 14, 2 * n), rng.uniform(0, 6, 2 * n), np.zeros(2 * n)])
            c = c[self.is_navigable(c)]
            out.append(c)
            got += len(c)
        return np.concatenate(out)[:n]

    def try_step_no_sliding(self, a, b):
        a = np.asarray(a, float).reshape(-1, 3)
        b = np.asarray(b, float).reshape(-1, 3)
        n = int(np.ceil(np.linalg.norm(b - a, axis=1).max() / 0.01)) + 1 if len(a) else 1
        t = np.linspace(0, 1, max(n, 2))
        pts = a[:, None] + t[None, :, None] * (b - a)[:, None]
        ok = self.is_navigable(pts.reshape(-1, 3)).reshape(len(a), -1)
        first_bad = np.where(ok.all(axis=1), len(t), np.argmin(ok, axis=1))
        last = np.clip(first_bad - 1, 0, len(t) - 1)
        return pts[np.arange(len(a)), last]


def test_navmesh_space_on_fake():
    nm = FakeNavMesh()
    planner = RRTStar(nm, seed=0)
    assert isinstance(planner.space, NavMeshSpace)
    s, g = np.array([1.0, 5.0, 0.0]), np.array([9.0, 1.0, 0.0])
    res = planner.plan(s, g, max_iterations=2000)
    assert res.success and res.points.shape[1] == 3
    # every segment of the path stays on the navmesh (dense check through the fake)
    for a, b in zip(res.points[:-1], res.points[1:]):
        t = np.linspace(0, 1, 400)[:, None]
        assert nm.is_navigable(a + t * (b - a)).all()
    assert res.cost >= np.linalg.norm(g - s)
    # optimum of this map (zero radius): (1,5) (3,1.5) (4,1.5) (6,4.5) (7,4.5) (9,1)
    opt = 2 * np.hypot(2, 3.5) + 2 + np.hypot(2, 3)
    assert res.cost <= 1.05 * opt


def test_navmesh_different_islands_rejected_at_once():
    planner = RRTStar(FakeNavMesh(), seed=0)
    with pytest.raises(DifferentIslandsError, match="different islands"):
        planner.plan([1.0, 1.0, 0.0], [13.0, 1.0, 0.0], max_iterations=10**9)


def test_navmesh_off_mesh_start_named():
    planner = RRTStar(FakeNavMesh(), seed=0)
    with pytest.raises(InvalidPlanningQueryError, match="start .* is not a valid state"):
        planner.plan([3.5, 3.0, 0.0], [9.0, 1.0, 0.0])


def test_navmesh_space_rejects_floor_above():
    # a segment that "reaches" b in xy but at another height is not valid
    nm = FakeNavMesh()
    sp = NavMeshSpace(nm)
    a = np.array([[1.0, 1.0, 0.0]])
    assert not sp.segments_valid(a, np.array([[1.0, 1.0, 3.0]]))[0]
    assert sp.segments_valid(a, np.array([[2.0, 1.0, 0.0]]))[0]


# ----------------------------------------------------------------- the real navmesh


def _floor_with_wall():
    import trimesh

    floor = trimesh.creation.box(extents=[10, 6, 0.2])
    floor.apply_translation([5, 3, -0.1])
    wall = trimesh.creation.box(extents=[0.4, 4, 1.0])
    wall.apply_translation([5, 2, 0.5])
    return trimesh.util.concatenate([floor, wall])


@pytest.fixture(scope="module")
def real_navmesh():
    import navmesh

    return navmesh.bake(_floor_with_wall(), navmesh.NavMeshSettings())


def test_real_navmesh_path_stays_on_mesh(real_navmesh):
    nm = real_navmesh
    s, g = np.array([1.0, 1.0, 0.0]), np.array([9.0, 1.0, 0.0])
    res = RRTStar(nm, seed=0).plan(s, g, max_iterations=1500)
    assert res.success
    a, b = res.points[:-1], res.points[1:]
    end = nm.try_step_no_sliding(a, b)
    np.testing.assert_allclose(end[:, :2], b[:, :2], atol=1e-4)
    assert nm.is_navigable(res.points).all()
    geo = nm.geodesic_distance(s, g)
    assert res.cost >= np.linalg.norm(g - s)
    assert res.cost <= 1.05 * geo


def test_real_navmesh_islands_rejected():
    import navmesh
    import trimesh

    a = trimesh.creation.box(extents=[3, 3, 0.2])
    a.apply_translation([1.5, 1.5, -0.1])
    b = trimesh.creation.box(extents=[3, 3, 0.2])
    b.apply_translation([6.5, 1.5, -0.1])
    nm = navmesh.bake(trimesh.util.concatenate([a, b]), navmesh.NavMeshSettings())
    with pytest.raises(DifferentIslandsError, match="different islands"):
        RRTStar(nm).plan([1.5, 1.5, 0.0], [6.5, 1.5, 0.0], max_iterations=10**9)


def test_plan_command_writes_one_png_per_floor(tmp_path):
    import argparse
    import json

    from armp_nav.cli import plan

    scene = tmp_path / "wall.glb"
    import trimesh

    from armp_nav.scenes import to_y_up

    to_y_up(trimesh.Scene(_floor_with_wall())).export(str(scene), file_type="glb")
    ap = argparse.ArgumentParser()
    plan.register(ap.add_subparsers(dest="command"))
    out = tmp_path / "out"
    args = ap.parse_args(["plan", "--scene", str(scene), "--start", "1", "1", "0", "--goal", "9", "1", "0",
                          "--out", str(out), "--max-iterations", "600", "--seed", "2"])
    assert args.func(args) == 0
    summary = json.loads((out / "plan_wall.json").read_text())
    assert summary["success"] and summary["cost"] >= 8.0
    images = [Path(p) for p in summary["images"]]
    assert images and all(p.is_file() and p.suffix == ".png" and p.stat().st_size > 1000 for p in images)


def test_map2d_plot(tmp_path, wall_map):
    from armp_nav.planning.plot import plot_map2d_plan

    space, start, goal = wall_map
    res = RRTStar(space, seed=0).plan(start, goal, max_iterations=300)
    assert plot_map2d_plan(space, res, start, goal, tmp_path / "m.png").stat().st_size > 1000
