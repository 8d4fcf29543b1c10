"""Issue 13's end-to-end check: the habitat-layout fixture dataset (a y-up textured glTF
scene and a z-up scene with a stage config, episodes in Habitat's frame, a ``content/``
split) runs in ``armp_nav/PointNav-v0`` with ARMP motion: the oracle agent reaches the goal
of an episode on every scene, and the env switches scenes on ``reset``."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import armp_nav  # noqa: F401
from armp_nav.navbench import NavBenchConfig, oracle_agent

HABITAT = Path(__file__).resolve().parent / "data" / "habitat" / "data"
DATASET = str(HABITAT / "datasets/pointnav/fixture/v1/{split}/{split}.json.gz")
SCENES_DIR = str(HABITAT / "scene_datasets")


@pytest.mark.parametrize("split", ["train", "val"])
def test_armp_oracle_reaches_the_goal_on_every_scene_and_switches_scenes(split):
    cfg = NavBenchConfig(motion="armp", feasibility=False, max_steps=120)
    env = gym.make("armp_nav/PointNav-v0", dataset=DATASET, scenes_dir=SCENES_DIR, split=split, motion="armp",
                   action_mode="waypoint", time_step=cfg.time_step, waypoint_speed=cfg.speed,
                   waypoint_range=max(1.0, 1.5 * cfg.lookahead), sensors=("pointgoal_with_gps_compass",),
                   iterator_options=dict(shuffle=False, group_by_scene=True, max_scene_repeat_episodes=1))
    sim = env.unwrapped.sim
    scenes = sorted({e.scene_id for e in sim.dataset.episodes})
    assert len(scenes) >= 1
    reached, order = {}, []
    obs, info = env.reset(seed=0)
    for k in range(2 * len(scenes)):
        if k:
            obs, info = env.reset()
        ep = env.unwrapped.episode
        order.append(ep.scene_id)
        # the robot stands where the Habitat file puts it, on this scene's navmesh
        nm = sim.world.entry(0).navmesh
        assert nm.is_navigable(sim.state.position[0])
        assert np.allclose(sim.state.position[0][:2], np.asarray(ep.start_position)[:2], atol=0.05)
        act = oracle_agent(env, ep, cfg)
        done = False
        for _ in range(cfg.max_steps):
            obs, _, term, trunc, info = env.step(act(obs, info))
            if term or trunc:
                done = True
                break
        assert done, f"episode {ep.episode_id} on {ep.scene_id} did not end within {cfg.max_steps} steps"
        reached.setdefault(ep.scene_id, []).append(bool(info["success"]))
    env.close()
    assert set(reached) == set(scenes)  # every scene was loaded and run
    assert all(all(v) for v in reached.values()), reached
    if len(scenes) > 1:  # a cap of one episode per scene: consecutive episodes switch scenes
        assert all(a != b for a, b in zip(order, order[1:])), order
