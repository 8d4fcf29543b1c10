"""Tests of the PointNav environment (``armp_nav/PointNav-v0``) with the teleport backend.

Habitat semantics are checked against hand-computed answers in a procedural room
(4 x 3 m, walls 1.2 m), the gymnasium contract with ``check_env``, and determinism by
rolling out twice with the same seed.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import trimesh
from gymnasium.utils.env_checker import check_env

import armp_nav  # noqa: F401  (registers the env)
from armp_nav import scenes
from armp_nav.errors import EnvStateError, InvalidCommandError, InvalidConfigError
from armp_nav.sim import episodes as ep
from armp_nav.sim.actions import MOVE_FORWARD, STOP, TURN_LEFT, TURN_RIGHT
from armp_nav.sim.env import PointNavEnv
from armp_nav.sim.tasks import pointgoal_polar, soft_spl, spl

ENV_ID = "armp_nav/PointNav-v0"
SMALL = dict(width=32, height=32)
NO_CAMERA = dict(sensors=("pointgoal_with_gps_compass", "proprio"))
ROOM_X, ROOM_Y = 4.0, 3.0


def build_room() -> trimesh.Scene:
    """A 4 x 3 m room, floor at z = 0, 0.1 m walls 1.2 m high; the +x wall red."""
    s = trimesh.Scene()

    def box(name, lo, hi, color):
        lo, hi = np.array(lo, float), np.array(hi, float)
        m = trimesh.creation.box(extents=hi - lo)
        m.apply_translation((lo + hi) / 2)
        m.visual.vertex_colors = np.tile(color, (len(m.vertices), 1))
        s.add_geometry(m, geom_name=name, node_name=name)

    t, h = 0.1, 1.2
    box("floor", (-t, -t, -t), (ROOM_X + t, ROOM_Y + t, 0.0), (200, 190, 170, 255))
    box("wall_west", (-t, -t, 0), (0, ROOM_Y + t, h), (120, 120, 130, 255))
    box("wall_east", (ROOM_X, -t, 0), (ROOM_X + t, ROOM_Y + t, h), (200, 30, 30, 255))
    box("wall_south", (0, -t, 0), (ROOM_X, 0, h), (120, 120, 130, 255))
    box("wall_north", (0, ROOM_Y, 0), (ROOM_X, ROOM_Y + t, h), (120, 120, 130, 255))
    return s


@pytest.fixture(scope="session")
def room(tmp_path_factory) -> str:
    """The room written as a .glb (y-up, as glTF wants), with a two-episode set beside it."""
    d = tmp_path_factory.mktemp("room")
    path = d / "room.glb"
    scenes.to_y_up(build_room()).export(str(path), file_type="glb")
    return str(path)


def room_episode(start, yaw, goal, eid="e0", scene=None) -> ep.Episode:
    return ep.Episode(eid, scene, tuple(start), float(yaw), tuple(goal), 0.0)


def make_room_env(room, **kw) -> PointNavEnv:
    return PointNavEnv(scene=room, motion="teleport", **{**NO_CAMERA, **kw})


# --------------------------------------------------------------------------- contract


@pytest.mark.parametrize("mode", ["velocity", "discrete", "waypoint"])
def test_check_env_every_action_mode(mode):
    env = gym.make(ENV_ID, scene="obstacle_corridor", motion="teleport", action_mode=mode, **SMALL)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_every_registered_env_passes_check_env_and_replays_its_seed():
    """Every id this package registers: gymnasium's checker, then two rollouts from one
    seed that agree to the bit (observations, rewards, flags, infos)."""
    ids = [k for k in gym.registry if k.startswith("armp_nav/")]
    assert ENV_ID in ids
    for env_id in ids:
        env = gym.make(env_id, scene="obstacle_corridor", motion="teleport", **NO_CAMERA)
        check_env(env.unwrapped, skip_render_check=True)

        def rollout(seed):
            obs, info = env.reset(seed=seed)
            env.action_space.seed(seed)
            out = [(obs, info)]
            for _ in range(30):
                obs, r, te, tr, info = env.step(env.action_space.sample())
                out.append((obs, r, te, tr, info))
                if te or tr:
                    out.append(env.reset())
            return out

        a, b = rollout(7), rollout(7)
        assert len(a) == len(b)
        for x, y in zip(a, b):
            assert len(x) == len(y)
            for u, v in zip(x, y):
                if isinstance(u, dict):
                    assert u.keys() == v.keys()
                    for k in u:
                        np.testing.assert_array_equal(u[k], v[k])
                else:
                    assert u == v
        env.close()


def test_check_env_without_camera_and_with_render_mode():
    env = gym.make(ENV_ID, scene="obstacle_corridor", motion="teleport", render_mode="rgb_array", **NO_CAMERA)
    check_env(env.unwrapped)
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    env.close()


@pytest.mark.parametrize("shape,low,high", [((3,), -1.0, 1.0), ((16, 2), -1.0, 1.0),
                                            ((3,), np.array([-1.0, 0.0, -2.0], np.float32),
                                             np.array([1.0, 0.5, 2.0], np.float32))])
def test_action_box_samples_as_gymnasium_box(shape, low, high):
    """ActionBox's cheaper sample() draws what gymnasium's Box.sample draws from the same seed."""
    from gymnasium.vector.utils import batch_space

    from armp_nav.sim.actions import ActionBox

    ours, theirs = ActionBox(low, high, shape=shape, dtype=np.float32), gym.spaces.Box(low, high, shape=shape,
                                                                                      dtype=np.float32)
    assert ours == theirs
    ours.seed(3)
    theirs.seed(3)
    for _ in range(200):
        assert ours.sample().tobytes() == theirs.sample().tobytes()
    vo, vt = ActionBox.batched(ours, 4), batch_space(theirs, 4)
    assert vo == vt and vo.sample().tobytes() == vt.sample().tobytes()


def test_registered_with_time_limit():
    spec = gym.spec(ENV_ID)
    assert spec.max_episode_steps == 500
    env = gym.make(ENV_ID, scene="obstacle_corridor", motion="teleport", action_mode="discrete", **NO_CAMERA)
    env.reset(seed=0)
    truncated = False
    for k in range(500):
        _, _, terminated, truncated, _ = env.step(TURN_LEFT)
        assert not terminated
    assert truncated and k == 499


def test_same_seed_same_rollout():
    def rollout(seed):
        env = gym.make(ENV_ID, scene="two_story_house", motion="teleport", **SMALL)
        obs, info = env.reset(seed=seed)
        env.action_space.seed(seed)
        out = [(obs, 0.0, info["distance_to_goal"])]
        for _ in range(15):
            obs, r, te, tr, info = env.step(env.action_space.sample())
            out.append((obs, r, info["distance_to_goal"]))
            if te or tr:
                obs, info = env.reset()
        env.close()
        return out

    a, b, c = rollout(3), rollout(3), rollout(4)
    for (oa, ra, da), (ob, rb, db) in zip(a, b):
        assert ra == rb and da == db
        for k in oa:
            np.testing.assert_array_equal(oa[k], ob[k])
    assert any(not np.array_equal(x[0]["pointgoal_with_gps_compass"], y[0]["pointgoal_with_gps_compass"])
               for x, y in zip(a, c))


def test_observations_match_their_space_and_hold_no_nan():
    env = gym.make(ENV_ID, scene="apartment", motion="teleport", **SMALL)
    obs, _ = env.reset(seed=1)
    for _ in range(10):
        assert env.observation_space.contains(obs)
        for v in obs.values():
            assert np.isfinite(v).all()
        obs, *_ = env.step(env.action_space.sample())
    assert obs["rgb"].shape == (32, 32, 3) and obs["depth"].shape == (32, 32, 1)
    assert obs["proprio"].shape == (23,)


# --------------------------------------------------------------------------- Habitat semantics


def test_discrete_actions_move_and_turn_as_habitat(room):
    env = make_room_env(room, action_mode="discrete")
    env.reset(seed=0, options={"episode": room_episode((1.0, 1.5, 0.0), 0.0, (3.0, 1.5, 0.0), scene=room)})
    p0 = env.sim.state.position[0].copy()
    _, r, *_ , info = env.step(MOVE_FORWARD)
    p1 = env.sim.state.position[0]
    np.testing.assert_allclose(p1 - p0, [0.25, 0.0, 0.0], atol=1e-9)
    # straight toward the goal: reward = slack + 0.25 m of progress
    assert r == pytest.approx(-0.01 + 0.25, abs=1e-6)
    assert info["distance_to_goal"] == pytest.approx(2.0 - 0.25, abs=1e-6)
    env.step(TURN_LEFT)
    assert env.sim.state.yaw[0] == pytest.approx(math.radians(10))
    env.step(TURN_RIGHT)
    env.step(TURN_RIGHT)
    assert env.sim.state.yaw[0] == pytest.approx(math.radians(-10))
    assert info["collisions"] == 0


def test_wall_collisions_counted_and_sliding(room):
    """Walking into the east wall at 45 degrees: with sliding the robot keeps its y motion;
    without it stops; both count a collision by Habitat's rule."""
    start = (3.4, 1.0, 0.0)
    for sliding in (True, False):
        env = make_room_env(room, action_mode="discrete", allow_sliding=sliding)
        env.reset(seed=0, options={"episode": room_episode(start, math.pi / 4, (1.0, 1.5, 0.0), scene=room)})
        for _ in range(4):
            _, _, _, _, info = env.step(MOVE_FORWARD)
        p = env.sim.state.position[0]
        assert p[0] <= ROOM_X - 0.3 + 1e-6  # agent_radius from the wall
        assert info["collisions"] >= 1
        if sliding:
            assert p[1] > 1.0 + 4 * 0.25 * math.sin(math.pi / 4) - 0.05
        else:
            assert p[1] < 1.0 + 4 * 0.25 * math.sin(math.pi / 4) - 0.2
        env.close()


def test_velocity_action_rescaling_and_stop_threshold(room):
    env = make_room_env(room, action_mode="velocity", time_step=0.5)
    env.reset(seed=0, options={"episode": room_episode((1.0, 1.5, 0.0), 0.0, (3.0, 1.5, 0.0), scene=room)})
    # input 1 -> top of lin_vel_range (1.0 m/s) for 0.5 s; 0 -> the middle of the symmetric
    # lateral (-0.4, 0.4) and yaw-rate (-1, 1) ranges = no motion
    env.step(np.array([1.0, 0.0, 0.0], np.float32))
    np.testing.assert_allclose(env.sim.state.position[0, :2], [1.5, 1.5], atol=1e-9)
    # the input that maps to 0 m/s forward (range -0.5 .. 1.0): u = -1 + 2 * 0.5 / 1.5
    u0 = -1 + 2 * 0.5 / 1.5
    _, _, terminated, _, info = env.step(np.array([u0, 0.0, 0.0], np.float32))
    assert terminated  # every speed under its threshold is STOP
    assert not info["success"]  # 1.5 m from the goal


def test_stop_success_spl(room):
    env = make_room_env(room, action_mode="discrete")
    env.reset(seed=0, options={"episode": room_episode((1.0, 1.5, 0.0), 0.0, (1.4, 1.5, 0.0), scene=room)})
    env.step(MOVE_FORWARD)
    _, r, terminated, truncated, info = env.step(STOP)
    assert terminated and not truncated
    assert info["success"] and info["distance_to_goal"] == pytest.approx(0.15)
    assert r == pytest.approx(-0.01 + 2.5)  # no progress on the STOP step
    assert info["spl"] == pytest.approx(1.0)  # walked 0.25 m of a 0.4 m geodesic: p < l
    assert info["soft_spl"] == pytest.approx(1 - 0.15 / 0.4)
    with pytest.raises(EnvStateError, match="reset"):
        env.step(MOVE_FORWARD)


def test_waypoint_mode_walks_toward_the_target(room):
    env = make_room_env(room, action_mode="waypoint", waypoint_range=1.0, waypoint_speed=1.0, time_step=0.5)
    env.reset(seed=0, options={"episode": room_episode((1.0, 1.0, 0.0), 0.0, (3.0, 2.0, 0.0), scene=room)})
    env.step(np.array([0.0, 0.4], np.float32))  # 0.4 m to the left: reachable at 1 m/s in 0.5 s
    st = env.sim.state
    np.testing.assert_allclose(st.position[0, :2], [1.0, 1.4], atol=1e-9)
    assert st.yaw[0] == pytest.approx(math.pi / 2)
    env.step(np.array([0.9, 0.0], np.float32))  # 0.9 m ahead: only 0.5 m in one step
    np.testing.assert_allclose(env.sim.state.position[0, :2], [1.0, 1.9], atol=1e-9)


def test_metric_functions_against_hand_values():
    assert spl(True, 4.0, 5.0) == pytest.approx(0.8)
    assert spl(False, 4.0, 4.0) == 0.0
    assert soft_spl(1.0, 4.0, 8.0) == pytest.approx(0.75 * 0.5)
    assert soft_spl(6.0, 4.0, 1.0) == 0.0
    rho, phi = pointgoal_polar(np.array([1.0, 1.0, 0.0]), math.pi / 2, np.array([0.0, 1.0, 0.0]))
    assert rho == pytest.approx(1.0) and phi == pytest.approx(math.pi / 2)  # goal on the left


def test_geodesic_distance_is_the_navmesh_path(room):
    env = make_room_env(room)
    _, info = env.reset(seed=0, options={"episode": room_episode((1.0, 1.0, 0.0), 0.0, (3.0, 2.0, 0.0), scene=room)})
    assert info["distance_to_goal"] == pytest.approx(math.hypot(2.0, 1.0), abs=1e-6)


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("mode,bad", [
    ("velocity", [np.nan, 0, 0]), ("velocity", [np.inf, 0, 0]), ("velocity", [0.1, 0.2]),
    ("waypoint", [0.1, 0.2, 0.3]), ("waypoint", [np.nan, 0]), ("discrete", 7), ("discrete", 1.5),
    ("discrete", [1, 2]), ("discrete", np.nan),
])
def test_bad_actions_raise_naming_the_space(mode, bad):
    env = PointNavEnv(scene="obstacle_corridor", motion="teleport", action_mode=mode, **NO_CAMERA)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action space") as exc:
        env.step(bad)
    assert isinstance(exc.value, InvalidCommandError)


def test_step_before_reset_raises():
    env = PointNavEnv(scene="obstacle_corridor", motion="teleport", **NO_CAMERA)
    with pytest.raises(EnvStateError, match="before reset"):
        env.step(env.action_space.sample())


def test_unknown_options_list_the_valid_ones():
    with pytest.raises(InvalidConfigError, match="did you mean 'action_mode'"):
        PointNavEnv(scene="obstacle_corridor", acton_mode="discrete")
    with pytest.raises(InvalidConfigError, match="did you mean 'teleport'"):
        PointNavEnv(scene="obstacle_corridor", motion="teleprt")
    with pytest.raises(InvalidConfigError, match="'velocity', 'discrete', 'waypoint'"):
        PointNavEnv(scene="obstacle_corridor", action_mode="joystick")
    with pytest.raises(ValueError, match="did you mean 'apartment'"):
        PointNavEnv(scene="apartmnt", motion="teleport")
    with pytest.raises(gym.error.Error, match="(?i)did you mean"):
        gym.make("armp_nav/PointNv-v0")
    with pytest.raises(gym.error.Error, match="v0"):
        gym.make("armp_nav/PointNav-v1")


# --------------------------------------------------------------------------- vector envs


def test_gymnasium_sync_vector_env():
    envs = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync", scene="obstacle_corridor", motion="teleport",
                        **SMALL)
    obs, _ = envs.reset(seed=0)
    assert obs["rgb"].shape == (2, 32, 32, 3)
    for _ in range(3):
        obs, r, te, tr, info = envs.step(envs.action_space.sample())
    assert r.shape == (2,) and np.isfinite(r).all()
    envs.close()


def test_gymnasium_async_vector_env():
    envs = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="async", scene="obstacle_corridor", motion="teleport",
                        **NO_CAMERA)
    envs.reset(seed=0)
    _, r, *_ = envs.step(envs.action_space.sample())
    assert r.shape == (2,)
    envs.close()


@pytest.mark.parametrize("mode", ["velocity", "discrete", "waypoint"])
def test_own_vector_env_matches_single_envs_bit_for_bit(mode):
    """Sub-env i of the batched vector env seeded s behaves as a single env seeded s + i,
    to the bit: the single env is the batch of one, and a row of a batch must not depend
    on the other rows.  STOPs end episodes, so autoresets (vector) and resets (single)
    are compared too."""
    n, seed = 3, 5
    kw = dict(scene="two_story_house", motion="teleport", action_mode=mode, **NO_CAMERA)
    envs = gym.make_vec(ENV_ID, num_envs=n, **kw)
    singles = [PointNavEnv(**kw) for _ in range(n)]
    vo, vinfo = envs.reset(seed=seed)
    so = [e.reset(seed=seed + i) for i, e in enumerate(singles)]
    keys = ["distance_to_goal", "success", "spl", "soft_spl", "collisions", "floor", "path_length", "episode_id"]

    def same(i, obs, info):
        for k in obs:
            assert vo[k][i].tobytes() == obs[k].tobytes(), (k, vo[k][i], obs[k])
        for k in keys:
            assert vinfo[k][i] == info[k], (k, vinfo[k][i], info[k])

    for i in range(n):
        same(i, *so[i])
    rng = np.random.default_rng(0)
    done = np.zeros(n, bool)
    stops = 0
    for t in range(60):
        if mode == "discrete":
            a = rng.choice([STOP, MOVE_FORWARD, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT], size=n, p=[0.04, 0.4, 0.26, 0.15, 0.15])
        else:
            a = rng.uniform(-1, 1, size=(n, 3 if mode == "velocity" else 2)).astype(np.float32)
            stop = rng.random(n) < 0.04  # a velocity / waypoint that is STOP
            a[stop] = np.float32(-1 / 3) if mode == "velocity" else 0.0
            if mode == "velocity":
                a[stop, 1:] = 0.0
        vo, vr, vte, vtr, vinfo = envs.step(a)
        for i, e in enumerate(singles):
            if done[i]:  # the vector env's autoreset step: the single env's reset
                obs, info = e.reset()
                assert vr[i] == 0.0 and not vte[i]
            else:
                obs, r, te, tr, info = e.step(a[i])
                assert vr[i] == r and vte[i] == te and vtr[i] == tr
            same(i, obs, info)
        done = vte | vtr
        stops += int(vte.sum())
    assert stops >= 2  # the resets were exercised
    envs.close()


def _quat_to_6d(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q
    return np.array([1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w),
                     2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w)])


def test_observations_match_a_numpy_reference_when_clipped():
    """The compiled observations against numpy (np.clip, np.arctan2, astype) on states
    whose proprio needs clipping: out-of-range base height, a non-unit quaternion, NaN
    and out-of-range joints."""
    env = PointNavEnv(scene="obstacle_corridor", motion="teleport", **NO_CAMERA)
    env.reset(seed=0)
    sim = env.sim
    box = sim.observation_space["proprio"]
    states = []
    for dz, quat, joint in [(5.0, (0.9, 0.9, 0.0, 0.9), np.nan), (-5.0, (0.0, 0.0, -0.0, -1.0), 100.0),
                            (0.5, (0.0, 0.0, 0.3, 0.95), -0.0)]:
        st = sim.state.copy()
        st.base_pos[0, 2] += dz
        st.base_quat[0] = quat
        st.joint_angles[0, 3] = joint
        st.contacts[0, 1] = False
        states.append(st)
    for st in states:
        sim.state = st
        obs = {k: v[0] for k, v in sim.observations().items()}
        p = np.concatenate([[st.base_pos[0, 2] - st.position[0, 2]], _quat_to_6d(st.base_quat[0]),
                            st.joint_angles[0], st.contacts[0].astype(float)])
        want = np.clip(p, box.low.astype(np.float64), box.high.astype(np.float64)).astype(np.float32)
        assert obs["proprio"].dtype == np.float32 and obs["proprio"].tobytes() == want.tobytes(), (obs["proprio"], want)
        d = sim.task.goal[0, :2] - st.position[0, :2]
        phi = (np.arctan2(d[1], d[0]) - st.yaw[0] + np.pi) % (2 * np.pi) - np.pi
        want = np.array([np.linalg.norm(d), phi]).astype(np.float32)
        assert obs["pointgoal_with_gps_compass"].tobytes() == want.tobytes()


def test_own_vector_env_autoresets_next_step():
    envs = gym.make_vec(ENV_ID, num_envs=2, scene="obstacle_corridor", motion="teleport", action_mode="discrete",
                        **NO_CAMERA)
    envs.reset(seed=0)
    _, _, te, _, _ = envs.step(np.array([STOP, TURN_LEFT]))
    assert te.tolist() == [True, False]
    _, r, te, tr, info = envs.step(np.array([MOVE_FORWARD, TURN_LEFT]))
    assert r[0] == 0.0 and not te[0] and not tr[0]  # the reset step
    assert info["path_length"][0] == 0.0
    with pytest.raises(ValueError, match="action space"):
        envs.step(np.array([1, 2, 3]))
    envs.close()


def test_unconnectable_position_keeps_rewards_finite(room):
    from armp_nav.sim.tasks import PointNavTask

    env = make_room_env(room)
    task = PointNavTask(env.sim.navmesh, 1, 0.2, 2.5, -0.01)
    task.reset(np.array([0]), np.array([[1.0, 1.5, 0.0]]), np.array([[3.0, 1.5, 0.0]]))
    r = task.update(np.array([[50.0, 50.0, 0.0]]), np.array([False]), np.array([False]), np.array([1]))
    assert np.isfinite(r).all() and r[0] == pytest.approx(-0.01)
    assert task.unreachable[0] == 1 and task.distance[0] == pytest.approx(2.0)


def test_render_fps_is_the_simulated_rate_of_rendered_frames():
    """One rendered frame per ``env.step``, ``time_step`` simulated seconds apart."""
    import gymnasium as gym

    for dt in (0.5, 0.25):
        env = gym.make("armp_nav/PointNav-v0", scene="apartment", motion="teleport", time_step=dt,
                       render_mode="rgb_array", width=32, height=32)
        assert env.metadata["render_fps"] == pytest.approx(1.0 / dt)
        env.close()
