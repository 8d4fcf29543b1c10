"""The synthetic house scan (armp_nav/scenes/scan.py) and the navmesh baked from it: the
file is seeded byte for byte, and the bake of a noisy, holed, finely tessellated scan
matches the house's geometry (an independent 2D reference: the layout's footprints
rasterised and eroded by the agent radius with an exact Euclidean distance transform),
its floors, and a path across floors bounded by analytic lengths."""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest
from scipy.ndimage import distance_transform_edt

import navmesh
from armp_nav.errors import InvalidConfigError
from armp_nav.scenes import scan

RES = 0.025  # reference raster, m
#: the stairs and their landings are 3D: compared by their own tests, not the 2D raster
STAIR_ZONE = (3.3, 18.0, 8.8, 20.0)


def test_same_seed_same_bytes(tmp_path):
    digests = {}
    for name, seed in (("a", 3), ("b", 3), ("c", 4)):
        s = scan.make_scan(seed, 10_000)
        for ext in ("ply", "glb") if name != "c" else ("ply",):
            p = scan.write_scan(s, tmp_path / f"{name}.{ext}")
            digests[name, ext] = hashlib.sha256(p.read_bytes()).hexdigest()
    assert digests["a", "ply"] == digests["b", "ply"] and digests["a", "glb"] == digests["b", "glb"]
    assert digests["a", "ply"] != digests["c", "ply"]
    assert len(digests) == 5


def test_scan_looks_like_a_scan(tmp_path):
    s = scan.make_scan(0, 60_000)
    m = s.mesh
    assert 0.95 * 60_000 <= len(m.faces) <= 1.03 * 60_000  # holes and hidden floor take a few
    colors = np.asarray(m.visual.vertex_colors)
    assert colors.shape == (len(m.vertices), 4) and len(np.unique(colors[:, :3], axis=0)) > 1000
    lo, hi = m.bounds
    assert np.allclose(lo, [-0.1, -0.1, -0.1], atol=0.01) and np.allclose(hi, [25.1, 20.1, 5.2], atol=0.01)
    holes = s.info["holes"]
    assert sum(h["where"].endswith("floor") for h in holes) == 8 and all(h["triangles"] > 0 for h in holes)
    # PLY round trip keeps the colours; the glb is y-up as glTF says (its y extent is the height)
    import trimesh

    ply = trimesh.load(scan.write_scan(s, tmp_path / "s.ply"), process=False)
    np.testing.assert_array_equal(np.asarray(ply.visual.vertex_colors), colors)
    glb = trimesh.load(scan.write_scan(s, tmp_path / "s.glb"), force="scene")
    assert np.ptp(glb.bounds[:, 1]) == pytest.approx(5.3, abs=0.03)


def test_bad_arguments_are_typed_errors(tmp_path):
    with pytest.raises(InvalidConfigError, match="triangles must be an int >= 1000, got 10"):
        scan.make_scan(0, 10)
    with pytest.raises(InvalidConfigError, match="seed must be an int"):
        scan.make_scan(1.5)
    with pytest.raises(InvalidConfigError, match="noise must be a finite number >= 0"):
        scan.make_scan(0, 5000, noise=float("nan"))
    with pytest.raises(InvalidConfigError, match="hole_radius"):
        scan.make_scan(0, 5000, hole_radius=(0.2, 0.1))
    with pytest.raises(InvalidConfigError, match="must end in .ply or .glb"):
        scan.write_scan(scan.make_scan(0, 5000), tmp_path / "x.obj")


# ----------------------------------------------------------------------------- the bake


def reference_distance(floor: str, s: scan.Scan, grow: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x centres, y centres, distance (ny, nx) m to the nearest obstacle of ``floor``): the
    layout's footprints, the outside of the house, and that floor's holes with their radius
    grown by ``grow`` (negative: shrunk)."""
    xs = np.arange(-0.5, scan.SIZE_X + 0.5, RES) + RES / 2
    ys = np.arange(-0.5, scan.SIZE_Y + 0.5, RES) + RES / 2
    X, Y = np.meshgrid(xs, ys)
    free = (X > 0) & (X < scan.SIZE_X) & (Y > 0) & (Y < scan.SIZE_Y)
    for x0, y0, x1, y1 in scan.obstacles(floor):
        free &= ~((X > x0) & (X < x1) & (Y > y0) & (Y < y1))
    for h in s.info["holes"]:
        if h["where"] == f"{floor} floor":
            cx, cy, _ = h["center"]
            free &= np.hypot(X - cx, Y - cy) > max(h["radius"] + grow, 0.0)
    return xs, ys, distance_transform_edt(free) * RES


def _lookup(xs, ys, dist, pts):
    ix = np.clip(np.round((pts[:, 0] - xs[0]) / RES).astype(int), 0, len(xs) - 1)
    iy = np.clip(np.round((pts[:, 1] - ys[0]) / RES).astype(int), 0, len(ys) - 1)
    return dist[iy, ix]


def _outside_stairs(pts):
    x0, y0, x1, y1 = STAIR_ZONE
    return ~((pts[:, 0] > x0) & (pts[:, 0] < x1) & (pts[:, 1] > y0) & (pts[:, 1] < y1))


def hand_path_length() -> float:
    """A feasible route (every leg keeps >= 0.3 m from walls, doorjambs, the railing): ground
    SE room -> NE door -> NW door -> round the railing's west end -> up the flight -> upper
    NW door -> goal; its 3D polyline length bounds the geodesic from above."""
    U = scan.UPPER_Z
    pts = [scan.START, (18.6, 10.0, 0), (12.5, 15.1, 0), (3.7, 18.3, 0), (3.7, 19.0, 0), (4.0, 19.35, 0),
           (8.0, 19.35, U), (12.5, 15.1, U), scan.GOAL]
    p = np.asarray(pts, float)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def path_lower_bound() -> float:
    """The path's xy projection must reach the flight's foot (x = 4, y in the 0.7 m strip
    the radius leaves), run its 4 m and leave at x = 8 for the goal."""
    def to_seg(p, x):
        y = min(max(p[1], 19.0), 19.7)
        return math.hypot(p[0] - x, p[1] - y)

    return to_seg(scan.START, 4.0) + (scan.STAIR_X1 - scan.STAIR_X0) + to_seg(scan.GOAL, 8.0)


def check_bake(s: scan.Scan, nm: navmesh.NavMesh) -> None:
    r, cs = nm.settings.agent_radius, nm.settings.cell_size
    h = s.info["tessellation_m"]
    floors = nm.floor_heights(min_area=20.0)
    np.testing.assert_allclose(floors, [0.0, scan.UPPER_Z], atol=0.02)
    main = nm.get_island(np.asarray(scan.START))
    assert nm.get_island(np.asarray(scan.GOAL)) == main
    c, isl = nm.cell_centers(), nm.cell_islands()
    for floor, z in (("ground", 0.0), ("upper", scan.UPPER_Z)):
        layer = (np.abs(c[:, 2] - z) < 0.05) & (isl == main)
        pts = c[layer & _outside_stairs(c)]
        # every navmesh cell is where the geometry allows one (holes at least their radius less
        # a triangle), within a cell and the noise of the agent radius
        xs, ys, d_lenient = reference_distance(floor, s, -h)
        ok = _lookup(xs, ys, d_lenient, pts) >= r - 1.5 * cs
        assert ok.mean() > 0.998, (floor, int((~ok).sum()), pts[~ok][:5])
        # every place the geometry surely allows (holes grown by a triangle) is navigable
        xs, ys, d_strict = reference_distance(floor, s, h)
        X, Y = np.meshgrid(xs, ys)
        want = (d_strict >= r + 1.5 * cs)
        q = np.stack([X[want], Y[want], np.full(want.sum(), z)], 1)
        q = q[_outside_stairs(q)][::7]
        got = nm.is_navigable(q)
        assert got.mean() > 0.995, (floor, int((~got).sum()), q[~got][:5])
        # and the areas agree (the raster's area of d >= r against the cells')
        ref_area = float((d_strict >= r).sum() + (d_lenient >= r).sum()) / 2 * RES * RES
        zone = (STAIR_ZONE[2] - STAIR_ZONE[0]) * (STAIR_ZONE[3] - STAIR_ZONE[1])
        area = layer.sum() * cs * cs
        assert abs(area - ref_area) < 0.02 * ref_area + zone, (floor, area, ref_area)
    # a floor hole is no floor: its centre is not navigable on its floor
    for hole in s.info["holes"]:
        if hole["where"].endswith("floor"):
            assert not nm.is_navigable(np.asarray(hole["center"]), max_y_delta=0.1), hole
    # across floors: a path through the stairs, between the analytic bounds
    p = nm.find_path(np.asarray(scan.START), np.asarray(scan.GOAL))
    assert p.found
    assert path_lower_bound() <= p.geodesic_distance <= hand_path_length() + 0.05
    on_flight = ((p.points[:, 0] >= scan.STAIR_X0 - 0.05) & (p.points[:, 0] <= scan.STAIR_X1 + 0.05)
                 & (p.points[:, 1] > scan.STAIR_Y0))
    assert on_flight.any()
    np.testing.assert_allclose(p.points[0], scan.START, atol=0.05)
    np.testing.assert_allclose(p.points[-1], scan.GOAL, atol=0.05)
    assert nm.is_navigable(p.points, max_y_delta=0.25).all()


def test_bounds_are_consistent():
    assert path_lower_bound() < hand_path_length() < 1.12 * path_lower_bound()


@pytest.fixture(scope="module")
def scan50k():
    s = scan.make_scan(0, 50_000, stair_noise=False)
    return s, navmesh.bake(s.mesh)


def test_bake_of_a_50k_scan_matches_the_house(scan50k):
    check_bake(*scan50k)


def test_queries_on_the_scan_do_not_crash(scan50k):
    s, nm = scan50k
    rng = np.random.default_rng(0)
    pts = nm.sample_points(200, rng)
    assert nm.is_navigable(pts).all()
    snapped = nm.snap_point(pts + rng.normal(0, 0.2, pts.shape))
    assert np.isfinite(snapped).all()
    a, b = pts[:5], pts[5:10]
    d = [nm.geodesic_distance(x, y) for x, y in zip(a, b)]
    assert all(di >= np.linalg.norm(x - y) - 1e-6 for di, x, y in zip(d, a, b) if np.isfinite(di))
    stepped = nm.try_step(a, b)
    assert nm.is_navigable(stepped, max_y_delta=0.25).all()


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="known bake limit: risers off the 5 cm cell borders (vertex noise) cut the "
                   "flight into unlinked strips, so the floors are not connected (navmesh/heightfield.py)")
def test_noisy_stairs_connect_the_floors():
    s = scan.make_scan(0, 50_000, noise=0.0005)
    nm = navmesh.bake(s.mesh)
    assert nm.find_path(np.asarray(scan.START), np.asarray(scan.GOAL)).found


@pytest.mark.slow
def test_bake_of_the_500k_scan_matches_the_house():
    s = scan.make_scan(0, stair_noise=False)
    assert len(s.mesh.faces) > 480_000
    check_bake(s, navmesh.bake(s.mesh))


@pytest.mark.slow
def test_armp_episode_across_floors_on_the_500k_scan(tmp_path, monkeypatch):
    """The oracle agent walks the 500k-triangle scan from the ground floor to the upper one
    with ARMP motion (about 10 min on a loaded 2-core box; 190 steps of 0.5 s)."""
    from armp_nav import navbench, scenes
    from armp_nav.sim.episodes import Episode

    monkeypatch.setenv("ARMP_NAV_CACHE_DIR", str(tmp_path / "cache"))
    path = scan.write_scan(scan.make_scan(0, stair_noise=False), tmp_path / "house.ply")
    nm, _ = scenes.load_navmesh(path)
    geo = nm.geodesic_distance(np.asarray(scan.START), np.asarray(scan.GOAL))
    assert path_lower_bound() <= geo <= hand_path_length() + 0.05
    ep = Episode("0", str(path), tuple(scan.START), 0.0, tuple(scan.GOAL), geo,
                 float(np.linalg.norm(np.subtract(scan.GOAL, scan.START))), "cross_floor")
    (res,) = navbench.run([ep], navbench.NavBenchConfig(motion="armp", feasibility=False, max_steps=400),
                          progress=False)
    assert res["success"] == 1.0 and res["spl"] > 0.9 and res["collisions"] == 0, res
