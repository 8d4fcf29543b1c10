"""Body and leg collisions of a posed Aliengo with a scene, through pybullet closest points.

The scene is one static concave triangle mesh; the robot is pybullet_data's Aliengo
URDF, posed per frame from the base pose and joint angles from leg IK.  Toe links
are left out (stance toes touch the ground by design); everything else — trunk,
hips, thighs, calves — counts as a collision when it comes closer than
``-tolerance`` (i.e. penetrates deeper than the tolerance).
"""

from __future__ import annotations

import numpy as np

from armp_nav.geometry import quat_to_matrix
from armp_nav.robot import aliengo, leg_ik, leg_ik_reachable, urdf_path
from navmesh.meshio import SceneLike, to_triangles


class CollisionChecker:
    """Per-frame penetration depth of the robot's trunk and legs into a scene."""

    def __init__(self, scene: SceneLike, up_axis: str | None = None):
        import pybullet as pb

        self._pb = pb
        self._cid = pb.connect(pb.DIRECT)
        v, f = to_triangles(scene, up_axis)
        shape = pb.createCollisionShape(
            pb.GEOM_MESH,
            vertices=v.tolist(),
            indices=f.reshape(-1).astype(int).tolist(),
            flags=pb.GEOM_FORCE_CONCAVE_TRIMESH,
            physicsClientId=self._cid,
        )
        self._scene = pb.createMultiBody(0, shape, physicsClientId=self._cid)
        self._robot = pb.loadURDF(urdf_path(), useFixedBase=False, physicsClientId=self._cid)
        self._joints = []
        self._links = {}
        for j in range(pb.getNumJoints(self._robot, physicsClientId=self._cid)):
            info = pb.getJointInfo(self._robot, j, physicsClientId=self._cid)
            if info[2] == pb.JOINT_REVOLUTE:
                self._joints.append(j)
            self._links[j] = info[12].decode()
        self._checked_links = [-1] + [j for j, name in self._links.items() if not name.endswith("toe") and name != "imu_link"]
        # pybullet places a base by its inertial frame, which the URDF puts off the trunk link frame
        dyn = pb.getDynamicsInfo(self._robot, -1, physicsClientId=self._cid)
        self._inertial = (list(dyn[3]), list(dyn[4]))

    def close(self) -> None:
        if self._cid is not None:
            self._pb.disconnect(self._cid)
            self._cid = None

    def __del__(self):  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass

    def link_name(self, link: int) -> str:
        return "trunk" if link == -1 else self._links[link]

    def pose(self, base_pos: np.ndarray, base_quat: np.ndarray, joints: np.ndarray) -> None:
        """Put the trunk link frame at ``base_pos`` / ``base_quat`` (x, y, z, w) and the legs at ``joints``."""
        pb = self._pb
        com, orn = pb.multiplyTransforms(list(map(float, base_pos)), list(map(float, base_quat)), *self._inertial)
        pb.resetBasePositionAndOrientation(self._robot, com, orn, physicsClientId=self._cid)
        for j, q in zip(self._joints, joints):
            pb.resetJointState(self._robot, j, float(q), physicsClientId=self._cid)

    def penetration(self, margin: float = 0.02) -> tuple[float, str]:
        """(deepest penetration in m (>= 0), link name) at the current pose."""
        pb = self._pb
        depth, where = 0.0, ""
        for link in self._checked_links:
            pts = pb.getClosestPoints(self._robot, self._scene, margin, linkIndexA=link, physicsClientId=self._cid)
            for p in pts:
                if -p[8] > depth:
                    depth, where = -p[8], self.link_name(link)
        return depth, where

    def clearance(self, max_distance: float = 0.5, toes: bool = True, body: bool = True) -> tuple[float, str]:
        """(smallest signed distance in m between the robot and the scene — negative: the
        deepest penetration — and the link), over the trunk, hips, thighs, calves (``body``)
        and the toe spheres (``toes``); (inf, "") when nothing is within ``max_distance``."""
        pb = self._pb
        links = (self._checked_links if body else []) + (
            [j for j, n in self._links.items() if n.endswith("toe")] if toes else [])
        best, where = float("inf"), ""
        for link in links:
            for p in pb.getClosestPoints(self._robot, self._scene, max_distance, linkIndexA=link,
                                         physicsClientId=self._cid):
                if p[8] < best:
                    best, where = float(p[8]), self.link_name(link)
        return best, where

    def check(self, motion: dict, stride: int = 1) -> dict:
        """Penetration per checked frame of a motion dict (base_pos, base_quat, feet_pos).

        Returns {"frames": (k,) frame indices, "depth": (k,) m, "link": list of names};
        frames whose feet IK cannot reach are posed at the nominal joints and flagged
        in "unreachable"."""
        base = np.asarray(motion["base_pos"], float)
        quat = np.asarray(motion["base_quat"], float)
        feet = np.asarray(motion["feet_pos"], float)
        R = quat_to_matrix(quat)
        body = np.einsum("tji,tkj->tki", R, feet - base[:, None])
        reach = leg_ik_reachable(body).all(axis=1)
        frames = np.arange(0, len(base), stride)
        nominal = aliengo().nominal_joints
        depth = np.zeros(len(frames))
        links = []
        for i, t in enumerate(frames):
            q = leg_ik(body[t]) if reach[t] else nominal
            self.pose(base[t], quat[t], q)
            depth[i], name = self.penetration()
            links.append(name)
        return {"frames": frames, "depth": depth, "link": links, "unreachable": ~reach[frames]}
