"""Habitat's frame at the file boundary (``armp_nav.datasets.habitat_frame``).

The decisive check is geometric: a room built by hand in Habitat's coordinates (walls at
known distances north / west / south / east of the origin, Habitat's -z being "north"),
written as a y-up glTF and as a z-up stage with habitat-sim's stage config, and
hand-written Habitat episodes at the origin with rotations about +y.  The agent's forward
ray, cast in the project's frame from the episode as read, must hit the wall habitat-sim's
conventions put in front of it (``FRONT = -z`` rotated by the quaternion), at the known
distance.
"""

from __future__ import annotations

import gzip
import json
import math

import numpy as np
import pytest
import trimesh

from armp_nav import scenes
from armp_nav.datasets import habitat_frame as hf
from armp_nav.datasets.stage import stage_up_axis
from armp_nav.sim import episodes as ep

#: walls around the origin in Habitat's frame: name -> (box lo, box hi, distance from the origin)
WALLS_H = {
    "north": ((-4.0, 0.0, -3.1), (4.0, 2.0, -3.0), 3.0),   # -z: straight ahead of the identity rotation
    "west": ((-2.1, 0.0, -4.0), (-2.0, 2.0, 4.0), 2.0),    # -x
    "south": ((-4.0, 0.0, 1.5), (4.0, 2.0, 1.6), 1.5),     # +z
    "east": ((2.5, 0.0, -4.0), (2.6, 2.0, 4.0), 2.5),      # +x
}
FLOOR_H = ((-4.0, -0.1, -4.0), (4.0, 0.0, 4.0))
#: Habitat rotation angle about +y -> (wall hit first, distance); forward = (-sin a, 0, -cos a)_h
CASES = {
    0.0: ("north", 3.0),
    math.pi / 2: ("west", 2.0),
    math.pi: ("south", 1.5),
    -math.pi / 2: ("east", 2.5),
    3 * math.pi / 2: ("east", 2.5),           # habitat-lab draws a in [0, 2 pi): cos(a/2) < 0
    math.pi / 4: ("west", 2.0 * math.sqrt(2)),  # (-0.707, 0, -0.707): west at x = -2 before north at z = -3
}


def _boxes_h():
    return [FLOOR_H] + [(lo, hi) for lo, hi, _ in WALLS_H.values()]


def _scene(boxes) -> trimesh.Scene:
    s = trimesh.Scene()
    for i, (lo, hi) in enumerate(boxes):
        s.add_geometry(trimesh.creation.box(bounds=[lo, hi]), geom_name=f"b{i}", node_name=f"b{i}")
    return s


def _habitat_to_zup_stage_file(lo, hi):
    """A Habitat-frame box in the axes of a z-up stage file (up +z, front +y).  habitat-sim's
    ``rotationFrameToWorld`` takes file up (+z) to +y and file front (+y) to -z, so file
    (x, y, z) sits at Habitat (x, z, -y), i.e. file = (x_h, -z_h, y_h)."""
    a = np.array([[lo[0], -lo[2], lo[1]], [hi[0], -hi[2], hi[1]]])
    return a.min(0), a.max(0)


def _episode_file(tmp_path, scene_id, angle):
    d = {"episode_id": "0", "scene_id": str(scene_id), "start_position": [0.0, 0.0, 0.0],
         "start_rotation": [0.0, math.sin(angle / 2), 0.0, math.cos(angle / 2)],
         "info": {"geodesic_distance": 1.0}, "goals": [{"position": [1.0, 0.0, 0.0], "radius": 0.2}],
         "shortest_paths": None, "start_room": None}
    p = tmp_path / "ep.json.gz"
    p.write_bytes(gzip.compress(json.dumps({"episodes": [d]}).encode()))
    return p


def _forward_hit(mesh: trimesh.Trimesh, e: ep.Episode) -> float:
    origin = np.array(e.start_position) + [0.0, 0.0, 0.5]
    direction = np.array([math.cos(e.start_yaw), math.sin(e.start_yaw), 0.0])
    loc, _, _ = mesh.ray.intersects_location([origin], [direction])
    assert len(loc), "the forward ray hits nothing"
    return float(np.min(np.linalg.norm(loc - origin, axis=1)))


def _hits_for_scene(tmp_path, scene_path, up_axis):
    loaded = scenes.load(scene_path, up_axis=up_axis)
    mesh = loaded.to_geometry() if hasattr(loaded, "to_geometry") else loaded.dump(concatenate=True)
    out = {}
    for angle in CASES:
        (e,) = ep.read(_episode_file(tmp_path, scene_path, angle))
        out[angle] = _forward_hit(mesh, e)
    return out


def test_agent_faces_the_wall_habitat_puts_in_front_of_it_y_up_gltf(tmp_path):
    path = tmp_path / "walls.glb"
    _scene(_boxes_h()).export(str(path), file_type="glb")  # glTF is y-up: Habitat's world as stored
    hits = _hits_for_scene(tmp_path, path, None)
    for angle, (_, dist) in CASES.items():
        assert hits[angle] == pytest.approx(dist, abs=1e-6), angle


def test_agent_faces_the_same_wall_in_a_z_up_stage_with_its_config(tmp_path):
    path = tmp_path / "walls_zup.glb"
    _scene([_habitat_to_zup_stage_file(lo, hi) for lo, hi in _boxes_h()]).export(str(path), file_type="glb")
    (tmp_path / "walls_zup.stage_config.json").write_text(json.dumps(
        {"render_asset": "walls_zup.glb", "up": [0, 0, 1], "front": [0, 1, 0]}))
    axis = stage_up_axis(path)
    assert axis == "z"
    hits = _hits_for_scene(tmp_path, path, axis)
    for angle, (_, dist) in CASES.items():
        assert hits[angle] == pytest.approx(dist, abs=1e-6), angle


def test_forward_from_the_full_quaternion_matches_the_yaw_rule():
    rng = np.random.default_rng(0)
    for a in rng.uniform(0, 2 * np.pi, 200):
        q = [0.0, math.sin(a / 2), 0.0, math.cos(a / 2)]
        fwd = hf.position_from_habitat(hf.forward_from_habitat(q))
        yaw = hf.yaw_from_habitat(q)
        np.testing.assert_allclose(fwd, [math.cos(yaw), math.sin(yaw), 0.0], atol=1e-12)
    assert hf.yaw_from_habitat([0, 0, 0, 1]) == pytest.approx(math.pi / 2)  # identity faces our +y


def test_position_round_trips_are_exact_and_the_matrix_is_glTFs():
    rng = np.random.default_rng(1)
    p = rng.normal(size=(500, 3)) * 50
    assert np.array_equal(hf.position_to_habitat(hf.position_from_habitat(p)), p)
    assert np.array_equal(hf.position_from_habitat(hf.position_to_habitat(p)), p)
    np.testing.assert_array_equal(hf.position_from_habitat(p), p @ hf.HABITAT_TO_WORLD.T)
    np.testing.assert_array_equal(hf.HABITAT_TO_WORLD, np.asarray(scenes.Y_UP_TO_Z_UP)[:3, :3])
    np.testing.assert_array_equal(hf.WORLD_TO_HABITAT @ hf.HABITAT_TO_WORLD, np.eye(3))
    assert np.linalg.det(hf.HABITAT_TO_WORLD) == pytest.approx(1.0)
    # Habitat's up is ours, its forward -z is our +y, its right +x is our +x
    np.testing.assert_array_equal(hf.position_from_habitat(hf.HABITAT_UP), [0, 0, 1])
    np.testing.assert_array_equal(hf.position_from_habitat(hf.HABITAT_FRONT), [0, 1, 0])


def test_yaw_round_trips():
    rng = np.random.default_rng(2)
    for yaw in np.concatenate([rng.uniform(-np.pi, np.pi, 300), [0.0, np.pi, -np.pi / 2, np.pi / 2]]):
        q = hf.yaw_to_habitat(yaw)
        assert q[0] == 0.0 and q[2] == 0.0 and math.hypot(q[1], q[3]) == pytest.approx(1.0, abs=1e-15)
        assert abs(hf.wrap_angle(hf.yaw_from_habitat(q) - yaw)) < 1e-15
    for a in rng.uniform(0, 2 * np.pi, 300):  # habitat-lab's generator's range, cos(a/2) of either sign
        q = [0.0, math.sin(a / 2), 0.0, math.cos(a / 2)]
        back = hf.yaw_to_habitat(hf.yaw_from_habitat(q))
        assert abs(hf.wrap_angle(hf.habitat_rotation_angle(back) - a)) < 1e-14
    assert hf.wrap_angle(-math.pi) == math.pi and hf.wrap_angle(3 * math.pi) == pytest.approx(math.pi)


@pytest.mark.parametrize("q, match", [
    ([0, 0, 0.6, 0.8], "about Habitat's \\+y"),     # the old z-up dialect's rotation
    ([0, 0.5, 0, 0.5], "not a unit quaternion"),
    ([0, 1, 0], "4 numbers"),
    ([0, float("nan"), 0, 1], "NaN"),
    ("abcd", "4 numbers"),
    ([0, True, 0, 1], "real numbers"),
])
def test_bad_rotations_are_refused_saying_why(q, match):
    with pytest.raises(ValueError, match=match):
        hf.yaw_from_habitat(q)


def _shortest_arc(a, b):
    """Rotation matrix of the shortest arc taking unit a to unit b (Magnum's Quaternion::rotation)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    v, c = np.cross(a, b), float(a @ b)
    if np.linalg.norm(v) < 1e-12:
        assert c > 0, "antiparallel: no unique shortest arc"
        return np.eye(3)
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1 + c)


@pytest.mark.parametrize("up, front", [((0, 0, 1), (0, 1, 0)), ((0, 1, 0), (0, 0, -1)), ((1, 0, 0), (0, 1, 0)),
                                       ((0, 0, 1), (1, 0, 0)), ((0, 0.6, 0.8), (0, 0.8, -0.6))])
def test_frame_rotation_is_habitat_sims_rotation_frame_to_world(up, front):
    # CoordinateFrame::rotationWorldToFrame = rotation(R_up(FRONT) -> front) * R_up, R_up = rotation(UP -> up)
    r_up = _shortest_arc(hf.HABITAT_UP, up)
    world_to_frame = _shortest_arc(r_up @ np.array(hf.HABITAT_FRONT), front) @ r_up
    np.testing.assert_allclose(hf.frame_rotation(up, front), world_to_frame.T, atol=1e-12)


def test_stage_to_world_for_the_two_scene_frames():
    np.testing.assert_array_equal(hf.stage_to_world((0, 0, 1), (0, 1, 0)), np.eye(4))  # Gibson / MP3D: as stored
    np.testing.assert_array_equal(hf.stage_to_world((0, 1, 0), (0, 0, -1)), scenes.Y_UP_TO_Z_UP)  # glTF
