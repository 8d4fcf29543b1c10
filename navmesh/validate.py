"""The one validation layer of the public navmesh API: every query checks its
arguments here before any work, and answers bad input with a typed error
(:mod:`navmesh.errors`) naming the argument and what was expected.

Points are ``(3,)`` or ``(n, 3)`` arrays of real numbers (int or float dtypes; not
bool, complex, object or strings), finite.  Scalars are real numbers (not bool),
checked against the range each query documents.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from navmesh import _kernels as K
from navmesh.errors import InvalidArgumentError, InvalidPointError

#: numpy dtype kinds accepted as coordinates: signed / unsigned ints, floats
_REAL_KINDS = "iuf"


def points(p, name: str = "point", single_ok: bool = True) -> tuple[np.ndarray, bool]:
    """A ``(3,)`` or ``(n, 3)`` point argument -> ((n, 3) float64, was_single).

    The array returned is C-contiguous and writeable (what the kernels take); an input
    that already is one (float64, (n, 3)) is returned as is, without a copy.
    ``single_ok=False``: only ``(n, 3)`` is accepted.
    """
    if type(p) is np.ndarray and p.dtype == np.float64:  # the common case, no conversion
        arr = p
    else:
        try:
            raw = np.asarray(p)
        except (TypeError, ValueError) as exc:
            raise InvalidPointError(
                f"{name} must be numbers of shape (3,) or (n, 3); could not convert: {exc}") from exc
        if raw.dtype.kind not in _REAL_KINDS:
            if raw.dtype.kind == "O":  # a ragged or mixed list: what float conversion says
                try:
                    raw = np.asarray(p, dtype=np.float64)
                except (TypeError, ValueError) as exc:
                    raise InvalidPointError(
                        f"{name} must be numbers of shape (3,) or (n, 3); could not convert: {exc}") from exc
            else:
                what = {"b": "bool", "c": "complex", "U": "string", "S": "bytes"}.get(raw.dtype.kind, str(raw.dtype))
                raise InvalidPointError(
                    f"{name} must be real numbers (int or float) of shape (3,) or (n, 3); got {what} values "
                    f"(dtype {raw.dtype}); could not convert them to coordinates")
        arr = raw.astype(np.float64, copy=False)
    shape = arr.shape
    single = len(shape) == 1
    if single:
        if shape[0] != 3 or not single_ok:
            want = "(3,) or (n, 3)" if single_ok else "(n, 3)"
            raise InvalidPointError(f"{name} must have shape {want}, got {np.shape(p)}")
        arr = arr[None]
    elif len(shape) != 2 or shape[1] != 3:
        want = "(3,) or (n, 3)" if single_ok else "(n, 3)"
        raise InvalidPointError(f"{name} must have shape {want}, got {np.shape(p)}")
    if not arr.flags.carray:  # C-contiguous, aligned and writeable: one numba type for every caller
        arr = np.array(arr, dtype=np.float64, order="C")
    if not K.all_finite(arr):
        bad = np.nonzero(~np.isfinite(arr).all(axis=1))[0][:5].tolist()
        raise InvalidPointError(f"{name} holds NaN or inf (rows {bad}); expected finite coordinates")
    return arr, single


def point_pairs(a, b, names: tuple[str, str] = ("start", "end")) -> tuple[np.ndarray, np.ndarray, bool]:
    """Two point arguments of the same count -> ((n, 3), (n, 3), both single)."""
    pa, single_a = points(a, names[0])
    pb, single_b = points(b, names[1])
    if len(pa) != len(pb):
        raise InvalidPointError(
            f"{names[0]} and {names[1]} must have the same number of points, got {len(pa)} and {len(pb)}")
    return pa, pb, single_a and single_b


def one_point(p, name: str) -> np.ndarray:
    """A single ``(3,)`` point (``(1, 3)`` is taken too) -> (1, 3) float64."""
    arr, _ = points(p, name)
    if len(arr) != 1:
        raise InvalidPointError(f"{name} must be one point of shape (3,), got {len(arr)} points")
    return arr


def real(x, name: str) -> float:
    """A real number (int or float, numpy scalars included; not bool) -> float."""
    t = type(x)
    if t is float or t is int:  # the common case, without the ABC check
        return float(x)
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, numbers.Real):
        raise InvalidArgumentError(f"{name} must be a real number, got {x!r} ({type(x).__name__})")
    return float(x)


def non_negative(x, name: str, allow_inf: bool = True) -> float:
    """A real number >= 0 (inf allowed unless ``allow_inf`` is False); NaN refused."""
    if type(x) is float and 0.0 <= x < math.inf:  # the common case
        return x
    v = real(x, name)
    if not v >= 0.0 or (not allow_inf and math.isinf(v)):
        want = ">= 0 (inf allowed)" if allow_inf else "finite and >= 0"
        raise InvalidArgumentError(f"{name} must be {want}, got {x!r}")
    return v


def positive_finite(x, name: str) -> float:
    """A finite real number > 0."""
    v = real(x, name)
    if not (math.isfinite(v) and v > 0.0):
        raise InvalidArgumentError(f"{name} must be a finite number > 0, got {x!r}")
    return v


def finite(x, name: str) -> float:
    """A finite real number."""
    v = real(x, name)
    if not math.isfinite(v):
        raise InvalidArgumentError(f"{name} must be a finite number, got {x!r}")
    return v


def count(n, name: str, maximum: int) -> int:
    """An int in [0, maximum] (not bool)."""
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)):
        raise InvalidArgumentError(f"{name} must be an int, got {n!r} ({type(n).__name__})")
    if not 0 <= n <= maximum:
        raise InvalidArgumentError(f"{name} must be in [0, {maximum}], got {n!r}")
    return int(n)


def rng(g, name: str = "rng") -> np.random.Generator:
    if not isinstance(g, np.random.Generator):
        raise InvalidArgumentError(f"{name} must be a numpy.random.Generator, got {type(g).__name__}")
    return g


def step_lengths(pa: np.ndarray, pb: np.ndarray, maximum: float, names: tuple[str, str] = ("start", "end")) -> None:
    """Refuse any pair (n, 3), (n, 3) whose xy distance exceeds ``maximum`` m (before any walking)."""
    i, length = K.longest_xy(pa, pb)
    if length > maximum:
        raise InvalidArgumentError(
            f"{names[0]} -> {names[1]} (row {i}) is {length:.6g} m long in xy; a step must be at most "
            f"{maximum:g} m (navmesh.navmesh.MAX_STEP_LENGTH): split longer moves")
