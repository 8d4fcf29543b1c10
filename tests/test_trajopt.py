"""SRBD trajectory optimization: tiny builds, the independent check, jumps, stairs, bad input."""

from __future__ import annotations

import argparse
import dataclasses
import json

import numpy as np
import pytest

from armp_nav.errors import InvalidConfigError, LibraryFileError
from armp_nav.trajopt.check import check_motion
from armp_nav.trajopt.gaits import periodic_schedule
from armp_nav.trajopt.library import (
    TASK_KINDS, LibraryConfig, TrajectorySpec, WindowSpec, build_library, build_trajectory,
    check_frames, initial_state, load_library, plan_trajectories, window_schedule, window_target,
)
from armp_nav.trajopt.srbd import TrajOptConfig, solve_window
from armp_nav.trajopt.terrain import BOX_DEPTH, BOX_HEIGHT, STAIR_RISE, make_terrain

TCFG = TrajOptConfig()


def _only(kind: str) -> tuple[float, ...]:
    return tuple(1.0 if k == kind else 0.0 for k in TASK_KINDS)


@pytest.fixture(scope="module")
def tiny_library(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("lib") / "tiny.npz")
    cfg = LibraryConfig(minutes=4.0 / 60.0, seed=3, traj_s=(4.0, 4.0), task_weights=_only("locomotion"))
    summary = build_library(out, cfg, TCFG, progress=False)
    return out, summary, cfg


def test_tiny_library_builds_and_passes_independent_check(tiny_library):
    out, summary, _ = tiny_library
    lib = load_library(out)
    assert summary["n_traj"] >= 2 and summary["failed"] == 0
    assert summary["n_mirrored"] == summary["n_traj"] // 2  # every trajectory and its mirror image
    assert [m["mirrored_of"] for m in lib.meta[1::2]] == [m["traj_id"] for m in lib.meta[::2]]
    a = lib.arrays
    n = a["traj_id"].shape[0]
    assert lib.fps == 30.0
    for key, shape in [("base_pos", (n, 3)), ("base_quat", (n, 4)), ("base_vel", (n, 3)),
                       ("base_angvel", (n, 3)), ("feet_pos", (n, 4, 3)), ("feet_vel", (n, 4, 3)),
                       ("feet_force", (n, 4, 3)), ("contacts", (n, 4)), ("phase", (n,))]:
        assert a[key].shape == shape, key
    assert a["contacts"].dtype == bool
    assert a["terrain_heights"].shape == (n, a["terrain_offsets"].shape[0])
    np.testing.assert_allclose(np.linalg.norm(a["base_quat"], axis=1), 1.0, atol=1e-9)
    for i in range(len(lib.meta)):
        rep = check_frames(lib.trajectory(i), lib.terrain(i), TCFG)
        assert rep.ok, rep.violations


def test_build_is_resumable_and_deterministic(tiny_library, tmp_path):
    out, _, cfg = tiny_library
    again = build_library(out, cfg, TCFG, progress=False)  # every window from the cache
    assert again["solves"] == 0 and again["cached"] >= 1
    first = load_library(out)
    other = str(tmp_path / "same_seed.npz")
    build_library(other, cfg, TCFG, progress=False)
    np.testing.assert_array_equal(load_library(other).arrays["base_pos"], first.arrays["base_pos"])


def test_check_catches_a_tampered_trajectory(tiny_library):
    lib = load_library(tiny_library[0])
    fr = lib.trajectory(0)
    fr["feet_force"] = fr["feet_force"] * 1.2
    rep = check_frames(fr, lib.terrain(0), TCFG)
    assert not rep.ok and any("force_residual" in v for v in rep.violations)


@pytest.fixture(scope="module")
def standing_jump():
    """A jump from standing over the box 0.45 m ahead (one 1.5 s window, leg clearance on)."""
    terrain = make_terrain("box", x0=0.45)
    spec = TrajectorySpec(0, "jump", 0, terrain, (WindowSpec("jump", 2.0, (0.0, 0.0, 0.0), 1.5),),
                          jump_window=0)
    return build_trajectory(spec, TCFG), terrain


def test_jump_has_flight_and_clears_the_box(standing_jump):
    r, terrain = standing_jump
    assert r["stats"]["failed"] == 0, r["stats"]["statuses"]
    fr = r["frames"]
    flight = ~fr["contacts"].any(1)
    assert flight.sum() >= 5  # all four feet off the ground for a sixth of a second or more
    over = (fr["base_pos"][:, 0] > 0.45) & (fr["base_pos"][:, 0] < 0.45 + BOX_DEPTH)
    assert over.any() and fr["base_pos"][over, 2].max() > BOX_HEIGHT + 0.25
    on_box = (fr["feet_pos"][..., 0] > 0.45) & (fr["feet_pos"][..., 0] < 0.45 + BOX_DEPTH)
    assert np.all(fr["feet_pos"][..., 2][on_box] > BOX_HEIGHT)  # feet pass above, never on it
    assert np.all(fr["feet_pos"][-1, :, 0] > 0.45 + BOX_DEPTH)  # landed beyond
    assert check_frames(fr, terrain, TCFG).ok


def test_jump_legs_clear_the_box_in_pybullet(standing_jump):
    """Every frame of the jump, the URDF posed by IK in pybullet: trunk, hips, thighs and calves
    at least ``leg_margin`` (2 cm) from the box, toes at least ``toe_margin`` (1 cm). Without the
    constraint the front thighs and calves sink about 8 cm into the box's far top edge while the
    robot straddles it."""
    import trimesh

    from armp_nav.collision import CollisionChecker
    from armp_nav.robot import leg_ik
    from armp_nav.geometry import quat_to_matrix

    r, terrain = standing_jump
    fr = r["frames"]
    x0, x1 = terrain.edges
    checker = CollisionChecker(trimesh.creation.box(bounds=np.array([[x0, -1.0, 0.0], [x1, 1.0, BOX_HEIGHT]])))
    R = quat_to_matrix(fr["base_quat"])
    body = np.einsum("tji,tkj->tki", R, fr["feet_pos"] - fr["base_pos"][:, None])
    legs, toes = np.inf, np.inf
    for t in range(len(body)):
        checker.pose(fr["base_pos"][t], fr["base_quat"][t], leg_ik(body[t]))
        legs = min(legs, checker.clearance(max_distance=0.3, toes=False)[0])
        toes = min(toes, checker.clearance(max_distance=0.3, body=False)[0])
    checker.close()
    assert legs >= TCFG.leg_margin, legs
    assert toes >= TCFG.toe_margin, toes


def test_check_rejects_legs_in_the_box():
    """The same jump solved without the leg constraint: the feet clear the box, the legs do not,
    and the independent check says so."""
    terrain = make_terrain("box", x0=0.45)
    off = TrajOptConfig(leg_margin=0.0)
    spec = TrajectorySpec(0, "jump", 0, terrain, (WindowSpec("jump", 2.0, (0.0, 0.0, 0.0), 1.5),),
                          jump_window=0)
    r = build_trajectory(spec, off)
    assert r["stats"]["failed"] == 0, r["stats"]["statuses"]
    assert check_frames(r["frames"], terrain, off).ok
    rep = check_frames(r["frames"], terrain, TCFG)
    assert not rep.ok and any(v.startswith("leg_clearance") for v in rep.violations), rep.violations
    assert rep.worst["leg_clearance"] < -0.05


def test_leg_points_match_the_robot_ik_and_casadi():
    import casadi as ca

    from armp_nav.robot import aliengo, leg_fk, leg_ik, leg_ik_reachable
    from armp_nav.trajopt.legs import ca_leg_points, leg_points

    rob = aliengo()
    rng = np.random.default_rng(0)
    feet = rob.nominal_feet + rng.uniform(-1, 1, (300, 4, 3)) * [0.15, 0.08, 0.11]
    feet = feet[leg_ik_reachable(feet).all(1)]
    q = leg_ik(feet).reshape(-1, 4, 3)
    T, K, F = leg_points(feet)
    # knee and thigh joint by forward kinematics of the IK's angles (calf and thigh of zero length)
    np.testing.assert_allclose(F, leg_fk(q), atol=1e-12)
    short = dataclasses.replace(rob, calf_length=0.0)
    np.testing.assert_allclose(K, leg_fk(q, short), atol=1e-12)
    np.testing.assert_allclose(T, leg_fk(q, dataclasses.replace(rob, calf_length=0.0, thigh_length=0.0)), atol=1e-12)
    d = ca.SX.sym("d", 3)
    for j in range(4):
        f = ca.Function("f", [d], list(ca_leg_points(ca, d, j)))
        for i in range(0, len(feet), 37):
            t, k = f(feet[i, j] - rob.hip_offsets[j])
            np.testing.assert_allclose(np.asarray(t).ravel(), T[i, j], atol=1e-12)
            np.testing.assert_allclose(np.asarray(k).ravel(), K[i, j], atol=1e-12)


def test_smooth_box_clearance_never_overestimates():
    import casadi as ca

    from armp_nav.trajopt.legs import box_sdf, ca_box_clearance

    p = ca.SX.sym("p", 3)
    f = ca.Function("f", [p], [ca_box_clearance(ca, p, 1.0, 1.4, 0.2, TCFG.leg_beta)])
    rng = np.random.default_rng(1)
    pts = np.c_[rng.uniform(0.7, 1.7, 4000), rng.uniform(-0.2, 0.2, 4000), rng.uniform(0.0, 0.5, 4000)]
    smooth = np.array([float(f(x)) for x in pts])
    exact = box_sdf(pts, [1.0, -50.0, -1.0], [1.4, 50.0, 0.2])
    assert np.all(smooth <= exact + 1e-12)
    far = np.abs(smooth - exact)[(pts[:, 0] < 0.9) & (pts[:, 2] < 0.15)]  # beside the near face, below the top
    assert far.max() < np.log(3.0) / TCFG.leg_beta + 1e-9


def test_windows_without_the_leg_constraint_keep_their_cache_keys():
    """Their key leaves the leg settings out, so a library cache built before them stays valid
    for every window the constraint does not touch."""
    from dataclasses import asdict

    from armp_nav.trajopt.library import _tcfg_key
    from armp_nav.trajopt.srbd import uses_leg_clearance

    start = initial_state()
    flat = _tcfg_key(TCFG, make_terrain("flat"), start, np.array([0.8, 0.0, 0.0]))
    assert flat == {k: v for k, v in asdict(TCFG).items() if k not in TCFG.leg_fields()}
    assert not any(k.startswith("leg_") or k == "toe_margin" for k in flat)
    box = make_terrain("box", x0=0.45)
    assert uses_leg_clearance(box, 0.0, 1.5, TCFG)
    assert _tcfg_key(TCFG, box, start, np.array([1.5, 0, 0])) == asdict(TCFG)
    assert not uses_leg_clearance(make_terrain("box", x0=3.0), 0.0, 0.8, TCFG)
    assert not uses_leg_clearance(box, 0.0, 1.5, TrajOptConfig(leg_margin=0.0))


def test_retry_of_a_leg_window_is_a_different_problem():
    """A jump window's retry command changes nothing, so its retry samples the legs one point
    denser (same margins, so the same check); windows without the constraint keep their key."""
    from armp_nav.trajopt.library import _retry_config, _tcfg_key

    retry = _retry_config(TCFG)
    assert retry.leg_samples == TCFG.leg_samples + 1 and retry.leg_margin == TCFG.leg_margin
    start = initial_state()
    box, flat = make_terrain("box", x0=0.45), make_terrain("flat")
    target = np.array([1.5, 0.0, 0.0])
    assert _tcfg_key(retry, box, start, target) != _tcfg_key(TCFG, box, start, target)
    assert _tcfg_key(retry, flat, start, target) == _tcfg_key(TCFG, flat, start, target)


def test_jump_from_a_moving_trot_lands_into_the_next_speed():
    """Trot at 0.4 m/s, two-hop over the box 0.45 m after the approach, trot on at 0.2 m/s."""
    terrain = make_terrain("box", x0=0.4 * 2.0 + 0.45)
    wins = (WindowSpec("trot", 2.0, (0.4, 0.0, 0.0), 2.0), WindowSpec("jump", 2.0, (0.0, 0.0, 0.0), 1.5),
            WindowSpec("trot", 2.0, (0.2, 0.0, 0.0), 2.0))
    r = build_trajectory(TrajectorySpec(0, "jump", 0, terrain, wins, jump_window=1), TCFG)
    assert r["stats"]["failed"] == 0, r["stats"]["statuses"]
    fr = r["frames"]
    assert (~fr["contacts"][60:106].any(1)).sum() >= 10  # two flights of about 0.3 s
    landing = 60 + 45  # last knot of the jump window
    assert fr["base_vel"][landing, 0] == pytest.approx(0.2, abs=0.15)
    assert check_frames(fr, terrain, TCFG).ok


def test_stair_window_ends_one_step_higher():
    terrain = make_terrain("stairs_up", x0=0.35, n_steps=1)
    start = initial_state()
    contacts, _ = periodic_schedule("trot", 2.0, 61, TCFG.dt)
    res = solve_window(contacts, start, np.array([0.75, 0.0, 0.0]), terrain, TCFG)
    assert res.success, res.status
    assert res.com[-1, 2] - start.com[2] == pytest.approx(STAIR_RISE, abs=0.05)
    assert np.all(res.feet[-1, :, 0] > 0.35)
    assert np.allclose(res.feet[-1, :, 2], STAIR_RISE + 0.0265, atol=3e-3)


def test_force_is_continuous_across_window_joins():
    """The first knot's force continues the previous window's last: without that term the
    join is a jump of about 140 N, three times the largest step inside a window."""
    wins = (WindowSpec("trot", 2.0, (0.4, 0.0, 0.2), 2.0), WindowSpec("trot", 2.0, (0.5, 0.05, 0.0), 2.0))
    r = build_trajectory(TrajectorySpec(0, "locomotion", 0, make_terrain("flat"), wins), TCFG)
    assert r["stats"]["failed"] == 0, r["stats"]["statuses"]
    fr = r["frames"]
    step = np.linalg.norm(np.diff(fr["feet_force"], axis=0), axis=-1)
    step = np.where(fr["contacts"][1:] & fr["contacts"][:-1], step, 0.0).max(1)  # (T-1,) N
    inside = step[:58].max()
    assert step[59:61].max() < 1.5 * inside, (step[59:61], inside)
    assert r["stats"]["windows"][1]["warm"]  # the second window started from the first's solution


def test_infeasible_task_is_a_reported_failure_not_an_exception():
    start = initial_state()
    contacts, _ = periodic_schedule("trot", 2.0, 31, TCFG.dt)
    res = solve_window(contacts, start, np.array([3.0, 0.0, 0.0]), make_terrain("flat"),
                       TrajOptConfig(max_iter=40))
    assert not res.success
    assert res.status in ("Infeasible_Problem_Detected", "Maximum_Iterations_Exceeded",
                          "Restoration_Failed", "Maximum_WallTime_Exceeded", "Local_Infeasibility")
    spec = TrajectorySpec(0, "locomotion", 0, make_terrain("flat"),
                          (WindowSpec("trot", 2.0, (2.5, 0.0, 0.0), 1.0),))
    r = build_trajectory(spec, TrajOptConfig(max_iter=40))
    assert r["frames"] is None and r["stats"]["failed"] == 2 and len(r["stats"]["statuses"]) == 2


@pytest.mark.parametrize("kwargs, field", [
    (dict(dt=0.05), "dt"), (dict(mu=0.0), "mu"), (dict(foot_box=(0.1, 0.1)), "foot_box"),
    (dict(max_iter=0), "max_iter"), (dict(w_height=-1.0), "w_height"), (dict(leg_margin=-0.01), "leg_margin"),
    (dict(leg_samples=1), "leg_samples"), (dict(leg_beta=1.0), "leg_beta"),
])
def test_invalid_trajopt_config(kwargs, field):
    with pytest.raises(InvalidConfigError, match=f"TrajOptConfig.{field}"):
        TrajOptConfig(**kwargs)


def test_trajopt_config_takes_a_list_foot_box_and_stays_hashable():
    cfg = TrajOptConfig(foot_box=[0.15, 0.1, 0.11])
    assert cfg.foot_box == (0.15, 0.1, 0.11) and cfg == TrajOptConfig()
    hash(cfg)


@pytest.mark.parametrize("kwargs, field", [
    (dict(minutes=0), "minutes"), (dict(workers=0), "workers"), (dict(executor="dask"), "executor"),
    (dict(address="ray://x:1"), "address"), (dict(window_s=1.3), "window_s"), (dict(seed=-1), "seed"),
])
def test_invalid_library_config(kwargs, field):
    with pytest.raises(InvalidConfigError, match=f"LibraryConfig.{field}"):
        LibraryConfig(**kwargs)


def test_plan_is_deterministic_and_sized():
    cfg = LibraryConfig(minutes=10.0, seed=7)
    a, b = plan_trajectories(cfg), plan_trajectories(cfg)
    assert a == b
    assert sum(w.duration for s in a for w in s.windows) >= 600.0 - 1e-6
    assert {s.kind for s in a} >= {"locomotion", "jump"}


def test_load_library_errors(tmp_path):
    with pytest.raises(LibraryFileError, match="does not exist"):
        load_library(str(tmp_path / "nope.npz"))
    bad = tmp_path / "bad.npz"
    np.savez(bad, format_version=99)
    with pytest.raises(LibraryFileError, match="format_version 99"):
        load_library(str(bad))


def test_cli_build_and_show(tmp_path, tiny_library, capsys):
    from armp_nav.cli import library as cmd

    parser = argparse.ArgumentParser()
    cmd.register(parser.add_subparsers(dest="command"))
    png = str(tmp_path / "t.png")
    args = parser.parse_args(["show-trajectory", tiny_library[0], "--id", "0", "--png", png])
    assert args.func(args) == 0
    with open(png, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    out = str(tmp_path / "cli.npz")
    args = parser.parse_args(["build-library", "--out", out, "--minutes", "0.034", "--seed", "1",
                              "--no-progress"])
    assert args.func(args) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert json.loads(lines[-2])["n_traj"] >= 0
    manifest = json.loads(open(out + ".manifest.json").read())
    import hashlib

    assert manifest["sha256"] == hashlib.sha256(open(out, "rb").read()).hexdigest()
    assert manifest["command"].startswith("armp-nav build-library") and "--seed 1" in manifest["command"]


@pytest.mark.slow
def test_two_worker_build_equals_one_worker_build(tmp_path):
    """Process-pool build (longest trajectories first) writes the same file as the serial one."""
    kw = dict(minutes=12.0 / 60.0, seed=11, traj_s=(4.0, 6.0))
    a, b = str(tmp_path / "one.npz"), str(tmp_path / "two.npz")
    build_library(a, LibraryConfig(workers=1, **kw), TCFG, progress=False)
    build_library(b, LibraryConfig(workers=2, **kw), TCFG, progress=False)
    la, lb = load_library(a), load_library(b)
    np.testing.assert_array_equal(la.arrays["base_pos"], lb.arrays["base_pos"])
    assert [m["kind"] for m in la.meta] == [m["kind"] for m in lb.meta]
