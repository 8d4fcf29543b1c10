"""Scene switch benchmark: what loading the next scene costs an environment, with a warm
navmesh cache (the entry is on disk) and a cold one (the bake), on the synthetic house scan
(:mod:`armp_nav.scenes.scan`) at several triangle counts.

    python benchmarks/scene_switch_bench.py [--triangles 50000 500000] [--repeats 3] [--out benchmarks/results]

A switch is what ``PointNavSim`` does per scene before the first reset, minus the ARMP
network (loaded once per process): hash the mesh file and read its navmesh from the cache
(``armp_nav.scenes.load_navmesh``), the storeys, and the scene surface the planner puts the
feet on (``scenes.load_surface``: its triangle index read from the cache; built, it is
``scenes.load`` of the mesh + ``navmesh.raycast.SurfaceHeights``, also timed).  Cold adds
the bake (a fresh cache folder) and builds the surface.  Target:
a warm switch of the 500k-triangle scene in <= 1 s.  Every number is the median of
``--repeats`` runs in this process; the load average is recorded beside it because the
machine is shared.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from _machine import machine, write_text  # noqa: E402
from armp_nav import scenes  # noqa: E402
from armp_nav.scenes import scan  # noqa: E402
from armp_nav.scenes.floors import storeys  # noqa: E402
from navmesh.cache import file_digest  # noqa: E402
from navmesh.raycast import SurfaceHeights  # noqa: E402


def switch(path: Path, cache_dir: Path) -> dict[str, float]:
    """One scene switch; seconds per part."""
    t = {}
    t0 = time.perf_counter()
    file_digest(path)
    t["hash"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    nm, info = scenes.load_navmesh(path, cache_dir=cache_dir)  # hashes again: the real call
    t["navmesh"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    storeys(nm, info)
    t["storeys"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    mesh = scenes.load(path)
    t["mesh"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    surf = SurfaceHeights(mesh)
    z_ref = surf.below(np.array([[scan.START[0], scan.START[1], 1.0]]))  # a first query, as the planner's reset
    t["surface"] = time.perf_counter() - t0
    t["total_uncached_surface"] = t["navmesh"] + t["storeys"] + t["mesh"] + t["surface"]
    t0 = time.perf_counter()
    surf = scenes.load_surface(path, cache_dir=cache_dir)
    z = surf.below(np.array([[scan.START[0], scan.START[1], 1.0]]))
    t["surface_cached"] = time.perf_counter() - t0
    if not np.array_equal(z, z_ref):
        raise SystemExit(f"cached surface answers {z} where the fresh one answers {z_ref}")
    t["total"] = t["navmesh"] + t["storeys"] + t["surface_cached"]
    return t


def _load() -> str:
    return " / ".join(f"{v:.2f}" for v in os.getloadavg())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--triangles", type=int, nargs="+", default=[50_000, 500_000])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory(prefix="scene_switch_") as tmp:
        for n in args.triangles:
            path = scan.write_scan(scan.make_scan(args.seed, n, stair_noise=False), Path(tmp) / f"scan_{n}.ply")
            mb = path.stat().st_size / 1e6
            cold, warm = [], []
            for r in range(args.repeats):
                cache = Path(tmp) / f"cache_{n}_{r}"  # a fresh folder: the bake
                load_c = _load()
                cold.append(switch(path, cache))
                load_w = _load()
                warm.append(switch(path, cache))  # the entry is there now
                print(f"{n} triangles, run {r}: cold {cold[-1]['total_uncached_surface']:.2f} s (load {load_c}), "
                      f"warm {warm[-1]['total']:.3f} s (load {load_w})", flush=True)
            med = {k: statistics.median(x[k] for x in warm) for k in warm[0]}
            medc = {k: statistics.median(x[k] for x in cold) for k in cold[0]}
            rows.append((n, mb, med, medc, _load()))
    lines = [
        "# Scene switch: warm and cold navmesh cache",
        "",
        f"`python benchmarks/scene_switch_bench.py --triangles {' '.join(map(str, args.triangles))} "
        f"--repeats {args.repeats}`",
        "",
        f"Machine: {machine()}.  Scene: `armp_nav.scenes.scan.make_scan({args.seed}, N, stair_noise=False)` "
        "written as binary PLY.  Medians of the repeats, seconds; load average (1 / 5 / 15 min) at the end of "
        "each row's runs.",
        "",
        "| triangles | PLY MB | warm: hash | navmesh from cache | storeys | planner surface from cache "
        "| **warm switch** | (surface built: mesh read + index) | cold: navmesh bake | **cold switch** | load avg |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for n, mb, w, c, load in rows:
        lines.append(f"| {n:,} | {mb:.1f} | {w['hash']:.3f} | {w['navmesh']:.3f} | {w['storeys']:.3f} | "
                     f"{w['surface_cached']:.3f} | **{w['total']:.2f}** | {w['mesh']:.2f} + {w['surface']:.2f} | "
                     f"{c['navmesh']:.1f} | **{c['total_uncached_surface']:.1f}** | {load} |")
    lines += ["", "Target: warm switch of the 500k-triangle scene <= 1 s (issue 13).  Warm switch = navmesh from "
              "cache (`load_navmesh`, which hashes the file) + storeys + planner surface from cache "
              "(`scenes.load_surface`).  The column in brackets is what building the surface costs when it is not "
              "cached (what an env did before `armp_nav.sim.world.scene_surface` took the surface from the cache).  Cold switch = bake + "
              "storeys + that build.  The bake's own speed is issue 17's target.", ""]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "scene_switch.md", "\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
