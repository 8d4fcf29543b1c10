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
    ap.add_argument("--speed", action="store_true",
                    help="only the speed check: 3 s of standing tracked on a plane and in the apartment mesh, against "
                         "bare pybullet stepping with the same reads, in the same run (results/physics_speed.md)")
    ap.add_argument("--diagnose-only", action="store_true",
                    help="recompute only the plan diagnoses (audit, body collisions) of the scenarios in physics.json "
                         "(the planner is deterministic: the same plans) and rewrite physics.md")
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


def diagnose(sc, rep: dict) -> dict:
    """Why a run fails, asked of the plan alone: the audit (:mod:`armp_nav.physics.audit`:
    wrench residuals, the least possible joint torque, ballistic flight) and the planned
    body's penetration into the scene (:class:`armp_nav.collision.CollisionChecker`, every
    frame), over the whole plan and over the second before the fall."""
    from armp_nav.physics.audit import audit

    a = audit(sc.frames)
    out = dict(audit_all=a.summary())
    t_fall = rep.get("fall_time_s")
    if t_fall is not None:
        out["audit_before_fall"] = a.summary(t_fall - 1.0, t_fall + 0.1)
    if sc.scene is not None:
        from armp_nav.collision import CollisionChecker

        col = CollisionChecker(sc.scene)
        try:
            m = feasibility.motion_from_frames([f.base_pos for f in sc.frames], [f.base_quat for f in sc.frames],
                                               [f.feet_pos for f in sc.frames], [f.contacts for f in sc.frames])
            c = col.check(m, stride=1)
        finally:
            col.close()
        d = np.asarray(c["depth"])
        t = np.asarray(c["frames"]) / 30.0
        out["body_collision_frames"] = float(np.mean(d > 0.01))
        out["body_depth_max_m"] = float(d.max(initial=0.0))
        if t_fall is not None:
            k = (t >= t_fall - 1.0) & (t <= t_fall + 0.1)
            if k.any():
                i = int(np.flatnonzero(k)[np.argmax(d[k])])
                out["body_depth_before_fall_m"] = float(d[i])
                out["body_depth_before_fall_link"] = c["link"][i]
                out["body_depth_before_fall_t"] = float(t[i])
    return out


def why(e: dict) -> str:
    """One line: what in the plan makes the run fail (from :func:`diagnose`)."""
    d, r = e.get("diagnosis"), e["qp"]
    if not d or not r["fall"]:
        return ""
    parts = []
    b = d.get("audit_before_fall", {})
    if d.get("body_depth_before_fall_m", 0) > 0.005:
        parts.append(f"planned {d['body_depth_before_fall_link']} {100 * d['body_depth_before_fall_m']:.1f} cm inside "
                     f"the scene at {d['body_depth_before_fall_t']:.2f} s")
    if b.get("flight_frames"):
        parts.append(f"{b['flight_frames']} flight frames, COM not ballistic by up to {b['flight_acc_error_max']:.1f} "
                     "m/s^2")
    if b.get("torque_ratio_max", 0) > 1:
        parts.append(f"joint torque >= {b['torque_ratio_max']:.2f} x the limit needed")
    if b.get("force_residual_max_N", 0) > 20:
        parts.append(f"wrench residual {b['force_residual_max_N']:.0f} N / {b['torque_residual_max_Nm']:.0f} N m")
    return "; ".join(parts) or "no plan defect found in the second before the fall"


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def speed(out: Path) -> None:
    """Physics steps per CPU / wall second of the tracker and of bare pybullet stepping
    (zero torques, the same state and contact reads), back to back, with the load average."""
    import os

    from armp_nav import scenes
    from armp_nav.physics.world import World
    from armp_nav.robot import aliengo, leg_ik

    r = aliengo()
    z0 = r.standing_height + r.foot_radius
    L = ["# Physics speed", "", f"`python benchmarks/physics_bench.py --speed` on {machine()}; 1-min load average "
         f"{os.getloadavg()[0]:.1f} before.", "", "| scene | tracker steps / CPU s | tracker steps / wall s | "
         "bare pybullet steps / CPU s | tracker / bare |", "|---|---|---|---|---|"]
    for name, xy in ((None, (0.0, 0.0)), ("apartment", (15.0, 7.4))):
        T = 91
        base = np.tile([xy[0], xy[1], z0], (T, 1))
        feet = np.tile(r.nominal_feet, (T, 1, 1)) + base[:, None]
        feet[..., 2] = r.foot_radius
        d = dict(t=np.arange(T) / 30.0, base_pos=base, base_quat=np.tile([0.0, 0, 0, 1], (T, 1)), feet_pos=feet,
                 contacts=np.ones((T, 4), bool), joint_angles=np.array([leg_ik(f - b[None]) for f, b in zip(feet, base)]))
        scene = None if name is None else scenes.load(name)
        physics.track({k: v[:5] for k, v in d.items()})  # warm: the compiled controller loads from its cache
        rep = physics.track(d, scene=scene).report
        with World(scene) as w:
            w.place(base[0], d["base_quat"][0], d["joint_angles"][0])
            c0 = time.process_time()
            for _ in range(3000):
                w.step(np.zeros(12))
                w.contacts()
                w.raw_state()
            bare = 3000 / (time.process_time() - c0)
        L.append(f"| {name or 'plane'} | {rep['steps_per_cpu_s']:.0f} | {rep['steps_per_wall_s']:.0f} | {bare:.0f} | "
                 f"{rep['steps_per_cpu_s'] / bare:.2f} |")
    L += ["", f"1-min load average {os.getloadavg()[0]:.1f} after. Target: >= 1,000 physics steps per second on "
          "one core (real time at 1 kHz): per CPU second is that; per wall second is what the shared machine gave."]
    write_text(out / "physics_speed.md", "\n".join(L) + "\n")
    print("\n".join(L))


def main() -> int:
    a = _args()
    a.out.mkdir(parents=True, exist_ok=True)
    if a.speed:
        speed(a.out)
        return 0
    old = a.out / "physics.json"
    results = {} if a.fresh or not old.exists() else json.loads(old.read_text())
    t0 = time.perf_counter()
    if a.diagnose_only:
        for name, e in results.items():
            e["diagnosis"] = diagnose(scenarios.make(name), e["qp"])
            print(name, why(e), flush=True)
    for name in ([] if a.report_only or a.diagnose_only else a.scenarios):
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
        entry["diagnosis"] = diagnose(sc, entry["qp"])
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
    rows = [(n, e) for n, e in results.items() if why(e)]
    if rows:
        L += ["## Why the failing runs fail: the plans", "",
              "Asked of each plan alone (`physics_bench.diagnose`: `armp_nav.physics.audit` and "
              "`armp_nav.collision.CollisionChecker` over the planned frames), in the second before the fall. "
              "Whole plan: the fraction of frames the audit finds physically possible (SRB wrench from pushing "
              "forces in the friction pyramids, a joint-torque distribution within 44.4 N m, ballistic flight) and "
              "of frames with the planned body > 1 cm inside the scene.", "",
              "| scenario | fall | what the plan asks, before the fall | plan frames possible | plan body-collision frames |",
              "|---|---|---|---|---|"]
        for n, e in rows:
            d = e["diagnosis"]
            L.append(f"| {n} | {e['qp']['fall_time_s']:.2f} s: {e['qp']['fall_reason']} | {why(e)} | "
                     f"{d['audit_all']['possible_fraction']:.3f} | "
                     + (f"{d['body_collision_frames']:.3f} |" if "body_collision_frames" in d else "- |"))
        L.append("")
    for name, e in results.items():
        L += [f"## {name}", "", f"{e['description']}; target: {e['target']} and no fall.", "",
              f"![{name}](physics_{name}.png)", ""]
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    sys.exit(main())
