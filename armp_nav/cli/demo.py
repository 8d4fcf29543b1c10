"""``armp-nav demo``: plan with RRT* across the scene and walk the path in the PointNav env.

With no arguments: the shipped ``two_story_house``, from the ground-floor start to the
upper-floor room, RRT* on the navmesh, and the robot follows the path up the stairs
through the environment's waypoint actions (a pure-pursuit agent: the waypoint is a
point ``--lookahead`` m further along the path).  Writes to ``./armp_nav_out/``:
``demo.mp4`` (egocentric | third-person | top-down side by side),
``demo_contact_sheet.png`` and ``topdown.png`` (``frames/``, the PNG sequence, with
``--png``); prints a summary.

A default run is reproducible: RRT* stops after an iteration budget (the planner's
default), not a time budget, and the episode is seeded.  ``--motion auto`` falls back to
the teleport backend only with a warning on stderr and a ``fallback`` line in the summary.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from armp_nav.cli._common import (
    UsageError,
    add_budget_flags,
    add_model_flag,
    add_point_flags,
    add_progress_flags,
    check_budgets,
    parse_goal,
    parse_start,
    positive,
    progress_enabled,
    warn,
)
from armp_nav.errors import ArmpNavError, DifferentIslandsError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "demo",
        help="RRT* across a scene and walk it with ARMP (default: two_story_house, up the stairs)",
        description="Plan a path with RRT* on the scene's navmesh from the start to a goal, follow it in the "
        "PointNav environment, and write an MP4, a contact sheet and a top-down plot (and, with --png, every "
        "rendered frame). The same arguments give the same run: RRT* has an iteration budget by default. "
        "Exit code 1 when the goal was not reached.",
    )
    p.add_argument("--scene", default="two_story_house", help="shipped scene name or mesh path")
    add_point_flags(p)
    p.add_argument("--yaw", type=float, default=None, help="start heading, rad (default: the scene's)")
    p.add_argument("--motion", default="armp", choices=("armp", "teleport", "auto"),
                   help="motion backend (default armp; auto: armp when its model loads, else teleport "
                   "with a warning on stderr and in the summary)")
    add_model_flag(p)
    p.add_argument("--width", type=int, default=128, help="egocentric camera width (px)")
    p.add_argument("--height", type=int, default=128, help="egocentric camera height (px)")
    p.add_argument("--speed", type=float, default=0.5, help="walking speed along the path, m/s")
    p.add_argument("--time-step", type=float, default=0.5, help="seconds of motion per env step")
    p.add_argument("--lookahead", type=float, default=0.8, help="waypoint distance along the path, m")
    add_budget_flags(p, old_time_flag="--rrt-time")
    p.add_argument("--max-seconds", type=float, default=180.0, help="give up after this much simulated time")
    p.add_argument("--every", type=int, default=2, help="render every k-th motion frame (ARMP runs at 30 Hz)")
    p.add_argument("--no-video", action="store_true", help="skip rendering (summary and top-down plot only)")
    p.add_argument("--png", action="store_true", help="also write every rendered frame as <out>/frames/*.png")
    p.add_argument("--seed", type=int, default=0, help="RRT* and episode seed")
    p.add_argument("--out", default="armp_nav_out", metavar="DIR", help="output folder (default ./armp_nav_out)")
    add_progress_flags(p)
    p.set_defaults(func=run)


def path_distance(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """(n,) distance of each point (n, 3) to the polyline ``path`` (m, 3), world."""
    pts = np.asarray(points, float).reshape(-1, 3)
    a, b = path[:-1], path[1:]
    ab = b - a
    l2 = np.maximum((ab**2).sum(1), 1e-12)
    t = np.clip(((pts[:, None, :] - a) * ab).sum(-1) / l2, 0.0, 1.0)
    q = a + t[..., None] * ab
    return np.linalg.norm(q - pts[:, None, :], axis=-1).min(axis=1)


class PathFollower:
    """Pure pursuit on a polyline: progress by projection (never backwards), waypoint
    ``lookahead`` m further along -- or nearer, where the straight line to it would
    leave the navmesh (cutting a corner)."""

    def __init__(self, path: np.ndarray, lookahead: float, navmesh=None) -> None:
        self.nm = navmesh
        self.path = np.asarray(path, float)
        seg = np.linalg.norm(np.diff(self.path, axis=0), axis=1)
        self.cum = np.r_[0.0, np.cumsum(seg)]
        self.length = float(self.cum[-1])
        self.lookahead = float(lookahead)
        self.s = 0.0

    def at(self, s: float) -> np.ndarray:
        s = float(np.clip(s, 0.0, self.length))
        return np.array([np.interp(s, self.cum, self.path[:, k]) for k in range(3)])

    def progress(self, p: np.ndarray) -> float:
        a, b = self.path[:-1], self.path[1:]
        ab = b - a
        l2 = np.maximum((ab**2).sum(1), 1e-12)
        t = np.clip(((p - a) * ab).sum(-1) / l2, 0.0, 1.0)
        s = self.cum[:-1] + t * np.sqrt(l2)
        d = np.linalg.norm(a + t[:, None] * ab - p, axis=1)
        window = (s >= self.s - 0.2) & (s <= self.s + 2.0)
        d = np.where(window, d, np.inf)
        if np.isfinite(d).any():
            self.s = max(self.s, float(s[int(np.argmin(d))]))
        return self.s

    def waypoint(self, p: np.ndarray, yaw: float) -> np.ndarray:
        """(2,) the waypoint in the robot frame."""
        self.progress(p)
        target = self.at(self.s + self.lookahead)
        if self.nm is not None:
            for frac in (1.0, 0.75, 0.5, 0.3, 0.15):
                c = self.at(self.s + frac * self.lookahead)
                reached = np.asarray(self.nm.try_step_no_sliding(p, np.r_[c[:2], p[2]]), float)
                if np.linalg.norm(reached[:2] - c[:2]) < 0.02:
                    target = c
                    break
            else:
                target = self.at(self.s + 0.15 * self.lookahead)
        w = target - p
        c, s = np.cos(yaw), np.sin(yaw)
        return np.array([c * w[0] + s * w[1], -s * w[0] + c * w[1]])


def _armp_available(model) -> tuple[bool, str]:
    """Is ARMP there?  (for ``--motion auto``; the reason when it is not): False for a missing
    dependency or a model file that does not exist; a model file that exists but does not
    load raises its typed error (a broken file is never a reason to teleport)."""
    if model is not None and not os.path.exists(model):
        return False, f"model file {str(model)!r} does not exist"
    try:
        from armp_nav.motion.planner import ARMP

        ARMP.load(model)
    except ImportError as exc:
        return False, f"{type(exc).__name__}: {exc}"
    return True, ""


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from armp_nav.planning import RRTStar
    from armp_nav.sim import episodes as ep
    from armp_nav.sim.env import PointNavEnv
    from armp_nav.sim.video import FrameWriter
    from armp_nav.topdown import plot_floors

    t0 = time.perf_counter()
    positive(args, "speed", "time_step", "lookahead", "max_seconds")
    check_budgets(args)
    if args.every < 1:
        raise UsageError(f"--every must be >= 1, got {args.every}")
    if args.png and args.no_video:
        raise UsageError("--png writes the rendered frames; it cannot go with --no-video")
    motion, fallback = args.motion, ""
    if motion == "auto":
        ok, why = _armp_available(args.model)
        motion = "armp" if ok else "teleport"
        if not ok:
            fallback = f"ARMP is not available ({why}); --motion auto falls back to teleport (no leg motion)"
            warn(fallback)
    env = PointNavEnv(
        scene=args.scene, motion=motion, action_mode="waypoint", waypoint_range=max(1.0, 1.5 * args.lookahead),
        waypoint_speed=args.speed, time_step=args.time_step, width=args.width, height=args.height,
        sensors=("pointgoal_with_gps_compass", "proprio"), armp_model=args.model,
    )
    sim = env.sim
    nm, info = sim.navmesh, sim.info
    start, scene_yaw = parse_start(args.start, info, args.scene)
    if start is None:
        start = nm.get_random_navigable_point(np.random.default_rng(args.seed))
    yaw = float(args.yaw if args.yaw is not None else (scene_yaw or 0.0))
    goal, goal_name = parse_goal(args.goal, info, args.scene)
    for name, p in (("start", start), ("goal", goal)):
        if not nm.is_navigable(p):
            raise UsageError(f"--{name} {np.round(p, 3).tolist()} is not on the navmesh of {args.scene!r}")
    start, goal = nm.snap_point(start), nm.snap_point(goal)

    t_plan = time.perf_counter()
    plan = RRTStar(nm, seed=args.seed).plan(start, goal, time_budget=args.time_budget,
                                            max_iterations=args.max_iterations)
    t_plan = time.perf_counter() - t_plan
    if plan.success:
        path, planner_name = plan.points, "RRT*"
    else:
        sp = nm.find_path(start, goal)
        if not sp.found:
            raise DifferentIslandsError(f"no path from {np.round(start, 3).tolist()} to {goal_name} on {args.scene!r}")
        path, planner_name = sp.points, "navmesh find_path (RRT* found none in budget)"
    geodesic = nm.geodesic_distance(start, goal)
    episode = ep.Episode("demo", args.scene, tuple(start), yaw, tuple(goal), geodesic)
    env.reset(seed=args.seed, options={"episode": episode})
    sim.record = True
    follower = PathFollower(path, args.lookahead, nm)
    out = Path(args.out)
    writer = None if args.no_video else FrameWriter(
        out, fps=(30.0 / args.every) if motion == "armp" else 1.0 / args.time_step, png=args.png, name="demo")
    traj = [sim.state.position[0].copy()]
    if writer is not None:
        writer.add(sim.composite(0, trajectory=np.array(traj), path=path))
    frame_count = 0
    success_radius = 0.75 * env.config.success_distance
    max_steps = int(np.ceil(args.max_seconds / args.time_step))
    info_step: dict = {}
    t_sim = time.perf_counter()
    bar = tqdm(total=round(follower.length, 1), unit="m", desc=f"demo ({motion})", leave=False,
               mininterval=0.5, disable=not progress_enabled(args))
    for _ in range(max_steps):
        st = sim.state
        near = sim.task.distance[0] < success_radius
        if near:
            action = np.zeros(2, np.float32)  # a waypoint under min_waypoint_distance is STOP
        else:
            w = follower.waypoint(st.position[0], float(st.yaw[0]))
            action = np.clip(w / env.config.waypoint_range, -1.0, 1.0).astype(np.float32)
        _, _, terminated, truncated, info_step = env.step(action)
        outcome = sim.last_outcome
        states = outcome.trajectory if outcome.trajectory else [sim.state]
        for s in states:
            traj.append(s.position[0].copy())
            frame_count += 1
            if writer is not None and (motion != "armp" or frame_count % args.every == 0):
                writer.add(sim.composite(0, trajectory=np.array(traj), path=path, state=s))
        bar.n = round(min(follower.progress(sim.state.position[0]), follower.length), 1)
        bar.refresh()
        if terminated or truncated:
            break
    bar.close()
    t_sim = time.perf_counter() - t_sim
    traj = np.array(traj)
    dev = path_distance(traj, path)
    video = sheet = None
    if writer is not None:
        video = writer.close()
        sheet = writer.contact_sheet(n=12, columns=4, width=1600)
    reached = bool(info_step.get("success", False))
    sim_time = info_step.get("motion_frames", 0) / 30.0 if motion == "armp" else env.sim.task.steps[0] * args.time_step
    png = plot_floors(
        nm, sim.floors, out / "topdown.png",
        paths=[(path, "#d62728", f"{planner_name} path"), (traj, "#1f77b4", f"{motion} trajectory")],
        points=[(start, "go", "start"), (goal, "*", goal_name)],
        title=f"{info.get('name', args.scene)}: {motion} {'reached' if reached else 'did not reach'} {goal_name}",
    )
    print(f"scene        {info.get('name', args.scene)}  motion {motion}")
    if fallback:
        print(f"fallback     {fallback}")
    print(f"start        {np.round(start, 3).tolist()} -> {goal_name} {np.round(goal, 3).tolist()}")
    print(f"plan         {planner_name}: {follower.length:.2f} m (geodesic {geodesic:.2f} m), "
          f"{plan.iterations} samples, seed {args.seed}, in {t_plan:.2f} s")
    print(f"result       {'REACHED' if reached else 'NOT reached'}: distance to goal {info_step.get('distance_to_goal', float('nan')):.2f} m, "
          f"floor {info_step.get('floor', '?')}, SPL {info_step.get('spl', 0.0):.3f}")
    print(f"motion       {sim_time:.1f} s simulated, walked {info_step.get('path_length', 0.0):.2f} m, "
          f"{info_step.get('motion_frames', 0)} motion frames, {env.sim.task.steps[0]} env steps, "
          f"{info_step.get('collisions', 0)} collisions")
    print(f"deviation    max {dev.max():.3f} m, mean {dev.mean():.3f} m from the path")
    guards = {k[len('guard_'):]: v for k, v in info_step.items() if k.startswith("guard_")}
    if guards:
        print(f"guard        {guards}")
    for label, p in (("video", video), ("sheet", sheet), ("topdown", png)):
        if p is not None:
            print(f"wrote        {p}" if label != "video" else f"wrote        {p} ({len(writer.frames)} frames)")
    print(f"wall time    {time.perf_counter() - t0:.1f} s (episode {t_sim:.1f} s)")
    env.close()
    return 0 if reached else 1
