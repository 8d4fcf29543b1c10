"""``armp-nav scenes generate``: procedurally generated multi-floor houses (:mod:`armp_nav.scenes.procgen`).

``armp-nav scenes generate --count N --seed S --out DIR [--floors 1-3] [--workers W | --executor ray]``
writes houses ``house_<S>`` .. ``house_<S+N-1>`` (each a ``.glb``, ``.json`` sidecar, ``.navmesh`` and
``episodes/<name>.json.gz``).  Resumable: a house whose files are complete is skipped, every file is
written atomically.  Exit code 1 when a house is rejected (its floors could not be joined in
``--max-attempts`` sub-seeds; the reason is printed), else 0.
"""

from __future__ import annotations

import argparse

from armp_nav.cli._common import UsageError, add_executor_flags, add_progress_flags, check_executor, progress_enabled


def parse_floors(text: str) -> tuple[int, int]:
    """``"2"`` -> (2, 2); ``"1-3"`` -> (1, 3)."""
    parts = str(text).split("-")
    try:
        lo, hi = (int(parts[0]), int(parts[-1])) if len(parts) in (1, 2) else (None, None)
    except ValueError:
        lo = hi = None
    if lo is None:
        raise UsageError(f"--floors expects N or LO-HI (e.g. 1-3), got {text!r}")
    return lo, hi


def _cmd(args: argparse.Namespace) -> int:
    from armp_nav.scenes import procgen
    from armp_nav.scenes.procgen.files import generate_many

    check_executor(args)
    if args.count < 1:
        raise UsageError(f"--count must be >= 1, got {args.count}")
    if args.seed < 0:
        raise UsageError(f"--seed must be >= 0, got {args.seed}")
    try:
        params = procgen.HouseParams(floors=parse_floors(args.floors), episodes=args.episodes,
                                     max_attempts=args.max_attempts)
    except procgen.HouseParamsError as exc:
        raise UsageError(str(exc)) from exc
    res = generate_many(range(args.seed, args.seed + args.count), args.out, params, workers=args.workers,
                        executor=args.executor, address=args.address, progress=progress_enabled(args),
                        cache_dir=False if args.cache_dir == "off" else args.cache_dir)
    for r in res["written"]:
        print(f"{r['name']}: written ({r['floors']} floor(s), stairs {r['stairs']}, {r['episodes']} episodes, "
              f"attempt {r['attempt']}, {r['seconds']:.1f} s)")
    for r in res["rejected"]:
        print(f"{r['name']}: REJECTED: {r['reason']}")
    print(f"scenes generate: {len(res['written'])} written, {len(res['skipped'])} already complete, "
          f"{len(res['rejected'])} rejected, {res['seconds']:.1f} s, in {args.out}")
    return 1 if res["rejected"] else 0


def register(sub) -> None:
    """Add ``generate`` to the ``scenes`` subcommand's subparsers ``sub``."""
    g = sub.add_parser("generate", help="generate multi-floor houses (.glb + .json + .navmesh + episodes)")
    g.add_argument("--count", type=int, required=True, metavar="N", help="number of houses")
    g.add_argument("--seed", type=int, default=0, metavar="S", help="first house seed (houses S .. S+N-1)")
    g.add_argument("--out", required=True, metavar="DIR", help="output folder")
    g.add_argument("--floors", default="1-3", metavar="LO-HI", help="floors per house, N or LO-HI (default 1-3)")
    g.add_argument("--episodes", type=int, default=20, metavar="N", help="PointNav episodes per house (default 20)")
    g.add_argument("--max-attempts", type=int, default=8, metavar="N",
                   help="sub-seeds tried before a house is rejected (default 8)")
    g.add_argument("--cache-dir", default=None, metavar="DIR",
                   help="navmesh cache folder, or 'off' (default: $ARMP_NAV_CACHE_DIR, else the user cache)")
    add_executor_flags(g, "houses generated at once (process pool)")
    add_progress_flags(g)
    g.set_defaults(func=_cmd)


__all__ = ["register", "parse_floors"]
