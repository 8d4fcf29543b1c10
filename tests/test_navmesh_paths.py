"""find_path's compiled corner search against the numpy code it replaced
(``tests/oracles/navmesh_path``, frozen at commit fe4be04), and the one-field
``geodesic_distances`` against find_path, on Recast's multi-level test mesh, its
three-pathfinding copy and the shipped scenes."""

from __future__ import annotations

import numpy as np
import pytest

import navmesh
from armp_nav import scenes
from navmesh.errors import InvalidPointError
from oracles.navmesh_path import OldPaths
from pathlib import Path

PEER = Path(__file__).resolve().parent / "data" / "peer"

#: the settings benchmarks/navmesh_bench.py bakes the peer meshes with
PEER_SCENES = {
    "nav_test": (PEER / "nav_test.obj", "y",
                 navmesh.NavMeshSettings(agent_radius=0.6, agent_height=2.0, agent_max_climb=1.5, agent_max_slope=45,
                                         cell_size=0.3, cell_height=0.2, region_min_size=4.0)),
    "level": (PEER / "level.glb", None,
              navmesh.NavMeshSettings(agent_radius=0.12, agent_height=0.4, agent_max_climb=0.3, agent_max_slope=45,
                                      cell_size=0.06, cell_height=0.04, region_min_size=0.16)),
}


def _load(name: str) -> navmesh.NavMesh:
    if name in PEER_SCENES:
        path, up, s = PEER_SCENES[name]
        return navmesh.bake(str(path), s, up_axis=up)
    return navmesh.NavMesh.load(scenes.SCENES_DIR / f"{name}.navmesh")


@pytest.fixture(scope="module", params=["nav_test", "level", "two_story_house", "apartment"])
def mesh(request):
    nm = _load(request.param)
    return request.param, nm, OldPaths(nm)


def _pairs(nm: navmesh.NavMesh, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 2, 3) pairs: most on the main island (long multi-level paths), some anywhere
    (other islands: unreachable), some a little off the navmesh (snapped)."""
    main = nm.sample_points(2 * (n - n // 4), rng, island=0).reshape(-1, 2, 3)
    anywhere = nm.sample_points(2 * (n // 4), rng).reshape(-1, 2, 3)
    p = np.concatenate([main, anywhere])
    p[::9, 0, :2] += rng.normal(0, 0.3 * nm.cell_size, (len(p[::9]), 2))
    return p


def test_corner_graph_is_the_old_one(mesh):
    """The compiled ray walk finds the same edges with the same lengths and crossings
    (bit for bit) and the compiled all-pairs Dijkstra the same distances."""
    name, nm, old = mesh
    g, h = nm._corner_graph, old.corner_graph
    assert g is not None and h is not None, name
    assert np.array_equal(g.xyz, h.xyz) and np.array_equal(g.dist, h.dist), name
    assert np.array_equal(g.edge_pts, h.edge_pts) and np.array_equal(g.edge_start, h.edge_start), name
    assert np.array_equal(g.rect_start, h.rect_start) and np.array_equal(g.rect_corner, h.rect_corner), name
    assert len(g.edge_dst) == len(h.edge_id), name


def test_find_path_matches_the_old_code(mesh):
    """Random pairs: the same reachability and path lengths within 1e-6 relative (equal
    floats in practice; only a tie between equally long corner pairs may pick another)."""
    name, nm, old = mesh
    rng = np.random.default_rng(11)
    pairs = _pairs(nm, 200, rng)
    multi = 0
    for a, b in pairs:
        new = nm.find_path(a, b)
        pts, d = old.find_path(a, b)
        assert new.found == np.isfinite(d), (name, a, b)
        if np.isfinite(d):
            assert new.geodesic_distance == pytest.approx(d, rel=1e-6, abs=1e-9), (name, a, b)
            assert new.points[0] == pytest.approx(pts[0]) and new.points[-1] == pytest.approx(pts[-1])
            multi += len(new.points) > 2
    assert multi > 20, name  # the pairs exercised the corner search, not only straight segments


@pytest.mark.parametrize("name", ["nav_test", "two_story_house"])
def test_geodesic_distances_match_find_path(name):
    nm = _load(name)
    rng = np.random.default_rng(3)
    start = nm.sample_points(1, rng, island=0)[0]
    pts = nm.sample_points(300, rng)
    pts[::5, :2] += rng.normal(0, 0.5 * nm.cell_size, (len(pts[::5]), 2))  # some off the navmesh
    d = nm.geodesic_distances(start, pts)
    ref = np.array([nm.geodesic_distance(start, p) for p in pts])
    assert d.shape == (300,)
    assert np.array_equal(np.isfinite(d), np.isfinite(ref)), name
    fin = np.isfinite(ref)
    assert fin.sum() > 100 and (~fin).any(), name
    np.testing.assert_allclose(d[fin], ref[fin], rtol=1e-6, atol=1e-9)
    assert nm.geodesic_distances(start, pts[7]) == pytest.approx(ref[7], rel=1e-6)


def test_geodesic_distances_edge_cases():
    nm = _load("obstacle_corridor")
    far = np.array([500.0, 500.0, 0.0])
    p = nm.sample_points(5, np.random.default_rng(0))
    assert np.isinf(nm.geodesic_distances(far, p)).all()
    assert nm.geodesic_distances(p[0], np.zeros((0, 3))).shape == (0,)
    assert nm.geodesic_distances(p[0], p[0]) == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(InvalidPointError, match="points"):
        nm.geodesic_distances(p[0], np.ones((3, 2)))
    with pytest.raises(InvalidPointError, match="start"):
        nm.geodesic_distances([np.nan, 0, 0], p)
