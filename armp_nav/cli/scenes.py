"""``armp-nav scenes build|list|bake``: (re)generate the shipped scenes, list them, and
pre-bake every scene file of a folder into the navmesh cache."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

#: the mesh files ``scenes bake`` looks for (suffixes, any case)
BAKE_SUFFIXES = (".glb", ".gltf", ".obj", ".ply")


def _cmd_build(args: argparse.Namespace) -> int:
    from armp_nav import scenes

    written = scenes.build_all(
        out_dir=Path(args.out) if args.out else None,
        names=args.names or None,
        bake=not args.no_bake,
        progress=not args.quiet,
    )
    for p in written:
        print(p)
    return 0


def _cmd_list(args: argparse.Namespace) -> int:
    from armp_nav import scenes

    base = Path(args.dir) if args.dir else scenes.SCENES_DIR
    for name in scenes.SHIPPED_SCENES:
        have = [ext for ext in ("glb", "json", "navmesh") if (base / f"{name}.{ext}").is_file()]
        info = scenes.build(name).info if args.describe else None
        line = f"{name:20s} {' '.join(have) if have else '(not built)'}"
        if info is not None:
            line += f"  {info['description']}"
        print(line)
    return 0


def bake_one(path: str, settings: dict, up_axis: str | None, cache_dir: str) -> dict:
    """Bake one scene file (its navmesh and its planner surface, ``scenes.load_surface``) into
    the cache (a pool / Ray task): ``{path, status, seconds,
    cells, error}`` with status "baked", "cached" (a valid entry was there) or "failed"
    (``error`` says why; the batch goes on)."""
    import navmesh
    from armp_nav.scenes.loading import cached_navmesh, load_surface

    t0 = time.perf_counter()
    try:
        nm, hit = cached_navmesh(path, up_axis, navmesh.NavMeshSettings(**settings), cache_dir)
        load_surface(path, up_axis, cache_dir)  # and the ARMP planner's scene surface
    except Exception as exc:  # one bad scene must not stop the batch; it is named in the summary
        return {"path": path, "status": "failed", "seconds": time.perf_counter() - t0, "cells": 0,
                "error": f"{type(exc).__name__}: {exc}"}
    return {"path": path, "status": "cached" if hit else "baked", "seconds": time.perf_counter() - t0,
            "cells": int(nm.num_cells), "error": ""}


def scene_files(folder: Path) -> list[Path]:
    """Every file under ``folder`` (recursively) with a :data:`BAKE_SUFFIXES` suffix, sorted."""
    return sorted(p for p in folder.rglob("*") if p.is_file() and p.suffix.lower() in BAKE_SUFFIXES)


def _settings_from(args: argparse.Namespace) -> dict:
    import navmesh
    from dataclasses import fields

    given = {f.name: getattr(args, f.name) for f in fields(navmesh.NavMeshSettings) if getattr(args, f.name) is not None}
    return navmesh.NavMeshSettings(**given).to_dict()  # validates: InvalidSettingsError names the field


def _cmd_bake(args: argparse.Namespace) -> int:
    import sys

    from tqdm import tqdm

    from armp_nav.cli._common import UsageError, check_executor, progress_enabled
    from navmesh.cache import ENV_DIR, resolve_dir

    check_executor(args)
    folder = Path(args.dir)
    if not folder.is_dir():
        raise UsageError(f"DIR {str(folder)!r} is not a folder")
    try:
        settings = _settings_from(args)
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    cache_dir = resolve_dir(Path(args.cache_dir) if args.cache_dir else None)
    if cache_dir is None:
        raise UsageError(f"the navmesh cache is off (${ENV_DIR}); pass --cache-dir DIR to bake into one")
    files = scene_files(folder)
    if not files:
        print(f"armp-nav: error: no scene files ({', '.join(BAKE_SUFFIXES)}) under {str(folder)!r}", file=sys.stderr)
        return 1
    calls = [(str(p), settings, args.up_axis, str(cache_dir)) for p in files]
    results: list[dict] = []
    t0 = time.perf_counter()
    bar = tqdm(total=len(calls), desc="baking navmeshes", unit="scene", disable=not progress_enabled(args))
    if args.executor == "ray":
        import ray

        if not ray.is_initialized():
            ray.init(address=args.address, include_dashboard=False, log_to_driver=False)
        task = ray.remote(bake_one)
        pending = [task.remote(*c) for c in calls]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                results.append(ray.get(ref))
                bar.update(1)
    elif args.workers == 1 or len(calls) == 1:
        for c in calls:
            results.append(bake_one(*c))
            bar.update(1)
    else:
        from armp_nav.interrupts import pool_map

        for _, r in pool_map(bake_one, calls, min(args.workers, len(calls))):
            results.append(r)
            bar.update(1)
    bar.close()
    wall = time.perf_counter() - t0
    results.sort(key=lambda r: r["path"])
    failed = [r for r in results if r["status"] == "failed"]
    n_baked = sum(r["status"] == "baked" for r in results)
    n_cached = sum(r["status"] == "cached" for r in results)
    if args.verbose:
        for r in results:
            print(f"{r['status']:7s} {r['seconds']:7.2f} s {r['cells']:9d} cells  {r['path']}")
    for r in failed:
        print(f"FAILED {r['path']}: {r['error']}", file=sys.stderr)
    print(f"{len(results)} scenes: {n_baked} baked, {n_cached} already cached, {len(failed)} failed "
          f"in {wall:.1f} s (cache: {cache_dir})")
    return 1 if failed else 0


def register(subparsers) -> None:
    p = subparsers.add_parser("scenes", help="build or list the shipped scenes, pre-bake scene folders, generate houses")
    sub = p.add_subparsers(dest="scenes_command", metavar="ACTION")
    from armp_nav.cli import scenes_generate  # `scenes generate` (procedural houses)

    scenes_generate.register(sub)

    b = sub.add_parser("build", help="generate scenes/<name>.glb + .json (+ .navmesh)")
    b.add_argument("--out", metavar="DIR", default=None, help="output folder (default: the scenes/ folder)")
    b.add_argument("--names", nargs="+", metavar="NAME", default=None, help="scenes to build (default: all)")
    b.add_argument("--no-bake", action="store_true", help="do not bake the navmeshes")
    b.add_argument("-q", "--quiet", action="store_true", help="no progress lines on stderr")
    b.set_defaults(func=_cmd_build)

    ls = sub.add_parser("list", help="list the shipped scenes and which files exist")
    ls.add_argument("--dir", metavar="DIR", default=None, help="folder to look in (default: scenes/)")
    ls.add_argument("--describe", action="store_true", help="print each scene's description")
    ls.set_defaults(func=_cmd_list)

    from dataclasses import fields

    import navmesh
    from armp_nav.cli._common import add_executor_flags, add_progress_flags

    bk = sub.add_parser("bake", help="pre-bake every scene file under DIR into the navmesh cache")
    bk.add_argument("dir", metavar="DIR", help=f"folder searched recursively for {', '.join(BAKE_SUFFIXES)} files")
    bk.add_argument("--cache-dir", metavar="DIR", default=None,
                    help="cache folder (default: $ARMP_NAV_CACHE_DIR, else $XDG_CACHE_HOME/armp_nav/navmesh); "
                    "with --executor ray on several machines it must be a shared folder")
    bk.add_argument("--up-axis", choices=("y", "z", "auto"), default=None,
                    help="how to read the files (default: glTF y-up, others z-up; see armp_nav.scenes.load)")
    defaults = navmesh.NavMeshSettings()
    for f in fields(navmesh.NavMeshSettings):
        bk.add_argument(f"--{f.name.replace('_', '-')}", dest=f.name, type=float, default=None, metavar="X",
                        help=f"NavMeshSettings.{f.name} (default {getattr(defaults, f.name):g})")
    add_executor_flags(bk, workers_help="parallel bake processes (default 1: in this process)")
    add_progress_flags(bk)
    bk.add_argument("-v", "--verbose", action="store_true", help="one line per scene (status, seconds, cells)")
    bk.set_defaults(func=_cmd_bake)

    def _help(args: argparse.Namespace) -> int:
        p.print_help()
        return 2

    p.set_defaults(func=_help)
