"""Physics tracking (armp_nav.physics): references, physical checks, typed errors.

Plans here are built analytically (standing, a slow sway, a teleport, a drop) so the
default run needs no planner; the shipped planner's scenarios are behind ``slow``.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import nnls

from armp_nav import physics
from armp_nav.errors import InvalidConfigError, InvalidPlanError, PhysicsError, PhysicsSceneError
from armp_nav.physics import _kernels as K
from armp_nav.physics.legs import leg_jacobians
from armp_nav.robot import aliengo, leg_fk, leg_ik

FPS = 30.0


def _plan(T: int, base=None, feet=None, contacts=None, quat=None) -> dict:
    """A plan dict: the nominal stance on the plane z = 0, optionally moved."""
    r = aliengo()
    z0 = r.standing_height + r.foot_radius
    if base is None:
        base = np.tile([0.0, 0.0, z0], (T, 1))
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (T, 1)) if quat is None else quat
    if feet is None:
        feet = np.tile(r.nominal_feet, (T, 1, 1)) + np.array([0, 0, z0])
        feet[..., 2] = r.foot_radius
    body = feet - base[:, None]  # no rotation in these plans
    joints = np.array([leg_ik(b) if np.all(np.linalg.norm(b - r.hip_offsets, axis=1) < 0.45) else r.nominal_joints
                       for b in body])
    contacts = np.ones((T, 4), bool) if contacts is None else contacts
    return dict(t=np.arange(T) / FPS, base_pos=base, base_quat=quat, feet_pos=feet, contacts=contacts,
                joint_angles=joints)


# ----------------------------------------------------------------------------- references
def test_leg_jacobians_match_finite_differences_and_pybullet():
    import pybullet as pb

    from armp_nav.robot import urdf_path

    rng = np.random.default_rng(0)
    r = aliengo()
    q = r.nominal_joints + rng.uniform(-0.3, 0.3, 12)
    feet, J = leg_jacobians(q)
    np.testing.assert_allclose(feet, leg_fk(q), atol=1e-12)
    eps = 1e-6
    for k in range(12):
        dq = np.zeros(12)
        dq[k] = eps
        col = (leg_fk(q + dq) - leg_fk(q - dq)) / (2 * eps)
        np.testing.assert_allclose(J[k // 3, :, k % 3], col[k // 3], atol=1e-7)
    # pybullet's own Jacobian of the toe link (fixed base at the origin, identity pose)
    cid = pb.connect(pb.DIRECT)
    try:
        rid = pb.loadURDF(urdf_path(), useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        from armp_nav.physics.world import World  # noqa: F401  (joint order as the tracker uses it)

        names = {pb.getJointInfo(rid, j, physicsClientId=cid)[1].decode(): j
                 for j in range(pb.getNumJoints(rid, physicsClientId=cid))}
        order = [names[f"{n}_{p}_joint"] for n in ("FR", "FL", "RR", "RL") for p in ("hip", "upper", "lower")]
        for j, v in zip(order, q):
            pb.resetJointState(rid, j, float(v), physicsClientId=cid)
        movable = [j for j in range(pb.getNumJoints(rid, physicsClientId=cid))
                   if pb.getJointInfo(rid, j, physicsClientId=cid)[2] != pb.JOINT_FIXED]
        qs = [pb.getJointState(rid, j, physicsClientId=cid)[0] for j in movable]
        com_base = pb.getBasePositionAndOrientation(rid, physicsClientId=cid)[0]
        for leg, n in enumerate(("FR", "FL", "RR", "RL")):
            toe = names[f"{n}_toe_fixed"]
            jl, _ = pb.calculateJacobian(rid, toe, [0, 0, 0], qs, [0.0] * len(qs), [0.0] * len(qs),
                                         physicsClientId=cid)
            jl = np.array(jl)[:, -len(movable):] if np.array(jl).shape[1] > len(movable) else np.array(jl)
            cols = [movable.index(order[3 * leg + a]) for a in range(3)]
            np.testing.assert_allclose(jl[:, cols], J[leg], atol=1e-6)
            st = pb.getLinkState(rid, toe, computeForwardKinematics=True, physicsClientId=cid)
            dyn = pb.getDynamicsInfo(rid, -1, physicsClientId=cid)
            link0 = np.array(com_base) - np.array(dyn[3])  # trunk link frame origin (identity orientation)
            np.testing.assert_allclose(np.array(st[4]) - link0, feet[leg], atol=1e-4)
    finally:
        pb.disconnect(cid)


def test_compiled_nnls_matches_scipy():
    rng = np.random.default_rng(1)
    for _ in range(30):
        n = int(rng.integers(4, 17))
        A = rng.normal(size=(6, n))
        b = rng.normal(size=6) * 10
        reg = 1e-3
        H = A.T @ A + reg * np.eye(n)
        x = K.nnls_quadratic(H, A.T @ b, 500)
        ref, _ = nnls(np.vstack([A, np.sqrt(reg) * np.eye(n)]), np.concatenate([b, np.zeros(n)]))
        np.testing.assert_allclose(x, ref, atol=1e-6)
        assert np.all(x >= 0)


def test_compiled_controller_matches_the_numpy_reference():
    from armp_nav.physics.controller import CompiledController, QPController, Reference
    from armp_nav.physics.plan import make_plan
    from armp_nav.physics.world import World

    rng = np.random.default_rng(2)
    T = 10
    d = _plan(T)
    d["base_pos"] = d["base_pos"] + np.linspace(0, 0.05, T)[:, None] * [1, 0.5, -0.2]
    d["contacts"][4:7, [1, 2]] = False
    plan = make_plan(d)
    cfg = physics.TrackConfig()
    with World(None) as w:
        w.place(plan.base_pos[0] + [0.01, -0.01, 0.005], [0.02, -0.01, 0.03, 0.9993], plan.joint_angles[0] + 0.02)
        comp = CompiledController(cfg, plan, w.inv_inertial)
        raw = w.raw_state()
        raw = raw[:2] + (rng.normal(size=3) * 0.1, rng.normal(size=3) * 0.2) + raw[4:]
        # the same state as the numpy controller reads it (trunk link frame)
        import pybullet as pb

        pos, quat = pb.multiplyTransforms(tuple(raw[0]), tuple(raw[1]), *w.inv_inertial)
        v = raw[2] + np.cross(raw[3], np.array(pos) - raw[0])
        ref = Reference(plan)
        for t in (0.05, 0.16, 0.21):
            tau_c, f_c, p_c, *_ = comp.update(t, *raw, np.ones(4, bool))
            qc = QPController(cfg)
            tau_n = qc.torques(ref.at(t), (np.array(pos), np.array(quat), v, raw[3]), (raw[4], raw[5]))
            np.testing.assert_allclose(p_c, pos, atol=1e-9)
            np.testing.assert_allclose(tau_c, tau_n, rtol=1e-6, atol=1e-5)
            np.testing.assert_allclose(f_c, qc.last_forces, rtol=1e-6, atol=1e-5)


# ----------------------------------------------------------------------------- physics
def test_standing_and_swaying_tracked_within_a_centimetre_and_torque_limits():
    T = 46
    d = _plan(T)
    t = np.arange(T) / FPS
    d["base_pos"][:, 1] += 0.02 * np.sin(2 * np.pi * 0.7 * t)  # a slow sideways sway, feet fixed
    d["joint_angles"] = np.array([leg_ik(f - b) for f, b in zip(d["feet_pos"], d["base_pos"][:, None])])
    res = physics.track(d)
    rep = res.report
    assert not rep["fall"] and rep["feasible"], rep["fall_reason"]
    assert rep["frames_tracked"] == T
    assert rep["com_err_max_m"] < 0.01
    assert rep["yaw_err_max_deg"] < 1.0
    assert np.abs(res.torque_peak).max() <= 44.4 + 1e-9  # the URDF limit, never exceeded
    assert res.contacts[1:].all()  # all four toes stayed down (sample 0: the pose before the first step)
    assert rep["slip_max_m"] < 0.01  # FeasibilityConfig.slip_tol (toe centres also roll a little)
    # standing: the four toes carry the whole weight
    m = aliengo().mass
    np.testing.assert_allclose(res.toe_force[5:].sum(1), m * 9.81, rtol=0.05)


def test_no_external_force_a_dropped_robot_falls_ballistically():
    """With no contact the whole-body COM must follow gravity alone: any force on the
    base other than contacts would show here."""
    T = 12
    d = _plan(T, contacts=np.zeros((T, 4), bool))
    d["base_pos"][:, 2] += 1.0
    d["feet_pos"][..., 2] += 1.0
    res = physics.track(d, config=physics.TrackConfig(stop_on_fall=False))
    assert not res.contacts.any()
    c = res.com_body
    t = res.t
    np.testing.assert_allclose(c[:, :2], np.broadcast_to(c[0, :2], c[:, :2].shape), atol=1e-4)  # no horizontal force
    np.testing.assert_allclose(c[:, 2], c[0, 2] - 0.5 * 9.81 * t ** 2, atol=2e-3)


def test_no_external_force_api_is_ever_called(monkeypatch):
    import pybullet as pb

    calls = []
    for name in ("applyExternalForce", "applyExternalTorque", "createConstraint", "changeConstraint"):
        monkeypatch.setattr(pb, name, lambda *a, _n=name, **k: calls.append(_n))
    stepped = {"n": 0}
    real_step, real_reset = pb.stepSimulation, pb.resetBasePositionAndOrientation
    real_vel, real_ctrl = pb.resetBaseVelocity, pb.setJointMotorControlArray

    def step(*a, **k):
        stepped["n"] += 1
        return real_step(*a, **k)

    def reset(*a, **k):
        if stepped["n"]:
            calls.append("resetBase after the start")
        return real_reset(*a, **k)

    def vel(*a, **k):
        if stepped["n"]:
            calls.append("resetBaseVelocity after the start")
        return real_vel(*a, **k)

    def ctrl(body, joints, mode, *a, **k):
        if stepped["n"] and mode != pb.TORQUE_CONTROL:
            calls.append(f"motor mode {mode}")
        if mode == pb.TORQUE_CONTROL and np.max(np.abs(k["forces"])) > 44.4 + 1e-9:
            calls.append("torque beyond the limit")
        return real_ctrl(body, joints, mode, *a, **k)

    monkeypatch.setattr(pb, "stepSimulation", step)
    monkeypatch.setattr(pb, "resetBasePositionAndOrientation", reset)
    monkeypatch.setattr(pb, "resetBaseVelocity", vel)
    monkeypatch.setattr(pb, "setJointMotorControlArray", ctrl)
    d = _plan(8)
    d["base_pos"][4:, 0] += 0.3  # a jump in the plan: the controller pushes hard, still only via motors
    physics.track(d, config=physics.TrackConfig(stop_on_fall=False))
    assert stepped["n"] > 200
    assert calls == []


def test_teleported_base_is_reported_infeasible():
    T = 30
    d = _plan(T)
    d["base_pos"][15:, 0] += 1.0
    d["feet_pos"][15:, :, 0] += 1.0
    rep = physics.track(d).report
    assert not rep["feasible"]
    assert rep["fall"] or rep["com_err_max_m"] > 0.5


def test_all_feet_in_the_air_for_a_second_is_a_fall():
    T = 40
    d = _plan(T, contacts=np.zeros((T, 4), bool))
    d["contacts"][:5] = True
    d["feet_pos"][5:, :, 2] += 0.1  # feet lifted, trunk held at standing height: no support
    d["joint_angles"] = np.array([leg_ik(f - b) for f, b in zip(d["feet_pos"], d["base_pos"][:, None])])
    rep = physics.track(d).report
    assert rep["fall"] and not rep["feasible"]
    assert rep["frames_tracked"] < T


# ----------------------------------------------------------------------------- typed errors
def test_bad_frames_raise_typed_errors():
    good = _plan(5)
    bad = dict(good, base_pos=good["base_pos"].copy())
    bad["base_pos"][2, 0] = np.nan
    with pytest.raises(InvalidPlanError, match=r"frames\[2\].base_pos holds NaN"):
        physics.track(bad)
    with pytest.raises(InvalidPlanError, match="30 Hz"):
        physics.track(dict(good, t=np.arange(5) / 60.0))
    with pytest.raises(InvalidPlanError, match=r"feet_pos has shape \(5, 3\)"):
        physics.track(dict(good, feet_pos=good["feet_pos"][:, 0]))
    with pytest.raises(InvalidPlanError, match="at least 2 frames"):
        physics.track({k: v[:1] for k, v in good.items()})
    with pytest.raises(InvalidPlanError, match="missing"):
        physics.track({"t": good["t"]})
    with pytest.raises(InvalidPlanError, match="unit quaternion"):
        physics.track(dict(good, base_quat=good["base_quat"] * 2))
    with pytest.raises(InvalidPlanError, match="list of planner Frames"):
        physics.track(3.0)
    assert issubclass(InvalidPlanError, (PhysicsError, ValueError))


def test_bad_scene_and_config_raise_typed_errors(tmp_path):
    with pytest.raises(PhysicsSceneError, match="does not load"):
        physics.track(_plan(3), scene=tmp_path / "missing.glb")
    (tmp_path / "junk.obj").write_text("this is not a mesh\n")
    with pytest.raises(PhysicsSceneError):
        physics.track(_plan(3), scene=tmp_path / "junk.obj")
    with pytest.raises(InvalidConfigError, match="controller"):
        physics.TrackConfig(controller="rl")
    with pytest.raises(InvalidConfigError, match="dt"):
        physics.TrackConfig(dt=0.01)
    with pytest.raises(InvalidConfigError, match="qp_friction"):
        physics.TrackConfig(friction=0.4, qp_friction=0.5)


def test_scene_mesh_is_collision_geometry():
    """Standing on a box top 0.2 m up (the scene mesh, not the plane): no fall, the toes on it."""
    import trimesh

    T = 20
    d = _plan(T)
    d["base_pos"][:, 2] += 0.2
    d["feet_pos"][..., 2] += 0.2
    box = trimesh.creation.box(bounds=[[-1, -1, -0.1], [1, 1, 0.2]])
    res = physics.track(d, scene=box)
    assert not res.report["fall"]
    np.testing.assert_allclose(res.feet_pos[-1, :, 2], 0.2 + aliengo().foot_radius, atol=0.01)


# ----------------------------------------------------------------------------- shipped planner (slow)
@pytest.mark.slow
@pytest.mark.parametrize("name", ["turn360", "straight"])
def test_shipped_planner_scenarios_tracked(name):
    from armp_nav.physics import scenarios

    sc = scenarios.make(name)
    rep = physics.track(sc.frames, scene=sc.scene).report
    assert not rep["fall"], rep["fall_reason"]
    assert rep["com_err_max_m"] <= sc.target["com_err_max_m"]
    if "yaw_err_max_deg" in sc.target:
        assert rep["yaw_err_max_deg"] <= sc.target["yaw_err_max_deg"]


def test_track_subcommand_is_registered():
    from armp_nav.cli import build_parser
    from armp_nav.cli import track as cli
    from armp_nav.physics import scenarios

    args = build_parser().parse_args(["track", "--scenario", "turn360", "--controller", "pd"])
    assert args.func is cli.run and args.scenario == "turn360" and args.controller == "pd"
    with pytest.raises(SystemExit):
        build_parser().parse_args(["track", "--scenario", "moonwalk"])
    from armp_nav.errors import InvalidCommandError

    with pytest.raises(InvalidCommandError, match="unknown physics scenario 'moonwalk'"):
        scenarios.make("moonwalk")
