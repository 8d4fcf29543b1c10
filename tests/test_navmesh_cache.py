"""The navmesh cache (navmesh/cache.py) and load_navmesh's use of it: hits skip the bake,
every key part changes the entry, damaged / foreign / stale entries are rebaked with a
warning, concurrent writers and readers in processes never see half a file."""

from __future__ import annotations

import json
import os
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh

import navmesh
from armp_nav import scenes
from navmesh import cache as nmcache
from navmesh.cache import NavMeshCache, NavMeshCacheWarning


def _room(tmp_path: Path, name: str = "room.ply", size: float = 4.0) -> Path:
    """A size x size m floor (top at z = 0) with a 1 m pillar in the middle, z-up PLY."""
    floor = trimesh.creation.box(bounds=[[0, 0, -0.1], [size, size, 0.0]])
    pillar = trimesh.creation.box(bounds=[[size / 2 - 0.5, size / 2 - 0.5, 0.0], [size / 2 + 0.5, size / 2 + 0.5, 1.0]])
    path = tmp_path / name
    path.write_bytes(trimesh.util.concatenate([floor, pillar]).export(file_type="ply"))
    return path


@pytest.fixture
def counted_bake(monkeypatch):
    calls = []
    real = navmesh.bake

    def bake(*a, **k):
        calls.append(a)
        return real(*a, **k)

    monkeypatch.setattr(navmesh, "bake", bake)
    return calls


def _same(a: navmesh.NavMesh, b: navmesh.NavMesh) -> None:
    assert a.grid == b.grid
    np.testing.assert_array_equal(a.cell_centers(), b.cell_centers())
    np.testing.assert_array_equal(a.cell_islands(), b.cell_islands())
    assert a.settings == b.settings


def _entries(d: Path) -> list[Path]:
    return sorted(d.glob("*.navmesh"))


def test_hit_skips_the_bake_and_returns_the_same_navmesh(tmp_path, counted_bake):
    scene = _room(tmp_path)
    d = tmp_path / "cache"
    nm1, _ = scenes.load_navmesh(scene, cache_dir=d)
    assert len(counted_bake) == 1 and len(_entries(d)) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        nm2, _ = scenes.load_navmesh(scene, cache_dir=d)
    assert len(counted_bake) == 1  # read, not baked
    _same(nm1, nm2)
    # the answer is the geometry's, not the cache's: 16 m^2 floor minus the pillar, eroded by 0.3 m
    r = nm2.settings.agent_radius
    inner = (4 - 2 * r) ** 2 - ((1 + 2 * r) ** 2 - (4 - np.pi) * r * r)
    assert nm2.navigable_area == pytest.approx(inner, rel=0.06)
    assert not nm2.is_navigable(np.array([2.0, 2.0, 0.0])) and nm2.is_navigable(np.array([0.6, 0.6, 0.0]))


def test_every_key_part_makes_its_own_entry(tmp_path, counted_bake):
    scene = _room(tmp_path)
    d = tmp_path / "cache"
    scenes.load_navmesh(scene, cache_dir=d)
    scenes.load_navmesh(scene, cache_dir=d, settings=navmesh.NavMeshSettings(agent_radius=0.2))
    scenes.load_navmesh(scene, up_axis="z", cache_dir=d)  # the argument is part of the key
    assert len(counted_bake) == 3 and len(_entries(d)) == 3
    # other bytes, same name: a new entry (a 5 m room)
    _room(tmp_path, size=5.0)
    nm, _ = scenes.load_navmesh(scene, cache_dir=d)
    assert len(counted_bake) == 4 and len(_entries(d)) == 4
    assert nm.bounds[1][0] > 4.5
    # and everything again: all hits
    for kw in ({}, {"settings": navmesh.NavMeshSettings(agent_radius=0.2)}):
        scenes.load_navmesh(scene, cache_dir=d, **kw)
    assert len(counted_bake) == 5  # the 4 m radius-0.2 entry was of the old bytes: baked once more


def test_cache_off(tmp_path, counted_bake, monkeypatch):
    scene = _room(tmp_path)
    scenes.load_navmesh(scene, cache_dir=False)
    scenes.load_navmesh(scene, cache_dir=False)
    monkeypatch.setenv("ARMP_NAV_CACHE_DIR", "off")
    scenes.load_navmesh(scene)
    assert len(counted_bake) == 3
    assert nmcache.default_cache_dir() is None


def test_default_directory(monkeypatch, tmp_path):
    monkeypatch.setenv("ARMP_NAV_CACHE_DIR", str(tmp_path / "mine"))
    assert nmcache.default_cache_dir() == tmp_path / "mine"
    monkeypatch.delenv("ARMP_NAV_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert nmcache.default_cache_dir() == tmp_path / "xdg" / "armp_nav" / "navmesh"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/ignored")  # XDG: relative paths are ignored
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert nmcache.default_cache_dir() == tmp_path / "home" / ".cache" / "armp_nav" / "navmesh"
    assert nmcache.resolve_dir(tmp_path / "x") == tmp_path / "x" and nmcache.resolve_dir(False) is None


def _one_entry(tmp_path: Path) -> tuple[Path, Path, navmesh.NavMesh]:
    scene = _room(tmp_path)
    d = tmp_path / "cache"
    nm, _ = scenes.load_navmesh(scene, cache_dir=d)
    (entry,) = _entries(d)
    return scene, entry, nm


def _rebaked_with_warning(scene: Path, entry: Path, calls: list, match: str, nm_ref: navmesh.NavMesh) -> None:
    before = len(calls)
    with pytest.warns(NavMeshCacheWarning, match=match):
        nm, _ = scenes.load_navmesh(scene, cache_dir=entry.parent)
    assert len(calls) == before + 1
    _same(nm, nm_ref)
    with warnings.catch_warnings():  # the rebake replaced the bad entry
        warnings.simplefilter("error")
        scenes.load_navmesh(scene, cache_dir=entry.parent)
    assert len(calls) == before + 1


@pytest.mark.parametrize("damage", ["truncate", "flip", "garbage", "empty", "detour"])
def test_damaged_entry_is_rebaked_with_a_warning(tmp_path, counted_bake, damage):
    scene, entry, nm = _one_entry(tmp_path)
    data = entry.read_bytes()
    if damage == "truncate":
        entry.write_bytes(data[: len(data) // 2])
    elif damage == "flip":
        b = bytearray(data)
        for i in range(len(b) // 3, len(b) - 30, max(1, len(b) // 50)):
            b[i] ^= 0xFF
        entry.write_bytes(bytes(b))
    elif damage == "garbage":
        entry.write_bytes(os.urandom(5000))
    elif damage == "empty":
        entry.write_bytes(b"")
    else:  # what habitat-sim writes: a Detour tile set
        entry.write_bytes(b"TESM" + bytes(200))
    _rebaked_with_warning(scene, entry, counted_bake, "unreadable|foreign", nm)


def test_foreign_entries_are_rebaked_with_a_warning(tmp_path, counted_bake):
    scene, entry, nm = _one_entry(tmp_path)
    # a plain navmesh file (no cache meta) of another scene under the entry's name
    other = navmesh.bake(trimesh.creation.box(bounds=[[0, 0, -0.1], [3, 3, 0]]))
    other.save(entry)
    _rebaked_with_warning(scene, entry, counted_bake, "foreign .*without this cache's meta", nm)
    # another key's entry copied under this name
    scenes.load_navmesh(scene, cache_dir=entry.parent, settings=navmesh.NavMeshSettings(agent_radius=0.2))
    (other_entry,) = [p for p in _entries(entry.parent) if p != entry]
    shutil.copyfile(other_entry, entry)
    _rebaked_with_warning(scene, entry, counted_bake, "foreign .*another key", nm)


def test_stale_entry_is_rebaked_with_a_warning(tmp_path, counted_bake, monkeypatch):
    scene, entry, nm = _one_entry(tmp_path)
    monkeypatch.setattr(nmcache, "bake_code_version", lambda: "0123456789abcdef")
    _rebaked_with_warning(scene, entry, counted_bake, "stale .*0123456789abcdef", nm)


def test_bake_code_version_follows_the_bake_source():
    v = nmcache.bake_code_version()
    assert len(v) == 16 and int(v, 16) >= 0
    assert "heightfield.py" in nmcache.BAKE_MODULES and "bake.py" in nmcache.BAKE_MODULES


def test_unwritable_directory_warns_and_still_returns_the_bake(tmp_path, counted_bake):
    scene = _room(tmp_path)
    blocker = tmp_path / "file_not_dir"
    blocker.write_text("x")
    with pytest.warns(NavMeshCacheWarning, match="could not write"):
        nm, _ = scenes.load_navmesh(scene, cache_dir=blocker / "cache")
    assert nm.num_cells > 0 and len(counted_bake) == 1


def test_gltf_digest_covers_its_buffers(tmp_path):
    box = trimesh.creation.box(extents=(2, 2, 0.2))
    files = box.export(file_type="gltf")  # {'model.gltf': ..., 'gltf_buffer_0.bin': ...} or similar
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    gltf = next(tmp_path.glob("*.gltf"))
    doc = json.loads(gltf.read_text())
    buffers = [b["uri"] for b in doc["buffers"] if not b["uri"].startswith("data:")]
    d1 = nmcache.file_digest(gltf)
    if not buffers:
        pytest.skip("this trimesh embeds glTF buffers")  # nothing external to cover
    b = tmp_path / buffers[0]
    b.write_bytes(b.read_bytes()[:-4] + b"\0\0\0\1")
    assert nmcache.file_digest(gltf) != d1


def test_atomic_concurrent_writers_and_readers(tmp_path):
    """Two processes rewrite one entry while two others read it: every read is a whole,
    valid navmesh (or a miss before the first write lands); no warning; no temporary left."""
    from _cache_workers import read_loop, write_loop

    from armp_nav.interrupts import pool_map

    nm = navmesh.bake(_room(tmp_path))
    source = tmp_path / "source.navmesh"
    nm.save(source)
    d = tmp_path / "cache"
    d.mkdir()
    parts = NavMeshCache.key_parts("f" * 64, nm.settings, None, "test")
    key = NavMeshCache.key("f" * 64, nm.settings, None, "test")
    seconds, sync = 2.0, tmp_path / "sync"
    sync.mkdir()
    calls = [(write_loop, (str(d), str(source), key, parts, seconds, str(sync), f"w{i}", 4)) for i in range(2)]
    calls += [(read_loop, (str(d), key, parts, nm.num_cells, seconds, str(sync), f"r{i}", 4)) for i in range(2)]
    results = dict(pool_map(_call, calls, workers=4))
    writes = [results[i] for i in range(2)]
    reads = [results[i] for i in range(2, 4)]
    assert min(writes) > 3, writes  # the writers really overlapped the readers
    assert all(problems == [] for _, _, problems in reads), [p[:3] for _, _, p in reads]
    assert sum(ok for ok, _, _ in reads) > 10, reads
    assert [p.name for p in d.iterdir()] == [f"{key}.navmesh"]  # no half-written temporaries left
    _same(NavMeshCache(d).get(key, parts), nm)


def _call(fn, args):
    return fn(*args)


def test_a_habitat_detour_navmesh_says_how_to_rebake(tmp_path):
    p = tmp_path / "scene.navmesh"
    p.write_bytes(b"TESM" + bytes(64))  # habitat-sim's tile-set magic, little-endian
    with pytest.raises(navmesh.DetourNavMeshFileError, match=r"Recast/Detour.*load_navmesh\('<scene>.glb'\).*"
                       r"navmesh cache.*armp-nav scenes bake DIR"):
        scenes.load_navmesh(p)


def test_planner_surface_is_cached_and_answers_the_same(tmp_path, monkeypatch):
    from navmesh.raycast import SurfaceHeights

    scene = _room(tmp_path)
    d = tmp_path / "cache"
    pts = np.array([[1.0, 1.0, 3.0], [2.0, 2.0, 3.0], [2.4, 2.3, 0.5], [9.0, 9.0, 1.0]])
    fresh = SurfaceHeights(scenes.load(scene)).below(pts)
    np.testing.assert_allclose(fresh[:3], [0.0, 1.0, 0.0], atol=1e-9)  # floor, pillar top, floor
    assert np.isnan(fresh[3])
    s1 = scenes.load_surface(scene, cache_dir=d)
    (entry,) = d.glob("surface-*.npz")
    monkeypatch.setattr(scenes.loading, "load", lambda *a, **k: pytest.fail("read the mesh although cached"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s2 = scenes.load_surface(scene, cache_dir=d)
    np.testing.assert_array_equal(s1.below(pts), fresh)
    np.testing.assert_array_equal(s2.below(pts), fresh)
    monkeypatch.undo()
    # damaged entries: a truncated file, and a valid archive whose triangle ids point outside
    entry.write_bytes(entry.read_bytes()[:300])
    with pytest.warns(NavMeshCacheWarning, match="unreadable"):
        np.testing.assert_array_equal(scenes.load_surface(scene, cache_dir=d).below(pts), fresh)
    with np.load(entry, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["tri_ids"] = arrays["tri_ids"] + 10**6
    with open(entry, "wb") as fh:
        np.savez(fh, **arrays)
    with pytest.warns(NavMeshCacheWarning, match="corrupt .*triangle ids outside"):
        np.testing.assert_array_equal(scenes.load_surface(scene, cache_dir=d).below(pts), fresh)
