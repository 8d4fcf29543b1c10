"""Tests of the PointNav episode generator and its Habitat json.gz files.

The generator's filters are re-checked independently on the navmesh (geodesic range,
island radius, floor split), and the files against Habitat's PointNav keys.
"""

from __future__ import annotations

import gzip
import json

import numpy as np
import pytest

import armp_nav  # noqa: F401
from armp_nav.errors import EpisodeFileError
from armp_nav.scenes import load_navmesh
from armp_nav.sim import episodes as ep
from armp_nav.sim.env import PointNavEnv

HABITAT_KEYS = {"episode_id", "scene_id", "start_position", "start_rotation", "goals", "info", "shortest_paths",
                "start_room"}
NO_CAMERA = dict(sensors=("pointgoal_with_gps_compass",))


@pytest.fixture(scope="module")
def house():
    return load_navmesh("two_story_house")[0]


@pytest.mark.parametrize("split", ["same_floor", "cross_floor"])
def test_generator_filters_hold(house, split):
    eps = ep.generate(house, 8, np.random.default_rng(1), "two_story_house", split, near=1.0, far=25.0)
    assert len(eps) == 8
    for e in eps:
        s, g = np.array(e.start_position), np.array(e.goal)
        assert house.is_navigable(s) and house.is_navigable(g)
        d = house.geodesic_distance(s, g)
        assert d == pytest.approx(e.geodesic_distance) and 1.0 <= d <= 25.0
        assert d >= np.linalg.norm(s - g) - 1e-9
        assert house.island_radius(s) >= ep.ISLAND_RADIUS_LIMIT and house.island_radius(g) >= ep.ISLAND_RADIUS_LIMIT
        dz = abs(s[2] - g[2])
        assert (dz <= 0.5) if split == "same_floor" else (dz > 0.5)
        assert -np.pi <= e.start_yaw <= np.pi


def test_generator_is_deterministic_per_seed(house):
    a = ep.generate(house, 4, np.random.default_rng(7), "two_story_house")
    b = ep.generate(house, 4, np.random.default_rng(7), "two_story_house")
    c = ep.generate(house, 4, np.random.default_rng(8), "two_story_house")
    assert a == b and a != c


def test_cross_floor_on_a_single_floor_scene_fails_clearly():
    nm = load_navmesh("obstacle_corridor")[0]
    with pytest.raises(EpisodeFileError, match="cross_floor"):
        ep.generate(nm, 1, np.random.default_rng(0), "obstacle_corridor", "cross_floor", max_tries=50)


def test_habitat_format_round_trip(house, tmp_path):
    eps = ep.generate(house, 3, np.random.default_rng(2), "two_story_house")
    path = ep.save(tmp_path / "val.json.gz", eps)
    raw = json.loads(gzip.decompress(path.read_bytes()))
    assert set(raw) == {"episodes"} and len(raw["episodes"]) == 3
    d = raw["episodes"][0]
    assert set(d) == HABITAT_KEYS
    assert len(d["start_rotation"]) == 4 and set(d["goals"][0]) == {"position", "radius"}
    back = ep.read(path)
    for x, y in zip(eps, back):
        np.testing.assert_allclose(x.start_position, y.start_position, atol=1e-5)
        np.testing.assert_allclose(x.goal, y.goal, atol=1e-5)
        assert x.start_yaw == pytest.approx(y.start_yaw, abs=1e-6) and x.episode_id == y.episode_id
    assert ep.save(tmp_path / "again.json.gz", eps).read_bytes() == path.read_bytes()  # reproducible bytes


def test_shipped_sets_are_valid():
    for scene, splits in {"apartment": ["same_floor"], "obstacle_corridor": ["same_floor"],
                          "two_story_house": ["same_floor", "cross_floor"]}.items():
        nm = load_navmesh(scene)[0]
        for split in splits:
            eps = ep.load(ep.shipped_path(scene, split), nm, scene)
            assert len(eps) >= 10 and all(e.split == split for e in eps)


def _write(tmp_path, eps):
    return ep.save(tmp_path / "bad.json.gz", eps)


def test_unknown_scene_rejected_naming_ids(house, tmp_path):
    eps = ep.generate(house, 3, np.random.default_rng(3), "two_story_house")
    bad = [eps[0], ep.Episode("x7", "no_such_scene", eps[1].start_position, 0.0, eps[1].goal, 1.0)]
    path = _write(tmp_path, bad)
    with pytest.raises(EpisodeFileError, match=r"\['x7'\].*unknown scene.*no_such_scene"):
        ep.load(path, house, "two_story_house")
    with pytest.raises(EpisodeFileError, match="x7"):
        PointNavEnv(scene="two_story_house", episodes=str(path), **NO_CAMERA)


def test_off_navmesh_start_rejected_naming_ids(house, tmp_path):
    eps = ep.generate(house, 2, np.random.default_rng(4), "two_story_house")
    inside_wall = (-0.05, 5.0, 0.0)  # inside the west wall
    bad = eps + [ep.Episode("off3", "two_story_house", inside_wall, 0.0, eps[0].goal, 1.0)]
    with pytest.raises(EpisodeFileError, match=r"starts of episodes \['off3'\].*off the navmesh"):
        ep.load(_write(tmp_path, bad), house, "two_story_house")


def test_malformed_files_rejected(tmp_path):
    p = tmp_path / "x.json.gz"
    p.write_bytes(gzip.compress(b'{"nope": []}'))
    with pytest.raises(EpisodeFileError, match="'episodes' list"):
        ep.read(p)
    p.write_bytes(gzip.compress(b'{"episodes": [{"episode_id": "q", "scene_id": "apartment"}]}'))
    with pytest.raises(EpisodeFileError, match="'q' is malformed"):
        ep.read(p)


def test_env_uses_episode_files_and_options(house, tmp_path):
    eps = ep.generate(house, 3, np.random.default_rng(5), "two_story_house")
    path = ep.save(tmp_path / "mine.json.gz", eps)
    env = PointNavEnv(scene="two_story_house", motion="teleport", episodes=str(path), **NO_CAMERA)
    _, info = env.reset(seed=0, options={"episode": "1"})
    assert info["episode_id"] == "1"
    assert info["distance_to_goal"] == pytest.approx(eps[1].geodesic_distance)
    _, info = env.reset(options={"episode": 2})
    assert env.episode.episode_id == eps[2].episode_id
    _, info = env.reset(options={"episode": eps[0].to_habitat()})
    assert info["episode_id"] == eps[0].episode_id
    with pytest.raises(EpisodeFileError, match="no episode with id"):
        env.reset(options={"episode": "nope"})
    ids = {env.reset(seed=s)[1]["episode_id"] for s in range(12)}
    assert ids <= {"0", "1", "2"} and len(ids) > 1


def test_cross_floor_split_default_set():
    env = PointNavEnv(scene="two_story_house", motion="teleport", split="cross_floor", **NO_CAMERA)
    env.reset(seed=0)
    assert abs(env.episode.start_position[2] - env.episode.goal[2]) > 0.5
