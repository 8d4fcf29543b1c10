"""The navmesh queries as they were before the numba kernels (commit 456a977), kept
verbatim as the oracle the tests and ``benchmarks/navmesh_bench.py`` compare against.

Not part of the public API.  :func:`reference` wraps a navmesh's data in the old
:class:`oracles.navmesh_reference.navmesh.NavMesh` class (its queries: ``height_at``,
``is_navigable``, ``snap_point``, ``distance_to_closest_obstacle``, ``try_step*``,
``segments_navigable``, ``distance_to``); :class:`oracles.navmesh_reference.raycast.SurfaceHeights`
is the old ray query.  :func:`probe_points` / :func:`probe_ends` make the awkward
inputs (walls, stairs, between layers, off the grid, cell borders) and
:func:`compare` checks every query against the old code and brute force.
"""

from __future__ import annotations

import math

import numpy as np


def reference(nm):
    """The old-implementation twin of the navmesh ``nm`` (same grid, spans, islands, settings)."""
    from oracles.navmesh_reference.navmesh import NavMesh

    return NavMesh(nm.grid, nm._spans, nm._island, nm.settings, nm.source)


def _grid_line(o: float, cs: float, v: np.ndarray) -> np.ndarray:
    """The cell border nearest each coordinate, as the grid computes borders (o + k * cs)."""
    return o + np.round((v - o) / cs) * cs


def probe_points(nm, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) query points, an equal share of each: on the surface; near and on the
    boundary (walls, drops); on and beside stair / ramp cells (a rise to a neighbour);
    between layers and at exactly the 0.5 m locate tolerance; off the grid; on cell
    borders and corners; anywhere in the bounding box at any height."""
    from navmesh.heightfield import boundary_edges

    s, g = nm._spans, nm.grid
    cs = g.cell_size
    ox, oy = g.origin
    k = max(1, n // 7)
    centers = nm.cell_centers()
    out = [nm.sample_points(k, rng)]
    # near walls: along boundary edges, pushed off either side by up to 0.4 m (and exactly on them)
    es, ea, eb = boundary_edges(s, g)
    if len(es):
        i = rng.integers(0, len(es), k)
        t = rng.random(k)
        p = ea[i] + t[:, None] * (eb[i] - ea[i])
        d = eb[i] - ea[i]
        nrm = np.column_stack([-d[:, 1], d[:, 0]]) / cs
        off = rng.uniform(-0.4, 0.4, k) * (rng.random(k) < 0.8)
        out.append(np.column_stack([p + off[:, None] * nrm, s.z[es[i]] + rng.normal(0, 0.05, k)]))
    # stairs and ramps: cells with a rise to a linked neighbour, and the border between them
    nb = np.maximum(s.links, 0)
    rise = ((s.links >= 0) & (np.abs(s.z[nb] - s.z[:, None]) > 1e-6)).any(axis=1)
    st = np.nonzero(rise)[0]
    if len(st):
        i = st[rng.integers(0, len(st), k)]
        p = centers[i] + np.column_stack([(rng.random((k, 2)) - 0.5) * cs, rng.normal(0, 0.1, k)])
        m = rng.random(k) < 0.3
        p[m, 0] = _grid_line(ox, cs, p[m, 0])
        out.append(p)
    # between layers: columns with several spans, and the exact locate tolerance
    multi = np.nonzero(np.diff(s.col_start) >= 2)[0]
    i = rng.integers(0, len(s.col), k)
    p = centers[i] + np.column_stack([(rng.random((k, 2)) - 0.5) * cs * 0.999, np.zeros(k)])
    p[:, 2] += rng.choice([0.5, -0.5, 0.5 + 1e-12, -0.5 - 1e-12, 0.25, 0.75], k)
    if len(multi):
        c = multi[rng.integers(0, len(multi), k // 2)]
        j = s.col_start[c]
        p[: k // 2, :2] = centers[j, :2] + (rng.random((k // 2, 2)) - 0.5) * cs
        p[: k // 2, 2] = 0.5 * (s.z[j] + s.z[j + 1]) + rng.normal(0, 0.05, k // 2)
    out.append(p)
    # off the grid (just beside it, and far)
    lo = np.array([ox, oy])
    hi = lo + cs * np.array([g.nx, g.ny])
    p = rng.uniform(lo - 1.0, hi + 1.0, (k, 2))
    side = rng.integers(0, 4, k)
    p[side == 0, 0] = lo[0] - rng.uniform(0, 3, (side == 0).sum())
    p[side == 1, 0] = hi[0] + rng.uniform(0, 3, (side == 1).sum())
    p[side == 2, 1] = lo[1] - rng.uniform(0, 3, (side == 2).sum())
    p[side == 3, 1] = hi[1] + rng.uniform(0, 3, (side == 3).sum())
    p[:3] = [[lo[0] - 100.0, lo[1]], [hi[0], hi[1]], [lo[0], lo[1]]]  # far off; the grid's far and near corners
    z = s.z[rng.integers(0, len(s.z), k)] if len(s.z) else np.zeros(k)
    out.append(np.column_stack([p, z]))
    # cell borders and corners
    p = nm.sample_points(k, rng)
    m = rng.integers(0, 3, k)
    p[m != 1, 0] = _grid_line(ox, cs, p[m != 1, 0])
    p[m != 0, 1] = _grid_line(oy, cs, p[m != 0, 1])
    out.append(p)
    # anywhere in the bounding box, any height
    (x0, y0, z0), (x1, y1, z1) = nm.bounds
    m = n - sum(len(q) for q in out)
    out.append(rng.uniform([x0 - 0.5, y0 - 0.5, z0 - 0.7], [x1 + 0.5, y1 + 0.5, z1 + 0.7], (max(m, 0), 3)))
    return np.ascontiguousarray(np.concatenate(out)[:n])


def probe_ends(nm, start: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) move targets for ``start``: random directions (a quarter axis-aligned, some
    exact diagonals) of lengths from zero to 3 m, some ending on cell borders."""
    n = len(start)
    cs = nm.grid.cell_size
    L = rng.choice([0.0, 1e-9, 0.5 * cs, cs, 0.25, 0.25, 0.25, 1.0, 3.0], n)
    ang = rng.uniform(0, 2 * np.pi, n)
    m = rng.random(n)
    ang[m < 0.25] = rng.integers(0, 4, (m < 0.25).sum()) * (np.pi / 2)
    ang[(m >= 0.25) & (m < 0.35)] = np.pi / 4 + rng.integers(0, 4, ((m >= 0.25) & (m < 0.35)).sum()) * (np.pi / 2)
    end = start + np.column_stack([L * np.cos(ang), L * np.sin(ang), rng.normal(0, 0.02, n)])
    b = rng.random(n) < 0.15
    end[b, 0] = _grid_line(nm.grid.origin[0], cs, end[b, 0])
    return np.ascontiguousarray(end)


def probe_walk(nm, goal: np.ndarray, rng: np.random.Generator, n: int) -> np.ndarray:
    """(about n, 3) the points of a robot walking toward ``goal`` from random starts
    (5 cm steps along find_path paths with a little noise, some off the navmesh)."""
    out = []
    while sum(len(q) for q in out) < n:
        start = nm.sample_points(1, rng)[0]
        path = nm.find_path(start, goal).points
        if len(path) < 2:
            out.append(start[None])
            continue
        seg = np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1)
        cum = np.r_[0.0, np.cumsum(seg)]
        s = np.arange(0, cum[-1], 0.05)[: n // 4 + 1]
        w = np.column_stack([np.interp(s, cum, path[:, k]) for k in range(3)])
        w[:, :2] += rng.normal(0, 0.01, (len(w), 2))
        out.append(w)
    return np.concatenate(out)[:n]


def brute_snap_distance(nm, p: np.ndarray) -> float:
    """Distance from p (3,) to its nearest navigable point over every cell (the metric
    of ``snap_point`` for a point off the navmesh: the cell square shrunk by 1e-6 of a
    cell at the cell's surface height)."""
    c = nm.cell_centers()
    h = 0.5 * nm.grid.cell_size
    eps = 1e-6 * nm.grid.cell_size
    q = np.clip(p[None, :2], c[:, :2] - h + eps, c[:, :2] + h - eps)
    return float(np.sqrt(((q - p[None, :2]) ** 2).sum(-1) + (c[:, 2] - p[2]) ** 2).min())


def brute_obstacle_distance(nm, p: np.ndarray, max_search_radius: float) -> float:
    """``distance_to_closest_obstacle`` of p (3,) over every boundary edge."""
    _, ea, eb, ez = nm._boundary
    if len(ea) == 0:
        return float(max_search_radius)
    ab = eb - ea
    t = np.clip(((p[None, :2] - ea) * ab).sum(-1) / (ab * ab).sum(-1), 0, 1)
    q = ea + t[:, None] * ab
    d = np.sqrt(((q - p[None, :2]) ** 2).sum(-1))
    d = np.where(np.abs(ez - p[2]) <= nm.settings.agent_height, d, np.inf)
    return float(min(d.min(), max_search_radius))


def _same(a, b) -> np.ndarray:
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype.kind == "f":
        return (a == b) | (np.isnan(a) & np.isnan(b))
    return a == b


def compare(nm, ref, pts: np.ndarray, ends: np.ndarray, goals=(), walk_n: int = 300, seed: int = 0,
            brute: int = 300, stats: dict | None = None) -> list[str]:
    """Every query of ``nm`` against ``ref`` (:func:`reference`) on ``pts`` / ``ends``:
    bit-identical answers, except that ``snap_point`` may differ where it is at least as
    near (checked, with the obstacle distance, against brute force on ``brute`` points)
    and the distance callable follows it there.  Returns the failures (empty when all
    agree); ``stats`` (a dict) gets how many answers differ from the old ones, and why.
    """
    fail: list[str] = []
    stats = {} if stats is None else stats

    def check(name, a, b, where=None):
        ok = _same(a, b)
        if ok.ndim > 1:
            ok = ok.all(axis=1)
        if not ok.all():
            i = np.nonzero(~ok)[0][:3]
            fail.append(f"{name}: {int((~ok).sum())} of {len(ok)} differ, e.g. rows {i.tolist()}: "
                        f"{np.asarray(a)[i].tolist()} vs {np.asarray(b)[i].tolist()}")

    for dz in (0.5, 0.1, 2.0):
        check(f"height_at(max_y_delta={dz})", nm.height_at(pts, dz), ref.height_at(pts, dz))
        check(f"is_navigable(max_y_delta={dz})", nm.is_navigable(pts, dz), ref.is_navigable(pts, dz))
    check("get_island", nm.get_island(pts), ref.get_island(pts))
    for i in range(0, min(len(pts), 40)):  # single (3,) points: the scalar answers
        p = pts[i]
        for name in ("height_at", "is_navigable", "get_island", "distance_to_closest_obstacle"):
            a, b = getattr(nm, name)(p), getattr(ref, name)(p)
            if type(a) is not type(b) or not (a == b or (a != a and b != b)):
                fail.append(f"{name}({p.tolist()}): {a!r} vs {b!r}")
        if not _same(nm.snap_point(p), ref.snap_point(p)).all():
            fail.append(f"snap_point({p.tolist()}): {nm.snap_point(p)} vs {ref.snap_point(p)}")
    # snap: the same, or at least as near
    rng = np.random.default_rng(seed)
    for R in (2.0, 0.3):
        a, sa = nm._snap(pts, R)
        b, sb = ref._snap(pts, R)
        same = _same(a, b).all(axis=1) & (sa == sb)
        da = np.linalg.norm(a - pts, axis=1)
        db = np.linalg.norm(b - pts, axis=1)
        worse = ~same & ~(np.isnan(db) | (da <= db + 1e-12))
        stats[f"snap_point(R={R}): differs (nearer)"] = int((~same).sum())
        gain = np.where(np.isnan(db), np.inf, db - da)[~same]
        if gain.size:
            stats[f"snap_point(R={R}): nearer by (m), min / max"] = (float(gain.min()), float(gain.max()))
        if worse.any():
            i = np.nonzero(worse)[0][:3]
            fail.append(f"snap(R={R}) farther than the old answer at rows {i.tolist()}: {da[i]} vs {db[i]}")
        off = np.nonzero(~nm.is_navigable(pts))[0]
        pick = np.unique(np.concatenate([np.nonzero(~same)[0], rng.choice(off, min(brute, len(off)), replace=False)
                                         if len(off) else np.zeros(0, int)]))
        for i in pick:
            bd = brute_snap_distance(nm, pts[i])
            got = math.sqrt((a[i, 0] - pts[i, 0]) ** 2 + (a[i, 1] - pts[i, 1]) ** 2 + (a[i, 2] - pts[i, 2]) ** 2)
            if sa[i] < 0:
                if bd <= R:
                    fail.append(f"snap(R={R}) found nothing at row {i} where brute force has {bd}")
            elif abs(got - bd) > 1e-12 * max(1.0, bd):
                fail.append(f"snap(R={R}) at row {i}: {got} but brute force {bd}")
    for R in (2.0, 0.5, 5.0):
        a = nm.distance_to_closest_obstacle(pts, R)
        check(f"distance_to_closest_obstacle(R={R})", a, ref.distance_to_closest_obstacle(pts, R))
        for i in rng.choice(len(pts), min(brute, len(pts)), replace=False):
            bd = brute_obstacle_distance(nm, pts[i], R)
            if a[i] != bd:
                fail.append(f"distance_to_closest_obstacle(R={R}) at row {i}: {a[i]} but brute force {bd}")
    for name in ("try_step", "try_step_no_sliding"):
        # the old code stepped batches of up to 64 in plain floats (move_one) and larger
        # ones in numpy (move_along_surface); the two disagree where a point lies (by
        # rounding) just outside its cell with no motion across that edge (move_one: it
        # meets the edge at once; numpy: +-inf or NaN from 0 / 0).  The kernel is
        # move_one for every batch size, so it must match that path everywhere and the
        # numpy path wherever the two old paths agree.
        new = getattr(nm, name)(pts, ends)
        few = np.vstack([getattr(ref, name)(pts[i : i + 50], ends[i : i + 50]) for i in range(0, len(pts), 50)])
        check(f"{name} (batches of 50)", new, few)
        big = getattr(ref, name)(pts, ends)
        agree = _same(big, few).all(axis=1)
        check(f"{name} (batch of {len(pts)}, where the old paths agree)", new[agree], big[agree])
        stats[f"{name}: old batch != old single"] = int((~agree).sum())
        check(f"{name} (one by one)", np.array([getattr(nm, name)(pts[i], ends[i]) for i in range(20)]), few[:20])
    for dz in (0.5, 0.1):
        check(f"segments_navigable(max_y_delta={dz})", nm.segments_navigable(pts, ends, dz),
              ref.segments_navigable(pts, ends, dz))
    for goal in goals:
        f, g = nm.distance_to(goal), ref.distance_to(goal)
        seq = np.concatenate([probe_walk(nm, np.asarray(goal, float), rng, walk_n),
                              pts[rng.choice(len(pts), min(walk_n, len(pts)), replace=False)]])
        # a point off the navmesh that snaps elsewhere now (nearer, see above) has that
        # point's distance; the answer after it may then differ by rounding (the previous
        # answer bounds each query), until the two agree again
        diverged = False
        key = f"distance_to: differs after a nearer snap (of {len(seq)} calls)"
        for p in seq:
            a, b = f(p), g(p)
            if a == b:
                diverged = False
                continue
            sa, sb = nm._snap(p[None], 2.0)[0][0], ref._snap(p[None], 2.0)[0][0]
            if not _same(sa, sb).all():
                if abs(a - nm.geodesic_distance(p, goal)) > 1e-6:
                    fail.append(f"distance_to({np.asarray(goal).tolist()})({p.tolist()}) = {a}, geodesic_distance "
                                f"{nm.geodesic_distance(p, goal)}")
                diverged = True
                stats[key] = stats.get(key, 0) + 1
            elif not (diverged and abs(a - b) <= 1e-9):
                fail.append(f"distance_to({np.asarray(goal).tolist()})({p.tolist()}): {a!r} vs {b!r}")
    return fail
