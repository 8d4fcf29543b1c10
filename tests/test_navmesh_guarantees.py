"""The navmesh's input guarantees, case by case: bounded work, checked parameters,
bake size caps before any allocation, and files refused (never unpickled) unless they
hold a valid navmesh.  (``test_fuzz_navmesh.py`` explores the same boundaries at random.)"""

from __future__ import annotations

import io
import json
import pickle
import struct
import time
import zipfile

import numpy as np
import pytest
import trimesh

import navmesh
from navmesh import NavMeshSettings
from navmesh.errors import (
    BakeTooLargeError,
    DetourNavMeshFileError,
    InvalidArgumentError,
    InvalidPointError,
    InvalidSettingsError,
    NavMeshFileError,
)
from navmesh.navmesh import MAX_STEP_LENGTH


def _room() -> trimesh.Trimesh:
    parts = [trimesh.creation.box(bounds=[[0, 0, -0.1], [4, 3, 0]]),
             trimesh.creation.box(bounds=[[1.8, 0, 0], [2.2, 2.0, 1.0]])]  # a wall with a way round at y > 2
    return trimesh.util.concatenate(parts)


@pytest.fixture(scope="module")
def nm():
    return navmesh.bake(_room())


@pytest.fixture(scope="module")
def saved(nm, tmp_path_factory):
    path = tmp_path_factory.mktemp("nm") / "room.navmesh"
    nm.save(path)
    return path


# ----------------------------------------------------------------------------- bounded work


def test_a_far_step_is_refused_before_any_work(nm):
    a = np.array([1.0, 1.0, 0.0])
    nm.try_step(a, a + [0.1, 0.0, 0.0])  # compiled
    for fn in (nm.try_step, nm.try_step_no_sliding, nm.segments_navigable):
        with pytest.raises(InvalidArgumentError, match=r"1e\+09 m long in xy; a step must be at most 1000 m"):
            fn(a, a + [1e9, 0.0, 0.0])
        with pytest.raises(InvalidArgumentError, match=r"row 1"):
            fn(np.stack([a, a]), np.stack([a, a + [0.0, 2e3, 0.0]]))


def test_the_longest_allowed_step_into_a_corner_ends_there_quickly(nm):
    """Sliding into the room's corner with a MAX_STEP_LENGTH step: the walk stops when the
    point stops moving, at the corner (analytic: the floor eroded by agent_radius)."""
    r = nm.settings.agent_radius
    a = np.array([1.0, 1.0, 0.0])
    d = np.array([3.0, 2.0, 0.0]) / np.hypot(3.0, 2.0) * (MAX_STEP_LENGTH - 1e-6)
    t = time.perf_counter()
    end = nm.try_step(a, a + d)
    spent = time.perf_counter() - t
    np.testing.assert_allclose(end[:2], [4 - r, 3 - r], atol=nm.cell_size)
    assert nm.is_navigable(end)
    # the no-sliding step stops at the wall x = 1.8 - r at its own y
    stop = nm.try_step_no_sliding(a, a + [MAX_STEP_LENGTH - 1e-6, 0.0, 0.0])
    assert stop[0] == pytest.approx(1.8 - r, abs=nm.cell_size) and stop[1] == pytest.approx(1.0)
    assert spent < 30.0  # a guard against a hang, not a timing


# ----------------------------------------------------------------------------- parameters


@pytest.mark.parametrize("bad", [float("nan"), -1.0, True, "0.5", None, 1j])
def test_tolerances_and_radii_are_checked(nm, bad):
    p = np.array([1.0, 1.0, 0.0])
    for call, name in [
        (lambda: nm.is_navigable(p, max_y_delta=bad), "max_y_delta"),
        (lambda: nm.height_at(p, max_y_delta=bad), "max_y_delta"),
        (lambda: nm.segments_navigable(p, p + 0.1, max_y_delta=bad), "max_y_delta"),
        (lambda: nm.snap_point(p, max_search_radius=bad), "max_search_radius"),
        (lambda: nm.distance_to_closest_obstacle(p, max_search_radius=bad), "max_search_radius"),
        (lambda: nm.get_topdown_view(0.1, 0.0, eps=bad), "eps"),
        (lambda: nm.floor_heights(min_area=bad), "min_area"),
    ]:
        with pytest.raises(InvalidArgumentError, match=name):
            call()


def test_inf_radii_are_allowed_and_mean_no_cap(nm):
    p = np.array([1.0, 1.0, 0.0])
    assert nm.snap_point(p + [0.0, 0.0, 5.0], max_search_radius=float("inf"))[2] == pytest.approx(0.0)
    r = nm.settings.agent_radius
    # nearest boundary: the wall face x = 1.8, eroded to 1.8 - r (the room edges are 1 - r away)
    assert nm.distance_to_closest_obstacle(p, max_search_radius=float("inf")) == pytest.approx(1.8 - r - 1.0)
    assert nm.is_navigable(p + [0.0, 0.0, 100.0], max_y_delta=float("inf"))


@pytest.mark.parametrize("mpp, match", [(0, "finite number > 0"), (-0.1, "> 0"), (float("nan"), "> 0"),
                                        (float("inf"), "> 0"), (1e-9, "pixel image"), (True, "real number")])
def test_topdown_scale_is_checked(nm, mpp, match):
    for call in (lambda: nm.topdown_extent(mpp), lambda: nm.get_topdown_view(mpp, 0.0)):
        with pytest.raises(InvalidArgumentError, match=match):
            call()


@pytest.mark.parametrize("p, match", [
    (np.array([1 + 1j, 1.0, 0.0]), "complex"),
    (np.array([True, False, True]), "bool"),
    (np.array(["1", "2", "3"]), "string values"),
    ([[1.0, 2.0, 3.0], [1.0, 2.0]], "could not convert"),
    (np.zeros((2, 3, 1)), r"shape \(3,\) or \(n, 3\)"),
    ([1.0, float("inf"), 0.0], "NaN or inf"),
])
def test_points_of_the_wrong_type_or_shape(nm, p, match):
    for call in (nm.is_navigable, nm.snap_point, nm.get_island, nm.distance_to_closest_obstacle, nm.height_at,
                 lambda q: nm.try_step(q, q), lambda q: nm.find_path(q, [1.0, 1.0, 0.0])):
        with pytest.raises(InvalidPointError, match=match):
            call(p)


def test_int_points_are_coordinates(nm):
    assert nm.is_navigable(np.array([1, 1, 0])) and nm.height_at([1, 1, 0]) == 0.0


def test_sampling_arguments(nm):
    rng = np.random.default_rng(0)
    with pytest.raises(InvalidArgumentError, match=r"n must be in \[0, 10000000\]"):
        nm.sample_points(10**12, rng)
    with pytest.raises(InvalidArgumentError, match="n must be an int"):
        nm.sample_points(True, rng)
    with pytest.raises(InvalidArgumentError, match="Generator"):
        nm.sample_points(3, 0)
    with pytest.raises(InvalidArgumentError, match="island"):
        nm.sample_points(3, rng, island=True)
    assert nm.sample_points(0, rng).shape == (0, 3)


def test_surface_heights_arguments():
    from navmesh.raycast import SurfaceHeights

    s = SurfaceHeights(_room())
    np.testing.assert_allclose(s.below([[1.0, 1.0, 0.5], [2.0, 1.0, 2.0]]), [0.0, 1.0])
    with pytest.raises(InvalidPointError, match=r"shape \(n, 3\)"):
        s.below([1.0, 1.0, 0.5])
    with pytest.raises(InvalidArgumentError, match="max_distance"):
        s.below([[1.0, 1.0, 0.5]], max_distance=float("nan"))


# ----------------------------------------------------------------------------- bake size


@pytest.mark.parametrize("kwargs, match", [
    ({"cell_size": 1e-4}, r"cell_size must be in \[0.001, 1\]"),
    ({"cell_height": 5.0}, r"cell_height must be in \[0.001, 1\]"),
    ({"agent_radius": 50.0}, r"agent_radius must be in \[0, 10\]"),
    ({"agent_height": 1e4}, r"agent_height must be in \[0, 100\]"),
    ({"region_min_size": 1e9}, r"region_min_size must be in \[0, 1e\+06\]"),
    ({"agent_radius": True}, "must be a number"),
])
def test_settings_ranges(kwargs, match):
    with pytest.raises(InvalidSettingsError, match=match):
        NavMeshSettings(**kwargs)


def test_a_5_km_triangle_is_refused_before_allocating():
    import tracemalloc

    big = trimesh.Trimesh(vertices=[[0, 0, 0], [5000, 0, 0], [0, 5000, 0]], faces=[[0, 1, 2]], process=False)
    tracemalloc.start()
    try:
        with pytest.raises(BakeTooLargeError, match=r"1e\+10 columns.*MAX_GRID_COLUMNS.*bake a smaller part"):
            navmesh.bake(big)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 50e6  # bytes: nothing grid-sized was allocated


def test_a_millimetre_cell_on_a_room_is_refused_naming_the_setting():
    with pytest.raises(BakeTooLargeError, match=r"cell_size=0.001 m.*MAX_SURFACE_SAMPLES.*raise cell_size"):
        navmesh.bake(_room(), NavMeshSettings(cell_size=0.001))
    with pytest.raises(BakeTooLargeError, match=r"MAX_GRID_COLUMNS\); raise cell_size \(to at least 0.0733 m\)"):
        navmesh.bake(trimesh.creation.box(bounds=[[0, 0, -0.1], [300, 300, 0]]))
    assert issubclass(BakeTooLargeError, InvalidSettingsError)


def test_the_estimate_bounds_what_the_voxeliser_samples():
    from navmesh import heightfield, meshio

    v, f = meshio.to_triangles(_room())
    s = NavMeshSettings()
    est = heightfield.estimate(v, f, s)
    pts, _ = heightfield.sample_triangles(v[f], heightfield.SAMPLE_SPACING * s.cell_size,
                                          heightfield.SAMPLE_SPACING_Z * s.cell_height)
    grid = heightfield.make_grid(v, s.cell_size)
    assert len(pts) <= est.samples <= 2.5 * len(pts)
    assert grid.ncols <= est.columns <= 1.2 * grid.ncols


def test_non_finite_vertices_outside_every_triangle_do_not_spoil_the_grid():
    m = _room()
    v = np.vstack([m.vertices, [[np.nan, 0.0, 0.0]]])
    f = np.vstack([m.faces, [[len(v) - 1, 0, 1]]])
    nm = navmesh.bake(trimesh.Trimesh(vertices=v, faces=f, process=False))
    assert nm.navigable_area == pytest.approx(navmesh.bake(m).navigable_area)


# ----------------------------------------------------------------------------- files


def _rewrite(src, dst, **changes):
    with np.load(src, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    data.update(changes)
    np.savez(dst, **data)
    return dst


def _arrays(path):
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.parametrize("change, reason", [
    (lambda d: {"z": np.where(np.arange(len(d["z"])) == 3, np.nan, d["z"])}, "heights are NaN"),
    (lambda d: {"island": d["island"] + len(d["island"])}, "island ids outside"),
    (lambda d: {"island": np.where(np.arange(len(d["island"])) == 0, 7, d["island"])}, "island"),
    (lambda d: {"grid": d["grid"] * [1, 1, -1, 1, 1]}, "cell size"),
    (lambda d: {"grid": d["grid"] * [1, 1, 1, 1e9, 1]}, "columns"),
    (lambda d: {"links": np.where(d["links"] >= 0, d["links"][::-1], -1)}, "links"),
    (lambda d: {"col": d["col"][::-1].copy()}, "unsorted"),
    (lambda d: {"ceil": d["z"] - 1}, "ceilings"),
    (lambda d: {"col": d["col"].astype(np.float64)}, "integer"),
    (lambda d: {"settings": np.array(json.dumps({"cell_size": -0.05}))}, "cell_size"),
    (lambda d: {"settings": np.array("{not json")}, "JSON"),
    (lambda d: {"z": d["z"][:5]}, "inconsistent lengths"),
])
def test_broken_invariants_are_refused(saved, tmp_path, change, reason):
    bad = _rewrite(saved, tmp_path / "broken.navmesh.npz", **change(_arrays(saved)))
    with pytest.raises(NavMeshFileError, match=reason) as info:
        navmesh.NavMesh.load(bad)
    assert "broken.navmesh.npz" in str(info.value) and info.value.path == str(bad)


def test_a_saved_navmesh_round_trips(nm, saved):
    back = navmesh.NavMesh.load(saved)
    np.testing.assert_array_equal(back.cell_centers(), nm.cell_centers())
    np.testing.assert_array_equal(back.cell_islands(), nm.cell_islands())


def test_truncated_and_flipped_files(saved, tmp_path):
    raw = saved.read_bytes()
    rng = np.random.default_rng(5)
    for k in [0, 3, 10, len(raw) // 2, len(raw) - 1]:
        p = tmp_path / f"cut{k}.navmesh"
        p.write_bytes(raw[:k])
        with pytest.raises(NavMeshFileError, match=f"cut{k}.navmesh"):
            navmesh.NavMesh.load(p)
    for i in rng.integers(0, len(raw), 20):
        p = tmp_path / "flip.navmesh"
        b = bytearray(raw)
        b[i] ^= 1 << int(rng.integers(0, 8))
        p.write_bytes(bytes(b))
        try:
            back = navmesh.NavMesh.load(p)
        except NavMeshFileError:
            continue
        # a flip in bytes no reader uses (a timestamp): the same navmesh
        np.testing.assert_array_equal(back.cell_centers(), navmesh.NavMesh.load(saved).cell_centers())


def test_a_pickle_payload_never_runs(saved, tmp_path):
    marker = tmp_path / "ran"

    class Payload:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    data = _arrays(saved)
    buf = io.BytesIO()
    obj = np.empty(1, dtype=object)
    obj[0] = Payload()
    np.lib.format.write_array(buf, obj, allow_pickle=True)
    path = tmp_path / "payload.navmesh"
    with zipfile.ZipFile(path, "w") as zf:
        for k, v in data.items():
            if k != "z":
                b = io.BytesIO()
                np.lib.format.write_array(b, v)
                zf.writestr(k + ".npy", b.getvalue())
        zf.writestr("z.npy", buf.getvalue())
    assert pickle.dumps(Payload())  # the payload is a real one
    with pytest.raises(NavMeshFileError, match="refusing to unpickle"):
        navmesh.NavMesh.load(path)
    assert not marker.exists()


def test_an_array_header_claiming_more_than_the_archive_holds(saved, tmp_path):
    data = _arrays(saved)
    path = tmp_path / "huge.navmesh"
    with zipfile.ZipFile(path, "w") as zf:
        for k, v in data.items():
            b = io.BytesIO()
            np.lib.format.write_array(b, v)
            raw = b.getvalue()
            if k == "z":  # same bytes, a header saying (10**12,)
                raw = raw.replace(f"({len(v)},)".encode(), b"(1000000000000,)")
            zf.writestr(k + ".npy", raw)
    with pytest.raises(NavMeshFileError, match="needs 8000000000000 bytes"):
        navmesh.NavMesh.load(path)


@pytest.mark.parametrize("magic", [b"TESM", b"MSET", b"VAND"])
def test_a_habitat_detour_navmesh_says_what_it_is_and_how_to_rebake(tmp_path, magic):
    p = tmp_path / "habitat.navmesh"
    p.write_bytes(magic + struct.pack("<ii", 1, 1) + bytes(64))  # NavMeshSetHeader: magic, version, numTiles, ...
    with pytest.raises(DetourNavMeshFileError, match=r"Recast/Detour binary navmesh.*habitat-sim.*rebake it"):
        navmesh.NavMesh.load(p)
    assert issubclass(DetourNavMeshFileError, NavMeshFileError)


def test_a_directory_and_foreign_bytes(tmp_path):
    with pytest.raises(NavMeshFileError, match="not a file"):
        navmesh.NavMesh.load(tmp_path)
    p = tmp_path / "scene.navmesh"
    p.write_bytes(b"glTF\x02\x00\x00\x00")
    with pytest.raises(NavMeshFileError, match="not a zip archive"):
        navmesh.NavMesh.load(p)
