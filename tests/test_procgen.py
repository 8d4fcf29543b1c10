"""The house generator (armp_nav.scenes.procgen): ground truth against the mesh (ray casts) and
the navmesh, parameter ranges over many seeds, typed errors, same seed same bytes, resuming."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh

from armp_nav.scenes import procgen
from armp_nav.scenes.procgen import files, layout, stairs
from armp_nav.scenes.procgen.assemble import COLORS, FURNITURE_COLORS, build_scene, slab_rects
from armp_nav.scenes.procgen.params import HouseParams, HouseParamsError, HouseRejectedError

SMALL = HouseParams(floors=(2, 2), house_length=(10.0, 10.0), episodes=6, furniture_per_room=(1, 2))


def _geometry(seed: int, p: HouseParams = HouseParams(), objects: bool = False):
    """Plan, scene and features (and the objects) of attempt 0 of house ``seed``, no bake
    (what generate draws first)."""
    rng = np.random.default_rng([seed, 0])
    n = int(rng.integers(p.floors[0], p.floors[1] + 1))
    plan = layout.make_plan(rng, p, n)
    scene, b, feats = build_scene(plan, "h")
    return (plan, scene, feats, b.objects) if objects else (plan, scene, feats)


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("houses")
    house = procgen.generate(3, SMALL, cache_dir=False)
    files.write_house(house, out)
    return house, out


def _mesh(scene: trimesh.Scene) -> trimesh.Trimesh:
    return trimesh.util.concatenate([g.copy().apply_transform(scene.graph[n][0])
                                     for n in scene.graph.nodes_geometry for g in [scene.geometry[scene.graph[n][1]]]])


def _first_hit(mesh: trimesh.Trimesh, origins, dirs) -> np.ndarray:
    """(n,) distance along each unit ray to its nearest hit (inf for none), numpy intersector."""
    from trimesh.ray.ray_triangle import RayMeshIntersector

    origins, dirs = np.asarray(origins, float), np.asarray(dirs, float)
    loc, idx, _ = RayMeshIntersector(mesh).intersects_location(origins, dirs, multiple_hits=True)
    out = np.full(len(origins), np.inf)
    for p, i in zip(loc, idx):
        d = float(np.dot(p - origins[i], dirs[i]))
        if d > 1e-9:
            out[i] = min(out[i], d)
    return out


# --------------------------------------------------------------------------- typed errors


@pytest.mark.parametrize("kw, match", [
    ({"riser": (0.12, 0.25)}, r"riser.*outside the allowed range \[0.1, 0.22\] m.*climb"),
    ({"floors": (0, 2)}, r"floors.*\[1, 3\]"),
    ({"floors": (2, 1)}, r"floors.*low is above high"),
    ({"furniture_per_room": (-1, 2)}, r"furniture_per_room.*\[0, 6\]"),
    ({"stair_width": (0.5, 1.0)}, r"stair_width.*\[0.9, 1.4\] m"),
    ({"door_width": (0.8, 1.5)}, r"door_width.*\[0.8, 1.2\] m"),
    ({"tread": (0.2, 0.3)}, r"tread"),
    ({"obstacle_height": (0.1, 0.2)}, r"obstacle_height.*\[0.15, 0.25\]"),
    ({"riser": 0.15}, r"riser must be a \(low, high\) pair"),
    ({"riser": (0.12, float("nan"))}, r"riser must be a finite number"),
    ({"stair_kinds": ("spiral",)}, r"stair_kinds.*straight"),
    ({"ramp_probability": 1.5}, r"ramp_probability.*\[0, 1\]"),
    ({"episodes": -1}, r"episodes must be an int >= 0"),
    ({"max_attempts": 0}, r"max_attempts must be an int >= 1"),
])
def test_bad_params_are_typed_errors(kw, match):
    with pytest.raises(HouseParamsError, match=match):
        HouseParams(**kw)


def test_bad_seed_and_cli_errors(tmp_path):
    from armp_nav.cli import main

    from armp_nav.errors import InvalidConfigError

    with pytest.raises(InvalidConfigError, match="seed must be an int >= 0"):
        procgen.generate(-1)
    with pytest.raises(InvalidConfigError, match="seed must be an int >= 0"):
        files.generate_many([0, 1.5], tmp_path / "x", progress=False)
    assert main(["scenes", "generate", "--count", "-1", "--out", str(tmp_path)]) == 2
    assert main(["scenes", "generate", "--count", "1", "--floors", "0-2", "--out", str(tmp_path)]) == 2
    assert main(["scenes", "generate", "--count", "1", "--floors", "x", "--out", str(tmp_path)]) == 2
    assert not any(tmp_path.iterdir())


def test_params_round_trip():
    p = HouseParams(floors=(2, 3), stair_kinds=("U",))
    assert HouseParams.from_dict(json.loads(json.dumps(p.to_dict()))) == p
    with pytest.raises(HouseParamsError, match="unknown field"):
        HouseParams.from_dict({"flors": [1, 2]})


# --------------------------------------------------------------------------- ranges over many seeds (no bake)


def test_parameter_ranges_over_many_seeds():
    p = HouseParams()
    kinds, wells, n_ramps, n_obst, floors = set(), set(), 0, 0, set()
    for seed in range(30):
        plan, _, f = _geometry(seed, p)
        floors.add(len(plan.storeys))
        assert p.floors[0] <= len(plan.storeys) <= p.floors[1]
        assert len(f["stairs"]) == len(plan.storeys) - 1
        for s in f["stairs"]:
            kinds.add(s["kind"])
            wells.add(s["stairwell"])
            assert p.riser[0] <= s["riser"] <= p.riser[1] <= procgen.ROBOT_MAX_CLIMB
            assert p.tread[0] <= s["tread"] <= p.tread[1]
            assert p.stair_width[0] <= s["width"] <= p.stair_width[1]
            assert math.isclose(s["top_z"] - s["bottom_z"], s["risers"] * s["riser"], abs_tol=1e-6)
            zs = [t["z"] for t in sorted(s["treads"], key=lambda t: t["index"])]
            assert np.allclose(np.diff([s["bottom_z"]] + zs), s["riser"], atol=1e-6)  # every riser the same
            for fl in s["flights"]:  # every non-landing tread: tread deep along the flight, width across
                d = np.abs(fl["direction"])
                for t in (t for t in s["treads"] if t["index"] in fl["treads"]):
                    r = t["rect"]
                    ext = np.array([r[2] - r[0], r[3] - r[1]])
                    assert math.isclose(ext @ d, s["tread"], abs_tol=1e-5)
                    assert math.isclose(ext @ d[::-1], s["width"], abs_tol=1e-5)
            assert len(s["landings"]) == {"straight": 0, "L": 1, "U": 1}[s["kind"]]
        for d in f["doorways"]:
            assert p.door_width[0] - 1e-9 <= d["width"] <= p.door_width[1] + 1e-9
        for o in f["obstacles"]:
            n_obst += 1
            assert p.obstacle_height[0] <= o["height"] <= p.obstacle_height[1]
            assert p.obstacle_depth[0] <= o["depth"] <= p.obstacle_depth[1]
            assert o["y"] == f["corridor"]["y"]  # wall to wall
        for r in f["ramps"]:
            n_ramps += 1
            assert p.ramp_angle[0] <= r["angle_deg"] <= p.ramp_angle[1]
            assert p.ramp_rise[0] <= r["rise"] <= p.ramp_rise[1]
            assert math.isclose(r["rise"] / r["run"], math.tan(math.radians(r["angle_deg"])), rel_tol=1e-4)
        assert p.corridor_width[0] <= f["corridor"]["width"] <= p.corridor_width[1] + 1e-9
        for room in f["rooms"]:
            if room["slot"] == "room":  # the plain rooms' places (not those sized for a stair or ramp)
                w = room["xmax"] - room["xmin"]
                assert p.room_width[0] - 1e-6 <= w <= p.room_width[1] + 1e-6
    assert kinds == {"straight", "L", "U"} and wells == {"open", "walled"}
    assert floors == {1, 2, 3} and n_ramps > 0 and n_obst > 0


def test_stair_kinds_each_alone():
    for kind in procgen.STAIR_KINDS:
        _, _, f = _geometry(1, HouseParams(floors=(3, 3), stair_kinds=(kind,)))
        assert [s["kind"] for s in f["stairs"]] == [kind, kind]


def test_colours_per_surface_type_are_far_apart():
    cols = {k: np.array(v[:3], float) for k, v in COLORS.items()}
    named = list(cols.values()) + [np.array(c[:3], float) for c in FURNITURE_COLORS]
    for i in range(len(named)):
        for j in range(i + 1, len(named)):
            assert np.linalg.norm(named[i] - named[j]) > 40
    _, scene, _ = _geometry(5)
    for name, g in scene.geometry.items():  # every face of a stair / wall / furniture piece in its kind's colour
        fc = np.asarray(g.visual.face_colors)[:, :3]
        if "_step_" in name:
            assert (fc == COLORS["stairs"][:3]).all()
        elif "_wall_" in name and name.startswith("f"):
            assert (fc == COLORS["wall"][:3]).all()


def test_slab_rects_cover_outer_minus_holes():
    outer, holes = (0.0, 0.0, 10.0, 6.0), [(1.0, 1.0, 3.0, 4.0), (2.5, 3.0, 5.0, 6.0)]
    rects = slab_rects(outer, holes)
    rng = np.random.default_rng(0)
    pts = rng.uniform([0, 0], [10, 6], size=(4000, 2))
    in_hole = np.zeros(len(pts), bool)
    for h in holes:
        in_hole |= (pts[:, 0] > h[0]) & (pts[:, 0] < h[2]) & (pts[:, 1] > h[1]) & (pts[:, 1] < h[3])
    cover = np.zeros(len(pts), int)
    for r in rects:
        cover += (pts[:, 0] > r[0]) & (pts[:, 0] < r[2]) & (pts[:, 1] > r[1]) & (pts[:, 1] < r[3])
    assert (cover[~in_hole] == 1).all() and (cover[in_hole] == 0).all()
    assert math.isclose(sum((r[2] - r[0]) * (r[3] - r[1]) for r in rects), 60 - 6 - 7.5 + 0.5, abs_tol=1e-9)


# --------------------------------------------------------------------------- ground truth vs the mesh


@pytest.mark.parametrize("seed", [0, 3])
def test_treads_doorways_and_widths_by_ray_casts(seed):
    _, scene, f, objects = _geometry(seed, HouseParams(floors=(3, 3)) if seed == 0 else SMALL, objects=True)
    mesh = _mesh(scene)
    # treads: a ray down from 0.3 m above each tread's centre lands on the sidecar's height
    treads = [t for s in f["stairs"] for t in s["treads"]]
    o = np.array([[t["center"][0], t["center"][1], t["z"] + 0.3] for t in treads])
    d = _first_hit(mesh, o, np.tile([0, 0, -1.0], (len(o), 1)))
    assert np.allclose(o[:, 2] - d, [t["z"] for t in treads], atol=1e-6)
    # stair width: from a tread's centre 0.3 m up, across the flight both ways, to the wall / railing
    for s in f["stairs"]:
        for fl in s["flights"]:
            across = np.array([fl["direction"][1], -fl["direction"][0], 0.0])
            for t in (t for t in s["treads"] if t["index"] in fl["treads"][:-1]):
                c = np.array([t["center"][0], t["center"][1], t["z"] + 0.3])
                w = _first_hit(mesh, [c, c], [across, -across]).sum()
                assert math.isclose(w, s["width"], abs_tol=1e-6), (s["kind"], s["stairwell"], t["index"])
    # doorways: along the wall line from the doorway's centre, 0.5 m up, to both jambs
    for door in f["doorways"]:
        c = np.array(door["center"], float) + [0, 0, 0.5]
        along = np.array([1.0, 0, 0]) if door["wall"] == "y" else np.array([0, 1.0, 0])
        w = _first_hit(mesh, [c, c], [along, -along]).sum()
        assert math.isclose(w, door["width"], abs_tol=1e-6)
    # ceilings: straight up from 1.95 m over each room's centre (above any furniture) to the slab or roof
    storeys = f["storey_heights"]
    for room in (r for r in f["rooms"] if r["kind"] != "stair_hall"):
        c = np.array([(room["xmin"] + room["xmax"]) / 2, (room["ymin"] + room["ymax"]) / 2, room["height"] + 1.95])
        up = _first_hit(mesh, [c], [[0, 0, 1.0]])[0]
        assert math.isclose(c[2] + up, room["height"] + storeys[room["floor"]] - f["slab_thickness"], abs_tol=1e-6)
    # footprints: the polygon's area is the treads' (and a U's newel's) area
    for s in f["stairs"]:
        fp = np.array(s["footprint"])
        area = 0.5 * np.sum(fp[:, 0] * np.roll(fp[:, 1], -1) - np.roll(fp[:, 0], -1) * fp[:, 1])
        parts = sum((t["rect"][2] - t["rect"][0]) * (t["rect"][3] - t["rect"][1]) for t in s["treads"])
        if s["kind"] == "U":
            (lo, hi) = [o["bounds"] for o in objects if o["name"] == f"stair{s['index']}_newel"][0]
            parts += (hi[0] - lo[0]) * (hi[1] - lo[1])
        assert area > 0 and math.isclose(area, parts, rel_tol=1e-6)
    # obstacles: their top at the sidecar's height, the corridor's walls right at their ends
    for ob in f["obstacles"]:
        cx = (ob["x"][0] + ob["x"][1]) / 2
        top = ob["z"][1]
        c = np.array([cx, sum(ob["y"]) / 2, top + 0.3])
        assert math.isclose(c[2] - _first_hit(mesh, [c], [[0, 0, -1.0]])[0], top, abs_tol=1e-6)
        c = np.array([cx, sum(ob["y"]) / 2, top + 0.05])
        assert math.isclose(_first_hit(mesh, [c, c], [[0, 1.0, 0], [0, -1.0, 0]]).sum(), ob["width"], abs_tol=1e-6)


def test_glb_is_y_up_and_reloads_to_the_scene(written):
    from armp_nav.scenes import load

    house, out = written
    back = load(out / f"{house.name}.glb")  # glTF read y-up -> z-up
    assert np.allclose(back.bounds, house.scene.bounds, atol=1e-5)
    raw = trimesh.load(out / f"{house.name}.glb", force="scene")  # as stored: y is up
    assert np.allclose(raw.bounds[:, 1], house.scene.bounds[:, 2], atol=1e-5)


def test_navmesh_agrees_with_the_sidecar(written):
    house, _ = written
    nm, info = house.navmesh, house.info
    levels = nm.floor_heights(min_area=4.0)
    for fl in info["floors"]:
        assert np.min(np.abs(levels - fl["height"])) <= nm.settings.cell_height
    assert procgen.connectivity_problem(nm, info) is None
    for s in info["features"]["stairs"]:
        for t in s["treads"]:
            if not t["landing"]:
                h = nm.height_at(np.array(t["center"]) + [0, 0, 0.05])
                assert abs(h - t["z"]) <= nm.settings.cell_height + 1e-6
        path = nm.find_path(np.array(s["bottom"]), np.array(s["top"]))
        assert path.found and path.points[:, 2].max() >= s["top_z"] - 0.05
    for r in info["features"]["ramps"]:
        mid = (np.array(r["from"]) + np.array(r["to"])) / 2
        assert abs(nm.height_at(mid + [0, 0, 0.05]) - r["rise"] / 2) < 0.05


def test_episodes_reachable_and_stratified(written):
    from armp_nav.scenes.floors import floor_of
    from armp_nav.sim import episodes as ep

    house, out = written
    eps = ep.read(out / "episodes" / f"{house.name}.json.gz")
    assert len(eps) == SMALL.episodes
    heights = [f["height"] for f in house.info["floors"]]
    crossed = set()
    for e in eps:
        path = house.navmesh.find_path(np.array(e.start_position), np.array(e.goal))
        assert path.found and math.isclose(path.geodesic_distance, e.geodesic_distance, rel_tol=1e-4)
        c = abs(floor_of(e.goal[2], heights) - floor_of(e.start_position[2], heights))
        crossed.add(c)
        assert (e.split == "same_floor") == (c == 0)
    assert crossed == {0, 1}
    total = sum(s["episodes"] for s in house.info["episodes"])
    assert total == len(eps)


# --------------------------------------------------------------------------- files


def test_same_seed_same_bytes_and_resume(written, tmp_path):
    house, out = written
    again, cache = tmp_path / "again", tmp_path / "cache"
    res = files.generate_many([3], again, SMALL, progress=False, cache_dir=cache)  # baked into the cache
    assert [r["name"] for r in res["written"]] == [house.name]
    for key, p in files.paths(out, house.name).items():
        assert p.read_bytes() == files.paths(again, house.name)[key].read_bytes(), key
    assert files.is_complete(again, house.name)
    assert any(q.is_file() for q in cache.rglob("*"))
    third = tmp_path / "third"  # the same house again: the navmesh from the cache, the same bytes
    files.generate_many([3], third, SMALL, progress=False, cache_dir=cache)
    for key, p in files.paths(out, house.name).items():
        assert p.read_bytes() == files.paths(third, house.name)[key].read_bytes(), key
    res = files.generate_many([3], again, SMALL, progress=False, cache_dir=cache)
    assert res["skipped"] == [house.name] and not res["written"]
    nm_path = files.paths(again, house.name)["navmesh"]
    nm_path.write_bytes(nm_path.read_bytes()[:-10])  # a damaged file: the house is incomplete again
    assert not files.is_complete(again, house.name)


def test_cli_generate_and_resume(tmp_path, capsys):
    from armp_nav.cli import main

    argv = ["scenes", "generate", "--count", "1", "--seed", "7", "--floors", "1", "--episodes", "2", "--out",
            str(tmp_path / "out"), "--cache-dir", "off", "-q"]
    assert main(argv) == 0
    assert "house_000007: written (1 floor(s)" in capsys.readouterr().out
    assert files.is_complete(tmp_path / "out", "house_000007")
    assert main(argv) == 0
    assert "0 written, 1 already complete" in capsys.readouterr().out


def test_disconnected_floors_are_caught_and_rejected(written, monkeypatch, tmp_path):
    import navmesh

    house, _ = written
    # remove every stair step from the scene: the floors fall apart on the navmesh
    sc = house.scene.copy()
    for n in [n for n in sc.graph.nodes_geometry if "_step_" in n]:
        sc.delete_geometry(sc.graph[n][1])
    nm = navmesh.bake(sc, SMALL.navmesh_settings())
    why = procgen.connectivity_problem(nm, house.info)
    assert why is not None and ("not connected" in why or "off the main island" in why)
    # a house every attempt of which fails is rejected with each reason, and nothing is written
    from armp_nav.scenes.procgen import house as house_mod

    monkeypatch.setattr(house_mod, "connectivity_problem", lambda nm, info: "floors apart (test)")
    with pytest.raises(HouseRejectedError) as exc:
        procgen.generate(4, HouseParams(floors=(1, 1), max_attempts=2, episodes=0), cache_dir=False)
    assert len(exc.value.reasons) == 2 and "floors apart (test)" in str(exc.value)
    res = files.generate_many([4], tmp_path, HouseParams(floors=(1, 1), max_attempts=1, episodes=0), progress=False,
                              cache_dir=False)
    assert [r["name"] for r in res["rejected"]] == ["house_000004"] and not list(tmp_path.glob("*.json"))


def test_stair_designs_fit_their_rooms():
    """Every design's pieces stay inside its room (0 <= u <= Wu, 0 <= v <= D) and its doorway
    intervals are wide enough for the widest doorway."""
    for kind in procgen.STAIR_KINDS:
        for well in ("open", "walled"):
            for n, r in ((12, 0.21), (23, 0.12), (15, 0.17)):
                w, t = 1.4, 0.32
                D = stairs.min_depth(kind, w, t, well)
                d = stairs.design(kind, well, n, r, t, w, D, n * r, 0.12)
                for _, _, lo, hi in d.pieces:
                    assert lo[0] >= -1e-9 and hi[0] <= d.width_u + 1e-9 and lo[1] >= -1e-9 and hi[1] <= D + 1e-9
                for lo, hi in (d.lower_door, d.upper_door):
                    assert hi - lo >= 1.2 - 1e-9
                assert sorted(t_["index"] for t_ in d.treads) == list(range(1, n + 1))


@pytest.mark.slow
def test_many_houses_join_their_floors_and_fill_their_episodes(tmp_path):
    """Twelve default houses (1-3 floors, every stair kind): each written, on its first or a later
    attempt, with every floor joined, every stratum summary adding up and the files complete."""
    res = files.generate_many(range(100, 112), tmp_path, HouseParams(episodes=10), progress=False, cache_dir=False)
    assert not res["rejected"] and len(res["written"]) == 12
    kinds = set()
    for r in res["written"]:
        info = json.loads(files.paths(tmp_path, r["name"])["json"].read_text())
        kinds |= {s["kind"] for s in info["features"]["stairs"]}
        assert sum(s["episodes"] for s in info["episodes"]) == r["episodes"] == 10
        assert files.is_complete(tmp_path, r["name"])
    assert kinds == set(procgen.STAIR_KINDS)
