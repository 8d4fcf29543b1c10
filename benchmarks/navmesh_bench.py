"""Navmesh benchmark: bake time, size and query throughput per scene (shipped and peer),
and the per-call cost of the point queries, old (pure numpy / Python, kept in
``tests/oracles/navmesh_reference``) against new (numba kernels), in one process.

    python benchmarks/navmesh_bench.py [--out benchmarks/results] [--repeats 3] [--only bake|queries|paths]
        [--no-images] [--recast /tmp/recast/build/bake]

``--only paths`` runs the real-mesh rows (``benchmarks/_navmesh_paths.py``: Recast's
test mesh, its three-pathfinding copy and a 470k-triangle two-floor scan; bake
against Recast's C++, find_path against the old code, one distance field against N
path queries) and replaces that section of ``navmesh.md``.

Writes ``navmesh.md`` (the tables) and one top-down PNG per scene (``navmesh_<scene>.png``)
to the output folder.  Targets on the 2-core machine: bake two_story_house at 5 cm
cells in <= 2 s; >= 200,000 try_step/s batched; find_path median <= 2 ms.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "tests"))  # the old implementation, kept as the tests' oracle

import navmesh  # noqa: E402
from _machine import machine, write_text  # noqa: E402
from armp_nav import scenes  # noqa: E402
from armp_nav.topdown import floors_of, plot_floors, plot_heights  # noqa: E402
from oracles.navmesh_reference import probe_walk, reference  # noqa: E402
from oracles.navmesh_reference.raycast import SurfaceHeights as OldSurfaceHeights  # noqa: E402
from navmesh.raycast import SurfaceHeights  # noqa: E402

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


def bench_scene(name, mesh, settings, up_axis, repeats, rng, out_dir, info=None, images=True):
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
    if not images:
        pass
    elif info:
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


# ----------------------------------------------------------------------------- per-call cost of the queries

QUERY_SIZES = (1, 24, 256)


def _per_call_us(fn, args, budget: float = 0.04, repeats: int = 5) -> float:
    """Best of ``repeats`` runs of about ``budget`` s each: microseconds per call."""
    fn(*args)
    t = time.perf_counter()
    fn(*args)
    one = max(time.perf_counter() - t, 1e-7)
    k = max(1, int(budget / one))
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(k):
            fn(*args)
        best = min(best, (time.perf_counter() - t) / k)
    return 1e6 * best


def _off_mesh_near(nm, n, rng):
    """Points off the navmesh within 0.05-0.5 m of its boundary (what snap_point is for)."""
    from navmesh.heightfield import boundary_edges

    es, ea, eb = boundary_edges(nm._spans, nm.grid)
    out = np.zeros((0, 3))
    for _ in range(100):
        if len(out) >= n:
            break
        i = rng.integers(0, len(es), 4 * n)
        d = eb[i] - ea[i]
        nrm = np.column_stack([d[:, 1], -d[:, 0]]) / nm.grid.cell_size  # away from the edge's cell
        p = ea[i] + rng.random(4 * n)[:, None] * d + rng.uniform(0.05, 0.5, 4 * n)[:, None] * nrm
        p = np.column_stack([p, nm._spans.z[es[i]]])
        out = np.vstack([out, p[~nm.is_navigable(p)]])
    return np.ascontiguousarray(out[:n])


def bench_queries(name: str, rng: np.random.Generator) -> list[dict]:
    """Per-call microseconds of each query, old and new, for 1, 24 and 256 points."""
    nm = navmesh.NavMesh.load(scenes.SCENES_DIR / f"{name}.navmesh")
    old = reference(nm)
    surf, surf_old = SurfaceHeights(scenes.load(name)), OldSurfaceHeights(scenes.load(name))
    rows = []
    for n in QUERY_SIZES:
        near = nm.sample_points(n, rng)
        near[:, :2] += rng.normal(0, 0.1, (n, 2))  # around a robot: mostly on, some just off
        ang = rng.uniform(0, 2 * np.pi, n)
        start = nm.sample_points(n, rng)
        end = start + np.column_stack([0.25 * np.cos(ang), 0.25 * np.sin(ang), np.zeros(n)])
        off = _off_mesh_near(nm, n, rng)
        rays = nm.sample_points(n, rng) + [0.0, 0.0, 0.3]
        cases = [
            ("height_at", "height_at", (near,)),
            ("is_navigable", "is_navigable", (near,)),
            ("snap_point (off the navmesh)", "snap_point", (off,)),
            ("distance_to_closest_obstacle", "distance_to_closest_obstacle", (near,)),
            ("try_step (0.25 m)", "try_step", (start, end)),
            ("try_step_no_sliding (0.25 m)", "try_step_no_sliding", (start, end)),
            ("segments_navigable (0.25 m)", "segments_navigable", (start, end)),
        ]
        for label, meth, args in cases:
            rows.append(dict(scene=name, query=label, n=n, old=_per_call_us(getattr(old, meth), args),
                             new=_per_call_us(getattr(nm, meth), args)))
        rows.append(dict(scene=name, query="SurfaceHeights.below (embree -> numba)", n=n,
                         old=_per_call_us(surf_old.below, (rays,)), new=_per_call_us(surf.below, (rays,))))
    # the distance callable: one robot walking toward the goal, 5 cm a call
    info = scenes.load_info(name)
    goal = np.asarray(next(iter(info["goals"].values())), float)
    walk = probe_walk(nm, goal, rng, 400)
    warm = np.asarray(info["start"]["position"], float)  # the navmesh-wide indices (corner graph, walk index) once
    nm.distance_to(warm)
    old.distance_to(warm)
    t = time.perf_counter()
    f_new = nm.distance_to(goal)
    build_new = time.perf_counter() - t
    t = time.perf_counter()
    f_old = old.distance_to(goal)
    build_old = time.perf_counter() - t
    for f in (f_new, f_old):
        f(walk[0])
    per = {}
    for key, f in (("old", f_old), ("new", f_new)):
        best = np.inf
        for _ in range(3):
            t = time.perf_counter()
            for p in walk:
                f(p)
            best = min(best, (time.perf_counter() - t) / len(walk))
        per[key] = 1e6 * best
    rows.append(dict(scene=name, query="distance_to(goal) callable, per step", n=1, **per))
    rows.append(dict(scene=name, query="distance_to(goal): building the callable for a new goal (ms)", n=1,
                     old=1e3 * build_old, new=1e3 * build_new, unit="ms"))
    return rows


_COLD = """
import json, time, numpy as np
t0 = time.perf_counter()
import navmesh
from navmesh.raycast import SurfaceHeights
from armp_nav import scenes
nm = navmesh.NavMesh.load(scenes.SCENES_DIR / "obstacle_corridor.navmesh")
surf = SurfaceHeights(scenes.load("obstacle_corridor"))
p = nm.sample_points(4, np.random.default_rng(0))
t = {}
for name, fn in [("height_at / is_navigable", lambda: (nm.height_at(p), nm.is_navigable(p))),
                 ("snap_point", lambda: nm.snap_point(p + 1.0)),
                 ("distance_to_closest_obstacle", lambda: nm.distance_to_closest_obstacle(p)),
                 ("try_step / try_step_no_sliding", lambda: (nm.try_step(p, p + 0.3), nm.try_step_no_sliding(p, p + 0.3))),
                 ("segments_navigable", lambda: nm.segments_navigable(p, p + 0.3)),
                 ("distance_to callable (and the corridor's corner graph)", lambda: nm.distance_to(p[0])(p[1])),
                 ("SurfaceHeights.below", lambda: surf.below(p))]:
    s = time.perf_counter(); fn(); t[name] = time.perf_counter() - s
print(json.dumps(t))
"""


def cold_compile() -> tuple[dict, dict]:
    """First-call seconds of each query in a fresh process: with an empty numba cache
    (compiling), then again (loading the cache)."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(ROOT))
        runs = [json.loads(subprocess.run([sys.executable, "-c", _COLD], env=env, capture_output=True, text=True,
                                          check=True).stdout.strip().splitlines()[-1]) for _ in range(2)]
    return runs[0], runs[1]


def query_table(rows: list[dict], cold: tuple[dict, dict]) -> list[str]:
    lines = [
        "## Per-call cost of the point queries",
        "",
        "Command: `OMP_NUM_THREADS=1 python benchmarks/navmesh_bench.py --only queries` (or the full run).  "
        "Microseconds per call, best of 5 runs, old and new timed alternately in one process: **old** is the "
        "pure numpy / plain-Python code before the numba kernels (kept verbatim as `tests/oracles/navmesh_reference`; "
        "`SurfaceHeights.below` old is trimesh + embree), **new** the numba kernels (`navmesh._kernels`).  "
        "Points: around a robot (on the navmesh with 10 cm noise, some just off it); snap_point: off the "
        "navmesh 5-50 cm beyond its edge; steps: 0.25 m in random directions from navigable starts; below: "
        "0.3 m above the surface.  The distance callable: one robot walking toward a goal in 5 cm steps "
        "(400 calls).",
        f"Machine: {machine()}.",
        "",
    ]
    for scene in dict.fromkeys(r["scene"] for r in rows):
        lines += [f"### {scene}", "", "| query | " + " | ".join(f"n={n} old | n={n} new | x" for n in QUERY_SIZES) + " |",
                  "|---|" + "---:|---:|---:|" * len(QUERY_SIZES)]
        sub = [r for r in rows if r["scene"] == scene]
        for q in dict.fromkeys(r["query"] for r in sub):
            cells = []
            for n in QUERY_SIZES:
                r = next((r for r in sub if r["query"] == q and r["n"] == n), None)
                if r is None:
                    cells += ["", "", ""]
                else:
                    cells += [f"{r['old']:,.1f}", f"{r['new']:,.1f}", f"{r['old'] / r['new']:,.0f}x"]
            lines.append(f"| {q} | " + " | ".join(cells) + " |")
        lines.append("")
    compiled, loaded = cold
    lines += ["### First call (numba compile)", "",
              "Seconds of the first call of each query in a fresh process (`_COLD` in this script, on "
              "obstacle_corridor, in this order: the first also loads numba's compiler), with an empty numba "
              "cache (compiling the kernels), then with the cache the first run wrote (`cache=True`: "
              "`navmesh/__pycache__`).  `import navmesh` takes about 0.15 s longer than before (numba).", "",
              "| query | compile s | from cache s |", "|---|---:|---:|"]
    for k in compiled:
        lines.append(f"| {k} | {compiled[k]:.2f} | {loaded[k]:.3f} |")
    lines.append(f"| **all** | **{sum(compiled.values()):.2f}** | **{sum(loaded.values()):.3f}** |")
    return lines + [""]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--only", choices=("bake", "queries", "paths"), default=None,
                    help="run one part; the other parts of navmesh.md are kept as they were")
    ap.add_argument("--recast", default=None, help="Recast bake driver (benchmarks/recast_bake.cpp, built)")
    ap.add_argument("--recast-commit", default="", help="the Recast commit the driver was built from (for the table)")
    ap.add_argument("--pairs", type=int, default=300, help="find_path pairs per real mesh (--only paths)")
    ap.add_argument("--field", type=int, default=2000, help="distance-field points per real mesh (--only paths)")
    ap.add_argument("--no-images", action="store_true", help="keep the top-down PNGs as they are")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    md = out / "navmesh.md"
    previous = md.read_text() if md.exists() else ""
    if args.only == "paths":
        write_text(md, _with_section(previous, _paths_section(args)))
        return
    paths_part = _section(previous, _PATHS_TITLE)
    split = "## Per-call cost of the point queries"
    old_bake, _, old_queries = previous.partition(split)
    if args.only != "bake":
        qrows = []
        for name in scenes.SHIPPED_SCENES:
            qrows += bench_queries(name, np.random.default_rng(1))
        query_lines = query_table(qrows, cold_compile())
        print("\n".join(query_lines))
    else:
        query_lines = [split + old_queries] if old_queries else []
    if args.only == "queries":
        write_text(md, (old_bake.rstrip() + "\n\n" if old_bake else "") + "\n".join(query_lines))
        return
    rng = np.random.default_rng(0)
    rows = []
    for name in scenes.SHIPPED_SCENES:
        rows.append(bench_scene(name, scenes.load(name), navmesh.NavMeshSettings(), None, args.repeats, rng, out,
                                scenes.load_info(name), images=not args.no_images))
        print(rows[-1])
    for name, (path, up, s) in PEER_SCENES.items():
        rows.append(bench_scene(name, path, s, up, args.repeats, rng, out, images=not args.no_images))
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
    lines += [""] + ([paths_part, ""] if paths_part else []) + query_lines
    write_text(md, "\n".join(lines) + "\n")
    print("\n".join(lines))


_PATHS_TITLE = "## Real meshes: find_path, bake against Recast, distance field"


def _section(text: str, title: str) -> str:
    """The ``## title`` section of ``text`` (to the next ``## ``), '' when absent."""
    if title not in text:
        return ""
    rest = text.split(title, 1)[1]
    end = rest.find("\n## ")
    return (title + (rest if end < 0 else rest[:end])).rstrip()


def _with_section(text: str, lines: list[str]) -> str:
    """``text`` with its real-mesh section replaced by ``lines`` (inserted before the
    point-query section when it has none)."""
    new = "\n".join(lines).rstrip()
    old = _section(text, _PATHS_TITLE)
    if old:
        return text.replace(old, new)
    split = "## Per-call cost of the point queries"
    if split in text:
        head, _, tail = text.partition(split)
        return head.rstrip() + "\n\n" + new + "\n\n" + split + tail
    return text.rstrip() + "\n\n" + new + "\n"


def _paths_section(args) -> list[str]:
    import _navmesh_paths as P  # noqa: PLC0415

    rng = np.random.default_rng(0)
    rows = []
    for name, (path, up, s) in PEER_SCENES.items():
        rows.append(P.bench_mesh(name, str(path), up, s, args.recast, args.repeats, args.pairs, args.field, rng))
        print(rows[-1], flush=True)
    scan = P.stand_in_scan()
    rows.append(P.bench_mesh("two-floor scan (make_scan(0), 25 x 20 m)", scan, None, P.SCAN_SETTINGS, args.recast, 1,
                             args.pairs, args.field, rng))
    print(rows[-1], flush=True)
    return P.table(rows, args.recast, machine(), args.recast_commit)


if __name__ == "__main__":
    main()
