"""The PointNav env with the ARMP backend, driven by a real planner whose model is
trained here for one epoch on the motion tests' analytic trot library (small and fast;
the shipped model is not needed)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import armp_nav  # noqa: F401
from armp_nav.robot import aliengo
from armp_nav.sim.env import PointNavEnv

ENV_ID = "armp_nav/PointNav-v0"
NO_CAMERA = dict(sensors=("pointgoal_with_gps_compass", "proprio"))


@pytest.fixture(scope="module")
def model(tmp_path_factory) -> str:
    from armp_nav.motion.train import TrainConfig, train
    from test_motion_data import synthetic_library

    d = tmp_path_factory.mktemp("armp_model")
    specs = [dict(vx=0.4, vy=0.0, wz=0.0, seconds=3.0), dict(vx=0.2, vy=0.0, wz=0.5, seconds=3.0),
             dict(vx=0.0, vy=0.15, wz=0.0, seconds=3.0)]
    lib = synthetic_library(d / "syn.npz", specs)
    out = str(d / "m.pt")
    train(lib, out, TrainConfig(epochs=1, seed=0, hidden=(32, 32)), progress=False)
    return out


@pytest.mark.parametrize("mode", ["velocity", "discrete", "waypoint"])
def test_check_env_with_armp(model, mode):
    env = gym.make(ENV_ID, scene="obstacle_corridor", motion="armp", armp_model=model, action_mode=mode,
                   width=32, height=32)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_armp_step_runs_30hz_frames_and_reports_guards(model):
    env = PointNavEnv(scene="two_story_house", motion="armp", armp_model=model, time_step=0.5, **NO_CAMERA)
    obs, info = env.reset(seed=0)
    r = aliengo()
    for k in range(1, 4):
        obs, reward, terminated, truncated, info = env.step(np.array([0.6, 0.0, 0.0], np.float32))
        assert info["motion_frames"] == 15 * k
        assert np.isfinite(reward)
    assert {"guard_nan", "guard_step", "guard_height", "guard_tilt", "guard_reach"} <= set(info)
    joints = obs["proprio"][7:19]
    assert np.all(joints >= r.joint_lower - 1e-5) and np.all(joints <= r.joint_upper + 1e-5)
    assert 0.15 < obs["proprio"][0] < 0.7  # base height above the ground
    st = env.sim.state
    assert env.sim.navmesh.is_navigable(st.position[0])
    assert info["path_length"] > 0.1  # it walked (no teleport: many small frames)


def test_armp_same_seed_same_rollout(model):
    def rollout():
        env = PointNavEnv(scene="obstacle_corridor", motion="armp", armp_model=model, **NO_CAMERA)
        obs, _ = env.reset(seed=2)
        env.action_space.seed(2)
        out = []
        for _ in range(4):
            obs, r, *_ = env.step(env.action_space.sample())
            out.append((obs["proprio"].copy(), r))
        return out

    for (a, ra), (b, rb) in zip(rollout(), rollout()):
        np.testing.assert_array_equal(a, b)
        assert ra == rb


def test_armp_vector_env_is_one_batch_and_matches_single_envs(model):
    n, seed = 3, 4
    envs = gym.make_vec(ENV_ID, num_envs=n, scene="obstacle_corridor", motion="armp", armp_model=model, **NO_CAMERA)
    assert envs.unwrapped.sim.params.planner.batch_size == 0
    vo, _ = envs.reset(seed=seed)
    assert envs.unwrapped.sim.params.planner.batch_size == n  # one planner, n robots
    singles = [PointNavEnv(scene="obstacle_corridor", motion="armp", armp_model=model, **NO_CAMERA) for _ in range(n)]
    for i, e in enumerate(singles):
        o, _ = e.reset(seed=seed + i)
        np.testing.assert_allclose(vo["proprio"][i], o["proprio"], atol=1e-5)
    a = np.tile(np.array([0.5, 0.0, 0.2], np.float32), (n, 1))
    vo, vr, *_ = envs.step(a)
    for i, e in enumerate(singles):
        o, r, *_ = e.step(a[i])
        np.testing.assert_allclose(vo["pointgoal_with_gps_compass"][i], o["pointgoal_with_gps_compass"], atol=1e-4)
        assert vr[i] == pytest.approx(r, abs=1e-4)
    envs.close()


def test_armp_vector_autoreset_keeps_the_others_in_place(model):
    envs = gym.make_vec(ENV_ID, num_envs=2, scene="obstacle_corridor", motion="armp", armp_model=model,
                        action_mode="discrete", **NO_CAMERA)
    envs.reset(seed=0)
    envs.step(np.array([1, 1]))
    before = envs.unwrapped.sim.state.position[1].copy()
    _, _, te, _, _ = envs.step(np.array([0, 2]))  # env 0 STOPs; env 1 turns in place
    assert te.tolist() == [True, False]
    mid = envs.unwrapped.sim.state.position[1].copy()
    envs.step(np.array([1, 0]))  # env 0 resets now; env 1 STOPs
    after = envs.unwrapped.sim.state.position[1]
    assert np.linalg.norm(after[:2] - mid[:2]) < 0.3 and np.linalg.norm(mid[:2] - before[:2]) < 0.3
    # env 0's reset re-stood only robot 0: robot 1 moved exactly as a lone env given its actions
    single = PointNavEnv(scene="obstacle_corridor", motion="armp", armp_model=model, action_mode="discrete",
                         **NO_CAMERA)
    single.reset(seed=1)
    for a in (1, 2, 0):
        single.step(a)
    st = envs.unwrapped.sim.state
    np.testing.assert_allclose(st.base_pos[1], single.sim.state.base_pos[0], atol=1e-6)
    np.testing.assert_allclose(st.joint_angles[1], single.sim.state.joint_angles[0], atol=1e-5)
    envs.close()


def test_armp_frames_render_the_posed_robot(model):
    env = PointNavEnv(scene="obstacle_corridor", motion="armp", armp_model=model, width=32, height=32,
                      render_mode="rgb_array")
    env.reset(seed=0)
    env.sim.record = True
    env.step(np.array([0.6, 0.0, 0.0], np.float32))
    traj = env.sim.last_outcome.trajectory
    assert len(traj) == 15
    assert not np.allclose(traj[0].joint_angles, traj[-1].joint_angles)  # legs move
    frame = env.render()
    assert frame.shape[0] == 240
    env.close()


def test_default_configuration_is_armp_with_the_shipped_model():
    """gym.make with no options: two_story_house, motion "armp", the shipped model."""
    env = gym.make(ENV_ID, width=32, height=32)
    assert env.unwrapped.config.motion == "armp" and env.unwrapped.config.armp_model is None
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=0)
    obs, r, te, tr, info = env.step(np.array([0.5, 0.0, 0.0], np.float32))
    assert info["motion_frames"] == 15 and np.isfinite(r)
    env.close()
