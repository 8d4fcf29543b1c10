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

_LAZY = {
    # name -> module that defines it; imported on first access so `import armp_nav` stays cheap
    "ARMP": "armp_nav.motion.planner",
    "VelocityCommand": "armp_nav.motion.commands",
    "HeadingCommand": "armp_nav.motion.commands",
    "PathCommand": "armp_nav.motion.commands",
}
#: subpackages reachable as ``armp_nav.<name>`` right after ``import armp_nav``, imported on first access
_LAZY_MODULES = ("scenes",)


def __getattr__(name: str):
    import importlib

    if name in _LAZY_MODULES:
        return importlib.import_module(f"armp_nav.{name}")
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'armp_nav' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


__all__ = [
    "__version__",
    "ARMP",
    "VelocityCommand",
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
