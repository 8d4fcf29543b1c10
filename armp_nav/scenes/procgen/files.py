"""Writing generated houses: one house's files (:func:`write_house`), whether they are complete
(:func:`is_complete`), and a resumable batch over seeds (:func:`generate_many`).

A house ``house_<seed>`` is four files in the output folder::

    house_000042.glb                 the mesh, y-up as glTF requires (converted once, by
                                     house.glb_bytes: armp_nav.scenes.catalog.to_y_up)
    house_000042.navmesh             its navmesh (navmesh.NavMesh.load), baked from those glb
                                     bytes through the navmesh cache (house.bake_glb)
    episodes/house_000042.json.gz    PointNav episodes (armp_nav.sim.episodes.save)
    house_000042.json                the sidecar: exact ground truth, generator version, seed,
                                     parameters, and the sha256 of the three files above

Every file is written atomically and the sidecar last, so a house is complete exactly when its
sidecar is readable and the three hashes match (an interrupted run leaves no house that
looks complete).  The same seed and parameters give the same bytes in every file (the
navmesh writer, navmesh.fileio, fixes its archive's member dates and order).
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from pathlib import Path
from typing import Iterable

from navmesh.fileio import atomic_path

from armp_nav.scenes.procgen.house import House, check_seed, generate, glb_bytes, house_name
from armp_nav.scenes.procgen.params import HouseParams, HouseRejectedError

def paths(out_dir: str | Path, name: str) -> dict[str, Path]:
    out = Path(out_dir)
    return {"glb": out / f"{name}.glb", "navmesh": out / f"{name}.navmesh",
            "episodes": out / "episodes" / f"{name}.json.gz", "json": out / f"{name}.json"}


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def write_house(house: House, out_dir: str | Path) -> dict[str, Path]:
    """Write the house's four files (module docstring); returns their paths."""
    from armp_nav.sim import episodes as ep

    p = paths(out_dir, house.name)
    p["episodes"].parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(p["glb"]) as tmp:
        tmp.write_bytes(house.glb or glb_bytes(house.scene))
    house.navmesh.save(p["navmesh"])  # atomic, and the same navmesh gives the same bytes (navmesh.fileio)
    ep.save(p["episodes"], house.episodes)
    info = dict(house.info)
    info["files"] = {k: {"path": str(p[k].relative_to(Path(out_dir))), "sha256": _sha256(p[k])}
                     for k in ("glb", "navmesh", "episodes")}
    with atomic_path(p["json"]) as tmp:
        tmp.write_text(json.dumps(info, indent=1) + "\n", encoding="utf-8")
    return p


def is_complete(out_dir: str | Path, name: str) -> bool:
    """Whether house ``name``'s sidecar is readable and names files that exist with its hashes."""
    p = paths(out_dir, name)
    try:
        info = json.loads(p["json"].read_text(encoding="utf-8"))
        files = info["files"]
        return all(_sha256(Path(out_dir) / files[k]["path"]) == files[k]["sha256"] for k in ("glb", "navmesh", "episodes"))
    except (OSError, ValueError, KeyError, TypeError):
        return False


def _one(seed: int, out_dir: str, params: HouseParams, cache_dir=None) -> dict:
    """Generate and write house ``seed``: a summary row (never raises for a rejected house)."""
    t0 = time.perf_counter()
    try:
        house = generate(seed, params, cache_dir)
    except HouseRejectedError as exc:
        return {"seed": seed, "name": house_name(seed), "status": "rejected", "reason": str(exc),
                "seconds": time.perf_counter() - t0}
    write_house(house, out_dir)
    feats = house.info["features"]
    return {"seed": seed, "name": house.name, "status": "written", "attempt": house.attempt,
            "floors": len(house.info["floors"]), "stairs": [s["kind"] for s in feats["stairs"]],
            "episodes": len(house.episodes), "seconds": time.perf_counter() - t0, "timings": house.timings}


def _ray_map(calls, address: str | None, workers: int):
    try:
        import ray
    except ImportError as exc:  # pragma: no cover - depends on the optional extra
        from armp_nav.errors import InvalidConfigError

        raise InvalidConfigError("executor 'ray' needs the ray extra: pip install 'armp_nav[ray]'") from exc
    started = False
    if not ray.is_initialized():
        kw = {"address": address} if address else {"num_cpus": workers, "include_dashboard": False}
        ray.init(runtime_env={"env_vars": {"OMP_NUM_THREADS": "1"}}, log_to_driver=False, **kw)
        started = True
    try:
        remote = ray.remote(num_cpus=1)(_one)
        pending = [remote.remote(*c) for c in calls]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            yield ray.get(ready[0])
    finally:
        if started:
            ray.shutdown()


def generate_many(seeds: Iterable[int], out_dir: str | Path, params: HouseParams | None = None, workers: int = 1,
                  executor: str = "process", address: str | None = None, progress: bool = True,
                  cache_dir=None) -> dict:
    """Generate and write house ``seed`` for each seed (skipping complete ones; navmeshes through the
    navmesh cache ``cache_dir``: None the user cache, False off, or a folder); returns the summary
    ``{"written": [rows], "skipped": [names], "rejected": [rows], "seconds": wall}``."""
    from armp_nav.interrupts import pool_map

    params = params or HouseParams()
    if executor not in ("process", "ray"):
        from armp_nav.errors import InvalidConfigError

        raise InvalidConfigError(f"executor must be 'process' or 'ray', got {executor!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        from armp_nav.errors import InvalidConfigError

        raise InvalidConfigError(f"workers must be an int >= 1, got {workers!r}")
    seeds = [check_seed(s) for s in seeds]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    skipped = [house_name(s) for s in seeds if is_complete(out, house_name(s))]
    todo = [s for s in seeds if house_name(s) not in set(skipped)]
    calls = [(s, str(out), params, cache_dir) for s in todo]
    t0 = time.perf_counter()
    from tqdm import tqdm

    bar = tqdm(total=len(seeds), initial=len(skipped), desc="houses", unit="house", disable=not progress,
               file=sys.stderr)
    rows = []
    try:
        if executor == "ray":
            it = _ray_map(calls, address, workers)
        elif workers == 1 or len(calls) <= 1:
            it = (_one(*c) for c in calls)
        else:
            it = (r for _, r in pool_map(_one, calls, workers))
        for row in it:
            rows.append(row)
            bar.update(1)
            bar.set_postfix_str(f"{row['name']} {row['status']} {row['seconds']:.1f}s")
    finally:
        bar.close()
    rows.sort(key=lambda r: r["seed"])
    return {"written": [r for r in rows if r["status"] == "written"], "skipped": skipped,
            "rejected": [r for r in rows if r["status"] == "rejected"], "seconds": time.perf_counter() - t0}


__all__ = ["paths", "write_house", "is_complete", "generate_many"]
