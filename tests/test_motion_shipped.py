"""The shipped ARMP model (armp_nav/data/): present, small, documented, and it walks."""

from __future__ import annotations

import json

import numpy as np

import armp_nav
from armp_nav.motion.features import INPUT, OUTPUT
from armp_nav.motion.planner import SHIPPED_MODEL


def test_shipped_model_is_small_and_has_a_manifest():
    assert SHIPPED_MODEL.exists(), f"{SHIPPED_MODEL} is part of the package"
    assert SHIPPED_MODEL.stat().st_size <= 10e6
    manifest = json.loads(SHIPPED_MODEL.with_suffix(".json").read_text())
    assert manifest["command"].startswith("armp-nav train")
    assert manifest["library"]["n_traj"] > 0 and manifest["library"]["motion_s"] > 0
    assert manifest["library"]["rebuild"].startswith("armp-nav build-library")
    assert isinstance(manifest["train_config"]["seed"], int)
    assert manifest["figures"]["epochs"] >= 1 and np.isfinite(manifest["figures"]["best_val"])
    assert manifest["layout"]["input"] == INPUT.signature() and manifest["layout"]["output"] == OUTPUT.signature()
    jump = manifest["jump"]  # the library's mean jump, the planner's jump target
    assert jump["n"] >= 1 and jump["first"] < 0 and -0.5 < jump["takeoff_m"] < 0
    assert max(jump["speed"]) > 1.0  # the take-off burst


def test_shipped_model_was_trained_on_the_shipped_library_manifest():
    """The library stays out of git; its manifest ships: the model's training library is the
    one it describes, of at least the paper's 43 minutes of optimised motion (mirrors aside)."""
    lib = json.loads((SHIPPED_MODEL.parent / "library_manifest.json").read_text())
    model = json.loads(SHIPPED_MODEL.with_suffix(".json").read_text())
    assert lib["command"].startswith("armp-nav build-library")
    assert lib["sha256"] == model["library"]["sha256"]
    assert lib["frames"] == model["library"]["n_frames"] and lib["failed"] == 0
    unique_s = lib["motion_s"] * (lib["trajectories"] - lib["mirrored"]) / lib["trajectories"]
    assert unique_s >= 43 * 60
    assert set(lib["trajectories_by_kind"]) >= {"locomotion", "turn", "stairs_up", "stairs_down", "jump", "slope"}


def test_shipped_model_walks_forward_with_a_gait():
    planner = armp_nav.ARMP.load()
    planner.reset(position=(0.0, 0.0, 0.0), yaw=0.0)
    frames = [planner.step(armp_nav.VelocityCommand(0.3, 0.0, 0.0)) for _ in range(120)]
    v = np.array([f.base_vel[0] for f in frames[60:]])
    assert 0.15 < v.mean() < 0.45
    contacts = np.array([f.contacts for f in frames[30:]])
    assert (~contacts).any(0).all(), "every foot swings at some point"
    assert frames[-1].guard["nan"] == 0


def test_shipped_model_stands_still_on_flat_ground_without_a_navmesh():
    """Regression: without a navmesh the feet's ground was taken at the feet's own height,
    so the stair lift raised a standing robot to 2 m."""
    r = armp_nav.robot.aliengo()
    planner = armp_nav.ARMP.load()
    planner.reset(position=(0.0, 0.0, 0.2), yaw=0.4)
    frames = [planner.step(armp_nav.VelocityCommand(0.0, 0.0, 0.0)) for _ in range(150)]
    z = np.array([f.base_pos[2] for f in frames]) - 0.2
    nominal = r.standing_height + r.foot_radius
    assert np.all(np.abs(z - nominal) < 0.08), (z.min(), z.max(), nominal)
    assert sum(frames[-1].guard.values()) == 0
    feet = np.array([f.feet_pos for f in frames])
    assert np.all(feet[..., 2] >= 0.2 + r.foot_radius - 1e-9)


def test_shipped_model_turns_round_for_a_path_behind_it():
    """A path that starts behind the robot is a turn in place, then a walk: no guard event
    (the old target, an instant about-face with a backward dash, diverged the model)."""
    planner = armp_nav.ARMP.load()
    yaw0 = 0.7
    planner.reset(position=(0.0, 0.0, 0.0), yaw=yaw0)
    back = -np.array([np.cos(yaw0), np.sin(yaw0), 0.0])
    cmd = armp_nav.PathCommand(np.stack([np.zeros(3), 1.5 * back]), speed=0.5)
    frames = [planner.step(cmd) for _ in range(240)]
    assert sum(frames[-1].guard.values()) == 0, frames[-1].guard
    first = frames[29]  # after 1 s: turned, hardly moved
    assert np.linalg.norm(first.base_pos[:2]) < 0.15
    q = frames[-1].base_quat
    yaw = np.arctan2(2 * (q[3] * q[2] + q[0] * q[1]), 1 - 2 * (q[1] ** 2 + q[2] ** 2))
    assert abs((yaw - (yaw0 + np.pi) + np.pi) % (2 * np.pi) - np.pi) < 0.35
    assert np.linalg.norm(frames[-1].base_pos[:2] - 1.5 * back[:2]) < 0.25


def test_robot_stands_up_on_the_stairs_and_beside_the_stair_opening():
    """Regression: with the scene's surface, a foot ray from above the trunk could land on a
    tread (or ledge) out of the leg's reach and reset raised UnreachableTargetError."""
    from navmesh.raycast import SurfaceHeights

    from armp_nav import scenes
    from armp_nav.scenes import load_navmesh
    from armp_nav.robot import aliengo

    nm, _ = load_navmesh("two_story_house")
    surface = SurfaceHeights(scenes.load("two_story_house"))
    planner = armp_nav.ARMP.load()
    lo, hi = aliengo().joint_lower, aliengo().joint_upper
    for near in ([4.1, 9.13, 0.84], [4.26, 9.23, 1.05], [8.85, 6.3, 1.68]):
        start = nm.snap_point(np.array([near]), max_search_radius=0.1)[0]
        assert np.isfinite(start).all()
        for yaw in (0.0, 1.57, 3.14, -1.57):
            f = planner.reset(position=start, yaw=yaw, navmesh=nm, scene=surface)
            assert np.isfinite(f.joint_angles).all()
            assert np.all(f.joint_angles >= lo - 1e-9) and np.all(f.joint_angles <= hi + 1e-9)
            assert np.all(np.abs(f.feet_pos[:, 2] - start[2]) < 0.45)
            for _ in range(10):
                f = planner.step(armp_nav.VelocityCommand(0.0, 0.0, 0.0))
            assert np.isfinite(f.base_pos).all()


def test_stance_feet_never_slide_on_the_stairs():
    """Down the house's stairs (where the front feet stand a tread or two below the hind
    ones): a foot shown in stance in two frames running is held exactly where it was,
    unless the reach guard moved it; a foot the network carries away is re-stepped (lifted
    for a frame, counted as guard "restep"), never dragged along the tread."""
    from navmesh.raycast import SurfaceHeights

    from armp_nav import scenes
    from armp_nav.scenes import load_navmesh

    nm, info = load_navmesh("two_story_house")
    planner = armp_nav.ARMP.load()
    top = nm.snap_point(np.array([[5.9, 9.4, 1.68]]))[0]
    bottom = nm.snap_point(np.array([[2.4, 9.4, 0.0]]))[0]
    path = nm.find_path(top, bottom)
    assert path.found and path.geodesic_distance < 5.0
    planner.reset(position=top, yaw=np.pi, navmesh=nm, scene=SurfaceHeights(scenes.load("two_story_house")))
    cmd = armp_nav.PathCommand(path.points, speed=0.3)
    frames = [planner.step(cmd) for _ in range(600)]
    assert frames[-1].base_pos[2] < 0.6, "went down to the ground floor"
    shown = np.array([f.contacts for f in frames])
    held = np.array([f.locked for f in frames])
    guarded = np.array([f.reach_guarded for f in frames])
    both = shown[1:] & shown[:-1]
    assert np.all(held[1:][both] | guarded[1:][both])
    feet = np.array([f.feet_pos for f in frames])
    moved = np.linalg.norm(feet[1:, :, :2] - feet[:-1, :, :2], axis=-1)
    assert np.all(moved[both & held[1:]] == 0.0)
    from armp_nav.feasibility import slip

    assert slip({"feet_pos": feet, "contacts": shown}).max() < 1e-9
