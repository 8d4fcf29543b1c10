"""Fuzzing the environment's inputs: actions, ``reset(options=...)``, episodes, config.

On a tiny procedural room (teleport motion, every action mode) and a few ARMP steps,
each generated input must give either a typed error of the documented family (the
project's errors, subclasses of ValueError: InvalidCommandError for actions,
InvalidConfigError for options and config, EpisodeFileError for episodes) or a valid
answer (an observation inside the observation space, a finite reward, bool flags),
within a time bound (a hang fails the test), and the env must keep working after it.
The default run draws a few dozen inputs per test; ``pytest -m slow`` many more.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from _helpers import no_hang, scene_file_fixture
from armp_nav.errors import ArmpNavError, EpisodeFileError, InvalidCommandError, InvalidConfigError
from armp_nav.sim import episodes as ep
from armp_nav.sim.config import EnvConfig
from armp_nav.sim.env import PointNavEnv

NO_CAMERA = dict(sensors=("pointgoal_with_gps_compass", "proprio"))
MODES = ("velocity", "discrete", "waypoint")
TIME_LIMIT_S = 20.0  # per call: a hang detector, not a speed check (speed lives in benchmarks/)
FAST = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
                derandomize=True)
SLOW = settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


def tiny_room() -> trimesh.Scene:
    s = trimesh.Scene()
    t = 0.1
    for name, lo, hi in [("floor", (-t, -t, -t), (3 + t, 3 + t, 0.0)), ("w", (-t, -t, 0), (0, 3 + t, 1.0)),
                         ("e", (3, -t, 0), (3 + t, 3 + t, 1.0)), ("s", (0, -t, 0), (3, 0, 1.0)),
                         ("n", (0, 3, 0), (3, 3 + t, 1.0)), ("box", (1.3, 1.3, 0), (1.7, 1.7, 0.6))]:
        lo, hi = np.array(lo, float), np.array(hi, float)
        m = trimesh.creation.box(extents=hi - lo)
        m.apply_translation((lo + hi) / 2)
        s.add_geometry(m, geom_name=name, node_name=name)
    return s


room = scene_file_fixture("room", tiny_room, "tiny_room.glb")


@pytest.fixture(scope="module")
def envs(room):
    out = {m: PointNavEnv(scene=room, motion="teleport", action_mode=m, **NO_CAMERA) for m in MODES}
    for e in out.values():
        e.reset(seed=0)
    yield out
    for e in out.values():
        e.close()


def check_valid(env, obs, reward=0.0, terminated=False, truncated=False, info=None) -> None:
    assert env.observation_space.contains(obs), obs
    for v in obs.values():
        assert not np.isnan(v).any()
    assert isinstance(reward, float) and math.isfinite(reward)
    assert isinstance(terminated, bool) and isinstance(truncated, bool)
    if info is not None:
        assert math.isfinite(info["distance_to_goal"]) and info["episode_id"]


def still_works(env) -> None:
    """After any input the env resets and steps normally."""
    obs, info = env.reset(seed=1)
    check_valid(env, obs, info=info)
    check_valid(env, *env.step(env.action_space.sample()))


# --------------------------------------------------------------------------- actions
_DTYPES = st.sampled_from([np.float32, np.float64, np.float16, np.int64, np.int8, np.uint8, np.bool_, np.complex128,
                           np.dtype(">f8"), np.dtype("<f4")])
_ELEMENTS = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.sampled_from([0.0, -1.0, 1.0, 1e300, -1e300])


@st.composite
def arrays(draw):
    dtype = np.dtype(draw(_DTYPES))
    shape = draw(hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4))
    if dtype.kind == "f":
        elements = st.floats(allow_nan=True, allow_infinity=True, width=dtype.itemsize * 8)
    elif dtype.kind == "c":
        elements = st.complex_numbers(allow_nan=True, allow_infinity=True, max_magnitude=1e300)
    else:
        elements = None
    return draw(hnp.arrays(dtype, shape, elements=elements))


actions = st.one_of(
    arrays(),
    st.lists(_ELEMENTS, min_size=0, max_size=4),
    st.lists(st.lists(_ELEMENTS, max_size=3), max_size=3),
    st.integers(min_value=-10, max_value=10) | st.integers(),
    _ELEMENTS,
    st.sampled_from([None, "MOVE_FORWARD", b"\x01", True, False, {}, object(), [1, "a", 2], (0.0, 0.0, 0.0),
                     [0.1, 0.2, 0.3], 1 + 2j, [np.nan, 0.0, 0.0]]),
)


def step_or_refuse(env, action) -> None:
    """One step: a valid answer, or InvalidCommandError naming the action space."""
    if env._needs_reset:
        env.reset(seed=0)
    try:
        with no_hang(TIME_LIMIT_S):
            out = env.step(action)
    except InvalidCommandError as exc:
        assert "action" in str(exc) and "action space" in str(exc)
        return
    check_valid(env, *out)


@pytest.mark.parametrize("mode", MODES)
@FAST
@given(action=actions)
def test_fuzz_actions(envs, mode, action):
    step_or_refuse(envs[mode], action)


@pytest.mark.slow
@pytest.mark.parametrize("mode", MODES)
@SLOW
@given(action=actions)
def test_fuzz_actions_long(envs, mode, action):
    step_or_refuse(envs[mode], action)


def test_fuzzed_actions_leave_the_env_working(envs):
    for mode, env in envs.items():
        for bad in (np.array([np.nan] * 3), np.ones(3, complex), np.ones(2, bool), "x", [[1.0, 2.0]]):
            with pytest.raises(InvalidCommandError, match="action space"):
                env.reset(seed=0)
                env.step(bad)
        still_works(env)


@pytest.mark.parametrize("action,mode", [(np.array([1 + 1j, 0, 0]), "velocity"), (np.array([True, False, True]), "velocity"),
                                         (np.array(True), "discrete"), (np.array([0.5j, 0]), "waypoint")])
def test_complex_and_bool_actions_are_refused_naming_them(envs, action, mode):
    env = envs[mode]
    env.reset(seed=0)
    with pytest.raises(InvalidCommandError, match=r"(complex numbers|booleans).*action space"):
        env.step(action)


def test_out_of_box_actions_are_clipped_as_documented(envs):
    """Finite inputs outside [-1, 1] act as the box's edge (Habitat's clipping)."""
    env = envs["velocity"]
    states = []
    for a in (np.array([5.0, -7.0, 30.0]), np.array([1.0, -1.0, 1.0])):
        env.reset(seed=2)
        env.step(a)
        states.append(env.sim.state.copy())
    np.testing.assert_array_equal(states[0].position, states[1].position)
    np.testing.assert_array_equal(states[0].yaw, states[1].yaw)


# --------------------------------------------------------------------------- reset options and episodes
_coords = st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64) | st.floats(0.0, 3.0), min_size=0,
                   max_size=4)
_good_xyz = st.tuples(st.floats(0.4, 2.6), st.floats(0.4, 2.6), st.just(0.0)).map(list)
# the same points in Habitat's frame (episode dicts): (x, y, z)_h = (x, z, -y)
_good_xyz_h = _good_xyz.map(lambda p: [p[0], p[2], -p[1]])


@st.composite
def quaternions(draw):
    kind = draw(st.sampled_from(["unit_y", "zero", "scaled", "tilted", "random", "near_unit", "old_unit_z"]))
    yaw = draw(st.floats(-math.pi, math.pi))
    q = [0.0, math.sin(yaw / 2), 0.0, math.cos(yaw / 2)]  # Habitat's: about +y
    if kind == "old_unit_z":
        return [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]
    if kind == "zero":
        return [0.0, 0.0, 0.0, 0.0]
    if kind == "scaled":
        return [v * draw(st.floats(0.0, 10.0)) for v in q]
    if kind == "tilted":
        return [0.5, 0.5, 0.5, 0.5]
    if kind == "near_unit":
        return [v * (1.0 + draw(st.floats(-2e-3, 2e-3))) for v in q]
    if kind == "random":
        return draw(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=0, max_size=5))
    return q


@st.composite
def habitat_episodes(draw):
    d = {
        "episode_id": draw(st.text(max_size=5) | st.integers()),
        "scene_id": draw(st.sampled_from(["ROOM", "ROOM", "two_story_house", "", "nope.glb"])),
        "start_position": draw(_good_xyz_h | _coords),
        "start_rotation": draw(quaternions()),
        "goals": draw(st.sampled_from([None, [], [{}]]) | _good_xyz_h.map(lambda p: [{"position": p, "radius": None}])
                      | _coords.map(lambda p: [{"position": p}])),
        "info": draw(st.sampled_from([None, {}, {"geodesic_distance": "x"}, {"geodesic_distance": 1.0}])),
    }
    drop = draw(st.sets(st.sampled_from(list(d)), max_size=2))
    return {k: v for k, v in d.items() if k not in drop}


options = st.one_of(
    st.none(),
    st.dictionaries(st.sampled_from(["episode", "seed", "navmesh", "episodes", "", "Episode"]),
                    st.none() | st.integers(-3, 3) | st.text(max_size=3), max_size=3),
    st.builds(lambda e: {"episode": e}, habitat_episodes()),
    st.sampled_from([[], "episode", 3, {"episode": True}, {"episode": 1.5}, {"episode": object()}]),
)


def reset_or_refuse(env, opts, room) -> None:
    if isinstance(opts, dict) and isinstance(opts.get("episode"), dict) and opts["episode"].get("scene_id") == "ROOM":
        opts = {**opts, "episode": {**opts["episode"], "scene_id": room}}
    try:
        with no_hang(TIME_LIMIT_S):
            obs, info = env.reset(seed=0, options=opts)
    except (InvalidConfigError, EpisodeFileError) as exc:
        assert isinstance(exc, ValueError) and str(exc)
        return
    check_valid(env, obs, info=info)
    check_valid(env, *env.step(env.action_space.sample()))


@FAST
@given(opts=options)
def test_fuzz_reset_options(envs, room, opts):
    reset_or_refuse(envs["discrete"], opts, room)


@pytest.mark.slow
@SLOW
@given(opts=options)
def test_fuzz_reset_options_long(envs, room, opts):
    reset_or_refuse(envs["discrete"], opts, room)


@FAST
@given(start=_good_xyz | _coords, yaw=st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(["0", None]),
       goal=_good_xyz | _coords)
def test_fuzz_episode_objects(envs, room, start, yaw, goal):
    e = ep.Episode("fuzz", room, tuple(start), yaw, tuple(goal), 0.0)
    reset_or_refuse(envs["velocity"], {"episode": e}, room)


def test_start_rotation_must_be_a_unit_quaternion_about_habitats_y(envs, room):
    env = envs["velocity"]
    # Habitat's frame: our (1.0, 0.7, 0) is (1.0, 0, -0.7)
    good = {"episode_id": "q", "scene_id": room, "start_position": [1.0, 0.0, -0.7],
            "goals": [{"position": [2.5, 0.0, -2.5]}]}
    for q, msg in [([0, 0, 0, 0], "not a unit quaternion"), ([0, 0.5, 0, 0.5], "not a unit quaternion"),
                   ([0.5, 0.5, 0.5, 0.5], "not a rotation about Habitat's \\+y"), ([0, 0, 1], "4 numbers"),
                   ([0, np.nan, 0, 1], "NaN"), ([0, 0, 0.6, 0.8], "old z-up dialect.*episodes convert")]:
        with pytest.raises(EpisodeFileError, match=msg):
            env.reset(options={"episode": {**good, "start_rotation": q}})
    s = math.sin(0.3)
    c = math.cos(0.3)
    _, info = env.reset(options={"episode": {**good, "start_rotation": [0, s * 1.0009, 0, c * 1.0009]}})
    assert env.sim.state.yaw[0] == pytest.approx(0.6 + math.pi / 2)  # within 1e-3 of unit: accepted; a + pi/2
    still_works(env)


def test_reset_option_keys_are_validated(envs):
    env = envs["velocity"]
    with pytest.raises(InvalidConfigError, match="did you mean 'episode'"):
        env.reset(options={"episodes": 0})
    with pytest.raises(InvalidConfigError, match="must be a dict"):
        env.reset(options=["episode"])


# --------------------------------------------------------------------------- config
_config_values = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**12, 10**12),
                           st.booleans(), st.none(), st.text(max_size=4), st.tuples(st.floats(), st.floats()))
_fields = st.sampled_from(["time_step", "forward_step_size", "turn_angle", "lin_vel_range", "lat_vel_range",
                           "ang_vel_range", "min_abs_lin_speed", "waypoint_range", "waypoint_speed", "hfov",
                           "max_depth", "success_distance", "width", "height", "allow_sliding", "motion",
                           "action_mode", "sensors", "episodes", "armp_model", "bogus"])


@FAST
@given(kw=st.dictionaries(_fields, _config_values, max_size=3))
def test_fuzz_config(kw):
    try:
        with no_hang(TIME_LIMIT_S):
            cfg = EnvConfig.from_kwargs(scene="obstacle_corridor", **kw)
    except InvalidConfigError:
        return
    assert 1 / 30 <= cfg.time_step <= 10 and cfg.forward_step_size / cfg.time_step <= 5.0
    for lo, hi in (cfg.lin_vel_range, cfg.lat_vel_range):
        assert -5 <= lo <= hi <= 5


def test_huge_time_step_is_refused_at_construction():
    with pytest.raises(InvalidConfigError, match=r"time_step=1000000000.0 is out of range; expected \[0.0333333, 10\] s"):
        PointNavEnv(scene="obstacle_corridor", motion="teleport", time_step=1e9)


# --------------------------------------------------------------------------- ARMP
@pytest.fixture(scope="module")
def armp_env(room):
    e = PointNavEnv(scene=room, motion="armp", action_mode="velocity", **NO_CAMERA)
    e.reset(seed=0)
    yield e
    e.close()


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
          derandomize=True)
@given(action=actions)
def test_fuzz_armp_steps(armp_env, action):
    step_or_refuse(armp_env, action)


def test_errors_are_the_documented_family():
    for cls in (InvalidCommandError, InvalidConfigError, EpisodeFileError):
        assert issubclass(cls, ArmpNavError) and issubclass(cls, ValueError)
