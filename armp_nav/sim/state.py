"""What a motion backend steps: the robots' :class:`RobotState` and a step's
:class:`StepOutcome`, plus the constants both backends share (the yaw helpers live in :mod:`armp_nav.geometry`).

Shared by :mod:`~armp_nav.sim.teleport`, :mod:`~armp_nav.sim.armp_adapter`, the
renderer and the env; it imports nothing else of the package, so no module above
it needs another to know what a state is.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from armp_nav.geometry import quat_yaw, wrap_angle, yaw_quat  # noqa: F401  (re-exported)
from armp_nav.motion.features import FPS

#: motion frames per second (ARMP's rate; :data:`armp_nav.motion.features.FPS`)
MOTION_HZ = FPS
COLLISION_EPS = 1e-5  # habitat-sim's EPS in step_filter (on squared distances)


@dataclass
class RobotState:
    """Poses of ``n`` robots (world frame).

    position : (n, 3) the robot's point on the navmesh (base projected on the ground).
    yaw : (n,) heading, rad.
    base_pos : (n, 3) trunk link origin; base_quat : (n, 4) (x, y, z, w).
    joint_angles : (n, 12) rad (FR, FL, RR, RL x hip, thigh, knee); contacts : (n, 4) bool.
    """

    position: np.ndarray
    yaw: np.ndarray
    base_pos: np.ndarray
    base_quat: np.ndarray
    joint_angles: np.ndarray
    contacts: np.ndarray

    def copy(self) -> "RobotState":
        return RobotState(*(np.array(getattr(self, f)) for f in self.__dataclass_fields__))

    def put(self, index: np.ndarray, other: "RobotState") -> "RobotState":
        """A copy of this state with rows ``index`` replaced by ``other``'s rows."""
        out = self.copy()
        for f in self.__dataclass_fields__:
            getattr(out, f)[index] = getattr(other, f)
        return out


@dataclass
class StepOutcome:
    """What one backend ``step`` did: ``collided (n,)`` bool (Habitat's rule), ``frames (n,)``
    int motion frames executed, ``walked (n,)`` metres the robot's ground point travelled
    (summed over frames), ``guard (name -> (n,) int)`` planner guard events this step,
    and (when the step records) ``trajectory``: per motion frame a :class:`RobotState`."""

    collided: np.ndarray
    frames: np.ndarray
    walked: np.ndarray
    guard: dict[str, np.ndarray] = field(default_factory=dict)
    trajectory: list[RobotState] = field(default_factory=list)


__all__ = ["RobotState", "StepOutcome", "MOTION_HZ", "COLLISION_EPS", "yaw_quat", "quat_yaw", "wrap_angle"]
