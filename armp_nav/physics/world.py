"""The pybullet world the tracker runs in: the Aliengo on static scene geometry.

Everything physical is stated here and nowhere else (the report repeats it):

* pybullet DIRECT, gravity 9.81 m/s^2, a fixed step (``TrackConfig.dt``, 1 ms), the
  default constraint solver (50 iterations), no sub-steps;
* pybullet_data's Aliengo URDF loaded with ``URDF_USE_INERTIA_FROM_FILE`` (the URDF's
  own inertias, not ones recomputed from collision shapes), a floating base;
* the 12 leg joints driven only by ``TORQUE_CONTROL``, each torque clipped to the URDF's
  effort limit (44.4 N m) before it is applied, joint speed capped at the URDF's 40
  rad/s (``maxJointVelocity``); pybullet's default velocity motors are switched off
  (zero force), link damping set to zero (the URDF's joint damping and friction are 0);
* contact: lateral friction ``TrackConfig.friction`` on the ground and the toes (and
  every other link), pybullet's default restitution 0, no spinning / rolling friction,
  no contact stiffness or damping override;
* the scene: a plane at ``z = 0`` or any scene mesh as one static concave triangle
  mesh (``GEOM_FORCE_CONCAVE_TRIMESH``).

No external force or torque is ever applied to any link, no constraint is created, and
after the initial pose the base is never reset: the robot moves only by its motors.
"""

from __future__ import annotations

import numpy as np

from armp_nav.errors import PhysicsSceneError
from armp_nav.robot import LEG_NAMES, urdf_path

GRAVITY = 9.81
#: a contact whose normal is within 45 degrees of vertical is one with the ground (floor,
#: stair tread, box top); steeper ones are walls, risers and box sides
GROUND_NORMAL_Z = float(np.cos(np.radians(45.0)))


class World:
    """One pybullet DIRECT client with the robot and the scene.

    State reads return the *trunk link frame* (the frame the planner's ``base_pos`` /
    ``base_quat`` use), not pybullet's base inertial frame.
    """

    def __init__(self, scene=None, dt: float = 1e-3, friction: float = 0.6, up_axis: str | None = None):
        import pybullet as pb

        self.pb = pb
        self.dt = float(dt)
        self.cid = pb.connect(pb.DIRECT)
        c = self.cid
        try:
            pb.setGravity(0, 0, -GRAVITY, physicsClientId=c)
            pb.setTimeStep(self.dt, physicsClientId=c)
            pb.setPhysicsEngineParameter(numSubSteps=0, physicsClientId=c)
            self.scene = self._scene_body(scene, up_axis)
            self.robot = pb.loadURDF(urdf_path(), [0, 0, 0.5], [0, 0, 0, 1], useFixedBase=False,
                                     flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
        except Exception:
            pb.disconnect(c)
            raise
        r = self.robot
        names, self.link_names = {}, {-1: "trunk"}
        for j in range(pb.getNumJoints(r, physicsClientId=c)):
            info = pb.getJointInfo(r, j, physicsClientId=c)
            names[info[1].decode()] = j
            self.link_names[j] = info[12].decode()
        self.joints = [names[f"{n}_{p}_joint"] for n in LEG_NAMES for p in ("hip", "upper", "lower")]
        self.toes = [names[f"{n}_toe_fixed"] for n in LEG_NAMES]
        self.effort = np.array([pb.getJointInfo(r, j, physicsClientId=c)[10] for j in self.joints])
        self.max_velocity = np.array([pb.getJointInfo(r, j, physicsClientId=c)[11] for j in self.joints])
        self.friction = float(friction)
        for link in range(-1, pb.getNumJoints(r, physicsClientId=c)):
            pb.changeDynamics(r, link, lateralFriction=self.friction, linearDamping=0.0, angularDamping=0.0,
                              physicsClientId=c)
        for j, vmax in zip(self.joints, self.max_velocity):
            pb.changeDynamics(r, j, maxJointVelocity=float(vmax), physicsClientId=c)
        pb.changeDynamics(self.scene, -1, lateralFriction=self.friction, physicsClientId=c)
        # off with pybullet's default velocity motors: the joints move only by our torques
        pb.setJointMotorControlArray(r, self.joints, pb.VELOCITY_CONTROL, forces=[0.0] * 12, physicsClientId=c)
        dyn = pb.getDynamicsInfo(r, -1, physicsClientId=c)
        self._inertial = (tuple(dyn[3]), tuple(dyn[4]))  # trunk link frame -> inertial frame
        self._inv_inertial = pb.invertTransform(*self._inertial)
        self.masses = np.array([pb.getDynamicsInfo(r, k, physicsClientId=c)[0]
                                for k in range(-1, pb.getNumJoints(r, physicsClientId=c))])
        self.toe_links = set(self.toes)
        self.steps = 0

    # ------------------------------------------------------------------ setup
    def _scene_body(self, scene, up_axis):
        pb, c = self.pb, self.cid
        if scene is None:
            shape = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
        else:
            from navmesh.meshio import to_triangles

            try:
                v, f = to_triangles(scene, up_axis)
            except Exception as exc:  # noqa: BLE001 - re-raised typed, with the cause
                raise PhysicsSceneError(f"scene {scene!r} does not load as collision geometry: {exc}") from exc
            shape = pb.createCollisionShape(pb.GEOM_MESH, vertices=v.tolist(),
                                            indices=f.reshape(-1).astype(int).tolist(),
                                            flags=pb.GEOM_FORCE_CONCAVE_TRIMESH, physicsClientId=c)
            if shape < 0:
                raise PhysicsSceneError(f"scene {scene!r}: pybullet rejected its {len(f)} triangles")
        return pb.createMultiBody(0, shape, physicsClientId=c)

    def place(self, base_pos, base_quat, joints, base_vel=None, base_angvel=None) -> None:
        """Initial state (before the first step only): trunk link frame pose, joints, velocities."""
        if self.steps:
            raise RuntimeError("World.place is the initial state only; the base is never reset mid-run")
        pb, c = self.pb, self.cid
        com, orn = pb.multiplyTransforms(list(map(float, base_pos)), list(map(float, base_quat)),
                                         *self._inertial)
        pb.resetBasePositionAndOrientation(self.robot, com, orn, physicsClientId=c)
        v = np.zeros(3) if base_vel is None else np.asarray(base_vel, float)
        w = np.zeros(3) if base_angvel is None else np.asarray(base_angvel, float)
        off = np.asarray(com) - np.asarray(base_pos, float)
        pb.resetBaseVelocity(self.robot, (v + np.cross(w, off)).tolist(), w.tolist(), physicsClientId=c)
        for j, q in zip(self.joints, joints):
            pb.resetJointState(self.robot, j, float(q), 0.0, physicsClientId=c)
        pb.performCollisionDetection(physicsClientId=c)  # contacts of the initial pose

    def close(self) -> None:
        if self.cid is not None:
            self.pb.disconnect(self.cid)
            self.cid = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ------------------------------------------------------------------ state
    def base_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(trunk origin (3,), quat (4,) x y z w, origin velocity (3,), angular velocity (3,)), world."""
        pb, c = self.pb, self.cid
        com, orn = pb.getBasePositionAndOrientation(self.robot, physicsClientId=c)
        pos, quat = pb.multiplyTransforms(com, orn, *self._inv_inertial)
        v, w = pb.getBaseVelocity(self.robot, physicsClientId=c)
        pos, v, w = np.array(pos), np.array(v), np.array(w)
        v = v + np.cross(w, pos - np.array(com))
        return pos, np.array(quat), v, w

    def raw_state(self) -> tuple[np.ndarray, ...]:
        """(inertial-frame position (3,), orientation (4,), velocity (3,), angular velocity (3,),
        q (12,), dq (12,)): pybullet's base state as it reports it, and the joints."""
        pb, c, r = self.pb, self.cid, self.robot
        com, orn = pb.getBasePositionAndOrientation(r, physicsClientId=c)
        v, w = pb.getBaseVelocity(r, physicsClientId=c)
        st = pb.getJointStates(r, self.joints, physicsClientId=c)
        return (np.array(com), np.array(orn), np.array(v), np.array(w), np.array([s[0] for s in st]),
                np.array([s[1] for s in st]))

    @property
    def inv_inertial(self):
        """The base inertial frame -> trunk link frame transform (position (3,), quat (4,))."""
        return self._inv_inertial

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q (12,), dq (12,)) in the planner's joint order."""
        st = self.pb.getJointStates(self.robot, self.joints, physicsClientId=self.cid)
        return np.array([s[0] for s in st]), np.array([s[1] for s in st])

    def contacts(self) -> tuple[np.ndarray, np.ndarray, list[str], list[str]]:
        """(toe normal force (4,) N, total contact force on the robot (3,) N world, names of
        other links touching the scene, names of those among them touching it where the
        scene faces up: the ground, normal z >= :data:`GROUND_NORMAL_Z`)."""
        pts = self.pb.getContactPoints(self.robot, self.scene, physicsClientId=self.cid)
        toe_f = np.zeros(4)
        total = np.zeros(3)
        others, ground = [], []
        for p in pts:
            link = p[3]
            # pybullet's contact normal on B (the scene) points towards A (the robot)
            n = np.array(p[7])
            f = p[9] * n + p[10] * np.array(p[11]) + p[12] * np.array(p[13])
            total += f
            if link in self.toe_links:
                toe_f[self.toes.index(link)] += p[9]
            else:
                name = self.link_names[link]
                if name not in others:
                    others.append(name)
                if n[2] >= GROUND_NORMAL_Z and name not in ground:
                    ground.append(name)
        return toe_f, total, others, ground

    def body_penetration(self) -> float:
        """Deepest penetration (m, >= 0) of any link other than the toes into the scene now."""
        pts = self.pb.getContactPoints(self.robot, self.scene, physicsClientId=self.cid)
        return float(max([-p[8] for p in pts if p[3] not in self.toe_links] + [0.0]))

    def whole_body_com(self) -> tuple[np.ndarray, np.ndarray]:
        """(whole-body COM (3,), its velocity (3,)), world, from every link's inertial frame."""
        pb, c = self.pb, self.cid
        com, _ = pb.getBasePositionAndOrientation(self.robot, physicsClientId=c)
        v, _ = pb.getBaseVelocity(self.robot, physicsClientId=c)
        pos, vel = [np.array(com)], [np.array(v)]
        for st in pb.getLinkStates(self.robot, list(range(len(self.masses) - 1)), computeLinkVelocity=1,
                                   physicsClientId=c):
            pos.append(np.array(st[0]))
            vel.append(np.array(st[6]))
        m = self.masses
        return (m[:, None] * np.array(pos)).sum(0) / m.sum(), (m[:, None] * np.array(vel)).sum(0) / m.sum()

    # ------------------------------------------------------------------ act
    def step(self, torques: np.ndarray) -> np.ndarray:
        """Apply ``torques (12,)`` N m, clipped to the URDF effort limits, for one step.
        Returns the applied (clipped) torques."""
        tau = np.clip(torques, -self.effort, self.effort)
        self.pb.setJointMotorControlArray(self.robot, self.joints, self.pb.TORQUE_CONTROL, forces=tau.tolist(),
                                          physicsClientId=self.cid)
        self.pb.stepSimulation(physicsClientId=self.cid)
        self.steps += 1
        return tau
