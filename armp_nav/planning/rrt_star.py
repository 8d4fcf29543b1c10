"""RRT* (Karaman & Frazzoli 2011) with informed sampling, in numpy.

Each iteration of the outer loop expands a *batch* of samples at once: one KD-tree
query finds their nearest nodes and their near sets, one ``segments_valid`` call
checks every (near node, new node) edge for choose-parent and rewiring, and the
costs of the whole tree are refreshed by pointer jumping.  New nodes of a batch
take parents only among nodes that existed before it, and rewiring compares
pre-batch costs with a strict inequality, so no cycle can form.

Deterministic for a seed: every random draw comes from
``numpy.random.default_rng(seed)``, created afresh on each :meth:`RRTStar.plan`.
The budget that keeps it so is ``max_iterations`` (samples): the same seed and
iteration budget give the same path bit for bit on any machine at any speed.  A
``time_budget`` is an optional cap on top (or the only budget); once it stops the
search or the smoothing the result depends on the machine's speed, and
:attr:`PlanResult.time_limited` says so.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from armp_nav.errors import DifferentIslandsError, InvalidConfigError, InvalidPlanningQueryError
from armp_nav.planning.spaces import NavMeshSpace, PlanningSpace

__all__ = ["RRTStarConfig", "PlanResult", "RRTStar", "path_cost"]


@dataclass(frozen=True)
class RRTStarConfig:
    """Tuning of :class:`RRTStar`; defaults live here and nowhere else.

    Attributes
    ----------
    max_step : float or None
        Steering distance eta, metres; ``None``: the space's ``preferred_max_step`` if it
        has one, else ``step_fraction`` of the bounds diagonal.
    step_fraction : float
        Used when ``max_step`` is None.
    gamma_factor : float
        Multiplies the Karaman-Frazzoli lower bound of gamma (> 1 for asymptotic optimality).
    goal_bias : float
        Probability that a sample is the goal itself, in [0, 1).
    batch_size : int or None
        Samples expanded per iteration of the outer loop; ``None``: the space's
        ``preferred_batch_size`` if it has one, else 32 (a navmesh, whose segment
        check costs about the same for one segment as for hundreds, prefers more).
    max_neighbors : int
        Cap on the near set of one sample (the KD-tree query's ``k``).
    parent_candidates : int
        Choose-parent checks only this many cheapest near nodes (plus the nearest);
        rewiring checks every neighbour that could be improved.
    informed : bool
        Sample the prolate hyperspheroid of the best cost once a solution exists.
    smooth : bool
        Shortcut the returned path (greedy vertex shortcuts, then random ones).
    smoothing_rounds : int
        Most random-shortcut rounds, each one batched validity call.
    smoothing_candidates : int
        Random shortcut pairs tried per round.
    smoothing_share : float
        With a ``time_budget``, the search stops at ``(1 - smoothing_share)`` of it
        and smoothing may use the rest (its first, vertex pass always runs).
    default_max_iterations : int
        Sample budget when ``plan`` is given neither budget.
    """

    max_step: float | None = None
    step_fraction: float = 0.15
    gamma_factor: float = 1.5
    goal_bias: float = 0.05
    batch_size: int | None = None
    max_neighbors: int = 48
    parent_candidates: int = 4
    informed: bool = True
    smooth: bool = True
    smoothing_rounds: int = 12
    smoothing_candidates: int = 256
    smoothing_share: float = 0.1
    default_max_iterations: int = 5000

    def __post_init__(self) -> None:
        if self.max_step is not None and not (math.isfinite(self.max_step) and self.max_step > 0):
            raise InvalidConfigError(f"max_step must be > 0 or None, got {self.max_step!r}")
        if not (0 < self.step_fraction <= 1):
            raise InvalidConfigError(f"step_fraction must be in (0, 1], got {self.step_fraction!r}")
        if not (math.isfinite(self.gamma_factor) and self.gamma_factor > 0):
            raise InvalidConfigError(f"gamma_factor must be > 0, got {self.gamma_factor!r}")
        if not (0 <= self.goal_bias < 1):
            raise InvalidConfigError(f"goal_bias must be in [0, 1), got {self.goal_bias!r}")
        if not (0 <= self.smoothing_share < 1):
            raise InvalidConfigError(f"smoothing_share must be in [0, 1), got {self.smoothing_share!r}")
        if self.batch_size is not None and (
            not isinstance(self.batch_size, (int, np.integer)) or isinstance(self.batch_size, bool) or self.batch_size < 1
        ):
            raise InvalidConfigError(f"batch_size must be an int >= 1 or None, got {self.batch_size!r}")
        for name in ("max_neighbors", "parent_candidates", "default_max_iterations", "smoothing_candidates"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < 1:
                raise InvalidConfigError(f"{name} must be an int >= 1, got {v!r}")
        if not isinstance(self.smoothing_rounds, (int, np.integer)) or self.smoothing_rounds < 0:
            raise InvalidConfigError(f"smoothing_rounds must be an int >= 0, got {self.smoothing_rounds!r}")


@dataclass(frozen=True)
class PlanResult:
    """What :meth:`RRTStar.plan` found.

    Attributes
    ----------
    points : (m, dim) float
        The path from start to goal (smoothed when configured); ``(0, dim)`` on failure.
    cost : float
        Length of ``points``; ``inf`` on failure.
    raw_cost : float
        Cost of the tree path before smoothing; ``inf`` on failure.
    success : bool
    iterations : int
        Samples drawn (one RRT* iteration each).
    time_to_first_solution : float
        Seconds from the start of the search; ``inf`` when none was found.
    elapsed : float
        Seconds spent in ``plan`` in total (search and smoothing).
    tree_nodes : (n, dim) float
        Every node of the final tree; node 0 is the start.
    tree_parents : (n,) int
        Parent index of each node; -1 for the root.
    time_limited : bool
        The ``time_budget`` ran out before the iteration budget (search) or before
        smoothing finished: the result depends on the machine's speed.  False means it
        is what the seed and ``max_iterations`` alone give.
    """

    points: np.ndarray
    cost: float
    raw_cost: float
    success: bool
    iterations: int
    time_to_first_solution: float
    elapsed: float
    tree_nodes: np.ndarray = field(repr=False)
    tree_parents: np.ndarray = field(repr=False)
    time_limited: bool = False


def path_cost(points: np.ndarray) -> float:
    """Euclidean length of a polyline ``(m, dim)``; 0 for fewer than two points."""
    p = np.asarray(points, float)
    if len(p) < 2:
        return 0.0
    return float(np.sum(np.sqrt(np.sum(np.diff(p, axis=0) ** 2, axis=1))))


def _unit_ball(n: int, d: int, rng: np.random.Generator) -> np.ndarray:
    x = rng.standard_normal((n, d))
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    return x * rng.random((n, 1)) ** (1.0 / d)


class _Tree:
    """Growable node arrays with a KD-tree over the older nodes and a brute-force tail."""

    def __init__(self, root: np.ndarray, capacity: int = 1024) -> None:
        d = len(root)
        self.nodes = np.empty((capacity, d))
        self.parent = np.empty(capacity, np.int64)
        self.edge = np.empty(capacity)
        self.cost = np.empty(capacity)
        self.nodes[0] = root
        self.parent[0] = 0  # a self-loop marks the root (pointer jumping stops there)
        self.edge[0] = 0.0
        self.cost[0] = 0.0
        self.n = 1
        self.kd: cKDTree | None = None
        self.kd_n = 0

    def add(self, pts: np.ndarray, parent: np.ndarray, edge: np.ndarray) -> np.ndarray:
        m = len(pts)
        if self.n + m > len(self.nodes):
            cap = max(2 * len(self.nodes), self.n + m)
            for name in ("nodes", "parent", "edge", "cost"):
                old = getattr(self, name)
                new = np.empty((cap,) + old.shape[1:], old.dtype)
                new[: self.n] = old[: self.n]
                setattr(self, name, new)
        idx = np.arange(self.n, self.n + m)
        self.nodes[idx] = pts
        self.parent[idx] = parent
        self.edge[idx] = edge
        self.cost[idx] = self.cost[parent] + edge
        self.n += m
        if self.n - self.kd_n > max(256, self.kd_n // 4):
            self.kd = cKDTree(self.nodes[: self.n])
            self.kd_n = self.n
        return idx

    def refresh_costs(self) -> None:
        """cost[i] = sum of edge costs to the root, by pointer jumping (log depth numpy passes)."""
        n = self.n
        acc = self.edge[:n].copy()
        p = self.parent[:n].copy()
        for _ in range(64):
            done = p == p[p]  # parent is the root (self-loop): acc is final
            if done.all():
                break
            acc = np.where(done, acc, acc + acc[p])
            p = np.where(done, p, p[p])
        self.cost[:n] = acc

    def near(self, q: np.ndarray, radius: float, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nearest node of each query and its near set within ``radius``.

        Returns ``nearest (b,)`` and ``idx (b, c)`` / ``dist (b, c)`` with -1 / inf
        where a slot is empty; the nearest node is always in the set.
        """
        b = len(q)
        parts_i, parts_d = [], []
        if self.kd is not None:
            kk = min(k, self.kd_n)
            d, i = self.kd.query(q, k=kk)
            d = np.asarray(d).reshape(b, kk)
            i = np.asarray(i).reshape(b, kk)
            parts_i.append(i)
            parts_d.append(d)
        lo = self.kd_n
        if self.n > lo:
            tail = self.nodes[lo : self.n]
            d = np.sqrt(((q[:, None, :] - tail[None, :, :]) ** 2).sum(-1))
            parts_i.append(np.broadcast_to(np.arange(lo, self.n), d.shape))
            parts_d.append(d)
        idx = np.concatenate(parts_i, axis=1)
        dist = np.concatenate(parts_d, axis=1)
        nearest_col = np.argmin(dist, axis=1)
        nearest = idx[np.arange(b), nearest_col]
        keep = dist <= radius
        keep[np.arange(b), nearest_col] = True
        idx = np.where(keep, idx, -1)
        dist = np.where(keep, dist, np.inf)
        return nearest, idx, dist

    def path_to(self, i: int) -> np.ndarray:
        chain = [i]
        while self.parent[chain[-1]] != chain[-1]:
            chain.append(int(self.parent[chain[-1]]))
        return self.nodes[chain[::-1]].copy()


class RRTStar:
    """Asymptotically optimal sampling-based planner over a :class:`PlanningSpace`.

    Parameters
    ----------
    space
        A :class:`PlanningSpace`, or a navmesh (anything with ``try_step_no_sliding``),
        which is wrapped in :class:`NavMeshSpace`.
    seed : int
        Seed of ``numpy.random.default_rng``; each :meth:`plan` call starts from it.
    config : RRTStarConfig, optional
    **overrides
        Fields of :class:`RRTStarConfig` (``RRTStar(nm, seed=0, batch_size=16)``).
    """

    def __init__(self, space: Any, seed: int = 0, config: RRTStarConfig | None = None, **overrides: Any) -> None:
        if not hasattr(space, "segments_valid") and hasattr(space, "try_step_no_sliding"):
            space = NavMeshSpace(space)
        if not isinstance(space, PlanningSpace):
            raise InvalidConfigError(
                f"space must implement PlanningSpace (or be a navmesh); got {type(space).__name__}"
            )
        if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool):
            raise InvalidConfigError(f"seed must be an int, got {seed!r}")
        cfg = config or RRTStarConfig()
        if overrides:
            import dataclasses

            try:
                cfg = dataclasses.replace(cfg, **overrides)
            except TypeError as exc:
                raise InvalidConfigError(f"unknown RRTStarConfig field in {sorted(overrides)}") from exc
        self.space: PlanningSpace = space
        self.seed = int(seed)
        self.config = cfg
        lo, hi = np.asarray(space.bounds, float)
        self._diag = float(np.linalg.norm(hi - lo))
        self.batch_size = int(cfg.batch_size or getattr(space, "preferred_batch_size", 32))
        step = cfg.max_step if cfg.max_step is not None else getattr(space, "preferred_max_step", None)
        self.max_step = float(step) if step is not None else cfg.step_fraction * self._diag
        d = space.manifold_dim
        zeta = math.pi ** (d / 2) / math.gamma(d / 2 + 1)  # volume of the unit d-ball
        self.gamma = cfg.gamma_factor * (2 * (1 + 1 / d)) ** (1 / d) * (space.measure / zeta) ** (1 / d)

    # ------------------------------------------------------------------ inputs

    def _check_point(self, name: str, p: Any) -> np.ndarray:
        try:
            arr = np.asarray(p, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidPlanningQueryError(f"{name} must be a ({self.space.dim},) array of floats, got {p!r}") from exc
        if arr.shape != (self.space.dim,):
            raise InvalidPlanningQueryError(f"{name} must have shape ({self.space.dim},), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InvalidPlanningQueryError(f"{name} holds NaN or inf: {arr.tolist()}")
        if not bool(self.space.is_valid(arr[None])[0]):
            raise InvalidPlanningQueryError(
                f"{name} {arr.tolist()} is not a valid state (in collision, off the navmesh, or out of bounds)"
            )
        return arr

    @staticmethod
    def _check_budget(time_budget: Any, max_iterations: Any) -> None:
        if time_budget is not None:
            try:
                ok = math.isfinite(float(time_budget)) and float(time_budget) > 0
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise InvalidPlanningQueryError(f"time_budget must be a finite number of seconds > 0, got {time_budget!r}")
        if max_iterations is not None:
            if not isinstance(max_iterations, (int, np.integer)) or isinstance(max_iterations, bool) or max_iterations < 1:
                raise InvalidPlanningQueryError(f"max_iterations must be an int >= 1, got {max_iterations!r}")

    # ------------------------------------------------------------------ sampling

    def _sample(self, n: int, rng: np.random.Generator, start: np.ndarray, goal: np.ndarray, best: float) -> np.ndarray:
        sp = self.space
        if not (self.config.informed and np.isfinite(best)):
            return sp.sample(n, rng)
        cmin = float(np.linalg.norm(goal - start))
        if best <= cmin * (1 + 1e-9):
            return sp.sample(n, rng)
        out: list[np.ndarray] = []
        got = 0
        if sp.ambient:
            d = sp.dim
            centre = (start + goal) / 2
            a1 = (goal - start) / cmin
            # rotation taking e1 to a1 (Householder-free: SVD of the outer product)
            u, _, vt = np.linalg.svd(np.outer(a1, np.eye(d)[0]))
            rot = u @ np.diag([1.0] * (d - 1) + [np.linalg.det(u) * np.linalg.det(vt)]) @ vt
            radii = np.array([best / 2] + [math.sqrt(best**2 - cmin**2) / 2] * (d - 1))
            for _ in range(50):
                if got >= n:
                    break
                x = centre + (_unit_ball(2 * (n - got) + 8, d, rng) * radii) @ rot.T
                x = x[sp.is_valid(x)]
                out.append(x)
                got += len(x)
        else:
            rate = 0.5
            for _ in range(20):
                if got >= n:
                    break
                m = int(min(50 * n, max(n, 1.5 * (n - got) / rate)))
                x = sp.sample(m, rng)
                inside = sp.distance(x, start[None]) + sp.distance(x, goal[None]) <= best
                rate = max(inside.mean(), 0.02) if len(x) else 0.02
                out.append(x[inside])
                got += int(inside.sum())
        if got == 0:
            return sp.sample(n, rng)
        return np.concatenate(out)[:n]

    # ------------------------------------------------------------------ main loop

    def near_radius(self, n: int) -> float:
        """Karaman-Frazzoli ``gamma (log n / n)^(1/d)``, capped by the steering step."""
        d = self.space.manifold_dim
        n = max(n, 2)
        return min(self.gamma * (math.log(n) / n) ** (1 / d), self.max_step)

    def plan(
        self,
        start: Any,
        goal: Any,
        time_budget: float | None = None,
        max_iterations: int | None = None,
    ) -> PlanResult:
        """Plan a path from ``start`` to ``goal`` (each ``(dim,)``, world frame).

        Stops when ``max_iterations`` samples or ``time_budget`` seconds are spent,
        whichever comes first (``config.default_max_iterations`` when neither is given).
        ``max_iterations`` alone is the reproducible budget (same seed, same path on any
        machine); a ``time_budget`` caps the wall time, and the result's
        ``time_limited`` tells whether it cut the search or the smoothing.

        Raises
        ------
        InvalidPlanningQueryError
            A point of the wrong shape, non-finite, or not a valid state; a bad budget.
        DifferentIslandsError
            Start and goal lie on disconnected islands (raised before any search).
        """
        t0 = time.perf_counter()
        cfg = self.config
        sp = self.space
        start = self._check_point("start", start)
        goal = self._check_point("goal", goal)
        self._check_budget(time_budget, max_iterations)
        if not sp.same_component(start, goal):
            raise DifferentIslandsError(
                f"start {start.tolist()} and goal {goal.tolist()} lie on different islands of the free space; no path exists"
            )
        if time_budget is None and max_iterations is None:
            max_iterations = cfg.default_max_iterations
        share = cfg.smoothing_share if cfg.smooth else 0.0
        deadline = t0 + (1 - share) * float(time_budget) if time_budget is not None else math.inf
        smooth_deadline = t0 + float(time_budget) if time_budget is not None else math.inf
        iter_cap = int(max_iterations) if max_iterations is not None else None

        tree = _Tree(start)
        # The straight segment is optimal when it is free: the search has nothing to add.
        if bool(sp.segments_valid(start[None], goal[None])[0]):
            pts = np.stack([start, goal])
            c = path_cost(pts)
            return PlanResult(pts, c, c, True, 0, time.perf_counter() - t0, time.perf_counter() - t0,
                              tree.nodes[:1].copy(), np.array([-1]))

        rng = np.random.default_rng(self.seed)
        goal_nodes = np.zeros(0, np.int64)
        goal_edges = np.zeros(0)
        best = math.inf
        t_first = math.inf
        iterations = 0
        time_limited = False
        while True:
            if iter_cap is not None and iterations >= iter_cap:
                break
            if time.perf_counter() >= deadline:
                time_limited = True
                break
            # small batches while the tree is small (they would all hang off the root), then full ones
            k = min(self.batch_size, max(8, tree.n // 2))
            if iter_cap is not None:
                k = min(k, iter_cap - iterations)
            iterations += k
            n_goal = int((rng.random(k) < cfg.goal_bias).sum())
            x_rand = self._sample(k - n_goal, rng, start, goal, best)
            if n_goal:
                x_rand = np.concatenate([x_rand, np.repeat(goal[None], n_goal, axis=0)])
            if len(x_rand) == 0:
                continue
            r = self.near_radius(tree.n + len(x_rand))
            nearest, _, _ = tree.near(x_rand, 0.0, 1)
            x_near = tree.nodes[nearest]
            d = sp.distance(x_rand, x_near)
            scale = np.minimum(1.0, self.max_step / np.maximum(d, 1e-12))
            x_new = x_near + (x_rand - x_near) * scale[:, None]
            if not sp.ambient and hasattr(sp, "project"):
                moved = scale < 1.0
                if moved.any():
                    x_new[moved] = sp.project(x_new[moved])  # keep steered points on the surface
            ok = sp.is_valid(x_new) & (d > 1e-9)
            if not ok.any():
                continue
            x_new = x_new[ok]
            b = len(x_new)
            _, idx, dist = tree.near(x_new, r, cfg.max_neighbors)
            rows, cols = np.nonzero(idx >= 0)
            nbr = idx[rows, cols]
            edge_d = dist[rows, cols]
            # Lazy checks: only the `parent_candidates` cheapest parents (and the nearest
            # node) of each new point, and only the rewires that could pay off even at the
            # point's lowest possible cost.  Every rewire the full check would make is made.
            through = np.full(idx.shape, np.inf)
            through[rows, cols] = tree.cost[nbr] + edge_d
            rank = np.argsort(np.argsort(through, axis=1, kind="stable"), axis=1, kind="stable")
            pick = rank < cfg.parent_candidates
            pick[np.arange(b), np.argmin(dist, axis=1)] = True
            lower = through.min(axis=1)
            check = pick[rows, cols] | ((lower[rows] + edge_d < tree.cost[nbr] - 1e-12) & (nbr != 0))
            ci = np.nonzero(check)[0]
            # the goal edges of the new points go into the same batched call
            gd_all = sp.distance(x_new, goal[None])
            g_rows = np.nonzero(gd_all <= max(self.max_step, r))[0]
            all_ok = sp.segments_valid(
                np.concatenate([tree.nodes[nbr[ci]], x_new[g_rows]]),
                np.concatenate([x_new[rows[ci]], np.repeat(goal[None], len(g_rows), axis=0)]),
            )
            seg_ok = np.zeros(len(rows), bool)
            seg_ok[ci] = all_ok[: len(ci)]
            goal_ok = all_ok[len(ci) :]
            via = np.full(idx.shape, np.inf)
            via[rows[seg_ok], cols[seg_ok]] = through[rows[seg_ok], cols[seg_ok]]
            best_col = np.argmin(via, axis=1)
            best_via = via[np.arange(b), best_col]
            has_parent = np.isfinite(best_via)
            if not has_parent.any():
                continue
            sel = np.nonzero(has_parent)[0]
            new_idx = tree.add(x_new[sel], idx[sel, best_col[sel]], dist[sel, best_col[sel]])
            # map batch row -> new node id (or -1)
            row_node = np.full(b, -1, np.int64)
            row_node[sel] = new_idx
            new_cost = np.full(b, np.inf)
            new_cost[sel] = best_via[sel]
            # rewire: old neighbour j gets new node i as parent when that is strictly cheaper
            m = seg_ok & has_parent[rows]
            rr, jj, dd = rows[m], nbr[m], edge_d[m]
            cand = new_cost[rr] + dd
            better = (cand < tree.cost[jj] - 1e-12) & (jj != 0)
            if better.any():
                rr, jj, dd, cand = rr[better], jj[better], dd[better], cand[better]
                order = np.lexsort((cand, jj))  # per j, the cheapest new parent first
                jj, rr, dd = jj[order], rr[order], dd[order]
                first = np.ones(len(jj), bool)
                first[1:] = jj[1:] != jj[:-1]
                tree.parent[jj[first]] = row_node[rr[first]]
                tree.edge[jj[first]] = dd[first]
                tree.refresh_costs()
            # goal connections of the new nodes
            g_sel = g_rows[goal_ok & has_parent[g_rows]]
            if len(g_sel):
                goal_nodes = np.concatenate([goal_nodes, row_node[g_sel]])
                goal_edges = np.concatenate([goal_edges, gd_all[g_sel]])
            if len(goal_nodes):
                best = float(np.min(tree.cost[goal_nodes] + goal_edges))
                if not math.isfinite(t_first):
                    t_first = time.perf_counter() - t0

        nodes = tree.nodes[: tree.n].copy()
        parents = tree.parent[: tree.n].copy()
        parents[0] = -1
        if not len(goal_nodes):
            return PlanResult(np.zeros((0, sp.dim)), math.inf, math.inf, False, iterations, math.inf,
                              time.perf_counter() - t0, nodes, parents, time_limited)
        tree.refresh_costs()
        gi = int(np.argmin(tree.cost[goal_nodes] + goal_edges))
        raw = np.concatenate([tree.path_to(int(goal_nodes[gi])), goal[None]])
        pts = raw
        if cfg.smooth:
            pts = self.smooth(raw, rng, smooth_deadline)
            # past the deadline after smoothing: a round may have been skipped for time
            time_limited = time_limited or time.perf_counter() >= smooth_deadline
        return PlanResult(pts, path_cost(pts), path_cost(raw), True, iterations, t_first,
                          time.perf_counter() - t0, nodes, parents, time_limited)

    # ------------------------------------------------------------------ smoothing

    def smooth(self, points: np.ndarray, rng: np.random.Generator, deadline: float = math.inf) -> np.ndarray:
        """Shortcut a valid path; the result is never longer and every segment is re-checked.

        1. Shortest path over the visibility DAG of the path's vertices: every pair
           ``(i, j), i < j`` is checked in one batched call.
        2. Random shortcuts between points anywhere along the path: each round checks
           ``smoothing_candidates`` pairs in one call and applies every non-overlapping
           improving one, best first.  Stops after ``smoothing_rounds``, when a round
           gains (almost) nothing, or at ``deadline`` (``time.perf_counter`` seconds).
        """
        sp = self.space
        cfg = self.config
        p = np.asarray(points, float)
        m = len(p)
        if m > 2:
            if m <= 120:
                ii, jj = np.triu_indices(m, 1)
            else:  # long raw paths: only jumps of up to 120 vertices
                ii, jj = np.nonzero(np.triu(np.ones((m, m), bool), 1) & ~np.triu(np.ones((m, m), bool), 121))
            ok = sp.segments_valid(p[ii], p[jj])
            ok |= jj == ii + 1  # tree edges are valid
            w = sp.distance(p[ii], p[jj])
            dist = np.full(m, np.inf)
            prev = np.zeros(m, np.int64)
            dist[0] = 0.0
            for j in range(1, m):  # DAG shortest path: m small numpy reductions
                sel = (jj == j) & ok
                c = dist[ii[sel]] + w[sel]
                k = int(np.argmin(c))
                dist[j] = c[k]
                prev[j] = ii[sel][k]
            chain = [m - 1]
            while chain[-1] != 0:
                chain.append(int(prev[chain[-1]]))
            p = p[chain[::-1]]
        stall = 0
        for _ in range(cfg.smoothing_rounds):
            if len(p) < 3 or time.perf_counter() >= deadline:
                break
            seg = np.sqrt(np.sum(np.diff(p, axis=0) ** 2, axis=1))
            s = np.concatenate([[0.0], np.cumsum(seg)])
            total = s[-1]
            u = np.sort(rng.random((cfg.smoothing_candidates, 2)) * total, axis=1)
            ia = np.clip(np.searchsorted(s, u[:, 0], side="right") - 1, 0, len(seg) - 1)
            ib = np.clip(np.searchsorted(s, u[:, 1], side="right") - 1, 0, len(seg) - 1)
            ta = (u[:, 0] - s[ia]) / np.maximum(seg[ia], 1e-12)
            tb = (u[:, 1] - s[ib]) / np.maximum(seg[ib], 1e-12)
            pa = p[ia] + ta[:, None] * (p[ia + 1] - p[ia])
            pb = p[ib] + tb[:, None] * (p[ib + 1] - p[ib])
            gain = (u[:, 1] - u[:, 0]) - sp.distance(pa, pb)
            ci = np.nonzero((ib > ia) & (gain > 1e-9))[0]  # inside one segment nothing is gained
            if len(ci) == 0:
                stall += 1
                if stall >= 2:
                    break
                continue
            if hasattr(sp, "project") and not sp.ambient:
                pa[ci] = sp.project(pa[ci])
                pb[ci] = sp.project(pb[ci])
            nc = len(ci)
            valid = sp.is_valid(np.concatenate([pa[ci], pb[ci]]))
            segs = sp.segments_valid(
                np.concatenate([p[ia[ci]], pb[ci], pa[ci]]), np.concatenate([pa[ci], p[ib[ci] + 1], pb[ci]])
            )
            v = valid[:nc] & valid[nc:] & segs[:nc] & segs[nc : 2 * nc] & segs[2 * nc :]
            ci = ci[v]
            # real gain after projection
            g = (s[ib[ci] + 1] - s[ia[ci]]) - (
                sp.distance(p[ia[ci]], pa[ci]) + sp.distance(pa[ci], pb[ci]) + sp.distance(pb[ci], p[ib[ci] + 1])
            )
            good = g > 1e-9
            ci, g = ci[good], g[good]
            if len(ci) == 0:
                stall += 1
                if stall >= 2:
                    break
                continue
            # accept non-overlapping shortcuts, best first (intervals in vertex-segment units)
            taken: list[int] = []
            used = np.zeros(len(seg), bool)
            for k in ci[np.argsort(-g)]:
                if not used[ia[k] : ib[k] + 1].any():
                    used[ia[k] : ib[k] + 1] = True
                    taken.append(int(k))
            before = total
            out = [p[0]]
            start_of = {ia[k]: k for k in taken}
            i = 0
            while i < len(seg):
                if i in start_of:
                    k = start_of[i]
                    out.extend([pa[k], pb[k]])
                    i = int(ib[k]) + 1
                else:
                    i += 1
                out.append(p[i])
            q = np.asarray(out)
            keep = np.ones(len(q), bool)
            keep[1:] = np.sqrt(np.sum(np.diff(q, axis=0) ** 2, axis=1)) > 1e-12
            p = q[keep]
            after = path_cost(p)
            stall = stall + 1 if before - after < 1e-6 * before else 0
            if stall >= 2:
                break
        return p
