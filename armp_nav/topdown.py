"""Top-down pictures of a navmesh, one panel per storey (:mod:`armp_nav.scenes.floors`
says what a storey is), with paths and points on it."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from armp_nav.scenes.floors import FLOOR_MARGIN, floor_index, floor_of, storeys  # noqa: F401  (re-exported)


def pyplot():
    """matplotlib.pyplot on the headless Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def floors_of(nm, info: dict | None = None) -> list[tuple[str, float]]:
    """The scene's storeys (:func:`storeys`)."""
    return storeys(nm, info)



def floor_image(nm, floors: Sequence[tuple[str, float]], k: int, meters_per_pixel: float) -> np.ndarray:
    """Bool image of what is navigable from floor k's height up to the next floor
    (so its stairs and ramps show), in :meth:`NavMesh.get_topdown_view`'s layout."""
    heights = [h for _, h in floors]
    h = heights[k]
    top = heights[k + 1] - 0.05 if k + 1 < len(heights) else max(h + 0.3, float(nm.bounds[1, 2]))
    img = nm.get_topdown_view(meters_per_pixel, float(h), eps=0.1)
    for z in np.arange(h + 0.2, top + 1e-9, 0.2):
        img |= nm.get_topdown_view(meters_per_pixel, float(z), eps=0.1)
    return img


def plot_floors(
    nm,
    floors: Sequence[tuple[str, float]],
    out: str | Path,
    paths: Sequence[tuple[np.ndarray, str, str]] = (),
    points: Sequence[tuple[np.ndarray, str, str]] = (),
    title: str = "",
    meters_per_pixel: float = 0.05,
) -> Path:
    """One PNG, a panel per floor: the navigable area, each path ``(points (m, 3),
    colour, label)`` drawn solid on the floor it is on and dashed elsewhere, and
    marker points ``(xyz (3,), marker, label)``."""
    plt = pyplot()
    heights = [h for _, h in floors]
    extent = nm.topdown_extent(meters_per_pixel)
    n = len(floors)
    w = extent[1] - extent[0]
    h = extent[3] - extent[2]
    fig, axes = plt.subplots(1, n, figsize=(min(7.0 * n, 21), 7.0 * h / max(w, 1e-6) + 1.2), dpi=100, squeeze=False)
    for k, ax in enumerate(axes[0]):
        img = floor_image(nm, floors, k, meters_per_pixel)
        ax.imshow(img, origin="lower", extent=extent, cmap="Greys_r", vmin=-0.6, vmax=1.3, interpolation="nearest")
        for pts, color, label in paths:
            pts = np.asarray(pts, float)
            if len(pts) < 2:
                continue
            fl = floor_index(pts[:, 2], heights)
            on = (fl[:-1] == k) | (fl[1:] == k)
            for i in range(len(pts) - 1):
                ax.plot(pts[i : i + 2, 0], pts[i : i + 2, 1], color=color, lw=2.0 if on[i] else 1.0,
                        ls="-" if on[i] else "--", alpha=1.0 if on[i] else 0.4,
                        label=label if i == 0 else None)
        for p, marker, label in points:
            p = np.asarray(p, float)
            ax.plot(p[0], p[1], marker, ms=10, label=label, alpha=1.0 if floor_index([p[2]], heights)[0] == k else 0.4)
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"{floors[k][0]} (z = {floors[k][1]:.2f} m)", fontsize=10)
        if k == 0 and (paths or points):
            ax.legend(loc="best", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=11)
    return save_figure(fig, out)


def save_figure(fig, out: str | Path) -> Path:
    """tight_layout, write the PNG (creating its folder), close the figure."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out)
    pyplot().close(fig)
    return out


def plot_heights(
    nm,
    out: str | Path,
    paths: Sequence[tuple[np.ndarray, str, str]] = (),
    points: Sequence[tuple[np.ndarray, str, str]] = (),
    title: str = "",
) -> Path:
    """One PNG of a many-level navmesh: every navigable cell coloured by its height
    (upper levels drawn over lower ones), with paths and marker points."""
    plt = pyplot()
    c = nm.cell_centers()
    order = np.argsort(c[:, 2])
    lo, hi = nm.bounds
    w, h = hi[0] - lo[0], hi[1] - lo[1]
    fig, ax = plt.subplots(figsize=(10, 10 * h / max(w, 1e-6) + 0.8), dpi=100)
    size = (72.0 * 10 / max(w, 1e-6) * nm.cell_size) ** 2
    sc = ax.scatter(c[order, 0], c[order, 1], c=c[order, 2], s=size, marker="s", cmap="terrain", linewidths=0)
    fig.colorbar(sc, ax=ax, label="surface height z")
    for pts, color, label in paths:
        pts = np.asarray(pts, float)
        if len(pts) > 1:
            ax.plot(pts[:, 0], pts[:, 1], color=color, lw=2.0, label=label)
    for p, marker, label in points:
        ax.plot(p[0], p[1], marker, ms=10, label=label)
    ax.set_aspect("equal")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    if paths or points:
        ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    return save_figure(fig, out)
