"""The compiled rasteriser (``renderer="raster"``) against pybullet's TinyRenderer, pixel
by pixel, on fixed poses in a shipped scene; and the depth observation as Habitat gives it.

Tolerances: depth within 1 mm + 1e-4 x depth wherever both renderers see the same
surface; RGB within 2 levels of 255 there; pixels that differ more must lie on a
silhouette edge of TinyRenderer's frame (within one pixel of a depth jump > 2 cm or a
colour jump > 8 levels) and be at most 0.5 % of each frame.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from armp_nav import scenes
from armp_nav.errors import InvalidConfigError
from armp_nav.sim.config import EnvConfig
from armp_nav.sim.raster import RasterRenderer
from armp_nav.sim.render import HEAD_CAMERA_OFFSET, SceneRenderer
from armp_nav.sim.sensors import habitat_depth

#: (x, y, yaw) at head height in the shipped two-storey house, and one on the stairs looking up
POSES = [(1.0, 1.0, 0.3), (2.5, 4.0, 2.0), (6.0, 2.0, -2.5), (4.0, 6.5, math.pi / 2), (8.2, 8.2, -2.3),
         (3.0, 3.0, -0.8)]


@pytest.fixture(scope="module")
def house(tmp_path_factory):
    import os

    os.environ.setdefault("ARMP_NAV_CACHE", str(tmp_path_factory.mktemp("cache")))
    scene = scenes.load("two_story_house")
    tiny = SceneRenderer(scene, 96, 72, hfov=90.0, max_depth=10.0, renderer="tiny")
    raster = RasterRenderer(tiny.surfaces, 96, 72, hfov=90.0, max_depth=10.0)
    yield tiny, raster
    tiny.close()


def _edges(rgb: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """Pixels within one pixel of a depth jump > 2 cm or a colour jump > 8 levels."""
    d = np.pad(depth, 1, mode="edge")
    c = np.pad(rgb.astype(int), ((1, 1), (1, 1), (0, 0)), mode="edge")
    h, w = depth.shape
    dmax = np.max([d[i:i + h, j:j + w] for i in range(3) for j in range(3)], axis=0)
    dmin = np.min([d[i:i + h, j:j + w] for i in range(3) for j in range(3)], axis=0)
    cmax = np.max([c[i:i + h, j:j + w] for i in range(3) for j in range(3)], axis=0)
    cmin = np.min([c[i:i + h, j:j + w] for i in range(3) for j in range(3)], axis=0)
    return (dmax - dmin > 0.02) | ((cmax - cmin).max(axis=2) > 8)


def _cameras():
    out = []
    for x, y, yaw in POSES:
        z = 1.68 if (x, y) == (8.2, 8.2) else 0.0
        fwd = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        left = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
        eye = np.array([x, y, z + 0.4]) + fwd * HEAD_CAMERA_OFFSET[0] + left * HEAD_CAMERA_OFFSET[1]
        out.append((eye, fwd, np.array([0.0, 0.0, 1.0])))
    pitched = (np.array([5.0, 5.0, 0.45]), np.array([0.8, 0.3, 0.35]), np.array([0.0, 0.0, 1.0]))
    return out + [pitched]


def test_raster_draws_tinyrenderers_frames(house):
    tiny, raster = house
    cams = _cameras()
    rgb_r, dep_r = raster.views([c[0] for c in cams], [c[1] for c in cams], [c[2] for c in cams])
    for k, cam in enumerate(cams):
        rgb_t, dep_t = tiny.view(*cam)
        dt, dr = dep_t[..., 0], dep_r[k, ..., 0]
        assert (dt < 9.99).mean() > 0.5, "the pose should see the house"
        bad = (np.abs(dt - dr) > 1e-3 + 1e-4 * dt) | (np.abs(rgb_t.astype(int) - rgb_r[k].astype(int)).max(axis=2) > 2)
        assert bad.mean() <= 0.005, (k, bad.mean())
        assert not np.any(bad & ~_edges(rgb_t, dt)), (k, np.argwhere(bad & ~_edges(rgb_t, dt))[:5])


def test_raster_batch_and_parallel_give_the_same_bits(house):
    _, raster = house
    cams = _cameras()
    args = ([c[0] for c in cams], [c[1] for c in cams], [c[2] for c in cams])
    rgb, dep = RasterRenderer(raster.scene, 96, 72, parallel=True).views(*args)
    serial = RasterRenderer(raster.scene, 96, 72, parallel=False)
    rgb1, dep1 = serial.views(*args)
    np.testing.assert_array_equal(rgb, rgb1)
    np.testing.assert_array_equal(dep, dep1)
    one_rgb, one_dep = serial.view(*cams[2])
    np.testing.assert_array_equal(one_rgb, rgb[2])
    np.testing.assert_array_equal(one_dep, dep[2])


def test_near_plane_clipping_and_far_plane(tmp_path, monkeypatch):
    """A wall 3 cm ahead of the eye (inside the 5 cm near plane) is clipped away and a wall
    12 m ahead is beyond ``max_depth`` = 10 m: both renderers show the background (white,
    depth 10); a floor running from behind the camera to 6 m ahead is cut at the near plane
    and drawn from there on, its depth the analytic ``h / tan(angle below the axis)``."""
    import trimesh

    monkeypatch.setenv("ARMP_NAV_CACHE", str(tmp_path / "cache"))
    s = trimesh.Scene()
    for name, lo, hi, c in [("near", (1.03, -1, 0.0), (1.1, 1, 2.0), (200, 30, 30, 255)),
                            ("far", (13.0, -9, 0.0), (13.2, 9, 4.0), (30, 200, 30, 255)),
                            ("floor", (-2.0, -1, -0.1), (7.0, 1, 0.0), (90, 90, 200, 255))]:
        m = trimesh.creation.box(bounds=[lo, hi])
        m.visual.face_colors = c
        s.add_geometry(m, geom_name=name, node_name=name)
    tiny = SceneRenderer(s, 64, 48, renderer="tiny")
    raster = RasterRenderer(tiny.surfaces, 64, 48)
    cam = (np.array([1.0, 0.0, 0.5]), np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]))
    try:
        rgb_t, dep_t = tiny.view(*cam)
    finally:
        tiny.close()
    rgb_r, dep_r = raster.view(*cam)
    for rgb, dep in ((rgb_t, dep_t), (rgb_r, dep_r)):
        assert np.all(rgb[:20] == 255) and np.all(dep[:20] == pytest.approx(10.0, abs=1e-3))  # above the horizon
        row = 40  # below the horizon: the floor (z = 0) at h / tan(angle)
        tan_down = (row - 24 + 0.5) / 24 * math.tan(math.radians(raster.vfov / 2))
        assert dep[row, 32, 0] == pytest.approx(0.5 / tan_down, rel=0.05)
        assert rgb[row, 32, 2] > rgb[row, 32, 0]
    bad = np.abs(dep_t - dep_r)[..., 0] > 1e-3 + 1e-4 * dep_t[..., 0]
    assert bad.mean() <= 0.02 and not np.any(bad & ~_edges(rgb_t, dep_t[..., 0]))


def test_habitat_depth_rule():
    d = np.array([0.0, 0.05, 0.5, 3.0, 10.0, 12.0], np.float32)
    np.testing.assert_allclose(habitat_depth(d, 0.5, 10.0, False), [0.5, 0.5, 0.5, 3.0, 10.0, 10.0])
    np.testing.assert_allclose(habitat_depth(d, 0.5, 10.0, True), [0, 0, 0, 2.5 / 9.5, 1.0, 1.0], atol=1e-7)
    np.testing.assert_allclose(habitat_depth(d, 0.0, 10.0, True), [0, 0.005, 0.05, 0.3, 1.0, 1.0], atol=1e-7)


def test_env_depth_normalized_and_spaces_checked():
    """The env's depth is the wall distance of the room in front of the start, normalized
    by Habitat's rule; gymnasium's checker finds nothing to warn about."""
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    import armp_nav  # noqa: F401

    raw = gym.make("armp_nav/PointNav-v0", scene="obstacle_corridor", motion="teleport", width=32, height=32)
    norm = gym.make("armp_nav/PointNav-v0", scene="obstacle_corridor", motion="teleport", width=32, height=32,
                    normalize_depth=True, min_depth=0.5, max_depth=5.0)
    try:
        o1, _ = raw.reset(seed=3)
        o2, _ = norm.reset(seed=3)
        assert norm.observation_space["depth"].low.min() == 0.0 and norm.observation_space["depth"].high.max() == 1.0
        assert raw.observation_space["depth"].high.max() == 10.0
        want = (np.clip(o1["depth"], 0.5, 5.0) - 0.5) / 4.5
        np.testing.assert_allclose(o2["depth"], want, atol=2e-3)  # max_depth 5 vs 10: depth-buffer rounding only
        assert norm.observation_space.contains(o2) and raw.observation_space.contains(o1)
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            check_env(norm.unwrapped)
            # gymnasium's observation wrappers take the Dict as it is
            from gymnasium.wrappers import FilterObservation, FlattenObservation, RecordEpisodeStatistics

            flat = FlattenObservation(norm)
            o, _ = flat.reset(seed=3)
            assert flat.observation_space.contains(o) and o.dtype == np.float32
            cams = RecordEpisodeStatistics(FilterObservation(norm, ["rgb", "depth"]))
            o, *_ = cams.step(cams.action_space.sample())
            assert set(o) == {"rgb", "depth"} and cams.observation_space.contains(o)
        assert not w, [str(x.message) for x in w]
    finally:
        raw.close()
        norm.close()


def test_depth_options_are_checked():
    with pytest.raises(InvalidConfigError, match=r"min_depth=10.0 must be below max_depth=10.0"):
        EnvConfig(min_depth=10.0)
    with pytest.raises(InvalidConfigError, match=r"min_depth=-1 is out of range"):
        EnvConfig(min_depth=-1)
    with pytest.raises(InvalidConfigError, match="normalize_depth must be a bool, got 1"):
        EnvConfig(normalize_depth=1)
    with pytest.raises(InvalidConfigError, match="renderer='rast' is not valid.*did you mean 'raster'"):
        EnvConfig(renderer="rast")


def test_stable_baselines3_multi_input_policy_takes_the_spaces():
    """Where Stable-Baselines3 is installed: ``rgb`` is an image to it, the rest are boxes it
    flattens, and PPO's ``MultiInputPolicy`` trains a few steps on the env as it is."""
    pytest.importorskip("stable_baselines3")
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.preprocessing import is_image_space

    import armp_nav  # noqa: F401

    env = gym.make("armp_nav/PointNav-v0", scene="obstacle_corridor", motion="teleport", width=64, height=64,
                   normalize_depth=True, max_episode_steps=20)
    try:
        kinds = {k: is_image_space(s) for k, s in env.observation_space.spaces.items()}
        assert kinds == {"rgb": True, "depth": False, "pointgoal_with_gps_compass": False, "proprio": False}
        model = PPO("MultiInputPolicy", env, n_steps=16, batch_size=8, n_epochs=1, seed=0, device="cpu")
        model.learn(total_timesteps=16)
        action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
        assert env.action_space.contains(action)
    finally:
        env.close()
