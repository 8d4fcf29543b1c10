"""Input checks at the motion planner's boundary, before any work.

One place for what a command value or a planner argument may be:

* a *real number*: a Python ``int`` / ``float`` or a numpy integer / floating scalar
  (or 0-d array). ``bool``, complex, strings and other objects are refused even
  where ``float()`` would accept them (``float(True)``, ``float("1")``), as are NaN
  and inf;
* each quantity within a documented range (:data:`MAX_SPEED`, :data:`MAX_YAW_RATE`,
  :data:`MAX_ANGLE`, :data:`MAX_COORDINATE`): a value outside is refused with a typed
  error naming it, never clipped. The ranges cover the motion library (at most
  0.8 m/s forward, 0.25 m/s sideways and 0.8 rad/s of yaw) with room to spare, and
  stay inside what the planner's guard accepts from the network (``ARMPConfig.max_speed``
  2 m/s, ``max_yaw_rate`` 4 rad/s).
"""

from __future__ import annotations

import math

import numpy as np

from armp_nav.errors import InvalidCommandError, InvalidConfigError, InvalidStartError

MAX_SPEED = 2.0
"""m/s: the largest commanded planar speed (``hypot(vx, vy)`` of a VelocityCommand, a HeadingCommand's speed)."""
MAX_YAW_RATE = math.pi
"""rad/s: the largest commanded yaw rate / turn rate (half a turn per second)."""
MAX_ANGLE = 1e6
"""rad: the largest |heading| / |yaw| (float64 still resolves 1e-10 rad there)."""
MAX_COORDINATE = 1e6
"""m: the largest |coordinate| of a start position (1000 km)."""


def _is_real(v) -> bool:
    if isinstance(v, (bool, np.bool_)):
        return False
    if isinstance(v, np.ndarray):
        return v.ndim == 0 and v.dtype.kind in "iuf"
    return isinstance(v, (int, float, np.integer, np.floating))


def real(name: str, v, lo: float = -math.inf, hi: float = math.inf, error=InvalidCommandError,
         unit: str = "") -> float:
    """``v`` as a float in ``[lo, hi]``; ``error`` naming ``name`` and the range otherwise."""
    if not _is_real(v):
        raise error(f"{name} must be a real number (int or float), got {type(v).__name__} {v!r:.60}")
    try:
        f = float(v)
    except OverflowError:  # an int beyond the float range
        raise error(f"{name} must be >= {lo:g} and <= {hi:g}{' ' + unit if unit else ''}, got {v!r:.40}") from None
    if not math.isfinite(f):
        raise error(f"{name} must be finite, got {f!r}")
    if not lo <= f <= hi:
        raise error(f"{name} must be >= {lo:g} and <= {hi:g}{' ' + unit if unit else ''}, got {f!r}")
    return f


def real_array(name: str, v, bound: float, error=InvalidStartError) -> np.ndarray:
    """``v`` as a float array whose values are finite and within ``[-bound, bound]``
    (integer or floating dtype only: bool, complex, strings and objects are refused)."""
    try:
        a = np.asarray(v)
    except (TypeError, ValueError) as exc:
        raise error(f"{name} must be numbers: {exc}") from None
    if a.dtype.kind not in "iuf":
        raise error(f"{name} must hold real numbers, got dtype {a.dtype} ({np.shape(v)})")
    a = a.astype(float)
    if not np.isfinite(a).all():
        raise error(f"{name} holds NaN or inf; expected finite values")
    if a.size and float(np.abs(a).max()) > bound:
        raise error(f"{name} must lie within +-{bound:g}, got {float(np.abs(a).max()):g}")
    return a


def check_reset(position, yaw, navmesh=None, scene=None, index=None) -> None:
    """The types and ranges of :meth:`ARMP.reset`'s arguments (its shape and navmesh
    checks follow): position, yaw real numbers (|position| <= :data:`MAX_COORDINATE` m,
    |yaw| <= :data:`MAX_ANGLE` rad), navmesh None or a :class:`navmesh.NavMesh`.
    :class:`InvalidStartError` naming the argument."""
    from navmesh import NavMesh

    real_array("reset(position=...)", position, MAX_COORDINATE)
    real_array("reset(yaw=...)", yaw, MAX_ANGLE)
    if navmesh is not None and not isinstance(navmesh, NavMesh):
        raise InvalidStartError(f"reset(navmesh=...) must be a navmesh.NavMesh or None, got {type(navmesh).__name__}")
    if index is not None:
        a = np.asarray(index) if not isinstance(index, (bool, np.bool_)) else np.asarray(index, dtype=object)
        if a.dtype.kind not in "iu":
            raise InvalidStartError(f"reset(index=...) must be robot indices (ints), got {index!r:.60}")


def check_optional(name: str, value, cls: type, error=InvalidConfigError) -> None:
    """``value`` is None or a ``cls``; ``error`` naming ``name`` otherwise (e.g. ARMP's ``config``)."""
    if value is not None and not isinstance(value, cls):
        article = "an" if cls.__name__[0] in "AEIOU" else "a"
        raise error(f"{name} must be {article} {cls.__name__} or None, got {type(value).__name__} {value!r:.60}")


__all__ = ["MAX_SPEED", "MAX_YAW_RATE", "MAX_ANGLE", "MAX_COORDINATE", "real", "real_array", "check_reset",
           "check_optional"]
