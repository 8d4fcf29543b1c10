"""A video of a tracked run: the simulated robot (and the plan's pose as a red ghost) in the
scene, rendered by pybullet's TinyRenderer (CPU), written as H.264 MP4 by
:class:`armp_nav.sim.video.FrameWriter`.

Rendering replays the recorded :class:`~armp_nav.physics.TrackResult` in a separate
pybullet client (poses set per frame, never stepped): it shows what the physics run
did and has no part in it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from armp_nav.errors import InvalidConfigError


def _pose(pb, world, body, pos, quat, joints):
    com, orn = pb.multiplyTransforms(list(map(float, pos)), list(map(float, quat)), *world._inertial)
    pb.resetBasePositionAndOrientation(body, com, orn, physicsClientId=world.cid)
    for j, q in zip(world.joints, joints):
        pb.resetJointState(body, j, float(q), 0.0, physicsClientId=world.cid)


def tracking_video(result, path: str | Path, scene=None, up_axis: str | None = None, width: int = 480,
                   height: int = 360, fps: float = 30.0, ghost: bool = True, distance: float = 1.6) -> Path:
    """Write ``path`` (.mp4): a chase camera on the tracked robot, the planned pose as a
    ghost, one video frame per plan frame up to ``fps`` (every k-th frame for less).

    ``scene`` / ``up_axis``: what the run was tracked in (None: the plane)."""
    from armp_nav.physics.world import World
    from armp_nav.sim.video import FrameWriter, caption

    for name, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or not isinstance(v, int) or not 16 <= v <= 4096:
            raise InvalidConfigError(f"tracking_video {name} must be an int in [16, 4096], got {v!r}")
    plan_fps = 1.0 / float(result.plan.t[1] - result.plan.t[0])
    if not (isinstance(fps, (int, float)) and np.isfinite(fps) and 0 < fps <= plan_fps):
        raise InvalidConfigError(f"tracking_video fps must be in (0, {plan_fps:g}], got {fps!r}")
    path = Path(path)
    if path.suffix != ".mp4":
        raise InvalidConfigError(f"tracking_video path must end in .mp4, got {str(path)!r}")
    every = max(1, int(round(plan_fps / fps)))
    writer = FrameWriter(path.parent, fps=plan_fps / every, png=False, name=path.stem)
    with World(scene, up_axis=up_axis) as w:
        pb, c = w.pb, w.cid
        if scene is not None:  # a visual shape for the scene mesh (the collision mesh has none)
            from navmesh.meshio import to_triangles

            v, f = to_triangles(scene, up_axis)
            vis = pb.createVisualShape(pb.GEOM_MESH, vertices=v.tolist(), indices=f.reshape(-1).astype(int).tolist(),
                                       rgbaColor=[0.75, 0.75, 0.7, 1], physicsClientId=c)
            pb.createMultiBody(0, -1, vis, physicsClientId=c)
        ghost_id = None
        if ghost:
            from armp_nav.robot import urdf_path

            ghost_id = pb.loadURDF(urdf_path(), [0, 0, 0.5], useFixedBase=False, flags=pb.URDF_USE_INERTIA_FROM_FILE,
                                   physicsClientId=c)
            for link in range(-1, pb.getNumJoints(ghost_id, physicsClientId=c)):
                pb.changeVisualShape(ghost_id, link, rgbaColor=[0.9, 0.2, 0.2, 0.35], physicsClientId=c)
        proj = pb.computeProjectionMatrixFOV(60, width / height, 0.05, 30.0, physicsClientId=c)
        plan = result.plan
        com_err = np.linalg.norm(result.com - plan.com[:len(result.t)], axis=1)
        for i in range(0, len(result.t), every):
            _pose(pb, w, w.robot, result.base_pos[i], result.base_quat[i], result.joint_angles[i])
            if ghost_id is not None:
                _pose(pb, w, ghost_id, plan.base_pos[i], plan.base_quat[i], plan.joint_angles[i])
            yaw = float(np.degrees(np.arctan2(*(plan.R[i][[1, 0], 0]))))
            view = pb.computeViewMatrixFromYawPitchRoll(list(map(float, result.base_pos[i])), distance, yaw - 60.0,
                                                        -25.0, 0.0, 2, physicsClientId=c)
            img = pb.getCameraImage(width, height, view, proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=c)
            rgb = np.reshape(np.asarray(img[2], np.uint8), (height, width, 4))[:, :, :3]
            writer.add(caption(rgb, f"t = {result.t[i]:.2f} s  COM err {100 * com_err[i]:.1f} cm  (red: plan)"))
    out = writer.close()
    return out if out is not None else path
