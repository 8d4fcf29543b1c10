"""The ``armp-nav`` command line.

Each subcommand lives beside the code it drives: a module listed in
``COMMAND_MODULES`` defines ``register(subparsers)`` which adds its parser(s) and
sets ``func`` (called with the parsed ``argparse.Namespace``, returns an exit code).
Modules are imported only when the command line is built, so ``import armp_nav``
stays cheap.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

from armp_nav.errors import ArmpNavError
from navmesh.errors import NavMeshError

COMMAND_MODULES: tuple[str, ...] = (
    "armp_nav.commands.benchmark",
    "armp_nav.commands.demo",
    "armp_nav.commands.scenes",
    "armp_nav.commands.plan",
    "armp_nav.commands.library",
    "armp_nav.commands.episodes",
    "armp_nav.commands.train",
    "armp_nav.physics.cli",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="armp-nav",
        description="Quadruped navigation simulator with ARMP motion (no teleporting).",
    )
    from armp_nav import __version__

    parser.add_argument("--version", action="version", version=f"armp-nav {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except (ArmpNavError, NavMeshError) as exc:
        print(f"armp-nav {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
