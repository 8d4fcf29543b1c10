"""Motion library (npz, :mod:`armp_nav.trajopt.library`) -> training pairs (X, Y).

The helpers here (:func:`ground_ref`, :func:`terrain_points`, :func:`traj_blocks`,
:func:`smooth_velocity`) compute the features the run-time planner's kernels compute
on the navmesh (what both share, the layout, ``SMOOTH_FRAMES`` and ``heading_vec``,
lives in :mod:`.features`; the planner imports nothing from here). Terrain heights come from the
library's terrain description (``Library.terrain(i).height``), which gives the
exact height under any point; at run time they come from the navmesh.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from armp_nav.errors import LibraryFileError
from armp_nav.geometry import quat_to_matrix
from armp_nav.motion import frames as fr
from armp_nav.motion.features import (
    FUTURE_OFFSETS, GROUND_SAMPLES, INPUT, OUTPUT, PROBE_AHEAD, SAMPLE_OFFSETS, SMOOTH_FRAMES, STATE, TERRAIN_LATERAL,
    heading_vec,
)

HeightFn = Callable[[np.ndarray], np.ndarray]
"""(..., 2) world xy -> (...,) terrain height (NaN where unknown)."""


def ground_ref(height: HeightFn, base_xy: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(n,) mean terrain height over ``GROUND_SAMPLES`` on the heading line under the base.

    base_xy : (n, 2) world; yaw : (n,). Unknown (NaN) samples are skipped; all NaN -> NaN.
    """
    pts = base_xy[:, None, :] + GROUND_SAMPLES[None, :, None] * heading_vec(yaw)[:, None, :]
    h = height(pts)
    ok = np.isfinite(h)
    cnt = ok.sum(1)
    return np.where(cnt > 0, np.where(ok, h, 0.0).sum(1) / np.maximum(cnt, 1), np.nan)


def probe_points(base_xy: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(n, P, 2) world xy of the forward terrain probes (``PROBE_AHEAD`` on the heading line).

    base_xy : (n, 2) world; yaw : (n,).
    """
    return base_xy[:, None, :] + PROBE_AHEAD[None, :, None] * heading_vec(yaw)[:, None, :]


def terrain_points(pos: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """(n, K, 3, 2) world xy of the right / centre / left terrain samples.

    pos : (n, K, 2) world sample positions; dirs : (n, K, 2) world unit headings.
    """
    left = np.stack([-dirs[..., 1], dirs[..., 0]], -1)
    return pos[:, :, None, :] + TERRAIN_LATERAL[None, None, :, None] * left[:, :, None, :]


def traj_blocks(origin: np.ndarray, yaw: np.ndarray, pos: np.ndarray, dirs: np.ndarray,
                vel: np.ndarray, heights: np.ndarray) -> dict[str, np.ndarray]:
    """The trajectory input blocks in the local frames ``(origin (n, 3), yaw (n,))``.

    pos, dirs, vel : (n, K, 2) world; heights : (n, K, 3) world terrain z at
    :func:`terrain_points`. Returns {traj_pos, traj_dir, traj_vel, traj_speed, traj_terrain}.
    """
    n = len(yaw)
    neg = -yaw
    return {
        "traj_pos": fr.rot2(pos - origin[:, None, :2], neg).reshape(n, -1),
        "traj_dir": fr.rot2(dirs, neg).reshape(n, -1),
        "traj_vel": fr.rot2(vel, neg).reshape(n, -1),
        "traj_speed": np.linalg.norm(vel, axis=-1),
        "traj_terrain": (heights - origin[:, None, None, 2]).reshape(n, -1),
    }


def smooth_velocity(v: np.ndarray, traj: np.ndarray, width: int = SMOOTH_FRAMES) -> np.ndarray:
    """Centred moving average of ``v (N, d)`` within each trajectory (edges use the frames present)."""
    out = np.empty_like(v)
    h = width // 2
    for t in np.unique(traj):
        idx = np.nonzero(traj == t)[0]
        x = v[idx]
        c = np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(x, 0)])
        i = np.arange(len(x))
        lo, hi = np.maximum(i - h, 0), np.minimum(i + h + 1, len(x))
        out[idx] = (c[hi] - c[lo]) / (hi - lo)[:, None]
    return out


@dataclass
class Dataset:
    """Training pairs. X : (n, INPUT.size); Y : (n, OUTPUT.size); traj, frame : (n,) int."""

    X: np.ndarray
    Y: np.ndarray
    traj: np.ndarray
    frame: np.ndarray
    mirrored: np.ndarray  # (n,) bool

    def __len__(self) -> int:
        return self.X.shape[0]

    def subset(self, mask: np.ndarray) -> "Dataset":
        return Dataset(self.X[mask], self.Y[mask], self.traj[mask], self.frame[mask], self.mirrored[mask])


def library_pairs(arrays: dict[str, np.ndarray], heights: dict[int, HeightFn]) -> Dataset:
    """(X, Y) for every frame i whose successor i + 1 is in the same trajectory.

    arrays : library arrays (``base_pos``, ``base_quat``, ``base_vel``, ``base_angvel``,
    ``feet_pos``, ``feet_vel``, ``contacts``, ``traj_id``); heights : trajectory id ->
    terrain height function. Trajectory samples beyond a trajectory's ends are clamped
    to its first / last frame.
    """
    need = ("base_pos", "base_quat", "base_vel", "base_angvel", "feet_pos", "feet_vel", "contacts", "traj_id")
    missing = [k for k in need if k not in arrays]
    if missing:
        raise LibraryFileError(f"library arrays lack {missing}; a format-1 library has {list(need)}")
    tid = np.asarray(arrays["traj_id"])
    N = len(tid)
    if N == 0:
        raise LibraryFileError("library holds no frames")
    rot = quat_to_matrix(arrays["base_quat"])
    yaw = np.unwrap(fr.heading_of(rot))
    base = np.asarray(arrays["base_pos"], dtype=float)
    vel_s = smooth_velocity(np.asarray(arrays["base_vel"], dtype=float)[:, :2], tid)
    ground = np.empty(N)
    for t in np.unique(tid):
        sel = tid == t
        if int(t) not in heights:
            raise LibraryFileError(f"no terrain for trajectory {int(t)}")
        ground[sel] = ground_ref(heights[int(t)], base[sel, :2], yaw[sel])
    origin = np.concatenate([base[:, :2], ground[:, None]], -1)
    world = dict(base_pos=base, base_rot=rot, base_vel=arrays["base_vel"], base_angvel=arrays["base_angvel"],
                 feet_pos=arrays["feet_pos"], feet_vel=arrays["feet_vel"], contacts=arrays["contacts"])
    state = fr.encode_state(world, origin, yaw)  # (N, 41), each frame in its own local frame

    first = np.zeros(N, dtype=np.int64)
    last = np.zeros(N, dtype=np.int64)
    for t in np.unique(tid):
        idx = np.nonzero(tid == t)[0]
        first[idx], last[idx] = idx[0], idx[-1]
    i = np.nonzero(np.arange(N) < last)[0]  # frames with a successor
    j = i + 1

    def samples(at: np.ndarray, offsets: np.ndarray) -> np.ndarray:
        return np.clip(at[:, None] + offsets[None, :], first[at, None], last[at, None])

    si = samples(i, SAMPLE_OFFSETS)  # (n, K)
    dirs = heading_vec(yaw[si])
    pos = base[si, :2]
    h = np.empty(si.shape + (3,))
    pts = terrain_points(pos, dirs)
    for t in np.unique(tid[i]):
        rows = tid[i] == t
        h[rows] = heights[int(t)](pts[rows])
    ppts = probe_points(base[i, :2], yaw[i])
    probe = np.empty(ppts.shape[:2])
    for t in np.unique(tid[i]):
        rows = tid[i] == t
        probe[rows] = heights[int(t)](ppts[rows])
    X = INPUT.pack({**_state_parts(state[i]),
                    **traj_blocks(origin[i], yaw[i], pos, dirs, vel_s[si], h),
                    "probe_terrain": probe - origin[i, 2:3]})

    sj = samples(j, FUTURE_OFFSETS)
    fut = traj_blocks(origin[j], yaw[j], base[sj, :2], heading_vec(yaw[sj]), vel_s[sj],
                      np.zeros(sj.shape + (3,)))
    d_xy = fr.rot2((origin[j, :2] - origin[i, :2])[:, None, :], -yaw[i])[:, 0]
    Y = OUTPUT.pack({**_state_parts(state[j]),
                     "delta": np.concatenate([d_xy, (yaw[j] - yaw[i])[:, None]], -1),
                     "future_pos": fut["traj_pos"], "future_dir": fut["traj_dir"], "future_vel": fut["traj_vel"]})
    return Dataset(X, Y, tid[i], i, np.zeros(len(i), dtype=bool))


def _state_parts(state: np.ndarray) -> dict[str, np.ndarray]:
    return {b.name: STATE.get(state, b.name) for b in STATE.blocks}


def build_dataset(library, mirror: bool = True) -> Dataset:
    """Pairs from a loaded :class:`~armp_nav.trajopt.library.Library`, plus their
    left/right mirror images when ``mirror`` and the library holds none of its own
    (a library built with ``LibraryConfig.mirror`` stores them as trajectories with
    ``mirrored_of``). ``traj`` of every pair is its group: the original trajectory's
    id, so that a validation split by trajectory keeps an original and its mirror together."""
    heights = {i: library.terrain(i).height for i in range(len(library.meta))}
    ds = library_pairs(library.arrays, heights)
    group = np.array([m["mirrored_of"] if m.get("mirrored") else i for i, m in enumerate(library.meta)])
    ds.mirrored = np.array([bool(m.get("mirrored")) for m in library.meta])[ds.traj]
    ds.traj = group[ds.traj]
    if not mirror or ds.mirrored.any():
        return ds
    return Dataset(np.concatenate([ds.X, INPUT.mirror(ds.X)]), np.concatenate([ds.Y, OUTPUT.mirror(ds.Y)]),
                   np.concatenate([ds.traj, ds.traj]), np.concatenate([ds.frame, ds.frame]),
                   np.concatenate([ds.mirrored, np.ones(len(ds), dtype=bool)]))


def split_by_trajectory(traj: np.ndarray, frame: np.ndarray, val_fraction: float,
                        rng: np.random.Generator) -> np.ndarray:
    """(n,) bool validation mask: whole trajectories, drawn at random until about
    ``val_fraction`` of the frames are held out (at least one trajectory, never all).
    With a single trajectory its last ``val_fraction`` of frames is held out instead."""
    ids, counts = np.unique(traj, return_counts=True)
    if len(ids) == 1:
        return frame >= np.quantile(frame, 1.0 - val_fraction)
    perm = rng.permutation(len(ids))
    chosen, total = [], 0
    for k in perm[:-1]:
        if chosen and total + counts[k] > val_fraction * len(traj) * 1.5:
            continue
        chosen.append(ids[k])
        total += counts[k]
        if total >= val_fraction * len(traj):
            break
    return np.isin(traj, chosen)


__all__ = ["Dataset", "build_dataset", "library_pairs", "split_by_trajectory", "ground_ref", "terrain_points",
           "probe_points",
           "traj_blocks", "smooth_velocity", "heading_vec", "SMOOTH_FRAMES"]
