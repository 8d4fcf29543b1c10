"""Physics tracking benchmark: shipped-planner scenarios executed by the Aliengo in pybullet.

    python benchmarks/physics_bench.py [--scenarios turn360 figure8 straight ...] [--compare-pd]

For each scenario: the plan (the shipped model, :mod:`armp_nav.physics.scenarios`), the
plan's own single-rigid-body feasibility (:mod:`armp_nav.feasibility`), the tracked
run (:func:`armp_nav.physics.track`, default ``TrackConfig``) and its figures; a
tracking plot ``results/physics_<scenario>.png``; the table in ``results/physics.md``
and everything in ``results/physics.json``. ``--compare-pd`` also tracks each plan with
the joint-PD-only baseline (the design comparison). Speed: physics steps per wall
second and per CPU second of the tracking loop (one process, one robot).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import machine, write_text  # noqa: E402

from armp_nav import feasibility, physics  # noqa: E402
from armp_nav.physics import scenarios  # noqa: E402
from armp_nav.physics.plot import tracking_plot  # noqa: E402

OUT = ROOT / "benchmarks" / "results"
COLS = ("feasible", "fall", "com_err_max_m", "com_err_mean_m", "yaw_err_max_deg", "orientation_err_max_deg",
        "foot_err_mean_m", "torque_saturation", "slip_max_m", "body_contact_fraction", "start_body_penetration_m",
        "steps_per_wall_s", "steps_per_cpu_s")


def _args():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenarios", nargs="+", default=["turn360", "figure8", "straight"],
                    choices=sorted(scenarios.SCENARIOS))
    ap.add_argument("--compare-pd", action="store_true", help="also track with the joint-PD-only baseline")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--report-only", action="store_true", help="rewrite physics.md from physics.json")
    ap.add_argument("--fresh", action="store_true",
                    help="drop the scenarios of an earlier run (default: results/physics.json is updated)")
    return ap.parse_args()


def plan_feasibility(frames) -> dict:
    m = feasibility.motion_from_frames([f.base_pos for f in frames], [f.base_quat for f in frames],
                                       [f.feet_pos for f in frames], [f.contacts for f in frames])
    s = feasibility.evaluate(m).summary()
    c = np.array([f.contacts for f in frames])
    return dict(srb_feasible_moving=s["feasible_fraction_moving"], flight_frames=int((~c.any(1)).sum()),
                frames=len(frames))


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def main() -> int:
    a = _args()
    a.out.mkdir(parents=True, exist_ok=True)
    old = a.out / "physics.json"
    results = {} if a.fresh or not old.exists() else json.loads(old.read_text())
    t0 = time.perf_counter()
    for name in ([] if a.report_only else a.scenarios):
        tp = time.perf_counter()
        sc = scenarios.make(name)
        plan_s = time.perf_counter() - tp
        entry = dict(description=sc.description, target=sc.target, plan=plan_feasibility(sc.frames), plan_s=plan_s,
                     command=f"python benchmarks/physics_bench.py --scenarios {name}"
                             f"{' --compare-pd' if a.compare_pd else ''}", machine=machine())
        for ctl in (("qp", "pd") if a.compare_pd else ("qp",)):
            res = physics.track(sc.frames, scene=sc.scene, config=physics.TrackConfig(controller=ctl))
            rep = {k: v for k, v in res.report.items() if k != "config"}
            entry[ctl] = rep
            if ctl == "qp":
                tracking_plot(res, a.out / f"physics_{name}.png", f"{name} ({ctl})")
            print(name, ctl, json.dumps({k: rep[k] for k in COLS + ("fall_time_s", "fall_reason")}), flush=True)
        results[name] = entry
    total = time.perf_counter() - t0
    write_text((a.out / "physics.json"), json.dumps(results, indent=1, default=str))
    write_text((a.out / "physics.md"), report(results, a, total))
    print(a.out / "physics.md")
    return 0


def report(results: dict, a, total: float) -> str:
    first = next(iter(results.values()))
    phys = first["qp"]["physics"]
    runs = sorted({(e.get("command", ""), e.get("machine", "")) for e in results.values()})
    L = ["# Physics tracking benchmark", "",
         "Made by " + "; ".join(f"`{c}` on {m}" for c, m in runs) + f" (the last run {total:.0f} s).", "",
         "The machine was shared (load average ~10-18 on its 2 cores): steps per CPU second is the speed of "
         "one robot on one core; per wall second is what the shared machine gave.", "",
         "Plans from the shipped model (`armp_nav.physics.scenarios`), tracked by `armp_nav.physics.track` "
         "with the default `TrackConfig`. Physics: " + "; ".join(f"{k} {v}" for k, v in phys.items()) + ".", "",
         "A run is *feasible* when the robot never falls (trunk > 0.15 m below the plan, tilt > 40 deg, or a "
         "non-foot link on the ground: a contact whose scene normal is within 45 deg of vertical) and its COM "
         "stays within 0.10 m of the plan. A non-foot link against a wall, riser or box side is a body contact "
         "(`body_contact_fraction`: the fraction of physics steps with one), not a fall.", "",
         "| scenario | controller | plan SRB-feasible (moving) | plan flight frames | "
         + " | ".join(COLS) + " | fall |", "|" + "---|" * (len(COLS) + 5)]
    for name, e in results.items():
        for ctl in ("qp", "pd"):
            if ctl not in e:
                continue
            r = e[ctl]
            r.setdefault("body_contact_fraction", float("nan"))  # runs before the ground / wall split
            r.setdefault("start_body_penetration_m", float("nan"))
            fall = f"{r['fall_time_s']:.2f} s: {r['fall_reason']}" if r["fall"] else ""
            L.append(f"| {name} | {ctl} | {e['plan']['srb_feasible_moving']:.3f} | {e['plan']['flight_frames']} | "
                     + " | ".join(_fmt(r[k]) for k in COLS) + f" | {fall} |")
    L.append("")
    for name, e in results.items():
        L += [f"## {name}", "", f"{e['description']}; target: {e['target']} and no fall.", "",
              f"![{name}](physics_{name}.png)", ""]
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    sys.exit(main())
