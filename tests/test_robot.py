"""Aliengo constants and leg kinematics against pybullet's own forward kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from armp_nav.errors import UnreachableTargetError
from armp_nav.robot import LEG_NAMES, aliengo, leg_fk, leg_ik, leg_ik_reachable, urdf_path


def _pybullet_toes(joint_samples: np.ndarray) -> np.ndarray:
    """(n, 4, 3) toe link-frame positions in the trunk frame (loadURDF puts it at the origin)."""
    import pybullet as pb

    cid = pb.connect(pb.DIRECT)
    try:
        rid = pb.loadURDF(urdf_path(), [0, 0, 0], [0, 0, 0, 1],
                          flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        names = {pb.getJointInfo(rid, j, physicsClientId=cid)[1].decode(): j
                 for j in range(pb.getNumJoints(rid, physicsClientId=cid))}
        jidx = [names[f"{n}_{p}_joint"] for n in LEG_NAMES for p in ("hip", "upper", "lower")]
        toes = [names[f"{n}_toe_fixed"] for n in LEG_NAMES]
        out = []
        for q in joint_samples:
            for j, v in zip(jidx, q):
                pb.resetJointState(rid, j, float(v), physicsClientId=cid)
            out.append([np.array(pb.getLinkState(rid, t, computeForwardKinematics=True,
                                                 physicsClientId=cid)[4])
                        for t in toes])
    finally:
        pb.disconnect(cid)
    return np.array(out)


def test_constants_from_urdf():
    r = aliengo()
    assert r.mass == pytest.approx(20.64, abs=0.05)
    assert np.allclose(r.inertia, r.inertia.T)
    assert np.all(np.linalg.eigvalsh(r.inertia) > 0)
    assert r.hip_offsets.shape == (4, 3) and r.hip_offsets[0, 0] > 0 > r.hip_offsets[0, 1]
    assert r.thigh_length == pytest.approx(0.25) and r.calf_length == pytest.approx(0.25)
    assert r.nominal_feet[:, 2] == pytest.approx(-r.standing_height)
    assert np.all(r.nominal_joints >= r.joint_lower) and np.all(r.nominal_joints <= r.joint_upper)


def test_fk_matches_pybullet():
    r = aliengo()
    rng = np.random.default_rng(0)
    lo = np.where(np.isfinite(r.joint_lower), r.joint_lower, -np.pi)
    q = rng.uniform(lo, r.joint_upper, size=(40, 12))
    err = np.linalg.norm(leg_fk(q) - _pybullet_toes(q), axis=-1)
    assert err.max() < 1e-3


def test_ik_fk_round_trip_vectorised():
    r = aliengo()
    rng = np.random.default_rng(1)
    q = rng.uniform(r.nominal_joints - 0.4, r.nominal_joints + 0.4, size=(500, 12))
    q = np.clip(q, r.joint_lower, r.joint_upper)
    feet = leg_fk(q)
    q_back = leg_ik(feet)
    assert q_back.shape == (500, 12)
    np.testing.assert_allclose(leg_fk(q_back), feet, atol=1e-9)
    np.testing.assert_allclose(q_back, q, atol=1e-7)
    assert leg_ik(feet[0]).shape == (12,)


def test_ik_unreachable_target_raises_clear_error():
    r = aliengo()
    feet = r.nominal_feet.copy()
    feet[2, 2] = -0.9  # RR foot far below the hip
    with pytest.raises(UnreachableTargetError, match=r"leg RR.*beyond reach"):
        leg_ik(feet)
    assert leg_ik_reachable(feet).tolist() == [True, True, False, True]
    feet = r.nominal_feet.copy()
    feet[1] = r.hip_offsets[1]  # FL foot at its own hip
    with pytest.raises(UnreachableTargetError, match="leg FL"):
        leg_ik(feet)
