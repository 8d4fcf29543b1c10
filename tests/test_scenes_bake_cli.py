"""``armp-nav scenes bake DIR``: every scene file under DIR lands in the navmesh cache (in
process, in a process pool, under Ray); a bad file is named and makes the exit code 1."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

import navmesh
from armp_nav import scenes
from armp_nav.cli import main


def _dataset(root: Path) -> dict[str, Path]:
    """Two good scenes in two formats (one in a subfolder) and a file that is no mesh."""
    (root / "sub").mkdir(parents=True)
    a = root / "a.ply"
    a.write_bytes(trimesh.creation.box(bounds=[[0, 0, -0.1], [4, 4, 0.0]]).export(file_type="ply"))
    b = root / "sub" / "b.obj"
    b.write_text(trimesh.creation.box(bounds=[[0, 0, -0.1], [3, 5, 0.0]]).export(file_type="obj"))
    (root / "notes.txt").write_text("not a scene")
    return {"a": a, "b": b}


def _entries(d: Path) -> list[Path]:
    return sorted(d.glob("*.navmesh"))


def test_bake_fills_the_cache_and_load_navmesh_hits_it(tmp_path, capsys, monkeypatch):
    files = _dataset(tmp_path / "data")
    cache = tmp_path / "cache"
    assert main(["scenes", "bake", str(tmp_path / "data"), "--cache-dir", str(cache), "-q"]) == 0
    out = capsys.readouterr().out
    assert "2 scenes: 2 baked, 0 already cached, 0 failed" in out
    assert len(_entries(cache)) == 2 and len(list(cache.glob("surface-*.npz"))) == 2
    # a second run finds them all
    assert main(["scenes", "bake", str(tmp_path / "data"), "--cache-dir", str(cache), "-q"]) == 0
    assert "0 baked, 2 already cached" in capsys.readouterr().out
    # load_navmesh reads the entries without baking
    monkeypatch.setattr(navmesh, "bake", lambda *a, **k: pytest.fail("baked although pre-baked"))
    nm, _ = scenes.load_navmesh(files["b"], cache_dir=cache)
    r = nm.settings.agent_radius
    assert nm.navigable_area == pytest.approx((3 - 2 * r) * (5 - 2 * r), rel=0.05)  # the 3 m x 5 m floor, eroded


def test_settings_flags_key_the_entries(tmp_path, capsys):
    files = _dataset(tmp_path / "data")
    cache = tmp_path / "cache"
    assert main(["scenes", "bake", str(tmp_path / "data"), "--cache-dir", str(cache), "-q",
                 "--agent-radius", "0.2", "--workers", "2"]) == 0
    assert "2 baked" in capsys.readouterr().out
    nm, _ = scenes.load_navmesh(files["a"], cache_dir=cache, settings=navmesh.NavMeshSettings(agent_radius=0.2))
    assert nm.settings.agent_radius == 0.2
    assert nm.navigable_area == pytest.approx((4 - 0.4) ** 2, rel=0.05)


def test_a_failing_scene_is_named_and_exits_1(tmp_path, capsys):
    _dataset(tmp_path / "data")
    bad = tmp_path / "data" / "sub" / "broken.glb"
    bad.write_bytes(b"glTF but not really")
    flat = tmp_path / "data" / "wall.ply"  # nothing walkable: a vertical wall only
    flat.write_bytes(trimesh.creation.box(bounds=[[0, 0, 0], [0.1, 4, 3]]).export(file_type="ply"))
    rc = main(["scenes", "bake", str(tmp_path / "data"), "--cache-dir", str(tmp_path / "cache"), "-q"])
    cap = capsys.readouterr()
    assert rc == 1
    assert "4 scenes: 2 baked, 0 already cached, 2 failed" in cap.out
    assert f"FAILED {bad}: SceneLoadError" in cap.err
    assert f"FAILED {flat}: NothingWalkableError" in cap.err


def test_usage_errors(tmp_path, capsys, monkeypatch):
    assert main(["scenes", "bake", str(tmp_path / "missing")]) == 2
    assert "is not a folder" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["scenes", "bake", str(tmp_path / "empty"), "--cache-dir", str(tmp_path / "c")]) == 1
    assert "no scene files" in capsys.readouterr().err
    assert main(["scenes", "bake", str(tmp_path / "empty"), "--agent-radius", "-1"]) == 2
    assert "agent_radius must be >= 0" in capsys.readouterr().err
    monkeypatch.setenv("ARMP_NAV_CACHE_DIR", "off")
    assert main(["scenes", "bake", str(tmp_path / "empty")]) == 2
    assert "cache is off" in capsys.readouterr().err


@pytest.mark.slow
def test_bake_under_local_ray(tmp_path, capsys):
    pytest.importorskip("ray", reason="the ray extra is not installed: pip install 'armp_nav[ray]'")
    import ray

    _dataset(tmp_path / "data")
    try:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
        rc = main(["scenes", "bake", str(tmp_path / "data"), "--cache-dir", str(tmp_path / "cache"), "-q",
                   "--executor", "ray"])
    finally:
        ray.shutdown()
    assert rc == 0 and "2 baked" in capsys.readouterr().out
    assert len(_entries(tmp_path / "cache")) == 2
    assert all(np.isfinite(navmesh.NavMesh.load(p).navigable_area) for p in _entries(tmp_path / "cache"))
