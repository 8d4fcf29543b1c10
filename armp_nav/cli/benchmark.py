"""``armp-nav benchmark nav``: run an episode set with the oracle agent and print the
navigation table (success, SPL, soft SPL, time to goal, path-length ratio, collisions,
feasible fraction, foot slip, guard events, wall time) per split."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from armp_nav.cli._common import (
    UsageError,
    add_executor_flags,
    add_model_flag,
    add_progress_flags,
    check_executor,
    progress_enabled,
)


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("benchmark", help="benchmarks (nav: the navigation benchmark)")
    sub = p.add_subparsers(dest="benchmark", metavar="BENCHMARK")
    nav = sub.add_parser("nav", help="run a PointNav episode set with the oracle agent")
    nav.add_argument("--episodes", required=True, nargs="+", help="Habitat PointNav .json.gz file(s)")
    nav.add_argument("--motion", choices=("armp", "teleport"), default="armp")
    add_executor_flags(nav, workers_help="episode chunks run in parallel (processes or Ray tasks)")
    nav.add_argument("--limit", type=int, default=None, help="first N episodes of each file")
    nav.add_argument("--time-step", type=float, default=0.5)
    nav.add_argument("--max-steps", type=int, default=400)
    nav.add_argument("--no-feasibility", action="store_true", help="skip the per-frame feasibility check")
    nav.add_argument("--physics", action="store_true",
                     help="also track each episode's motion in pybullet (motion armp; the physics_* columns: tracked "
                          "to the goal without a fall, COM / foot errors; slow: about the episode's duration in CPU time)")
    add_model_flag(nav)
    nav.add_argument("--out", default=None, metavar="FILE", help="write per-episode results and the summary as JSON")
    add_progress_flags(nav)
    nav.set_defaults(func=run_nav)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])  # `armp-nav benchmark` alone: usage


def run_nav(args: argparse.Namespace) -> int:
    from navmesh.fileio import atomic_path
    from armp_nav import navbench
    from armp_nav.scenes import load_navmesh
    from armp_nav.sim import episodes as ep

    if args.limit is not None and args.limit < 1:
        raise UsageError(f"--limit must be >= 1, got {args.limit}")
    check_executor(args)
    eps = []
    for f in args.episodes:
        items = ep.read(f)[: args.limit]
        for scene in sorted({e.scene_id for e in items}):
            nm, _ = load_navmesh(scene)
            ep.validate([e for e in items if e.scene_id == scene], nm, scene, source=str(f))
        eps += items
    if args.physics and args.motion != "armp":
        raise UsageError(f"--physics tracks ARMP motion: it needs --motion armp, got --motion {args.motion}")
    cfg = navbench.NavBenchConfig(motion=args.motion, time_step=args.time_step, max_steps=args.max_steps,
                                  feasibility=not args.no_feasibility, armp_model=args.model, physics=args.physics)
    t0 = time.perf_counter()
    executor = "local" if args.executor == "process" else args.executor  # navbench's name for this machine
    results = navbench.run(eps, cfg, executor=executor, workers=args.workers, address=args.address,
                           progress=progress_enabled(args))
    summary = navbench.summarize(results)
    print(navbench.table(summary, f"{args.motion}, {len(eps)} episodes, {time.perf_counter() - t0:.1f} s wall"))
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        config = {k: v for k, v in vars(args).items() if k not in ("func", "_parser")}
        with atomic_path(Path(args.out)) as tmp:  # an interrupt leaves no half-written results
            tmp.write_text(json.dumps({"config": config, "summary": summary, "episodes": results},
                                      indent=1, default=str))
    return 0
