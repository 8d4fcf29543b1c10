"""ARMP features and dataset: the layout, local<->world frames against hand rotations,
the dataset of an analytic gait against hand-computed features, the mirror rules
against a trajectory mirrored in the world.

``synthetic_library`` (also used by the other motion tests) writes an analytic trot
in the motion-library npz format, so no test depends on files outside the repo.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from armp_nav.geometry import matrix_to_quat, quat_to_matrix
from armp_nav.motion import frames as fr
from armp_nav.motion.dataset import build_dataset, ground_ref, library_pairs, split_by_trajectory
from armp_nav.motion.features import (
    FUTURE_OFFSETS, GATING_INDEX, GROUND_SAMPLES, INPUT, OUTPUT, SAMPLE_OFFSETS, STATE, TERRAIN_LATERAL,
)
from armp_nav.robot import aliengo
from armp_nav.trajopt.library import load_library
from armp_nav.trajopt.terrain import make_terrain

FPS = 30.0
TROT = (0.0, 0.5, 0.5, 0.0)


def analytic_trot(vx: float, vy: float, wz: float, seconds: float, yaw0: float = 0.0, freq: float = 2.0,
                  xy0=(0.0, 0.0), terrain=None) -> dict[str, np.ndarray]:
    """Frames of a kinematic trot: the base moves as a unicycle, stance feet stay put in
    the world, swing feet arc forward. Arrays in the library's format (world frame)."""
    r = aliengo()
    T = int(round(seconds * FPS)) + 1
    t = np.arange(T) / FPS
    yaw = yaw0 + wz * t
    v_world = np.stack([np.cos(yaw) * vx - np.sin(yaw) * vy, np.sin(yaw) * vx + np.cos(yaw) * vy], -1)
    xy = np.asarray(xy0, float) + np.concatenate([[[0.0, 0.0]], np.cumsum(v_world[:-1], 0) / FPS])
    h0 = terrain.height(xy) if terrain is not None else np.zeros(T)
    z = h0 + r.standing_height + r.foot_radius + 0.005 * np.sin(2 * np.pi * 2 * freq * t)
    base = np.column_stack([xy, z])
    quat = Rotation.from_euler("z", yaw[:, None]).as_quat()
    vel = np.column_stack([v_world, np.gradient(z, 1 / FPS)])
    angvel = np.column_stack([np.zeros(T), np.zeros(T), np.full(T, wz)])
    phase = (freq * t) % 1.0
    feet = np.empty((T, 4, 3))
    contacts = np.empty((T, 4), bool)
    stride = np.hypot(vx, vy) / freq
    for j in range(4):
        rel = (phase - TROT[j]) % 1.0
        stance = rel < 0.6
        contacts[:, j] = stance
        u = np.where(stance, rel / 0.6, (rel - 0.6) / 0.4)  # progress through the phase
        off = np.where(stance, 0.5 - u, -0.5 + u) * stride  # along the motion, body frame
        d = np.array([vx, vy]) / max(np.hypot(vx, vy), 1e-9)
        local = r.nominal_feet[j][None, :2] + off[:, None] * d[None]
        c, s = np.cos(yaw), np.sin(yaw)
        feet[:, j, 0] = xy[:, 0] + c * local[:, 0] - s * local[:, 1]
        feet[:, j, 1] = xy[:, 1] + s * local[:, 0] + c * local[:, 1]
        lift = np.where(stance, 0.0, 0.08 * np.sin(np.pi * u))
        ground = terrain.height(feet[:, j, :2]) if terrain is not None else 0.0
        feet[:, j, 2] = ground + r.foot_radius + lift
    feet_vel = np.zeros_like(feet)
    feet_vel[:-1] = np.diff(feet, axis=0) * FPS
    feet_vel[-1] = feet_vel[-2]
    return dict(base_pos=base, base_quat=quat, base_vel=vel, base_angvel=angvel, feet_pos=feet,
                feet_vel=feet_vel, feet_force=np.zeros_like(feet), contacts=contacts, phase=phase,
                gait=np.full(T, 2), terrain_heights=np.zeros((T, 15)), command=np.tile([vx, vy, wz], (T, 1)))


def synthetic_library(path, specs) -> str:
    """Write a format-1 library of analytic trots; specs: dicts of analytic_trot kwargs
    plus ``terrain`` (a make_terrain kind + kwargs, default flat)."""
    chunks, meta = [], []
    for i, spec in enumerate(specs):
        spec = dict(spec)
        tk = spec.pop("terrain", {"kind": "flat"})
        extra = spec.pop("meta", {})
        terrain = make_terrain(tk["kind"], **{k: v for k, v in tk.items() if k != "kind"})
        fr_ = analytic_trot(terrain=terrain, **spec)
        fr_["traj_id"] = np.full(len(fr_["base_pos"]), i)
        chunks.append(fr_)
        meta.append(dict(kind="locomotion", seed=i, gaits=["trot"], frames=len(fr_["base_pos"]), traj_id=i,
                         terrain=dict(kind=terrain.kind, edges=list(terrain.edges), rises=list(terrain.rises),
                                      slope=list(terrain.slope)), **extra))
    data = {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}
    build = dict(n_traj=len(meta), motion_s=len(data["traj_id"]) / FPS, solves=0, failed=0, wall_s=0.0,
                 library=dict(seed=0))
    np.savez(path, format_version=np.int64(1), fps=np.float64(FPS), gait_names=np.array(["trot"]),
             terrain_offsets=np.zeros((15, 2)), meta_json=np.array(json.dumps(meta)),
             build_json=np.array(json.dumps(build)), **data)
    return str(path)


# ---------------------------------------------------------------------- layout
@pytest.mark.parametrize("layout", [INPUT, OUTPUT, STATE])
def test_layout_covers_every_index_exactly_once(layout):
    seen = np.zeros(layout.size, dtype=int)
    for b in layout.blocks:
        s = layout.slices[b.name]
        assert s.stop - s.start == b.size
        seen[s] += 1
    assert (seen == 1).all()
    assert layout.size == sum(b.size for b in layout.blocks)


def test_layout_sizes_match_the_paper_and_the_issue():
    sizes = dict(INPUT.signature())
    assert sizes["traj_pos"] == sizes["traj_dir"] == sizes["traj_vel"] == 24 and sizes["traj_speed"] == 12
    assert sizes["root_rot6d"] == 6 and sizes["feet_pos"] == sizes["feet_vel"] == 12
    assert sizes["traj_terrain"] == 3 * 12
    assert len(SAMPLE_OFFSETS) == 12 and (SAMPLE_OFFSETS < 0).sum() == 6
    assert SAMPLE_OFFSETS[-1] - SAMPLE_OFFSETS[0] == 60  # 2 s at 30 Hz
    assert INPUT.blocks[:len(STATE.blocks)] == STATE.blocks == OUTPUT.blocks[:len(STATE.blocks)]
    assert len(np.unique(GATING_INDEX)) == len(GATING_INDEX) and GATING_INDEX.max() < INPUT.size


def test_pack_rejects_missing_and_unknown_blocks():
    parts = {b.name: np.zeros((2, b.size)) for b in STATE.blocks}
    assert STATE.pack(parts).shape == (2, STATE.size)
    del parts["contacts"]
    with pytest.raises(ValueError, match="missing blocks \\['contacts'\\]"):
        STATE.pack(parts)
    parts["contacts"], parts["bogus"] = np.zeros((2, 4)), np.zeros((2, 1))
    with pytest.raises(ValueError, match="unknown blocks \\['bogus'\\]"):
        STATE.pack(parts)


@pytest.mark.parametrize("layout", [INPUT, OUTPUT])
def test_mirror_is_an_involution(layout):
    x = np.random.default_rng(0).normal(size=(5, layout.size))
    np.testing.assert_allclose(layout.mirror(layout.mirror(x)), x)


# ---------------------------------------------------------------------- frames
def test_quaternions_and_rot6d_against_scipy():
    rot = Rotation.random(20, random_state=1)
    R = rot.as_matrix()
    np.testing.assert_allclose(quat_to_matrix(rot.as_quat()), R, atol=1e-12)
    q = matrix_to_quat(R)
    np.testing.assert_allclose(np.abs(np.sum(q * rot.as_quat(), 1)), 1.0, atol=1e-12)
    np.testing.assert_allclose(fr.from_rot6d(fr.rot6d(R)), R, atol=1e-12)
    yaw = Rotation.from_matrix(R).as_euler("ZYX")[:, 0]
    np.testing.assert_allclose(fr.heading_of(R), yaw, atol=1e-9)


def test_local_frame_against_a_hand_rotation():
    # facing +y (yaw 90 deg) at (1, 2) on ground 0.1: world +y is local +x, world -x is local +y
    r = aliengo()
    origin = np.array([[1.0, 2.0, 0.1]])
    yaw = np.array([np.pi / 2])
    feet = np.array([[[1.0, 2.3, 0.12], [0.8, 2.0, 0.12], [1.0, 1.7, 0.12], [1.2, 2.0, 0.12]]])
    world = dict(base_pos=np.array([[1.0, 2.0, 0.5]]), base_rot=fr.rotz(yaw), base_vel=np.array([[0.0, 0.4, 0.1]]),
                 base_angvel=np.array([[0.3, 0.0, 0.2]]), feet_pos=feet, feet_vel=np.zeros((1, 4, 3)),
                 contacts=np.ones((1, 4)))
    s = fr.encode_state(world, origin, yaw)
    g = STATE.get
    np.testing.assert_allclose(g(s, "root_height"), [[0.4]])
    np.testing.assert_allclose(g(s, "root_vel"), [[0.4, 0.0, 0.1]], atol=1e-12)
    np.testing.assert_allclose(g(s, "root_angvel"), [[0.0, -0.3, 0.2]], atol=1e-12)
    np.testing.assert_allclose(g(s, "root_rot6d"), [[1, 0, 0, 0, 1, 0]], atol=1e-12)
    np.testing.assert_allclose(g(s, "feet_pos").reshape(4, 3),
                               [[0.3, 0, 0.02], [0, 0.2, 0.02], [-0.3, 0, 0.02], [0, -0.2, 0.02]], atol=1e-12)
    assert r.foot_radius > 0


def test_encode_decode_round_trip():
    rng = np.random.default_rng(2)
    n = 7
    world = dict(base_pos=rng.normal(size=(n, 3)), base_rot=Rotation.random(n, random_state=3).as_matrix(),
                 base_vel=rng.normal(size=(n, 3)), base_angvel=rng.normal(size=(n, 3)),
                 feet_pos=rng.normal(size=(n, 4, 3)), feet_vel=rng.normal(size=(n, 4, 3)),
                 contacts=rng.integers(0, 2, size=(n, 4)).astype(float))
    origin = np.column_stack([world["base_pos"][:, :2], rng.normal(size=n)])
    yaw = rng.uniform(-np.pi, np.pi, n)
    back = fr.decode_state(fr.encode_state(world, origin, yaw), origin, yaw)
    for k, v in world.items():
        np.testing.assert_allclose(back[k], v, atol=1e-10, err_msg=k)


# ---------------------------------------------------------------------- dataset
@pytest.fixture(scope="module")
def straight_lib(tmp_path_factory):
    path = tmp_path_factory.mktemp("lib") / "straight.npz"
    return load_library(synthetic_library(path, [dict(vx=0.5, vy=0.0, wz=0.0, seconds=4.0, yaw0=np.pi / 6)]))


def test_straight_walk_features_by_hand(straight_lib):
    ds = build_dataset(straight_lib, mirror=False)
    i = 60  # 2 s in: every sample inside the trajectory
    row = np.nonzero(ds.frame == i)[0][0]
    X, Y = ds.X[row], ds.Y[row]
    off = SAMPLE_OFFSETS / FPS
    np.testing.assert_allclose(INPUT.get(X, "traj_pos").reshape(12, 2), np.column_stack([0.5 * off, 0 * off]),
                               atol=1e-9)
    np.testing.assert_allclose(INPUT.get(X, "traj_dir").reshape(12, 2), np.tile([1.0, 0.0], (12, 1)), atol=1e-9)
    np.testing.assert_allclose(INPUT.get(X, "traj_vel").reshape(12, 2), np.tile([0.5, 0.0], (12, 1)), atol=1e-9)
    np.testing.assert_allclose(INPUT.get(X, "traj_speed"), 0.5, atol=1e-9)
    np.testing.assert_allclose(INPUT.get(X, "traj_terrain"), 0.0, atol=1e-12)
    np.testing.assert_allclose(OUTPUT.get(Y, "delta"), [0.5 / FPS, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(OUTPUT.get(Y, "future_pos").reshape(6, 2),
                               np.column_stack([0.5 * FUTURE_OFFSETS / FPS, 0 * FUTURE_OFFSETS]), atol=1e-9)
    # the state at i+1 is the state block of the input at i+1
    nxt = np.nonzero(ds.frame == i + 1)[0][0]
    np.testing.assert_allclose(Y[:STATE.size], ds.X[nxt, :STATE.size], atol=1e-12)
    assert len(ds) == len(straight_lib.arrays["traj_id"]) - 1


def test_terrain_heights_under_the_samples_on_stairs(tmp_path):
    path = synthetic_library(tmp_path / "stairs.npz", [dict(vx=0.3, vy=0.0, wz=0.0, seconds=6.0,
                                                            terrain={"kind": "stairs_up", "x0": 0.75, "n_steps": 4})])
    lib = load_library(path)
    terrain = lib.terrain(0)
    ds = build_dataset(lib, mirror=False)
    i = 90
    row = np.nonzero(ds.frame == i)[0][0]
    x_base = lib.arrays["base_pos"][i, 0]
    ground = np.mean(terrain.height(np.column_stack([x_base + GROUND_SAMPLES, 0 * GROUND_SAMPLES])))
    xs = x_base + 0.3 * SAMPLE_OFFSETS / FPS
    want = np.repeat(terrain.height(np.column_stack([xs, 0 * xs]))[:, None], 3, 1) - ground
    np.testing.assert_allclose(INPUT.get(ds.X[row], "traj_terrain").reshape(12, 3), want, atol=1e-9)
    assert want.max() - want.min() > 0.4  # two steps up and down the trajectory are in view
    np.testing.assert_allclose(ground_ref(terrain.height, np.array([[x_base, 0.0]]), np.array([0.0])), [ground])
    np.testing.assert_allclose(INPUT.get(ds.X[row], "root_height"),
                               lib.arrays["base_pos"][i, 2] - ground, atol=1e-12)
    assert TERRAIN_LATERAL[0] < 0 < TERRAIN_LATERAL[2]


def _mirror_world(frames: dict) -> dict:
    """Mirror a trajectory in the world plane y = 0 (independent of the layout's rules)."""
    M = np.diag([1.0, -1.0, 1.0])
    legs = [1, 0, 3, 2]
    out = dict(frames)
    for k in ("base_pos", "base_vel"):
        out[k] = frames[k] @ M
    out["base_angvel"] = -(frames["base_angvel"] @ M)
    R = Rotation.from_quat(frames["base_quat"]).as_matrix()
    out["base_quat"] = Rotation.from_matrix(M @ R @ M).as_quat()
    for k in ("feet_pos", "feet_vel"):
        out[k] = (frames[k] @ M)[:, legs]
    out["contacts"] = frames["contacts"][:, legs]
    return out


def test_mirror_rules_match_a_world_mirrored_trajectory():
    frames = analytic_trot(0.4, 0.1, 0.3, 3.0, yaw0=0.4)
    rng = np.random.default_rng(0)
    frames["base_angvel"] = frames["base_angvel"] + rng.normal(scale=0.1, size=frames["base_angvel"].shape)
    frames["traj_id"] = np.zeros(len(frames["base_pos"]), int)
    slope = make_terrain("slope", slope_deg=0.0)
    lateral = lambda xy: 0.1 * xy[..., 1] + 0.05 * xy[..., 0]  # noqa: E731 - tilted plane, not symmetric
    mirrored_h = lambda xy: lateral(xy * np.array([1.0, -1.0]))  # noqa: E731
    a = library_pairs(frames, {0: lateral})
    b = library_pairs(_mirror_world(frames), {0: mirrored_h})
    np.testing.assert_allclose(INPUT.mirror(a.X), b.X, atol=1e-9)
    np.testing.assert_allclose(OUTPUT.mirror(a.Y), b.Y, atol=1e-9)
    assert slope.kind == "slope"


def test_validation_split_is_by_trajectory():
    traj = np.repeat(np.arange(10), 50)
    frame = np.arange(len(traj))
    val = split_by_trajectory(traj, frame, 0.2, np.random.default_rng(0))
    for t in range(10):
        assert val[traj == t].all() or not val[traj == t].any()
    assert 0 < val.mean() < 1
    one = split_by_trajectory(np.zeros(100, int), np.arange(100), 0.1, np.random.default_rng(0))
    assert one[90:].all() and not one[:90].any()


def test_matrix_to_quat_near_half_turns():
    rot = Rotation.from_euler("ZYX", [[np.pi, 0.05, -0.03], [np.pi, 0.0, 0.0], [-np.pi + 1e-9, 0.2, 0.1],
                                      [0.0, np.pi, 0.0], [0.3, 0.2, np.pi - 1e-7]])
    q = matrix_to_quat(rot.as_matrix())
    np.testing.assert_allclose(quat_to_matrix(q), rot.as_matrix(), atol=1e-9)


def test_a_mirrored_library_is_not_mirrored_again_and_stays_grouped(tmp_path):
    path = synthetic_library(tmp_path / "m.npz", [
        dict(vx=0.3, vy=0.0, wz=0.3, seconds=2.0),
        dict(vx=0.3, vy=0.0, wz=-0.3, seconds=2.0, meta={"mirrored": True, "mirrored_of": 0}),
        dict(vx=0.2, vy=0.0, wz=0.0, seconds=2.0)])
    lib = load_library(path)
    ds = build_dataset(lib, mirror=True)
    assert len(ds) == len(lib.arrays["traj_id"]) - 3  # no second mirror
    assert sorted(np.unique(ds.traj)) == [0, 2] and ds.mirrored.sum() == 60
    val = split_by_trajectory(ds.traj, ds.frame, 0.3, np.random.default_rng(0))
    assert val[ds.traj == 0].all() or not val[ds.traj == 0].any()


def test_forward_probes_see_a_box_but_a_stair_keeps_rising(tmp_path):
    """The probes are the terrain 0..1 m ahead on the heading line: in front of the
    0.4 m box they read 0 / 0.2 / 0 (analytic edges), in front of stairs they keep rising."""
    from armp_nav.motion.features import PROBE_AHEAD, INPUT_V1

    path = synthetic_library(tmp_path / "t.npz", [
        dict(vx=0.3, vy=0.0, wz=0.0, seconds=4.0, terrain={"kind": "box", "x0": 0.6}),
        dict(vx=0.3, vy=0.0, wz=0.0, seconds=4.0, terrain={"kind": "stairs_up", "x0": 0.45, "n_steps": 4})])
    lib = load_library(path)
    ds = build_dataset(lib, mirror=False)
    i = 30
    base = lib.arrays["base_pos"]
    for t, (want_top, rises) in enumerate([(0.2, False), (None, True)]):
        row = np.nonzero((ds.traj == t) & (ds.frame == np.nonzero(lib.arrays["traj_id"] == t)[0][i]))[0][0]
        probe = INPUT.get(ds.X[row], "probe_terrain")
        b = base[np.nonzero(lib.arrays["traj_id"] == t)[0][i]]
        x = b[0] + PROBE_AHEAD
        ground = ground_ref(lib.terrain(t).height, b[None, :2], np.zeros(1))[0]
        assert x[0] < 0.45 and x[-1] > 1.05
        if not rises:
            want = np.where((x > 0.6) & (x < 1.0), 0.2, 0.0)
            on_edge = np.isclose(x, 0.6) | np.isclose(x, 1.0)
            assert want.sum() > 1.0 and want[-1] == 0.0  # up onto the box and down again in view
            np.testing.assert_allclose(probe[~on_edge], want[~on_edge] - ground, atol=1e-9)
        else:
            assert np.all(np.diff(probe) >= -1e-12) and (np.diff(probe) > 0.2).sum() == 3  # up, up, up
    assert INPUT.blocks[:len(INPUT_V1.blocks)] == INPUT_V1.blocks  # the v1 columns keep their place
    assert INPUT.slices["probe_terrain"].stop == INPUT.size
    np.testing.assert_array_equal(INPUT_V1.indices(["root_vel", "feet_vel", "contacts", "traj_vel", "traj_speed"]),
                                  GATING_INDEX)
