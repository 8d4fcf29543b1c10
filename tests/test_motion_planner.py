"""The run-time planner on a tiny box-room navmesh with a model trained here for two
epochs on the analytic trot library: shapes, joint limits, no skating, the navmesh
constraint (slide / stop), batched = single, commands and blending by hand, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings as hsettings, strategies as st

import armp_nav
import navmesh
from armp_nav.errors import InvalidCommandError, InvalidConfigError, InvalidStartError
from armp_nav.motion.blending import BlendSigmas
from armp_nav.motion.commands import HORIZON, heading_targets, path_targets, velocity_targets
from armp_nav.motion.planner import ARMP, ARMPConfig
from armp_nav.motion.train import TrainConfig, train
from armp_nav.robot import aliengo
from oracles import path as path_oracle
from oracles.blending import blend, blend_directions
from test_motion_data import synthetic_library

SPECS = [dict(vx=0.4, vy=0.0, wz=0.0, seconds=3.0), dict(vx=0.2, vy=0.0, wz=0.5, seconds=3.0),
         dict(vx=0.0, vy=0.15, wz=0.0, seconds=3.0)]


def _box(lo, hi) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return trimesh.creation.box(extents=hi - lo).apply_translation((lo + hi) / 2)


@pytest.fixture(scope="module")
def room():
    """Floor [0, 4] x [0, 3] with walls; the navmesh is eroded 0.3 m from them."""
    parts = [_box([0, 0, -0.1], [4, 3, 0]), _box([-0.1, -0.1, -0.1], [4.1, 0, 1]),
             _box([-0.1, 3, -0.1], [4.1, 3.1, 1]), _box([-0.1, 0, -0.1], [0, 3, 1]), _box([4, 0, -0.1], [4.1, 3, 1])]
    return navmesh.bake(trimesh.util.concatenate(parts))


@pytest.fixture(scope="module")
def model_path(tmp_path_factory):
    d = tmp_path_factory.mktemp("model")
    lib = synthetic_library(d / "syn.npz", SPECS)
    out = str(d / "m.pt")
    train(lib, out, TrainConfig(epochs=2, seed=0, hidden=(64, 64)), progress=False)
    return out


@pytest.fixture()
def planner(model_path):
    return ARMP.load(model_path)


def test_frames_have_the_documented_shapes_and_stay_valid(planner, room):
    r = aliengo()
    planner.reset(position=(1.0, 1.5, 0.0), yaw=0.0, navmesh=room)
    for _ in range(45):
        f = planner.step(armp_nav.VelocityCommand(0.3, 0.0, 0.2))
    assert f.base_pos.shape == (3,) and f.base_quat.shape == (4,) and f.base_vel.shape == (3,)
    assert f.feet_pos.shape == (4, 3) and f.contacts.shape == (4,) and f.contacts.dtype == bool
    assert f.joint_angles.shape == (12,) and f.trajectory.shape == (6, 2) and f.target.shape == (6, 2)
    assert np.isclose(f.t, 45 / 30)
    assert np.isclose(np.linalg.norm(f.base_quat), 1.0)
    assert np.all(f.joint_angles >= r.joint_lower - 1e-9) and np.all(f.joint_angles <= r.joint_upper + 1e-9)
    for arr in (f.base_pos, f.base_quat, f.feet_pos, f.joint_angles):
        assert np.isfinite(arr).all()
    assert set(f.guard) == {"nan", "step", "height", "tilt", "reach", "recover", "restep"}
    lo, hi = planner.config.height_range
    assert lo - 1e-9 <= f.base_pos[2] <= hi + 1e-9


def test_stance_feet_do_not_skate(planner, room):
    """Locked feet stay exactly put; stance feet touch the floor unless the reach guard
    moved them (and counted it); a stance foot in two frames is locked unless it slipped."""
    planner.reset(position=(1.0, 1.5, 0.0), yaw=0.0, navmesh=room)
    prev = planner.step(armp_nav.VelocityCommand(0.3, 0.0, 0.0))
    held = 0
    for _ in range(30):
        f = planner.step(armp_nav.VelocityCommand(0.3, 0.0, 0.0))
        assert not np.any(f.locked & ~(prev.contacts & f.contacts))
        np.testing.assert_array_equal(f.feet_pos[f.locked, :2], prev.feet_pos[f.locked, :2])
        assert f.guard["reach"] - prev.guard["reach"] == int(f.reach_guarded.any())
        held += int(f.locked.sum())
        down = f.contacts & ~f.reach_guarded
        np.testing.assert_allclose(f.feet_pos[down, 2], aliengo().foot_radius, atol=1e-9)
        slipped = prev.contacts & f.contacts & ~f.locked & ~f.reach_guarded
        moved = np.linalg.norm(f.feet_pos[:, :2] - prev.feet_pos[:, :2], axis=1)
        assert np.all(moved[slipped] > 0)
        prev = f
    assert held > 0


@pytest.mark.parametrize("constraint", ["slide", "stop"])
def test_the_target_stays_on_the_navmesh(model_path, room, constraint):
    planner = ARMP.load(model_path, ARMPConfig(constraint=constraint))
    planner.reset(position=(3.4, 1.5, 0.0), yaw=0.0, navmesh=room)  # 0.3 m from the navmesh edge at x = 3.7
    f = planner.step(armp_nav.VelocityCommand(1.0, 0.5, 0.0))
    tgt = np.column_stack([f.target, np.zeros(6)])
    assert room.is_navigable(tgt).all()
    assert f.target[:, 0].max() <= 3.7 + 1e-6
    if constraint == "stop":  # stopped where the segment meets the edge: on the line of the command
        d = f.target - f.target[0]
        assert np.allclose(d[:, 1] * 1.0 - d[:, 0] * 0.5, 0.0, atol=0.06)
    else:  # slid along the edge: y keeps growing
        assert f.target[-1, 1] > f.target[2, 1] + 0.1


def test_batched_equals_single(model_path, room):
    starts = np.array([[1.0, 1.0, 0.0], [2.0, 1.5, 0.0], [1.5, 2.0, 0.0]])
    yaws = np.array([0.0, 1.0, -2.0])
    cmds = [armp_nav.VelocityCommand(0.3, 0, 0), armp_nav.HeadingCommand(0.5, 0.2),
            armp_nav.PathCommand(np.array([[1.5, 2.0, 0], [3.0, 2.0, 0]]), 0.3)]
    batch = ARMP.load(model_path)
    batch.reset(position=starts, yaw=yaws, navmesh=room)
    for _ in range(20):
        fb = batch.step(cmds)
    assert fb.base_pos.shape == (3, 3) and fb.joint_angles.shape == (3, 12) and fb.guard["nan"].shape == (3,)
    for i in range(3):
        single = ARMP.load(model_path)
        single.reset(position=starts[i], yaw=yaws[i], navmesh=room)
        for _ in range(20):
            fs = single.step(cmds[i])
        np.testing.assert_allclose(fs.base_pos, fb.base_pos[i], atol=1e-5)
        np.testing.assert_allclose(fs.joint_angles, fb.joint_angles[i], atol=1e-4)


def test_torch_and_numpy_networks_agree(model_path, room):
    starts = np.array([[1.0, 1.0, 0.0], [2.0, 1.5, 0.0]])
    out = []
    for nb in (8, 0):  # numpy for the batch of 2, then torch
        p = ARMP.load(model_path, ARMPConfig(compiled_max_batch=nb))
        p.reset(position=starts, yaw=[0.0, 0.5], navmesh=room)
        for _ in range(10):
            f = p.step(armp_nav.VelocityCommand(0.3, 0.0, 0.1))
        out.append(f.base_pos)
    np.testing.assert_allclose(out[0], out[1], atol=1e-4)


def test_flat_ground_without_a_navmesh(planner):
    planner.reset(position=(0.0, 0.0, 0.5), yaw=0.3)
    for _ in range(10):
        f = planner.step(armp_nav.VelocityCommand(0.2, 0.0, 0.0))
    assert np.isfinite(f.base_pos).all() and np.all(f.feet_pos[f.contacts, 2] > 0.5)


# ---------------------------------------------------------------------- commands & blending by hand
def test_velocity_target_is_the_integrated_unicycle():
    xy0, yaw0 = np.array([[1.0, 2.0]]), np.array([0.3])
    pos, yaw, vel = velocity_targets(xy0, yaw0, np.array([0.5]), np.array([0.1]), np.array([0.8]))
    # reference: fine Euler integration
    sub = 200
    dt = 1.0 / 30 / sub
    p, th, ref = np.array([1.0, 2.0]), 0.3, []
    for _ in range(HORIZON):
        for _ in range(sub):
            mid = th + 0.8 * dt / 2
            p = p + dt * np.array([np.cos(mid) * 0.5 - np.sin(mid) * 0.1, np.sin(mid) * 0.5 + np.cos(mid) * 0.1])
            th += 0.8 * dt
        ref.append(p.copy())
    np.testing.assert_allclose(pos[0], np.array(ref), atol=1e-9)
    np.testing.assert_allclose(yaw[0, -1], 0.3 + 0.8)
    np.testing.assert_allclose(np.linalg.norm(vel[0], axis=-1), np.hypot(0.5, 0.1))


def test_heading_and_path_targets():
    pos, yaw, vel = heading_targets(np.zeros((1, 2)), np.array([0.0]), np.array([np.pi / 2]), np.array([0.3]),
                                    np.array([0.8]))
    assert np.all(np.diff(np.r_[0.0, yaw[0]]) <= 0.8 / 30 + 1e-12)
    np.testing.assert_allclose(np.linalg.norm(vel[0], axis=-1), 0.3)
    cmd = armp_nav.PathCommand(np.array([[0, 0, 0], [2, 0, 0], [2, 2, 0]]), speed=0.5)
    pos, yaw, vel = path_targets(cmd, 0.0, 1.0)
    np.testing.assert_allclose(pos[0, -1], [1.5, 0.0], atol=1e-3)
    assert np.allclose(pos[0, :, 1], 0.0)
    end = path_targets(cmd, 0.0, cmd.length)[0]
    np.testing.assert_allclose(end[0], np.tile([2.0, 2.0], (HORIZON, 1)))


def test_path_behind_turns_in_place_at_the_rate_limit():
    cmd = armp_nav.PathCommand(np.array([[0, 0, 0], [-2.0, 0, 0]]), speed=0.5, max_turn_rate=0.8)
    pos, yaw, vel = path_targets(cmd, 0.0, 0.0)
    z = np.arange(1, HORIZON + 1) / 30
    np.testing.assert_allclose(np.abs(yaw[0]), 0.8 * z, atol=1e-12)  # turning as fast as allowed
    assert np.all(np.sign(yaw[0]) == np.sign(yaw[0, 0]))  # one way round
    np.testing.assert_allclose(pos[0], 0.0, atol=1e-12)  # error > 60 deg all second: in place
    # 30 deg off the path: walks at (cos 30 - cos 60) / (1 - cos 60) = 0.732 of the speed
    cmd = armp_nav.PathCommand(np.array([[0, 0, 0], [5.0, 0, 0]]), speed=0.3, max_turn_rate=1e-6)
    pos, yaw, _ = path_targets(cmd, np.radians(30), 0.0)
    np.testing.assert_allclose(pos[0, -1, 0], 0.3 * (np.cos(np.radians(30)) - 0.5) / 0.5, rtol=1e-3)
    with pytest.raises(InvalidCommandError, match="max_turn_rate"):
        armp_nav.PathCommand(np.zeros((2, 3)) + [[0, 0, 0], [1, 0, 0]], 0.3, max_turn_rate=0.0)
    with pytest.raises(InvalidCommandError, match="turn_in_place"):
        armp_nav.PathCommand(np.zeros((2, 3)) + [[0, 0, 0], [1, 0, 0]], 0.3, turn_in_place=4.0)


def test_a_diverging_network_is_recovered_and_counted(model_path, room):
    p = ARMP.load(model_path, ARMPConfig(recover_after=10))
    p.reset(position=(1.0, 1.5, 0.0), yaw=0.5, navmesh=room)
    from armp_nav.motion.features import OUTPUT

    p._network = lambda X: np.full((X.shape[0], OUTPUT.size), np.nan)
    frames = [p.step(armp_nav.VelocityCommand(0.3, 0.0, 0.0)) for _ in range(35)]
    assert frames[-1].guard["nan"] == 35
    assert frames[-1].guard["recover"] == 3  # frames 10, 20, 30
    assert [f.guard_events for f in frames] == [2 if i in (9, 19, 29) else 1 for i in range(35)]
    f = frames[29]
    r = aliengo()
    np.testing.assert_allclose(f.base_pos, [1.0, 1.5, r.standing_height + r.foot_radius], atol=1e-6)
    np.testing.assert_allclose(f.joint_angles, frames[9].joint_angles, atol=1e-9)
    assert np.isfinite(np.array([g.joint_angles for g in frames])).all()
    off = ARMP.load(model_path, ARMPConfig(recover_after=0))
    off.reset(position=(1.0, 1.5, 0.0), yaw=0.5, navmesh=room)
    off._network = p._network
    for _ in range(35):
        g = off.step(armp_nav.VelocityCommand(0.3, 0.0, 0.0))
    assert g.guard["recover"] == 0
    with pytest.raises(InvalidConfigError, match="recover_after"):
        ARMPConfig(recover_after=-1)
    with pytest.raises(InvalidConfigError, match="restep_lift"):
        ARMPConfig(restep_lift=0.5)


def test_partial_reset_leaves_the_other_robots_walking(model_path, room):
    starts = np.array([[1.0, 1.0, 0.0], [2.0, 1.5, 0.0]])
    cmd = armp_nav.VelocityCommand(0.3, 0.0, 0.2)
    a, b = ARMP.load(model_path), ARMP.load(model_path)
    for p in (a, b):
        p.reset(position=starts, yaw=[0.0, 1.0], navmesh=room)
        for _ in range(20):
            p.step(cmd)
    f = b.reset(position=[[3.0, 2.0, 0.0]], yaw=[2.0], index=[1])
    r = aliengo()
    np.testing.assert_allclose(f.base_pos[1], [3.0, 2.0, r.standing_height + r.foot_radius], atol=1e-6)
    assert all(v[1] == 0 for v in f.guard.values())
    for _ in range(15):
        fa, fb = a.step(cmd), b.step(cmd)
    np.testing.assert_allclose(fb.base_pos[0], fa.base_pos[0], atol=1e-9)  # robot 0 never noticed
    np.testing.assert_allclose(fb.joint_angles[0], fa.joint_angles[0], atol=1e-9)
    assert np.linalg.norm(fb.base_pos[1, :2] - [3.0, 2.0]) < 0.4
    with pytest.raises(InvalidStartError, match="index"):
        b.reset(position=[[3.0, 2.0, 0.0]], yaw=[0.0], index=[2])
    with pytest.raises(InvalidStartError, match="one per index"):
        b.reset(position=[[3.0, 2.0, 0.0]], yaw=[0.0], index=[0, 1])
    with pytest.raises(InvalidStartError, match="off the navmesh"):
        b.reset(position=[[9.0, 9.0, 0.0]], yaw=[0.0], index=[0])
    with pytest.raises(InvalidStartError, match="full reset"):
        ARMP.load(model_path).reset(position=[[1.0, 1.0, 0.0]], yaw=[0.0], index=[0])


def test_blend_endpoints_and_sigma():
    z = np.array([0.0, 0.5, 1.0])
    pred = np.zeros((1, 3, 2))
    tgt = np.ones((1, 3, 2))
    np.testing.assert_allclose(blend(pred, tgt, z, 1.0)[0, :, 0], [0, 0.5, 1])
    np.testing.assert_allclose(blend(pred, tgt, z, 2.0)[0, :, 0], [0, 0.25, 1])
    d = blend_directions(np.tile([1.0, 0.0], (1, 3, 1)), np.tile([0.0, 1.0], (1, 3, 1)), z, 1.0)
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0)
    np.testing.assert_allclose(d[0, 1], [np.sqrt(0.5), np.sqrt(0.5)])


# ---------------------------------------------------------------------- bad input
def test_bad_commands_raise_typed_errors(planner, room):
    planner.reset(position=(1.0, 1.5, 0.0), navmesh=room)
    with pytest.raises(InvalidCommandError, match="VelocityCommand.vx must be finite"):
        armp_nav.VelocityCommand(np.nan, 0, 0)
    with pytest.raises(InvalidCommandError, match="yaw_rate must be finite"):
        armp_nav.VelocityCommand(0, 0, np.inf)
    with pytest.raises(InvalidCommandError, match=r"shape \(m, 3\)"):
        armp_nav.PathCommand(np.zeros((4, 2)), 0.3)
    with pytest.raises(InvalidCommandError, match="NaN or inf"):
        armp_nav.PathCommand(np.array([[0, 0, 0], [np.nan, 1, 0]]), 0.3)
    with pytest.raises(InvalidCommandError, match="speed must be >= 0"):
        armp_nav.HeadingCommand(0.0, -1.0)
    with pytest.raises(InvalidCommandError, match="got 2 commands for 1 robots"):
        planner.step([armp_nav.VelocityCommand()] * 2)
    with pytest.raises(InvalidCommandError, match="a command must be one of .* got float in a tuple"):
        planner.step((0.3, 0.0, 0.0))
    with pytest.raises(InvalidCommandError, match="command must be one of .* got str"):
        planner.step("forward")


def test_bad_starts_raise_typed_errors(planner, room):
    with pytest.raises(InvalidStartError, match="off the navmesh"):
        planner.reset(position=(0.1, 0.1, 0.0), navmesh=room)  # inside the eroded margin
    with pytest.raises(InvalidStartError, match="NaN or inf"):
        planner.reset(position=(np.nan, 1.0, 0.0), navmesh=room)
    with pytest.raises(InvalidStartError, match=r"shape \(3,\) or \(n, 3\)"):
        planner.reset(position=(1.0, 1.0), navmesh=room)
    with pytest.raises(InvalidStartError, match=r"yaw must be a number or shape \(2,\)"):
        planner.reset(position=np.ones((2, 3)), yaw=[0.0, 1.0, 2.0])
    fresh = ARMP(planner.model)
    with pytest.raises(InvalidStartError, match="call reset"):
        fresh.step(armp_nav.VelocityCommand())
    with pytest.raises(InvalidConfigError, match="constraint must be 'slide' or 'stop'"):
        ARMPConfig(constraint="bounce")
    with pytest.raises(InvalidConfigError, match="BlendSigmas.position"):
        BlendSigmas(position=0.0)


@pytest.mark.parametrize("mode", ["slide", "stop"])
def test_constraint_shortcuts_agree_with_try_step(mode):
    """The clearance shortcuts of the target constraint give what try_step gives."""
    from armp_nav.motion._kernels import constrain
    from armp_nav.motion.planner import _Ground

    parts = [_box([0, 0, -0.1], [5, 4, 0]), _box([-0.1, -0.1, -0.1], [5.1, 0, 1]), _box([-0.1, 4, -0.1], [5.1, 4.1, 1]),
             _box([-0.1, 0, -0.1], [0, 4, 1]), _box([5, 0, -0.1], [5.1, 4, 1]), _box([2.2, 1.5, -0.1], [2.8, 2.5, 1])]
    nm = navmesh.bake(trimesh.util.concatenate(parts))
    rng = np.random.default_rng(0)
    anchors = nm.sample_points(200, rng)
    targets = anchors[:, None, :2] + rng.normal(scale=0.5, size=(200, 6, 2))
    g = _Ground(nm, anchors[:, 2])
    got = np.empty_like(targets)
    constrain(anchors, targets, mode == "slide", _Ground.CLEARANCE_MARGIN, g.nav, g.clearance, got)
    a = np.repeat(anchors, 6, 0)
    b = np.column_stack([targets.reshape(-1, 2), a[:, 2]])
    ref = (nm.try_step(a, b) if mode == "slide" else nm.try_step_no_sliding(a, b))[:, :2].reshape(200, 6, 2)
    np.testing.assert_allclose(got, ref, atol=1e-9)
    assert np.abs(ref - targets).max() > 0.1  # some targets were really constrained


def test_velocity_feedback_leads_a_lagging_robot(model_path):
    reach = []
    for k in (0.0, 1.0):
        p = ARMP.load(model_path, ARMPConfig(velocity_feedback=k))
        p.reset(position=(0.0, 0.0, 0.0), yaw=0.0)
        for _ in range(20):  # from standing, the robot lags a 0.4 m/s command
            f = p.step(armp_nav.VelocityCommand(0.4, 0.0, 0.0))
        reach.append(f.target[-1, 0] - f.base_pos[0])
    assert reach[1] > reach[0] + 0.01
    with pytest.raises(InvalidConfigError, match="velocity_feedback must be in"):
        ARMPConfig(velocity_feedback=-1.0)


def test_feet_stand_on_the_scene_surface_when_a_scene_is_given(model_path, room):
    """With ``scene=``, stance feet sit on the real geometry (here a 5 cm mat the navmesh
    bake did not see), found by vertical rays."""
    mat = _box([0.5, 0.5, 0.0], [3.5, 2.5, 0.05])
    planner = ARMP.load(model_path)
    planner.reset(position=(1.5, 1.5, 0.0), yaw=0.0, navmesh=room, scene=mat)
    for _ in range(20):
        f = planner.step(armp_nav.VelocityCommand(0.2, 0.0, 0.0))
        down = f.contacts & ~f.reach_guarded
        np.testing.assert_allclose(f.feet_pos[down, 2], 0.05 + aliengo().foot_radius, atol=1e-6)


def test_a_scene_of_another_kind_is_refused(planner, room):
    class Heights:
        def below(self, points, max_distance=1.0):
            return np.zeros(len(points))

    with pytest.raises(InvalidStartError, match="SurfaceHeights, got Heights"):
        planner.reset(position=(1.5, 1.5, 0.0), yaw=0.0, navmesh=room, scene=Heights())


@pytest.mark.parametrize("scene", ["obstacle_corridor", "two_story_house"])
def test_forward_probes_read_the_navmesh_ahead(scene):
    """The run-time probes are the navmesh's heights 0..1 m ahead of the base (analytic
    box / tread heights from the scene's own description), up a flight of stairs too,
    where the last probes lie more than the navmesh's layer tolerance (0.5 m) above
    the base."""
    from armp_nav import scenes
    from armp_nav.motion.features import INPUT, OUTPUT, PROBE_AHEAD, GATING_INDEX
    from armp_nav.motion.model import MANN, ModelConfig

    nm = navmesh.NavMesh.load(scenes.SCENES_DIR / f"{scene}.navmesh")
    feat = scenes.load_info(scene)["features"]
    if scene == "obstacle_corridor":
        ob = feat["obstacle"]
        start = (ob["x"][0] - 0.5, 0.0, 0.0)
        edges = np.array(ob["x"])
        want_fn = lambda x: np.where((x > edges[0]) & (x < edges[1]), ob["height"], 0.0)  # noqa: E731
    else:
        st = feat["stairs"]
        start = (st["x_range"][0] - 0.35, st["bottom_xy"][1], 0.0)
        edges = np.array([r[0] for r in st["tread_x_ranges"]] + [st["tread_x_ranges"][-1][1]])
        xr = np.array(st["tread_x_ranges"])

        def want_fn(x):
            i = np.searchsorted(xr[:, 0], x, side="right") - 1
            return np.where(i >= 0, np.asarray(st["tread_heights"])[np.clip(i, 0, None)], 0.0)
    cfg = ModelConfig(n_in=INPUT.size, n_out=OUTPUT.size, n_gating_in=len(GATING_INDEX), hidden=(8, 8))
    p = ARMP(MANN(cfg, GATING_INDEX))
    p.reset(position=start, yaw=0.0, navmesh=nm)
    origin_z = p._robots.origin[0, 2]
    p.step(armp_nav.VelocityCommand(0.0, 0.0, 0.0))
    probe = INPUT.get(p._inputs.X[0], "probe_terrain")
    x = start[0] + PROBE_AHEAD
    far = np.min(np.abs(x[:, None] - edges[None, :]), 1) > 0.08  # navmesh cells blur the edges
    np.testing.assert_allclose(probe[far], want_fn(x[far]) - origin_z, atol=0.02)
    assert (probe.max() - probe.min() > 0.55) if scene == "two_story_house" else probe[-1] < 0.05


# ---------------------------------------------------------------------- PathCommand
_paths = st.lists(st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.sampled_from([0.0, 1e-3, 1.0])),
                  min_size=1, max_size=40)


@given(steps=_paths, q=st.tuples(st.floats(-5, 5), st.floats(-5, 5)), lo=st.floats(0, 1), span=st.floats(0, 2),
       s=st.lists(st.floats(-1, 2), min_size=1, max_size=8))
@hsettings(max_examples=300, deadline=None)
def test_path_queries_equal_the_whole_path_oracle(steps, q, lo, span, s):
    """``PathCommand.at`` / ``project`` read only the points near the query; the answers
    are those of the O(m) code over the whole path (tests/oracles/path.py), bit for bit:
    random polylines with long, short (1 mm) and repeated points, windows anywhere
    (past the end too) and the whole path."""
    scale = np.array([v[2] for v in steps])[:, None]
    pts = np.column_stack([np.cumsum(np.array([v[:2] for v in steps]) * scale, axis=0), np.zeros(len(steps))])
    cmd = armp_nav.PathCommand(pts, 0.3)
    L, xy = cmd.length, np.array(q)
    for s_lo, s_hi in ((0.0, L), (lo * L, lo * L + span), (lo * L, lo * L), (L, L + 1.0)):
        assert cmd.project(xy, s_lo, s_hi) == path_oracle.project(cmd.points, cmd.cum, xy, s_lo, s_hi)
    sq = np.array(s) * L
    np.testing.assert_array_equal(cmd.at(sq), path_oracle.at(cmd.points, cmd.cum, sq))
    np.testing.assert_array_equal(cmd.at(sq[0]), path_oracle.at(cmd.points, cmd.cum, sq[0]))


def test_a_long_path_gives_the_targets_of_the_whole_path_oracle(monkeypatch):
    """A 4,000-point path walked by the planner's own calls (progress searched ahead,
    then the targets) gives the targets the whole-path oracle gives."""
    t = np.linspace(0.0, 6 * np.pi, 4000)
    pts = np.column_stack([t * np.cos(t) * 0.3, t * np.sin(t) * 0.3, np.zeros_like(t)])
    cmd = armp_nav.PathCommand(pts, 0.5)
    s_new = s_old = 0.0
    got, want = [], []
    for k in range(0, 4000, 97):
        xy = pts[k, :2] + 0.05
        s_new = max(s_new, cmd.project(xy, s_new, s_new + 1.0))
        got.append(np.concatenate([a.ravel() for a in path_targets(cmd, 0.3 * k, s_new)]))
    with monkeypatch.context() as m:
        m.setattr(armp_nav.PathCommand, "at", lambda self, s: path_oracle.at(self.points, self.cum, s))
        m.setattr(armp_nav.PathCommand, "project",
                  lambda self, xy, lo, hi: path_oracle.project(self.points, self.cum, xy, lo, hi))
        for k in range(0, 4000, 97):
            xy = pts[k, :2] + 0.05
            s_old = max(s_old, cmd.project(xy, s_old, s_old + 1.0))
            want.append(np.concatenate([a.ravel() for a in path_targets(cmd, 0.3 * k, s_old)]))
    assert s_new == s_old > 0.5 * cmd.length
    np.testing.assert_array_equal(np.array(got), np.array(want))


def test_a_path_whose_end_cannot_be_reached_is_flagged():
    """Frame.path_unreachable: in the two-storey house, the navmesh path to a point on the
    upper floor is followed (False); a straight path to the same point, which walks under
    it on the ground floor, and a path ending outside the house are flagged from their
    first frame on; under a velocity command nothing is; the flag returns with the command."""
    from armp_nav import scenes
    from armp_nav.motion.features import GATING_INDEX, INPUT, OUTPUT
    from armp_nav.motion.model import MANN, ModelConfig

    nm = navmesh.NavMesh.load(scenes.SCENES_DIR / "two_story_house.navmesh")
    start, upper = np.array([1.0, 1.0, 0.0]), np.array([2.16, 3.89, 1.68])
    assert np.isfinite(nm.height_at(upper)) and np.isfinite(nm.height_at(upper * [1, 1, 0]))  # floor under it
    ok = armp_nav.PathCommand(nm.find_path(start, upper).points, 0.3)
    under = armp_nav.PathCommand(np.stack([start, upper]), 0.3)
    outside = armp_nav.PathCommand(np.stack([start, start + [-5.0, 0.0, 0.0]]), 0.3)
    cfg = ModelConfig(n_in=INPUT.size, n_out=OUTPUT.size, n_gating_in=len(GATING_INDEX), hidden=(8, 8))
    p = ARMP(MANN(cfg, GATING_INDEX))
    assert p.reset(position=np.stack([start] * 3), yaw=np.zeros(3), navmesh=nm).path_unreachable.tolist() == [False] * 3
    cmds = [ok, under, outside]
    assert p.step(cmds).path_unreachable.tolist() == [False, True, True]
    assert p.step(cmds).path_unreachable.tolist() == [False, True, True]
    assert not p.step(armp_nav.VelocityCommand(0.2)).path_unreachable.any()
    assert p.step([ok, armp_nav.VelocityCommand(), outside]).path_unreachable.tolist() == [False, False, True]
    single = ARMP(p.model)
    single.reset(position=start, navmesh=nm)
    assert single.step(under).path_unreachable is True
    single.reset(position=start)  # without a navmesh nothing constrains the path
    assert single.step(under).path_unreachable is False


def test_the_compiled_blend_is_the_oracle_blend():
    """``_kernels.pre.traj_inputs`` blends the network's prediction with the target at the
    future samples as the numpy reference (tests/oracles/blending.py) does, per sigma."""
    from armp_nav.motion import _kernels as K
    from armp_nav.motion._kernels.pre import traj_inputs
    from armp_nav.motion.blending import blend_weight
    from armp_nav.motion.features import FUTURE_Z, K as NK, N_PAST, TERRAIN_LATERAL, heading_vec

    rng = np.random.default_rng(5)
    n, F, H = 7, len(FUTURE_Z), 35
    sig = (0.3, 0.7, 2.0)
    pred_dir = heading_vec(rng.uniform(-np.pi, np.pi, (n, F)))
    window = K.TrajectoryWindow(rng.normal(size=(n, F, 2)), pred_dir, rng.normal(size=(n, F, 2)),
                                rng.normal(size=(n, H, 2)), rng.normal(size=(n, H)), rng.normal(size=(n, H, 2)))
    z3 = np.zeros((n, 3))
    robots = K.RobotState(np.column_stack([rng.normal(size=(n, 2)), np.zeros(n)]), np.zeros(n), z3, z3,
                          np.zeros((n, 3, 3)), z3, z3, np.zeros((n, 4, 3)), np.zeros((n, 4, 3)), np.zeros((n, 4)))
    tgt = K.Targets(rng.normal(size=(n, F, 2)), rng.uniform(-3, 3, (n, F)), rng.normal(size=(n, F, 2)))
    inp = K.StepInputs(tgt.pos.copy(), np.empty((n, NK, 2)), np.empty((n, NK, 2)), np.empty((n, NK, 2)),
                       np.empty((n, NK, 3, 2)), np.empty((n, NK, 3)), np.empty((n, 1)), np.empty((n, 0)))
    w = np.stack([blend_weight(FUTURE_Z, x) for x in sig])
    cfg = K.StepConfig(w, True, 0.08, 0.3, 0.3, 0.1, 0.1, 0.5, True, 0.08, 0.2, 0.6, 0.5, 0.03, 0.28, 0.02, 0.45, 15,
                       True)
    lay = K.StepLayout(np.zeros(13, np.int64), np.zeros(11, np.int64), TERRAIN_LATERAL.astype(float), np.zeros(9), 4,
                       np.zeros(0), float(FUTURE_Z[1] - FUTURE_Z[0]))
    traj_inputs(robots, window, tgt, inp, np.arange(N_PAST), np.zeros((N_PAST, 9), np.int64), cfg, lay)
    f = slice(N_PAST, None)
    np.testing.assert_allclose(inp.pos[:, f], blend(window.pred_pos, tgt.pos, FUTURE_Z, sig[0]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(inp.dirs[:, f], blend_directions(window.pred_dir, heading_vec(tgt.yaw), FUTURE_Z, sig[1]),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(inp.vel[:, f], blend(window.pred_vel, tgt.vel, FUTURE_Z, sig[2]), rtol=0, atol=1e-12)


def test_config_values_out_of_range_raise_typed_errors():
    for kw, msg in ((dict(compiled_max_batch=-1), "compiled_max_batch must be an int >= 0"),
                    (dict(compiled_max_batch=1.5), "compiled_max_batch must be an int"),
                    (dict(compiled_max_batch=True), "compiled_max_batch must be an int"),
                    (dict(path_search=0.0), "path_search must be a finite number > 0"),
                    (dict(path_search=float("nan")), "path_search must be a finite number > 0")):
        with pytest.raises(InvalidConfigError, match=msg):
            ARMPConfig(**kw)


def test_the_runtime_planner_imports_no_training_code():
    """``motion/planner.py`` (and what it imports) loads neither the training set
    builder nor the trainer."""
    import subprocess
    import sys

    code = ("import sys, armp_nav.motion.planner; "
            "print([m for m in ('armp_nav.motion.dataset', 'armp_nav.motion.train') if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"
