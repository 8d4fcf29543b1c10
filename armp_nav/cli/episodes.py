"""``armp-nav episodes``: generate PointNav episode sets (Habitat json.gz, z-up).

``scene_id`` in the written file is the scene's shipped name for a shipped scene (also
when given as the path of its file in the scenes folder), and the **absolute** path of
the mesh for any other scene file, so the episode file works from any folder (a relative
path would resolve against whatever folder the reader runs in).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from armp_nav.cli._common import UsageError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "episodes",
        help="generate PointNav episodes for a scene (Habitat json.gz format, z-up)",
        description="Sample start/goal pairs on the scene's navmesh as habitat-lab's pointnav generator does "
        "and write them as a Habitat PointNav .json.gz file. scene_id is the shipped scene's name or the "
        "absolute path of the mesh file.",
    )
    p.add_argument("--scene", default="two_story_house", help="shipped scene name or mesh path")
    p.add_argument("--split", default="same_floor", choices=("same_floor", "cross_floor"))
    p.add_argument("--num", type=int, default=50, help="number of episodes (default 50)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--near", type=float, default=1.0, help="least geodesic distance, m")
    p.add_argument("--far", type=float, default=30.0, help="largest geodesic distance, m")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="output file (default scenes/episodes/<scene>/<split>.json.gz for a shipped scene, "
                   "else ./<mesh stem>_<split>.json.gz)")
    p.set_defaults(func=run)


def scene_id(scene: str) -> str:
    """The ``scene_id`` to store for the ``--scene`` argument: a shipped name stays a name
    (a path to a shipped scene's own ``.glb`` becomes its name); any other path becomes absolute."""
    from armp_nav import scenes

    if scene in scenes.SHIPPED_SCENES:
        return scene
    path = Path(scene).expanduser().resolve()
    for name in scenes.SHIPPED_SCENES:
        shipped = Path(scenes.SCENES_DIR) / f"{name}.glb"
        if shipped.exists() and path == shipped.resolve():
            return name
    return str(path)


def run(args: argparse.Namespace) -> int:
    from armp_nav import scenes
    from armp_nav.errors import InvalidCommandError
    from armp_nav.scenes import load_navmesh
    from armp_nav.sim import episodes as ep

    if args.num < 1:
        raise UsageError(f"--num must be >= 1, got {args.num}")
    if not (0 <= args.near < args.far):
        raise UsageError(f"--near and --far must satisfy 0 <= near < far, got {args.near} and {args.far}")
    nm, _ = load_navmesh(args.scene)
    sid = scene_id(args.scene)
    eps = ep.generate(nm, args.num, np.random.default_rng(args.seed), sid, args.split, near=args.near,
                      far=args.far)
    if args.out is not None:
        out = Path(args.out)
    elif args.scene in scenes.SHIPPED_SCENES:
        out = ep.shipped_path(args.scene, args.split)
    else:
        out = Path(f"{Path(args.scene).stem}_{args.split}.json.gz")
    ep.save(out, eps)
    d = np.array([e.geodesic_distance for e in eps])
    print(f"wrote {out}: {len(eps)} {args.split} episodes of {sid}, geodesic {d.min():.2f} .. {d.max():.2f} m "
          f"(mean {d.mean():.2f})")
    return 0
