"""Top-down pictures of an RRT* result: one PNG per floor (navmesh) or one for a 2D map."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from armp_nav.planning.rrt_star import PlanResult
from armp_nav.topdown import floor_index as floor_of

__all__ = ["floor_of", "plot_navmesh_plan", "plot_map2d_plan"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _draw_common(ax, result: PlanResult, keep_edge: np.ndarray, on_floor_path: np.ndarray, start, goal, xy=slice(0, 2)):
    from matplotlib.collections import LineCollection

    nodes, parents = result.tree_nodes, result.tree_parents
    child = np.nonzero((parents >= 0) & keep_edge)[0]
    if len(child):
        segs = np.stack([nodes[parents[child]][:, xy], nodes[child][:, xy]], axis=1)
        ax.add_collection(LineCollection(segs, colors="#3b6fb6", linewidths=0.35, alpha=0.45, zorder=2))
    if result.success and len(result.points) > 1:
        p = result.points
        for i in range(len(p) - 1):
            solid = bool(on_floor_path[i])
            ax.plot(p[i : i + 2, 0], p[i : i + 2, 1], color="#d62728" if solid else "#d62728",
                    lw=2.2 if solid else 1.2, ls="-" if solid else "--", alpha=1.0 if solid else 0.5, zorder=4)
    ax.plot(*np.asarray(start)[:2], "o", color="#2ca02c", ms=8, zorder=5, label="start")
    ax.plot(*np.asarray(goal)[:2], "*", color="#ff7f0e", ms=13, zorder=5, label="goal")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _title(result: PlanResult, extra: str = "") -> str:
    cost = f"{result.cost:.2f} m" if result.success else "no path"
    return f"RRT* {extra}cost {cost}, {result.iterations} samples, {len(result.tree_nodes)} nodes"


def plot_navmesh_plan(
    nm: Any,
    result: PlanResult,
    start: np.ndarray,
    goal: np.ndarray,
    floors: Sequence[tuple[str, float]],
    out_dir: str | Path,
    prefix: str = "plan",
    meters_per_pixel: float = 0.05,
    optimum: float | None = None,
) -> list[Path]:
    """Write ``<prefix>_<floor>.png`` per floor: the walkable area (from the floor's
    height up to the next floor, so stairs and ramps show), the tree edges whose
    child is on that floor, and the path (dashed where it is on another floor)."""
    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    heights = [h for _, h in floors]
    node_floor = floor_of(result.tree_nodes[:, 2], heights)
    pts_floor = floor_of(result.points[:, 2], heights) if len(result.points) else np.zeros(0, int)
    extent = nm.topdown_extent(meters_per_pixel) if hasattr(nm, "topdown_extent") else None
    written = []
    for k, (name, h) in enumerate(floors):
        top = heights[k + 1] - 0.05 if k + 1 < len(heights) else h + 0.3
        img = None
        for z in np.arange(h, max(top, h) + 1e-9, 0.1):
            v = np.asarray(nm.get_topdown_view(meters_per_pixel, float(z)), bool)
            img = v if img is None else (img | v)
        fig, ax = plt.subplots(figsize=(10, 10 * img.shape[0] / max(img.shape[1], 1) + 1.0), dpi=110)
        if extent is None:
            lo, hi = np.asarray(nm.bounds)
            extent = (lo[0], hi[0], lo[1], hi[1])
        ax.imshow(img, origin="lower", extent=extent, cmap="Greys_r", vmin=-0.6, vmax=1.3, zorder=1,
                  interpolation="nearest")
        on_path = (pts_floor[:-1] == k) | (pts_floor[1:] == k) if len(pts_floor) else np.zeros(0, bool)
        _draw_common(ax, result, node_floor == k, on_path, start, goal)
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
        opt = f" (geodesic optimum {optimum:.2f} m)" if optimum is not None and np.isfinite(optimum) else ""
        ax.set_title(f"{name} (z = {h:.2f} m)\n{_title(result)}{opt}", fontsize=10)
        ax.legend(loc="upper right", fontsize=8)
        path = out / f"{prefix}_{name}.png"
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)
        written.append(path)
    return written


def plot_map2d_plan(space: Any, result: PlanResult, start, goal, path: str | Path) -> Path:
    """One PNG of a :class:`~armp_nav.planning.GridMap2D` with its inflated walls, the tree and the path."""
    plt = _pyplot()
    from matplotlib.patches import FancyBboxPatch, Rectangle

    x0, y0, x1, y1 = space.bounds_xy
    fig, ax = plt.subplots(figsize=(10, 6.5), dpi=110)
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="k"))
    r = space.radius
    for a, b, c, d in space.rectangles:
        ax.add_patch(FancyBboxPatch((a, b), c - a, d - b, boxstyle=f"round,pad={r}", fc="#ddd", ec="#aaa", zorder=1))
        ax.add_patch(Rectangle((a, b), c - a, d - b, fc="#555", zorder=1))
    n = len(result.points)
    _draw_common(ax, result, np.ones(len(result.tree_nodes), bool), np.ones(max(n - 1, 0), bool), start, goal)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_title(_title(result), fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
