"""Vector env throughput against the batched network limit, measured in the same run (issue 17).

    python benchmarks/vector_bench.py                      # 64 robots over 4 scenes, ARMP, no rendering
    python benchmarks/vector_bench.py --write              # ... and benchmarks/results/vector.md
    python benchmarks/vector_bench.py --robots 16 --seconds 2 --torch-threads 2

Rows (each with the load average beside it; the box's 2 cores are shared, so every
number is read as a ratio to a limit measured in the same run):

* **env**: ``gym.make_vec("armp_nav/PointNav-v0", num_envs=R, scenes=[4 scenes])`` --
  R robots spread round robin over the scenes, ARMP motion, velocity actions (seeded,
  0.5 s = 15 motion frames a step), no camera; env steps/s (agent-steps: 64 robots x 10
  steps is 640) against the **network limit**: the bare torch network on a fixed (R,
  n_in) float32 batch, robot-frames/s / 15.
* **planner**: one ``ARMP.step`` over 256 robots on one scene against the bare network at
  batch 256, and where the step's time goes (command targets, ``pre_step`` kernel, the
  network with its float casts, ``post_step`` kernel and the frame).
* **groups**: ``MultiSceneARMP`` over R robots in 4 groups against one planner of the same
  R robots on the same scene (the split / concatenation's own cost).

Each rate is the fastest of a few blocks (the least disturbed one on a shared box).  Not
a timed test.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _machine import machine, write_text  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
FIXTURE_ROOM = "tests/data/habitat/data/scene_datasets/fixture/room_yup.glb"
DEFAULT_SCENES = ("apartment", "obstacle_corridor", "two_story_house", FIXTURE_ROOM)
FRAMES_PER_STEP = 15  # time_step 0.5 s at 30 Hz
TARGET_SPS, TARGET_ENV_RATIO, TARGET_PLANNER_RATIO = 1500, 0.50, 0.75


def load() -> str:
    return "load average " + " / ".join(f"{x:.2f}" for x in os.getloadavg())


def best_rate(fn, count: int, blocks: int) -> float:
    """Items per second of ``fn`` (``count`` items a call), the fastest of ``blocks`` calls."""
    best = np.inf
    for _ in range(blocks):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return count / best


def network_rate(model, batch: int, reps: int, blocks: int) -> float:
    """Robot-frames/s of the bare torch network on a fixed (batch, n_in) float32 input."""
    import torch

    X = torch.from_numpy(np.random.default_rng(0).normal(size=(batch, model.cfg.n_in)).astype(np.float32))

    def block():
        with torch.inference_mode():
            for _ in range(reps):
                model(X)

    return best_rate(block, reps * batch, blocks)


def bench_env(robots: int, scene_list: list[str], seconds: float, model: str | None) -> dict:
    import gymnasium as gym

    import armp_nav  # noqa: F401

    t0 = time.perf_counter()
    envs = gym.make_vec("armp_nav/PointNav-v0", num_envs=robots, scenes=list(scene_list), motion="armp",
                        armp_model=model, action_mode="velocity", time_step=0.5,
                        sensors=("pointgoal_with_gps_compass", "proprio"))
    envs.reset(seed=0)
    envs.action_space.seed(0)
    build = time.perf_counter() - t0
    sim = envs.unwrapped.sim
    groups = [(g.entry.key, len(g.members)) for g in sim.world.groups]
    for _ in range(3):  # warm-up (compiled kernels, torch)
        envs.step(envs.action_space.sample())
    steps = max(2, int(seconds * 2))
    actions = [envs.action_space.sample() for _ in range(steps)]

    def block():
        for a in actions:
            envs.step(a)

    sps = best_rate(block, steps * robots, 3)
    net = network_rate(sim.params.planner.model, robots, 50, 5)
    envs.close()
    return dict(sps=sps, net_fps=net, limit_sps=net / FRAMES_PER_STEP, ratio=sps / (net / FRAMES_PER_STEP),
                groups=groups, build_s=build, load=load())


def bench_planner(batch: int, model: str | None, reps: int = 10) -> dict:
    """The batched planner step against the bare network at ``batch``, and its breakdown."""
    import armp_nav
    from armp_nav.motion.planner import ARMP
    from armp_nav.scenes import load_navmesh

    nm = load_navmesh("apartment")[0]
    rng = np.random.default_rng(1)
    bp = ARMP.load(model)
    bp.reset(position=nm.sample_points(batch, rng), yaw=rng.uniform(-np.pi, np.pi, batch), navmesh=nm)
    cmd = armp_nav.VelocityCommands(np.tile([0.3, 0.0, 0.2], (batch, 1)))
    for _ in range(5):
        bp.step(cmd)

    def block():
        for _ in range(reps):
            bp.step(cmd)

    step = best_rate(block, reps * batch, 4)
    net = network_rate(bp.model, batch, reps, 4)
    parts = {"targets + pre_step kernel": 0.0, "network (+ float casts)": 0.0, "post_step kernel + frame": 0.0}
    k = 0
    for _ in range(3 * reps):
        t0 = time.perf_counter()
        X = bp._prepare(cmd)
        t1 = time.perf_counter()
        Y = bp._network(X)
        t2 = time.perf_counter()
        bp._finish(Y)
        t3 = time.perf_counter()
        parts["targets + pre_step kernel"] += t1 - t0
        parts["network (+ float casts)"] += t2 - t1
        parts["post_step kernel + frame"] += t3 - t2
        k += 1
    return dict(batch=batch, step_fps=step, net_fps=net, ratio=step / net,
                parts_ms={key: 1e3 * v / k for key, v in parts.items()}, load=load())


def bench_groups(robots: int, n_groups: int, model: str | None, reps: int = 20) -> dict:
    """MultiSceneARMP of ``n_groups`` groups on one scene against one planner of the same robots."""
    from armp_nav.motion.commands import VelocityCommands
    from armp_nav.motion.multiscene import MultiSceneARMP
    from armp_nav.motion.planner import ARMP
    from armp_nav.scenes import load_navmesh

    nm = load_navmesh("apartment")[0]
    rng = np.random.default_rng(2)
    p, y = nm.sample_points(robots, rng), rng.uniform(-np.pi, np.pi, robots)
    one = ARMP.load(model)
    one.reset(position=p, yaw=y, navmesh=nm)
    keys = [f"g{i % n_groups}" for i in range(robots)]
    multi = MultiSceneARMP(ARMP.load(model))
    multi.reset(p, y, keys, {k: nm for k in set(keys)})
    cmd = VelocityCommands(np.tile([0.3, 0.0, 0.2], (robots, 1)))
    for _ in range(3):
        one.step(cmd)
        multi.step(cmd)
    rates = {}
    for name, planner in (("one planner", one), (f"{n_groups} groups", multi)):
        def block(planner=planner):
            for _ in range(reps):
                planner.step(cmd)

        rates[name] = best_rate(block, reps * robots, 4)
    return dict(robots=robots, groups=n_groups, rates=rates, ratio=rates[f"{n_groups} groups"] / rates["one planner"],
                load=load())


def report(env: dict, planner: dict, groups: dict, args) -> str:
    L = ["# Vector env throughput (issue 17)", "", f"Machine: {machine()}; torch threads {args.torch_threads}.", "",
         f"Command: `python benchmarks/vector_bench.py --robots {args.robots} --seconds {args.seconds:g} "
         f"--torch-threads {args.torch_threads}`", "",
         "| row | measured | limit (same run) | ratio | target | load |", "|---|---|---|---|---|---|",
         f"| env: {args.robots} robots over {len(env['groups'])} scenes, ARMP, no camera | "
         f"{env['sps']:.0f} env steps/s | network {env['net_fps']:.0f} robot-frames/s = {env['limit_sps']:.0f} "
         f"steps/s | {env['ratio']:.0%} | >= {TARGET_ENV_RATIO:.0%} (and {TARGET_SPS} steps/s on the reference box) "
         f"| {env['load']} |",
         f"| planner step, batch {planner['batch']} | {planner['step_fps']:.0f} robot-frames/s | network "
         f"{planner['net_fps']:.0f} | {planner['ratio']:.0%} | >= {TARGET_PLANNER_RATIO:.0%} | {planner['load']} |",
         f"| {groups['groups']} scene groups vs one planner, {groups['robots']} robots | "
         f"{groups['rates'][str(groups['groups']) + ' groups']:.0f} robot-frames/s | one planner "
         f"{groups['rates']['one planner']:.0f} | {groups['ratio']:.0%} | ~100 % | {groups['load']} |", "",
         "Scenes (robots): " + ", ".join(f"{Path(k).name} ({m})" for k, m in env["groups"]) + ".", "",
         f"Where a batch-{planner['batch']} planner step's time goes (ms per step): "
         + ", ".join(f"{k} {v:.1f}" for k, v in planner["parts_ms"].items()) + "."]
    return "\n".join(L) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--robots", type=int, default=64)
    p.add_argument("--scenes", default=",".join(DEFAULT_SCENES), help="comma-separated scene names or paths")
    p.add_argument("--seconds", type=float, default=4.0, help="about this many simulated steps x 2 per block")
    p.add_argument("--batch", type=int, default=256, help="planner row's batch")
    p.add_argument("--torch-threads", type=int, default=1)
    p.add_argument("--armp-model", default=None)
    p.add_argument("--write", action="store_true", help="write benchmarks/results/vector.md")
    a = p.parse_args(argv)
    import torch

    torch.set_num_threads(a.torch_threads)
    os.chdir(ROOT)
    scene_list = [s for s in a.scenes.split(",") if s]
    print(machine(), "|", load(), flush=True)
    env = bench_env(a.robots, scene_list, a.seconds, a.armp_model)
    print(f"env: {env['sps']:.0f} steps/s, network limit {env['limit_sps']:.0f} steps/s "
          f"({env['net_fps']:.0f} robot-frames/s at batch {a.robots}), ratio {env['ratio']:.0%} | {env['load']}",
          flush=True)
    planner = bench_planner(a.batch, a.armp_model)
    print(f"planner batch {a.batch}: {planner['step_fps']:.0f} robot-frames/s, network {planner['net_fps']:.0f}, "
          f"ratio {planner['ratio']:.0%}; ms: " + ", ".join(f"{k} {v:.1f}" for k, v in planner["parts_ms"].items())
          + f" | {planner['load']}", flush=True)
    groups = bench_groups(a.robots, len(scene_list), a.armp_model)
    print(f"groups: {groups['rates']}, ratio {groups['ratio']:.0%} | {groups['load']}", flush=True)
    text = report(env, planner, groups, a)
    if a.write:
        write_text(ROOT / "benchmarks" / "results" / "vector.md", text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
