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


class SceneNotFoundError(NavMeshError, FileNotFoundError):
    """A scene path does not exist."""


class SceneLoadError(NavMeshError, ValueError):
    """A scene file could not be read, or it holds no triangles."""


class NothingWalkableError(NavMeshError, ValueError):
    """Baking found no surface the agent can stand on."""


class InvalidPointError(NavMeshError, ValueError):
    """A point argument has the wrong shape or holds NaN / inf."""


class NavMeshFileError(NavMeshError, ValueError):
    """A navmesh file is corrupt, of another version, or not a navmesh at all."""
