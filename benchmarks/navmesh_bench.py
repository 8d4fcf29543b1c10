"""Navmesh benchmark: bake time, size and query throughput per scene (shipped and peer).

    python benchmarks/navmesh_bench.py [--out benchmarks/results] [--repeats 3]

Writes ``navmesh.md`` (the table) and one top-down PNG per scene (``navmesh_<scene>.png``)
to the output folder.  Targets on the 2-core machine: bake two_story_house at 5 cm
cells in <= 2 s; >= 200,000 try_step/s batched; find_path median <= 2 ms.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

import navmesh
from armp_nav import scenes
from armp_nav.topdown import floors_of, plot_floors, plot_heights

ROOT = Path(__file__).resolve().parents[1]
PEER = ROOT / "tests" / "data" / "peer"

#: peer meshes and the settings they are baked with (their own agents, see tests/data/peer/README.md);
#: nav_test's stairs rise 1.3-1.45 units, so its climb is 1.5 where Recast's demo uses 0.9
PEER_SCENES = {
    "recast nav_test.obj": (
        PEER / "nav_test.obj",
        "y",
        navmesh.NavMeshSettings(agent_radius=0.6, agent_height=2.0, agent_max_climb=1.5, agent_max_slope=45,
                                cell_size=0.3, cell_height=0.2, region_min_size=4.0),
    ),
    "three-pathfinding level.glb": (
        PEER / "level.glb",
        None,
        navmesh.NavMeshSettings(agent_radius=0.12, agent_height=0.4, agent_max_climb=0.3, agent_max_slope=45,
                                cell_size=0.06, cell_height=0.04, region_min_size=0.16),
    ),
}


def bench_scene(name, mesh, settings, up_axis, repeats, rng, out_dir, info=None):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        nm = navmesh.bake(mesh, settings, up_axis=up_axis)
        times.append(time.perf_counter() - t)
    n = 100_000
    pts = nm.sample_points(n, rng)
    t = time.perf_counter()
    nm.is_navigable(pts)
    nav_rate = n / (time.perf_counter() - t)
    step = 0.25 * settings.cell_size / 0.05  # Habitat's 0.25 m forward step, scaled to the scene's cell size
    ang = rng.uniform(0, 2 * np.pi, n)
    ends = pts + np.column_stack([step * np.cos(ang), step * np.sin(ang), np.zeros(n)])
    t = time.perf_counter()
    nm.try_step(pts, ends)
    step_rate = n / (time.perf_counter() - t)
    t = time.perf_counter()
    nm.find_path(*nm.sample_points(2, rng, island=0))  # first call builds the corridor index
    index_s = time.perf_counter() - t
    pairs = nm.sample_points(400, rng, island=0).reshape(200, 2, 3)
    pt = []
    found = 0
    for a, b in pairs:
        t = time.perf_counter()
        p = nm.find_path(a, b)
        pt.append(time.perf_counter() - t)
        found += p.found
    img = out_dir / f"navmesh_{name.split()[-1].replace('.', '_')}.png"
    if info and info.get("start") and info.get("goals"):
        a = np.asarray(info["start"]["position"], float)
        b = np.asarray(next(iter(info["goals"].values())), float)
    else:  # peer meshes: from the main island's lowest to its highest cell
        main = nm.cell_centers()[nm.cell_islands() == 0]
        a, b = main[np.argmin(main[:, 2])], main[np.argmax(main[:, 2])]
    path = nm.find_path(a, b)
    title = f"{name}: {nm.navigable_area:.0f} m^2, {nm.num_islands} islands, path {path.geodesic_distance:.2f}"
    marks = dict(paths=[(path.points, "#d62728", "find_path")], points=[(a, "go", "start"), (b, "*", "goal")], title=title)
    if info:
        plot_floors(nm, floors_of(nm, info), img, **marks)
    else:
        plot_heights(nm, img, **marks)
    return {
        "scene": name,
        "cell": settings.cell_size,
        "bake_s": statistics.median(times),
        "area": nm.navigable_area,
        "cells": nm.num_cells,
        "triangles": len(nm.mesh.faces),
        "islands": nm.num_islands,
        "nav_rate": nav_rate,
        "step_rate": step_rate,
        "index_s": index_s,
        "path_ms_median": 1000 * statistics.median(pt),
        "path_ms_p95": 1000 * float(np.percentile(pt, 95)),
        "found": found,
        "png": img.name,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    rows = []
    for name in scenes.SHIPPED_SCENES:
        rows.append(bench_scene(name, scenes.load(name), navmesh.NavMeshSettings(), None, args.repeats, rng, out,
                                scenes.load_info(name)))
        print(rows[-1])
    for name, (path, up, s) in PEER_SCENES.items():
        rows.append(bench_scene(name, path, s, up, args.repeats, rng, out))
        print(rows[-1])
    lines = [
        "# navmesh benchmark",
        "",
        f"Command: `python benchmarks/navmesh_bench.py` (median of {args.repeats} bakes; 100,000 batched "
        "queries; find_path over 200 random pairs on the main island after the first call built the path index: rectangles, portals, the corner visibility graph).",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}.",
        "Targets: bake two_story_house at 5 cm in <= 2 s; >= 200,000 try_step/s; find_path median <= 2 ms.",
        "",
        "| scene | cell m | bake s | navigable m^2 | cells | triangles | islands | is_navigable /s | try_step /s | path index s (first find_path) | find_path median ms | p95 ms | found |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['scene']} | {r['cell']:.2f} | {r['bake_s']:.2f} | {r['area']:.1f} | {r['cells']} | {r['triangles']} | "
            f"{r['islands']} | {r['nav_rate']:,.0f} | {r['step_rate']:,.0f} | {r['index_s']:.2f} | "
            f"{r['path_ms_median']:.2f} | {r['path_ms_p95']:.2f} | {r['found']}/200 |"
        )
    lines += ["", "try_step moves 0.25 m per query (scaled by cell size for the peer meshes) in random directions.",
              "Islands beyond the first are furniture tops and pockets (shipped scenes) or separate buildings (peer).", ""]
    lines += [f"![{r['scene']}]({r['png']})" for r in rows]
    (out / "navmesh.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
