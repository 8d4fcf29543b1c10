"""``armp-nav episodes``: generate PointNav episode sets (Habitat json.gz, z-up)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "episodes",
        help="generate PointNav episodes for a scene (Habitat json.gz format, z-up)",
        description="Sample start/goal pairs on the scene's navmesh as habitat-lab's pointnav generator does "
        "and write them as a Habitat PointNav .json.gz file.",
    )
    p.add_argument("--scene", default="two_story_house", help="shipped scene name or mesh path")
    p.add_argument("--split", default="same_floor", choices=("same_floor", "cross_floor"))
    p.add_argument("--num", type=int, default=50, help="number of episodes (default 50)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--near", type=float, default=1.0, help="least geodesic distance, m")
    p.add_argument("--far", type=float, default=30.0, help="largest geodesic distance, m")
    p.add_argument("--out", default=None,
                   help="output file (default scenes/episodes/<scene>/<split>.json.gz for a shipped scene)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from armp_nav import scenes
    from armp_nav.errors import InvalidCommandError
    from armp_nav.scenes import load_navmesh
    from armp_nav.sim import episodes as ep

    if args.num < 1:
        raise InvalidCommandError(f"--num must be >= 1, got {args.num}")
    nm, _ = load_navmesh(args.scene)
    eps = ep.generate(nm, args.num, np.random.default_rng(args.seed), args.scene, args.split, near=args.near,
                      far=args.far)
    if args.out is not None:
        out = Path(args.out)
    elif args.scene in scenes.SHIPPED_SCENES:
        out = ep.shipped_path(args.scene, args.split)
    else:
        out = Path(f"{Path(args.scene).stem}_{args.split}.json.gz")
    ep.save(out, eps)
    d = np.array([e.geodesic_distance for e in eps])
    print(f"wrote {out}: {len(eps)} {args.split} episodes, geodesic {d.min():.2f} .. {d.max():.2f} m "
          f"(mean {d.mean():.2f})")
    return 0
