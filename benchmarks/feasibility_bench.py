"""Physical feasibility of the three kinds of motion the project knows.

    python benchmarks/feasibility_bench.py --library PATH [--episodes FILE ...] [--motions teleport armp]

* the trajectory-optimization library (must score near perfect: the optimizer's
  dynamics are SRBD at 30 Hz, checked here without its forces);
* the navigation benchmark's motion with each backend (teleport must score badly).

Writes ``benchmarks/results/feasibility.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from armp_nav import feasibility as F
from armp_nav import navbench
from armp_nav.scenes import SCENES_DIR
from armp_nav.sim import episodes as ep
from _machine import write_text  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def library_rows(path: str) -> list[tuple]:
    data = np.load(path, allow_pickle=False)
    meta = json.loads(str(data["meta_json"]))
    by_kind: dict[str, list] = defaultdict(list)
    for k, motion, height in F.library_motions(path):
        by_kind[meta[k].get("kind", "?")].append(F.evaluate(motion, surface_below=height).summary())
    rows = []
    for kind, reps in sorted(by_kind.items()):
        frames = sum(r["frames"] for r in reps)
        w = np.array([r["frames"] for r in reps], float)
        rows.append((f"library: {kind}", len(reps), frames,
                     float(np.average([r["dynamic_feasible_fraction"] for r in reps], weights=w)),
                     float(np.average([r["kinematic_feasible_fraction"] for r in reps], weights=w)),
                     float(np.average([r["feasible_fraction"] for r in reps], weights=w)),
                     max(r["max_slip_cm"] for r in reps), max(r["max_penetration_cm"] for r in reps),
                     float("nan"), float("nan")))
    return rows


def motion_rows(files: list[str], motion: str, limit: int) -> list[tuple]:
    eps = [e for f in files for e in ep.read(f)[:limit]]
    res = navbench.run(eps, navbench.NavBenchConfig(motion=motion), progress=False)
    ok = [r for r in res if "feasible_fraction" in r]
    return [(f"navigation: {motion}", len(ok), int(sum(r["steps"] for r in ok)),
             float(np.mean([r["dynamic_feasible_fraction"] for r in ok])),
             float(np.mean([r["kinematic_feasible_fraction"] for r in ok])),
             float(np.mean([r["feasible_fraction"] for r in ok])),
             max(r["max_slip_cm"] for r in ok), max(r["max_penetration_cm"] for r in ok),
             float(np.mean([r["body_collision_fraction"] for r in ok])),
             max(r["max_body_penetration_cm"] for r in ok))]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--library", default=str(ROOT / "library_build" / "library.npz"))
    ap.add_argument("--episodes", nargs="*", default=[
        str(SCENES_DIR / "episodes" / "two_story_house" / "cross_floor.json.gz"),
        str(SCENES_DIR / "episodes" / "apartment" / "same_floor.json.gz"),
    ])
    ap.add_argument("--motions", nargs="*", default=["teleport"])
    ap.add_argument("--limit", type=int, default=5, help="episodes per file")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "feasibility.md"))
    args = ap.parse_args()
    t0 = time.perf_counter()
    rows = library_rows(args.library) if Path(args.library).exists() else []
    for m in args.motions:
        rows += motion_rows(args.episodes, m, args.limit)
    lines = [
        "# Physical feasibility (`armp_nav.feasibility`)",
        "",
        f"Command: `python benchmarks/feasibility_bench.py --library {args.library} --motions {' '.join(args.motions)}"
        f" --limit {args.limit}`",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; wall {time.perf_counter() - t0:.0f} s.",
        "",
        "Per 30 Hz frame: dynamic = contact forces exist in the friction pyramid (mu 0.6, pushing, <= 400 N) that",
        "produce the base's SRBD acceleration (residual <= 6 N, 1.5 N m); kinematic = leg IK within joint limits.",
        "Navigation rows count the frames in which the base moves (a teleporting robot's moving frames are its jumps);",
        "their dynamic column is over all frames; body collisions: trunk, hips, thighs and calves posed in pybullet against",
        "the scene mesh every 3rd frame (toes excluded), the fraction of those frames deeper than 1 cm and the deepest.",
        "The library's terrains are analytic (no scene mesh), so its body-collision columns are empty.",
        "",
        "| motion | trajectories / episodes | frames (library) / steps (navigation) | dynamic | kinematic | feasible "
        "| max slip cm | max toe penetration cm | body collision frames | max body penetration cm |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    f = lambda v, fmt: "-" if not np.isfinite(v) else format(v, fmt)  # noqa: E731
    for r in rows:
        lines.append(f"| {r[0]} | {r[1]} | {r[2]} | {f(r[3], '.3f')} | {f(r[4], '.3f')} | {r[5]:.3f} | {r[6]:.1f} "
                     f"| {r[7]:.2f} | {f(r[8], '.3f')} | {f(r[9], '.1f')} |")
    write_text(Path(args.out), "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
