"""``armp-nav scenes build|list``: (re)generate the shipped scenes and list them."""

from __future__ import annotations

import argparse
from pathlib import Path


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


def register(subparsers) -> None:
    p = subparsers.add_parser("scenes", help="build or list the shipped scenes, generate houses")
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

    def _help(args: argparse.Namespace) -> int:
        p.print_help()
        return 2

    p.set_defaults(func=_help)
