"""Target trajectory blending (paper, "Target Trajectory Blending"; PFNN / MANN).

For z in [0, 1] s after now::

    t(z) = (1 - z^sigma) t'(z) + z^sigma t^(z)

with t' the network's predicted future and t^ the command's target (already held
on the navmesh). Separate sigmas for position, direction and velocity: a small
sigma follows the command sooner, a large one trusts the prediction longer.
Directions are renormalised after blending. The blend itself runs inside the
planner's compiled step (``_kernels.traj_inputs``); its numpy reference lives with
the tests (``tests/oracles/blending.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from armp_nav.errors import InvalidConfigError


@dataclass(frozen=True)
class BlendSigmas:
    """Responsiveness of the blend per feature (each > 0). The defaults were picked on
    ``benchmarks/armp_bench.py``'s stepped-velocity run (0.3 beat 0.5, 1 and 2 there)."""

    position: float = 0.3
    direction: float = 0.3
    velocity: float = 0.3

    def __post_init__(self) -> None:
        for n in ("position", "direction", "velocity"):
            v = getattr(self, n)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise InvalidConfigError(f"BlendSigmas.{n} must be a finite number > 0, got {v!r}")


def blend_weight(z: np.ndarray, sigma: float) -> np.ndarray:
    """z^sigma: the target's weight at time z (s, in [0, 1])."""
    return np.clip(z, 0.0, 1.0) ** sigma


__all__ = ["BlendSigmas", "blend_weight"]
