"""Gaits as contact schedules.

A schedule is ``contacts (K, 4) bool`` (leg order FR, FL, RR, RL) over the K knots
of a window plus ``phase (K,)`` in [0, 1), the gait phase at each knot. Periodic
gaits are given by per-leg phase offsets and a duty factor: leg ``j`` is in stance
while ``(phase - offset_j) mod 1 < duty``. Walk, trot, pace and bound have all four
feet down at phase 0 (their duty exceeds the offset gap), so windows that join
another gait start and end at phase 0; the pronk's flight phase is the point.

The jump is not periodic: :func:`jump_schedule` is stance - flight - stance -
flight - stance (two hops: the first carries the front feet over the obstacle,
the second the hind feet; see :mod:`armp_nav.trajopt.library`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from armp_nav.errors import InvalidConfigError


@dataclass(frozen=True)
class Gait:
    name: str
    offsets: tuple[float, float, float, float]  # FR, FL, RR, RL
    duty: float


GAITS: dict[str, Gait] = {
    "stand": Gait("stand", (0.0, 0.0, 0.0, 0.0), 1.0),
    "walk": Gait("walk", (0.75, 0.25, 0.5, 0.0), 0.8),
    "trot": Gait("trot", (0.0, 0.5, 0.5, 0.0), 0.6),
    "pace": Gait("pace", (0.0, 0.5, 0.0, 0.5), 0.6),
    "bound": Gait("bound", (0.0, 0.0, 0.5, 0.5), 0.6),
    "pronk": Gait("pronk", (0.0, 0.0, 0.0, 0.0), 0.55),
}
"""Periodic gaits by name. ``jump`` is the extra non-periodic schedule."""

GAIT_NAMES: tuple[str, ...] = tuple(GAITS) + ("jump",)


def get_gait(name: str) -> Gait:
    if name not in GAITS:
        raise InvalidConfigError(f"gait must be one of {sorted(GAITS)}, got {name!r}")
    return GAITS[name]


def periodic_schedule(gait: str, freq: float, n_knots: int, dt: float,
                      phase0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """contacts (n_knots, 4) bool, phase (n_knots,) for a periodic gait at ``freq`` Hz."""
    g = get_gait(gait)
    if not freq > 0:
        raise InvalidConfigError(f"gait frequency must be > 0 Hz, got {freq}")
    phase = (phase0 + freq * dt * np.arange(n_knots)) % 1.0
    # round to kill float noise so schedules of equal windows are bit-identical
    rel = np.round((phase[:, None] - np.asarray(g.offsets)[None]) % 1.0, 9) % 1.0
    contacts = rel < g.duty - 1e-9
    return contacts, np.round(phase, 9)


def jump_schedule(dt: float, stance: float = 0.3, flight: float = 0.3,
                  mid_stance: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """Two-hop jump: stance, flight, stance, flight, stance (all four legs together)."""
    ns, nf, nm = (int(round(t / dt)) for t in (stance, flight, mid_stance))
    seq = [True] * ns + [False] * nf + [True] * nm + [False] * nf + [True] * ns + [True]
    contacts = np.repeat(np.array(seq)[:, None], 4, axis=1)
    phase = np.linspace(0.0, 1.0, len(seq), endpoint=False)
    return contacts, np.round(phase, 9)


def phases_of(contacts: np.ndarray) -> list[list[tuple[int, int, bool]]]:
    """Per leg, the runs ``(start, stop, is_stance)`` of equal contact over the knots."""
    out = []
    for j in range(contacts.shape[1]):
        c = contacts[:, j]
        runs, start = [], 0
        for k in range(1, len(c) + 1):
            if k == len(c) or c[k] != c[start]:
                runs.append((start, k, bool(c[start])))
                start = k
        out.append(runs)
    return out
