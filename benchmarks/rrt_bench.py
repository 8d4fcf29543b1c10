"""RRT* quality and speed: cost over the optimum at fixed time budgets.

Part A, navmesh scenes: every shipped scene, every (start, goal) of its sidecar
(two_story_house's ``upper_room`` is the cross-floor query), cost / the navmesh's
``find_path`` geodesic at each budget, several seeds.

Part B, the 2D three-wall map (20 x 12 m, start (0.5, 0.5), goal (19, 10), robot
radius 0.3): our RRT* against OMPL's ``RRTstar`` (``pip install ompl``, the
``bench`` extra) with the same validity test: OMPL's state validity calls
``GridMap2D.is_valid`` and its motion validator is the same exact
segment-vs-inflated-rectangle test written for scalars (checked against the
batched one on 20 000 random segments before any timing).  The optimum is the
visibility-graph shortest path of ``tests/test_rrt_star.py``.

    python benchmarks/rrt_bench.py                       # full run, writes benchmarks/results/rrt.md
    python benchmarks/rrt_bench.py --seeds 2 --budgets 0.1 0.5 --out /tmp/rrt.md   # quick look
"""

from __future__ import annotations


import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from armp_nav.planning import RRTStar, three_wall_map  # noqa: E402
from _machine import machine, write_text  # noqa: E402
from armp_nav.scenes import load_navmesh  # noqa: E402

BUDGETS = (0.1, 0.25, 0.5, 1.0, 2.0)


# ----------------------------------------------------------------- helpers


def _stats(vals):
    v = np.asarray([x for x in vals if np.isfinite(x)], float)
    if len(v) == 0:
        return "–"
    return f"{np.median(v):.3f} [{v.min():.3f}, {v.max():.3f}]"


def _med(vals, fmt="{:.3f}"):
    v = np.asarray([x for x in vals if np.isfinite(x)], float)
    return fmt.format(np.median(v)) if len(v) else "–"


# ----------------------------------------------------------------- part A: navmesh scenes


def bench_scenes(names, budgets, seeds, log):
    rows = []
    for name in names:
        t = time.perf_counter()
        nm, info = load_navmesh(name)
        log(f"{name}: navmesh ready in {time.perf_counter() - t:.1f} s ({nm.navigable_area:.0f} m^2)")
        start = np.asarray(info["start"]["position"], float)
        for gname, goal in info["goals"].items():
            goal = np.asarray(goal, float)
            geo = float(nm.find_path(start, goal).geodesic_distance)
            cross = abs(goal[2] - start[2]) > 1.0
            for b in budgets:
                res = [RRTStar(nm, seed=s).plan(start, goal, time_budget=b) for s in range(seeds)]
                ratios = [r.cost / geo for r in res]
                rows.append(
                    dict(scene=name, goal=gname + (" (cross-floor)" if cross else ""), geo=geo, budget=b,
                         ratio=ratios, succ=sum(r.success for r in res), n=len(res),
                         ttfs=[r.time_to_first_solution for r in res], iters=[r.iterations for r in res],
                         elapsed=[r.elapsed for r in res])
                )
                log(f"  {gname:12s} {b:5.2f} s  ratio {_stats(ratios)}  ok {rows[-1]['succ']}/{seeds}")
    return rows


# ----------------------------------------------------------------- part B: 2D map vs OMPL


def scalar_segment_valid(space):
    """The exact segment test of ``GridMap2D.segments_valid`` for one segment, in plain Python."""
    rects = [tuple(map(float, r)) for r in space.rectangles]
    (lx, ly), (hx, hy) = space.bounds.tolist()
    rad = float(space.radius)

    def pr(px, py, x0, y0, x1, y1):
        dx = max(x0 - px, 0.0, px - x1)
        dy = max(y0 - py, 0.0, py - y1)
        return math.hypot(dx, dy)

    def valid(ax, ay, bx, by):
        if not (lx <= ax <= hx and ly <= ay <= hy and lx <= bx <= hx and ly <= by <= hy):
            return False
        dx, dy = bx - ax, by - ay
        dd = dx * dx + dy * dy
        for x0, y0, x1, y1 in rects:
            # slab clipping: does the segment meet the rectangle?
            t0, t1, hit = 0.0, 1.0, True
            for a, d, lo, hi in ((ax, dx, x0, x1), (ay, dy, y0, y1)):
                if abs(d) < 1e-15:
                    if a < lo or a > hi:
                        hit = False
                        break
                else:
                    ta, tb = (lo - a) / d, (hi - a) / d
                    if ta > tb:
                        ta, tb = tb, ta
                    t0, t1 = max(t0, ta), min(t1, tb)
            if hit and t0 <= t1:
                return False
            m = min(pr(ax, ay, x0, y0, x1, y1), pr(bx, by, x0, y0, x1, y1))
            if m < rad:
                return False
            for cx, cy in ((x0, y0), (x1, y0), (x1, y1), (x0, y1)):
                t = ((cx - ax) * dx + (cy - ay) * dy) / dd if dd > 0 else 0.0
                t = min(max(t, 0.0), 1.0)
                if math.hypot(ax + t * dx - cx, ay + t * dy - cy) < rad:
                    return False
        return True

    return valid


def check_scalar_matches(space, valid, n=20000):
    rng = np.random.default_rng(123)
    a = rng.uniform([0, 0], [20, 12], (n, 2))
    b = a + rng.normal(0, 3, (n, 2))
    ref = space.segments_valid(a, b)
    got = np.array([valid(*a[i], *b[i]) for i in range(n)])
    mism = int((ref != got).sum())
    if mism:
        raise SystemExit(f"scalar segment test disagrees with GridMap2D.segments_valid on {mism} of {n} segments")
    return n


def _finite_cost(c) -> bool:
    v = c.value() if hasattr(c, "value") else float(c)
    return math.isfinite(float(v))


def run_ompl(space, start, goal, budget, valid_seg, informed=False):
    from ompl import base as ob
    from ompl import geometric as og

    sp = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    lo, hi = space.bounds
    for i in range(2):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    sp.setBounds(bounds)
    si = ob.SpaceInformation(sp)
    si.setStateValidityChecker(lambda s: bool(space.is_valid(np.array([[s[0], s[1]]]))[0]))

    first = [math.inf]
    t0 = [0.0]
    box: dict = {}
    calls = [0]

    class ExactMotion(ob.MotionValidator):
        def checkMotion(self, s1, s2, *rest):
            # time to first solution: the bindings take no intermediate-solution callback, so poll
            calls[0] += 1
            if calls[0] % 16 == 0 and not math.isfinite(first[0]) and _finite_cost(box["planner"].bestCost()):
                first[0] = time.perf_counter() - t0[0]
            return valid_seg(s1[0], s1[1], s2[0], s2[1])

    mv = ExactMotion(si)
    si.setMotionValidator(mv)
    si.setup()
    s0, g0 = sp.allocState(), sp.allocState()
    s0[0], s0[1] = float(start[0]), float(start[1])
    g0[0], g0[1] = float(goal[0]), float(goal[1])
    pdef = ob.ProblemDefinition(si)
    box["pdef"] = pdef
    pdef.setStartAndGoalStates(s0, g0)
    pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    planner = og.RRTstar(si)
    box["planner"] = planner
    if informed:
        planner.setInformedSampling(True)
    planner.setProblemDefinition(pdef)
    planner.setup()
    t0[0] = time.perf_counter()
    status = planner.solve(float(budget))
    solve_t = time.perf_counter() - t0[0]
    exact = pdef.hasExactSolution()
    if exact and not math.isfinite(first[0]):
        first[0] = solve_t  # found between the last poll and the end
    if not exact:
        return dict(cost=math.inf, simplified=math.inf, ttfs=math.inf, solve=solve_t, simplify=0.0, status=str(status))
    path = pdef.getSolutionPath()
    cost = path.length()
    t1 = time.perf_counter()
    og.PathSimplifier(si).simplifyMax(path)
    simp_t = time.perf_counter() - t1
    return dict(cost=cost, simplified=path.length(), ttfs=first[0], solve=solve_t, simplify=simp_t, status=str(status))


def bench_map2d(budgets, seeds, use_ompl, log):
    sys.path.insert(0, str(ROOT / "tests"))
    from test_rrt_star import visibility_optimum

    space, start, goal = three_wall_map()
    opt = visibility_optimum(start, goal, space.rectangles, space.radius, space.bounds_xy, per_corner=96)
    log(f"2D map: visibility-graph optimum {opt:.4f} m")
    rows = []
    ompl_note = None
    valid_seg = None
    if use_ompl:
        try:
            import ompl  # noqa: F401
            from ompl import util as ou

            ou.setLogLevel(ou.LOG_WARN)
            ou.RNG.setSeed(1)
            valid_seg = scalar_segment_valid(space)
            ompl_note = f"scalar segment test matched GridMap2D.segments_valid on {check_scalar_matches(space, valid_seg)} random segments"
        except ImportError as exc:
            ompl_note = f"OMPL not importable ({exc}); comparison skipped"
            valid_seg = None
    for b in budgets:
        ours = [RRTStar(space, seed=s).plan(start, goal, time_budget=b) for s in range(seeds)]
        row = dict(budget=b, ours=[r.cost / opt for r in ours], ours_raw=[r.raw_cost / opt for r in ours],
                   ours_ttfs=[r.time_to_first_solution for r in ours], ours_iters=[r.iterations for r in ours],
                   ours_succ=sum(r.success for r in ours))
        if valid_seg is not None:
            for key, informed in (("ompl", False), ("ompl_inf", True)):
                res = [run_ompl(space, start, goal, b, valid_seg, informed) for _ in range(seeds)]
                row[key] = [r["cost"] / opt for r in res]
                row[key + "_simp"] = [r["simplified"] / opt for r in res]
                row[key + "_ttfs"] = [r["ttfs"] for r in res]
                row[key + "_succ"] = sum(np.isfinite(r["cost"]) for r in res)
                row[key + "_simp_t"] = [r["simplify"] for r in res]
        rows.append(row)
        msg = f"  {b:5.2f} s  ours {_stats(row['ours'])}"
        if "ompl" in row:
            msg += f"  ompl {_stats(row['ompl'])} (simplified {_stats(row['ompl_simp'])})"
        log(msg)
    return opt, rows, ompl_note


# ----------------------------------------------------------------- report


def write_report(path, cmd, scene_rows, opt, map_rows, ompl_note, seeds, wall):
    L = []
    L.append("# RRT* benchmark (`benchmarks/rrt_bench.py`)\n")
    L.append(f"Command: `{cmd}`  ")
    L.append(f"Machine: {machine()}  ")
    try:
        import ompl

        L.append(f"OMPL: {getattr(ompl, '__version__', 'installed')} (pip `ompl`)  ")
    except ImportError:
        L.append("OMPL: not installed  ")
    L.append(f"Date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, wall time {wall:.0f} s, {seeds} seeds per cell.\n")
    L.append("Cells: median [min, max] over seeds. `cost` is the returned (smoothed) path; the time budget covers "
             "search and smoothing (the search stops at 90 % of it; a batch in flight finishes, so `elapsed` can pass the "
             "budget by one batch). TTFS: time to first solution, median over the runs that found one. samples: 0 "
             "where the straight segment is free (returned at once). The navmesh's `find_path` (grid + funnel) is "
             "not exactly optimal, so a ratio slightly below 1 is possible.\n")
    if scene_rows:
        L.append("## A. Navmesh scenes: cost / geodesic optimum (`find_path`)\n")
        L.append("| scene | goal | geodesic [m] | budget [s] | cost / geodesic | success | TTFS [s] | samples | elapsed [s] |")
        L.append("|---|---|---:|---:|---|---:|---:|---:|---:|")
        for r in scene_rows:
            L.append(f"| {r['scene']} | {r['goal']} | {r['geo']:.2f} | {r['budget']:g} | {_stats(r['ratio'])} | "
                     f"{r['succ']}/{r['n']} | {_med(r['ttfs'])} | {_med(r['iters'], '{:.0f}')} | {_med(r['elapsed'])} |")
        at05 = [np.median([x for x in r["ratio"] if np.isfinite(x)] or [np.inf]) for r in scene_rows if r["budget"] == 0.5]
        if at05:
            L.append(f"\nGoal (<= 1.05 at 0.5 s): worst median over queries at 0.5 s = {max(at05):.3f}.\n")
    if map_rows:
        L.append(f"## B. 2D three-wall map vs OMPL RRTstar: cost / optimum ({opt:.4f} m)\n")
        if ompl_note:
            L.append(f"{ompl_note}.\n")
        has = "ompl" in map_rows[0]
        hdr = "| budget [s] | ours | ours, before smoothing | ours TTFS [s] | ours samples |"
        sep = "|---:|---|---|---:|---:|"
        if has:
            hdr += " OMPL RRTstar | OMPL + simplifyMax | OMPL TTFS [s] | OMPL informed | OMPL informed + simplifyMax | OMPL inf. TTFS [s] |"
            sep += "---|---|---:|---|---|---:|"
        L.append(hdr)
        L.append(sep)
        for r in map_rows:
            line = (f"| {r['budget']:g} | {_stats(r['ours'])} | {_stats(r['ours_raw'])} | {_med(r['ours_ttfs'])} | "
                    f"{_med(r['ours_iters'], '{:.0f}')} |")
            if has:
                line += (f" {_stats(r['ompl'])} ({r['ompl_succ']}/{seeds}) | {_stats(r['ompl_simp'])} | {_med(r['ompl_ttfs'])} |"
                         f" {_stats(r['ompl_inf'])} ({r['ompl_inf_succ']}/{seeds}) | {_stats(r['ompl_inf_simp'])} |"
                         f" {_med(r['ompl_inf_ttfs'])} |")
            L.append(line)
        if has:
            st = np.concatenate([r["ompl_simp_t"] for r in map_rows])
            L.append(f"\nOMPL's `simplifyMax` runs after its budget (median {np.median(st):.3f} s extra); ours is inside the budget. "
                     "OMPL runs with defaults (k-nearest RRT*, range 0.2 x extent, goal bias 0.05); its validity callbacks are "
                     "Python, one call per state / motion, while ours batches them in numpy. OMPL seeds: `RNG.setSeed(1)` once, "
                     "runs draw consecutive streams.")
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_text(Path(path), "\n".join(L) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--budgets", type=float, nargs="+", default=list(BUDGETS))
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--scenes", nargs="*", default=None, help="shipped scenes (default: all); pass none to skip part A")
    ap.add_argument("--no-ompl", action="store_true")
    ap.add_argument("--no-map", action="store_true", help="skip part B")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "rrt.md"))
    args = ap.parse_args(argv)
    from armp_nav import scenes

    names = scenes.SHIPPED_SCENES if args.scenes is None else args.scenes
    t = time.perf_counter()
    log = lambda m: print(m, flush=True)  # noqa: E731
    scene_rows = bench_scenes(names, args.budgets, args.seeds, log) if names else []
    opt, map_rows, note = (None, [], None)
    if not args.no_map:
        opt, map_rows, note = bench_map2d(args.budgets, args.seeds, not args.no_ompl, log)
    cmd = "python benchmarks/rrt_bench.py" + (" " + " ".join(argv if argv is not None else sys.argv[1:])).rstrip()
    write_report(args.out, cmd.strip(), scene_rows, opt, map_rows, note, args.seeds, time.perf_counter() - t)
    print(f"wrote {args.out}")
    sys.stdout.flush()
    if "ompl" in sys.modules:
        # OMPL's nanobind bindings print reference-leak warnings at interpreter exit; skip that teardown
        os._exit(0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
