"""A contact sheet of generated houses: one row per house, one top-down panel per floor.

Each panel shows the navmesh's navigable cells of that floor (from the floor's height up to
0.15 m under the next floor's: the floor, its furniture tops, its stairs up), and over it the sidecar's objects standing on that floor in their
mesh colours (walls, stairs, railings, furniture, obstacles, ramp), the stairs' footprints
outlined and labelled with their kind, and the episodes' starts and goals on that floor.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence

import numpy as np


def _objects_on(info: dict, z0: float, z1: float) -> list[dict]:
    out = []
    for o in info["objects"]:
        lo, hi = o["bounds"]
        if o["kind"] in ("slab", "floor") and hi[2] - lo[2] < 0.2:
            continue  # floors and slabs: the panel's background
        if z0 - 1e-6 <= lo[2] < z1 - 1e-6:
            out.append(o)
    return out


def _floor_cells(cells: np.ndarray, ext, mpp: float, z0: float, z1: float) -> np.ndarray:
    """Bool image (row 0 at ``ext``'s ymin) of the navigable cells (S, 3) with z in [z0, z1)."""
    nx = int(round((ext[1] - ext[0]) / mpp))
    ny = int(round((ext[3] - ext[2]) / mpp))
    img = np.zeros((ny, nx), bool)
    c = cells[(cells[:, 2] >= z0) & (cells[:, 2] < z1)]
    ix = np.clip(((c[:, 0] - ext[0]) / mpp).astype(int), 0, nx - 1)
    iy = np.clip(((c[:, 1] - ext[2]) / mpp).astype(int), 0, ny - 1)
    img[iy, ix] = True
    return img


def contact_sheet(out_dir: str | Path, names: Sequence[str], out_png: str | Path, meters_per_pixel: float = 0.05) -> Path:
    """Draw the houses ``names`` written in ``out_dir`` into ``out_png``."""
    import navmesh
    from matplotlib.patches import Polygon, Rectangle

    from armp_nav.sim import episodes as ep
    from armp_nav.topdown import pyplot, save_figure

    plt = pyplot()
    out_dir = Path(out_dir)
    infos = [json.loads((out_dir / f"{n}.json").read_text()) for n in names]
    cols = max(len(i["floors"]) for i in infos)
    fig, axes = plt.subplots(len(names), cols, figsize=(5.2 * cols, 3.6 * len(names)), dpi=90, squeeze=False)
    for row, (name, info) in enumerate(zip(names, infos)):
        nm = navmesh.NavMesh.load(out_dir / f"{name}.navmesh")
        floors = [(f["name"], f["height"]) for f in info["floors"]]
        eps = ep.read(out_dir / "episodes" / f"{name}.json.gz")
        ext = nm.topdown_extent(meters_per_pixel)
        cells = nm.cell_centers()
        heights = [h for _, h in floors] + [np.inf]
        for k in range(cols):
            ax = axes[row][k]
            ax.set_xticks([])
            ax.set_yticks([])
            if k >= len(floors):
                ax.axis("off")
                continue
            img = _floor_cells(cells, ext, meters_per_pixel, heights[k] - 0.05, heights[k + 1] - 0.15)
            ax.imshow(img, origin="lower", extent=ext, cmap="Greys_r", vmin=-0.6, vmax=1.3, interpolation="nearest")
            for o in _objects_on(info, heights[k], heights[k + 1]):
                lo, hi = o["bounds"]
                c = np.array(o["color"][:3]) / 255.0
                ax.add_patch(Rectangle((lo[0], lo[1]), hi[0] - lo[0], hi[1] - lo[1], color=c, alpha=0.85, lw=0))
            for s in info["features"]["stairs"]:
                if s["from_floor"] == k or s["to_floor"] == k:
                    ax.add_patch(Polygon(np.array(s["footprint"]), fill=False, ec="magenta", lw=1.2,
                                         ls="-" if s["from_floor"] == k else "--"))
                    if s["from_floor"] == k:
                        cx, cy = np.mean(np.array(s["footprint"]), axis=0)
                        ax.text(cx, cy, f"{s['kind']} {s['stairwell']}\nr={s['riser']:.3f}", fontsize=6,
                                ha="center", va="center", color="magenta")
            for e in eps:
                for p, m in ((e.start_position, "g^"), (e.goal, "r*")):
                    if np.searchsorted(heights, p[2] + 0.3, side="right") - 1 == k:
                        ax.plot(p[0], p[1], m, ms=4)
            ax.set_xlim(ext[0], ext[1])
            ax.set_ylim(ext[2], ext[3])
            ax.set_aspect("equal")
            ax.set_title(f"{name} floor {k} (z = {floors[k][1]:.2f} m)", fontsize=8)
    fig.suptitle("generated houses: navigable area (light), walls (grey), stairs (brown, outlined), furniture "
                 "(colours), obstacles (red), ramp (green); episode starts ^ / goals *", fontsize=9)
    return save_figure(fig, out_png)


__all__ = ["contact_sheet"]
