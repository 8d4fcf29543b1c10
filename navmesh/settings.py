"""Bake settings: one frozen, validated dataclass with the Aliengo's defaults, its
documented ranges and the caps on a bake's size."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from navmesh.errors import InvalidSettingsError

#: the range of each setting, inclusive unless noted (agent_max_climb must also be below agent_height)
RANGES = {
    "agent_radius": (0.0, 10.0),  # m
    "agent_height": (0.0, 100.0),  # m, > 0
    "agent_max_climb": (0.0, 100.0),  # m, < agent_height
    "agent_max_slope": (0.0, 90.0),  # degrees, < 90
    "cell_size": (0.001, 1.0),  # m
    "cell_height": (0.001, 1.0),  # m
    "region_min_size": (0.0, 1e6),  # m^2
}

#: a bake refuses (BakeTooLargeError, before allocating) a grid of more xy columns than this
#: (4096 x 4096: 200 m x 200 m at 5 cm cells)
MAX_GRID_COLUMNS = 1 << 24

#: ... or a scene whose triangles it would sample at more points than this (about 110 bytes each
#: at the peak of the bake: ~3.5 GiB; the two-story house samples 1.8 million)
MAX_SURFACE_SAMPLES = 1 << 25


@dataclass(frozen=True)
class NavMeshSettings:
    """How a scene becomes a navmesh (Recast's parameters, in metres and degrees).

    agent_radius : erosion from every wall and drop, m (Aliengo half-width plus margin).
    agent_height : free space needed above a walkable surface, m.
    agent_max_climb : largest rise between neighbouring cells that is still walkable, m
        (0.22 lets the 0.21 m steps and the 0.2 m obstacle through).
    agent_max_slope : steepest walkable surface, degrees.
    cell_size : horizontal voxel size, m.
    cell_height : vertical voxel size, m.
    region_min_size : islands smaller than this area, m^2, are dropped.

    Ranges (:data:`RANGES`): agent_radius [0, 10] m; agent_height (0, 100] m;
    agent_max_climb [0, agent_height); agent_max_slope [0, 90) degrees; cell_size and
    cell_height [0.001, 1] m; region_min_size [0, 1e6] m^2.  Every field is a finite
    real number (not bool); anything else raises :class:`InvalidSettingsError`.  A bake
    also refuses, before allocating, a grid over :data:`MAX_GRID_COLUMNS` columns or a
    sampling over :data:`MAX_SURFACE_SAMPLES` points (a cell far too small for the scene).
    """

    agent_radius: float = 0.3
    agent_height: float = 0.5
    agent_max_climb: float = 0.22
    agent_max_slope: float = 30.0
    cell_size: float = 0.05
    cell_height: float = 0.02
    region_min_size: float = 0.25

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InvalidSettingsError(
                    f"NavMeshSettings.{f.name} must be a number, got {value!r} ({type(value).__name__})"
                )
            if not math.isfinite(value):
                raise InvalidSettingsError(f"NavMeshSettings.{f.name} must be finite, got {value!r}")
            object.__setattr__(self, f.name, float(value))
        positive = ("agent_height", "cell_size", "cell_height")
        for name in positive:
            if getattr(self, name) <= 0:
                raise InvalidSettingsError(f"NavMeshSettings.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("agent_radius", "agent_max_climb", "region_min_size"):
            if getattr(self, name) < 0:
                raise InvalidSettingsError(f"NavMeshSettings.{name} must be >= 0, got {getattr(self, name)!r}")
        if not 0.0 <= self.agent_max_slope < 90.0:
            raise InvalidSettingsError(
                f"NavMeshSettings.agent_max_slope must be in [0, 90) degrees, got {self.agent_max_slope!r}"
            )
        if self.cell_size > 1.0:
            raise InvalidSettingsError(f"NavMeshSettings.cell_size must be <= 1 m, got {self.cell_size!r}")
        for name, (lo, hi) in RANGES.items():
            v = getattr(self, name)
            if not lo <= v <= hi:
                raise InvalidSettingsError(f"NavMeshSettings.{name} must be in [{lo:g}, {hi:g}], got {v!r}")
        if self.agent_max_climb >= self.agent_height:
            raise InvalidSettingsError(
                "NavMeshSettings.agent_max_climb must be below agent_height "
                f"(got climb {self.agent_max_climb!r} >= height {self.agent_height!r})"
            )

    def to_dict(self) -> dict[str, float]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "NavMeshSettings":
        if not isinstance(data, dict):
            raise InvalidSettingsError(f"NavMeshSettings.from_dict expects a dict, got {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise InvalidSettingsError(
                f"NavMeshSettings got unknown field(s) {unknown}; expected a subset of {sorted(known)}"
            )
        return cls(**data)
