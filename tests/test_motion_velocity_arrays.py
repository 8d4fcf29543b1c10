"""``VelocityCommands``: n velocity commands as one (n, 3) array reach the planner's target
computation without per-robot objects, and give the frames of the n ``VelocityCommand``
objects bit for bit (a batch mixing stopped and moving robots, the jump on the corridor's
box, the velocity feedback); its checks are ``VelocityCommand``'s, per row; the env's
ARMP backend hands the planner the array in the velocity / discrete modes."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

import armp_nav
import navmesh
from armp_nav import scenes
from armp_nav.errors import InvalidCommandError
from armp_nav.motion.commands import VelocityCommand, VelocityCommands
from armp_nav.motion.planner import ARMP, ARMPConfig
from armp_nav.sim.actions import body_command
from armp_nav.sim.armp_adapter import planner_commands

SCENE = "obstacle_corridor"


def _commands(rng: np.random.Generator, n: int, blocks: int) -> list[np.ndarray]:
    """Per block of frames an (n, 3) array: robot 0 walks straight at 0.3 m/s (the box
    ahead: a jump), robot 1 stands (zero row), the others random, some of them stopped."""
    out = []
    for _ in range(blocks):
        v = rng.uniform([-0.3, -0.2, -0.6], [0.8, 0.2, 0.6], (n, 3))
        v[rng.random(n) < 0.3] = 0.0
        v[0] = (0.3, 0.0, 0.0)
        v[1] = 0.0
        out.append(v)
    return out


def _same(a, b, what: str) -> None:
    a, b = np.asarray(a), np.asarray(b)
    assert a.dtype == b.dtype and a.shape == b.shape, what
    assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), what
    if a.dtype.kind == "f":  # bit for bit: the signs of zeros too
        assert np.array_equal(np.signbit(a), np.signbit(b)), what


@pytest.mark.parametrize("config", [ARMPConfig(), ARMPConfig(velocity_feedback=0.5)], ids=["open-loop", "feedback"])
def test_the_array_gives_the_frames_of_the_per_robot_commands_bit_for_bit(config):
    nm = navmesh.NavMesh.load(scenes.SCENES_DIR / f"{SCENE}.navmesh")
    info = scenes.load_info(SCENE)
    n = 6
    rng = np.random.default_rng(7)
    ob = info["features"]["obstacle"]
    start = np.array([ob["x"][0] - 1.0, 0.0, 0.0])  # 1 m before the box, facing it
    pos = np.vstack([start, nm.sample_points(n - 1, rng)])
    yaw = np.r_[0.0, rng.uniform(-np.pi, np.pi, n - 1)]
    scene = scenes.resolve(SCENE)
    arrays, objects = ARMP.load(config=config), ARMP.load(config=config)
    for p in (arrays, objects):
        p.reset(position=pos.copy(), yaw=yaw.copy(), navmesh=nm, scene=scene)
    jumped = False
    for v in _commands(rng, n, 8):
        as_array = VelocityCommands(v)
        as_objects = [VelocityCommand(*row) for row in v.tolist()]
        for _ in range(15):
            fa, fo = arrays.step(as_array), objects.step(as_objects)
            for f in dataclasses.fields(fa):
                a, b = getattr(fa, f.name), getattr(fo, f.name)
                if isinstance(a, dict):
                    assert a.keys() == b.keys()
                    for k in a:
                        _same(a[k], b[k], f"guard[{k}]")
                else:
                    _same(a, b, f.name)
            jumped |= bool(fa.jumping.any())
    assert jumped, "robot 0 should have jumped the corridor's box (the jump targets from the array)"
    assert np.abs(fa.base_pos[2:] - pos[2:]).max() > 0.05, "the moving robots should have moved"


def test_a_row_out_of_range_names_the_robot():
    ok = np.zeros((4, 3))
    cases = [
        (2, 0, np.nan, r"VelocityCommands.v\[2\] must be finite"),
        (1, 2, np.inf, r"VelocityCommands.v\[1\] must be finite"),
        (3, 0, 2.5, r"VelocityCommands.v\[3\] vx must be >= -2 and <= 2 m/s"),
        (0, 1, -2.01, r"VelocityCommands.v\[0\] vy must be"),
        (2, 2, 3.2, r"VelocityCommands.v\[2\] yaw_rate must be"),
    ]
    for i, j, x, match in cases:
        v = ok.copy()
        v[i, j] = x
        with pytest.raises(InvalidCommandError, match=match):
            VelocityCommands(v)
    v = ok.copy()
    v[1, :2] = (1.5, 1.5)  # each in range, hypot 2.12 > 2
    with pytest.raises(InvalidCommandError, match=r"v\[1\] planar speed hypot\(vx, vy\) must be <= 2 m/s, got 2.12"):
        VelocityCommands(v)
    # the ranges' edges are inside them, as for VelocityCommand
    edge = VelocityCommands([[2.0, 0.0, np.pi], [0.0, -2.0, -np.pi]])
    assert edge.v.dtype == np.float64 and not edge.v.flags.writeable


@pytest.mark.parametrize("bad, match", [
    (np.zeros((3, 2)), r"shape \(n, 3\)"), (np.zeros(3), r"shape \(n, 3\)"),
    (np.zeros((2, 3), bool), "real numbers"), (np.array([["a", "b", "c"]]), "real numbers"),
    (np.zeros((2, 3), complex), "real numbers"),
])
def test_a_malformed_array_is_refused(bad, match):
    with pytest.raises(InvalidCommandError, match=match):
        VelocityCommands(bad)


def test_each_row_is_what_the_velocity_command_accepts():
    rng = np.random.default_rng(0)
    v = rng.uniform(-2.2, 2.2, (400, 3))
    for row in v:
        try:
            VelocityCommand(*row)
            ok = True
        except InvalidCommandError:
            ok = False
        if ok:
            VelocityCommands(row[None])
        else:
            with pytest.raises(InvalidCommandError, match=r"v\[0\]"):
                VelocityCommands(row[None])


def test_the_planner_refuses_a_wrong_number_of_rows():
    nm = navmesh.NavMesh.load(scenes.SCENES_DIR / f"{SCENE}.navmesh")
    p = ARMP.load()
    p.reset(position=nm.sample_points(3, np.random.default_rng(0)), yaw=np.zeros(3), navmesh=nm)
    with pytest.raises(InvalidCommandError, match="VelocityCommands of 2 rows for 3 robots"):
        p.step(VelocityCommands(np.zeros((2, 3))))
    assert armp_nav.VelocityCommands is VelocityCommands


def test_the_backend_hands_the_planner_the_array_and_paths_as_objects():
    p = SimpleNamespace(n=3, waypoint_speed=0.4)
    state = SimpleNamespace(position=np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 0.5], [3.0, 1.0, 0.0]]),
                            yaw=np.array([0.0, np.pi / 2, 1.0]))
    vel = np.array([[0.3, -0.1, 0.2], [0.5, 0.0, 0.0], [-0.2, 0.1, -0.4]])
    cmd = body_command(vel, np.full((3, 2), np.nan), np.array([False, True, False]), 0.5)
    out = planner_commands(p, cmd, state)
    assert isinstance(out, VelocityCommands)
    np.testing.assert_array_equal(out.v, [[0.3, -0.1, 0.2], [0.0, 0.0, 0.0], [-0.2, 0.1, -0.4]])
    # waypoint mode: per-robot paths (their own geometry), STOP a zero velocity
    wp = np.array([[1.0, 0.0], [0.5, 0.5], [0.0, 2.0]])
    out = planner_commands(p, body_command(np.zeros((3, 3)), wp, np.array([False, True, False]), 0.5), state)
    assert [type(c).__name__ for c in out] == ["PathCommand", "VelocityCommand", "PathCommand"]
    np.testing.assert_allclose(out[0].points[-1], [1.0, 0.0, 0.0])
    np.testing.assert_allclose(out[2].points[-1], [3.0 - 2 * np.sin(1.0), 1.0 + 2 * np.cos(1.0), 0.0])
    assert out[1] == VelocityCommand(0.0, 0.0, 0.0)
    # every waypoint robot stopped: nothing to follow, the zero array
    out = planner_commands(p, body_command(np.zeros((3, 3)), wp, np.ones(3, bool), 0.5), state)
    assert isinstance(out, VelocityCommands) and not out.v.any()
