"""Our figures beside the ARMP paper's, one row per scenario of its evaluation.

    python benchmarks/armp_bench.py --speed 0.5     # writes benchmarks/results/armp.json
    python benchmarks/paper_table.py [--armp benchmarks/results/armp.json] [--nav-episodes N]

Reads the ARMP benchmark's JSON (path following, velocity steps, 360-degree turn,
stairs, obstacle jumps) and adds what the paper does not report: the physical
feasibility of ARMP's own motion in navigation episodes (``armp_nav.navbench``) and
of teleporting in the same episodes.  Writes ``benchmarks/results/paper_table.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
from pathlib import Path
from _machine import write_text  # noqa: E402


ROOT = Path(__file__).resolve().parents[1]


def _get(d: dict, *keys, default=float("nan")):
    for k in keys:
        if not isinstance(d, dict) or k not in d:
            return default
        d = d[k]
    return d


def rows(r: dict, nav: dict) -> list[tuple[str, str, str, str]]:
    out = []
    p = r.get("path", {})
    out.append(("Path following (apartment, navmesh path), max COM deviation", "15.1 cm",
                f"{_get(p, 'max_dev_cm'):.1f} cm (mean {_get(p, 'mean_dev_cm'):.1f})", "<= 10 cm"))
    v = r.get("velocity", {})
    out.append(("Velocity tracking, max error after 1 s settling", "0.065 m/s",
                f"{_get(v, 'max_err_avg'):.3f} m/s (0.5 s average; raw {_get(v, 'max_err_raw'):.3f})", "<= 0.05 m/s"))
    reached = _get(p, "reached_s", default=None)
    out.append(("Simple navigation: start -> (19 m, 10 m) in apartment", "within 60 s",
                f"{'reached in %.1f s' % reached if reached else 'not reached'} ({_get(p, 'path_m'):.1f} m path at "
                f"{_get(p, 'speed'):.2f} m/s)", "within 60 s"))
    runs = _get(r, "jump", "runs", default=[])
    if runs:
        # clean: crossed, and no toe, leg or trunk (URDF collision shapes) inside the box; resting on it
        # (within 0.1 mm, pybullet's contact tolerance) is contact, not intersection
        def clean(j):
            return bool(j.get("crossed")) and min(j.get("min_toe_clearance_cm", -99),
                                                  j.get("min_body_clearance_cm", -99)) > -0.01

        ok = sum(1 for j in runs if clean(j))
        detail = ", ".join(f"{j['distance_m']} m: " + (f"clean, {j.get('flight_frames', '?')} frames in the air"
                                                        if clean(j) else
                           f"toe {j.get('min_toe_clearance_cm', float('nan')):.1f} cm, legs {j.get('min_body_clearance_cm', float('nan')):.1f} cm")
                           for j in runs)
        out.append(("Obstacle 0.2 x 0.4 m jumped with no collision", "yes (retargeted dog jump)",
                    f"{ok}/{len(runs)} approaches clean ({detail})", "3/3"))
    s = r.get("stairs", {})
    out.append(("8-step stair climb along the path (about 14.38 m)", "yes",
                f"{'reached the upper room' if s.get('reached_goal') else 'upper floor reached' if s.get('reached_upper') else 'not reached'}"
                f" ({_get(s, 'path_m'):.2f} m in {_get(s, 'seconds'):.0f} s)", "yes"))
    t = r.get("turn", {})
    out.append(("360-degree turn on the spot", "yes", f"{_get(t, 'reached_deg'):.0f} deg turned, drift {100 * _get(t, 'drift_m'):.1f} cm",
                "360 deg"))
    for motion in ("armp", "teleport"):
        if motion in nav:
            a = nav[motion]["all"]
            out.append((f"Feasible fraction of moving frames, navigation episodes ({motion})", "not reported",
                        f"{a['feasible_fraction']:.3f} (success {a['success']:.2f}, SPL {a['spl']:.2f}, max slip {a['max_slip_cm']:.1f} cm)",
                        "high (armp) / low (teleport)"))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--armp", default=str(ROOT / "benchmarks" / "results" / "armp.json"))
    ap.add_argument("--nav-episodes", type=int, default=4, help="episodes per shipped set for the feasibility rows")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "paper_table.md"))
    args = ap.parse_args()
    r = json.loads(Path(args.armp).read_text()) if Path(args.armp).exists() else {}
    nav = {}
    if args.nav_episodes > 0:
        from armp_nav import navbench
        from armp_nav.scenes import SCENES_DIR
        from armp_nav.sim import episodes as ep

        eps = [e for f in sorted((SCENES_DIR / "episodes").glob("*/*.json.gz")) for e in ep.read(f)[: args.nav_episodes]]
        for motion in ("armp", "teleport"):
            try:
                res = navbench.run(eps, navbench.NavBenchConfig(motion=motion), progress=False)
            except Exception as exc:  # the ARMP backend needs the shipped model
                print(f"{motion}: {type(exc).__name__}: {exc}")
                continue
            nav[motion] = navbench.summarize(res)
    lines = [
        "# The ARMP paper's evaluation, reproduced",
        "",
        f"Commands: `python benchmarks/armp_bench.py --speed 0.5` then `python benchmarks/paper_table.py --nav-episodes {args.nav_episodes}`.",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores (no GPU), Python {platform.python_version()}.",
        f"ARMP results: `{Path(args.armp).name}`" + (f" (the shipped model, {_get(r, 'load', 'file_mb'):.1f} MB)" if r else " (missing: run armp_bench.py)"),
        "",
        "| scenario | paper | ours | goal |",
        "|---|---|---|---|",
    ]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows(r, nav)]
    write_text(Path(args.out), "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
