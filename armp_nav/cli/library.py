"""``armp-nav build-library`` and ``armp-nav show-trajectory``."""

from __future__ import annotations

import argparse
import json
import os
import sys

from armp_nav.cli._common import (
    add_executor_flags,
    add_progress_flags,
    check_executor,
    deprecated_alias,
    progress_enabled,
)


def register(subparsers) -> None:
    p = subparsers.add_parser("build-library", help="build the SRBD motion library (npz)")
    p.add_argument("--out", required=True, help="output .npz path (a <out>.cache/ dir keeps solved windows)")
    p.add_argument("--minutes", type=float, default=45.0, help="planned minutes of motion")
    p.add_argument("--seed", type=int, default=0)
    add_executor_flags(p, workers_help="parallel workers (processes or Ray CPUs)")
    p.add_argument("--ipopt-max-iter", type=int, default=None, metavar="N",
                   help="IPOPT iteration cap per solve (default: TrajOptConfig's)")
    deprecated_alias(p, "--max-iter", "--ipopt-max-iter", dest="ipopt_max_iter", type=int)
    p.add_argument("--no-mirror", action="store_true", help="do not add left/right mirrored copies")
    add_progress_flags(p)
    p.set_defaults(func=_build)
    s = subparsers.add_parser("show-trajectory", help="plot one library trajectory to a PNG")
    s.add_argument("path", help="library .npz")
    s.add_argument("--id", type=int, required=True, help="trajectory id")
    s.add_argument("--out", default=None, metavar="FILE", help="output PNG (default <path>.traj<ID>.png)")
    deprecated_alias(s, "--png", "--out", dest="out")
    s.set_defaults(func=_show)


def _build(args: argparse.Namespace) -> int:
    from armp_nav.interrupts import Interrupted
    from armp_nav.trajopt.library import LibraryConfig, build_library
    from armp_nav.trajopt.srbd import TrajOptConfig

    check_executor(args)
    cfg = LibraryConfig(minutes=args.minutes, seed=args.seed, workers=args.workers,
                        executor=args.executor, address=args.address, mirror=not args.no_mirror)
    tcfg = TrajOptConfig() if args.ipopt_max_iter is None else TrajOptConfig(max_iter=args.ipopt_max_iter)
    try:
        summary = build_library(args.out, cfg, tcfg, progress=progress_enabled(args))
    except Interrupted as exc:
        print(f"armp-nav build-library: {exc}; the solved windows are kept in {args.out}.cache/, "
              "the same command resumes", file=sys.stderr)
        return exc.exit_code
    keys = ("n_traj", "n_mirrored", "motion_s", "solves", "failed", "cached", "wall_s")
    print(json.dumps({k: summary[k] for k in keys}))
    from pathlib import Path

    from armp_nav.trajopt.library_file import library_manifest

    manifest = Path(str(args.out) + ".manifest.json")
    manifest.write_text(json.dumps(library_manifest(args.out), indent=1))
    print(f"wrote {manifest}")
    return 0


def _show(args: argparse.Namespace) -> int:
    from armp_nav.trajopt.library_file import load_library
    from armp_nav.trajopt.plot import plot_trajectory

    lib = load_library(args.path)
    fr = lib.trajectory(args.id)
    m = lib.meta[args.id]
    png = args.out or f"{os.path.splitext(args.path)[0]}.traj{args.id}.png"
    title = f"traj {args.id}: {m['kind']} ({', '.join(m['gaits'])}) on {m['terrain']['kind']}"
    plot_trajectory(fr, lib.fps, png, title)
    print(png)
    return 0
