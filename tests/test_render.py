"""Tests of headless rendering (pybullet DIRECT) and frame dumps.

Depth is checked against the analytic distance to a wall in a procedural room, colours
against the room's known wall colour, and the third-person view by removing the robot.
"""

from __future__ import annotations

import warnings

import cv2
import numpy as np
import pytest
import trimesh

from armp_nav import scenes
from armp_nav.sim import teleport
from armp_nav.sim.state import RobotState
from armp_nav.sim.config import EnvConfig
from armp_nav.sim.env import PointNavEnv
from armp_nav.sim.frames import FrameWriter, side_by_side
from armp_nav.sim.render import HEAD_CAMERA_OFFSET, SceneRenderer

RED = (200, 30, 30, 255)


def room_scene() -> trimesh.Scene:
    """4 x 3 m room (floor z = 0, walls 1.2 m); the east wall (x = 4) red."""
    s = trimesh.Scene()
    for name, lo, hi, c in [
        ("floor", (-0.1, -0.1, -0.1), (4.1, 3.1, 0.0), (200, 190, 170, 255)),
        ("west", (-0.1, -0.1, 0), (0, 3.1, 1.2), (120, 120, 130, 255)),
        ("east", (4.0, -0.1, 0), (4.1, 3.1, 1.2), RED),
        ("south", (0, -0.1, 0), (4.0, 0, 1.2), (120, 120, 130, 255)),
        ("north", (0, 3.0, 0), (4.0, 3.1, 1.2), (120, 120, 130, 255)),
    ]:
        lo, hi = np.array(lo, float), np.array(hi, float)
        m = trimesh.creation.box(extents=hi - lo)
        m.apply_translation((lo + hi) / 2)
        m.visual.vertex_colors = np.tile(c, (len(m.vertices), 1))
        s.add_geometry(m, geom_name=name, node_name=name)
    return s


@pytest.fixture(scope="module")
def room_renderer(tmp_path_factory):
    import os

    os.environ.setdefault("ARMP_NAV_CACHE", str(tmp_path_factory.mktemp("cache")))
    r = SceneRenderer(room_scene(), 32, 32, hfov=90.0, max_depth=10.0)
    yield r
    r.close()


def stance(position, yaw) -> RobotState:
    import navmesh

    nm = navmesh.bake(room_scene(), navmesh.NavMeshSettings())
    params = teleport.init(nm, 1, EnvConfig(motion="teleport"))
    return teleport.stance(params, np.array([position], float), np.array([yaw], float))


def test_depth_matches_the_wall_distance(room_renderer):
    st = stance((1.0, 1.5, 0.0), 0.0)
    rgb, depth = room_renderer.egocentric(st)
    assert rgb.shape == (32, 32, 3) and rgb.dtype == np.uint8
    assert depth.shape == (32, 32, 1) and depth.dtype == np.float32
    eye = st.base_pos[0] + HEAD_CAMERA_OFFSET
    want = 4.0 - eye[0]  # z-depth of the wall plane facing the camera, the same at every pixel on it
    wall = depth[12:18, 10:22, 0]  # wall top 4.6 px above the centre row, its foot 2.6 px below
    np.testing.assert_allclose(wall, want, atol=0.03)
    # the red wall straight ahead, the floor at the bottom
    c = rgb[15, 16].astype(int)
    assert c[0] > 120 and c[0] > 2 * c[1] and c[0] > 2 * c[2]
    b = rgb[31, 16].astype(int)
    assert abs(b[0] - b[2]) < 60 and b[1] > 80
    # the floor's depth at the bottom row: the camera height over tan(angle below the axis)
    h = eye[2]
    row = 31
    tan_down = (row + 0.5 - 16) / 16 * np.tan(np.radians(45))
    assert depth[row, 16, 0] == pytest.approx(h / tan_down, rel=0.08)


def test_egocentric_view_is_from_head_height(room_renderer):
    st = stance((1.0, 1.5, 0.0), 0.0)
    eye, fwd, up = room_renderer.head_camera(st)
    assert 0.35 < eye[2] < 0.55  # the Aliengo's head, not a human's eye height
    np.testing.assert_allclose(fwd, [1, 0, 0], atol=1e-9)
    np.testing.assert_allclose(up, [0, 0, 1], atol=1e-9)


def test_third_person_view_shows_the_robot(room_renderer):
    st = stance((2.0, 1.5, 0.0), 0.0)
    with_robot = room_renderer.third_person(st, width=64, height=48)
    away = st.copy()
    away.base_pos[0] += [0.0, 0.0, -50.0]
    room_renderer.pose(away)
    without = room_renderer.third_person(st, width=64, height=48, pose=False)
    diff = np.abs(with_robot.astype(int) - without.astype(int)).sum(axis=2) > 30
    assert diff[16:40, 20:44].mean() > 0.1  # the robot fills the middle of the frame
    assert diff[:, :8].mean() < 0.02  # and nothing else changed


def test_egl_falls_back_with_a_warning_or_works():
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        r = SceneRenderer(room_scene(), 16, 16, renderer="egl")
    try:
        assert r.renderer_name == "egl" or any("falling back" in str(x.message) for x in w)
        rgb, depth = r.egocentric(stance((1.0, 1.5, 0.0), 0.0))
        assert rgb.shape == (16, 16, 3)
    finally:
        r.close()


def test_frame_writer_png_mp4_contact_sheet(tmp_path):
    fw = FrameWriter(tmp_path / "out", fps=10)
    for k in range(6):
        a = np.full((30, 40, 3), 40 * k, np.uint8)
        fw.add(side_by_side([a, a[:, :20]], height=30))
    mp4 = fw.close()
    sheet = fw.contact_sheet(n=4, columns=2, width=200)
    assert sorted(p.name for p in (tmp_path / "out" / "frames").iterdir())[0] == "frame_00000.png"
    assert len(list((tmp_path / "out" / "frames").iterdir())) == 6
    cap = cv2.VideoCapture(str(mp4))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == 6
    assert cv2.imread(str(sheet)).shape[1] == 200


def test_env_rgb_array_render_has_three_panels():
    env = PointNavEnv(scene="obstacle_corridor", motion="teleport", render_mode="rgb_array", width=32, height=32)
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape[0] == 240 and frame.shape[1] > 3 * 200
    env.close()


def test_rgb_array_frames_work_with_gymnasium_render_wrappers():
    import gymnasium as gym
    from gymnasium.wrappers import RenderCollection

    import armp_nav  # noqa: F401

    env = RenderCollection(gym.make("armp_nav/PointNav-v0", scene="obstacle_corridor", motion="teleport",
                                    render_mode="rgb_array", width=32, height=32))
    env.reset(seed=0)
    env.step(env.action_space.sample())
    frames = env.render()
    assert len(frames) == 2 and all(f.shape == frames[0].shape and f.dtype == np.uint8 for f in frames)
    env.close()
