"""Steps per second of ``armp_nav/PointNav-v0``: teleport and armp backends, with and
without 128 x 128 RGB-D rendering, one env and the batched vector env (4 and 16).

    python benchmarks/env_bench.py                   # every configuration, table to stdout
    python benchmarks/env_bench.py --write           # ... and benchmarks/results/env.md
    python benchmarks/env_bench.py --motion teleport --quick
    python benchmarks/env_bench.py --breakdown       # where a teleport step's time goes (us per piece)

Random velocity actions (seeded; 0.5 s steps), the two_story_house scene with its
same-floor episode set, after a warm-up of a few steps.  SPS counts agent-steps: a vector
env of 16 doing 10 steps is 160.  ``armp`` rows need the shipped ARMP model; without it
they say so.  Not a timed test: numbers depend on the machine (they were taken on the
project's 2-core CPU box unless the file says otherwise).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
from _machine import write_text  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

TARGETS = {  # (motion, render, num_envs) -> target SPS from issue 6
    ("teleport", False, 1): 5000,
    ("armp", False, 1): 100,
    ("armp", False, 16): 500,
    ("armp", True, 1): 50,
}


def make(motion: str, render: bool, num_envs: int, scene: str, width: int, model: str | None = None):
    import gymnasium as gym

    import armp_nav  # noqa: F401

    sensors = ("rgb", "depth", "pointgoal_with_gps_compass", "proprio") if render else (
        "pointgoal_with_gps_compass", "proprio")
    kw = dict(scene=scene, motion=motion, action_mode="velocity", time_step=0.5, sensors=sensors, width=width,
              height=width)
    if motion == "armp":
        kw["armp_model"] = model
    if num_envs == 1:
        return gym.make("armp_nav/PointNav-v0", **kw)
    return gym.make_vec("armp_nav/PointNav-v0", num_envs=num_envs, **kw)


def measure(motion: str, render: bool, num_envs: int, scene: str, width: int, seconds: float,
            model: str | None = None) -> dict:
    t0 = time.perf_counter()
    env = make(motion, render, num_envs, scene, width, model)
    vector = num_envs > 1
    env.reset(seed=0)
    env.action_space.seed(0)
    build = time.perf_counter() - t0
    for _ in range(3):  # warm-up (lazy renderer, caches)
        _step(env, vector)
    steps = 0
    t0 = time.perf_counter()
    while True:
        _step(env, vector)
        steps += 1
        dt = time.perf_counter() - t0
        if dt > seconds and steps >= 5:
            break
    env.close()
    return {"sps": steps * num_envs / dt, "steps": steps, "seconds": dt, "build": build}


def _step(env, vector: bool) -> None:
    _, _, te, tr, _ = env.step(env.action_space.sample())
    if not vector and (te or tr):
        env.reset()


def components(scene: str, width: int, model: str | None, armp: bool) -> list[tuple[str, float]]:
    """Mean milliseconds of the pieces one env step is made of (for the table's notes)."""
    from armp_nav import scenes
    from armp_nav.scenes import load_navmesh
    from armp_nav.sim import teleport
    from armp_nav.sim.config import EnvConfig
    from armp_nav.sim.render import SceneRenderer

    nm, _ = load_navmesh(scene)
    rng = np.random.default_rng(0)
    a = nm.sample_points(60, rng)
    b = nm.sample_points(60, rng)
    out = []

    def timed(label, fn, reps):
        fn()
        t = time.perf_counter()
        for _ in range(reps):
            fn()
        out.append((label, (time.perf_counter() - t) / reps * 1e3))

    it = iter(range(10**9))
    timed("navmesh find_path, random pairs", lambda: nm.find_path(a[next(it) % 60], b[next(it) % 60]), 60)
    goal = b[0]
    walk = nm.find_path(a[0], goal).points
    cum = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(walk, axis=0), axis=1))]
    along = [np.array([np.interp(s_, cum, walk[:, k]) for k in range(3)]) for s_ in np.arange(0.0, cum[-1], 0.25)]
    field = nm.distance_to(goal)
    it2 = iter(range(10**9))
    timed("navmesh distance_to(goal) per 0.25 m step (distance_to_goal), one agent",
          lambda: field(along[next(it2) % len(along)]), max(20, len(along)))
    step = np.array([0.25, 0.0, 0.0])
    timed("navmesh try_step 0.25 m, one agent", lambda: nm.try_step(a[0], a[0] + step), 60)
    timed("navmesh try_step 0.25 m, 16 agents batched", lambda: nm.try_step(a[:16], a[:16] + step), 30)
    state = teleport.reset(teleport.init(nm, 1, EnvConfig()), a[:1], np.zeros(1))
    r = SceneRenderer(scenes.load(scene), width, width)
    timed(f"egocentric RGB-D {width} x {width} (TinyRenderer)", lambda: r.egocentric(state), 20)
    r.close()
    if armp:
        from armp_nav.motion.commands import VelocityCommand
        from armp_nav.motion.planner import ARMP

        for n in (1, 16):
            pl = ARMP.load(model)
            pl.reset(position=a[:n], yaw=np.zeros(n), navmesh=nm)
            cmd = VelocityCommand(0.5, 0.0, 0.0)
            timed(f"ARMP planner frame, batch {n} (x15 per 0.5 s step)", lambda: pl.step(cmd), 30)
    return out


def step_breakdown(scene: str, steps: int = 3000) -> tuple[float, list[tuple[str, float]]]:
    """Where one teleport step goes (1 env, velocity, no rendering): each piece of
    ``env.step(env.action_space.sample())`` wrapped in a CPU-time accumulator (so other
    jobs on a shared box count less) -> (plain loop us/step in CPU time, [(piece, mean
    us)]).  Each wrapper's clock reads add about a microsecond to its piece; the plain
    loop runs unwrapped first."""
    clock = time.process_time
    env = make("teleport", False, 1, scene, 32)
    env.reset(seed=0)
    env.action_space.seed(0)
    u = env.unwrapped
    sim = u.sim

    def loop(k: int) -> None:
        for _ in range(k):
            _, _, te, tr, _ = env.step(env.action_space.sample())
            if te or tr:
                env.reset()

    loop(300)
    t = time.process_time()
    loop(steps)
    plain = (time.process_time() - t) / steps * 1e6
    acc: dict[str, float] = {}

    def timed(fn, label):
        def w(*a, **k):
            t0 = clock()
            r = fn(*a, **k)
            acc[label] = acc.get(label, 0.0) + clock() - t0
            return r
        return w

    field = sim.task._field
    sim.task._field = lambda key, g: timed(field(key, g), "navmesh distance_to(goal)")
    sim.task._held = [None]
    sim.params = sim.params._replace(step_fn=timed(sim.params.step_fn, "navmesh try_step"))
    env.action_space.sample = timed(env.action_space.sample, "action_space.sample()")
    sim.actions.validate = timed(sim.actions.validate, "action validation")
    sim.actions.to_command = timed(sim.actions.to_command, "action -> body command")
    sim.motion = sim.motion._replace(step=timed(sim.motion.step, "teleport backend step"))
    sim.task.update = timed(sim.task.update, "task: reward, success, path length, ...")
    sim.observations = timed(sim.observations, "observations (pointgoal, proprio)")
    sim.agent_info = timed(sim.agent_info, "info dict (SPL, soft SPL, floor, ...)")
    u.step = timed(u.step, "PointNavEnv.step")
    step = timed(env.step, "loop")
    for _ in range(steps):
        _, _, te, tr, _ = step(env.action_space.sample())
        if te or tr:
            env.reset()
    env.close()
    us = {k: v / steps * 1e6 for k, v in acc.items()}
    us["teleport backend step"] -= us["navmesh try_step"]
    us["task: reward, success, path length, ..."] -= us["navmesh distance_to(goal)"]
    inner = ["action validation", "action -> body command", "teleport backend step", "navmesh try_step",
             "task: reward, success, path length, ...", "navmesh distance_to(goal)",
             "observations (pointgoal, proprio)", "info dict (SPL, soft SPL, floor, ...)"]
    rows = [("action_space.sample()", us["action_space.sample()"]),
            ("gymnasium wrappers (TimeLimit, OrderEnforcing, PassiveEnvChecker)", us["loop"] - us["PointNavEnv.step"])]
    rows += [(k, us[k]) for k in inner]
    rows.append(("PointNavEnv.step glue (trajectory, flags)", us["PointNavEnv.step"] - sum(us[k] for k in inner)))
    return plain, rows


def armp_ok(model: str | None) -> tuple[bool, str]:
    try:
        from armp_nav.motion.planner import ARMP

        pl = ARMP.load(model)
        n = pl.manifest.get("parameters")
        return True, f"{n:,} parameters" if isinstance(n, int) else ""
    except Exception as exc:  # noqa: BLE001
        return False, f"{type(exc).__name__}: {exc}"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--motion", choices=("teleport", "armp", "both"), default="both")
    p.add_argument("--scene", default="two_story_house")
    p.add_argument("--width", type=int, default=128, help="camera width = height, px")
    p.add_argument("--seconds", type=float, default=4.0, help="measuring time per configuration")
    p.add_argument("--quick", action="store_true", help="1 s per configuration")
    p.add_argument("--armp-model", default=None, help="ARMP model file (default: the shipped model)")
    p.add_argument("--torch-threads", type=int, default=1,
                   help="torch intra-op threads (default 1: on a shared 2-core box 2 threads ran the batched "
                   "network 2.7x slower)")
    p.add_argument("--write", action="store_true", help="write benchmarks/results/env.md")
    p.add_argument("--breakdown", action="store_true",
                   help="only print where a teleport step's time goes (us per piece) and exit")
    args = p.parse_args(argv)
    if args.breakdown:
        plain, rows = step_breakdown(args.scene)
        print(f"teleport, 1 env, no rendering: {plain:.1f} us per step (CPU time) = {1e6 / plain:.0f} SPS; per piece "
              "(instrumented, mean us):")
        for label, us in rows:
            print(f"  {label:68s} {us:7.1f}")
        print(f"  {'sum':68s} {sum(us for _, us in rows):7.1f}")
        return 0
    secs = 1.0 if args.quick else args.seconds
    if args.torch_threads:
        import torch

        torch.set_num_threads(args.torch_threads)
    motions = ["teleport", "armp"] if args.motion == "both" else [args.motion]
    rows = []
    ok, why = armp_ok(args.armp_model)
    for motion in motions:
        for render in (False, True):
            for n in (1, 4, 16):
                key = (motion, render, n)
                if motion == "armp" and not ok:
                    rows.append((key, None, why))
                    continue
                r = measure(motion, render, n, args.scene, args.width, secs, args.armp_model)
                rows.append((key, r, ""))
                target = TARGETS.get(key)
                print(f"{motion:9s} render={'rgbd' if render else 'none':4s} envs={n:2d}  {r['sps']:9.1f} SPS"
                      f"{'' if target is None else f'  (target {target})'}", flush=True)
    lines = [
        "# PointNav environment: steps per second",
        "",
        f"`python benchmarks/env_bench.py{' --write' if args.write else ''}` — scene `{args.scene}`, random velocity "
        f"actions, 0.5 s steps, {args.width} x {args.width} RGB-D where rendered (pybullet TinyRenderer), "
        f"{secs:.0f} s per row; vector rows use the batched `PointNavVectorEnv` (`gym.make_vec`).",
        f"Machine: {platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}.",
        f"ARMP model: {args.armp_model or 'the shipped model'}{f' ({why})' if ok and why else ''}; "
        f"torch threads: {args.torch_threads}.",
        "",
        "| motion | rendering | envs | SPS (agent-steps/s) | target |",
        "|---|---|---:|---:|---:|",
    ]
    for (motion, render, n), r, note in rows:
        target = TARGETS.get((motion, render, n))
        sps = f"{r['sps']:.0f}" if r else f"n/a ({note})"
        lines.append(f"| {motion} | {'RGB-D ' + str(args.width) if render else 'none'} | {n} | {sps} | "
                     f"{'' if target is None else f'>= {target}'} |")
    lines += ["", "Where the time goes (mean ms per call, same machine, same run):", "",
              "| piece | ms |", "|---|---:|"]
    parts = components(args.scene, args.width, args.armp_model, ok and "armp" in motions)
    for label, ms in parts:
        lines.append(f"| {label} | {ms:.2f} |")
    ms = dict(parts)
    fp = ms["navmesh distance_to(goal) per 0.25 m step (distance_to_goal), one agent"]
    ts = ms["navmesh try_step 0.25 m, one agent"]
    lines += ["", "Bounds these pieces set (an env step = one geodesic per moved agent + one try_step batch "
              "[+ 15 planner frames for armp]):", "",
              f"- teleport, one env: at most {1000 / (fp + ts):.0f} SPS from distance_to_goal + try_step alone; "
              f"16 envs: at most {1000 / (fp + ms['navmesh try_step 0.25 m, 16 agents batched'] / 16):.0f} SPS "
              "(the geodesic is one call per agent)."]
    for n in (1, 16):
        key = f"ARMP planner frame, batch {n} (x15 per 0.5 s step)"
        if key in ms:
            lines.append(f"- armp, {n} env{'s' if n > 1 else ''}: at most {1000 * n / (15 * ms[key]):.0f} SPS from the "
                         f"planner's {ms[key]:.2f} ms per batched frame alone.")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    lines += ["", f"Load average at the end: {load:.1f} (other jobs share the CPUs; rerun for a quiet number)."]
    text = "\n".join(lines) + "\n"
    print()
    print(text)
    if args.write:
        out = Path(__file__).resolve().parent / "results" / "env.md"
        out.parent.mkdir(parents=True, exist_ok=True)
        write_text(out, text)
        print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
