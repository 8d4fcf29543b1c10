"""Typed errors of ``armp_nav``; each names the input and what was expected."""

from __future__ import annotations

from navmesh.errors import NavMeshError


class ArmpNavError(Exception):
    """Base class of every error ``armp_nav`` raises on purpose."""


class UnknownSceneError(ArmpNavError, ValueError):
    """A scene argument is neither a shipped scene name nor an existing file."""


class SceneFileError(ArmpNavError, ValueError):
    """A scene file or its sidecar is unreadable or inconsistent."""


class InvalidConfigError(ArmpNavError, ValueError):
    """A configuration dataclass got an out-of-range or mistyped value."""


class InvalidCommandError(ArmpNavError, ValueError):
    """A command or action has the wrong shape, type, or holds NaN / inf."""


__all__ = [
    "ArmpNavError",
    "UnknownSceneError",
    "SceneFileError",
    "InvalidConfigError",
    "InvalidCommandError",
    "NavMeshError",
]
