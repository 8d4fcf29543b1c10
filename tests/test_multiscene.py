"""Many scenes in one sim (issue 13): robots grouped by scene, one network pass.

References: per-scene planners / sims run separately (each robot's frames must equal
them bit for bit), habitat-lab's episode iterator verbatim (``tests/oracles``), and
habitat-baselines' scene split stated as properties."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import armp_nav  # noqa: F401
from armp_nav.errors import InvalidConfigError, InvalidStartError
from armp_nav.motion.commands import PathCommand, VelocityCommand, VelocityCommands
from armp_nav.motion.multiscene import MultiSceneARMP
from armp_nav.motion.planner import ARMP, MIN_TORCH_ROWS, torch_forward
from armp_nav.scenes import load, load_navmesh
from armp_nav.sim import episode_source as es
from armp_nav.sim.config import EnvConfig
from armp_nav.sim.core import PointNavSim

ENV_ID = "armp_nav/PointNav-v0"
A, B, C = "obstacle_corridor", "apartment", "two_story_house"
NO_CAMERA = ("pointgoal_with_gps_compass", "proprio")
HABITAT = Path(__file__).resolve().parent / "data" / "habitat" / "data"
DATASET = str(HABITAT / "datasets/pointnav/fixture/v1/{split}/{split}.json.gz")
SCENES_DIR = str(HABITAT / "scene_datasets")


@pytest.fixture(scope="module")
def planner() -> ARMP:
    return ARMP.load()


@pytest.fixture(scope="module")
def worlds():
    from navmesh.raycast import SurfaceHeights

    nms = {k: load_navmesh(k)[0] for k in (A, B)}
    return nms, {k: SurfaceHeights(load(k)) for k in (A, B)}


def test_torch_rows_do_not_depend_on_the_batch(planner):
    # the property the bit-for-bit guarantees rest on: a row's output is the same in any batch
    X = np.random.default_rng(0).normal(size=(70, planner.model.cfg.n_in))
    full = torch_forward(planner.model, X)
    assert MIN_TORCH_ROWS >= 3
    for size in list(range(1, 13)) + [16, 33, 64]:
        for start in (0, 3, 70 - size):
            np.testing.assert_array_equal(torch_forward(planner.model, X[start:start + size]),
                                          full[start:start + size], err_msg=f"rows {start}:{start + size}")


def _frames_equal(multi_frame, rows, single_frame):
    for key in ("base_pos", "base_quat", "joint_angles", "feet_pos", "contacts", "trajectory", "target"):
        np.testing.assert_array_equal(getattr(multi_frame, key)[rows], getattr(single_frame, key), err_msg=key)
    for kind, v in multi_frame.guard.items():
        np.testing.assert_array_equal(v[rows], single_frame.guard[kind], err_msg=kind)


def test_multiscene_planner_equals_per_scene_planners_bit_for_bit(planner, worlds):
    nms, surf = worlds
    # groups of 1 (the compiled network), 2 (padded torch) and 4 (torch) robots
    keys = [B, A, B, "corridor2", A, B, B]
    nav = {A: nms[A], B: nms[B], "corridor2": nms[A]}
    surfaces = {A: surf[A], B: surf[B], "corridor2": surf[A]}
    rng = np.random.default_rng(3)
    pos = np.array([nav[k].sample_points(1, rng)[0] for k in keys])
    yaw = rng.uniform(-np.pi, np.pi, len(keys))
    multi = MultiSceneARMP(planner)
    multi.reset(pos, yaw, keys, nav, surfaces)
    assert multi.batch_size == len(keys) and len(multi.groups) == 3
    members = {k: np.array([i for i, x in enumerate(keys) if x == k]) for k in nav}
    singles = {}
    for k, m in members.items():
        s = planner._spawn()
        s.reset(position=pos[m], yaw=yaw[m], navmesh=nav[k], scene=surfaces[k])
        singles[k] = s
    v = rng.uniform([-0.2, -0.2, -0.6], [0.6, 0.2, 0.6], (len(keys), 3))
    path_cmds = None
    for t in range(12):
        if t < 6:
            f = multi.step(VelocityCommands(v))
            ref = {k: s.step(VelocityCommands(v[members[k]])) for k, s in singles.items()}
        else:  # a list of commands: a path for robot 0 (one object from frame 6 on), velocities for the others
            if path_cmds is None:
                here = f.base_pos[0] * [1, 1, 0]
                path_cmds = [PathCommand(np.array([here, here + [1.0, 0.3, 0.0]]), speed=0.4)] + \
                    [VelocityCommand(*row) for row in v[1:]]
            f = multi.step(path_cmds)
            ref = {k: s.step([path_cmds[i] for i in members[k]]) for k, s in singles.items()}
        for k in nav:
            _frames_equal(f, members[k], ref[k])


def test_a_robot_moved_to_another_scene_leaves_the_others_undisturbed(planner, worlds):
    nms, surf = worlds
    cfg = dataclasses.replace(planner.config, compiled_max_batch=0)  # every group through torch
    tpl = ARMP(planner.model, planner.manifest, cfg)
    keys = [A, A, A, B, B, B]
    rng = np.random.default_rng(4)
    pos = np.array([nms[k].sample_points(1, rng)[0] for k in keys])
    yaw = rng.uniform(-np.pi, np.pi, 6)
    multi = MultiSceneARMP(tpl)
    multi.reset(pos, yaw, keys, nms, surf)
    refs = {k: tpl._spawn() for k in (A, B)}
    for k, s in refs.items():
        m = [i for i, x in enumerate(keys) if x == k]
        s.reset(position=pos[m], yaw=yaw[m], navmesh=nms[k], scene=surf[k])
    v = np.tile([0.4, 0.0, 0.3], (6, 1))
    for _ in range(4):
        multi.step(VelocityCommands(v))
        for s in refs.values():
            s.step(VelocityCommands(v[:3]))
    new = nms[B].sample_points(1, np.random.default_rng(9))
    multi.reset(new, [0.5], [B], nms, surf, index=[1])  # robot 1: corridor -> apartment
    assert multi.scene_of == [A, B, A, B, B, B]
    assert multi.groups[A].members.tolist() == [0, 2] and multi.groups[B].members.tolist() == [1, 3, 4, 5]
    fresh = tpl._spawn()  # the moved robot as a lone robot stood there
    fresh.reset(position=new, yaw=[0.5], navmesh=nms[B], scene=surf[B])
    for _ in range(6):
        f = multi.step(VelocityCommands(v))
        ra, rb = refs[A].step(VelocityCommands(v[:3])), refs[B].step(VelocityCommands(v[:3]))
        rf = fresh.step(VelocityCommands(v[:1]))
        np.testing.assert_array_equal(f.base_pos[[0, 2]], ra.base_pos[[0, 2]])
        np.testing.assert_array_equal(f.base_pos[[3, 4, 5]], rb.base_pos)
        np.testing.assert_array_equal(f.joint_angles[[3, 4, 5]], rb.joint_angles)
        np.testing.assert_array_equal(f.base_pos[1], rf.base_pos[0])
        np.testing.assert_array_equal(f.joint_angles[1], rf.joint_angles[0])
    assert nms[B].is_navigable(f.base_pos[1] - [0, 0, f.base_pos[1, 2] - new[0, 2]])


def test_multiscene_planner_refuses_bad_input(planner, worlds):
    nms, surf = worlds
    multi = MultiSceneARMP(planner)
    with pytest.raises(InvalidStartError, match="before step"):
        multi.step(VelocityCommand(0.1, 0, 0))
    with pytest.raises(InvalidStartError, match="no navmesh"):
        multi.reset(np.zeros((1, 3)), [0.0], ["nowhere"], nms)
    pos = nms[A].sample_points(2, np.random.default_rng(0))
    multi.reset(pos, [0.0, 0.0], [A, A], nms, surf)
    with pytest.raises(InvalidStartError, match="off scene 'apartment'"):
        multi.reset(np.array([[500.0, 500.0, 0.0]]), [0.0], [B], nms, surf, index=[0])
    assert multi.scene_of == [A, A]  # nothing changed


# ---------------------------------------------------------------------- the sim
@pytest.mark.parametrize("motion", ["teleport", "armp"])
def test_multiscene_sim_equals_per_scene_sims_bit_for_bit(motion):
    cfg = EnvConfig(motion=motion, sensors=NO_CAMERA)
    keys = [A, B, A, B, B, A]
    multi = PointNavSim(cfg, len(keys), scenes=keys)
    members = {k: np.array([i for i, x in enumerate(keys) if x == k]) for k in (A, B)}
    singles = {k: PointNavSim(dataclasses.replace(cfg, scene=k), len(m)) for k, m in members.items()}
    eps = [multi.pick_episode(np.random.default_rng(20 + i), agent=i) for i in range(len(keys))]
    assert [e.scene_id for e in eps] == keys
    multi.reset_agents(np.arange(len(keys)), eps)
    for k, s in singles.items():
        s.reset_agents(np.arange(len(members[k])), [eps[i] for i in members[k]])
    rng = np.random.default_rng(0)
    for _ in range(4):
        a = multi.actions.validate(rng.uniform(-1, 1, (len(keys), 3)).astype(np.float32), n=len(keys))
        r, done = multi.step(a)
        obs, info = multi.observations(), multi.batched_info()
        for k, s in singles.items():
            m = members[k]
            rs, ds = s.step(a[m])
            np.testing.assert_array_equal(r[m], rs)
            for f in ("position", "yaw", "base_pos", "joint_angles", "contacts"):
                np.testing.assert_array_equal(getattr(multi.state, f)[m], getattr(s.state, f), err_msg=f)
            so, si = s.observations(), s.batched_info()
            for key in obs:
                np.testing.assert_array_equal(obs[key][m], so[key], err_msg=key)
            for key in ("distance_to_goal", "spl", "path_length", "collisions", "floor", "episode_id"):
                np.testing.assert_array_equal(info[key][m], si[key], err_msg=key)
    multi.close()
    for s in singles.values():
        s.close()


@pytest.mark.parametrize("motion", ["teleport", "armp"])
def test_an_episode_on_another_scene_moves_its_robot_there_on_reset(motion):
    cfg = EnvConfig(motion=motion, sensors=NO_CAMERA)
    sim = PointNavSim(cfg, 3, scenes=[A, A, C])
    sim.reset_agents(np.arange(3), [sim.pick_episode(np.random.default_rng(i), agent=i) for i in range(3)])
    a = sim.actions.validate(np.tile(np.float32([0.3, 0.0, 0.1]), (3, 1)), n=3)
    sim.step(a)
    keep = sim.state.copy()
    upper = [e for e in sim.world.scene(C).episodes if e.split == "same_floor"]
    e = upper[0]
    sim.reset_agents(np.array([0]), [e])  # robot 0: corridor -> the house
    assert sim.world.scene_of[0] == C and sim.current[0] is e
    assert sorted(sim.world.scenes) == sorted({A, C})
    np.testing.assert_allclose(sim.state.position[0, :2], e.start_position[:2], atol=0.05)
    np.testing.assert_array_equal(sim.state.base_pos[1:], keep.base_pos[1:])  # the others as they were
    assert sim.task.distance[0] == pytest.approx(sim.world.scene(C).navmesh.geodesic_distance(
        sim.state.position[0], np.array(e.goal)), abs=1e-6)
    sim.step(a)
    assert sim.world.scene(C).navmesh.is_navigable(sim.state.position[0])
    # robot 1 follows: scene A has no robot left and is dropped
    sim.reset_agents(np.array([1]), [upper[1]])
    assert sorted(sim.world.scenes) == [C]
    sim.close()


def test_vector_env_spreads_scenes_over_sub_envs():
    envs = gym.make_vec(ENV_ID, num_envs=5, scenes=[A, B], motion="teleport", sensors=NO_CAMERA)
    envs.reset(seed=0)
    sim = envs.unwrapped.sim
    assert sim.world.scene_of == [A, B, A, B, A]
    assert [e.scene_id for e in sim.current] == [A, B, A, B, A]
    for _ in range(3):
        envs.step(envs.action_space.sample())
    envs.close()
    with pytest.raises(InvalidConfigError, match="scenes must be"):
        gym.make_vec(ENV_ID, num_envs=2, scenes="apartment", motion="teleport")


def test_scene_splits_follow_habitat_baselines():
    scenes = [f"s{i}" for i in range(7)]
    splits = es.scene_splits(scenes, 3, np.random.default_rng(0))
    assert sorted(sum(splits, [])) == scenes  # every scene exactly once
    assert [len(s) for s in splits] == [3, 2, 2]  # dealt round robin
    deal = [splits[k % 3][k // 3] for k in range(7)]  # the order the scenes were dealt in
    assert sorted(deal) == scenes and deal != scenes  # a permutation (seeded), not the given order
    few = es.scene_splits(["a", "b"], 4, np.random.default_rng(1))
    assert all(sorted(s) == ["a", "b"] for s in few) and len(few) == 4  # fewer scenes: all to each
    assert es.scene_splits(scenes, 3, np.random.default_rng(0)) == splits  # seeded


# ---------------------------------------------------------------------- datasets
def _oracle_sequence(dataset, seed: int, count: int, **options):
    from oracles import habitat_iterator as hi

    hi.use_generator(np.random.default_rng(seed))
    it = hi.EpisodeIterator(list(dataset.episodes), **options)
    return [next(it) for _ in range(count)]


@pytest.mark.parametrize("motion", ["teleport", "armp"])
def test_dataset_env_iterates_as_habitat_and_loads_each_scene(motion):
    opts = dict(shuffle=True, group_by_scene=True, max_scene_repeat_episodes=2, max_scene_repeat_steps=-1)
    env = gym.make(ENV_ID, dataset=DATASET, scenes_dir=SCENES_DIR, split="train", motion=motion, sensors=NO_CAMERA,
                   iterator_options=opts)
    sim = env.unwrapped.sim
    want = _oracle_sequence(sim.dataset, 5, 6, cycle=True, **opts)
    got = []
    obs, info = env.reset(seed=5)
    for k in range(6):
        if k:
            obs, info = env.reset()
        e = env.unwrapped.episode
        got.append((e.scene_id, e.episode_id))
        nm = sim.world.entry(0).navmesh
        assert sim.world.scene_of == [e.scene_id] and list(sim.world.scenes) == [e.scene_id]
        assert nm.is_navigable(sim.state.position[0])
        if k < 2:
            env.step(np.zeros(3, np.float32))
    assert got == [(e.scene_id, e.episode_id) for e in want]
    assert len({s for s, _ in got}) == 2  # both scenes of the split were visited
    env.close()


def test_dataset_env_passes_check_env():
    env = gym.make(ENV_ID, dataset=DATASET, scenes_dir=SCENES_DIR, split="train", motion="teleport",
                   sensors=NO_CAMERA)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_dataset_vector_env_gives_each_sub_env_its_scenes_and_iterator():
    opts = dict(shuffle=True, max_scene_repeat_steps=-1)
    envs = gym.make_vec(ENV_ID, num_envs=2, dataset=DATASET, scenes_dir=SCENES_DIR, split="train",
                        motion="teleport", sensors=NO_CAMERA, iterator_options=opts)
    envs.reset(seed=3)
    u = envs.unwrapped
    ds = u.sim.dataset
    assert sorted(sum(u.scene_splits, [])) == ds.scene_ids and all(len(s) == 1 for s in u.scene_splits)
    assert u.sim.world.scene_of == [s[0] for s in u.scene_splits]  # each sub-env on its own scene
    for i in range(2):  # sub-env i: habitat's iterator over its scenes' episodes, seed 3 + i
        from oracles import habitat_iterator as hi

        hi.use_generator(np.random.default_rng(3 + i))
        it = hi.EpisodeIterator([e for e in ds.episodes if e.scene_id in u.scene_splits[i]], cycle=True,
                                shuffle=True, group_by_scene=True, max_scene_repeat_episodes=-1,
                                max_scene_repeat_steps=-1)
        assert u.sim.current[i].episode_id == next(it).episode_id
    envs.close()


def test_iterator_options_are_checked():
    with pytest.raises(InvalidConfigError, match="unknown"):
        EnvConfig(dataset=DATASET, split="train", iterator_options={"shufle": True})
    with pytest.raises(InvalidConfigError, match="dataset"):
        EnvConfig(iterator_options={"shuffle": True})
