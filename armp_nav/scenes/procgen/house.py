"""One generated house: plan -> scene -> navmesh -> checks -> PointNav episodes.

:func:`generate` draws house ``seed`` (attempt ``a`` uses ``numpy.random.default_rng([seed, a])``);
an attempt whose navmesh leaves a floor or a room unreachable from the others is thrown away
and the next sub-seed tried; after ``max_attempts`` the house is rejected
(:class:`HouseRejectedError` with every attempt's reason), never returned.
"""

from __future__ import annotations

import json
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from armp_nav.errors import InvalidConfigError
from armp_nav.scenes.builders import _r
from armp_nav.scenes.procgen.assemble import build_scene
from armp_nav.scenes.procgen.episodes import make_episodes
from armp_nav.scenes.procgen.layout import make_plan
from armp_nav.scenes.procgen.params import GENERATOR_VERSION, HouseParams, HouseRejectedError

#: a navmesh cell this close (m) to a floor's height is on that floor
FLOOR_TOLERANCE = 0.03
FORMAT_VERSION = 1


def house_name(seed: int) -> str:
    return f"house_{int(seed):06d}"


@dataclass
class House:
    """A generated house (z-up, in memory): ``scene``, its sidecar ``info``, its baked ``navmesh``
    and its PointNav ``episodes``."""

    name: str
    seed: int
    attempt: int
    scene: trimesh.Scene
    info: dict
    navmesh: object
    episodes: list
    timings: dict  # seconds per stage of the accepted attempt (not in any file)
    glb: bytes = b""  # the .glb file's bytes (y-up), what the navmesh was baked from


def glb_bytes(scene: trimesh.Scene) -> bytes:
    """The scene as ``.glb`` bytes, y-up as glTF requires (:func:`armp_nav.scenes.catalog.to_y_up`,
    the project's one z-up -> y-up conversion)."""
    from armp_nav.scenes.catalog import to_y_up

    return to_y_up(scene).export(file_type="glb")


def bake_glb(glb: bytes, name: str, settings, cache_dir=None):
    """The navmesh of the ``.glb`` bytes through :func:`armp_nav.scenes.load_navmesh` and its
    navmesh cache (keyed by the file's bytes: regenerating a house skips the bake);
    ``cache_dir`` as there (None: the user cache, False: off)."""
    from armp_nav.scenes.loading import load_navmesh

    with tempfile.TemporaryDirectory(prefix="armp_nav_house_") as tmp:
        path = Path(tmp) / f"{name}.glb"
        path.write_bytes(glb)
        nm, _ = load_navmesh(path, settings=settings, cache_dir=cache_dir)
    return nm


def connectivity_problem(nm, info: dict) -> str | None:
    """Why the house's navmesh fails to join its floors and rooms, or None when it does.

    Every floor's largest island (by cells at the floor's height) must be one island, every
    room must have navigable cells on it, every stair's bottom and top points must lie on it,
    and ``find_path`` must reach each stair's top from the ground floor's start."""
    c = nm.cell_centers()
    isl = nm.cell_islands()
    feats = info["features"]
    main = []
    for k, f in enumerate(info["floors"]):
        on = np.abs(c[:, 2] - f["height"]) < FLOOR_TOLERANCE
        if not on.any():
            return f"floor {k} ({f['name']}, z = {f['height']}) has no navigable cell"
        vals, counts = np.unique(isl[on], return_counts=True)
        main.append(int(vals[np.argmax(counts)]))
    if len(set(main)) > 1:
        bad = [k for k, m in enumerate(main) if m != main[0]]
        return f"floor(s) {bad} are not connected to floor 0 through the stairs (main islands {main})"
    island = main[0]
    for room in feats["rooms"]:
        inside = ((c[:, 0] > room["xmin"]) & (c[:, 0] < room["xmax"]) & (c[:, 1] > room["ymin"])
                  & (c[:, 1] < room["ymax"]) & (np.abs(c[:, 2] - room["height"]) < FLOOR_TOLERANCE + 0.6))
        if not np.any(isl[inside] == island):
            return f"room {room['name']} has no navigable cell connected to the rest of the house"
    start = np.asarray(info["start"]["position"], float)
    for s in feats["stairs"]:
        for end in ("bottom", "top"):
            p = np.asarray(s[end], float)
            if int(nm.get_island(p)) != island:
                return f"stair {s['index']} ({s['kind']}): its {end} point {s[end]} is off the main island"
        if not np.isfinite(nm.geodesic_distance(start, np.asarray(s["top"], float))):
            return f"stair {s['index']} ({s['kind']}): find_path finds no way from the start to its top"
    return None


def check_seed(seed) -> int:
    """``seed`` as an int, or :class:`~armp_nav.errors.InvalidConfigError` unless it is an int >= 0."""
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidConfigError(f"house seed must be an int >= 0, got {seed!r}")
    return int(seed)


def _start(info: dict, floor: int) -> list[float]:
    """A point on the corridor's centre line of ``floor``, clear of the obstacles."""
    feats = info["features"]
    y = sum(feats["corridor"]["y"]) / 2
    z = info["floors"][floor]["height"]
    bad = [o["x"] for o in feats["obstacles"] if o["floor"] == floor]
    for x in np.arange(0.8, feats["interior"]["xmax"], 0.25):
        if all(x < a - 0.6 or x > b + 0.6 for a, b in bad):
            return [_r(x), _r(y), z]
    return [0.8, _r(y), z]


def generate(seed: int, params: HouseParams | None = None, cache_dir=None) -> House:
    """House ``seed`` (module docstring), its navmesh baked from its ``.glb`` bytes through the
    navmesh cache (``cache_dir``: None the user cache, False off, or a folder).  Raises
    :class:`HouseRejectedError` after ``params.max_attempts`` failed attempts, and
    :class:`~armp_nav.errors.InvalidConfigError` for a seed that is not an int >= 0."""
    params = params or HouseParams()
    seed = check_seed(seed)
    name = house_name(seed)
    settings = params.navmesh_settings()
    reasons = []
    for attempt in range(params.max_attempts):
        t0 = time.perf_counter()
        rng = np.random.default_rng([seed, attempt])
        n_floors = int(rng.integers(params.floors[0], params.floors[1] + 1))
        plan = make_plan(rng, params, n_floors)
        scene, b, feats = build_scene(plan, name)
        info = _info(name, seed, attempt, params, plan, scene, b, feats, settings)
        glb = glb_bytes(scene)
        t1 = time.perf_counter()
        nm = bake_glb(glb, name, settings, cache_dir)
        t2 = time.perf_counter()
        why = connectivity_problem(nm, info)
        t3 = time.perf_counter()
        if why is not None:
            reasons.append(f"attempt {attempt}: {why}")
            continue
        eps, strata = make_episodes(nm, info, np.random.default_rng([seed, attempt, 1]), params.episodes,
                                    scene_id=f"{name}.glb")
        info["episodes"] = strata
        info["generator"]["failed_attempts"] = reasons  # why the earlier sub-seeds were thrown away
        t4 = time.perf_counter()
        timings = {"build": t1 - t0, "bake": t2 - t1, "check": t3 - t2, "episodes": t4 - t3}
        return House(name, seed, attempt, scene, info, nm, eps, timings, glb)
    raise HouseRejectedError(f"{name} rejected after {params.max_attempts} attempts: " + "; ".join(reasons), reasons)


def _info(name, seed, attempt, params, plan, scene, b, feats, settings) -> dict:
    from armp_nav import __version__

    lo, hi = scene.bounds
    n = len(plan.storeys)
    floors = [{"name": f"floor{k}", "height": h} for k, h in enumerate(plan.heights)]
    kinds = sorted({s["kind"] for s in feats["stairs"]})
    info = {
        "format_version": FORMAT_VERSION,
        "name": name,
        "description": (f"Generated house (seed {seed}): {n} floor(s), {len(feats['rooms'])} rooms, "
                        f"stairs {kinds or 'none'}, {len(feats['ramps'])} ramp(s), "
                        f"{len(feats['obstacles'])} corridor obstacle(s)."),
        "bounds": [[_r(v) for v in lo], [_r(v) for v in hi]],
        "floors": floors,
        "start": None,
        "goals": {},
        "objects": b.objects,
        "features": feats,
        "navmesh_settings": settings.to_dict(),
        "generator": {
            "command": f"armp-nav scenes generate --count 1 --seed {seed}",
            "generator_version": GENERATOR_VERSION,
            "armp_nav_version": __version__,
            "seed": seed,
            "attempt": attempt,
            "sub_seed": [seed, attempt],
            "params": params.to_dict(),
        },
    }
    info["start"] = {"position": _start(info, 0), "yaw": 0.0}
    info["goals"] = {f["name"]: _start(info, k) for k, f in enumerate(floors)}
    return json.loads(json.dumps(info))


__all__ = ["House", "check_seed", "generate", "glb_bytes", "bake_glb", "house_name", "connectivity_problem", "FORMAT_VERSION"]
