"""Feasibility checks against analytic motions (statics, friction limit, ballistic
flight, teleport jumps) and the SRBD library."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from armp_nav import feasibility as F
from armp_nav.errors import InvalidConfigError
from armp_nav.robot import aliengo
from navmesh.raycast import SurfaceHeights
from oracles.navmesh_reference.raycast import SurfaceHeights as OldSurfaceHeights

FPS = 30.0


def stance_motion(T: int = 60, base_fn=None, feet_world=None):
    """Feet fixed on flat ground under the nominal stance; base path from base_fn(t)."""
    rob = aliengo()
    t = np.arange(T) / FPS
    h = rob.standing_height
    nominal = rob.nominal_feet.copy()
    base = np.zeros((T, 3)) + [0.0, 0.0, h] if base_fn is None else np.asarray([base_fn(x) for x in t])
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (T, 1))
    if feet_world is None:
        feet0 = nominal + [0.0, 0.0, h]
        feet0[:, 2] = rob.foot_radius
        feet_world = np.broadcast_to(feet0, (T, 4, 3)).copy()
    return {"base_pos": base, "base_quat": quat, "feet_pos": feet_world, "contacts": np.ones((T, 4), bool)}


def test_standing_still_is_feasible_with_zero_residual():
    r = F.evaluate(stance_motion(), FPS, surface_below=lambda p: np.zeros(len(p)))
    s = r.summary()
    assert s["dynamic_feasible_fraction"] == 1.0
    assert s["kinematic_feasible_fraction"] == 1.0
    assert r.residual_force.max() < 1e-6 and r.residual_torque.max() < 1e-3
    assert s["max_slip_cm"] == 0.0 and s["max_penetration_cm"] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("accel_g, feasible", [(0.3, True), (1.2, False)])
def test_lateral_acceleration_against_the_friction_limit(accel_g, feasible):
    """A base accelerating sideways with all four feet planted: friction allows at most
    mu * g (mu = 0.6), so 0.3 g is possible and 1.2 g is not."""
    rob = aliengo()
    a = accel_g * 9.81
    # y = a (t - t4)^2 / 2: constant acceleration a; over 9 frames the base moves < 0.11 m
    m = stance_motion(T=9, base_fn=lambda t: [0.0, 0.5 * a * (t - 4 / FPS) ** 2, rob.standing_height])
    r = F.evaluate(m, FPS)
    assert r.kinematic_feasible.all()
    inner = r.dynamic_feasible[1:-1]
    assert inner.all() == feasible
    if not feasible:
        # what friction cannot give: (a - mu g) M horizontally
        expected = rob.mass * (a - 0.6 * 9.81) / np.sqrt(1 + 0.6**2)  # distance to the cone
        assert r.residual_force[4] > 0.5 * expected


def test_ballistic_flight_is_feasible_and_hovering_is_not():
    rob = aliengo()
    T = 10
    t = np.arange(T) / FPS
    fall = np.column_stack([np.zeros(T), np.zeros(T), 0.6 - 0.5 * 9.81 * t**2])
    m = stance_motion(T=T, base_fn=lambda x: [0, 0, 0])
    m["base_pos"] = fall - aliengo().com_offset  # COM follows the parabola (level body)
    m["feet_pos"] = m["base_pos"][:, None, :] + rob.nominal_feet[None]
    m["contacts"][:] = False
    assert F.evaluate(m, FPS).dynamic_feasible.all()
    m["base_pos"] = np.tile([0.0, 0.0, 0.6], (T, 1))  # hovering in the air
    r = F.evaluate(m, FPS)
    assert not r.dynamic_feasible[1:-1].any()
    np.testing.assert_allclose(r.residual_force[1:-1], rob.mass * 9.81, rtol=1e-6)


def test_teleport_jumps_are_infeasible_and_slip():
    """Habitat-style teleporting: the body jumps 0.25 m forward in one frame with the
    feet carried along — nothing about it is physical."""
    rob = aliengo()
    T = 40
    x = 0.25 * (np.arange(T) // 10)
    base = np.column_stack([x, np.zeros(T), np.full(T, rob.standing_height)])
    feet = base[:, None, :] + rob.nominal_feet[None]
    feet[..., 2] = rob.foot_radius
    m = {"base_pos": base, "base_quat": np.tile([0, 0, 0, 1.0], (T, 1)), "feet_pos": feet, "contacts": np.ones((T, 4), bool)}
    r = F.evaluate(m, FPS)
    jumps = np.nonzero(np.diff(x))[0]
    assert not r.dynamic_feasible[jumps].any() and not r.dynamic_feasible[jumps + 1].any()
    assert r.summary()["max_slip_cm"] == pytest.approx(75.0)  # 3 jumps of 25 cm while "in stance"


def test_penetration_against_a_scene_surface():
    floor = trimesh.creation.box(extents=[4, 4, 0.1]).apply_translation([0, 0, -0.05])
    heights = SurfaceHeights(floor)
    m = stance_motion(T=5)
    m["feet_pos"][:, 0, 2] -= 0.05  # FR toe 5 cm into the floor
    r = F.evaluate(m, FPS, surface_below=heights.below)
    np.testing.assert_allclose(r.penetration[:, 0], 0.05, atol=1e-9)
    np.testing.assert_allclose(r.penetration[:, 1:], 0.0, atol=1e-9)


def test_unreachable_feet_are_kinematically_infeasible():
    m = stance_motion(T=5)
    m["base_pos"][2, 2] += 0.4  # body 0.4 m higher than the legs reach
    assert F.evaluate(m, FPS).kinematic_feasible.tolist() == [True, True, False, True, True]


def test_surface_heights_backends_agree():
    stairs = [trimesh.creation.box(extents=[1, 2, 0.21 * (k + 1)]).apply_translation([k + 0.5, 0, 0.105 * (k + 1)]) for k in range(3)]
    sc = trimesh.util.concatenate(stairs)
    rng = np.random.default_rng(0)
    p = np.column_stack([rng.uniform(0.01, 2.99, 200), rng.uniform(-0.9, 0.9, 200), np.full(200, 2.0)])
    expected = 0.21 * (np.floor(p[:, 0]) + 1)
    np.testing.assert_allclose(OldSurfaceHeights(sc, backend="numpy").below(p), expected, atol=1e-9)
    np.testing.assert_allclose(SurfaceHeights(sc).below(p), expected, atol=1e-9)
    assert np.isnan(SurfaceHeights(sc).below([[10.0, 0.0, 1.0]])).all()


def test_bad_motion_and_config():
    with pytest.raises(InvalidConfigError, match="lacks 'contacts'"):
        F.evaluate({"base_pos": np.zeros((3, 3)), "base_quat": np.zeros((3, 4)), "feet_pos": np.zeros((3, 4, 3))})
    m = stance_motion(T=4)
    m["feet_pos"] = m["feet_pos"][:, :3]
    with pytest.raises(InvalidConfigError, match=r"feet_pos.*\(4, 4, 3\)"):
        F.evaluate(m)
    with pytest.raises(InvalidConfigError, match="mu must be a positive"):
        F.FeasibilityConfig(mu=-1)


def test_collision_checker_finds_a_box_through_the_trunk():
    from armp_nav.collision import CollisionChecker

    rob = aliengo()
    floor = trimesh.creation.box(extents=[4, 4, 0.1]).apply_translation([0, 0, -0.05])
    m = stance_motion(T=3)
    clear = CollisionChecker(floor)
    res = clear.check(m)
    assert res["depth"].max() < 0.005 and not res["unreachable"].any()
    clear.close()
    block = trimesh.creation.box(extents=[0.2, 0.2, 0.2]).apply_translation([0.0, 0.0, rob.standing_height])
    hit = CollisionChecker(trimesh.util.concatenate([floor, block]))
    res = hit.check(m)
    assert res["depth"].min() > 0.05 and set(res["link"]) == {"trunk"}
    hit.close()


def test_collision_checker_clearance_over_a_block():
    """Standing on a floor the toes touch it (clearance ~0, the toe sphere's bottom); a
    block floating 5 cm above the trunk's top is 5 cm clear; one through the trunk is a
    negative clearance as deep as the overlap."""
    from armp_nav.collision import CollisionChecker
    from armp_nav.robot import leg_fk

    rob = aliengo()
    m = stance_motion(T=1)
    base, quat = m["base_pos"][0], m["base_quat"][0]
    q = rob.nominal_joints
    toe_bottom = (base + leg_fk(q))[:, 2].min() - rob.foot_radius
    floor = trimesh.creation.box(extents=[4, 4, 0.1]).apply_translation([0, 0, toe_bottom - 0.05])
    c = CollisionChecker(floor)
    c.pose(base, quat, q)
    d, link = c.clearance()
    assert abs(d) < 2e-3 and link.endswith("toe")
    assert c.clearance(toes=False)[0] > 0.01  # the calves end above the toe spheres
    c.close()
    top = base[2] + rob.trunk_size[2] / 2
    above = trimesh.creation.box(extents=[0.1, 0.1, 0.1]).apply_translation([base[0], base[1], top + 0.05 + 0.05])
    c = CollisionChecker(above)
    c.pose(base, quat, q)
    d, link = c.clearance()
    assert d == pytest.approx(0.05, abs=3e-3) and link == "trunk"
    c.close()
    through = trimesh.creation.box(extents=[0.1, 0.1, 0.1]).apply_translation([base[0], base[1], top + 0.05 - 0.03])
    c = CollisionChecker(through)
    c.pose(base, quat, q)
    d, link = c.clearance()
    assert d == pytest.approx(-0.03, abs=3e-3) and link == "trunk"
    c.close()


def test_collision_checker_poses_the_trunk_link_frame():
    """pybullet places a base by its inertial frame: the posed toes must sit where our FK
    (trunk link frame) puts them, for a rotated, displaced trunk."""
    import pybullet as pb
    import trimesh

    from armp_nav.collision import CollisionChecker
    from armp_nav.geometry import matrix_to_quat, quat_to_matrix
    from armp_nav.robot import aliengo, leg_fk

    c = CollisionChecker(trimesh.creation.box(extents=[1.0, 1.0, 0.1]))
    q = aliengo().nominal_joints + np.random.default_rng(0).normal(0, 0.1, 12)
    quat = matrix_to_quat(quat_to_matrix(np.array([0.1, -0.05, 0.3, 0.9])))
    base = np.array([0.3, -0.2, 0.5])
    c.pose(base, quat, q)
    want = base + leg_fk(q) @ quat_to_matrix(quat).T
    toes = [j for j, n in c._links.items() if n.endswith("toe")]
    got = np.array([pb.getLinkState(c._robot, j, physicsClientId=c._cid)[4] for j in toes])
    np.testing.assert_allclose(got, want, atol=1e-6)
