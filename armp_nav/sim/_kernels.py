"""Compiled (numba) pieces of one environment step, for ``n`` agents at once.

The environment has one step path: a single env is the batch of one, so what
numpy would spend on (1, k) arrays per call is spent here once per kernel.  Each
kernel is a loop over the agents doing the arithmetic the numpy formulation does,
in the same order (IEEE doubles, no fast-math), so a batch of ``n`` and ``n``
batches of one give the same bits.  Outputs are written into arrays the caller
allocates.  Compiled on first use and cached on disk.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_JIT = dict(cache=True, nogil=True, error_model="numpy")  # IEEE division (x / 0 -> inf / nan), as numpy
_PI = math.pi
_TWO_PI = 2 * math.pi


@numba.njit(**_JIT)
def wrap(a):
    """``(a + pi) % (2 pi) - pi`` (Python's / numpy's floored modulo)."""
    return (a + _PI) % _TWO_PI - _PI


@numba.njit(**_JIT)
def step_reward(prev_distance, distance, success, slack, success_reward):
    """habitat-baselines' PointNav reward for one step:
    ``slack + (prev_distance - distance) + success_reward * success``."""
    return slack + (prev_distance - distance) + success_reward * (1.0 if success else 0.0)


# ---------------------------------------------------------------------- actions
@numba.njit(**_JIT)
def clip_unit(a, out):
    """``out = clip(a, -1, 1)`` for a finite ``a`` (n, d); returns the flat index of the
    first NaN / inf entry (``out`` then unspecified), else -1."""
    n, d = a.shape
    for i in range(n):
        for j in range(d):
            x = a[i, j]
            if not math.isfinite(x):
                return i * d + j
            out[i, j] = min(max(x, -1.0), 1.0)
    return -1


@numba.njit(**_JIT)
def velocity_command(u, lo, span, min_speed, velocity, stop):
    """Habitat's VelocityAction: ``v = lo + (u + 1) / 2 * (hi - lo)`` per column of ``u``
    (n, 3) in [-1, 1]; STOP (and ``v = 0``) where every ``|v|`` is below ``min_speed``."""
    for i in range(u.shape[0]):
        still = True
        for j in range(3):
            v = lo[j] + (u[i, j] + 1.0) * 0.5 * span[j]
            velocity[i, j] = v
            if not abs(v) < min_speed[j]:
                still = False
        stop[i] = still
        if still:
            velocity[i, 0] = velocity[i, 1] = velocity[i, 2] = 0.0


@numba.njit(**_JIT)
def waypoint_command(u, scale, min_distance, waypoint, stop):
    """Waypoint ``u * scale`` (n, 2) metres in the robot frame; STOP (and NaN) when it is
    closer than ``min_distance``."""
    for i in range(u.shape[0]):
        x, y = u[i, 0] * scale, u[i, 1] * scale
        s = math.sqrt(x * x + y * y) < min_distance
        stop[i] = s
        waypoint[i, 0] = np.nan if s else x
        waypoint[i, 1] = np.nan if s else y


@numba.njit(**_JIT)
def discrete_command(a, forward_speed, turn_rate, velocity, stop):
    """STOP (0), MOVE_FORWARD (1), TURN_LEFT (2), TURN_RIGHT (3) as body velocities."""
    for i in range(a.shape[0]):
        k = a[i]
        velocity[i, 0] = forward_speed if k == 1 else 0.0
        velocity[i, 1] = 0.0
        velocity[i, 2] = turn_rate if k == 2 else (-turn_rate if k == 3 else 0.0)
        stop[i] = k == 0


# ---------------------------------------------------------------------- motion
@numba.njit(**_JIT)
def commanded_target(position, yaw, velocity, waypoint, bearing, stop, duration, waypoint_speed, target, new_yaw):
    """Where each command puts its robot without obstacles (Habitat's integration):
    velocity: translate ``v * duration`` in the current heading, then turn; waypoint
    (a finite ``waypoint`` row, robot frame): move toward it at most ``waypoint_speed *
    duration`` and face it (``bearing``, its direction, rad); STOP: stay.  ``target`` (n, 3) keeps the start's z;
    ``new_yaw`` (n,) wrapped.  Returns the number of STOPped robots."""
    t = duration
    stopped = 0
    for i in range(position.shape[0]):
        px, py, pz = position[i, 0], position[i, 1], position[i, 2]
        y = yaw[i]
        if stop[i]:
            target[i, 0], target[i, 1], target[i, 2] = px, py, pz
            new_yaw[i] = wrap(y)
            stopped += 1
            continue
        wx, wy = waypoint[i, 0], waypoint[i, 1]
        if wx == wx:  # a waypoint
            dist = math.sqrt(wx * wx + wy * wy)
            scale = min(1.0, waypoint_speed * t / max(dist, 1e-12))
            lx, ly = wx * scale, wy * scale
            ny = y + bearing[i]
        else:
            lx, ly = velocity[i, 0] * t, velocity[i, 1] * t
            ny = y + velocity[i, 2] * t
        c, s = math.cos(y), math.sin(y)
        target[i, 0] = px + (c * lx - s * ly)
        target[i, 1] = py + (s * lx + c * ly)
        target[i, 2] = pz + 0.0
        new_yaw[i] = wrap(ny)
    return stopped


@numba.njit(**_JIT)
def collided(start, target, filtered, eps, out):
    """habitat-sim's ``step_filter`` rule, horizontally: the step collided when
    ``|filtered - start|^2 + eps < |target - start|^2``."""
    for i in range(start.shape[0]):
        bx, by = target[i, 0] - start[i, 0], target[i, 1] - start[i, 1]
        ax, ay = filtered[i, 0] - start[i, 0], filtered[i, 1] - start[i, 1]
        out[i] = (ax * ax + ay * ay) + eps < (bx * bx + by * by)


@numba.njit(**_JIT)
def stance_pose(position, yaw, base_height, nominal_joints, base_pos, base_quat, joints, contacts):
    """The nominal stance over ground points ``position`` (n, 3) facing ``yaw``: trunk
    ``base_height`` above them, upright, rotated about +z; nominal joints, feet down."""
    for i in range(position.shape[0]):
        base_pos[i, 0] = position[i, 0]
        base_pos[i, 1] = position[i, 1]
        base_pos[i, 2] = position[i, 2] + base_height
        half = yaw[i] / 2
        base_quat[i, 0] = 0.0
        base_quat[i, 1] = 0.0
        base_quat[i, 2] = math.sin(half)
        base_quat[i, 3] = math.cos(half)
        for j in range(12):
            joints[i, j] = nominal_joints[j]
        for j in range(4):
            contacts[i, j] = True


@numba.njit(**_JIT)
def teleport_land(start, target, filtered, stop, new_yaw, base_height, nominal_joints, eps, base_pos, base_quat,
                  joints, contacts, collided_out, walked, frames):
    """The end of a teleport step: robots stand at ``filtered`` (n, 3) facing ``new_yaw``
    (:func:`stance_pose`); a moving robot collided by :func:`collided`'s rule, walked
    ``|filtered - start|`` and ran one frame, a STOPped one none of these."""
    stance_pose(filtered, new_yaw, base_height, nominal_joints, base_pos, base_quat, joints, contacts)
    for i in range(start.shape[0]):
        dx, dy, dz = filtered[i, 0] - start[i, 0], filtered[i, 1] - start[i, 1], filtered[i, 2] - start[i, 2]
        walked[i] = math.sqrt(dx * dx + dy * dy + dz * dz)
        if stop[i]:
            collided_out[i] = False
            frames[i] = 0
        else:
            bx, by = target[i, 0] - start[i, 0], target[i, 1] - start[i, 1]
            collided_out[i] = (dx * dx + dy * dy) + eps < (bx * bx + by * by)
            frames[i] = 1


@numba.njit(**_JIT)
def distances(a, b, out):
    """``out[i] = |a[i] - b[i]|`` for (n, 3) rows."""
    for i in range(a.shape[0]):
        dx, dy, dz = a[i, 0] - b[i, 0], a[i, 1] - b[i, 1], a[i, 2] - b[i, 2]
        out[i] = math.sqrt(dx * dx + dy * dy + dz * dz)


# ---------------------------------------------------------------------- task
@numba.njit(**_JIT)
def task_update(new_distance, stop, collided, frames, walked, position, success_distance, slack, success_reward,
                distance, start_distance, path_length, last, collisions, steps, motion_frames, stopped, success,
                spl_out, soft_spl_out, reward):
    """One PointNav step of every episode: path length, counters, success (STOP within
    ``success_distance``), :func:`step_reward`, SPL and soft SPL; ``distance`` becomes
    ``new_distance``."""
    for i in range(new_distance.shape[0]):
        d = new_distance[i]
        path_length[i] += walked[i]
        last[i, 0], last[i, 1], last[i, 2] = position[i, 0], position[i, 1], position[i, 2]
        collisions[i] += 1 if collided[i] else 0
        steps[i] += 1
        motion_frames[i] += frames[i]
        s = stop[i]
        stopped[i] = s
        ok = s and d < success_distance
        success[i] = ok
        reward[i] = step_reward(distance[i], d, ok, slack, success_reward)
        distance[i] = d
        l, p = start_distance[i], path_length[i]
        spl_out[i] = _spl(1.0 if ok else 0.0, l, p)
        soft_spl_out[i] = _soft_spl(d, l, p)


@numba.njit(**_JIT)
def rewards(prev_distance, distance, success, slack, success_reward, out):
    for i in range(out.shape[0]):
        out[i] = step_reward(prev_distance[i], distance[i], success[i], slack, success_reward)


@numba.njit(**_JIT)
def _npmax(a, b):
    """``np.maximum`` of two floats: a NaN on either side propagates."""
    return a if (a >= b or a != a) else b


@numba.njit(**_JIT)
def _spl(success, l, p):
    return success * l / _npmax(_npmax(p, l), 1e-12)


@numba.njit(**_JIT)
def _soft_spl(d, l, p):
    l = _npmax(l, 1e-12)
    return _npmax(0.0, 1.0 - d / l) * l / _npmax(l, p)


@numba.njit(**_JIT)
def spl(success, start_distance, path_length, out):
    """``success * l / max(p, l, 1e-12)`` per entry (Anderson et al. 2018)."""
    for i in range(out.shape[0]):
        out[i] = _spl(success[i], start_distance[i], path_length[i])


@numba.njit(**_JIT)
def soft_spl(distance, start_distance, path_length, out):
    """Habitat's SoftSPL ``max(0, 1 - d / l) * l / max(l, p)``, ``l`` floored at 1e-12."""
    for i in range(out.shape[0]):
        out[i] = _soft_spl(distance[i], start_distance[i], path_length[i])


# ---------------------------------------------------------------------- observations
@numba.njit(**_JIT)
def pointgoal(d, angle, yaw, out):
    """Habitat's ``pointgoal_with_gps_compass`` (rho, phi) per row from the horizontal
    offsets to the goals ``d`` (n, 2) and their world directions ``angle`` (n,)
    (``arctan2(dy, dx)``, numpy's), float64 math cast to ``out``'s float32."""
    for i in range(d.shape[0]):
        dx, dy = d[i, 0], d[i, 1]
        out[i, 0] = math.sqrt(dx * dx + dy * dy)
        out[i, 1] = wrap(angle[i] - yaw[i])


@numba.njit(**_JIT)
def _clip_nan(v, lo, hi):
    """numpy's ``minimum(maximum(v, lo), hi)``: a NaN stays NaN."""
    if v != v:
        return v
    return min(max(v, lo), hi)


@numba.njit(**_JIT)
def proprio(position, base_pos, base_quat, joints, contacts, lo, hi, out):
    """The (n, 23) ``proprio`` observation (core.PROPRIO_SLICES), clipped to [lo, hi]
    (NaN kept), float64 math cast to ``out``'s float32."""
    for i in range(position.shape[0]):
        x, y, z, w = base_quat[i, 0], base_quat[i, 1], base_quat[i, 2], base_quat[i, 3]
        p0 = base_pos[i, 2] - position[i, 2]
        out[i, 0] = _clip_nan(p0, lo[0], hi[0])
        out[i, 1] = _clip_nan(1 - 2 * (y * y + z * z), lo[1], hi[1])
        out[i, 2] = _clip_nan(2 * (x * y + z * w), lo[2], hi[2])
        out[i, 3] = _clip_nan(2 * (x * z - y * w), lo[3], hi[3])
        out[i, 4] = _clip_nan(2 * (x * y - z * w), lo[4], hi[4])
        out[i, 5] = _clip_nan(1 - 2 * (x * x + z * z), lo[5], hi[5])
        out[i, 6] = _clip_nan(2 * (y * z + x * w), lo[6], hi[6])
        for j in range(12):
            out[i, 7 + j] = _clip_nan(joints[i, j], lo[7 + j], hi[7 + j])
        for j in range(4):
            out[i, 19 + j] = _clip_nan(1.0 if contacts[i, j] else 0.0, lo[19 + j], hi[19 + j])
