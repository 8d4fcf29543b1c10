"""Jumps: the library's jump over the box as a target speed profile.

The network takes the library's jump when its trajectory input shows the jump's
speed burst: teacher-forced on a library jump it reproduces the take-off, the
hop onto the box top and the hop off (the trajectory samples 1 s ahead carry the
1.3-1.7 m/s burst from a second before take-off). A command's target at a steady
walking speed shows none, so the network climbs the box as it climbs a stair of
the same rise. This module gives the target that burst:

* :func:`jump_template` — from a library, the mean forward speed of its jumps
  frame by frame around the take-off (the first frame with all feet in the air),
  where they take off relative to the box's front edge, and the boxes' sizes;
  training stores it in the model's manifest (``manifest["jump"]``);
* :func:`find_box` — from the planner's forward terrain probes, a box like the
  library's ahead (a rise, then a drop back within the library's depth);
* :meth:`JumpTemplate.speeds` — the target speed at given frames of a jump whose
  take-off frame is known; the planner times the take-off from the robot's distance
  to the edge and its commanded speed, and lays its target along the heading (or
  the path) at these speeds. The motion itself is the network's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from armp_nav.motion.features import DT, PROBE_AHEAD

BEFORE = 9
"""Frames of the template before take-off (where the library's jumps leave the approach speed)."""
AFTER = 45
"""Frames after take-off (the hop onto the box, the hop off and the landing)."""
MIN_RISE = 0.08
"""m: a probe this far above the one under the base is on an obstacle."""


@dataclass(frozen=True)
class JumpTemplate:
    """The library's mean jump. speed (U,) m/s forward at frames ``first .. first + U - 1``
    relative to take-off; takeoff_m : base position at take-off minus the box's front
    edge, along the jump (negative: before it); height, depth : (min, max) of the
    library's boxes, m; n : jumps averaged."""

    speed: np.ndarray
    first: int
    takeoff_m: float
    height: tuple[float, float]
    depth: tuple[float, float]
    n: int

    def to_dict(self) -> dict:
        return {"speed": [round(float(v), 5) for v in self.speed], "first": int(self.first),
                "takeoff_m": round(float(self.takeoff_m), 5), "height": [float(h) for h in self.height],
                "depth": [float(d) for d in self.depth], "n": int(self.n)}

    @classmethod
    def from_dict(cls, d: dict) -> "JumpTemplate":
        return cls(np.asarray(d["speed"], dtype=float), int(d["first"]), float(d["takeoff_m"]),
                   tuple(d["height"]), tuple(d["depth"]), int(d["n"]))

    @property
    def last(self) -> int:
        """Frame (relative to take-off) after the template's last."""
        return self.first + len(self.speed)

    def speeds(self, rel: np.ndarray, cruise: float) -> np.ndarray:
        """Target speed at frames ``rel`` relative to take-off: the template inside it,
        ``cruise`` (the commanded speed) outside."""
        rel = np.asarray(rel)
        k = np.round(rel).astype(np.int64) - self.first
        inside = (k >= 0) & (k < len(self.speed))
        return np.where(inside, self.speed[np.clip(k, 0, len(self.speed) - 1)], cruise)

    @property
    def run_up_m(self) -> float:
        """m covered at the template's speeds from its first frame to the take-off."""
        return float(self.speed[:-self.first].sum() * DT)

    def box_limits(self) -> np.ndarray:
        """(4,) the heights and depths (lo, hi, lo, hi, m) of boxes like the library's
        (within 25 % of its range): what :func:`find_box` jumps."""
        return np.array([0.75 * self.height[0], 1.25 * self.height[1], 0.75 * self.depth[0], 1.25 * self.depth[1]])


def jump_template(library, before: int = BEFORE, after: int = AFTER) -> JumpTemplate | None:
    """The mean jump of ``library``'s trajectories over a box (None when it has none):
    forward speed (the smoothed planar velocity the features use, along the box's
    normal, +x in the library) frame by frame from ``before`` frames before the first
    all-feet-in-the-air frame to ``after`` frames after it. Mirrored copies are left
    out (they repeat their original)."""
    from armp_nav.motion.dataset import smooth_velocity

    A = library.arrays
    tid = np.asarray(A["traj_id"])
    rows, takeoff, heights, depths = [], [], [], []
    for t, m in enumerate(library.meta):
        ter = m.get("terrain") or {}
        if ter.get("kind") != "box" or m.get("mirrored"):
            continue
        sel = np.nonzero(tid == t)[0]
        flight = np.nonzero(np.asarray(A["contacts"])[sel].sum(1) == 0)[0]
        if flight.size == 0:
            continue
        f0 = int(flight[0])
        v = smooth_velocity(np.asarray(A["base_vel"], dtype=float)[sel, :2], tid[sel])[:, 0]
        k = np.clip(f0 + np.arange(-before, after), 0, len(sel) - 1)  # a jump from rest: its first frames repeat
        rows.append(v[k])
        e0, e1 = ter["edges"][:2]
        takeoff.append(float(A["base_pos"][sel[f0], 0]) - e0)
        heights.append(abs(float(ter["rises"][0])))
        depths.append(e1 - e0)
    if not rows:
        return None
    return JumpTemplate(np.mean(rows, 0), -before, float(np.mean(takeoff)), (min(heights), max(heights)),
                        (min(depths), max(depths)), len(rows))


def find_box(probe_z: np.ndarray, template: JumpTemplate) -> np.ndarray:
    """(n,) distance (m, along the heading) from the base to the front edge of a box
    like ``template``'s seen by the forward probes, NaN where there is none.

    probe_z : (n, P) world terrain heights at ``PROBE_AHEAD``. A box: the first probe
    ``MIN_RISE`` above the one under the base starts it, the next one back within
    ``MIN_RISE`` of the base's ends it; its height (the highest probe between) and
    depth (between the two edges, each halfway between its probes) must fit the
    template. A rise without its drop in view is not (yet) a box: a stair."""
    z = np.ascontiguousarray(probe_z, dtype=float)
    out = np.full(z.shape[0], np.nan)
    if z.ndim == 2 and z.shape[1] == len(PROBE_AHEAD):
        _find_box(z, PROBE_AHEAD, MIN_RISE, *template.box_limits(), out)
    return out


@njit(cache=True)
def _find_box(z, ahead, min_rise, h_lo, h_hi, d_lo, d_hi, out):
    """:func:`find_box` into ``out (n,)`` (left as it is where there is no box)."""
    step = ahead[1] - ahead[0]
    P = z.shape[1]
    for i in range(z.shape[0]):
        z0 = z[i, 0]
        a = -1
        ok = np.isfinite(z0)
        for p in range(P):
            if not np.isfinite(z[i, p]):
                ok = False
            elif a < 0 and z[i, p] - z0 >= min_rise:
                a = p
        if not ok or a <= 0:
            continue
        b = -1
        height = -np.inf
        for p in range(a, P):
            if z[i, p] - z0 < min_rise:
                b = p
                break
            height = max(height, z[i, p] - z0)
        if b < 0:
            continue
        depth = (b - a) * step
        if h_lo <= height <= h_hi and d_lo <= depth <= d_hi:
            out[i] = ahead[a] - 0.5 * step


@njit(cache=True)
def plan_jumps(probe_z, ahead, min_rise, limits, cruise, t0, on, now, first, last, takeoff_m, run_up_m, dt,
               horizon):
    """The planner's jump bookkeeping for one frame (:meth:`ARMP._jump_targets`), in place:
    ``t0 (n,)`` the take-off frame (NaN: none), ``on (n,)`` committed. A robot walking
    straight (``cruise (n,)`` its speed, NaN: not straight, below 0.1 m/s: no jump)
    that is not committed looks for a box (:func:`_find_box` on ``probe_z``) and plans
    its take-off so that the template's run-up ends at ``takeoff_m`` from the edge; it
    commits once the template starts. A committed robot keeps its ``t0`` until the
    template's end (``last`` frames after take-off) or until it stops walking straight.
    Returns how many robots have template frames inside the ``horizon``."""
    n = t0.shape[0]
    edge = np.empty(1)
    active = 0
    for i in range(n):
        ok = np.isfinite(cruise[i]) and cruise[i] >= 0.1
        if on[i] and not (ok and now - t0[i] < last):
            on[i] = False
        if not on[i]:
            t0[i] = np.nan
            if ok:
                edge[0] = np.nan
                _find_box(probe_z[i:i + 1], ahead, min_rise, limits[0], limits[1], limits[2], limits[3], edge)
                if np.isfinite(edge[0]):
                    t0[i] = now + (edge[0] + takeoff_m - run_up_m) / cruise[i] / dt - first
                    on[i] = t0[i] + first - now <= 0
        if np.isfinite(t0[i]) and t0[i] + first - now <= horizon:
            active += 1
    return active


__all__ = ["JumpTemplate", "jump_template", "find_box", "plan_jumps", "BEFORE", "AFTER", "MIN_RISE"]
