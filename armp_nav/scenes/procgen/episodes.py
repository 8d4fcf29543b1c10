"""PointNav episodes of a generated house, stratified by floors crossed and geodesic distance.

Strata: same-floor episodes in three geodesic bins (:data:`SAME_FLOOR_BINS`), and for each
number of floors crossed ``c >= 1`` two bins (:data:`CROSS_FLOOR_BINS`); the episodes are
dealt round-robin over the strata (half cross-floor in a house with stairs).  Each episode is
drawn by habitat-lab's rules as :func:`armp_nav.sim.episodes.generate` applies them (goal
island radius, finite geodesic within the bin, the geodesic / euclidean ratio test), with
the stratum's floors crossed (:func:`armp_nav.scenes.floors.floor_of` of start and goal),
the island and the euclidean bound checked before any geodesic query (``generate`` asked
one episode at a time spent ~45 s a house on rejected geodesics).  A stratum the house cannot
fill (e.g. no long same-floor paths in a small house) is reported with its shortfall in the
sidecar; the missing episodes are drawn from the strata that can.
"""

from __future__ import annotations

import numpy as np

from armp_nav.scenes.floors import floor_of
from armp_nav.sim import episodes as ep

SAME_FLOOR_BINS = ((1.0, 4.0), (4.0, 8.0), (8.0, 40.0))
#: a stratum crossing ``c`` floors: geodesic in [3c, 16c) or [16c, 100) m
CROSS_FLOOR_BINS = ((3.0, 16.0), (16.0, 100.0))
#: goals drawn per wanted episode before a stratum is given up
GOALS_PER_EPISODE = 40
#: geodesic queries spent per wanted episode before a stratum is given up
GEODESICS_PER_EPISODE = 8
#: starts drawn per goal (habitat-lab's ``number_retries_per_target``)
RETRIES = 10
#: habitat-lab's geodesic / euclidean ratio below which an episode is kept only by chance
MIN_RATIO = 1.1
#: a start or goal stands on its floor (or a platform, ramp or obstacle on it): this high above it at most (m)
ON_FLOOR = 0.55


def strata(n_floors: int) -> list[dict]:
    """The strata of a house of ``n_floors`` floors, cross-floor and same-floor interleaved."""
    same = [{"floors_crossed": 0, "split": "same_floor", "geodesic": list(b)} for b in SAME_FLOOR_BINS]
    cross = [{"floors_crossed": c, "split": "cross_floor", "geodesic": [b[0] * c, b[1] if b[1] >= 100 else b[1] * c]}
             for c in range(1, n_floors) for b in CROSS_FLOOR_BINS]
    mixed = []
    for i in range(max(len(same), len(cross))):
        if i < len(cross):
            mixed.append(cross[i])
        if i < len(same):
            mixed.append(same[i])
    return mixed


def _ratio_rate(ratio: float) -> float:
    return 20.0 * (ratio - 0.98) ** 2  # habitat-lab's, as armp_nav.sim.episodes


def _sample(nm, rng: np.random.Generator, s: dict, heights, scene_id: str, eid: int, goals: int, budget: list):
    """One episode of stratum ``s`` by habitat-lab's rules (goal island radius, finite geodesic
    in the bin, the ratio test), the floors crossed and the cheap bounds checked before any
    geodesic; None when ``goals`` goals give none or the stratum's geodesic ``budget`` ([queries
    left]) runs out."""
    near, far = s["geodesic"]
    h = np.asarray(heights, float)
    for _ in range(goals):
        goal = nm.get_random_navigable_point(rng)
        starts = nm.sample_points(RETRIES, rng)
        gf = floor_of(float(goal[2]), heights)
        if not 0.0 - 0.01 <= goal[2] - h[gf] <= ON_FLOOR or nm.island_radius(goal) < ep.ISLAND_RADIUS_LIMIT:
            continue
        g_isl = int(nm.get_island(goal))
        isl = np.asarray(nm.get_island(starts))
        for i, p in enumerate(starts):
            sf = floor_of(float(p[2]), heights)
            if abs(sf - gf) != s["floors_crossed"] or not -0.01 <= p[2] - h[sf] <= ON_FLOOR or isl[i] != g_isl:
                continue
            e = float(np.linalg.norm(p - goal))
            if e > far or (s["floors_crossed"] == 0) != (abs(p[2] - goal[2]) <= ep.SAME_FLOOR_DZ):
                continue
            if budget[0] <= 0:
                return None
            budget[0] -= 1
            d = float(nm.geodesic_distance(p, goal))
            if not np.isfinite(d) or not near <= d <= far:
                continue
            ratio = d / max(e, 1e-9)
            if ratio < MIN_RATIO and rng.random() > _ratio_rate(ratio):
                continue
            yaw = float(rng.uniform(-np.pi, np.pi))
            return ep.Episode(str(eid), scene_id, tuple(map(float, p)), yaw, tuple(map(float, goal)), d, e,
                              s["split"])
    return None


def make_episodes(nm, info: dict, rng: np.random.Generator, n: int, scene_id: str) -> tuple[list, list]:
    """``n`` episodes (module docstring) and the strata summary for the sidecar."""
    heights = [f["height"] for f in info["floors"]]
    ss = strata(len(heights))
    want = [0] * len(ss)
    for i in range(n):
        want[i % len(ss)] += 1
    got = [0] * len(ss)
    out: list = []
    budgets = [[GEODESICS_PER_EPISODE * max(w, 1)] for w in want]
    for i, s in enumerate(ss):
        while got[i] < want[i]:
            e = _sample(nm, rng, s, heights, scene_id, len(out), GOALS_PER_EPISODE, budgets[i])
            if e is None:
                break
            got[i] += 1
            out.append(e)
    for i, s in enumerate(ss):  # the shortfall, from the strata that can
        while len(out) < n and got[i] >= want[i]:
            e = _sample(nm, rng, s, heights, scene_id, len(out), GOALS_PER_EPISODE, budgets[i])
            if e is None:
                break
            got[i] += 1
            out.append(e)
    summary = [s | {"wanted": want[i], "episodes": got[i]} for i, s in enumerate(ss)]
    return out, summary


__all__ = ["make_episodes", "strata", "SAME_FLOOR_BINS", "CROSS_FLOOR_BINS"]
