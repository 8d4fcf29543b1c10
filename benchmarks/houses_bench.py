"""House generator benchmark: seconds per generated house (plan + mesh, bake, connectivity
check, episodes, writing), against the issue's limit of 20 s per house (generation + bake)
on the 2-core machine, with the bake of the shipped two_story_house as the reference
measured in the same run, and the load average beside every number.

    python benchmarks/houses_bench.py [--count 6] [--seed 0] [--floors 1-3] [--episodes 20]
                                      [--out benchmarks/results] [--sheet N]

Writes ``houses.md`` to ``--out`` and, with ``--sheet N``, ``houses_contact_sheet.png`` of the
first N houses (top-down per floor).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import navmesh  # noqa: E402
from _machine import machine, write_text  # noqa: E402
from armp_nav.cli.scenes_generate import parse_floors  # noqa: E402
from armp_nav.scenes import build  # noqa: E402
from armp_nav.scenes.procgen import HouseParams, generate  # noqa: E402
from armp_nav.scenes.procgen.files import write_house  # noqa: E402

LIMIT_S = 20.0


def _load() -> str:
    return "/".join(f"{v:.2f}" for v in os.getloadavg())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--count", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--floors", default="1-3")
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    ap.add_argument("--sheet", type=int, default=0, metavar="N", help="contact sheet of the first N houses")
    args = ap.parse_args(argv)
    params = HouseParams(floors=parse_floors(args.floors), episodes=args.episodes)
    out = Path(args.out)
    rows = []
    with tempfile.TemporaryDirectory(prefix="houses_bench_") as tmp:
        ref_scene = build("two_story_house").scene
        navmesh.bake(ref_scene)  # compile / warm the bake once, outside the timings
        load0 = _load()
        t = time.perf_counter()
        navmesh.bake(ref_scene)
        ref = time.perf_counter() - t
        for seed in range(args.seed, args.seed + args.count):
            load = _load()
            t0 = time.perf_counter()
            house = generate(seed, params, cache_dir=False)  # always bake: the bake is what is measured
            t1 = time.perf_counter()
            write_house(house, tmp)
            t2 = time.perf_counter()
            tm = house.timings
            gen_bake = tm["build"] + tm["bake"]
            rows.append((seed, house, gen_bake, t1 - t0, t2 - t1, load))
            print(f"house {seed}: {len(house.info['floors'])} floors, generation + bake {gen_bake:.1f} s, "
                  f"all {t2 - t0:.1f} s, load {load}", file=sys.stderr)
        load1 = _load()
        if args.sheet:
            from armp_nav.scenes.procgen.sheet import contact_sheet

            names = [r[1].name for r in rows[: args.sheet]]
            contact_sheet(tmp, names, out / "houses_contact_sheet.png")
    lines = [
        "# House generator benchmark",
        "",
        f"`python benchmarks/houses_bench.py --count {args.count} --seed {args.seed} --floors {args.floors} "
        f"--episodes {args.episodes}{' --sheet ' + str(args.sheet) if args.sheet else ''}`",
        "",
        f"Machine: {machine()}.  Load average (1/5/15 min) before: {load0}, after: {load1}.",
        f"Reference in the same run: baking the shipped two_story_house takes {ref:.2f} s.",
        f"Limit (issue 14): generation + bake <= {LIMIT_S:.0f} s per house.",
        "",
        "| seed | floors | stairs | attempt | plan + mesh s | bake s | check s | episodes s | generation + bake s "
        "| / limit | / ref bake | all incl. write s | load before |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for seed, h, gb, gen, wr, load in rows:
        tm = h.timings
        kinds = ", ".join(f"{s['kind']} {s['stairwell']}" for s in h.info["features"]["stairs"]) or "-"
        lines.append(f"| {seed} | {len(h.info['floors'])} | {kinds} | {h.attempt} | {tm['build']:.2f} | {tm['bake']:.2f} "
                     f"| {tm['check']:.2f} | {tm['episodes']:.2f} | {gb:.2f} | {gb / LIMIT_S:.2f} | {gb / ref:.1f} "
                     f"| {gen + wr:.2f} | {load} |")
    gbs = [r[2] for r in rows]
    alls = [r[3] + r[4] for r in rows]
    lines += ["", f"Median generation + bake {statistics.median(gbs):.2f} s (max {max(gbs):.2f} s, "
              f"{sum(g <= LIMIT_S for g in gbs)}/{len(gbs)} within the limit); median with the connectivity "
              f"check, episodes and writing {statistics.median(alls):.2f} s.", ""]
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "houses.md", "\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
