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
from armp_nav.sim.video import FrameWriter, side_by_side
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


def _probe(path) -> str:
    """ffmpeg's description of the file's streams (``ffmpeg -i``, the imageio-ffmpeg binary)."""
    import subprocess

    from armp_nav.sim.video import ffmpeg_exe

    res = subprocess.run([ffmpeg_exe(), "-hide_banner", "-i", str(path)], capture_output=True, text=True)
    return res.stderr  # "At least one output file must be specified" (exit 1) after the stream info


def test_frame_writer_mp4_is_h264_a_browser_plays(tmp_path):
    from armp_nav.sim.video import FrameWriter

    fw = FrameWriter(tmp_path / "out", fps=7.5, png=False)
    frames = []
    for k in range(15):  # a bright square moving right on a dark ground, odd size 41 x 31
        a = np.full((31, 41, 3), 30, np.uint8)
        a[10:20, 2 * k:2 * k + 10] = (230, 60, 40)
        frames.append(a)
        fw.add(a)
    mp4 = fw.close()
    assert not (tmp_path / "out" / "frames").exists()  # png=False
    info = _probe(mp4)
    video = [line for line in info.splitlines() if "Video:" in line]
    assert len(video) == 1, info
    assert "Video: h264" in video[0] and "yuv420p" in video[0] and "40x30" in video[0], video[0]
    assert "7.50 fps" in video[0], video[0]
    data = mp4.read_bytes()
    assert data[4:8] == b"ftyp" and data.index(b"moov") < data.index(b"mdat")  # +faststart
    cap = cv2.VideoCapture(str(mp4))
    decoded = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        decoded.append(f[:, :, ::-1])
    assert len(decoded) == 15
    for k in (0, 7, 14):  # the square where it was drawn (lossy, so within a tolerance)
        want = cv2.resize(frames[k], (40, 30), interpolation=cv2.INTER_AREA).astype(int)
        assert np.abs(decoded[k].astype(int) - want).mean() < 6


def test_frame_writer_rejects_bad_input(tmp_path):
    from armp_nav.errors import InvalidConfigError
    from armp_nav.sim.video import FrameWriter, VideoFrameError

    with pytest.raises(InvalidConfigError, match="fps must be a positive number, got 0"):
        FrameWriter(tmp_path, fps=0)
    with pytest.raises(VideoFrameError, match=r"\(h, w, 3\) RGB.*\(30, 40\)"):
        FrameWriter(tmp_path).add(np.zeros((30, 40), np.uint8))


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


def _vertex_coloured_wall_obj(path) -> None:
    """The room's floor (grey) and, at x = 4 facing -x, a wall whose vertices are red where
    y < 1.5 and green where y > 1.5 (OBJ ``v x y z r g b``; no vertex shared between halves)."""
    lines = []
    quads = [
        ((-0.1, -0.1, 0.0), (4.1, -0.1, 0.0), (4.1, 3.1, 0.0), (-0.1, 3.1, 0.0), (0.6, 0.6, 0.6)),  # floor, up
        ((4.0, 0.0, 0.0), (4.0, 0.0, 1.2), (4.0, 1.5, 1.2), (4.0, 1.5, 0.0), (0.9, 0.1, 0.1)),  # red, facing -x
        ((4.0, 1.5, 0.0), (4.0, 1.5, 1.2), (4.0, 3.0, 1.2), (4.0, 3.0, 0.0), (0.1, 0.9, 0.1)),  # green
    ]
    faces = []
    for q, (a, b, c, d, rgb) in enumerate(quads):
        for x, y, z in (a, b, c, d):
            lines.append(f"v {x} {y} {z} {rgb[0]} {rgb[1]} {rgb[2]}")
        o = 4 * q + 1
        faces += [f"f {o} {o + 1} {o + 2}", f"f {o} {o + 2} {o + 3}"]
    path.write_text("\n".join(lines + faces) + "\n")


def test_obj_vertex_colours_are_rendered(tmp_path, monkeypatch):
    monkeypatch.setenv("ARMP_NAV_CACHE", str(tmp_path / "cache"))
    p = tmp_path / "coloured_wall.obj"
    _vertex_coloured_wall_obj(p)
    scene = scenes.load(p)
    assert {g.visual.kind for g in scene.geometry.values()} == {"vertex"}  # trimesh kept the colours
    r = SceneRenderer(scene, 32, 32, hfov=90.0, max_depth=10.0)
    try:
        rgb, _ = r.egocentric(stance((1.0, 1.5, 0.0), 0.0))
    finally:
        r.close()
    # looking along +x from y = 1.5: +y (green) is on the image's left, -y (red) on its right
    left, right = rgb[14:17, 9:14].reshape(-1, 3).astype(int), rgb[14:17, 19:24].reshape(-1, 3).astype(int)
    assert np.all(left[:, 1] > 100) and np.all(left[:, 1] > 3 * left[:, 0]) and np.all(left[:, 1] > 3 * left[:, 2])
    assert np.all(right[:, 0] > 100) and np.all(right[:, 0] > 3 * right[:, 1]) and np.all(right[:, 0] > 3 * right[:, 2])
    floor = rgb[31, 16].astype(int)  # the grey floor stays grey
    assert floor.max() - floor.min() < 10 and floor[0] > 60


def test_per_face_colours_in_memory_and_the_palette_limit(tmp_path, monkeypatch):
    """A trimesh with per-face colours (one geometry, two colours) is drawn in both; more
    distinct colours than the palette holds are quantized, each channel within its step."""
    from armp_nav.sim import render

    monkeypatch.setenv("ARMP_NAV_CACHE", str(tmp_path / "cache"))
    s = room_scene()
    wall = trimesh.creation.box(bounds=[[3.9, 0.0, 0.0], [4.0, 3.0, 1.2]])
    centres = wall.triangles_center
    wall.visual.face_colors = np.where((centres[:, 1] < 1.5)[:, None], [20, 20, 220, 255], [230, 200, 20, 255])
    s.add_geometry(wall, geom_name="two_tone", node_name="two_tone")
    parts = render.scene_obj_files(s)
    assert sum(p.texture is not None for p in parts) == 1
    r = SceneRenderer(s, 32, 32, hfov=90.0, max_depth=10.0)
    try:
        rgb, _ = r.egocentric(stance((1.0, 1.5, 0.0), 0.0))
    finally:
        r.close()
    left, right = rgb[15, 8].astype(int), rgb[15, 24].astype(int)  # +y: yellow, -y: blue
    assert left[0] > 2 * left[2] and left[1] > 2 * left[2]
    assert right[2] > 2 * right[0] and right[2] > 2 * right[1]

    rng = np.random.default_rng(0)
    colours = rng.uniform(0, 1, (20000, 4))
    palette, index = render._palette(colours)
    assert len(palette) <= render.MAX_PALETTE_COLORS and index.shape == (20000,)
    err = np.abs(palette[index].astype(float) - colours[:, :3] * 255)
    assert err.max() <= 16.5  # 4 bits a channel: within half a step of 32 (+ rounding)
    exact, idx = render._palette(colours[:50])
    np.testing.assert_array_equal(exact[idx], np.round(colours[:50, :3] * 255).astype(np.uint8))
