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

Each pair (env / planner / groups and its limit) is timed in alternating blocks of the
same work: the rates shown are each one's fastest block (the least disturbed on a
shared box), the ratio is the median over the back-to-back pairs.  Not a timed test.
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


def network_block(model, batch: int, reps: int):
    """A block of ``reps`` bare torch network calls on a fixed (batch, n_in) float32 input."""
    import torch

    X = torch.from_numpy(np.random.default_rng(0).normal(size=(batch, model.cfg.n_in)).astype(np.float32))

    def block():
        with torch.inference_mode():
            for _ in range(reps):
                model(X)

    return block


def paired_rates(fn_a, count_a: int, fn_b, count_b: int, pairs: int) -> tuple[float, float, float]:
    """Rates of ``fn_a`` and ``fn_b`` timed in alternating blocks (``pairs`` of each): the
    fastest block of each, and the median over the pairs of rate_a / rate_b (each pair ran
    back to back, under about the same load)."""
    ta, tb = [], []
    for _ in range(pairs):
        for fn, out in ((fn_a, ta), (fn_b, tb)):
            t0 = time.perf_counter()
            fn()
            out.append(time.perf_counter() - t0)
    ratios = [(count_a / a) / (count_b / b) for a, b in zip(ta, tb)]
    return count_a / min(ta), count_b / min(tb), float(np.median(ratios))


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
    steps = max(2, int(seconds))
    actions = [envs.action_space.sample() for _ in range(steps)]

    def block():
        for a in actions:
            envs.step(a)

    # the network block does the frames of the env block: steps x 15 passes over the robots
    net_block = network_block(sim.params.planner.model, robots, steps * FRAMES_PER_STEP)
    sps, net, ratio = paired_rates(block, steps * robots, net_block, steps * FRAMES_PER_STEP * robots, 4)
    envs.close()
    return dict(sps=sps, net_fps=net, limit_sps=net / FRAMES_PER_STEP, ratio=ratio * FRAMES_PER_STEP,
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

    step, net, ratio = paired_rates(block, reps * batch, network_block(bp.model, batch, reps), reps * batch, 5)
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
    return dict(batch=batch, step_fps=step, net_fps=net, ratio=ratio,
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
    blocks = []
    for planner in (multi, one):
        def block(planner=planner):
            for _ in range(reps):
                planner.step(cmd)

        blocks.append(block)
    r_multi, r_one, ratio = paired_rates(blocks[0], reps * robots, blocks[1], reps * robots, 5)
    return dict(robots=robots, groups=n_groups, rates={"one planner": r_one, f"{n_groups} groups": r_multi},
                ratio=ratio, load=load())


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
    p.add_argument("--seconds", type=float, default=4.0, help="env steps per timed block (0.5 s of motion each)")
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
