"""The real-mesh rows of ``benchmarks/navmesh_bench.py --only paths``: bake time against
Recast's C++ on the same mesh and settings, find_path median / p95 / first query
against the old numpy code (``tests/oracles/navmesh_path``) on the same pairs in the
same process, and one distance field against N path queries.

Recast is built outside the repository (never vendored)::

    git clone https://github.com/recastnavigation/recastnavigation /tmp/recast/src
    # CMakeLists: one executable from benchmarks/recast_bake.cpp + Recast/Source + Detour/Source
    cmake -S /tmp/recast -B /tmp/recast/build -DCMAKE_BUILD_TYPE=Release && make -C /tmp/recast/build
    python benchmarks/navmesh_bench.py --only paths --recast /tmp/recast/build/bake
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

import navmesh
from oracles.navmesh_path import OldPaths

#: the stand-in scan's settings (the project's defaults, the Aliengo's)
SCAN_SETTINGS = navmesh.NavMeshSettings()


def stand_in_scan(seed: int = 0) -> trimesh.Trimesh:
    """A ~470k-triangle two-floor mesh of 24 x 20 m: the shipped two_story_house
    stretched 1.5 x 2 in xy, subdivided to edges <= 0.26 m, every vertex moved by
    4 mm Gaussian noise (a scan is neither flat nor planar).  Used until
    ``armp_nav.scenes.scan.make_scan`` exists; then that one."""
    try:
        from armp_nav.scenes.scan import make_scan  # noqa: PLC0415
    except ImportError:
        make_scan = None
    if make_scan is not None:  # the same scan as the scene-switch benchmark (stairs without noise: see its notes)
        return make_scan(seed, stair_noise=False).mesh
    from armp_nav import scenes

    m = scenes.load("two_story_house").to_geometry()
    v, f = trimesh.remesh.subdivide_to_size(m.vertices * np.array([1.5, 2.0, 1.0]), m.faces, max_edge=0.26)
    v = v + np.random.default_rng(seed).normal(0.0, 0.004, v.shape)
    return trimesh.Trimesh(v, f, process=False)


def _recast(binary: str, obj: Path, s: navmesh.NavMeshSettings, repeats: int) -> dict:
    out = subprocess.run([binary, str(obj), *(f"{x:g}" for x in (
        s.cell_size, s.cell_height, s.agent_height, s.agent_radius, s.agent_max_climb, s.agent_max_slope,
        s.region_min_size)), str(repeats)], capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def _obj_y_up(vertices: np.ndarray, faces: np.ndarray, path: Path) -> Path:
    """Write z-up triangles as a y-up OBJ (Recast's frame): (x, y, z) -> (x, z, -y)."""
    v = np.column_stack([vertices[:, 0], vertices[:, 2], -vertices[:, 1]])
    trimesh.Trimesh(v, faces, process=False).export(path)
    return path


def bench_mesh(name: str, scene, up_axis, s: navmesh.NavMeshSettings, recast: str | None, repeats: int,
               n_pairs: int, n_field: int, rng: np.random.Generator) -> dict:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        nm = navmesh.bake(scene, s, up_axis=up_axis)
        times.append(time.perf_counter() - t)
    row = dict(mesh=name, triangles=len(navmesh.to_triangles(scene, up_axis)[1]), cells=nm.num_cells,
               bake_s=statistics.median(times), load=os.getloadavg()[0])
    if recast:
        with tempfile.TemporaryDirectory() as tmp:
            v, f = navmesh.to_triangles(scene, up_axis)
            rc = _recast(recast, _obj_y_up(v, f, Path(tmp) / "mesh.obj"), s, repeats)
        row.update(recast_s=rc["median_s"], recast_polys=rc["polys"])
    nm.is_navigable(nm.sample_points(8, rng))  # numba's start-up, as in any session, before the first query
    old = OldPaths(nm)
    a, b = nm.sample_points(2, rng, island=0)
    t = time.perf_counter()
    nm.find_path(a, b)
    row["first_s"] = time.perf_counter() - t
    t = time.perf_counter()
    old.find_path(a, b)
    row["first_old_s"] = time.perf_counter() - t
    pairs = nm.sample_points(2 * n_pairs, rng, island=0).reshape(n_pairs, 2, 3)
    new_t, old_t, same = [], [], 0
    for p, q in pairs:  # new and old alternately, the same pairs
        t = time.perf_counter()
        d_new = nm.find_path(p, q).geodesic_distance
        new_t.append(time.perf_counter() - t)
        t = time.perf_counter()
        d_old = old.find_path(p, q)[1]
        old_t.append(time.perf_counter() - t)
        same += (np.isinf(d_new) and np.isinf(d_old)) or abs(d_new - d_old) <= 1e-6 * max(1.0, d_old)
    row.update(median_ms=1e3 * statistics.median(new_t), p95_ms=1e3 * float(np.percentile(new_t, 95)),
               old_median_ms=1e3 * statistics.median(old_t), old_p95_ms=1e3 * float(np.percentile(old_t, 95)),
               same=same, pairs=n_pairs, corners=len(nm._corner_graph.xyz) if nm._corner_graph is not None else -1)
    start = nm.sample_points(1, rng, island=0)[0]
    pts = nm.sample_points(n_field, rng)
    t = time.perf_counter()
    field = nm.geodesic_distances(start, pts)
    row["field_s"] = time.perf_counter() - t
    t = time.perf_counter()
    paths = np.array([nm.geodesic_distance(start, p) for p in pts])
    row["paths_s"] = time.perf_counter() - t
    fin = np.isfinite(paths)
    row["field_n"] = n_field
    agree = (np.isinf(field) & np.isinf(paths)) | (np.abs(field - paths) <= 1e-6 * np.maximum(1.0, paths))
    row["field_differ"] = int((~agree).sum())
    row["field_shorter"] = int((~agree & (field < paths)).sum())
    row["load_after"] = os.getloadavg()[0]
    return row


def table(rows: list[dict], recast: str | None, machine: str, recast_commit: str = "") -> list[str]:
    lines = [
        "## Real meshes: find_path, bake against Recast, distance field",
        "",
        "Command: `python benchmarks/navmesh_bench.py --only paths --recast /tmp/recast/build/bake` (Recast built "
        "from source outside the repository, see `benchmarks/_navmesh_paths.py`; its driver "
        "`benchmarks/recast_bake.cpp` runs RecastDemo's solo-mesh build -- rasterise, filters, compact heightfield, "
        "erode, distance field, watershed regions, contours, polygon mesh, detail mesh, Detour data -- with the "
        "same cell size / height and agent settings: walkableHeight = ceil(height / ch), walkableClimb = "
        "floor(climb / ch), walkableRadius = ceil(radius / cs), minRegionArea = ceil(region_min_size / cs^2) cells, "
        "mergeRegionArea 400, maxEdgeLen 12 / cs, maxError 1.3, 6 verts per polygon, detail 6 cs / 1 ch).  "
        "find_path: random pairs on the main island, new and **old** (the numpy code before the compiled path "
        "kernels, `tests/oracles/navmesh_path`) alternately on the same pairs; first query: the first find_path "
        "after the bake (rectangles, rect index, corner graph, loading the kernels from numba's cache).  Distance "
        "field: `geodesic_distances(start, points)` against one `geodesic_distance` per point (points where the "
        "two differ by more than 1e-6 relative: find_path took Detour's corridor because the corner search's best "
        "came out above its bound, see docs/benchmarks.md).  Wall seconds; the "
        "1-minute load average beside each row (this 2-core machine is shared, so compare within a row).",
        f"Machine: {machine}." + (f"  Recast: recastnavigation commit {recast_commit}, CMake Release." if recast_commit
                                  else ""),
        "",
        "| mesh | triangles | cells | bake s | Recast s | bake / Recast | find_path median ms (old) | p95 ms (old) "
        "| first query s (old) | same length | field: N points | field s | N find_path s | x | field != find_path "
        "| load |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        rc = r.get("recast_s")
        rc_s = "" if rc is None else f"{rc:.3f}"
        ratio = "" if rc is None else f"{r['bake_s'] / rc:.1f}x"
        lines.append(
            f"| {r['mesh']} | {r['triangles']:,} | {r['cells']:,} | {r['bake_s']:.2f} | {rc_s} | {ratio} | "
            f"{r['median_ms']:.2f} ({r['old_median_ms']:.2f}) | {r['p95_ms']:.2f} ({r['old_p95_ms']:.2f}) | "
            f"{r['first_s']:.2f} ({r['first_old_s']:.2f}) | {r['same']}/{r['pairs']} | {r['field_n']:,} | "
            f"{r['field_s']:.3f} | {r['paths_s']:.2f} | {r['paths_s'] / max(r['field_s'], 1e-9):.0f}x | "
            f"{r['field_differ']} ({r['field_shorter']} shorter) | {r['load']:.1f}-{r['load_after']:.1f} |")
    return lines + [""]
