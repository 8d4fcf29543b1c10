"""Storeys, not flat levels, are floors; and an env on a user-supplied scene (no episode
file) passes gymnasium's ``check_env`` with deterministic generated episodes.

The procedural scene: a 6 x 4 m ground floor with a 3 x 2.5 m platform 0.15 m high in
one corner (inside the storey: a robot walks onto it), and a 3 x 4 m slab 2.0 m up
beside it (a real second storey, reached by no stairs).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import trimesh
from gymnasium.utils.env_checker import check_env

from _helpers import scene_file_fixture

import armp_nav  # noqa: F401  (registers the env)
from armp_nav import topdown
from armp_nav.scenes import floors as storey
from armp_nav.sim import episodes as ep
from armp_nav.sim.env import PointNavEnv

ENV_ID = "armp_nav/PointNav-v0"
NO_CAMERA = dict(sensors=("pointgoal_with_gps_compass", "proprio"))
PLATFORM = (3.0, 1.5, 6.0, 4.0, 0.15)  # x0, y0, x1, y1, height
UPPER_Z = 2.0


def _box(s: trimesh.Scene, name: str, lo, hi) -> None:
    lo, hi = np.array(lo, float), np.array(hi, float)
    m = trimesh.creation.box(extents=hi - lo)
    m.apply_translation((lo + hi) / 2)
    m.visual.vertex_colors = np.tile((180, 180, 180, 255), (len(m.vertices), 1))
    s.add_geometry(m, geom_name=name, node_name=name)


def build_storeys() -> trimesh.Scene:
    s = trimesh.Scene()
    t = 0.1
    _box(s, "floor", (-t, -t, -t), (6 + t, 4 + t, 0.0))
    _box(s, "wall_w", (-t, -t, 0), (0, 4 + t, 1.0))
    _box(s, "wall_e", (6, -t, 0), (6 + t, 4 + t, 1.0))
    _box(s, "wall_s", (0, -t, 0), (6, 0, 1.0))
    _box(s, "wall_n", (0, 4, 0), (6, 4 + t, 1.0))
    x0, y0, x1, y1, h = PLATFORM
    _box(s, "platform", (x0, y0, 0.0), (x1, y1, h))
    # the upper storey: a walled slab beside the room
    _box(s, "slab", (7.0, 0.0, UPPER_Z - 0.1), (10.0, 4.0, UPPER_Z))
    _box(s, "slab_wall_w", (7.0 - t, 0.0, UPPER_Z), (7.0, 4.0, UPPER_Z + 1.0))
    _box(s, "slab_wall_e", (10.0, 0.0, UPPER_Z), (10.0 + t, 4.0, UPPER_Z + 1.0))
    _box(s, "slab_wall_s", (7.0, -t, UPPER_Z), (10.0, 0.0, UPPER_Z + 1.0))
    _box(s, "slab_wall_n", (7.0, 4.0, UPPER_Z), (10.0, 4.0 + t, UPPER_Z + 1.0))
    return s


storey_scene = scene_file_fixture("storey_scene", build_storeys, "storeys.glb")


@pytest.fixture(scope="module")
def env(storey_scene):
    e = PointNavEnv(scene=storey_scene, motion="teleport", action_mode="waypoint", **NO_CAMERA)
    yield e
    e.close()


def test_storey_heights_group_levels_closer_than_a_storey():
    np.testing.assert_allclose(storey.storey_heights([0.0, 0.15, 0.4, 2.0, 2.1, 4.5]), [0.0, 2.0, 4.5])
    # a chain of levels each under a storey above the last is one storey until the gap adds up
    np.testing.assert_allclose(storey.storey_heights([0.0, 0.6, 1.2, 1.8]), [0.0, 1.2])
    assert storey.floor_index([0.0, 0.15, 1.9, 2.0, 9.0, -3.0], [0.0, 2.0]).tolist() == [0, 0, 1, 1, 1, 0]
    for z in (-1.0, 0.0, 0.15, 1.69, 1.71, 2.0, 5.0):
        assert storey.floor_of(z, [0.0, 2.0]) == int(storey.floor_index([z], [0.0, 2.0])[0])


def test_a_platform_is_not_a_storey_and_the_upper_slab_is(env):
    nm = env.sim.navmesh
    levels = np.asarray(nm.floor_heights(min_area=storey.MIN_FLOOR_AREA))
    assert np.isclose(levels, PLATFORM[4], atol=0.06).any()  # the platform is a flat level of its own
    floors = env.sim.floors
    assert len(floors) == 2
    np.testing.assert_allclose([h for _, h in floors], [0.0, UPPER_Z], atol=0.06)


def test_info_floor_stays_on_the_ground_storey_across_the_platform(env):
    ground, upper = (name for name, _ in env.sim.floors)
    nm = env.sim.navmesh
    start = nm.snap_point(np.array([1.5, 2.75, 0.0]))
    goal = nm.snap_point(np.array([1.0, 1.0, 0.0]))
    _, info = env.reset(seed=0, options={"episode": ep.Episode("walk", env.config.scene, tuple(start), 0.0,
                                                                tuple(goal), 0.0)})
    assert info["floor"] == ground
    zs, names = [], []
    # 0.25 m a step east onto the platform (yaw 0 = +x), an about-turn (a waypoint behind is
    # faced) and back west
    for a in [(1.0, 0.0)] * 8 + [(-1.0, 0.0)] + [(1.0, 0.0)] * 8:
        _, _, te, _, info = env.step(np.array(a, np.float32))
        assert not te
        zs.append(env.sim.state.position[0, 2])
        names.append(info["floor"])
    assert max(zs) == pytest.approx(PLATFORM[4], abs=0.06)  # it was on the platform
    assert zs[-1] == pytest.approx(0.0, abs=0.06)  # and is back on the floor
    assert names == [ground] * len(names)
    up = nm.snap_point(np.array([8.5, 2.0, UPPER_Z]))
    up_goal = nm.snap_point(np.array([8.5, 1.0, UPPER_Z]))
    _, info = env.reset(seed=0, options={"episode": ep.Episode("up", env.config.scene, tuple(up), 0.0,
                                                                tuple(up_goal), 0.0)})
    assert info["floor"] == upper


def test_top_down_ground_panel_holds_the_platform(env):
    nm, floors = env.sim.navmesh, env.sim.floors
    mpp = 0.1
    img = topdown.floor_image(nm, floors, 0, mpp)
    x0, x1, y0, y1 = nm.topdown_extent(mpp)
    rows, cols = img.shape

    def px(x, y):
        return img[int((y - y0) / (y1 - y0) * rows), int((x - x0) / (x1 - x0) * cols)]

    assert px(4.5, 3.0) and px(1.5, 1.0)  # the platform and the floor, one panel
    assert not px(8.5, 2.0)  # the upper storey is not on the ground panel
    assert topdown.floor_image(nm, floors, 1, mpp).sum() > 0


def test_check_env_on_a_user_scene_without_episode_file(storey_scene):
    for mode in ("velocity", "discrete", "waypoint"):
        e = gym.make(ENV_ID, scene=storey_scene, motion="teleport", action_mode=mode, **NO_CAMERA)
        check_env(e.unwrapped, skip_render_check=True)
        e.close()


def test_same_seed_same_generated_episode_id_included(env):
    _, a = env.reset(seed=5)
    ea = env.episode
    _, b = env.reset(seed=5)
    assert a["episode_id"] == b["episode_id"] and env.episode == ea
    _, c = env.reset(seed=6)
    assert c["episode_id"] != a["episode_id"]
    assert env.episode.start_position != ea.start_position
