"""Left/right mirroring of finished library trajectories.

The reflection is ``y -> -y`` in the robot's start frame. Library trajectories start at
the world origin heading +x with terrains that vary along x only (plus a plane), so the
start frame's x-z plane is the world plane ``y = y0`` through the first COM position
(which keeps the first trunk origin in place too, and makes mirroring an involution).
With ``S = diag(1, -1, 1)``:

* points, velocities and forces (polar vectors): ``v -> S v`` (positions about ``y0``); the
  COM is reflected and the trunk origin rebuilt from it with the robot's own COM offset
  (1.8 mm off the mid-plane in the URDF), so the dynamics stay exact;
* rotations: ``R -> S R S``; angular velocity is an axial vector, ``w -> -S w``
  (``(-wx, wy, -wz)``), and so is a quaternion's vector part: ``(x, y, z, w) -> (-x, y, -z, w)``;
* legs swap sides: FR <-> FL and RR <-> RL (every per-leg array);
* the command ``(vx, vy, yaw rate) -> (vx, -vy, -yaw rate)``;
* the gait phase shifts by half a cycle where the swap exchanges the legs' phase offsets
  (walk, trot, pace), so contacts still follow ``(phase - offset_j) mod 1 < duty``;
* the terrain's plane slope ``b`` (along y) changes sign; height samples are recomputed
  on the mirrored terrain at the same local offsets (x along heading, y left).

The SRBD model is reflection-invariant up to the URDF's small asymmetries (COM 1.8 mm
off the mid-plane, inertia products below 1e-3 kg m^2), so a mirrored trajectory passes
:func:`armp_nav.trajopt.check.check_motion` unless a foot sat within those millimetres of
its kinematic box; the builder re-checks every mirrored trajectory and drops any that fails.
"""

from __future__ import annotations

import numpy as np

from armp_nav.errors import InvalidConfigError
from armp_nav.geometry import quat_to_matrix
from armp_nav.robot import aliengo
from armp_nav.trajopt.gaits import GAITS
from armp_nav.trajopt.terrain import Terrain

LEG_SWAP = np.array([1, 0, 3, 2])
"""Leg permutation of the reflection: FR <-> FL, RR <-> RL."""

_S = np.array([1.0, -1.0, 1.0])


def phase_shift(gait: str) -> float:
    """Phase shift that keeps a mirrored schedule consistent with the gait's offsets."""
    if gait not in GAITS:
        return 0.0  # jump: all legs together
    off = np.asarray(GAITS[gait].offsets)
    for shift in (0.0, 0.5):
        if np.allclose((off[LEG_SWAP] - off - shift + 0.5) % 1.0 - 0.5, 0.0):
            return shift
    raise InvalidConfigError(f"gait {gait!r} has no mirror phase shift")  # pragma: no cover


def mirror_terrain(terrain: Terrain, y0: float = 0.0) -> Terrain:
    """The terrain reflected about the world plane ``y = y0``."""
    a, b = terrain.slope
    if b != 0.0 and abs(y0) > 1e-12:
        raise InvalidConfigError("mirroring a terrain sloped along y needs y0 = 0")
    return Terrain(terrain.kind, (a, -b), terrain.edges, terrain.rises, terrain.forbidden)


def mirror_frames(frames: dict[str, np.ndarray], terrain: Terrain, gait_names,
                  terrain_offsets: np.ndarray) -> tuple[dict[str, np.ndarray], Terrain]:
    """Mirror one trajectory's frames (library keys, (T, ...) arrays, world frame).

    Returns ``(frames, terrain)`` of the mirrored trajectory. Keys it does not know are
    copied unchanged. Raises :class:`InvalidConfigError` if the trajectory does not start
    heading along +x (the start frame must be the world frame up to a y offset).
    """
    R0 = quat_to_matrix(frames["base_quat"][0])
    yaw0 = float(np.arctan2(R0[1, 0], R0[0, 0]))
    if abs(yaw0) > 1e-3:
        raise InvalidConfigError(f"mirroring needs a trajectory that starts heading +x, got yaw {yaw0:.4f} rad")
    out = dict(frames)

    def point(p):
        q = np.asarray(p, dtype=float) * _S
        q[..., 1] += 2.0 * y0
        return q

    # reflect the COM (where the dynamics live), then hang the trunk origin off it with the
    # robot's real, slightly asymmetric COM offset
    c_off = aliengo().com_offset
    R = quat_to_matrix(frames["base_quat"])
    w = np.asarray(frames["base_angvel"], dtype=float)
    com = np.asarray(frames["base_pos"], dtype=float) + R @ c_off
    y0 = float(com[0, 1])  # the plane through the first COM: mirroring twice is the identity
    v_com = np.asarray(frames["base_vel"], dtype=float) + np.cross(w, R @ c_off)
    quat = np.asarray(frames["base_quat"], dtype=float) * np.array([-1.0, 1.0, -1.0, 1.0])
    R_m = quat_to_matrix(quat)
    w_m = -w * _S
    out["base_quat"] = quat
    out["base_angvel"] = w_m
    out["base_pos"] = point(com) - R_m @ c_off
    out["base_vel"] = v_com * _S - np.cross(w_m, R_m @ c_off)
    out["feet_pos"] = point(frames["feet_pos"])[:, LEG_SWAP]
    for key in ("feet_vel", "feet_force"):
        if key in frames:
            out[key] = (np.asarray(frames[key], dtype=float) * _S)[:, LEG_SWAP]
    out["contacts"] = np.asarray(frames["contacts"])[:, LEG_SWAP]
    if "command" in frames:
        out["command"] = np.asarray(frames["command"], dtype=float) * np.array([1.0, -1.0, -1.0])
    if "phase" in frames and "gait" in frames:
        shifts = np.array([phase_shift(str(g)) for g in gait_names])
        out["phase"] = np.round((np.asarray(frames["phase"]) + shifts[np.asarray(frames["gait"])]) % 1.0, 9) % 1.0
    terrain_m = mirror_terrain(terrain, y0)
    if "terrain_heights" in frames:
        out["terrain_heights"] = terrain_samples(out["base_pos"], out["base_quat"], terrain_m, terrain_offsets)
    return out, terrain_m


def terrain_samples(base_pos: np.ndarray, base_quat: np.ndarray, terrain: Terrain,
                    offsets: np.ndarray) -> np.ndarray:
    """(T, S) terrain height minus the base's ground height at ``offsets (S, 2)`` of the local
    frame (origin under the base, x along the heading, y left)."""
    R = quat_to_matrix(base_quat)
    yaw = np.arctan2(R[:, 1, 0], R[:, 0, 0])
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    base = np.asarray(base_pos, dtype=float)
    pts = base[:, None, :2] + np.stack([c * offsets[:, 0] - s * offsets[:, 1],
                                        s * offsets[:, 0] + c * offsets[:, 1]], -1)
    return terrain.height(pts) - terrain.height(base[:, :2])[:, None]
