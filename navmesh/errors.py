"""Typed errors of the ``navmesh`` package.

Every error raised for bad input derives from :class:`NavMeshError` and from the
builtin that fits (``ValueError`` or ``FileNotFoundError``), so callers can catch
either.  Messages name the offending input and what was expected.
"""

from __future__ import annotations


class NavMeshError(Exception):
    """Base class of every error this package raises on purpose."""


class InvalidSettingsError(NavMeshError, ValueError):
    """A :class:`~navmesh.NavMeshSettings` field is out of range or of the wrong type."""


class BakeTooLargeError(InvalidSettingsError):
    """A bake would exceed the documented size caps (:data:`navmesh.settings.MAX_GRID_COLUMNS`,
    :data:`navmesh.settings.MAX_SURFACE_SAMPLES`); raised before anything large is allocated,
    naming the setting to change."""


class SceneNotFoundError(NavMeshError, FileNotFoundError):
    """A scene path does not exist."""


class SceneLoadError(NavMeshError, ValueError):
    """A scene file could not be read, or it holds no triangles."""


class NothingWalkableError(NavMeshError, ValueError):
    """Baking found no surface the agent can stand on."""


class InvalidArgumentError(NavMeshError, ValueError):
    """A query argument is of the wrong type or outside its documented range."""


class InvalidPointError(InvalidArgumentError):
    """A point argument has the wrong shape or type, or holds NaN / inf."""


class NavMeshFileError(NavMeshError, ValueError):
    """A navmesh file is corrupt, of another version, or not a navmesh at all.

    ``path`` is the file; ``reason`` what is wrong with it."""

    def __init__(self, message: str, path: str | None = None, reason: str | None = None):
        super().__init__(message)
        self.path = path
        self.reason = reason


class DetourNavMeshFileError(NavMeshFileError):
    """A Recast/Detour binary navmesh (what habitat-sim writes as ``.navmesh``), not this
    package's format: rebake it from the scene mesh."""
