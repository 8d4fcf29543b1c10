"""armp_nav: a Habitat-style navigation simulator for a quadruped that never teleports.

Importing the package is cheap: heavy modules (torch, pybullet, casadi) load on use.
"""

from __future__ import annotations

__version__ = "0.1.0"

from armp_nav.errors import (  # noqa: E402
    ArmpNavError,
    InvalidCommandError,
    InvalidConfigError,
    SceneFileError,
    UnknownSceneError,
)

__all__ = [
    "__version__",
    "ArmpNavError",
    "InvalidCommandError",
    "InvalidConfigError",
    "SceneFileError",
    "UnknownSceneError",
]
