"""What the subcommands of ``armp-nav`` share: the flags that mean one thing everywhere,
goal parsing, progress bars and the usage error.

One flag name per concept:

- ``--model FILE``: ARMP weights (default: the shipped model);
- ``--out PATH``: where the command writes (a file or a folder, said in each help);
- ``--quiet`` / ``--progress``: progress bars are drawn on a terminal only; ``--quiet``
  turns them off, ``--progress`` draws them in a log too;
- ``--max-iterations N`` / ``--time-budget S``: RRT*'s budgets (an iteration budget is
  reproducible; a time budget is not, since it depends on the machine's load);
- ``--executor process|ray``, ``--workers N``, ``--address A``: where work runs;
- ``--seed N``.

Old spellings (``--armp-model``, ``--rrt-time``, ``--no-progress``, ``show-trajectory
--png``, ``--executor local``) are accepted for one release with a warning on stderr and
are hidden from ``--help``.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any, Sequence

import numpy as np

from armp_nav.errors import ArmpNavError


class UsageError(ArmpNavError, ValueError):
    """A command-line argument has a value the command cannot use (exit code 2, as argparse)."""


def warn(message: str) -> None:
    """One ``armp-nav: warning: ...`` line on stderr."""
    print(f"armp-nav: warning: {message}", file=sys.stderr)


class _Deprecated(argparse.Action):
    """An old flag spelling: stores into the new flag's ``dest`` and warns once on use."""

    def __init__(self, option_strings, dest, new: str, nargs=None, const=None, **kw) -> None:
        self.new = new
        super().__init__(option_strings, dest, nargs=nargs, const=const, **kw)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        warn(f"{option_string} is deprecated and will be removed in the next release; use {self.new}")
        setattr(namespace, self.dest, self.const if self.nargs == 0 else values)


def deprecated_alias(p: argparse.ArgumentParser, old: str, new: str, dest: str, flag: bool = False,
                     type: Any = None) -> None:
    """Accept ``old`` as a hidden spelling of ``new`` (``flag``: a store_true option)."""
    if flag:
        p.add_argument(old, dest=dest, action=_Deprecated, new=new, nargs=0, const=True, help=argparse.SUPPRESS)
    else:
        p.add_argument(old, dest=dest, action=_Deprecated, new=new, type=type, help=argparse.SUPPRESS)


def add_progress_flags(p: argparse.ArgumentParser) -> None:
    """``--quiet`` / ``--progress`` (and the hidden old ``--no-progress``)."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("-q", "--quiet", action="store_true", help="no progress bars")
    g.add_argument("--progress", action="store_true",
                   help="progress bars even when stderr is not a terminal (default: only on a terminal)")
    deprecated_alias(p, "--no-progress", "--quiet", dest="quiet", flag=True)


def progress_enabled(args: argparse.Namespace, stream=None) -> bool:
    """Draw progress bars? ``--progress``: yes; ``--quiet``: no; else only when ``stream``
    (default stderr, where tqdm writes) is a terminal, so logs and pipes stay clean."""
    if getattr(args, "progress", False):
        return True
    if getattr(args, "quiet", False):
        return False
    stream = sys.stderr if stream is None else stream
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # a closed or replaced stream: no terminal
        return False


def add_model_flag(p: argparse.ArgumentParser, what: str = "for --motion armp") -> None:
    p.add_argument("--model", default=None, metavar="FILE",
                   help=f"ARMP model file (.safetensors) {what} (default: the shipped model)")
    deprecated_alias(p, "--armp-model", "--model", dest="model")


def add_budget_flags(p: argparse.ArgumentParser, old_time_flag: str | None = None) -> None:
    """RRT*'s budgets: ``--max-iterations`` (default: the planner's, reproducible) and ``--time-budget``."""
    p.add_argument("--max-iterations", type=int, default=None, metavar="N",
                   help="RRT* sample budget (default: RRTStarConfig.default_max_iterations when no "
                   "--time-budget is given); the same seed and budget give the same path on any machine")
    p.add_argument("--time-budget", type=float, default=None, metavar="S",
                   help="RRT* seconds for search + smoothing; stops at whichever budget is spent first "
                   "(not reproducible: how far it gets depends on the machine)")
    if old_time_flag:
        deprecated_alias(p, old_time_flag, "--time-budget", dest="time_budget", type=float)


def check_budgets(args: argparse.Namespace) -> None:
    if args.max_iterations is not None and args.max_iterations < 1:
        raise UsageError(f"--max-iterations must be >= 1, got {args.max_iterations}")
    if args.time_budget is not None and not (math.isfinite(args.time_budget) and args.time_budget > 0):
        raise UsageError(f"--time-budget must be a positive number of seconds, got {args.time_budget}")


def add_executor_flags(p: argparse.ArgumentParser, workers_help: str) -> None:
    p.add_argument("--executor", type=_executor, choices=("process", "ray"), default="process",
                   help="process: this machine (a process pool when --workers > 1); ray: a Ray cluster")
    p.add_argument("--workers", type=int, default=1, help=workers_help)
    p.add_argument("--address", default=None, help="Ray cluster address (with --executor ray)")


def _executor(value: str) -> str:
    if value == "local":  # the old spelling of `benchmark nav --executor`
        warn("--executor local is deprecated and will be removed in the next release; use --executor process")
        return "process"
    return value


def check_executor(args: argparse.Namespace) -> None:
    if args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    if args.address is not None and args.executor != "ray":
        raise UsageError(f"--address {args.address!r} needs --executor ray")


def add_point_flags(p: argparse.ArgumentParser) -> None:
    """``--start X Y Z`` and ``--goal NAME | X Y Z`` (world frame, z-up, metres)."""
    p.add_argument("--start", nargs=3, type=float, metavar=("X", "Y", "Z"), default=None,
                   help="start, world frame (z-up), metres (default: the scene's start)")
    p.add_argument("--goal", nargs="+", metavar="GOAL", default=None,
                   help="a named goal of the scene (see its .json sidecar) or X Y Z, world frame "
                   "(default: the scene's first goal)")


def parse_goal(goal: Sequence[str] | None, info: dict, scene: str) -> tuple[np.ndarray, str]:
    """``--goal`` -> ((3,) float world position, its name).

    ``None``: the scene's first named goal; one word: a goal the scene names; three
    numbers: a point (named ``"goal"``).  Anything else is a :class:`UsageError` that
    lists the scene's goals.
    """
    goals = info.get("goals") or {}
    if goal is None:
        if not goals:
            raise UsageError(f"scene {scene!r} names no goal; pass --goal X Y Z")
        name = next(iter(goals))
        return np.asarray(goals[name], float), name
    if len(goal) == 1:
        name = goal[0]
        if name not in goals:
            have = f"its goals are {sorted(goals)}" if goals else "it names no goal"
            raise UsageError(f"--goal {name!r} is not a goal of {scene!r}; {have} (or pass X Y Z)")
        return np.asarray(goals[name], float), name
    if len(goal) == 3:
        try:
            xyz = np.array([float(v) for v in goal])
        except ValueError:
            xyz = None
        if xyz is not None and np.isfinite(xyz).all():
            return xyz, "goal"
    raise UsageError(f"--goal expects a goal name or three finite numbers X Y Z, got {' '.join(goal)!r}")


def parse_start(start: Sequence[float] | None, info: dict, scene: str) -> tuple[np.ndarray | None, float | None]:
    """``--start`` -> ((3,) float, or None when the scene has no start either; the scene's
    start yaw, or None when it names no start)."""
    start_info = info.get("start") or {}
    yaw = float(start_info.get("yaw", 0.0)) if start_info else None
    if start is not None:
        xyz = np.asarray(start, float)
        if not np.isfinite(xyz).all():
            raise UsageError(f"--start expects three finite numbers X Y Z, got {list(start)}")
        return xyz, yaw
    if start_info:
        return np.asarray(start_info["position"], float), yaw
    return None, None


def positive(args: argparse.Namespace, *names: str) -> None:
    """Each named option must be a finite number > 0."""
    for name in names:
        v = getattr(args, name)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise UsageError(f"--{name.replace('_', '-')} must be a positive number, got {v}")


__all__ = ["UsageError", "warn", "deprecated_alias", "add_progress_flags", "progress_enabled", "add_model_flag",
           "add_budget_flags", "check_budgets", "add_executor_flags", "check_executor", "add_point_flags",
           "parse_goal", "parse_start", "positive"]
