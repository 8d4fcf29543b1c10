"""The pre-numba vertical ray query: :class:`navmesh.raycast.SurfaceHeights` as its
``"auto"`` backend was then — embree (through ``embreex``) when importable, else the
numpy Moller-Trumbore test. Both backends are still the live class's own."""

from __future__ import annotations

from navmesh.meshio import SceneLike
from navmesh.raycast import SurfaceHeights as _Live


def SurfaceHeights(scene: SceneLike, up_axis: str | None = None) -> _Live:  # noqa: N802 (the old class's name)
    """The old default ray query over ``scene``."""
    try:
        return _Live(scene, up_axis, backend="embree")
    except ImportError:
        return _Live(scene, up_axis, backend="numpy")
