"""Compiled (numba) pieces of the planner step and the network, for small batches.

The planner's frame is a few hundred small array operations; in numpy each costs its
call overhead, which for one robot dominates the frame. These kernels do the same
arithmetic in loops over robots, legs and samples, the navmesh and scene-surface
queries included (the navmesh's own kernels). By idea:

* :mod:`.groups` -- the named groups of arrays the kernels take (robot state,
  trajectory window, display, guard counts, navmesh view, config scalars, ...), each
  array with its shape and frame, and the feature-layout offsets;
* :mod:`.pre` -- steps 1-3 of :meth:`armp_nav.motion.planner.ARMP.step` (target on the
  navmesh, blend, features, the network input) and the velocity command's target;
* :mod:`.network` -- the MANN forward pass in float32 (:class:`NumbaMANN`);
* :mod:`.post` -- steps 4-6 (next frame, guards, display, IK, bookkeeping);
* :mod:`.queries` -- navmesh / scene-surface queries and the target constraint;
* :mod:`.legs` -- leg IK, reach and pull-back; :mod:`.toes` -- toe clearance.

The formulas, their order and the guards are those of the numpy implementation they
replaced (``tests/test_motion_kernels.py`` replays its recorded frames).
"""

from armp_nav.motion._kernels.groups import (
    Clearance, DisplayState, GuardState, LegModel, NavView, PlannerState, RobotState, StepConfig, StepInputs,
    StepLayout, SurfaceView, Targets, TrajectoryWindow, args, input_offsets, output_offsets,
)
from armp_nav.motion._kernels.network import NumbaMANN
from armp_nav.motion._kernels.post import post_step
from armp_nav.motion._kernels.pre import pre_step, velocity_targets
from armp_nav.motion._kernels.queries import constrain

__all__ = ["Clearance", "DisplayState", "GuardState", "LegModel", "NavView", "PlannerState", "RobotState",
           "StepConfig", "StepInputs", "StepLayout", "SurfaceView", "Targets", "TrajectoryWindow", "args",
           "input_offsets", "output_offsets", "NumbaMANN", "post_step", "pre_step", "velocity_targets", "constrain"]
