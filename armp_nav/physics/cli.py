"""``armp-nav track``: plan a scenario with the shipped planner and track it in pybullet.

    armp-nav track --scenario turn360 [--controller qp|pd] [--plot track_turn360.png] [--json report.json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

SUMMARY = ("feasible", "fall", "fall_time_s", "fall_reason", "frames_tracked", "frames_planned", "com_err_max_m",
           "com_err_mean_m", "yaw_err_max_deg", "orientation_err_max_deg", "foot_err_mean_m", "torque_saturation",
           "slip_max_m", "steps_per_wall_s")


def add_parser(subparsers) -> argparse.ArgumentParser:
    from armp_nav.physics.scenarios import SCENARIOS

    p = subparsers.add_parser("track", help="track a planned scenario with the Aliengo in pybullet physics",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", required=True, choices=sorted(SCENARIOS), help="what to plan and track")
    p.add_argument("--controller", default="qp", choices=("qp", "pd"), help="tracking controller (default qp)")
    p.add_argument("--plot", type=Path, default=None, help="tracking plot PNG (default track_<scenario>.png)")
    p.add_argument("--json", type=Path, default=None, help="write the full report as JSON here")
    return p


def run(args: argparse.Namespace) -> int:
    from armp_nav import physics
    from armp_nav.physics import scenarios
    from armp_nav.physics.plot import tracking_plot

    sc = scenarios.make(args.scenario)
    res = physics.track(sc.frames, scene=sc.scene, config=physics.TrackConfig(controller=args.controller))
    rep = res.report
    print(f"{sc.name}: {sc.description}")
    for k in SUMMARY:
        v = rep[k]
        print(f"  {k:24s} {round(v, 4) if isinstance(v, float) else v}")
    plot = args.plot or Path(f"track_{sc.name}.png")
    tracking_plot(res, plot, sc.name)
    print(f"  plot                     {plot}")
    if args.json:
        args.json.write_text(json.dumps(rep, indent=1, default=str))
    return 0 if rep["feasible"] else 1


def register(subparsers) -> None:
    """The ``armp_nav.cli`` hook: add the parser, run with :func:`run`."""
    add_parser(subparsers).set_defaults(func=run)
