"""Bake settings: one frozen, validated dataclass with the Aliengo's defaults."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from navmesh.errors import InvalidSettingsError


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
