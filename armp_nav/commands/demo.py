"""``armp-nav demo``: bake a shipped scene, plan a geodesic path across its floors and
draw it top-down.  (The ARMP-driven episode joins this command with the environment.)"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from armp_nav.errors import InvalidCommandError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "demo",
        help="bake a scene's navmesh and draw a path across its floors (default: two_story_house)",
        description="Bake the scene's navmesh, find the geodesic path from the start to a goal "
        "and write a top-down PNG per floor to the output folder.",
    )
    p.add_argument("--scene", default="two_story_house", help="shipped scene name or mesh path")
    p.add_argument("--start", nargs=3, type=float, metavar=("X", "Y", "Z"), help="start (default: the scene's)")
    p.add_argument(
        "--goal", nargs="+", metavar="GOAL",
        help="a named goal of the scene or X Y Z (default: the scene's first goal)",
    )
    p.add_argument("--out", default="armp_nav_out", help="output folder (default ./armp_nav_out)")
    p.set_defaults(func=run)


def _goal(args, info: dict) -> tuple[np.ndarray, str]:
    goals = info.get("goals") or {}
    if args.goal is None:
        if not goals:
            raise InvalidCommandError(f"scene {args.scene!r} names no goal; pass --goal X Y Z")
        name = next(iter(goals))
        return np.asarray(goals[name], float), name
    if len(args.goal) == 1:
        name = args.goal[0]
        if name not in goals:
            raise InvalidCommandError(f"--goal {name!r} is not a goal of {args.scene!r}; its goals are {sorted(goals)}")
        return np.asarray(goals[name], float), name
    if len(args.goal) == 3:
        try:
            return np.array([float(v) for v in args.goal]), "goal"
        except ValueError as exc:
            raise InvalidCommandError(f"--goal expects a name or three numbers X Y Z, got {args.goal}") from exc
    raise InvalidCommandError(f"--goal expects a name or three numbers X Y Z, got {args.goal}")


def run(args: argparse.Namespace) -> int:
    import navmesh

    from armp_nav import scenes
    from armp_nav.topdown import floors_of, plot_floors

    t0 = time.perf_counter()
    mesh = scenes.load(args.scene)
    info = scenes.load_info(args.scene)
    t_bake = time.perf_counter()
    nm = navmesh.bake(mesh, navmesh.NavMeshSettings())
    t_bake = time.perf_counter() - t_bake
    if args.start is not None:
        start = np.asarray(args.start, float)
    elif info.get("start"):
        start = np.asarray(info["start"]["position"], float)
    else:
        start = nm.get_random_navigable_point(np.random.default_rng(0))
    goal, goal_name = _goal(args, info)
    for name, p in (("start", start), ("goal", goal)):
        if not nm.is_navigable(p):
            raise InvalidCommandError(f"--{name} {p.tolist()} is not on the navmesh of {args.scene!r}")
    t_path = time.perf_counter()
    path = nm.find_path(start, goal)
    t_path = time.perf_counter() - t_path
    out = Path(args.out)
    floors = floors_of(nm, info)
    title = (
        f"{info.get('name', args.scene)}: geodesic path {path.geodesic_distance:.2f} m "
        f"from start to {goal_name}" if path.found else f"{args.scene}: {goal_name} unreachable"
    )
    png = plot_floors(
        nm, floors, out / "topdown.png",
        paths=[(path.points, "#d62728", "navmesh path")] if path.found else [],
        points=[(start, "go", "start"), (goal, "*", goal_name)],
        title=title,
    )
    print(f"scene        {info.get('name', args.scene)} ({nm.num_islands} islands, {nm.navigable_area:.1f} m^2 navigable)")
    print(f"bake         {t_bake:.2f} s at {nm.cell_size:.2f} m cells")
    print(f"start        {np.round(start, 3).tolist()}")
    print(f"goal         {goal_name} {np.round(goal, 3).tolist()}")
    if path.found:
        zs = path.points[:, 2]
        print(f"path         {path.geodesic_distance:.2f} m, {len(path.points)} points, "
              f"climbs {zs.max() - zs.min():.2f} m, found in {t_path * 1000:.1f} ms")
    else:
        print("path         none: start and goal are on different islands")
    print(f"wrote        {png}")
    print(f"total        {time.perf_counter() - t0:.2f} s")
    return 0 if path.found else 1
