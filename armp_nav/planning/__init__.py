"""Global path planning: RRT* over a small state-space protocol (2D maps, navmeshes).

>>> from armp_nav.planning import RRTStar, three_wall_map
>>> space, start, goal = three_wall_map()
>>> result = RRTStar(space, seed=0).plan(start, goal, max_iterations=2000)
"""

from __future__ import annotations

from armp_nav.planning.rrt_star import PlanResult, RRTStar, RRTStarConfig, path_cost
from armp_nav.planning.spaces import (
    GridMap2D,
    NavMeshSpace,
    PlanningSpace,
    segment_rectangle_distance,
    three_wall_map,
)

__all__ = [
    "RRTStar",
    "RRTStarConfig",
    "PlanResult",
    "path_cost",
    "PlanningSpace",
    "GridMap2D",
    "NavMeshSpace",
    "three_wall_map",
    "segment_rectangle_distance",
]
