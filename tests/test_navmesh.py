"""navmesh against analytic geometry, properties and bad input.

Scenes are built here from boxes (trimesh.creation), so the expected answers come
from hand geometry, not from the code under test.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings as hsettings, strategies as st

import navmesh
from navmesh import NavMeshSettings

R = 0.3  # default agent radius
CS = 0.05


def box(lo, hi) -> trimesh.Trimesh:
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    return trimesh.creation.box(extents=hi - lo).apply_translation((lo + hi) / 2)


def room(L: float, W: float, wall_h: float = 1.0) -> list[trimesh.Trimesh]:
    """Floor [0, L] x [0, W] at z = 0 (0.1 m slab) with 0.1 m walls outside it."""
    return [
        box([0, 0, -0.1], [L, W, 0]),
        box([-0.1, -0.1, -0.1], [L + 0.1, 0, wall_h]),
        box([-0.1, W, -0.1], [L + 0.1, W + 0.1, wall_h]),
        box([-0.1, 0, -0.1], [0, W, wall_h]),
        box([L, 0, -0.1], [L + 0.1, W, wall_h]),
    ]


def scene(parts) -> trimesh.Trimesh:
    return trimesh.util.concatenate(parts)


@pytest.fixture(scope="module")
def box_room():
    return navmesh.bake(scene(room(6.0, 4.0)))


# wall at x in [3.95, 4.05] from y = 0 to 4, gap y in [4, 5], wall again y in [5, 6]
GAP_WALL_X = (3.95, 4.05)
GAP_Y = (4.0, 5.0)


@pytest.fixture(scope="module")
def gap_room():
    parts = room(8.0, 6.0) + [box([3.95, 0, -0.1], [4.05, 4.0, 1.0]), box([3.95, 5.0, -0.1], [4.05, 6.0, 1.0])]
    return navmesh.bake(scene(parts))


RISE, TREAD, NSTEPS = 0.21, 0.3, 5
X_STAIR = 4.0
X_UPPER = X_STAIR + (NSTEPS - 1) * TREAD  # upper floor starts here
H_UPPER = NSTEPS * RISE


def stairs_scene(rise=RISE, nsteps=NSTEPS, width=2.0):
    parts = [box([0, 0, -0.1], [X_STAIR, width, 0])]
    for k in range(1, nsteps):
        x0 = X_STAIR + (k - 1) * TREAD
        parts.append(box([x0, 0, -0.1], [x0 + TREAD, width, k * rise]))
    xu = X_STAIR + (nsteps - 1) * TREAD
    h = nsteps * rise
    parts.append(box([xu, 0, -0.1], [xu + 4, width, h]))
    parts += [
        box([-0.1, -0.1, -0.1], [xu + 4.1, 0, h + 1]),
        box([-0.1, width, -0.1], [xu + 4.1, width + 0.1, h + 1]),
        box([-0.1, 0, -0.1], [0, width, h + 1]),
        box([xu + 4, 0, -0.1], [xu + 4.1, width, h + 1]),
    ]
    return scene(parts)


@pytest.fixture(scope="module")
def stairs():
    return navmesh.bake(stairs_scene())


RAMP_DEG = 15.0
RAMP_LEN = 2.0  # horizontal run


def ramp_scene():
    """Floor x in [0, 3] at 0, ramp x in [3, 5] rising at 15 deg, upper floor x in [5, 8]."""
    h = RAMP_LEN * math.tan(math.radians(RAMP_DEG))
    v = np.array(
        [[3, 0, 0], [5, 0, h], [5, 2, h], [3, 2, 0], [3, 0, -0.1], [5, 0, -0.1], [5, 2, -0.1], [3, 2, -0.1]], float
    )
    f = [[0, 1, 2], [0, 2, 3], [4, 6, 5], [4, 7, 6], [0, 4, 5], [0, 5, 1], [3, 2, 6], [3, 6, 7], [1, 5, 6], [1, 6, 2], [0, 3, 7], [0, 7, 4]]
    ramp = trimesh.Trimesh(v, f, process=True)
    ramp.fix_normals()
    parts = [box([0, 0, -0.1], [3, 2, 0]), ramp, box([5, 0, -0.1], [8, 2, h])]
    parts += [
        box([-0.1, -0.1, -0.1], [8.1, 0, h + 1]),
        box([-0.1, 2, -0.1], [8.1, 2.1, h + 1]),
        box([-0.1, 0, -0.1], [0, 2, h + 1]),
        box([8, 0, -0.1], [8.1, 2, h + 1]),
    ]
    return scene(parts), h


# ----------------------------------------------------------------------------- settings


def test_settings_defaults_fit_the_aliengo():
    s = NavMeshSettings()
    assert s.agent_radius == pytest.approx(0.3)
    assert s.agent_max_climb == pytest.approx(0.22)
    assert s.cell_size == pytest.approx(0.05)
    assert NavMeshSettings.from_dict(s.to_dict()) == s


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"agent_radius": -0.1}, "agent_radius must be >= 0"),
        ({"cell_size": 0.0}, "cell_size must be > 0"),
        ({"agent_height": float("nan")}, "agent_height must be finite"),
        ({"agent_max_slope": 90.0}, r"agent_max_slope must be in \[0, 90\)"),
        ({"agent_max_climb": 0.6, "agent_height": 0.5}, "agent_max_climb must be below agent_height"),
        ({"cell_height": "0.02"}, "cell_height must be a number"),
    ],
)
def test_settings_reject_bad_values(kwargs, match):
    with pytest.raises(navmesh.InvalidSettingsError, match=match):
        NavMeshSettings(**kwargs)


def test_settings_from_dict_rejects_unknown_fields():
    with pytest.raises(navmesh.InvalidSettingsError, match="unknown field"):
        NavMeshSettings.from_dict({"agent_radius": 0.3, "radius": 1})


# ----------------------------------------------------------------------------- analytic geometry


def test_box_room_area_is_the_eroded_rectangle(box_room):
    L, W = 6.0, 4.0
    expected = (L - 2 * R) * (W - 2 * R)
    # within a cell's worth along the perimeter
    assert abs(box_room.navigable_area - expected) <= 2 * (L + W) * CS * 0.5
    assert box_room.num_islands == 1
    lo, hi = box_room.bounds
    np.testing.assert_allclose(lo[:2], [R, R], atol=CS)
    np.testing.assert_allclose(hi[:2], [L - R, W - R], atol=CS)
    assert box_room.is_navigable([3.0, 2.0, 0.0])
    assert not box_room.is_navigable([0.2, 2.0, 0.0])  # inside the erosion band
    assert not box_room.is_navigable([3.0, 2.0, 2.0])  # far above the floor


def test_box_room_obstacle_distance_and_island_radius(box_room):
    # distance to the navmesh boundary (the wall is agent_radius beyond it)
    assert box_room.distance_to_closest_obstacle([3.0, 2.0, 0.0]) == pytest.approx(2.0 - R, abs=CS)
    assert box_room.distance_to_closest_obstacle([1.0, 2.0, 0.0]) == pytest.approx(1.0 - R, abs=CS)
    half_diag = math.hypot(3.0 - R, 2.0 - R)
    assert box_room.island_radius([3.0, 2.0, 0.0]) == pytest.approx(half_diag, abs=2 * CS)
    assert box_room.island_radius([30.0, 2.0, 0.0]) == 0.0


def test_topdown_view_matches_the_room(box_room):
    img = box_room.get_topdown_view(0.1, 0.0)
    frac = img.mean()
    assert img.dtype == bool
    assert frac > 0.9  # the image spans the navigable bounds, which the room fills
    assert not box_room.get_topdown_view(0.1, 3.0).any()


def _detour_length(a, b, c1, c2, r):
    """Shortest path from a to b around two discs (centres c1, c2, radius r) that it
    must pass on the same side (over the top of a wall end), by tangent-arc geometry."""

    def tangent(p, c):
        d = np.linalg.norm(p - c)
        return math.sqrt(d * d - r * r), d

    t1, d1 = tangent(a, c1)
    t2, d2 = tangent(b, c2)
    # angle at c1 from the tangent point to the top (+y) of the disc
    ang_a = math.atan2(a[1] - c1[1], a[0] - c1[0])
    tp1 = ang_a - math.acos(r / d1)  # tangent point, clockwise side
    tp1 = (tp1 + 2 * math.pi) % (2 * math.pi)
    arc1 = abs(tp1 - math.pi / 2) if tp1 < 3 * math.pi / 2 else abs(tp1 - 2.5 * math.pi)
    ang_b = math.atan2(b[1] - c2[1], b[0] - c2[0])
    tp2 = ang_b + math.acos(r / d2)
    arc2 = abs(tp2 - math.pi / 2)
    return t1 + r * arc1 + np.linalg.norm(c2 - c1) + r * arc2 + t2


def test_wall_with_gap_geodesic_is_the_known_detour(gap_room):
    a = np.array([2.0, 1.0, 0.0])
    b = np.array([6.0, 1.0, 0.0])
    path = gap_room.find_path(a, b)
    c1 = np.array([GAP_WALL_X[0], GAP_Y[0]])
    c2 = np.array([GAP_WALL_X[1], GAP_Y[0]])
    expected = _detour_length(a[:2], b[:2], c1, c2, R)
    assert 7.7 < expected < 8.0  # sanity of the hand formula itself
    assert path.geodesic_distance == pytest.approx(expected, rel=0.01)  # the eroded corner is a staircase
    assert path.geodesic_distance >= expected - 1e-6 - CS  # never shorter than the true optimum
    # the path goes through the gap, never through the wall
    seg = path.points
    t = np.linspace(0, 1, 50)
    dense = (seg[:-1, None, :] * (1 - t[None, :, None]) + seg[1:, None, :] * t[None, :, None]).reshape(-1, 3)
    for ylo, yhi in ((0.0, GAP_Y[0]), (GAP_Y[1], 6.0)):  # clearance from both wall pieces
        qx = np.clip(dense[:, 0], *GAP_WALL_X)
        qy = np.clip(dense[:, 1], ylo, yhi)
        clearance = np.hypot(dense[:, 0] - qx, dense[:, 1] - qy)
        assert clearance.min() >= R - CS
    assert gap_room.is_navigable(dense).mean() > 0.98


def test_find_path_same_rectangle_is_straight(box_room):
    a, b = np.array([1.0, 1.0, 0.0]), np.array([5.0, 3.0, 0.0])
    p = box_room.find_path(a, b)
    assert p.geodesic_distance == pytest.approx(np.linalg.norm(b - a), abs=1e-9)


def test_stairs_path_crosses_floors_with_hand_length(stairs):
    a = np.array([1.0, 1.0, 0.0])
    b = np.array([X_UPPER + 2.5, 1.0, H_UPPER])
    assert stairs.num_islands == 1
    assert stairs.is_navigable(b)
    p = stairs.find_path(a, b)
    assert p.points[0, 2] == pytest.approx(0.0, abs=1e-6)
    assert p.points[-1, 2] == pytest.approx(H_UPPER, abs=0.02)
    # hand geometry: the taut path passes each riser half-way up it
    risers = [(X_STAIR + k * TREAD, (k + 0.5) * RISE) for k in range(NSTEPS)]
    xz = np.array([(a[0], 0.0), *risers, (b[0], H_UPPER)])
    expected = np.linalg.norm(np.diff(xz, axis=0), axis=1).sum()
    assert p.geodesic_distance == pytest.approx(expected, rel=0.01)
    np.testing.assert_allclose(p.points[:, 1], 1.0, atol=1e-9)  # straight in xy


def test_ramp_path_length_is_the_slope_length():
    sc, h = ramp_scene()
    nm = navmesh.bake(sc)
    assert nm.num_islands == 1
    a = np.array([1.0, 1.0, 0.0])
    b = np.array([7.0, 1.0, h])
    p = nm.find_path(a, b)
    expected = 2.0 + RAMP_LEN / math.cos(math.radians(RAMP_DEG)) + 2.0
    assert p.geodesic_distance == pytest.approx(expected, rel=0.01)
    # the height under the ramp's middle is the slope's
    assert nm.height_at([4.0, 1.0, h / 2]) == pytest.approx(h / 2, abs=0.03)


def test_step_above_max_climb_is_not_walkable():
    high = navmesh.bake(stairs_scene(rise=0.25, nsteps=1))
    low = navmesh.bake(stairs_scene(rise=0.20, nsteps=1))
    a = np.array([1.0, 1.0, 0.0])
    b_high = np.array([X_STAIR + 2.0, 1.0, 0.25])
    b_low = np.array([X_STAIR + 2.0, 1.0, 0.20])
    assert high.num_islands == 2
    assert high.get_island(a) != high.get_island(b_high)
    assert math.isinf(high.geodesic_distance(a, b_high))
    assert low.num_islands == 1
    assert low.geodesic_distance(a, b_low) == pytest.approx(np.linalg.norm((b_low - a)[:2]), rel=0.01)


def test_loft_two_layers_in_one_column():
    """A platform at 1.5 m over a room: the floor under it and its top are both navigable."""
    parts = room(6.0, 4.0, wall_h=2.5) + [
        box([2.0, 0.0, 1.4], [6.0, 4.0, 1.5]),  # loft slab, flush with walls on three sides
        box([1.9, 0.0, 1.5], [2.0, 4.0, 2.0]),  # railing at its open edge
    ]
    nm = navmesh.bake(scene(parts))
    p_floor = [4.0, 2.0, 0.0]
    p_loft = [4.0, 2.0, 1.5]
    assert nm.is_navigable(p_floor) and nm.is_navigable(p_loft)
    assert nm.get_island(p_floor) != nm.get_island(p_loft)
    assert nm.height_at([4.0, 2.0, 0.2]) == pytest.approx(0.0, abs=1e-6)
    assert nm.height_at([4.0, 2.0, 1.3]) == pytest.approx(1.5, abs=1e-6)
    assert sorted(np.round(nm.floor_heights(), 2)) == [0.0, 1.5]


def test_try_step_slides_and_stop_does_not(box_room):
    a = np.array([1.0, 1.0, 0.0])
    b = np.array([1.5, 0.0, 0.0])  # into the y = 0 wall, diagonally
    slid = box_room.try_step(a, b)
    stopped = box_room.try_step_no_sliding(a, b)
    # sliding keeps the tangential (x) component, stops at the boundary y = R
    np.testing.assert_allclose(slid[:2], [1.5, R], atol=1e-6)
    # stopping ends where the segment meets the boundary: y = R at t = 0.7
    np.testing.assert_allclose(stopped[:2], [1.0 + 0.7 * 0.5, R], atol=1e-6)
    # unblocked moves reach the end exactly
    free = box_room.try_step_no_sliding(a, [2.0, 2.0, 0.0])
    np.testing.assert_allclose(free[:2], [2.0, 2.0], atol=1e-12)


def test_try_step_batched_matches_single(gap_room):
    rng = np.random.default_rng(0)
    a = gap_room.sample_points(64, rng)
    b = a + np.column_stack([rng.normal(0, 0.5, (64, 2)), np.zeros(64)])
    batch = gap_room.try_step(a, b)
    single = np.array([gap_room.try_step(a[i], b[i]) for i in range(64)])
    np.testing.assert_allclose(batch, single)


def test_try_step_off_mesh_start_is_unchanged(box_room):
    a = np.array([-5.0, -5.0, 0.0])
    np.testing.assert_array_equal(box_room.try_step(a, [1.0, 1.0, 0.0]), a)


def test_snap_point_far_is_nan_and_near_snaps(box_room):
    assert np.isnan(box_room.snap_point([50.0, 50.0, 0.0])).all()
    s = box_room.snap_point([0.1, 2.0, 0.3])
    assert box_room.is_navigable(s)
    assert s[0] == pytest.approx(R, abs=1e-6)


def test_stairs_try_step_climbs(stairs):
    a = np.array([3.5, 1.0, 0.0])
    end = stairs.try_step(a, [X_STAIR + 0.45, 1.0, 0.0])
    assert end[2] == pytest.approx(2 * RISE, abs=1e-6)  # on the second tread


def test_save_load_round_trip(tmp_path, stairs):
    path = stairs.save(tmp_path / "s.navmesh")
    back = navmesh.NavMesh.load(path)
    assert back.settings == stairs.settings
    assert back.num_cells == stairs.num_cells
    a, b = np.array([1.0, 1.0, 0.0]), np.array([X_UPPER + 2.5, 1.0, H_UPPER])
    assert back.geodesic_distance(a, b) == pytest.approx(stairs.geodesic_distance(a, b))


# ----------------------------------------------------------------------------- properties


@hsettings(max_examples=60, deadline=None)
@given(
    x=st.floats(0.4, 3.5),
    y=st.floats(0.4, 3.3),
    dx=st.floats(-0.45, 0.45),
    dy=st.floats(-0.45, 0.45),
    slide=st.booleans(),
)
def test_try_step_stays_navigable_and_never_crosses_the_wall(gap_room, x, y, dx, dy, slide):
    a = np.array([x, y, 0.0])
    assert gap_room.is_navigable(a)
    b = a + [dx + 1.0, dy, 0.0]  # always toward the wall
    end = gap_room.try_step(a, b) if slide else gap_room.try_step_no_sliding(a, b)
    assert gap_room.is_navigable(end)
    assert end[0] < GAP_WALL_X[0]  # below the gap the wall is never crossed


@hsettings(max_examples=60, deadline=None)
@given(x=st.floats(-1.0, 9.0), y=st.floats(-1.0, 7.0), z=st.floats(-0.4, 0.4))
def test_snap_point_is_idempotent(gap_room, x, y, z):
    s = gap_room.snap_point([x, y, z])
    if np.isnan(s).any():
        return
    assert gap_room.is_navigable(s)
    np.testing.assert_allclose(gap_room.snap_point(s), s, atol=1e-9)


@hsettings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_geodesic_at_least_euclidean_and_points_sum(gap_room, seed):
    rng = np.random.default_rng(seed)
    a, b = gap_room.sample_points(2, rng)
    p = gap_room.find_path(a, b)
    assert p.found
    seg = np.linalg.norm(np.diff(p.points, axis=0), axis=1).sum()
    assert p.geodesic_distance == pytest.approx(seg, rel=1e-9)
    assert p.geodesic_distance >= np.linalg.norm(b - a) - 1e-9
    np.testing.assert_allclose(p.points[0, :2], a[:2], atol=1e-9)
    np.testing.assert_allclose(p.points[-1, :2], b[:2], atol=1e-9)


def test_sample_points_uniform_and_seeded(box_room):
    a = box_room.sample_points(4000, np.random.default_rng(7))
    b = box_room.sample_points(4000, np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)
    assert box_room.is_navigable(a).all()
    # uniform by area: the left half of the room holds half the points
    frac = (a[:, 0] < 3.0).mean()
    assert abs(frac - 0.5) < 0.03
    p = box_room.get_random_navigable_point(np.random.default_rng(1))
    assert p.shape == (3,) and box_room.is_navigable(p)


# ----------------------------------------------------------------------------- bad input


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        navmesh.bake(tmp_path / "nope.glb")


def test_empty_mesh_file(tmp_path):
    f = tmp_path / "empty.obj"
    f.write_text("# nothing here\n")
    with pytest.raises(navmesh.SceneLoadError, match="empty.obj"):
        navmesh.bake(f)


def test_garbage_mesh_file(tmp_path):
    f = tmp_path / "garbage.glb"
    f.write_bytes(b"\x00\x01 not a gltf at all")
    with pytest.raises(navmesh.SceneLoadError, match="garbage.glb"):
        navmesh.bake(f)


def test_unknown_suffix(tmp_path):
    f = tmp_path / "scene.txt"
    f.write_text("hello")
    with pytest.raises(navmesh.SceneLoadError, match="suffix"):
        navmesh.bake(f)


def test_nothing_walkable():
    steep = trimesh.creation.box(extents=[4, 4, 0.1])
    steep.apply_transform(trimesh.transformations.rotation_matrix(math.radians(60), [1, 0, 0]))
    with pytest.raises(navmesh.NothingWalkableError, match="nothing navigable"):
        navmesh.bake(steep)


def test_too_small_to_stand_on():
    with pytest.raises(navmesh.NothingWalkableError, match="eroding"):
        navmesh.bake(box([0, 0, -0.1], [0.4, 0.4, 0.0]))


def test_bad_scene_type():
    with pytest.raises(navmesh.SceneLoadError, match="got int"):
        navmesh.bake(42)


@pytest.mark.parametrize(
    "p, match",
    [
        ([1.0, 2.0], r"shape \(3,\) or \(n, 3\)"),
        ([[1.0, float("nan"), 0.0]], "NaN or inf"),
        ("abc", "could not convert"),
    ],
)
def test_bad_points(box_room, p, match):
    with pytest.raises(navmesh.InvalidPointError, match=match):
        box_room.is_navigable(p)
    with pytest.raises(ValueError):
        box_room.snap_point(p)


def test_try_step_mismatched_batches(box_room):
    with pytest.raises(navmesh.InvalidPointError, match="same number of points"):
        box_room.try_step(np.zeros((3, 3)), np.zeros((2, 3)))


def test_corrupt_and_foreign_navmesh_files(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"garbage")
    with pytest.raises(navmesh.NavMeshFileError, match="bad.npz"):
        navmesh.NavMesh.load(bad)
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, x=np.arange(3))
    with pytest.raises(navmesh.NavMeshFileError, match="not a navmesh file"):
        navmesh.NavMesh.load(foreign)
    with pytest.raises(FileNotFoundError):
        navmesh.NavMesh.load(tmp_path / "missing.npz")


def test_future_version_is_rejected(tmp_path, box_room):
    path = box_room.save(tmp_path / "room.npz")
    data = dict(np.load(path))
    data["format_version"] = np.array(99)
    np.savez(path, **data)
    with pytest.raises(navmesh.NavMeshFileError, match="version 99"):
        navmesh.NavMesh.load(path)


# ----------------------------------------------------------------------------- up axis & peer meshes

PEER = Path(__file__).resolve().parent / "data" / "peer"  # copies of ../shared/peer, unmodified, licences beside them


def test_y_up_obj_is_converted(tmp_path):
    m = box([0, 0, -0.1], [3, 2, 0])
    yup = m.copy()
    yup.apply_transform(np.linalg.inv(navmesh.meshio.Y_UP_TO_Z_UP))
    f = tmp_path / "yup.obj"
    yup.export(f)
    nm = navmesh.bake(f, up_axis="y")
    assert nm.navigable_area == pytest.approx((3 - 2 * R) * (2 - 2 * R), abs=0.3)
    with pytest.raises(navmesh.NothingWalkableError):
        navmesh.bake(f)  # read as z-up it is a wall


def test_recast_nav_test_levels_connect():
    s = NavMeshSettings(
        agent_radius=0.6, agent_height=2.0, agent_max_climb=1.5, agent_max_slope=45,
        cell_size=0.3, cell_height=0.2, region_min_size=4.0,
    )
    nm = navmesh.bake(PEER / "nav_test.obj", s, up_axis="y")
    c, isl = nm.cell_centers(), nm.cell_islands()
    main = c[isl == 0]
    # the main level holds the ground, its stairs and walkways and the top platform
    assert main[:, 2].max() - main[:, 2].min() > 12.0
    lo, hi = main[np.argmin(main[:, 2])], main[np.argmax(main[:, 2])]
    p = nm.find_path(lo, hi)
    assert p.found and p.geodesic_distance > np.linalg.norm(hi - lo)


def test_three_pathfinding_level_glb_matches_nav_test_scaled():
    s = NavMeshSettings(
        agent_radius=0.12, agent_height=0.4, agent_max_climb=0.3, agent_max_slope=45,
        cell_size=0.06, cell_height=0.04, region_min_size=0.16,
    )
    nm = navmesh.bake(PEER / "level.glb", s)
    lo, hi = nm.bounds
    assert 16 < hi[0] - lo[0] < 19 and 14 < hi[1] - lo[1] < 16.5  # room scale, z-up
    main = nm.cell_centers()[nm.cell_islands() == 0]
    assert main[:, 2].max() - main[:, 2].min() > 2.4  # 0.2 x the nav_test levels


def test_mesh_is_the_navigable_surface(stairs):
    m = stairs.mesh
    # its xy-projected area is the navigable area; its vertices lie on the surface
    tri = m.vertices[m.faces]
    u, v = tri[:, 1, :2] - tri[:, 0, :2], tri[:, 2, :2] - tri[:, 0, :2]
    proj = 0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    assert proj.sum() == pytest.approx(stairs.navigable_area, rel=1e-9)
    centroids = tri.mean(axis=1)
    assert stairs.is_navigable(centroids).all()
    np.testing.assert_allclose(stairs.height_at(centroids), centroids[:, 2], atol=1e-9)
    assert sorted(np.unique(np.round(m.vertices[:, 2], 3))) == [round(k * RISE, 3) for k in range(NSTEPS + 1)]


def test_topdown_view_per_floor_of_a_loft():
    parts = room(6.0, 4.0, wall_h=2.5) + [box([2.0, 0.0, 1.4], [6.0, 4.0, 1.5]), box([1.9, 0.0, 1.5], [2.0, 4.0, 2.0])]
    nm = navmesh.bake(scene(parts))
    mpp = 0.1
    ground = nm.get_topdown_view(mpp, 0.0)
    loft = nm.get_topdown_view(mpp, 1.5)
    x0, x1, y0, y1 = nm.topdown_extent(mpp)
    assert ground.shape == loft.shape == (round((y1 - y0) / mpp), round((x1 - x0) / mpp))
    # the loft covers x >= 2 + R only; the ground floor the whole room
    xs = x0 + (np.arange(ground.shape[1]) + 0.5) * mpp
    assert loft[:, xs < 2.0].sum() == 0 and loft[:, xs > 2.5].mean() > 0.8
    assert ground.sum() * mpp**2 == pytest.approx(nm.navigable_area - loft.sum() * mpp**2, rel=0.05)


@hsettings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_segments_navigable_is_try_step_no_sliding_reaching_the_end(stairs, seed):
    rng = np.random.default_rng(seed)
    a = stairs.sample_points(300, rng)
    b = stairs.sample_points(300, rng)
    b[:100, 1] = a[:100, 1]  # along grid rows
    b[100:150, 0] = a[100:150, 0]  # along grid columns
    end = stairs.try_step_no_sliding(a, b)
    reached = (np.abs(end[:, :2] - b[:, :2]).max(axis=1) < 1e-9) & (np.abs(end[:, 2] - b[:, 2]) <= 0.5)
    np.testing.assert_array_equal(stairs.segments_navigable(a, b), reached)


def test_segments_navigable_needs_the_end_surface(stairs):
    # straight up the stairs is clear; the same xy with the end on another level is not
    a = np.array([1.0, 1.0, 0.0])
    assert stairs.segments_navigable(a, [X_UPPER + 1.0, 1.0, H_UPPER])
    assert not stairs.segments_navigable(a, [X_UPPER + 1.0, 1.0, 0.0])
    assert not stairs.segments_navigable([30.0, 1.0, 0.0], a)  # start off the navmesh


@pytest.fixture(scope="module")
def cluttered():
    parts = room(8.0, 6.0) + [
        box([1.5, 1.0, -0.1], [2.5, 2.2, 0.8]),
        box([4.0, 0.0, -0.1], [4.2, 3.5, 1.0]),
        box([5.5, 3.0, -0.1], [6.8, 3.6, 0.8]),
        box([2.5, 4.0, -0.1], [3.1, 4.6, 0.8]),
    ]
    return navmesh.bake(scene(parts))


def test_find_path_is_never_longer_than_a_grid_path(cluttered):
    """Any valid path bounds the geodesic from above: an 8-connected walk over linked
    cells (scipy's Dijkstra, independent of find_path) is one."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    from navmesh.heightfield import diagonal_neighbours

    nm = cluttered
    links = nm._spans.links
    nbrs = np.concatenate([links, diagonal_neighbours(links)], axis=1)
    w = np.array([1, 1, 1, 1, 2**0.5, 2**0.5, 2**0.5, 2**0.5]) * nm.cell_size
    src, k = np.nonzero(nbrs >= 0)
    g = coo_matrix((w[k], (src, nbrs[src, k])), shape=(nm.num_cells,) * 2).tocsr()
    centers = nm.cell_centers()
    rng = np.random.default_rng(5)
    idx = rng.choice(nm.num_cells, size=(25, 2), replace=False)
    dist = dijkstra(g, indices=idx[:, 0])
    for row, (i, j) in enumerate(idx):
        p = nm.find_path(centers[i], centers[j])
        assert p.found
        assert p.geodesic_distance <= dist[row, j] + 1e-9
        assert p.geodesic_distance >= np.linalg.norm(centers[j] - centers[i]) - 1e-9
        assert nm.segments_navigable(p.points[:-1], p.points[1:]).all()


def test_find_path_is_never_longer_than_rrt_star(cluttered):
    from armp_nav.planning import NavMeshSpace, RRTStar

    rng = np.random.default_rng(2)
    for seed in range(3):
        a, b = cluttered.sample_points(2, rng)
        p = cluttered.find_path(a, b)
        r = RRTStar(NavMeshSpace(cluttered), seed=seed).plan(a, b, max_iterations=3000)
        xy = lambda q: np.linalg.norm(np.diff(q[:, :2], axis=0), axis=1).sum()  # noqa: E731
        assert r.success and xy(p.points) <= xy(r.points) + 1e-6


def test_single_try_step_fast_path_matches_the_batch(gap_room):
    rng = np.random.default_rng(3)
    a = gap_room.sample_points(400, rng)
    b = a + np.column_stack([rng.normal(0, 0.6, (400, 2)), np.zeros(400)])
    b[:50, 1] = a[:50, 1]  # along grid rows: crossings exactly at cell corners happen
    for fn in (gap_room.try_step, gap_room.try_step_no_sliding):
        batch = fn(a, b)
        one = np.array([fn(a[i], b[i]) for i in range(len(a))])
        np.testing.assert_array_equal(one, batch)


def test_distance_to_a_fixed_goal_equals_geodesic_distance(cluttered, stairs):
    for nm in (cluttered, stairs):
        rng = np.random.default_rng(11)
        goal = nm.sample_points(1, rng)[0]
        f = nm.distance_to(goal)
        pts = nm.sample_points(30, rng)
        start = nm.sample_points(1, rng)[0]
        path = nm.find_path(start, goal).points  # a robot walking toward the goal
        seg = np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1)
        cum = np.r_[0.0, np.cumsum(seg)]
        walk = np.array([[np.interp(s, cum, path[:, k]) for k in range(3)] for s in np.arange(0, cum[-1], 0.2)])
        for p in np.concatenate([pts, nm.snap_point(walk)]):
            assert f(p) == pytest.approx(nm.geodesic_distance(p, goal), abs=1e-6)
    assert math.isinf(f([50.0, 50.0, 0.0]))


def test_distance_to_across_islands_is_inf():
    nm = navmesh.bake(stairs_scene(rise=0.25, nsteps=1))
    f = nm.distance_to([X_STAIR + 2.0, 1.0, 0.25])
    assert math.isinf(f([1.0, 1.0, 0.0]))
    assert f([X_STAIR + 1.0, 1.0, 0.25]) == pytest.approx(1.0, abs=1e-6)


# ----------------------------------------------------------------------------- numba kernels against the old code


@pytest.fixture(scope="module")
def ramp():
    return navmesh.bake(ramp_scene()[0])


@pytest.fixture(scope="module")
def loft():
    parts = room(6.0, 4.0, wall_h=2.5) + [box([2.0, 0.0, 1.4], [6.0, 4.0, 1.5]), box([1.9, 0.0, 1.5], [2.0, 4.0, 2.0])]
    return navmesh.bake(scene(parts))


@pytest.mark.parametrize("which", ["box_room", "gap_room", "stairs", "ramp", "loft", "cluttered"])
def test_queries_match_the_old_implementation(which, request):
    """The kernels give the pre-numba answers to the last bit (snap_point: the same or a
    nearer point, checked against brute force over every cell; distance_to_closest_obstacle
    also against brute force over every boundary edge) on points near and on walls, on
    stairs and ramps, between the loft's layers, off the grid and on cell borders."""
    from oracles.navmesh_reference import compare, probe_ends, probe_points, reference

    nm = request.getfixturevalue(which)
    rng = np.random.default_rng(13)
    pts = probe_points(nm, 2500, rng)
    ends = probe_ends(nm, pts, rng)
    goals = nm.sample_points(2, rng)
    assert compare(nm, reference(nm), pts, ends, goals, walk_n=150, brute=200) == [], which


def test_try_step_answers_do_not_depend_on_the_batch_size(stairs):
    """On cell borders too (the old numpy batch path could differ from its per-point
    path there; the kernel is one code path)."""
    from oracles.navmesh_reference import probe_ends, probe_points

    rng = np.random.default_rng(4)
    a = probe_points(stairs, 700, rng)
    b = probe_ends(stairs, a, rng)
    for fn in (stairs.try_step, stairs.try_step_no_sliding, stairs.segments_navigable):
        batch = fn(a, b)
        np.testing.assert_array_equal(np.array([fn(a[i], b[i]) for i in range(len(a))]), batch)
        np.testing.assert_array_equal(np.concatenate([fn(a[i : i + 7], b[i : i + 7]) for i in range(0, len(a), 7)]),
                                      batch)


def test_point_inputs_of_any_layout_give_the_same_answers(gap_room):
    from navmesh.validate import points as as_points

    rng = np.random.default_rng(8)
    p = gap_room.sample_points(40, rng)
    p[:, :2] += rng.normal(0, 0.3, (40, 2))
    q = p + [0.2, 0.1, 0.0]
    assert as_points(p)[0] is p  # float64 (n, 3) C arrays are taken as they are
    ro = p.copy()
    ro.setflags(write=False)
    for v in (p.tolist(), np.asfortranarray(p), np.hstack([p, p])[:, :3], ro):
        np.testing.assert_array_equal(gap_room.height_at(v), gap_room.height_at(p))
        np.testing.assert_array_equal(gap_room.is_navigable(v), gap_room.is_navigable(p))
        np.testing.assert_array_equal(gap_room.snap_point(v), gap_room.snap_point(p))
        np.testing.assert_array_equal(gap_room.distance_to_closest_obstacle(v), gap_room.distance_to_closest_obstacle(p))
        np.testing.assert_array_equal(gap_room.try_step(v, q), gap_room.try_step(p, q))
        np.testing.assert_array_equal(gap_room.segments_navigable(v, q), gap_room.segments_navigable(p, q))
    # single points: lists, tuples, ints and read-only views answer with scalars / (3,)
    x = p[0]
    for v in (x.tolist(), tuple(x.tolist()), ro[0]):
        assert gap_room.height_at(v) == gap_room.height_at(x) and isinstance(gap_room.height_at(v), float)
        assert gap_room.is_navigable(v) is bool(gap_room.is_navigable(x))
        assert gap_room.distance_to_closest_obstacle(v) == gap_room.distance_to_closest_obstacle(x)
        assert gap_room.segments_navigable(v, q[0]) is bool(gap_room.segments_navigable(x, q[0]))
        assert gap_room.try_step(v, q[0]).shape == (3,) and gap_room.snap_point(v).shape == (3,)
    assert gap_room.is_navigable([1, 1, 0]) is True and gap_room.height_at([1, 1, 0]) == 0.0
    assert gap_room.height_at(np.zeros((0, 3))).shape == (0,) and gap_room.try_step(np.zeros((0, 3)), np.zeros((0, 3))).shape == (0, 3)
    with pytest.raises(navmesh.InvalidPointError, match="rows \\[1\\]"):
        gap_room.height_at([[1.0, 1.0, 0.0], [np.inf, 0.0, 0.0]])
    with pytest.raises(navmesh.InvalidPointError, match="end holds NaN"):
        gap_room.try_step(p, np.full_like(p, np.nan))


def test_saving_the_same_navmesh_twice_gives_the_same_bytes_that_numpy_reads_without_pickles(tmp_path):
    import time
    import zipfile

    box = trimesh.creation.box((4.0, 3.0, 0.2))
    box.apply_translation((0.0, 0.0, -0.1))
    nm = navmesh.bake(box, NavMeshSettings())
    a = nm.save(tmp_path / "a.navmesh")
    time.sleep(2.1)  # zip dates have a 2 s resolution: a clock-dated member would differ
    b = nm.save(tmp_path / "b.navmesh")
    assert Path(a).read_bytes() == Path(b).read_bytes()
    with zipfile.ZipFile(a) as zf:
        assert {i.date_time for i in zf.infolist()} == {(1980, 1, 1, 0, 0, 0)}
    with np.load(a, allow_pickle=False) as z:  # numpy's own reader, no pickles
        assert int(z["col"].shape[0]) == int(navmesh.NavMesh.load(a).num_cells) > 0
    again = navmesh.NavMesh.load(b)
    assert again.num_cells == nm.num_cells
    assert math.isclose(float(again.height_at(np.array([[0.5, 0.5, 0.0]]))[0]), 0.0, abs_tol=0.02)
