"""The navigation benchmark over every shipped episode set, ARMP against teleport.

    python benchmarks/nav_bench.py                      # runs both (about 6 min on 2 cores), writes results
    python benchmarks/nav_bench.py --from-json          # re-renders from the last runs' JSON

Each motion runs ``armp-nav benchmark nav --episodes scenes/episodes/*/*.json.gz
--motion M --out benchmarks/results/navbench_M.json`` (the built-in oracle agent,
0.5 s steps, 0.5 m/s waypoints, feasibility measured on every frame), and the two
summaries go side by side to ``benchmarks/results/navbench.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
from pathlib import Path
from _machine import write_text  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
MOTIONS = ("armp", "teleport")
COLUMNS = (  # (summary key, header, format)
    ("episodes", "episodes", "{:.0f}"),
    ("success", "success", "{:.3f}"),
    ("spl", "SPL", "{:.3f}"),
    ("soft_spl", "soft SPL", "{:.3f}"),
    ("time_to_goal_s", "time to goal s", "{:.1f}"),
    ("path_length_ratio", "path / geodesic", "{:.3f}"),
    ("collisions", "collisions / episode", "{:.1f}"),
    ("feasible_fraction", "feasible (moving frames)", "{:.3f}"),
    ("max_slip_cm", "max stance slip cm", "{:.1f}"),
    ("body_collision_fraction", "body collision frames", "{:.3f}"),
    ("guard_events", "guard events / episode", "{:.1f}"),
    ("wall_s", "wall s / episode", "{:.2f}"),
)


def run(motion: str) -> None:
    files = sorted(str(p) for p in (ROOT / "scenes" / "episodes").glob("*/*.json.gz"))
    cmd = [sys.executable, "-m", "armp_nav.cli", "benchmark", "nav", "--episodes", *files, "--motion", motion,
           "--out", str(RESULTS / f"navbench_{motion}.json")]
    subprocess.run(cmd, check=True, cwd=ROOT)


def render() -> str:
    data = {m: json.loads((RESULTS / f"navbench_{m}.json").read_text()) for m in MOTIONS
            if (RESULTS / f"navbench_{m}.json").exists()}
    n = {m: len(d["episodes"]) for m, d in data.items()}
    lines = ["# Navigation benchmark: ARMP motion against teleport", "",
             "`python benchmarks/nav_bench.py` = `armp-nav benchmark nav --episodes scenes/episodes/*/*.json.gz "
             "--motion armp|teleport --out benchmarks/results/navbench_<motion>.json` "
             f"({', '.join(f'{m}: {k} episodes' for m, k in n.items())}); "
             f"{platform.machine()}, {os.cpu_count()} CPUs (shared), Python {platform.python_version()}.", "",
             "The oracle agent (`armp_nav.navbench.oracle_agent`) follows the navmesh's shortest path as waypoints "
             "(0.8 m lookahead, 0.5 m/s, 0.5 s steps, at most 400 steps), so the table measures the motion layer. "
             "Means over episodes; `max stance slip` is the mean of each episode's largest slip; feasible = "
             "friction-pyramid forces exist for the SRBD acceleration and the legs reach, over the frames in which "
             "the base moves; body collision frames = trunk, hips, thighs or calves more than 1 cm inside the scene "
             "(pybullet, every 3rd frame).", ""]
    for split in ("all", "same_floor", "cross_floor"):
        lines += [f"## {split}", "", "| motion | " + " | ".join(h for _, h, _ in COLUMNS) + " |",
                  "|---|" + "---|" * len(COLUMNS)]
        for m, d in data.items():
            row = d["summary"].get(split)
            if row:
                lines.append(f"| {m} | " + " | ".join(f.format(row.get(k, float("nan"))) for k, _, f in COLUMNS) + " |")
        lines.append("")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--from-json", action="store_true", help="only re-render benchmarks/results/navbench.md")
    args = ap.parse_args()
    if not args.from_json:
        for m in MOTIONS:
            run(m)
    text = render()
    write_text((RESULTS / "navbench.md"), text)
    print(text)


if __name__ == "__main__":
    main()
