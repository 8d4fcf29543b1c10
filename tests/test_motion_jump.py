"""The jump template (from a library), the box detector on the forward probes, and the
planner's jump target."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import armp_nav
import navmesh
from armp_nav import scenes
from armp_nav.motion.dataset import smooth_velocity
from armp_nav.motion.features import DT, PROBE_AHEAD
from armp_nav.motion.jump import BEFORE, JumpTemplate, find_box, jump_template
from armp_nav.motion.planner import ARMP, ARMPConfig


def _fake_library():
    """Two box trajectories with linear speed ramps and known flights, a mirrored copy
    and a stair trajectory (both to be ignored)."""
    arrays = {k: [] for k in ("traj_id", "contacts", "base_vel", "base_pos")}
    meta = []
    spec = [(0.3, 40, 1.0, "box", False), (0.5, 60, 2.0, "box", False), (0.9, 50, 1.0, "box", True),
            (0.7, 30, 1.0, "stairs_up", False)]
    for t, (v0, f0, edge, kind, mirrored) in enumerate(spec):
        T = 150
        v = v0 + 0.01 * np.arange(T)
        x = np.concatenate([[0.0], np.cumsum(v[:-1]) * DT])
        c = np.ones((T, 4), bool)
        c[f0:f0 + 10] = False
        arrays["traj_id"].append(np.full(T, t))
        arrays["contacts"].append(c)
        arrays["base_vel"].append(np.column_stack([v, 0 * v, 0 * v]))
        arrays["base_pos"].append(np.column_stack([x, 0 * x, 0 * x + 0.4]))
        rises = [0.2, -0.2] if kind == "box" else [0.2, 0.2]
        meta.append(dict(kind="jump" if kind == "box" else kind, mirrored=mirrored,
                         terrain=dict(kind=kind, edges=[edge, edge + 0.4], rises=rises)))
    return SimpleNamespace(arrays={k: np.concatenate(v) for k, v in arrays.items()}, meta=meta), spec


def test_the_template_is_the_mean_jump_around_take_off():
    lib, spec = _fake_library()
    tpl = jump_template(lib)
    A = lib.arrays
    vs = smooth_velocity(A["base_vel"][:, :2], A["traj_id"])[:, 0]
    want, off = [], []
    for t in (0, 1):
        sel = np.nonzero(A["traj_id"] == t)[0]
        f0, edge = spec[t][1], spec[t][2]
        want.append(vs[sel][f0 - BEFORE: f0 + 45])
        off.append(A["base_pos"][sel[f0], 0] - edge)
    assert tpl.n == 2 and tpl.first == -BEFORE and len(tpl.speed) == BEFORE + 45
    np.testing.assert_allclose(tpl.speed, np.mean(want, 0), atol=1e-12)
    # a linear ramp survives the centred moving average: the mean of the two ramps
    np.testing.assert_allclose(tpl.speed[0], 0.4 + 0.01 * (50 - BEFORE), atol=1e-12)
    np.testing.assert_allclose(tpl.takeoff_m, np.mean(off), atol=1e-12)
    assert tpl.height == (0.2, 0.2) and np.allclose(tpl.depth, 0.4)
    again = JumpTemplate.from_dict(tpl.to_dict())
    np.testing.assert_allclose(again.speed, tpl.speed, atol=1e-5)
    assert again.first == tpl.first and again.n == 2
    # outside the template: the cruise speed
    np.testing.assert_allclose(tpl.speeds(np.array([-BEFORE - 1, -BEFORE, 44, 45]), 0.25),
                               [0.25, tpl.speed[0], tpl.speed[-1], 0.25])
    lib.meta = [m for m in lib.meta if m["terrain"]["kind"] != "box"]
    assert jump_template(lib) is None


def _tpl():
    return JumpTemplate(np.ones(54), -9, -0.24, (0.2, 0.2), (0.4, 0.4), 16)


def test_find_box_sees_the_box_not_a_stair_nor_a_tall_or_deep_block():
    x = PROBE_AHEAD
    box = np.where((x > 0.32) & (x < 0.72), 0.2, 0.0) + 1.0  # on an upper floor: heights are relative
    stair = 1.0 + 0.21 * np.floor(np.clip(x - 0.12, 0, None) / 0.3 + (x > 0.12))
    tall = np.where((x > 0.32) & (x < 0.72), 0.45, 0.0)
    deep = np.where((x > 0.12) & (x < 0.92), 0.2, 0.0)
    edge = find_box(np.stack([box, stair, tall, deep, 0 * x]), _tpl())
    assert abs(edge[0] - 0.32) <= 0.025
    assert np.isnan(edge[1:]).all()
    beyond = np.where(x > 0.7, 0.2, 0.0)  # its far edge not in view yet: not (yet) a box
    assert np.isnan(find_box(beyond[None], _tpl())).all()
    assert np.isnan(find_box(np.zeros((2, 3)), _tpl())).all()  # a model without probes


@pytest.fixture(scope="module")
def corridor():
    return (navmesh.NavMesh.load(scenes.SCENES_DIR / "obstacle_corridor.navmesh"),
            scenes.load_info("obstacle_corridor")["features"]["obstacle"])


def _walk(p, n, cmd):
    return [p.step(cmd) for _ in range(n)]


def test_the_planner_times_its_target_to_the_jump(corridor):
    """Walking at the box the target takes the template's burst (> 1.3 m/s between
    samples) before the take-off, the frames say so; with ``jump=False`` the target
    stays at the commanded speed and the robot is never jumping."""
    nm, ob = corridor
    out = {}
    for jump in (True, False):
        p = ARMP.load(config=ARMPConfig(jump=jump))
        assert (p.jump_template is not None) == jump
        p.reset(position=(ob["x"][0] - 1.0, 0.0, 0.0), yaw=0.0, navmesh=nm)
        fs = _walk(p, 150, armp_nav.VelocityCommand(0.3, 0.0, 0.0))
        tgt = np.array([f.target for f in fs])  # (T, 6, 2)
        speed = np.linalg.norm(np.diff(tgt, axis=1), axis=-1) / (5 * DT)  # between future samples
        out[jump] = (np.array([f.jumping for f in fs]), speed.max(1))
    jumping, top = out[True]
    assert jumping.any() and not jumping[:10].any()
    first = int(np.argmax(jumping))
    assert top[:first + 12].max() > 1.3  # the burst is in view before and around the take-off
    assert not out[False][0].any() and out[False][1].max() < 0.5


def test_no_jump_on_stairs_nor_when_turning(corridor):
    nm, ob = corridor
    p = ARMP.load()
    p.reset(position=(ob["x"][0] - 1.0, 0.0, 0.0), yaw=0.0, navmesh=nm)
    assert not any(f.jumping for f in _walk(p, 60, armp_nav.VelocityCommand(0.3, 0.0, 0.6)))
    house = navmesh.NavMesh.load(scenes.SCENES_DIR / "two_story_house.navmesh")
    st = scenes.load_info("two_story_house")["features"]["stairs"]
    p.reset(position=(st["x_range"][0] - 0.6, st["bottom_xy"][1], 0.0), yaw=0.0, navmesh=house)
    assert not any(f.jumping for f in _walk(p, 120, armp_nav.VelocityCommand(0.3, 0.0, 0.0)))


def _box_surface():
    """Floor z = 0 and a 0.2 m box over x in [1, 1.4] (the corridor's obstacle, in small)."""
    import trimesh
    from navmesh.raycast import SurfaceHeights

    floor = trimesh.creation.box(bounds=[[-1.0, -1.0, -0.1], [3.0, 1.0, 0.0]])
    box = trimesh.creation.box(bounds=[[1.0, -0.5, 0.0], [1.4, 0.5, 0.2]])
    return tuple(SurfaceHeights(trimesh.util.concatenate([floor, box])).kernel_view)


def _sphere_box_depth(c, r):
    """Penetration (m, > 0 inside) of a sphere into the box [1, 1.4] x [-0.5, 0.5] x [0, 0.2], exactly."""
    q = np.clip(c, [1.0, -0.5, 0.0], [1.4, 0.5, 0.2])
    return r - np.linalg.norm(c - q)


@pytest.mark.parametrize("gap", [0.001, 0.008, 0.015, 0.024])
def test_a_landing_toe_beside_a_box_face_is_moved_clear(gap):
    """A stance foot landing ``gap`` from the box's face (less than the toe radius) ends
    clear of it (exact sphere-box distance), moved away from the face only, by at most
    the radius and a ring; a locked foot stays."""
    from armp_nav.motion._kernels import toes as K
    from armp_nav.robot import aliengo

    r = aliengo().foot_radius
    surf = _box_surface()
    feet = np.array([[[1.0 - gap, 0.1, r], [0.5, 0.1, r], [1.0 - gap, -0.1, r], [2.0, 0.0, r]]])
    fg = np.zeros((1, 4))
    shown = np.ones((1, 4), bool)
    lock = np.array([[False, False, True, False]])
    before = feet.copy()
    assert _sphere_box_depth(feet[0, 0], r) > 0
    K.clear_toes(feet, fg, shown, lock, np.array([0.8]), r, surf, np.empty((1, 3)), np.empty(1))
    assert _sphere_box_depth(feet[0, 0], r) <= 0
    assert feet[0, 0, 0] < before[0, 0, 0] and abs(feet[0, 0, 1] - before[0, 0, 1]) < 1e-9
    assert before[0, 0, 0] - feet[0, 0, 0] <= 1.25 * r + 1e-3
    np.testing.assert_array_equal(feet[0, 1:], before[0, 1:])  # far from the box, locked, on the floor beyond


@pytest.mark.parametrize("gap", [0.002, 0.012, 0.022])
def test_a_swing_toe_low_beside_a_box_face_is_lifted_over_its_edge(gap):
    from armp_nav.motion._kernels import toes as K
    from armp_nav.robot import aliengo

    r = aliengo().foot_radius
    surf = _box_surface()
    up = K.toe_reach(1.0 - gap, 0.0, 0.08, r, 0.8, surf, np.empty((1, 3)), np.empty(1), np.empty(K.TOE_DIRS))
    assert 0.2 < up <= 0.2 + r + 1e-9
    assert _sphere_box_depth(np.array([1.0 - gap, 0.0, up]), r) <= 0
    assert K.toe_reach(0.9, 0.0, 0.08, r, 0.8, surf, np.empty((1, 3)), np.empty(1),
                        np.empty(K.TOE_DIRS)) == -np.inf  # 10 cm away: nothing to clear


def test_the_shipped_model_jumps_the_corridor_box_without_touching_it(corridor):
    """The issue's obstacle: from 1.2 m at 0.3 m/s the robot leaves the ground (a hop on
    and a hop off) and no toe, leg or trunk shape of the URDF enters the box (pybullet
    closest points, every frame)."""
    import trimesh

    from armp_nav.collision import CollisionChecker

    nm, ob = corridor
    box = CollisionChecker(trimesh.creation.box(bounds=np.array([[ob["x"][0], ob["y"][0], 0.0],
                                                                 [ob["x"][1], ob["y"][1], ob["height"]]])))
    p = ARMP.load()
    p.reset(position=(ob["x"][0] - 1.2, 0.0, 0.0), yaw=0.0, navmesh=nm, scene=scenes.load("obstacle_corridor"))
    fs = _walk(p, 310, armp_nav.VelocityCommand(0.3, 0.0, 0.0))
    clear = np.inf
    for f in fs:
        box.pose(f.base_pos, f.base_quat, f.joint_angles)
        clear = min(clear, box.clearance(max_distance=0.3)[0])
    box.close()
    assert fs[-1].base_pos[0] > ob["x"][1] + 0.3  # crossed
    assert sum(not f.contacts.any() for f in fs) >= 10  # in the air, not climbing
    assert clear >= 0.0, f"{100 * clear:.2f} cm inside the box"


@pytest.mark.parametrize("name", ["jump", "toe_clearance"])
def test_the_switches_take_only_booleans(name):
    from armp_nav.errors import InvalidConfigError

    with pytest.raises(InvalidConfigError, match=f"ARMPConfig.{name} must be True or False, got 'yes'"):
        ARMPConfig(**{name: "yes"})
