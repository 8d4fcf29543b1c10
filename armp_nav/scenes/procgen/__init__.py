"""Procedural multi-floor houses: a seeded generator of floor plans with rooms, corridors and
doorways, 1-3 floors joined by straight, L and U staircases (open or walled stairwells),
ramps, jumpable corridor obstacles and furniture; each house written as a y-up ``.glb``, a
JSON sidecar with the exact ground truth, its baked navmesh and PointNav episodes.

- :mod:`~armp_nav.scenes.procgen.params`: :class:`HouseParams` (validated ranges), errors.
- :mod:`~armp_nav.scenes.procgen.stairs`: the staircase designs (local frame).
- :mod:`~armp_nav.scenes.procgen.layout`: the floor plan as numbers.
- :mod:`~armp_nav.scenes.procgen.assemble`: plan -> z-up scene + ground truth.
- :mod:`~armp_nav.scenes.procgen.house`: :func:`generate` one house, with the connectivity check.
- :mod:`~armp_nav.scenes.procgen.episodes`: stratified PointNav episodes.
- :mod:`~armp_nav.scenes.procgen.files`: writing a house (atomic, same seed same bytes) and batches.
"""

from __future__ import annotations

from armp_nav.scenes.procgen.house import House, connectivity_problem, generate, house_name
from armp_nav.scenes.procgen.params import (
    GENERATOR_VERSION,
    ROBOT_MAX_CLIMB,
    STAIR_KINDS,
    HouseParams,
    HouseParamsError,
    HouseRejectedError,
)

__all__ = [
    "GENERATOR_VERSION",
    "ROBOT_MAX_CLIMB",
    "STAIR_KINDS",
    "House",
    "HouseParams",
    "HouseParamsError",
    "HouseRejectedError",
    "connectivity_problem",
    "generate",
    "house_name",
]
