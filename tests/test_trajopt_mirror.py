"""Left/right mirroring: the mirrored motion is still physical, and the reflection is right."""

from __future__ import annotations

import numpy as np
import pytest

from armp_nav.errors import InvalidConfigError
from armp_nav.robot import aliengo
from armp_nav.geometry import quat_to_matrix
from armp_nav.trajopt.gaits import GAIT_NAMES, periodic_schedule
from armp_nav.trajopt.library import (
    TERRAIN_OFFSETS, TrajectorySpec, WindowSpec, build_trajectory, check_frames,
)
from armp_nav.trajopt.mirror import LEG_SWAP, mirror_frames, mirror_terrain, phase_shift
from armp_nav.trajopt.srbd import TrajOptConfig
from armp_nav.trajopt.terrain import make_terrain

TCFG = TrajOptConfig()
S = np.diag([1.0, -1.0, 1.0])


@pytest.fixture(scope="module")
def turning_walk():
    """A 2 s walk that sidesteps left and turns left: nothing about it is symmetric."""
    terrain = make_terrain("slope", slope_deg=6.0)
    spec = TrajectorySpec(0, "locomotion", 0, terrain, (WindowSpec("walk", 1.0, (0.25, 0.08, 0.3), 2.0),))
    r = build_trajectory(spec, TCFG)
    assert r["frames"] is not None, r["stats"]["statuses"]
    return r["frames"], terrain


def _mirror(frames, terrain):
    return mirror_frames(frames, terrain, GAIT_NAMES, TERRAIN_OFFSETS)


def test_mirrored_trajectory_passes_the_independent_check(turning_walk):
    frames, terrain = turning_walk
    assert check_frames(frames, terrain, TCFG).ok
    m, tm = _mirror(frames, terrain)
    rep = check_frames(m, tm, TCFG)
    assert rep.ok, rep.violations
    # it really went the other way: right sidestep, right turn
    assert m["base_pos"][-1, 1] < -0.05 < 0.05 < frames["base_pos"][-1, 1]
    np.testing.assert_allclose(m["command"][0], frames["command"][0] * [1, -1, -1])


def test_reflection_matches_the_matrix_definition(turning_walk):
    frames, terrain = turning_walk
    m, _ = _mirror(frames, terrain)
    R, Rm = quat_to_matrix(frames["base_quat"]), quat_to_matrix(m["base_quat"])
    np.testing.assert_allclose(Rm, S @ R @ S, atol=1e-12)
    y0 = frames["base_pos"][0, 1] + (R[0] @ aliengo().com_offset)[1]  # the plane through the first COM
    np.testing.assert_allclose(m["feet_pos"], frames["feet_pos"][:, LEG_SWAP] @ S + [0.0, 2 * y0, 0.0], atol=1e-12)
    np.testing.assert_allclose(m["base_pos"][0], frames["base_pos"][0], atol=1e-12)  # the start stays put
    np.testing.assert_allclose(m["feet_force"], frames["feet_force"][:, LEG_SWAP] @ S, atol=1e-12)
    np.testing.assert_array_equal(m["contacts"], frames["contacts"][:, LEG_SWAP])
    # angular velocity (world) against the rotations' own finite differences: the mirrored
    # motion's mismatch is the original's, reflected as an axial vector
    def mismatch(Rs, w_world):
        rel = np.einsum("tji,tjk->tik", Rs[:-1], Rs[1:])  # R[k]^T R[k+1] ~ exp(dt [w_b]x)
        fd = np.stack([rel[:, 2, 1] - rel[:, 1, 2], rel[:, 0, 2] - rel[:, 2, 0],
                       rel[:, 1, 0] - rel[:, 0, 1]], -1) / (2 * TCFG.dt)
        return fd - np.einsum("tji,tj->ti", Rs[1:], w_world[1:])

    mm, mo = mismatch(Rm, m["base_angvel"]), mismatch(R, frames["base_angvel"])
    assert np.abs(mm).max() < 1e-2
    np.testing.assert_allclose(mm, mo * [-1.0, 1.0, -1.0], atol=1e-9)


def test_mirroring_twice_is_the_identity(turning_walk):
    frames, terrain = turning_walk
    m, tm = _mirror(frames, terrain)
    back, t2 = _mirror(m, tm)
    assert t2 == terrain
    for key in ("base_pos", "base_quat", "base_vel", "base_angvel", "feet_pos", "feet_force", "phase",
                "terrain_heights", "command"):
        np.testing.assert_allclose(back[key], frames[key], atol=1e-9, err_msg=key)
    np.testing.assert_array_equal(back["contacts"], frames["contacts"])


def test_mirrored_terrain_samples_match_the_reflected_offsets(turning_walk):
    frames, terrain = turning_walk
    m, tm = _mirror(frames, terrain)
    assert tm.slope == (terrain.slope[0], -terrain.slope[1])
    # on a terrain that varies along x only, sample (x, y) of the mirror is sample (x, -y)
    flip = [int(np.flatnonzero(np.all(TERRAIN_OFFSETS == o * [1, -1], axis=1))[0]) for o in TERRAIN_OFFSETS]
    np.testing.assert_allclose(m["terrain_heights"], frames["terrain_heights"][:, flip], atol=5e-3)


@pytest.mark.parametrize("gait", ["walk", "trot", "pace", "bound", "pronk"])
def test_mirrored_phase_keeps_contacts_on_the_gait_schedule(gait):
    contacts, phase = periodic_schedule(gait, 2.0, 61, TCFG.dt, 0.1)
    shifted = (phase + phase_shift(gait)) % 1.0
    again, _ = periodic_schedule(gait, 2.0, 61, TCFG.dt, float(shifted[0]))
    np.testing.assert_array_equal(again, contacts[:, LEG_SWAP])


def test_mirror_refuses_a_trajectory_not_starting_along_x(turning_walk):
    frames, terrain = turning_walk
    turned = dict(frames)
    turned["base_quat"] = np.tile([0.0, 0.0, np.sin(0.3), np.cos(0.3)], (frames["base_quat"].shape[0], 1))
    with pytest.raises(InvalidConfigError, match="starts heading \\+x"):
        _mirror(turned, terrain)
    with pytest.raises(InvalidConfigError, match="y0 = 0"):
        mirror_terrain(make_terrain("flat").__class__("slope", slope=(0.0, 0.1)), y0=1.0)
