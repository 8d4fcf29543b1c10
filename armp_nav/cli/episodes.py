"""``armp-nav episodes``: generate PointNav episode sets (Habitat json.gz, in Habitat's
frame: y-up, -z forward); ``armp-nav episodes convert OLD NEW --from zup`` rewrites a file
of the project's old z-up dialect in Habitat's frame (the same episodes, exactly).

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
        help="generate PointNav episodes for a scene (Habitat json.gz, Habitat's frame); 'convert' old files",
        description="Sample start/goal pairs on the scene's navmesh as habitat-lab's pointnav generator does "
        "and write them as a Habitat PointNav .json.gz file in Habitat's frame (y-up, -z forward). scene_id is "
        "the shipped scene's name or the absolute path of the mesh file. 'armp-nav episodes convert' rewrites "
        "files of the old z-up dialect.",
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
    sub = p.add_subparsers(dest="episodes_action", metavar="ACTION")
    c = sub.add_parser(
        "convert",
        help="rewrite an episode file of the old z-up dialect in Habitat's frame",
        description="Read OLD in the project's old z-up dialect (positions z-up, start_rotation about +z) and "
        "write NEW in Habitat's frame (y-up, -z forward, start_rotation about +y, goal radius 0.2 where the old "
        "file had none), as habitat-lab's PointNavDatasetV1 reads it. The episodes are the same, positions "
        "exactly; OLD is left as it is unless NEW is OLD.",
    )
    c.add_argument("old", metavar="OLD", help="episode file in the old dialect (.json.gz or .json)")
    c.add_argument("new", metavar="NEW", help="file to write (may equal OLD to convert in place)")
    c.add_argument("--from", dest="src", required=True, choices=("zup",),
                   help="the dialect OLD is in: 'zup' (the project's files before Habitat's frame)")
    c.add_argument("--radius", type=float, default=None,
                   help="goal radius (m) to write where OLD has none (default habitat-lab's 0.2)")
    c.set_defaults(func=run_convert)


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


def run_convert(args: argparse.Namespace) -> int:
    """``armp-nav episodes convert OLD NEW --from zup``."""
    import dataclasses
    import math

    from armp_nav.datasets.habitat_frame import wrap_angle
    from armp_nav.errors import EpisodeFileError
    from armp_nav.sim import episodes as ep

    radius = ep.GOAL_RADIUS if args.radius is None else args.radius
    if not (math.isfinite(radius) and radius > 0):
        raise UsageError(f"--radius must be a finite number > 0 (m), got {args.radius}")
    old = Path(args.old)
    if not old.is_file():
        raise UsageError(f"OLD {str(old)!r} is not a file")
    eps = [dataclasses.replace(e, goal_radius=radius) for e in ep.read_zup(old)]
    out = ep.save(args.new, eps)
    back = ep.read(out)  # the written file must read back as the same episodes
    for a, b in zip(eps, back):
        if a.start_position != b.start_position or a.goal != b.goal or abs(wrap_angle(a.start_yaw - b.start_yaw)) > 1e-12:
            raise EpisodeFileError(f"converting {str(old)!r}: episode {a.episode_id!r} did not read back the same")
    print(f"wrote {out}: {len(eps)} episodes of {sorted({e.scene_id for e in eps})} in Habitat's frame "
          f"(from the z-up dialect of {old})")
    return 0
