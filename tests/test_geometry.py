"""armp_nav.geometry against independent references: scipy's Rotation and pybullet."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest
from scipy.spatial.transform import Rotation

from armp_nav.geometry import matrix_to_quat, quat_to_matrix, wrap_angle


def _rotations(n: int, seed: int) -> Rotation:
    # random rotations plus the awkward ones: identity, half turns about each axis and a diagonal,
    # and rotations within 1e-7 rad of a half turn
    near = Rotation.from_rotvec(np.array([[np.pi - 1e-7, 0, 0], [0, np.pi - 1e-9, 0], [0, 0, -np.pi + 1e-8],
                                          [1.0, 1.0, 1.0] / np.sqrt(3) * np.pi]))
    exact = Rotation.from_quat([[0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]])
    return Rotation.concatenate([Rotation.random(n, random_state=seed), near, exact])


def test_quat_to_matrix_matches_scipy_and_pybullet():
    rot = _rotations(200, 0)
    q = rot.as_quat()  # (x, y, z, w), as pybullet
    R = quat_to_matrix(q)
    np.testing.assert_allclose(R, rot.as_matrix(), atol=1e-12)
    for qi, Ri in zip(q[:20], R[:20]):
        np.testing.assert_allclose(Ri, np.reshape(pb.getMatrixFromQuaternion(qi.tolist()), (3, 3)), atol=1e-12)


def test_quat_to_matrix_normalises_and_broadcasts():
    rot = Rotation.random(12, random_state=1)
    q = rot.as_quat().reshape(3, 4, 4) * np.random.default_rng(2).uniform(0.1, 5.0, (3, 4, 1))
    R = quat_to_matrix(q)
    assert R.shape == (3, 4, 3, 3)
    np.testing.assert_allclose(R.reshape(12, 3, 3), rot.as_matrix(), atol=1e-12)
    np.testing.assert_allclose(quat_to_matrix(q[0, 0]), rot.as_matrix()[0], atol=1e-12)  # one quaternion
    with np.errstate(invalid="ignore"):
        assert np.isnan(quat_to_matrix(np.zeros(4))).all()  # no rotation has a zero quaternion


def test_matrix_to_quat_matches_scipy_with_w_non_negative():
    rot = _rotations(500, 3)
    q = matrix_to_quat(rot.as_matrix())
    want = rot.as_quat()
    want = want * np.where(want[:, 3:4] < 0, -1.0, 1.0)
    assert (q[:, 3] >= 0).all()
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    # q and -q are one rotation; with w = 0 both signs satisfy w >= 0
    np.testing.assert_allclose(np.abs(np.sum(q * want, 1)), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.where(want[:, 3:4] > 1e-6, q - want, 0.0), 0.0, atol=1e-9)
    np.testing.assert_allclose(quat_to_matrix(q), rot.as_matrix(), atol=1e-9)


def test_matrix_to_quat_keeps_leading_axes():
    R = Rotation.random(6, random_state=4).as_matrix().reshape(2, 3, 3, 3)
    assert matrix_to_quat(R).shape == (2, 3, 4)
    np.testing.assert_allclose(quat_to_matrix(matrix_to_quat(R)), R, atol=1e-9)


@pytest.mark.parametrize("a", [0.0, np.pi, -np.pi, 3 * np.pi, -7.5, 100.25, 1e6, -1e-300])
def test_wrap_angle_is_the_same_angle_in_range(a):
    w = wrap_angle(a)
    assert -np.pi <= w < np.pi
    assert np.isclose(np.cos(w), np.cos(a), atol=1e-9) and np.isclose(np.sin(w), np.sin(a), atol=1e-9)


def test_wrap_angle_batched():
    a = np.linspace(-20, 20, 1001).reshape(7, 11, 13)
    w = wrap_angle(a)
    assert w.shape == a.shape and (w >= -np.pi).all() and (w < np.pi).all()
    k = (a - w) / (2 * np.pi)
    np.testing.assert_allclose(k, np.round(k), atol=1e-9)  # differs by whole turns
    np.testing.assert_allclose(wrap_angle(np.array([0.5, -0.5, 3.0])), [0.5, -0.5, 3.0])  # in range: unchanged
