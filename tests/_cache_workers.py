"""Process workers of tests/test_navmesh_cache.py (module-level so spawned processes import them)."""

from __future__ import annotations

import time
import warnings
from pathlib import Path


def _start_together(sync: str, me: str, everyone: int) -> None:
    """Mark ``me`` ready in the folder ``sync`` and wait (<= 120 s) until ``everyone`` is."""
    Path(sync, me).touch()
    end = time.monotonic() + 120
    while len(list(Path(sync).iterdir())) < everyone and time.monotonic() < end:
        time.sleep(0.01)


def write_loop(cache_dir: str, source: str, key: str, parts: dict, seconds: float, sync: str, me: str,
               everyone: int) -> int:
    """Rewrite the entry ``key`` with the navmesh file ``source`` for ``seconds`` once all
    workers are ready; returns the count."""
    import navmesh
    from navmesh.cache import NavMeshCache

    nm = navmesh.NavMesh.load(source)
    cache = NavMeshCache(cache_dir)
    n = 0
    _start_together(sync, me, everyone)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        cache.put(key, parts, nm)
        n += 1
    return n


def read_loop(cache_dir: str, key: str, parts: dict, cells: int, seconds: float, sync: str, me: str,
              everyone: int) -> tuple[int, int, list[str]]:
    """Read the entry ``key`` for ``seconds`` once all workers are ready: (whole reads,
    misses, problems seen)."""
    from navmesh.cache import NavMeshCache

    cache = NavMeshCache(cache_dir)
    _start_together(sync, me, everyone)
    ok = miss = 0
    problems: list[str] = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            nm = cache.get(key, parts)
        problems += [str(x.message) for x in w]
        if nm is None:
            miss += 1
        elif nm.num_cells != cells:
            problems.append(f"read {nm.num_cells} cells, expected {cells}")
        else:
            ok += 1
    return ok, miss, problems
