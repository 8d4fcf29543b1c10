"""Fuzzing the motion-library loader: truncated, flipped, foreign, pickled, reshaped and
NaN-filled files give one LibraryFileError naming the file (and the trajectory for a bad
frame), or a library whose arrays satisfy the format's invariants; never another exception."""

from __future__ import annotations

import io
import json
import os
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from armp_nav.errors import LibraryFileError
from armp_nav.trajopt.library_file import FRAME_ARRAYS, Library, load_library
from armp_nav.trajopt.terrain import TERRAIN_KINDS

# every fuzz case runs twice: a few seconds' worth in the default run, a larger budget with -m slow
FUZZ = settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
LONG = settings(FUZZ, max_examples=400)
CASES: dict = {}


def fuzz(**strategies):
    """Register ``body`` as ``test_<name>`` (FUZZ budget) and ``test_<name>_long`` (slow)."""
    def register(body):
        name = body.__name__.lstrip("_")
        CASES[name] = (body, strategies)
        return body
    return register
LENGTHS = (7, 5, 9)  # frames per trajectory


def _arrays() -> dict[str, np.ndarray]:
    """A small valid format-1 library: three trajectories of a robot standing still."""
    n = sum(LENGTHS)
    rng = np.random.default_rng(0)
    q = rng.normal(size=(n, 4))
    a = dict(
        format_version=np.int64(1), fps=np.float64(30.0), gait_names=np.array(["stand", "trot"]),
        terrain_offsets=rng.normal(size=(15, 2)),
        traj_id=np.repeat(np.arange(len(LENGTHS)), LENGTHS),
        base_pos=rng.normal(size=(n, 3)), base_quat=q / np.linalg.norm(q, axis=1, keepdims=True),
        base_vel=rng.normal(size=(n, 3)), base_angvel=rng.normal(size=(n, 3)),
        feet_pos=rng.normal(size=(n, 4, 3)), feet_vel=rng.normal(size=(n, 4, 3)),
        feet_force=rng.normal(size=(n, 4, 3)), contacts=rng.random((n, 4)) < 0.5,
        phase=rng.random(n), gait=rng.integers(0, 2, n), terrain_heights=rng.normal(size=(n, 15)),
        command=rng.normal(size=(n, 3)),
    )
    meta = [dict(kind="locomotion", gaits=["trot"], terrain=dict(kind="flat", edges=[], rises=[], slope=[0.0, 0.0])),
            dict(kind="jump", gaits=["jump", "trot"],
                 terrain=dict(kind="box", edges=[0.5, 0.9], rises=[0.2, -0.2], slope=[0.0, 0.0])),
            dict(kind="locomotion", gaits=["trot"], mirrored=True, mirrored_of=0,
                 terrain=dict(kind="flat", edges=[], rises=[], slope=[0.0, 0.0]))]
    a["meta_json"] = np.array(json.dumps(meta))
    a["build_json"] = np.array(json.dumps({"n_traj": 3}))
    return a


def _write(path, arrays, compressed=False) -> str:
    (np.savez_compressed if compressed else np.savez)(path, **arrays)
    return str(path)


def _holds_invariants(lib: Library) -> None:
    a = lib.arrays
    n = a["traj_id"].shape[0]
    for key, (trail, kinds) in FRAME_ARRAYS.items():
        assert a[key].shape[0] == n and a[key].dtype.kind in kinds
        if kinds == "f":
            assert np.isfinite(a[key]).all()
    np.testing.assert_allclose(np.linalg.norm(a["base_quat"], axis=1), 1.0, atol=1e-6)
    assert len(lib.meta) == int(a["traj_id"][-1]) + 1
    for i in range(len(lib.meta)):
        assert lib.trajectory(i)["base_pos"].shape[0] >= 1
        assert lib.terrain(i).kind in TERRAIN_KINDS


def _load(path: str):
    """load_library's answer: a Library holding the invariants, or a LibraryFileError naming the file."""
    try:
        lib = load_library(path)
    except LibraryFileError as exc:
        assert repr(str(path)) in str(exc) or str(path) in str(exc), exc
        return exc
    _holds_invariants(lib)
    return lib


@pytest.fixture(scope="module")
def valid(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz")
    return {c: open(_write(d / f"ok{int(c)}.npz", _arrays(), c), "rb").read() for c in (False, True)}


def test_the_valid_file_loads(tmp_path, valid):
    for c, data in valid.items():
        p = tmp_path / f"v{int(c)}.npz"
        p.write_bytes(data)
        lib = load_library(str(p))
        _holds_invariants(lib)
        np.testing.assert_array_equal(lib.arrays["base_pos"], _arrays()["base_pos"])
        assert lib.meta[1]["kind"] == "jump" and lib.terrain(1).kind == "box"


@fuzz(compressed=st.booleans(), frac=st.floats(0.0, 1.0, exclude_max=True))
def _truncated_file(tmp_path, valid, compressed, frac):
    data = valid[compressed]
    p = tmp_path / "t.npz"
    p.write_bytes(data[:int(frac * len(data))])
    assert isinstance(_load(str(p)), LibraryFileError)


@fuzz(compressed=st.booleans(), flips=st.lists(st.tuples(st.floats(0, 1, exclude_max=True), st.integers(1, 255)),
                                                min_size=1, max_size=8))
def _flipped_bytes(tmp_path, valid, compressed, flips):
    data = bytearray(valid[compressed])
    for where, mask in flips:
        data[int(where * len(data))] ^= mask
    p = tmp_path / "f.npz"
    p.write_bytes(bytes(data))
    _load(str(p))  # a typed error, or (a flip in zip padding / unchecked metadata) a valid library


@fuzz(junk=st.binary(max_size=2048), prefix=st.sampled_from([b"", b"PK\x03\x04", b"\x93NUMPY"]))
def _foreign_bytes(tmp_path, junk, prefix):
    p = tmp_path / "j.npz"
    p.write_bytes(prefix + junk)
    assert isinstance(_load(str(p)), LibraryFileError)


@fuzz(drop=st.sets(st.sampled_from(sorted(_arrays())), min_size=1))
def _missing_keys(tmp_path, drop):
    a = {k: v for k, v in _arrays().items() if k not in drop}
    exc = _load(_write(tmp_path / "m.npz", a))
    assert isinstance(exc, LibraryFileError)
    assert any(k in str(exc) for k in drop) or "format_version" in str(exc)


@fuzz(key=st.sampled_from(sorted(_arrays())),
       shape=st.lists(st.integers(0, 5), max_size=3).map(tuple),
       dtype=st.sampled_from(["f8", "f4", "i8", "u1", "?", "U3", "c16"]))
def _wrong_shape_or_dtype(tmp_path, key, shape, dtype):
    a = _arrays()
    a[key] = np.zeros(shape, dtype=dtype)
    _load(_write(tmp_path / "s.npz", a))  # typed error, or the replacement happens to be valid


@fuzz(key=st.sampled_from([k for k, (_, kinds) in FRAME_ARRAYS.items() if kinds == "f"]),
       frame=st.integers(0, sum(LENGTHS) - 1), value=st.sampled_from([np.nan, np.inf, -np.inf]))
def _non_finite_frame_names_its_trajectory(tmp_path, key, frame, value):
    a = _arrays()
    a[key].reshape(a[key].shape[0], -1)[frame, 0] = value
    exc = _load(_write(tmp_path / "n.npz", a))
    assert isinstance(exc, LibraryFileError)
    traj = int(a["traj_id"][frame])
    assert f"trajectory {traj} " in str(exc) and (key in str(exc) or "norm" in str(exc))


@fuzz(meta=st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5),
                         lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=8), kids, max_size=4),
                         max_leaves=12))
def _arbitrary_metadata(tmp_path, meta):
    a = _arrays()
    a["meta_json"] = np.array(json.dumps(meta))
    assert isinstance(_load(_write(tmp_path / "j.npz", a)), LibraryFileError)


@fuzz(i=st.integers(0, 2), field=st.sampled_from(["kind", "gaits", "terrain", "mirrored_of"]),
       value=st.sampled_from([None, 3, -1, "box", [], {"kind": "lava"}, 1e400, True]))
def _broken_trajectory_metadata(tmp_path, i, field, value):
    a = _arrays()
    meta = json.loads(str(a["meta_json"]))
    meta[i][field] = value
    if field == "mirrored_of":
        meta[i]["mirrored"] = True
    a["meta_json"] = np.array(json.dumps(meta))
    res = _load(_write(tmp_path / "b.npz", a))
    if isinstance(res, LibraryFileError):
        assert f"trajectory {i}" in str(res)


class _Payload:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_a_pickled_array_is_refused_without_running_it(tmp_path):
    marker = tmp_path / "ran"
    a = _arrays()
    a["meta_json"] = np.array([_Payload(str(marker))], dtype=object)
    p = _write(tmp_path / "p.npz", a)
    with pytest.raises(LibraryFileError, match="Python objects"):
        load_library(p)
    assert not marker.exists()


def test_oversized_header_and_extra_members_are_refused(tmp_path):
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False, "shape": (10**12,)})
    p = tmp_path / "big.npz"
    with zipfile.ZipFile(p, "w") as zf:
        zf.writestr("format_version.npy", buf.getvalue() + b"\0" * 64)
    with pytest.raises(LibraryFileError, match="does not match"):
        load_library(str(p))
    q = tmp_path / "extra.npz"
    _write(q, _arrays())
    with zipfile.ZipFile(q, "a") as zf:
        zf.writestr("evil.py", "print('hi')")
    with pytest.raises(LibraryFileError, match="evil.py"):
        load_library(str(q))


def test_a_folder_or_missing_file(tmp_path):
    with pytest.raises(LibraryFileError, match="not a regular file"):
        load_library(str(tmp_path))
    with pytest.raises(LibraryFileError, match="does not exist"):
        load_library(str(tmp_path / "nope.npz"))
    os.mkfifo(tmp_path / "fifo") if hasattr(os, "mkfifo") else None
    if (tmp_path / "fifo").exists():
        with pytest.raises(LibraryFileError, match="not a regular file"):
            load_library(str(tmp_path / "fifo"))


def test_trajectory_index_is_checked(tmp_path):
    lib = load_library(_write(tmp_path / "ok.npz", _arrays()))
    for bad in (-1, 3, 1.0, "0", True):
        with pytest.raises(LibraryFileError, match="trajectory id"):
            lib.trajectory(bad)


for _name, (_body, _strategies) in CASES.items():
    globals()[f"test_{_name}"] = FUZZ(given(**_strategies)(_body))
    globals()[f"test_{_name}_long"] = pytest.mark.slow(LONG(given(**_strategies)(_body)))
