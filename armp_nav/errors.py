"""Typed errors of ``armp_nav``; each names the input and what was expected."""

from __future__ import annotations

from navmesh.errors import NavMeshError
from armp_nav.interrupts import Interrupted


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


class UnreachableTargetError(ArmpNavError, ValueError):
    """A leg IK target lies outside the leg's workspace or joint limits."""


class LibraryFileError(ArmpNavError, ValueError):
    """A motion-library file is missing, unreadable, or of an unknown version."""


__all__ += ["UnreachableTargetError", "LibraryFileError"]


class PlanningError(ArmpNavError):
    """Base class of the global planner's (``armp_nav.planning``) errors."""


class InvalidPlanningQueryError(PlanningError, ValueError):
    """A start, goal, or budget argument has the wrong shape, holds NaN / inf, or is not a valid state."""


class DifferentIslandsError(PlanningError, ValueError):
    """Start and goal lie on disconnected parts of the free space: no path can exist."""


__all__ += ["PlanningError", "InvalidPlanningQueryError", "DifferentIslandsError"]


class EpisodeFileError(ArmpNavError, ValueError):
    """An episode file is unreadable, or its episodes name unknown scenes or lie off the navmesh."""


class EnvStateError(ArmpNavError, RuntimeError):
    """An environment method was called in the wrong state (e.g. ``step()`` before ``reset()``)."""


__all__ += ["EpisodeFileError", "EnvStateError"]


class ModelFileError(ArmpNavError, ValueError):
    """An ARMP model or training checkpoint is missing, unreadable, or not an ARMP file."""


class FeatureLayoutError(ModelFileError):
    """A model or checkpoint was saved with another feature layout than this code's (both are named)."""


class InvalidStartError(ArmpNavError, ValueError):
    """A planner start pose is non-finite, misshapen, or off the navmesh."""


__all__ += ["ModelFileError", "FeatureLayoutError", "InvalidStartError"]


class PickleFileError(ModelFileError):
    """A model or checkpoint in the old pickle-based format (``torch.save``). Unpickling
    a file can run any code it carries, so it is read only with ``trust_pickle=True``;
    ``armp-nav convert-model OLD NEW --trust-pickle`` converts it once to the safe format."""


class TrainingInterrupted(Interrupted):
    """``train`` stopped on SIGINT / SIGTERM; the last checkpoint is the last complete epoch.
    ``signum`` : the signal; ``exit_code`` : 128 + signum (130 for Ctrl-C, 143 for SIGTERM).
    An :class:`armp_nav.interrupts.Interrupted` (a ``KeyboardInterrupt``, so ``except
    Exception`` does not swallow it), like every job stopped by a signal."""


__all__ += ["PickleFileError", "TrainingInterrupted"]


class PhysicsError(ArmpNavError):
    """Base class of the physics tracker's (``armp_nav.physics``) errors."""


class InvalidPlanError(PhysicsError, ValueError):
    """Planned frames to track are non-finite, misshapen, too few, or not at the planner's 30 Hz."""


class PhysicsSceneError(PhysicsError, ValueError):
    """A scene given to the physics tracker does not load as static collision geometry."""


__all__ += ["PhysicsError", "InvalidPlanError", "PhysicsSceneError"]


class DatasetError(EpisodeFileError):
    """A Habitat dataset (``armp_nav.datasets``) is missing, unreadable or inconsistent: its
    files, its scene files, its stage / scene dataset configs, or an episode off its scene's
    navmesh.  An :class:`EpisodeFileError`, so code that catches those catches these."""


__all__ += ["DatasetError"]
