"""``armp-nav demo`` end to end (teleport backend, small renders) and its path follower."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from armp_nav.cli import main
from armp_nav.cli.demo import PathFollower, path_distance


def test_path_distance_against_hand_values():
    path = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 2.0, 0.0]])
    d = path_distance(np.array([[1.0, 0.5, 0.0], [3.0, 1.0, 0.0], [1.0, 0.0, 0.3]]), path)
    np.testing.assert_allclose(d, [0.5, 1.0, 0.3])


def test_follower_progress_never_goes_back():
    f = PathFollower(np.array([[0.0, 0.0, 0.0], [4.0, 0.0, 0.0]]), lookahead=1.0)
    w = f.waypoint(np.array([1.0, 0.2, 0.0]), 0.0)
    np.testing.assert_allclose(w, [1.0, -0.2, 0.0][:2], atol=1e-9)
    f.waypoint(np.array([0.5, 0.0, 0.0]), 0.0)
    assert f.s == pytest.approx(1.0)


def test_demo_reaches_the_goal_and_writes_its_files(tmp_path, capsys):
    out = tmp_path / "demo"
    rc = main(["demo", "--scene", "obstacle_corridor", "--motion", "teleport", "--width", "32", "--height", "32",
               "--time-budget", "0.3", "--speed", "1.0", "--time-step", "1.0", "--png", "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "REACHED" in text and "deviation" in text and "wall time" in text
    for name in ("demo.mp4", "demo_contact_sheet.png", "topdown.png"):
        assert (out / name).is_file(), name
    frames = sorted((out / "frames").iterdir())
    assert len(frames) > 4
    img = cv2.imread(str(frames[0]))
    assert img.shape[0] == 240 and img.shape[1] > 3 * 200


def test_demo_bad_goal_is_a_clear_error(tmp_path, capsys):
    rc = main(["demo", "--scene", "obstacle_corridor", "--motion", "teleport", "--goal", "kitchen", "--no-video",
               "--out", str(tmp_path)])
    assert rc == 2
    assert "far_end" in capsys.readouterr().err


def test_default_demo_route_climbs_to_the_upper_floor(tmp_path, capsys):
    """The default demo's route (two_story_house, start -> upper_room, up the stairs) with the
    teleport backend and no video: the follower must reach the goal on the upper floor."""
    rc = main(["demo", "--motion", "teleport", "--no-video", "--time-budget", "0.5", "--out", str(tmp_path)])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "REACHED" in text and "floor upper" in text
    assert (tmp_path / "topdown.png").is_file()
