"""What a storey is: a scene's floors from its sidecar or its navmesh's flat levels
(:func:`storeys`), and which storey a ground height is on (:func:`floor_index`).  The
environment's ``info["floor"]``, the top-down pictures and the benchmarks use these."""

from __future__ import annotations

import bisect
from typing import Sequence

import numpy as np


#: two flat levels less than this far apart (m) are one storey: a platform, a raised
#: room or a landing belongs to the storey below it; a level at least this high above
#: the storey's lowest level starts the next storey
MIN_STOREY_HEIGHT = 1.0
#: flat levels smaller than this (m^2) are stair treads and ramps' steps, not floors
MIN_FLOOR_AREA = 4.0


def storey_heights(levels: Sequence[float], min_storey_height: float = MIN_STOREY_HEIGHT) -> np.ndarray:
    """Storeys of sorted flat-level heights ``levels`` (m): levels are grouped from the
    lowest up, a level at least ``min_storey_height`` above its group's lowest starts a
    new group; each storey is its group's lowest level.  (k,) float, ascending."""
    out: list[float] = []
    for h in sorted(float(x) for x in levels):
        if not out or h - out[-1] >= min_storey_height:
            out.append(h)
    return np.array(out, float)


def storeys(nm, info: dict | None = None, min_storey_height: float = MIN_STOREY_HEIGHT) -> list[tuple[str, float]]:
    """``[(name, height)]`` sorted by height: the storeys of a scene.  A scene sidecar's
    ``floors`` when it names them; else the navmesh's flat levels of at least
    :data:`MIN_FLOOR_AREA` m^2 grouped into storeys (:func:`storey_heights`), named
    ``z<height>``; a navmesh without flat levels is one storey at its lowest point."""
    floors = [(str(f.get("name", f"floor{i}")), float(f["height"])) for i, f in enumerate((info or {}).get("floors", []))]
    if not floors and hasattr(nm, "floor_heights"):
        levels = np.asarray(nm.floor_heights(min_area=MIN_FLOOR_AREA), float)
        floors = [(f"z{h:.2f}", float(h)) for h in storey_heights(levels, min_storey_height)]
    if not floors:
        floors = [("floor", float(np.asarray(nm.bounds)[0, 2]))]
    return sorted(floors, key=lambda f: f[1])


#: a ground point this far (m) below a storey's height is on it already (its stairs' top steps)
FLOOR_MARGIN = 0.3


def floor_index(z: np.ndarray, heights: Sequence[float], margin: float = FLOOR_MARGIN) -> np.ndarray:
    """(n,) storey of each ground height ``z``: the highest storey at or below ``z + margin``
    (``heights`` ascending, as :func:`storeys` gives them), the lowest for a point below all."""
    h = np.asarray(heights, float)
    return np.clip(np.searchsorted(h, np.asarray(z, float) + margin, side="right") - 1, 0, len(h) - 1)


def floor_of(z: float, heights: Sequence[float], margin: float = FLOOR_MARGIN) -> int:
    """:func:`floor_index` of one height (``heights`` an ascending list), in plain floats."""
    return min(max(bisect.bisect_right(heights, z + margin) - 1, 0), len(heights) - 1)


__all__ = ["MIN_STOREY_HEIGHT", "MIN_FLOOR_AREA", "FLOOR_MARGIN", "storey_heights", "storeys", "floor_index", "floor_of"]
