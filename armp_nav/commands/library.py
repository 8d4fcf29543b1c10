"""``armp-nav build-library`` and ``armp-nav show-trajectory``."""

from __future__ import annotations

import argparse
import json
import os
import sys


def register(subparsers) -> None:
    p = subparsers.add_parser("build-library", help="build the SRBD motion library (npz)")
    p.add_argument("--out", required=True, help="output .npz path (a <out>.cache/ dir keeps solved windows)")
    p.add_argument("--minutes", type=float, default=45.0, help="planned minutes of motion")
    p.add_argument("--workers", type=int, default=1, help="parallel workers (processes or Ray CPUs)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--executor", choices=("process", "ray"), default="process")
    p.add_argument("--address", default=None, help="Ray cluster address (with --executor ray)")
    p.add_argument("--max-iter", type=int, default=None, help="IPOPT iteration cap per solve")
    p.add_argument("--no-mirror", action="store_true", help="do not add left/right mirrored copies")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=_build)
    s = subparsers.add_parser("show-trajectory", help="plot one library trajectory to a PNG")
    s.add_argument("path", help="library .npz")
    s.add_argument("--id", type=int, required=True, help="trajectory id")
    s.add_argument("--png", default=None, help="output PNG (default <path>.traj<ID>.png)")
    s.set_defaults(func=_show)


def _build(args: argparse.Namespace) -> int:
    from armp_nav.interrupts import Interrupted
    from armp_nav.trajopt.library import LibraryConfig, build_library
    from armp_nav.trajopt.srbd import TrajOptConfig

    cfg = LibraryConfig(minutes=args.minutes, seed=args.seed, workers=args.workers,
                        executor=args.executor, address=args.address, mirror=not args.no_mirror)
    tcfg = TrajOptConfig() if args.max_iter is None else TrajOptConfig(max_iter=args.max_iter)
    try:
        summary = build_library(args.out, cfg, tcfg, progress=not args.no_progress)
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
    png = args.png or f"{os.path.splitext(args.path)[0]}.traj{args.id}.png"
    title = f"traj {args.id}: {m['kind']} ({', '.join(m['gaits'])}) on {m['terrain']['kind']}"
    plot_trajectory(fr, lib.fps, png, title)
    print(png)
    return 0
