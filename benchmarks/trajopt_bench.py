"""Motion-library build speed and reliability (SRBD windows, casadi + IPOPT/MUMPS).

Builds the same randomised plan (``--minutes`` of planned motion, ``--seed``) once per
worker count into a fresh temporary cache, then reports

* per gait / terrain: windows, solve success rate (every attempt, retries included),
  solve seconds per second of motion kept;
* the whole build: windows, success rate, motion seconds per wall second (the number
  the 43-minute library needs >= 2.5 of on this 2-core machine), mirrored trajectories.

Solver construction (casadi building and compiling nothing: SX + nlpsol, about 1.5-3 s
per new schedule and process) is part of the wall time, as in a real build.

    OMP_NUM_THREADS=1 python benchmarks/trajopt_bench.py                  # writes benchmarks/results/trajopt.md
    python benchmarks/trajopt_bench.py --minutes 2 --workers 1 --out /tmp/t.md   # quick look
"""

from __future__ import annotations


import argparse
import os
import shlex
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))
os.environ.setdefault("OMP_NUM_THREADS", "1")

from armp_nav.trajopt.library import LibraryConfig, build_library  # noqa: E402
from _machine import machine, write_text  # noqa: E402
from armp_nav.trajopt.srbd import TrajOptConfig  # noqa: E402


def run(minutes: float, seed: int, workers: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "bench.npz")
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        s = build_library(out, LibraryConfig(minutes=minutes, seed=seed, workers=workers), TrajOptConfig(),
                          progress=False)
        s["bench_wall_s"] = time.perf_counter() - t0
        s["load"] = (load0, os.getloadavg()[0])
    return s


def gait_sweep(seed: int, windows: int = 5) -> list[str]:
    """Every periodic gait on flat ground (the plan may not draw them all): one trajectory of
    ``windows`` 2 s windows with commands drawn from the gait's range, solved serially."""
    import numpy as np

    from armp_nav.trajopt import library as L
    from armp_nav.trajopt.terrain import make_terrain

    rng = np.random.default_rng(seed)
    rows = ["| gait (flat) | Hz | windows | success | solve s per motion s | mean iterations |",
            "|---|---:|---:|---:|---:|---:|"]
    for gait, ((vx, vy, wz), fr) in L._GAIT_RANGES.items():
        freq = max(1.0, round(float(rng.uniform(*fr)) * 2.0)) / 2.0
        wins = tuple(L.WindowSpec(gait, freq, (float(rng.uniform(-0.3 * vx, vx)), float(rng.uniform(-vy, vy)),
                                               float(rng.uniform(-wz, wz))), 2.0) for _ in range(windows))
        r = L.build_trajectory(L.TrajectorySpec(0, "locomotion", seed, make_terrain("flat"), wins), TrajOptConfig())
        recs = r["stats"]["windows"]
        ok = sum(w["status"] == "Solve_Succeeded" for w in recs)
        motion = r["meta"]["frames"] * TrajOptConfig().dt
        per = r["stats"]["solve_time"] / motion if motion else float("inf")
        rows.append(f"| {gait} | {freq:.1f} | {len(recs)} | {100 * ok / len(recs):.0f}% | {per:.3f} | "
                    f"{np.mean([w['iters'] for w in recs]):.0f} |")
    return rows


def case_table(s: dict) -> list[str]:
    rows = ["| gait / terrain | windows | attempts | success | solve s per motion s |", "|---|---:|---:|---:|---:|"]
    for name, c in sorted(s["by_case"].items()):
        ok = 1.0 - c["failed"] / max(c["attempts"], 1)
        per = c["solve_s"] / c["motion_s"] if c["motion_s"] else float("inf")
        rows.append(f"| {name} | {c['windows']} | {c['attempts']} | {100 * ok:.1f}% | {per:.3f} |")
    return rows


def totals(s: dict) -> tuple[int, int, float, float]:
    att = sum(c["attempts"] for c in s["by_case"].values())
    failed = sum(c["failed"] for c in s["by_case"].values())
    solved_motion = sum(c["motion_s"] for c in s["by_case"].values())
    return att, failed, solved_motion, solved_motion / s["bench_wall_s"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0, help="planned minutes of motion per build")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "trajopt.md"))
    ap.add_argument("--note", default="", help="free text for the results file (what else ran, ...)")
    a = ap.parse_args()
    runs = {}
    for w in a.workers:
        print(f"building {a.minutes} min, seed {a.seed}, {w} worker(s) ...", flush=True)
        runs[w] = run(a.minutes, a.seed, w)
        att, failed, mot, rate = totals(runs[w])
        print(f"  wall {runs[w]['bench_wall_s']:.1f} s, motion {mot:.0f} s, {rate:.2f} motion-s/wall-s, "
              f"{att - failed}/{att} solves ok", flush=True)
    cmd = "OMP_NUM_THREADS=1 python benchmarks/trajopt_bench.py " + shlex.join(
        x for i, x in enumerate(sys.argv[1:]) if x != "--note" and (i == 0 or sys.argv[i] != "--note"))
    lines = ["# Trajectory optimization benchmark", "",
             f"Command: `{cmd.strip()}`  ", f"Machine: {machine()}  ",
             f"Date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}", "",
             f"Plan: `LibraryConfig(minutes={a.minutes}, seed={a.seed})` (task mix, trajectory lengths and "
             "commands as the real build), default `TrajOptConfig`, fresh cache per run, mirroring on. "
             "Motion counts solved (not mirrored) seconds; a failed attempt is retried once, cold, with the "
             "command halfway from the previous window's. The machine is shared: the 1-minute load average before and after each run "
             "(our own workers included) says how busy it was; above ~1 before a run, other work "
             "was taking CPU from it.", "",
             "## Library throughput", "",
             "| workers | wall s | motion s | motion s per wall s | solves ok | success | trajectories (+mirrored) "
             "| load avg before / after |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for w, s in runs.items():
        att, failed, mot, rate = totals(s)
        lines.append(f"| {w} | {s['bench_wall_s']:.1f} | {mot:.0f} | **{rate:.2f}** | {att - failed}/{att} | "
                     f"{100 * (1 - failed / max(att, 1)):.1f}% | {s['n_traj'] - s['n_mirrored']} "
                     f"(+{s['n_mirrored']}, {s['mirror_dropped']} mirror(s) dropped) | "
                     f"{s['load'][0]:.2f} / {s['load'][1]:.2f} |")
    for w, s in runs.items():
        lines += ["", f"## Per gait and terrain ({w} worker{'s' if w > 1 else ''})", ""] + case_table(s)
    print("gait sweep ...", flush=True)
    lines += ["", "## Every gait on flat ground (serial, 1 process)", ""] + gait_sweep(a.seed)
    if a.note:
        lines += ["", "## Notes", "", a.note]
    lines += ["", "Target (issue #3): >= 95 % of solves succeed; >= 2.5 motion-s per wall-s on 2 workers.", ""]
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    write_text(Path(a.out), "\n".join(lines))
    print(a.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
