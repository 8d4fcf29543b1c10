"""armp_nav: a Habitat-style navigation simulator for a quadruped that never teleports.

Importing the package is cheap: heavy modules (torch, pybullet, casadi) load on use.
"""

from __future__ import annotations

__version__ = "0.1.0"  # the one place the version is written (pyproject reads it)

from armp_nav.errors import (  # noqa: E402
    ArmpNavError,
    InvalidCommandError,
    InvalidConfigError,
    SceneFileError,
    UnknownSceneError,
)

_LAZY = {
    # name -> module that defines it; imported on first access so `import armp_nav` stays cheap
    "ARMP": "armp_nav.motion.planner",
    "VelocityCommand": "armp_nav.motion.commands",
    "VelocityCommands": "armp_nav.motion.commands",
    "HeadingCommand": "armp_nav.motion.commands",
    "PathCommand": "armp_nav.motion.commands",
}


def __getattr__(name: str):
    """Lazy names (``armp_nav.ARMP`` ...) and subpackages (``armp_nav.scenes`` works after
    a bare ``import armp_nav``, as it would after ``import armp_nav.scenes``)."""
    import importlib
    import importlib.util

    module = _LAZY.get(name)
    if module is not None:
        return getattr(importlib.import_module(module), name)
    if not name.startswith("_") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module 'armp_nav' has no attribute {name!r}")


__all__ = [
    "__version__",
    "ARMP",
    "VelocityCommand",
    "VelocityCommands",
    "HeadingCommand",
    "PathCommand",
    "scenes",
    "ArmpNavError",
    "InvalidCommandError",
    "InvalidConfigError",
    "SceneFileError",
    "UnknownSceneError",
]
from armp_nav.sim.registration import register_envs as _register_envs; _register_envs()  # noqa: E402
