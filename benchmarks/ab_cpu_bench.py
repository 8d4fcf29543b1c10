"""Old-vs-new speed on a shared machine: CPU time (``time.thread_time``) of the planner step and
env steps, which other jobs on the cores inflate far less than wall time.

Run it once per checkout, alternating, in one window (each tree on its own PYTHONPATH):

    git worktree add --detach /tmp/old abc799f
    for r in 1 2 3; do for t in /tmp/old .; do (cd $t && PYTHONPATH=$PWD python benchmarks/ab_cpu_bench.py); done; done

and compare the best of the rounds.  Prints one JSON line: frames/s of the planner step (one
robot, 256 batched) and of the bare network beside it, env agent-steps/s (teleport 1 env --
reset-dominated with random actions --, ARMP 1 and 16 envs).  Works on checkouts before and
after the restructure (abc799f's API differs in where load_navmesh lives).
"""
import os, sys, time, json
os.environ.setdefault("OMP_NUM_THREADS", "1")
import numpy as np, torch
torch.set_num_threads(1)
import armp_nav, gymnasium as gym
from armp_nav import scenes
try:
    from armp_nav.motion.planner import ARMP
except ImportError:
    from armp_nav.motion import ARMP
def cpu_rate(fn, n, blocks=5):
    best = 1e9
    for _ in range(blocks):
        t = time.thread_time(); fn(); best = min(best, time.thread_time() - t)
    return n / best
try:
    nm, _ = scenes.load_navmesh("apartment")
except AttributeError:
    from armp_nav.planning.loading import load_navmesh
    nm, _ = load_navmesh("apartment")
info = scenes.load_info("apartment")
p = ARMP.load(); p.reset(position=info["start"]["position"], yaw=0.0, navmesh=nm)
cmd = armp_nav.VelocityCommand(0.3, 0.0, 0.2)
for _ in range(30): p.step(cmd)
out = {}
out["single_fps"] = cpu_rate(lambda: [p.step(cmd) for _ in range(200)], 200)
X = np.random.default_rng(0).normal(size=(1, p.model.cfg.n_in))
out["net_single_fps"] = cpu_rate(lambda: [p._np_net(X) for _ in range(200)], 200)
rng = np.random.default_rng(1)
b = ARMP.load(); b.reset(position=nm.sample_points(256, rng), yaw=rng.uniform(-np.pi, np.pi, 256), navmesh=nm)
for _ in range(5): b.step(cmd)
out["batched_fps"] = cpu_rate(lambda: [b.step(cmd) for _ in range(10)], 2560, 4)
Xb = torch.randn(256, p.model.cfg.n_in)
def nb():
    with torch.inference_mode():
        for _ in range(10): p.model(Xb)
out["net_batched_fps"] = cpu_rate(nb, 2560, 4)
for motion, n, steps in (("teleport", 1, 2000), ("armp", 1, 40), ("armp", 16, 10)):
    if n == 1:
        env = gym.make("armp_nav/PointNav-v0", scene="two_story_house", motion=motion)
    else:
        env = gym.make_vec("armp_nav/PointNav-v0", num_envs=n, scene="two_story_house", motion=motion)
    env.reset(seed=0); env.action_space.seed(0)
    acts = [env.action_space.sample() for _ in range(steps)]
    def run():
        for a in acts:
            o, r, te, tr, i = env.step(a)
            if n == 1 and (te or tr): env.reset()
    run()
    out[f"{motion}_{n}_sps"] = cpu_rate(run, steps * n, 3)
    env.close()
print(json.dumps({k: round(v, 1) for k, v in out.items()}))
