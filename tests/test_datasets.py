"""``armp_nav.datasets.PointNavDataset`` on the habitat-layout fixture (tests/data/habitat,
written by its make_fixture.py in Habitat's conventions), its ``EpisodeIterator`` against
habitat-lab's own (tests/oracles/habitat_iterator.py, verbatim), the episode files' Habitat
frame, the old-dialect converter and the typed errors."""

from __future__ import annotations

import dataclasses
import gzip
import json
import shutil
from itertools import groupby
from pathlib import Path

import numpy as np
import pytest

import navmesh
from armp_nav import scenes
from armp_nav.cli import main
from armp_nav.datasets import EpisodeIterator, PointNavDataset
from armp_nav.datasets.pointnav import resolve_scene_id
from armp_nav.errors import DatasetError, EpisodeFileError, InvalidConfigError
from armp_nav.sim import episodes as ep
from armp_nav.sim.config import EnvConfig
from oracles import habitat_iterator as oracle
from oracles import habitat_pointnav

ROOT = Path(__file__).parent / "data" / "habitat" / "data"
SCENES_DIR = ROOT / "scene_datasets"
DATA_PATH = ROOT / "datasets" / "pointnav" / "fixture" / "v1" / "{split}" / "{split}.json.gz"
YUP = str(SCENES_DIR / "fixture" / "room_yup.glb")
ZUP = str(SCENES_DIR / "fixture" / "room_zup.glb")


def _dataset(split="val", **kw):
    return PointNavDataset.from_habitat(DATA_PATH, scenes_dir=SCENES_DIR, split=split, **kw)


@pytest.fixture(scope="module")
def navmeshes():
    ds = _dataset()
    return {s: navmesh.bake(scenes.load(s, up_axis=ds.scene_up_axis(s)), navmesh.NavMeshSettings())
            for s in ds.scene_ids}


# ---------------------------------------------------------------------------------- loading
def test_top_file_and_content_split_load_with_habitats_scene_resolution():
    val, train = _dataset("val"), _dataset("train")
    assert val.scene_ids == train.scene_ids == sorted([YUP, ZUP])
    assert len(val.episodes) == 6 and len(train.episodes) == 8
    assert [len(train.episodes_for(s)) for s in train.scene_ids] == [4, 4]
    assert [Path(f).name for f in train.files] == ["train.json.gz", "room_yup.json.gz", "room_zup.json.gz"]
    # habitat-lab: a leading data/scene_datasets/ is dropped, the rest joined onto scenes_dir
    assert resolve_scene_id("data/scene_datasets/fixture/a.glb", "/s") == "/s/fixture/a.glb"
    assert resolve_scene_id("fixture/a.glb", "/s") == "/s/fixture/a.glb"
    assert resolve_scene_id("/abs/a.glb", "/s") == "/abs/a.glb"
    assert resolve_scene_id("fixture/a.glb", None) == "fixture/a.glb"
    only = PointNavDataset.from_habitat(DATA_PATH, scenes_dir=SCENES_DIR, split="train", content_scenes=["room_zup"])
    assert only.scene_ids == [ZUP]
    top_only = PointNavDataset.from_habitat(DATA_PATH, scenes_dir=SCENES_DIR, split="val", content_scenes=["room_yup"])
    assert top_only.scene_ids == [YUP] and len(top_only.episodes) == 3


def _habitat_lab_reads(data_path, split, scenes_dir, content_scenes=("*",)):
    from types import SimpleNamespace

    cfg = SimpleNamespace(data_path=str(data_path), split=split, scenes_dir=None if scenes_dir is None
                          else str(scenes_dir), content_scenes=list(content_scenes))
    return habitat_pointnav.PointNavDatasetV1(cfg)


@pytest.mark.parametrize("split, content", [("val", ("*",)), ("train", ("*",)), ("train", ("room_zup",)),
                                            ("val", ("room_yup",))])
def test_same_episodes_scenes_and_positions_as_habitat_labs_reader(split, content):
    ref = _habitat_lab_reads(DATA_PATH, split, SCENES_DIR, content)
    ours = PointNavDataset.from_habitat(DATA_PATH, scenes_dir=SCENES_DIR, split=split, content_scenes=content)
    assert ours.scene_ids == ref.scene_ids
    assert [(e.episode_id, e.scene_id) for e in ours.episodes] == [(r.episode_id, r.scene_id) for r in ref.episodes]
    for e, r in zip(ours.episodes, ref.episodes):
        # Habitat's (x, y, z) is our (x, -z, y); its radius and geodesic distance as they are
        x, y, z = r.start_position
        assert e.start_position == (x, -z, y)
        gx, gy, gz = r.goals[0].position
        assert e.goal == (gx, -gz, gy) and e.goal_radius == r.goals[0].radius
        assert e.geodesic_distance == r.info["geodesic_distance"]


def test_habitat_labs_reader_reads_what_the_project_writes(tmp_path):
    shutil.copytree(SCENES_DIR, tmp_path / "scene_datasets")
    for f in sorted(Path(scenes.SCENES_DIR, "episodes").glob("*/*.json.gz")):  # the shipped sets
        ref = _habitat_lab_reads(f, None, None)
        ours = ep.read(f)
        assert [r.episode_id for r in ref.episodes] == [e.episode_id for e in ours]
        for e, r in zip(ours, ref.episodes):
            x, y, z = r.start_position
            assert e.start_position == (x, -z, y) and r.goals[0].radius == 0.2
    ds = _dataset("train")
    out = ds.save(tmp_path / "v1" / "all" / "all.json.gz")
    ref = _habitat_lab_reads(tmp_path / "v1" / "{split}" / "{split}.json.gz", "all", tmp_path / "scene_datasets")
    assert sorted(Path(s).name for s in ref.scene_ids) == ["room_yup.glb", "room_zup.glb"]
    assert all(Path(r.scene_id).is_file() for r in ref.episodes) and out.is_file()


def test_heights_come_from_habitats_y():
    for e in _dataset("train").episodes:  # both rooms' floors are at height 0: Habitat's y, our z
        assert e.start_position[2] == 0.0 and e.goal[2] == 0.0
        raw = e.extra["habitat"]
        assert e.start_position == (raw["start_position"][0], -raw["start_position"][2], raw["start_position"][1])
        assert e.goal_radius == 0.2


def test_up_axis_from_the_stage_config_else_the_option():
    ds = _dataset()
    assert ds.scene_up_axis(ZUP) == "z" and ds.scene_up_axis(YUP) is None
    auto = _dataset(scene_up_axis="auto")
    assert auto.scene_up_axis(ZUP) == "z" and auto.scene_up_axis(YUP) == "auto"
    with pytest.raises(DatasetError, match="scene_up_axis"):
        _dataset(scene_up_axis="Z")


def test_every_scene_validates_on_its_navmesh(navmeshes):
    for split in ("val", "train"):
        ds = _dataset(split)
        for s in ds.scene_ids:
            ds.validate_scene(s, navmeshes[s])


def test_a_z_up_stage_read_as_gltf_says_fails_validation():
    # without habitat's stage config the z-up room is read y-up as glTF says: it stands on its
    # side, and the episodes (right in Habitat's frame) are off its navmesh: an error, not a move
    ds = _dataset()
    sideways = scenes.load(ZUP, up_axis="y")
    lo, hi = sideways.bounds
    assert hi[2] - lo[2] > 3.0  # the 3.6 m depth stands upright
    with pytest.raises(DatasetError, match=r"val.json.gz.*off the navmesh"):
        ds.validate_scene(ZUP, navmesh.bake(sideways, navmesh.NavMeshSettings()))


@pytest.mark.parametrize("scene", ["room_yup", "room_zup"])
def test_auto_reads_both_kinds_upright_and_validates(tmp_path, scene):
    root = tmp_path / "data"
    shutil.copytree(ROOT, root)
    (root / "scene_datasets" / "fixture" / "room_zup.stage_config.json").unlink()  # no config: auto must decide
    ds = PointNavDataset.from_habitat(root / "datasets/pointnav/fixture/v1/{split}/{split}.json.gz",
                                      scenes_dir=root / "scene_datasets", split="val", scene_up_axis="auto")
    sid = str(root / "scene_datasets" / "fixture" / f"{scene}.glb")
    assert ds.scene_up_axis(sid) == "auto"
    loaded = scenes.load(sid, up_axis=ds.scene_up_axis(sid))
    lo, hi = loaded.bounds
    assert hi[2] - lo[2] == pytest.approx(1.1, abs=1e-6)  # 0.1 m floor + 1 m walls: upright
    ds.validate_scene(sid, navmesh.bake(loaded, navmesh.NavMeshSettings()))


def test_scene_dataset_config_default_attributes_give_the_up_axis(tmp_path):
    from armp_nav.datasets.stage import stage_up_axis

    (tmp_path / "sub").mkdir()
    mesh = tmp_path / "sub" / "a.glb"
    mesh.write_bytes(b"")
    assert stage_up_axis(mesh, tmp_path) is None
    (tmp_path / "mp3d.scene_dataset_config.json").write_text(json.dumps(
        {"stages": {"default_attributes": {"up": [0, 0, 1], "front": [0, 1, 0]}}}))
    assert stage_up_axis(mesh, tmp_path) == "z"
    (tmp_path / "sub" / "a.stage_config.json").write_text(json.dumps({"up": [0, 1, 0], "front": [0, 0, -1]}))
    assert stage_up_axis(mesh, tmp_path) == "y"  # the stage's own config wins
    (tmp_path / "sub" / "a.stage_config.json").write_text(json.dumps({"up": [1, 0, 0], "front": [0, 1, 0]}))
    with pytest.raises(DatasetError, match=r"a.stage_config.json.*not supported"):
        stage_up_axis(mesh, tmp_path)
    (tmp_path / "sub" / "a.stage_config.json").write_text("{nope")
    with pytest.raises(DatasetError, match="a.stage_config.json"):
        stage_up_axis(mesh, tmp_path)


def test_the_fixture_is_what_its_script_writes(tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_fixture", ROOT.parent / "make_fixture.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main(tmp_path)
    ours = sorted(p.relative_to(tmp_path / "data") for p in (tmp_path / "data").rglob("*") if p.is_file())
    assert ours == sorted(p.relative_to(ROOT) for p in ROOT.rglob("*") if p.is_file())
    for rel in ours:
        assert (tmp_path / "data" / rel).read_bytes() == (ROOT / rel).read_bytes(), rel
    assert sum((ROOT / rel).stat().st_size for rel in ours) < 64_000  # tens of KB


def test_the_scene_dataset_config_an_episode_names_gives_the_up_axis(tmp_path):
    from armp_nav.datasets.pointnav import DatasetWarning

    root = tmp_path / "data"
    shutil.copytree(ROOT, root)
    (root / "scene_datasets" / "fixture" / "room_zup.stage_config.json").unlink()
    content = root / "datasets/pointnav/fixture/v1/train/content/room_zup.json.gz"
    doc = json.loads(gzip.decompress(content.read_bytes()))
    for d in doc["episodes"]:  # HM3D-style: the episodes name their scene dataset config
        d["scene_dataset_config"] = "./data/scene_datasets/fixture.scene_dataset_config.json"
    content.write_bytes(gzip.compress(json.dumps(doc).encode()))
    top = root / "datasets/pointnav/fixture/v1/train/train.json.gz"
    ds = PointNavDataset.from_habitat(top, scenes_dir=root / "scene_datasets")
    sid = str(root / "scene_datasets" / "fixture" / "room_zup.glb")
    with pytest.warns(DatasetWarning, match="fixture.scene_dataset_config.json"):
        assert ds.scene_up_axis(sid) is None  # named but nowhere: said, then the option
    (root / "scene_datasets" / "fixture.scene_dataset_config.json").write_text(json.dumps(
        {"stages": {"default_attributes": {"up": [0, 0, 1], "front": [0, 1, 0]}}}))
    ds = PointNavDataset.from_habitat(top, scenes_dir=root / "scene_datasets")
    assert ds.scene_up_axis(sid) == "z"
    ds.validate_scene(sid, navmesh.bake(scenes.load(sid, up_axis="z"), navmesh.NavMeshSettings()))


# ---------------------------------------------------------------------------------- validation errors
def _with_episode(tmp_path, d):
    root = tmp_path / "data"
    shutil.copytree(ROOT, root)
    top = root / "datasets/pointnav/fixture/v1/val/val.json.gz"
    doc = json.loads(gzip.decompress(top.read_bytes()))
    doc["episodes"].append(d)
    top.write_bytes(gzip.compress(json.dumps(doc).encode()))
    return PointNavDataset.from_habitat(top, scenes_dir=root / "scene_datasets"), top, root


def _raw(start, goal, scene="data/scene_datasets/fixture/room_zup.glb", eid="bad7"):
    return {"episode_id": eid, "scene_id": scene, "start_position": start, "start_rotation": [0, 0, 0, 1],
            "info": {"geodesic_distance": 1.0}, "goals": [{"position": goal, "radius": 0.2}]}


def test_an_episode_on_another_island_than_its_goal_is_an_error(tmp_path, navmeshes):
    # Habitat's frame: room A is x in [0, 4], room B x in [5, 9]; our y = -z_h in [0, 3.5]
    ds, top, root = _with_episode(tmp_path, _raw([2.0, 0.0, -1.7], [7.0, 0.0, -0.6]))
    sid = str(root / "scene_datasets" / "fixture" / "room_zup.glb")
    with pytest.raises(DatasetError, match=r"val.json.gz.*\['bad7'\].*different islands"):
        ds.validate_scene(sid, navmeshes[ZUP])


def test_an_episode_off_the_navmesh_is_an_error_never_moved(tmp_path, navmeshes):
    ds, top, root = _with_episode(tmp_path, _raw([2.0, 0.0, 1.7], [2.0, 0.0, -1.7]))  # z_h = +1.7: outside
    sid = str(root / "scene_datasets" / "fixture" / "room_zup.glb")
    with pytest.raises(DatasetError, match=r"val.json.gz.*starts of episodes \['bad7'\].*off the navmesh"):
        ds.validate_scene(sid, navmeshes[ZUP])
    assert ds.episodes_for(sid)[-1].start_position == (2.0, -1.7, 0.0)  # as the file said


def test_missing_scene_files_and_bad_files_are_typed_errors(tmp_path):
    with pytest.raises(DatasetError, match=r"room_nope.glb.*\['bad7'\].*does not exist.*scenes_dir"):
        _with_episode(tmp_path, _raw([0, 0, 0], [1, 0, 0], scene="fixture/room_nope.glb"))
    with pytest.raises(DatasetError, match="does not exist"):
        PointNavDataset.from_habitat(tmp_path / "none.json.gz")
    with pytest.raises(DatasetError, match=r"'\{split\}'.*split="):
        PointNavDataset.from_habitat(DATA_PATH, scenes_dir=SCENES_DIR)
    with pytest.raises(DatasetError, match="scenes_dir"):
        PointNavDataset.from_habitat(DATA_PATH, scenes_dir=tmp_path / "nowhere", split="val")
    with pytest.raises(DatasetError, match=r"no content file for scene\(s\) \['room_x'\]"):
        PointNavDataset.from_habitat(DATA_PATH, scenes_dir=SCENES_DIR, split="train", content_scenes=["room_x"])
    root = tmp_path / "copy"
    shutil.copytree(ROOT, root)
    content = root / "datasets/pointnav/fixture/v1/train/content/room_zup.json.gz"
    content.write_bytes(content.read_bytes()[:40])  # truncated gzip
    with pytest.raises(EpisodeFileError, match="room_zup.json.gz"):
        PointNavDataset.from_habitat(root / "datasets/pointnav/fixture/v1/train/train.json.gz",
                                     scenes_dir=root / "scene_datasets")
    content.write_bytes(gzip.compress(json.dumps({"episodes": [{"episode_id": "e9", "scene_id": "x"}]}).encode()))
    with pytest.raises(EpisodeFileError, match=r"room_zup.json.gz.*'e9' is malformed"):
        PointNavDataset.from_habitat(root / "datasets/pointnav/fixture/v1/train/train.json.gz",
                                     scenes_dir=root / "scene_datasets")


# ---------------------------------------------------------------------------------- round trips
def test_fixture_files_rewrite_to_the_same_json(tmp_path):
    for f in sorted((ROOT / "datasets").rglob("*.json.gz")):
        original = gzip.decompress(f.read_bytes())
        again = gzip.decompress(ep.save(tmp_path / f.name, ep.read(f)).read_bytes()) if json.loads(original)["episodes"] \
            else original
        assert again == original, f


def test_project_written_episodes_round_trip_bit_for_bit(tmp_path, navmeshes):
    rng = np.random.default_rng(5)
    eps = ep.generate(navmeshes[YUP], 5, rng, "fixture/room_yup.glb")
    scene_dir = tmp_path / "scene_datasets"
    shutil.copytree(SCENES_DIR, scene_dir)
    first = ep.save(tmp_path / "v1" / "val" / "val.json.gz", eps)
    ds = PointNavDataset.from_habitat(tmp_path / "v1" / "{split}" / "{split}.json.gz", scenes_dir=scene_dir,
                                      split="val")
    for a, b in zip(eps, ds.episodes):
        assert a.start_position == b.start_position and a.goal == b.goal  # exact: a signed permutation
        assert abs(a.start_yaw - b.start_yaw) < 1e-15
        assert (a.episode_id, a.geodesic_distance, a.euclidean_distance, a.split) == \
            (b.episode_id, b.geodesic_distance, b.euclidean_distance, b.split)
        assert b.scene_id == str(scene_dir / "fixture" / "room_yup.glb")
    assert ds.save(tmp_path / "again.json.gz").read_bytes() == first.read_bytes()
    ds.validate_scene(ds.scene_ids[0], navmeshes[YUP])


# ---------------------------------------------------------------------------------- the iterator
class _E:
    def __init__(self, scene_id, episode_id):
        self.scene_id, self.episode_id = scene_id, episode_id

    def __repr__(self):
        return f"{self.scene_id}{self.episode_id}"


def _eps(counts):
    return [_E(s, str(i)) for s, n in counts.items() for i in range(n)]


def test_hand_derived_sequence_with_a_scene_cap():
    # habitat-lab's rules by hand: A1 A2 | cap 2 -> the rest of A goes last | B1 B2 | A3 | cycle ...
    eps = [_E("A", "1"), _E("A", "2"), _E("A", "3"), _E("B", "1"), _E("B", "2")]
    it = EpisodeIterator(eps, shuffle=False, max_scene_repeat_episodes=2)
    got = [repr(next(it)) for _ in range(12)]
    assert got == ["A1", "A2", "B1", "B2", "A3", "A1", "B1", "B2", "A2", "A3", "A1", "B1"]


@pytest.mark.parametrize("kw", [
    dict(shuffle=True, group_by_scene=True),
    dict(shuffle=True, group_by_scene=False),
    dict(shuffle=False, group_by_scene=True),
    dict(shuffle=True, group_by_scene=True, max_scene_repeat_episodes=3),
    dict(shuffle=True, group_by_scene=False, max_scene_repeat_episodes=1),
    dict(shuffle=True, group_by_scene=True, max_scene_repeat_steps=7, step_repetition_range=0.3),
    dict(shuffle=True, num_episode_sample=9, max_scene_repeat_episodes=2),
    dict(shuffle=True, cycle=False),
])
@pytest.mark.parametrize("seed", [1, 2])
def test_iterator_matches_habitat_labs_draw_for_draw(kw, seed):
    eps = _eps({"s0": 5, "s1": 3, "s2": 6, "s3": 1})
    ours = EpisodeIterator(list(eps), seed=np.random.default_rng(seed), **kw)
    oracle.use_generator(np.random.default_rng(seed))
    ref = oracle.EpisodeIterator(list(eps), seed=None, **kw)
    steps = np.random.default_rng(seed + 100).integers(0, 4, 60)
    for k in range(60):
        try:
            a = next(ours)
        except StopIteration:
            with pytest.raises(StopIteration):
                next(ref)
            break
        assert a is next(ref), k
        for _ in range(int(steps[k])):
            ours.step_taken()
            ref.step_taken()


def test_iterator_properties_grouping_cap_seed():
    eps = _eps({"a": 4, "b": 4, "c": 4})
    one = [repr(e) for e in EpisodeIterator(eps, shuffle=True, seed=3, cycle=False)]
    assert one == [repr(e) for e in EpisodeIterator(eps, shuffle=True, seed=3, cycle=False)]
    assert one != [repr(e) for e in EpisodeIterator(eps, shuffle=True, seed=4, cycle=False)]
    assert sorted(one) == sorted(repr(e) for e in eps)  # each once per cycle
    assert len([k for k, _ in groupby(one, key=lambda r: r[0])]) == 3  # grouped: one run per scene
    it = EpisodeIterator(eps, shuffle=True, seed=5, max_scene_repeat_episodes=2)
    seq = [next(it).scene_id for _ in range(60)]
    runs = [len(list(g)) for _, g in groupby(seq)]
    # habitat-lab's cap is per pass: where a cycle restarts on the scene just played, one more
    # episode of it can follow (habitat-lab's own iterator does the same, draw for draw)
    assert max(runs) <= 3 and runs.count(2) > runs.count(3)
    oracle.use_generator(np.random.default_rng(5))
    ref = oracle.EpisodeIterator(list(eps), shuffle=True, max_scene_repeat_episodes=2)
    assert [next(ref).scene_id for _ in range(60)] == seq
    with pytest.raises(InvalidConfigError, match="seed="):
        EpisodeIterator(eps, shuffle=True)
    ds = _dataset("train")
    order = [e.episode_id for e in ds.episodes]
    it = ds.get_episode_iterator(seed=0, max_scene_repeat_episodes=3)
    seen = [next(it) for _ in range(8)]
    assert sorted(e.scene_id for e in seen[:3]) == [seen[0].scene_id] * 3 and seen[3].scene_id != seen[0].scene_id
    assert [e.episode_id for e in ds.episodes] == order  # the dataset's list is not reordered


# ---------------------------------------------------------------------------------- files, converter, config
def test_shipped_sets_are_in_habitats_frame():
    for f in sorted(Path(scenes.SCENES_DIR, "episodes").glob("*/*.json.gz")):
        raw = json.loads(gzip.decompress(f.read_bytes()))["episodes"]
        for d, e in zip(raw, ep.read(f)):
            assert set(d) <= set(ep.HABITAT_EPISODE_KEYS)  # habitat-lab's NavigationEpisode(**d) accepts them
            assert d["start_rotation"][0] == 0.0 and d["start_rotation"][2] == 0.0
            assert d["goals"][0]["radius"] == 0.2
            assert d["start_position"][1] == e.start_position[2]  # Habitat's y is the height


def _old_dialect_file(tmp_path):
    d = {"episode_id": "0", "scene_id": "apartment", "start_position": [6.60083, 7.79066, 0.0],
         "start_rotation": [0.0, 0.0, 0.9626729, 0.2706676], "goals": [{"position": [12.56349, 10.10205, 0.0],
                                                                       "radius": None}],
         "info": {"geodesic_distance": 7.51751, "euclidean_distance": 6.39499, "split": "same_floor"},
         "shortest_paths": None, "start_room": None}
    p = tmp_path / "old.json.gz"
    p.write_bytes(gzip.compress(json.dumps({"episodes": [d]}).encode()))
    return p


def test_an_old_z_up_file_is_refused_naming_the_converter_which_converts_it(tmp_path, capsys):
    old = _old_dialect_file(tmp_path)
    with pytest.raises(EpisodeFileError, match=r"old.json.gz.*old z-up dialect.*armp-nav episodes convert"):
        ep.read(old)
    with pytest.raises(EpisodeFileError, match="episodes convert"):
        PointNavDataset.from_habitat(old)
    new = tmp_path / "new.json.gz"
    assert main(["episodes", "convert", str(old), str(new), "--from", "zup"]) == 0
    (e,) = ep.read(new)
    assert e.start_position == (6.60083, 7.79066, 0.0) and e.goal == (12.56349, 10.10205, 0.0)
    assert e.start_yaw == pytest.approx(2 * np.arctan2(0.9626729, 0.2706676), abs=1e-15)
    raw = json.loads(gzip.decompress(new.read_bytes()))["episodes"][0]
    assert raw["start_position"] == [6.60083, 0.0, -7.79066] and raw["goals"][0]["radius"] == 0.2
    assert main(["episodes", "convert", str(tmp_path / "missing.json.gz"), str(new), "--from", "zup"]) == 2
    assert main(["episodes", "convert", str(new), str(tmp_path / "x.json.gz"), "--from", "zup"]) == 1  # not z-up


def test_env_config_dataset_fields():
    cfg = EnvConfig(dataset=str(DATA_PATH), scenes_dir=SCENES_DIR, split="val", scene_up_axis="auto")
    assert cfg.scenes_dir == str(SCENES_DIR) and cfg.split == "val" and cfg.scene_up_axis == "auto"
    assert EnvConfig().dataset is None and EnvConfig().scene_up_axis is None
    assert dataclasses.replace(EnvConfig(), scene_up_axis="z").scene_up_axis == "z"
    for kw, match in [(dict(scene_up_axis="up"), "scene_up_axis"), (dict(scenes_dir="x"), "without dataset"),
                      (dict(dataset="d", episodes="e"), "not both"), (dict(dataset="d", split="a/b"), "split"),
                      (dict(dataset=3), "dataset must be a path"), (dict(split="val"), "split")]:
        with pytest.raises(InvalidConfigError, match=match):
            EnvConfig(**kw)
