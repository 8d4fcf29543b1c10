"""The ``armp-nav`` command line (also ``python -m armp_nav``).

One module per subcommand in this package; each defines ``register(subparsers)``,
which adds its parser(s) and sets ``func`` (called with the parsed
``argparse.Namespace``, returns an exit code).  The flags that mean the same thing in
several subcommands are defined once, in :mod:`armp_nav.cli._common`.  Modules are
imported only when the command line is built, so ``import armp_nav`` stays cheap.

Exit codes: 0 success; 1 failure (a typed error of the project, printed as one line
``armp-nav: error: ...``; or the command's own "not reached" / "no path" answer);
2 usage error (argparse's, or an argument value the command cannot use);
130 / 143 interrupted by SIGINT (Ctrl-C) / SIGTERM: every command runs under
:func:`armp_nav.interrupts.stop_on_signals`, files are written atomically (temp file +
``os.replace``), and the same command run again resumes where that job can.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

from armp_nav.cli._common import UsageError
from armp_nav.errors import ArmpNavError
from armp_nav.interrupts import Interrupted, stop_on_signals
from navmesh.errors import NavMeshError

COMMAND_MODULES: tuple[str, ...] = (
    "armp_nav.cli.demo",
    "armp_nav.cli.plan",
    "armp_nav.cli.benchmark",
    "armp_nav.cli.scenes",
    "armp_nav.cli.episodes",
    "armp_nav.cli.library",
    "armp_nav.cli.train",
    "armp_nav.cli.convert",
    "armp_nav.cli.track",
)

EXIT_OK, EXIT_FAILURE, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


def build_parser() -> argparse.ArgumentParser:
    from armp_nav import __version__

    parser = argparse.ArgumentParser(
        prog="armp-nav",
        description="Quadruped navigation simulator with ARMP motion (no teleporting).",
        epilog="exit codes: 0 success, 1 failure, 2 usage error, 130 / 143 interrupted (SIGINT / SIGTERM)",
    )
    parser.add_argument("--version", action="version", version=f"armp-nav {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    _remember_parsers(parser)
    return parser


def _remember_parsers(parser: argparse.ArgumentParser) -> None:
    """Each (sub)parser stores itself as ``_parser`` so a usage error names the right usage line."""
    parser.set_defaults(_parser=parser)
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _remember_parsers(sub)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (the console script exits with it)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help / --version (0) or a usage error (2)
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        with stop_on_signals():  # SIGINT / SIGTERM stop any command promptly, also inside native solvers
            return int(args.func(args) or 0)
    except Interrupted as exc:
        print(f"armp-nav: {exc}", file=sys.stderr)
        return exc.exit_code
    except UsageError as exc:
        sub = getattr(args, "_parser", parser)
        sub.print_usage(sys.stderr)
        print(f"{sub.prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except (ArmpNavError, NavMeshError, OSError) as exc:
        print(f"armp-nav: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print("armp-nav: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


__all__ = ["main", "build_parser", "COMMAND_MODULES", "UsageError"]
