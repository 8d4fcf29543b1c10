"""``armp-nav plan``: RRT* on a scene's navmesh, one top-down PNG per floor."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from armp_nav.cli._common import (
    UsageError,
    add_budget_flags,
    add_point_flags,
    check_budgets,
    parse_goal,
    parse_start,
)


def _cmd_plan(args: argparse.Namespace) -> int:
    from armp_nav.planning import RRTStar
    from armp_nav.scenes import load_navmesh, scene_floors
    from armp_nav.planning.plot import plot_navmesh_plan

    check_budgets(args)
    nm, info = load_navmesh(args.scene)
    start, _ = parse_start(args.start, info, args.scene)
    if start is None:
        raise UsageError(f"--start X Y Z is required (scene {args.scene!r} has no default start)")
    goal, _ = parse_goal(args.goal, info, args.scene)
    planner = RRTStar(nm, seed=args.seed)
    result = planner.plan(start, goal, time_budget=args.time_budget, max_iterations=args.max_iterations)
    geo = float(nm.geodesic_distance(start, goal)) if hasattr(nm, "geodesic_distance") else float("nan")
    out = Path(args.out)
    name = str(info.get("name") or Path(str(args.scene)).stem)
    pngs = plot_navmesh_plan(nm, result, start, goal, scene_floors(nm, info), out, prefix=f"plan_{name}", optimum=geo)
    summary = {
        "scene": name,
        "start": start.tolist(),
        "goal": goal.tolist(),
        "success": result.success,
        "cost": result.cost if result.success else None,
        "raw_cost": result.raw_cost if result.success else None,
        "geodesic_optimum": geo if np.isfinite(geo) else None,
        "iterations": result.iterations,
        "tree_nodes": int(len(result.tree_nodes)),
        "time_to_first_solution": result.time_to_first_solution if result.success else None,
        "elapsed": result.elapsed,
        "seed": args.seed,
        "points": result.points.round(4).tolist(),
        "images": [str(p) for p in pngs],
    }
    (out / f"plan_{name}.json").write_text(json.dumps(summary, indent=1) + "\n")
    if result.success:
        ratio = f" ({result.cost / geo:.3f} x geodesic {geo:.2f} m)" if np.isfinite(geo) and geo > 0 else ""
        print(f"path: {result.cost:.3f} m{ratio}, {len(result.points)} waypoints, {result.iterations} samples, "
              f"first solution after {result.time_to_first_solution:.3f} s, {result.elapsed:.2f} s in all")
    else:
        print(f"no path within the budget ({result.iterations} samples, {result.elapsed:.2f} s)")
    for p in pngs:
        print(p)
    return 0 if result.success else 1


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "plan",
        help="plan a path with RRT* on a scene's navmesh and draw it",
        description="RRT* from --start to --goal on the navmesh of --scene; writes plan_<scene>_<floor>.png "
        "(tree and path, one per floor) and plan_<scene>.json into --out. The default budget is a number of "
        "samples, so the same seed gives the same path. Exit code 1 when no path was found.",
    )
    p.add_argument("--scene", required=True, help="shipped scene name, mesh file, or .navmesh file")
    add_point_flags(p)
    p.add_argument("--out", default="plan_out", metavar="DIR", help="output folder (default: plan_out)")
    add_budget_flags(p)
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.set_defaults(func=_cmd_plan)
