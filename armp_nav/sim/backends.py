"""Motion backends: how a :class:`~armp_nav.sim.actions.BodyCommand` moves ``n`` robots.

Each backend is four small functions, picked from :data:`BACKENDS` by name
(:func:`get_backend`; an unknown name lists the choices)::

    params = backend.init(navmesh, n, cfg, world)              # what the steps need
    state = backend.reset(params, positions, yaws)            # (n, 3) world on the navmesh, (n,) rad
    state = backend.reset(params, positions, yaws, state, index)   # re-stand rows ``index`` only
    state, outcome = backend.step(params, state, command, record)  # one env step
    backend.close(params)

``world`` is the sim's :class:`~armp_nav.sim.world.World`: a many-scene world makes the
backend step each scene's robots on their own navmesh (``navmesh`` is then None); a
one-scene world (or None) keeps the single-navmesh path.
``state`` is a :class:`~armp_nav.sim.state.RobotState` of ``n`` robots, ``command`` a
:class:`~armp_nav.sim.actions.BodyCommand` of ``n`` rows (arrays), ``outcome`` a
:class:`~armp_nav.sim.state.StepOutcome`.  A single env is the batch of one.

* ``teleport`` (:mod:`~armp_nav.sim.teleport`) — Habitat's behaviour: the pose jumps to
  the navmesh-filtered end of the integrated command.
* ``armp`` (:mod:`~armp_nav.sim.armp_adapter`) — the same command executed by the ARMP
  planner at 30 Hz for the step's duration, all robots in one batched forward pass.
  Its module (and torch) loads only when an ``armp`` env is built.
"""

from __future__ import annotations

import importlib
from typing import Any, Callable, NamedTuple

from armp_nav.errors import InvalidConfigError
from armp_nav.sim.config import did_you_mean
from armp_nav.sim.state import MOTION_HZ, RobotState, StepOutcome, quat_yaw, wrap_angle, yaw_quat


class Backend(NamedTuple):
    """One motion backend's functions (see the module docstring)."""

    name: str
    init: Callable[..., Any]
    reset: Callable[..., RobotState]
    step: Callable[..., tuple[RobotState, StepOutcome]]
    close: Callable[[Any], None]


#: backend name -> the module that implements it (imported on first use)
BACKENDS: dict[str, str] = {"teleport": "armp_nav.sim.teleport", "armp": "armp_nav.sim.armp_adapter"}


def get_backend(name: str) -> Backend:
    """The backend called ``name``; an unknown name raises InvalidConfigError listing the choices."""
    if not isinstance(name, str) or name not in BACKENDS:
        raise InvalidConfigError(
            f"unknown motion backend {name!r}; choose one of {', '.join(map(repr, BACKENDS))}"
            f"{did_you_mean(name, list(BACKENDS))}"
        )
    m = importlib.import_module(BACKENDS[name])
    return Backend(name, m.init, m.reset, m.step, m.close)


__all__ = ["BACKENDS", "Backend", "get_backend", "RobotState", "StepOutcome", "MOTION_HZ", "yaw_quat", "quat_yaw",
           "wrap_angle"]
