"""Fuzzing every public navmesh entry point (hypothesis): queries, settings, bakes of
small procedural scenes, the ray query and the file loader on truncated, bit-flipped,
foreign and NaN-filled files.

Each call must give either a typed error of the package's family
(:class:`navmesh.NavMeshError`, all ValueError / FileNotFoundError) or a valid answer
(checked against its definition: a returned point is navigable, a step from the
navmesh stays on it, a distance lies in its range, ...), within the example deadline:
never a hang or a raw traceback.  The default run explores a few dozen examples per
entry point (seconds in all, derandomized: the same examples every run); the
``slow``-marked twins explore many more.
"""

from __future__ import annotations

import io
import math
import zipfile
from datetime import timedelta

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings, strategies as st

import navmesh
from navmesh import NavMeshError, NavMeshSettings
from navmesh.navmesh import MAX_STEP_LENGTH, ShortestPath
from navmesh.raycast import SurfaceHeights

_COMMON = dict(derandomize=True, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
               deadline=timedelta(seconds=5), database=None)
FAST = settings(max_examples=40, **_COMMON)
SLOW = settings(max_examples=1500, **_COMMON)
FAST_BAKE = settings(max_examples=8, **_COMMON)
SLOW_BAKE = settings(max_examples=150, **_COMMON)


# ----------------------------------------------------------------------------- scenes


def _box(lo, hi) -> trimesh.Trimesh:
    return trimesh.creation.box(bounds=[lo, hi])


def _two_rooms() -> trimesh.Trimesh:
    """A floor with a wall and a gap, a step up and a platform: walls, drops, two levels."""
    return trimesh.util.concatenate([
        _box([0, 0, -0.1], [6, 4, 0]), _box([2.9, 0, 0], [3.1, 2.5, 1.0]),
        _box([4.5, 3.0, 0], [6, 4, 0.15]), _box([0.5, 0.5, 0], [1.2, 1.2, 0.6]),
    ])


_NM = None


def _navmesh() -> navmesh.NavMesh:
    global _NM
    if _NM is None:
        _NM = navmesh.bake(_two_rooms())
        p = _NM.sample_points(4, np.random.default_rng(0))  # compile every kernel before the deadlines count
        for q in (_NM.is_navigable(p), _NM.snap_point(p), _NM.try_step(p, p + 0.1), _NM.try_step_no_sliding(p, p),
                  _NM.segments_navigable(p, p + 0.1), _NM.distance_to_closest_obstacle(p), _NM.get_island(p),
                  _NM.height_at(p), _NM.find_path(p[0], p[1]), _NM.distance_to(p[0])(p[1])):
            del q
    return _NM


@pytest.fixture(scope="module", autouse=True)
def _warm():
    """Bake the scene and compile the kernels before any example's deadline counts."""
    _navmesh()
    _surface()
    _file_bytes()


# ----------------------------------------------------------------------------- strategies

_coord = st.one_of(
    st.floats(-1.0, 7.0),  # in and around the scene
    st.sampled_from([0.0, 3.0, 2.9, 3.1, 0.3, 5.7, 0.15, 0.5]),  # walls, eroded edges, the step
    st.floats(allow_nan=True, allow_infinity=True),  # anything, NaN and inf included
    st.sampled_from([1e9, -1e9, 1e300, -1e300, 5e-324]),
)
_z = st.one_of(st.floats(-0.5, 1.0), st.sampled_from([0.0, 0.15, 0.6, 1.0]), st.floats(allow_nan=True))


@st.composite
def _points(draw, n_max: int = 12):
    """A point argument: mostly (3,) / (n, 3) floats, sometimes another shape or dtype."""
    kind = draw(st.sampled_from(["single", "batch", "batch", "ints", "f32", "empty", "shape", "bool", "complex",
                                 "text", "ragged", "list"]))
    if kind == "single":
        return np.array([draw(_coord), draw(_coord), draw(_z)])
    if kind in ("batch", "ints", "f32", "list"):
        n = draw(st.integers(1, n_max))
        a = np.array([[draw(_coord), draw(_coord), draw(_z)] for _ in range(n)])
        if kind == "ints":
            return np.nan_to_num(np.clip(a, -1e6, 1e6)).astype(np.int64)
        if kind == "f32":
            with np.errstate(over="ignore"):
                return a.astype(np.float32)
        return a.tolist() if kind == "list" else a
    if kind == "empty":
        return np.zeros((0, 3))
    if kind == "shape":
        return np.zeros(draw(st.sampled_from([(2,), (4,), (2, 2), (3, 1), (1, 3, 1), ()])))
    if kind == "bool":
        return np.ones(3, dtype=bool)
    if kind == "complex":
        return np.array([1 + 2j, 0.0, 0.0])
    if kind == "text":
        return draw(st.sampled_from(["abc", "1,2,3", b"123"]))
    return [[1.0, 2.0, 0.0], [1.0]]


_scalar = st.one_of(
    st.floats(0.0, 5.0), st.sampled_from([0.0, 0.5, 2.0, math.inf]), st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-3, 10), st.booleans(), st.none(), st.text(max_size=2), st.complex_numbers(max_magnitude=2),
)


def _ok(call):
    """Run ``call``: (True, answer) or (False, the typed error); anything else is a failure."""
    try:
        return True, call()
    except NavMeshError as exc:
        assert isinstance(exc, (ValueError, FileNotFoundError)), exc
        assert str(exc), "a typed error with an empty message"
        return False, exc


def _as_pts(p) -> np.ndarray:
    return np.asarray(p, dtype=np.float64).reshape(-1, 3)


# ----------------------------------------------------------------------------- point queries


def _fast_and_slow(check, fast, slow):
    """The default-run test (``fast`` settings) and the ``slow``-marked one (``slow`` settings)
    of ``check(data)``, hypothesis drawing its inputs through ``data``."""

    @fast
    @given(st.data())
    def test(data):
        check(data)

    @pytest.mark.slow
    @slow
    @given(st.data())
    def test_slow(data):
        check(data)

    return test, test_slow


def _check_point_queries(data):
    nm = _navmesh()
    p = data.draw(_points(), "p")
    tol = data.draw(_scalar, "tol")
    ok, nav = _ok(lambda: nm.is_navigable(p, max_y_delta=tol))
    if ok:
        pts = _as_pts(p)
        ok_h, h = _ok(lambda: nm.height_at(p, max_y_delta=tol))
        assert ok_h
        h = np.atleast_1d(h)
        np.testing.assert_array_equal(np.atleast_1d(nav), ~np.isnan(h))
        on = ~np.isnan(h)
        assert (np.abs(h[on] - pts[on, 2]) <= float(tol) + 1e-12).all()
    ok, snapped = _ok(lambda: nm.snap_point(p, max_search_radius=tol))
    if ok:
        pts, s = _as_pts(p), np.atleast_2d(snapped).reshape(-1, 3)
        found = ~np.isnan(s).any(axis=1)
        assert (np.isnan(s[~found]).all())
        if found.any():
            assert np.all(nm.is_navigable(s[found]))  # a returned point is navigable
            # a point over the navmesh (its surface within 0.5 m) keeps its xy; any other
            # moves at most max_search_radius
            over = np.atleast_1d(nm.is_navigable(pts))
            d = np.linalg.norm(s - pts, axis=1)
            assert (d[found & ~over] <= float(tol) + 1e-9).all()
            np.testing.assert_array_equal(s[over, :2], pts[over, :2])
    ok, d = _ok(lambda: nm.distance_to_closest_obstacle(p, max_search_radius=tol))
    if ok:
        d = np.atleast_1d(d)
        assert ((d >= 0) & (d <= float(tol))).all()
    ok, isl = _ok(lambda: nm.get_island(p))
    if ok:
        isl = np.atleast_1d(isl)
        assert ((isl >= -1) & (isl < nm.num_islands)).all()
        ok_r, r = _ok(lambda: nm.island_radius(p))
        assert ok_r and (np.atleast_1d(r) >= 0).all() and np.isfinite(r).all()


test_point_queries, test_point_queries_slow = _fast_and_slow(_check_point_queries, FAST, SLOW)


# ----------------------------------------------------------------------------- steps and paths


@st.composite
def _moves(draw):
    """(start, end): mostly starts on the navmesh and ends anywhere up to beyond MAX_STEP_LENGTH."""
    nm = _navmesh()
    if draw(st.integers(0, 4)) == 0:
        return draw(_points()), draw(_points())
    n = draw(st.integers(1, 8))
    seed = draw(st.integers(0, 2**16))
    a = nm.sample_points(n, np.random.default_rng(seed))
    length = draw(st.one_of(st.floats(0, 3), st.sampled_from([0.0, 0.25, MAX_STEP_LENGTH * 0.999, 1e9, 1e300]),
                            st.floats(0, 2 * MAX_STEP_LENGTH)))
    ang = draw(st.floats(0, 2 * math.pi))
    b = a + [length * math.cos(ang), length * math.sin(ang), draw(st.floats(-0.3, 0.3))]
    return a, b


def _check_steps(data):
    nm = _navmesh()
    a, b = data.draw(_moves(), "move")
    for fn in (nm.try_step, nm.try_step_no_sliding):
        ok, end = _ok(lambda: fn(a, b))
        if not ok:
            continue
        pa, pe = _as_pts(a), np.atleast_2d(end).reshape(-1, 3)
        on = np.atleast_1d(nm.is_navigable(pa))
        assert np.all(nm.is_navigable(pe[on]))  # a step from the navmesh stays on it
        np.testing.assert_array_equal(pe[~on], pa[~on])  # a start off it is returned unchanged
    ok, clear = _ok(lambda: nm.segments_navigable(a, b))
    if ok:
        assert np.asarray(clear).dtype == bool
    single = isinstance(a, np.ndarray) and a.shape == (3,)
    if single or (isinstance(a, np.ndarray) and a.ndim == 2 and len(a) >= 2):
        s, g = (a, b) if single else (a[0], a[1])
        ok, path = _ok(lambda: nm.find_path(s, g))
        if ok:
            assert isinstance(path, ShortestPath)
            if path.found:
                pts = path.points
                assert np.all(nm.is_navigable(pts))  # corners, portal crossings and the snapped ends
                assert path.geodesic_distance >= np.linalg.norm(pts[-1] - pts[0]) - 1e-9
            else:
                assert len(path.points) == 0
        ok, f = _ok(lambda: nm.distance_to(g))
        if ok:
            ok2, d = _ok(lambda: f(s))
            if ok2:
                assert d >= 0  # inf when unreachable, never NaN


test_steps_and_paths, test_steps_and_paths_slow = _fast_and_slow(_check_steps, FAST, SLOW)


# ----------------------------------------------------------------------------- sampling, pictures


def _check_sampling_and_pictures(data):
    nm = _navmesh()
    n = data.draw(st.one_of(st.integers(-2, 50), st.sampled_from([10**12, True]), st.floats(0, 5)), "n")
    island = data.draw(st.one_of(st.none(), st.integers(-1, 3), st.booleans()), "island")
    ok, pts = _ok(lambda: nm.sample_points(n, np.random.default_rng(1), island=island))
    if ok:
        assert pts.shape == (n, 3) and np.all(nm.is_navigable(pts))
    mpp = data.draw(_scalar, "mpp")
    h = data.draw(_scalar, "height")
    eps = data.draw(_scalar, "eps")
    ok, img = _ok(lambda: nm.get_topdown_view(mpp, h, eps=eps))
    if ok:
        assert img.dtype == bool and img.ndim == 2
        ok_e, ext = _ok(lambda: nm.topdown_extent(mpp))
        assert ok_e and math.isclose(ext[1] - ext[0], img.shape[1] * mpp, rel_tol=1e-9)
    ok, fh = _ok(lambda: nm.floor_heights(min_area=eps))
    if ok:
        assert np.all(np.diff(fh) > 0)


test_sampling_and_pictures, test_sampling_and_pictures_slow = _fast_and_slow(_check_sampling_and_pictures, FAST, SLOW)


# ----------------------------------------------------------------------------- settings and bakes

_SETTING = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(0, 2), st.integers(-2, 200),
                     st.booleans(), st.none(), st.text(max_size=2))


@FAST
@given(st.dictionaries(st.sampled_from([f.name for f in NavMeshSettings.__dataclass_fields__.values()] + ["x"]),
                       _SETTING, max_size=4))
def test_settings(fields):
    ok, s = _ok(lambda: NavMeshSettings.from_dict(fields))
    if ok:
        assert s.cell_size >= 0.001 and s.agent_max_climb < s.agent_height and 0 <= s.agent_max_slope < 90
        assert NavMeshSettings.from_dict(s.to_dict()) == s


@st.composite
def _scenes(draw):
    """A small procedural scene: a slab, maybe a wall and a raised box, maybe turned."""
    L, W = draw(st.floats(0.05, 6.0)), draw(st.floats(0.05, 5.0))
    parts = [_box([0, 0, -draw(st.floats(0.01, 0.5))], [L, W, 0])]
    if draw(st.booleans()):
        x = draw(st.floats(0, L))
        parts.append(_box([x, 0, 0], [x + draw(st.floats(0.01, 1.0)), W * draw(st.floats(0.1, 1.0)),
                                      draw(st.floats(0.05, 2.0))]))
    if draw(st.booleans()):
        parts.append(_box([0, 0, 0], [L * 0.5, W * 0.5, draw(st.floats(0.01, 0.5))]))
    m = trimesh.util.concatenate(parts)
    if draw(st.booleans()):
        m.apply_transform(trimesh.transformations.rotation_matrix(draw(st.floats(0, 2 * math.pi)), [0, 0, 1]))
    return m


_BAKE_SETTINGS = st.builds(
    NavMeshSettings,
    agent_radius=st.floats(0, 0.6), agent_height=st.floats(0.3, 2.0), agent_max_climb=st.floats(0, 0.25),
    agent_max_slope=st.floats(0, 60), cell_size=st.sampled_from([0.03, 0.05, 0.1, 0.25, 0.5]),
    cell_height=st.sampled_from([0.01, 0.02, 0.05]), region_min_size=st.floats(0, 1.0),
)


def _check_bake(data):
    m = data.draw(_scenes(), "scene")
    s = data.draw(_BAKE_SETTINGS, "settings")
    ok, nm = _ok(lambda: navmesh.bake(m, s))
    if not ok:
        assert isinstance(nm, (navmesh.NothingWalkableError, navmesh.errors.BakeTooLargeError)), nm
        return
    lo, hi = m.bounds
    c = nm.cell_centers()
    assert (c[:, :2] >= lo[:2] - s.cell_size).all() and (c[:, :2] <= hi[:2] + s.cell_size).all()
    assert (c[:, 2] >= lo[2] - 1e-6).all() and (c[:, 2] <= hi[2] + 1e-6).all()
    assert np.all(nm.is_navigable(nm.sample_points(20, np.random.default_rng(0))))
    assert nm.navigable_area <= (hi[0] - lo[0] + 2 * s.cell_size) * (hi[1] - lo[1] + 2 * s.cell_size) * 2 + 1e-9


test_bake, test_bake_slow = _fast_and_slow(_check_bake, FAST_BAKE, SLOW_BAKE)


@FAST
@given(_points(n_max=20), _scalar)
def test_surface_heights(p, dist):
    s = _surface()
    ok, z = _ok(lambda: s.below(p, max_distance=dist))
    if ok:
        pts = _as_pts(p)
        hit = ~np.isnan(z)
        assert (z[hit] <= pts[hit, 2] + 1e-6).all() and (pts[hit, 2] - z[hit] <= float(dist)).all()


_SURF = None


def _surface() -> SurfaceHeights:
    global _SURF
    if _SURF is None:
        _SURF = SurfaceHeights(_two_rooms())
        _SURF.below(np.zeros((1, 3)))
    return _SURF


# ----------------------------------------------------------------------------- files

_FILE = None


def _file_bytes() -> tuple[bytes, dict]:
    """A small navmesh file as bytes, and its arrays."""
    global _FILE
    if _FILE is None:
        import tempfile
        from pathlib import Path

        nm = navmesh.bake(_box([0, 0, -0.1], [2, 1.5, 0]))
        with tempfile.TemporaryDirectory() as d:
            raw = nm.save(Path(d) / "x.navmesh").read_bytes()
        with np.load(io.BytesIO(raw), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        _FILE = (raw, arrays)
    return _FILE


@st.composite
def _corrupt_files(draw):
    raw, arrays = _file_bytes()
    kind = draw(st.sampled_from(["truncate", "flip", "flips", "foreign", "detour", "nan", "array", "empty"]))
    if kind == "truncate":
        return kind, raw[: draw(st.integers(0, len(raw) - 1))]
    if kind in ("flip", "flips"):
        b = bytearray(raw)
        for _ in range(1 if kind == "flip" else draw(st.integers(2, 20))):
            i = draw(st.integers(0, len(b) - 1))
            b[i] ^= 1 << draw(st.integers(0, 7))
        return kind, bytes(b)
    if kind == "foreign":
        return kind, draw(st.binary(max_size=300))
    if kind == "detour":
        return kind, draw(st.sampled_from([b"TESM", b"VAND", b"MSET", b"DNAV"])) + draw(st.binary(max_size=100))
    data = dict(arrays)
    if kind == "empty":
        data = {}
    else:
        name = draw(st.sampled_from(["z", "ceil", "grid", "col", "links", "island"]))
        a = data[name]
        if kind == "nan":
            a = a.astype(np.float64)
            mask = draw(st.lists(st.booleans(), min_size=a.size, max_size=a.size))
            a = np.where(np.array(mask).reshape(a.shape), np.nan, a)
        else:
            a = a + draw(st.integers(-5, 5)) * draw(st.sampled_from([1, a.size, 10**6]))
            if draw(st.booleans()):
                a = a[: draw(st.integers(0, max(a.shape[0] - 1, 0)))]
        data[name] = a
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as zf:
        for k, v in data.items():
            b = io.BytesIO()
            np.lib.format.write_array(b, np.asarray(v), allow_pickle=False)
            zf.writestr(k + ".npy", b.getvalue())
    return kind, out.getvalue()


def _check_file(kind_raw, tmp_path):
    kind, raw = kind_raw
    path = tmp_path / "fuzz.navmesh"
    path.write_bytes(raw)
    try:
        nm = navmesh.NavMesh.load(path)
    except navmesh.NavMeshFileError as exc:
        assert "fuzz.navmesh" in str(exc) and exc.reason
        if kind == "detour":
            assert isinstance(exc, navmesh.errors.DetourNavMeshFileError)
        return
    # loaded: it holds the invariants, so its queries answer sanely
    assert kind in ("flip", "flips", "array", "nan") and nm.num_cells > 0
    p = nm.sample_points(10, np.random.default_rng(0))
    assert np.all(nm.is_navigable(p))
    assert np.all(nm.is_navigable(nm.try_step(p, p + [0.3, 0.1, 0.0])))


@FAST
@given(_corrupt_files())
def test_file_loader(tmp_path_factory, kind_raw):
    _check_file(kind_raw, tmp_path_factory.mktemp("fuzz"))


@pytest.mark.slow
@SLOW
@given(_corrupt_files())
def test_file_loader_slow(tmp_path_factory, kind_raw):
    _check_file(kind_raw, tmp_path_factory.mktemp("fuzz"))
