"""The ARMP planner (:mod:`armp_nav.motion.planner`) behind the motion-backend interface.

One planner steps all ``n`` robots of a (vector) env in one batched forward pass per
30 Hz frame.  A :class:`~armp_nav.sim.actions.BodyCommand` becomes, per robot:

* velocity / discrete / STOP -> ``VelocityCommand(vx, vy, yaw_rate)`` (zero for STOP),
  held for the step's frames;
* waypoint -> ``PathCommand([here, waypoint], waypoint_speed)``.

The planner holds its target on the navmesh itself (``ARMPConfig.constraint``, from
``EnvConfig.allow_sliding``) and puts the feet on the scene's real surfaces.  The robot's navmesh point is the trunk projected onto the
surface under it (snapped when it is over an edge).

When only some sub-envs of a vector env start a new episode, only their robots are
stood up again (``ARMP.reset(index=...)``); the others keep walking undisturbed.
"""

from __future__ import annotations

import math

import numpy as np

from armp_nav.sim.actions import BodyCommand
from armp_nav.sim.backends import MOTION_HZ, RobotState, quat_yaw

_SNAP_RADIUS = 1.0


class BatchedArmp:
    """``n`` robots driven by one :class:`armp_nav.motion.planner.ARMP`."""

    def __init__(self, navmesh, n: int, cfg) -> None:
        from armp_nav.motion.planner import ARMP, ARMPConfig

        self.nm = navmesh
        self.n = int(n)
        self.cfg = cfg
        self.planner = ARMP.load(cfg.armp_model, config=ARMPConfig(constraint=cfg.resolved_constraint))
        self.surface = self._surface(cfg.scene)
        self.frame = None
        self._position = np.zeros((self.n, 3))
        from armp_nav.robot import aliengo

        r = aliengo()
        self._ground_offset = np.array([0.0, 0.0, r.standing_height + r.foot_radius])  # trunk origin -> ground

    @staticmethod
    def _surface(scene: str):
        """The scene's real surfaces (``navmesh.raycast.SurfaceHeights``) for the planner's
        feet: the navmesh is eroded by the agent radius beside walls and stair sides."""
        from navmesh.raycast import SurfaceHeights

        from armp_nav import scenes

        return SurfaceHeights(scenes.load(scene))

    # ------------------------------------------------------------------ state
    def _ground_points(self, base_pos: np.ndarray) -> np.ndarray:
        if self.n == 1:  # one robot: one (3,) query and plain floats (the same numbers)
            x, y, z = base_pos[0].tolist()
            q = [x - 0.0, y - 0.0, z - self._ground_offset.item(2)]
            h = self.nm.height_at(np.array(q))
            if math.isfinite(h):
                return np.array([[q[0], q[1], h]])
        q = base_pos - self._ground_offset
        h = np.asarray(self.nm.height_at(q), float).reshape(-1)
        ok = np.isfinite(h)
        if ok.all():  # the common case: every trunk above the navmesh
            q[:, 2] = h
            return q
        out = q.copy()
        out[ok, 2] = h[ok]
        if (~ok).any():
            snapped = np.asarray(self.nm.snap_point(q[~ok], max_search_radius=_SNAP_RADIUS), float).reshape(-1, 3)
            good = np.isfinite(snapped).all(axis=1)
            fix = np.nonzero(~ok)[0]
            out[fix[good]] = snapped[good]
            out[fix[~good]] = self._position[fix[~good]]  # keep the last known point
        return out

    def _state_of(self, f, ground: bool = True) -> RobotState:
        """The robots' state in frame ``f``; ``ground=False`` keeps ``_position`` as their
        navmesh points (already computed for this very frame)."""
        base = np.asarray(f.base_pos, float).reshape(self.n, 3)
        quat = np.asarray(f.base_quat, float).reshape(self.n, 4)
        if ground:
            self._position = self._ground_points(base)
        return RobotState(
            position=self._position.copy(), yaw=quat_yaw(quat), base_pos=base.copy(), base_quat=quat.copy(),
            joint_angles=np.asarray(f.joint_angles, float).reshape(self.n, 12).copy(),
            contacts=np.asarray(f.contacts, bool).reshape(self.n, 4).copy(),
        )

    def state(self, ground: bool = True) -> RobotState:
        """The state in the current frame; ``ground=False`` right after :meth:`run` reuses
        the ground points it computed for that frame (the same numbers: computing them
        again from the same trunk positions and the same last points gives them back)."""
        return self._state_of(self.frame, ground)

    # ------------------------------------------------------------------ interface
    def reset(self, index: np.ndarray, positions: np.ndarray, yaws: np.ndarray) -> None:
        """Stand robots ``index`` at ``positions (k, 3)`` / ``yaws (k,)``; the others keep
        walking (see the module docstring)."""
        index = np.asarray(index, np.int64)
        positions = np.asarray(positions, float).reshape(-1, 3)
        yaws = np.asarray(yaws, float).reshape(-1)
        if self.frame is None or len(index) == self.n:
            pos = np.zeros((self.n, 3))
            yaw = np.zeros(self.n)
            if len(index) != self.n:
                raise ValueError("the first ARMP reset must place every robot")
            pos[index] = positions
            yaw[index] = yaws
            self._position = pos.copy()
            self.frame = self.planner.reset(position=pos, yaw=yaw, navmesh=self.nm, scene=self.surface)
        else:
            self._position[index] = positions
            self.frame = self.planner.reset(position=positions, yaw=yaws, index=index)

    def commands(self, cmd: BodyCommand, st: RobotState) -> list:
        from armp_nav.motion.commands import PathCommand, VelocityCommand

        out = []
        wp = cmd.uses_waypoint
        for i in range(self.n):
            if wp[i] and not cmd.stop[i]:
                c, s = np.cos(st.yaw[i]), np.sin(st.yaw[i])
                w = cmd.waypoint[i]
                target = st.position[i] + np.array([c * w[0] - s * w[1], s * w[0] + c * w[1], 0.0])
                out.append(PathCommand(np.stack([st.position[i], target]), speed=self.cfg.waypoint_speed))
            else:
                v = cmd.velocity[i] if not cmd.stop[i] else np.zeros(3)
                out.append(VelocityCommand(float(v[0]), float(v[1]), float(v[2])))
        return out

    def run(self, cmd: BodyCommand, st: RobotState, frames: int, record: bool = False):
        """Execute ``cmd`` for ``frames`` 30 Hz frames -> (trajectory, guard events this
        step {kind: (n,)}, walked (n,) metres the robot's navmesh point travelled in 3D,
        as the teleport backend and ``find_path`` measure)."""
        cmds = self.commands(cmd, st)
        before = {k: np.array(v, np.int64).reshape(self.n) for k, v in self.frame.guard.items()}
        traj: list[RobotState] = []
        points = [self._position.copy()]
        for _ in range(max(1, frames)):
            self.frame = self.planner.step(cmds)
            if record:
                s = self._state_of(self.frame)
                traj.append(s)
                points.append(s.position)
            else:  # only the ground point per frame; the full state is built once after the step
                self._position = self._ground_points(np.asarray(self.frame.base_pos, float).reshape(self.n, 3))
                points.append(self._position)
        # the ground point's 3D travel: on stairs it climbs as the navmesh path does.  The
        # frames' distances summed in frame order (cumsum), as one += per frame would
        p = np.stack(points)
        walked = np.cumsum(np.linalg.norm(p[1:] - p[:-1], axis=2), axis=0)[-1]
        guard = {k: np.asarray(v, np.int64).reshape(self.n) - before.get(k, 0) for k, v in self.frame.guard.items()}
        return traj, guard, walked


__all__ = ["BatchedArmp", "MOTION_HZ"]
