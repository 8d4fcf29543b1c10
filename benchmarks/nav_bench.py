"""The navigation benchmark over every shipped episode set, ARMP against teleport.

    python benchmarks/nav_bench.py                      # runs both (about 6 min on 2 cores), writes results
    python benchmarks/nav_bench.py --from-json          # re-renders from the last runs' JSON
    nice -n 10 python benchmarks/nav_bench.py --physics  # ARMP motion tracked in pybullet (hours; resumable)

Each motion runs ``armp-nav benchmark nav --episodes scenes/episodes/*/*.json.gz
--motion M --out benchmarks/results/navbench_M.json`` (the built-in oracle agent,
0.5 s steps, 0.5 m/s waypoints, feasibility measured on every frame), and the two
summaries go side by side to ``benchmarks/results/navbench.md``.

``--physics`` runs the ARMP motion of every episode again with ``NavBenchConfig(physics=True)``:
the robot's recorded 30 Hz motion is tracked by the Aliengo in pybullet
(:mod:`armp_nav.physics.episode`). One episode at a time, interleaved over the episode
files (a partial run covers every split), each result appended to
``results/navbench_physics.jsonl`` as it finishes (a rerun skips the episodes already
there: the run is resumable), a line per episode with the load average in
``results/navbench_physics.log``; the table goes to ``results/navbench_physics.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _machine import write_text  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
MOTIONS = ("armp", "teleport")
COLUMNS = (  # (summary key, header, format)
    ("episodes", "episodes", "{:.0f}"),
    ("success", "success", "{:.3f}"),
    ("spl", "SPL", "{:.3f}"),
    ("soft_spl", "soft SPL", "{:.3f}"),
    ("time_to_goal_s", "time to goal s", "{:.1f}"),
    ("path_length_ratio", "path / geodesic", "{:.3f}"),
    ("collisions", "collisions / episode", "{:.1f}"),
    ("feasible_fraction", "feasible (moving frames)", "{:.3f}"),
    ("max_slip_cm", "max stance slip cm", "{:.1f}"),
    ("body_collision_fraction", "body collision frames", "{:.3f}"),
    ("guard_events", "guard events / episode", "{:.1f}"),
    ("wall_s", "wall s / episode", "{:.2f}"),
)


def run(motion: str) -> None:
    files = sorted(str(p) for p in (ROOT / "scenes" / "episodes").glob("*/*.json.gz"))
    cmd = [sys.executable, "-m", "armp_nav.cli", "benchmark", "nav", "--episodes", *files, "--motion", motion,
           "--out", str(RESULTS / f"navbench_{motion}.json")]
    subprocess.run(cmd, check=True, cwd=ROOT)


def render() -> str:
    data = {m: json.loads((RESULTS / f"navbench_{m}.json").read_text()) for m in MOTIONS
            if (RESULTS / f"navbench_{m}.json").exists()}
    n = {m: len(d["episodes"]) for m, d in data.items()}
    lines = ["# Navigation benchmark: ARMP motion against teleport", "",
             "`python benchmarks/nav_bench.py` = `armp-nav benchmark nav --episodes scenes/episodes/*/*.json.gz "
             "--motion armp|teleport --out benchmarks/results/navbench_<motion>.json` "
             f"({', '.join(f'{m}: {k} episodes' for m, k in n.items())}); "
             f"{platform.machine()}, {os.cpu_count()} CPUs (shared), Python {platform.python_version()}.", "",
             "The oracle agent (`armp_nav.navbench.oracle_agent`) follows the navmesh's shortest path as waypoints "
             "(0.8 m lookahead, 0.5 m/s, 0.5 s steps, at most 400 steps), so the table measures the motion layer. "
             "Means over episodes; `max stance slip` is the mean of each episode's largest slip; feasible = "
             "friction-pyramid forces exist for the SRBD acceleration and the legs reach, over the frames in which "
             "the base moves; body collision frames = trunk, hips, thighs or calves more than 1 cm inside the scene "
             "(pybullet, every 3rd frame).", ""]
    for split in ("all", "same_floor", "cross_floor"):
        lines += [f"## {split}", "", "| motion | " + " | ".join(h for _, h, _ in COLUMNS) + " |",
                  "|---|" + "---|" * len(COLUMNS)]
        for m, d in data.items():
            row = d["summary"].get(split)
            if row:
                lines.append(f"| {m} | " + " | ".join(f.format(row.get(k, float("nan"))) for k, _, f in COLUMNS) + " |")
        lines.append("")
    return "\n".join(lines)


PHYSICS_JSONL = RESULTS / "navbench_physics.jsonl"
PHYSICS_COLUMNS = (
    ("episodes", "episodes", "{:.0f}"),
    ("success", "plan success", "{:.3f}"),
    ("physics_success", "tracked to the goal, no fall", "{:.3f}"),
    ("physics_no_fall", "no fall", "{:.3f}"),
    ("physics_feasible", "no fall and COM err <= 10 cm", "{:.3f}"),
    ("physics_com_err_max_m", "max COM err m", "{:.3f}"),
    ("physics_com_err_mean_m", "mean COM err m", "{:.3f}"),
    ("physics_foot_err_mean_m", "mean foot err m", "{:.3f}"),
    ("feasible_fraction", "SRB feasible (moving frames)", "{:.3f}"),
    ("body_collision_fraction", "body collision frames", "{:.3f}"),
    ("physics_steps_per_cpu_s", "physics steps / CPU s", "{:.0f}"),
)


def _interleaved(limit: int | None = None) -> list:
    from armp_nav.sim import episodes as ep

    files = sorted((ROOT / "scenes" / "episodes").glob("*/*.json.gz"))
    lists = [[(f.parent.name + "/" + f.name, e) for e in ep.read(f)[:limit]] for f in files]
    out = []
    for k in range(max(len(x) for x in lists)):
        out += [x[k] for x in lists if k < len(x)]
    return out


def run_physics(limit: int | None = None) -> None:
    """Every shipped episode with ARMP motion tracked in pybullet; resumable (see module docstring)."""
    import dataclasses
    import time

    import gymnasium as gym

    from armp_nav import navbench, scenes
    from armp_nav.collision import CollisionChecker
    from navmesh.raycast import SurfaceHeights

    cfg = navbench.NavBenchConfig(motion="armp", physics=True)
    done = set()
    if PHYSICS_JSONL.exists():
        for line in PHYSICS_JSONL.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                done.add((r["file"], r["episode_id"]))
    todo = [(f, e) for f, e in _interleaved(limit) if (f, e.episode_id) not in done]
    log = open(RESULTS / "navbench_physics.log", "a")
    log.write(f"# {time.strftime('%Y-%m-%d %H:%M:%S')} start: {len(done)} done, {len(todo)} to run; "
              f"{dataclasses.asdict(cfg)}\n")
    log.flush()
    envs: dict = {}
    try:
        for k, (f, e) in enumerate(todo):
            if e.scene_id not in envs:
                mesh = scenes.load(e.scene_id)
                env = gym.make("armp_nav/PointNav-v0", scene=e.scene_id, motion="armp", action_mode="waypoint",
                               time_step=cfg.time_step, waypoint_speed=cfg.speed,
                               waypoint_range=max(1.0, 1.5 * cfg.lookahead),
                               sensors=("pointgoal_with_gps_compass", "proprio"), max_episode_steps=cfg.max_steps)
                envs[e.scene_id] = (env, SurfaceHeights(mesh).below, CollisionChecker(mesh), mesh)
            env, surface, col, mesh = envs[e.scene_id]
            r = navbench.run_episode(env, e, cfg, surface=surface, collisions=col, physics_scene=mesh)
            r["file"] = f
            r["load_avg_1min"] = os.getloadavg()[0]
            with open(PHYSICS_JSONL, "a") as out:
                out.write(json.dumps(r, default=str) + "\n")
            log.write(f"{time.strftime('%H:%M:%S')} {len(done) + k + 1}/{len(done) + len(todo)} {f} #{e.episode_id}: "
                      f"plan success {r['success']:.0f}, tracked to goal {r['physics_success']:.0f}, "
                      f"fall {r['physics_fall_reason'] or '-'} at {r['physics_fall_time_s']:.2f} s / "
                      f"{r['physics_seconds']:.1f} s, COM err max {r['physics_com_err_max_m']:.3f} m, "
                      f"{r['physics_steps_per_cpu_s']:.0f} steps/CPU s, {r['wall_s']:.0f} s wall, "
                      f"load {r['load_avg_1min']:.1f}\n")
            log.flush()
    finally:
        for env, _, col, _ in envs.values():
            env.close()
            col.close()
        log.close()


def attribute(r: dict) -> str:
    """What in the plan a failed episode's fall follows (first that applies), from the
    plan audit of the second before the fall (``physics_plan_*``)."""
    if r.get("physics_start_body_penetration_m", 0.0) > 0.005:
        return "starts with the body inside the scene"
    if "physics_plan_flight_before_fall" not in r:
        return "not audited"
    if r["physics_plan_flight_before_fall"] > 0:
        return "planned flight (no foot down) in the second before"
    if r["physics_plan_torque_ratio_before_fall"] > 1.0:
        return "plan needs more than the joint torque limit"
    if r["physics_plan_force_residual_before_fall_N"] > 21.0 or r["physics_plan_torque_residual_before_fall_Nm"] > 10.0:
        return "plan's wrench not supportable by its stance feet"
    return "no plan defect found (tracker or contact)"


def render_physics() -> str:
    from armp_nav import navbench

    rows = [json.loads(x) for x in PHYSICS_JSONL.read_text().splitlines() if x.strip()]
    audit_file = RESULTS / "navbench_physics_audit.jsonl"  # the plan audit of rows run before the runner made it
    if audit_file.exists():
        extra = {(a["file"], a["episode_id"]): a for a in map(json.loads, audit_file.read_text().splitlines())}
        for r in rows:
            for k, v in extra.get((r["file"], r["episode_id"]), {}).items():
                r.setdefault(k, v)
    summary = navbench.summarize(rows)
    for name, grp in [("all", rows)] + [(s, [r for r in rows if r["split"] == s]) for s in ("same_floor", "cross_floor")]:
        if name in summary:
            summary[name]["physics_com_err_max_m"] = float(np.nanmax([r["physics_com_err_max_m"] for r in grp]))
    total = len(_interleaved())
    loads = [r["load_avg_1min"] for r in rows]
    lines = ["# Navigation benchmark: ARMP motion tracked in pybullet physics", "",
             f"`nice -n 10 python benchmarks/nav_bench.py --physics`: {len(rows)} of the {total} shipped episodes "
             f"(interleaved over the episode files); {platform.machine()}, {os.cpu_count()} CPUs (shared, 1-min load "
             f"average {min(loads):.1f}-{max(loads):.1f} during the run), Python {platform.python_version()}.", "",
             "Each episode: the oracle agent with ARMP motion (as `benchmarks/nav_bench.py`), its recorded 30 Hz "
             "frames tracked by the Aliengo in pybullet (`armp_nav.physics.track`, default `TrackConfig`: 1 kHz, "
             "12 joint motors clipped to 44.4 N m, no external force). *Tracked to the goal*: every planned frame "
             "tracked without a fall and the trunk ends within the success distance (0.2 m) of the goal; a fall is "
             "the trunk 0.15 m below the plan, tilted past 40 degrees or a non-foot link on the ground. Means over "
             "episodes (max COM err: the largest over the episodes).", ""]
    for split in ("all", "same_floor", "cross_floor"):
        row = summary.get(split)
        if not row:
            continue
        lines += [f"## {split}", "", "| " + " | ".join(h for _, h, _ in PHYSICS_COLUMNS) + " |",
                  "|" + "---|" * len(PHYSICS_COLUMNS),
                  "| " + " | ".join(f.format(row.get(k, float("nan"))) for k, _, f in PHYSICS_COLUMNS) + " |", ""]
    reasons: dict = {}
    for r in rows:
        if not r["physics_no_fall"]:
            key = r["physics_fall_reason"] or "COM error / not all frames"
            key = "trunk 0.15 m below the plan" if "below the plan" in key else key
            reasons[key] = reasons.get(key, 0) + 1
    start = [r for r in rows if r.get("physics_start_body_penetration_m", 0.0) > 0.005]
    rest = [r for r in rows if r not in start]
    lines += [f"{len(start)} of these episodes start with the robot's body more than 5 mm inside the scene (the "
              "episode's start pose, placed by the env from the navmesh point: an infeasible plan from frame 0; "
              f"tracked to the goal: {sum(r['physics_success'] for r in start):.0f}). Over the other {len(rest)}: "
              f"tracked to the goal {np.mean([r['physics_success'] for r in rest]) if rest else float('nan'):.3f}, "
              f"no fall {np.mean([r['physics_no_fall'] for r in rest]) if rest else float('nan'):.3f}.", ""]
    why: dict = {}
    for r in rows:
        if not r["physics_success"]:
            k = attribute(r) if not r["physics_no_fall"] else "no fall, but not at the goal"
            why[k] = why.get(k, 0) + 1
    if why:
        lines += ["Failed episodes by what the plan asks (`nav_bench.attribute`: the plan audit, "
                  "`armp_nav.physics.audit`, of the second before the fall; the first that applies):", "",
                  "| cause | episodes |", "|---|---|"] + [f"| {k} | {v} |" for k, v in sorted(why.items(), key=lambda x: -x[1])] + [""]
    if reasons:
        lines += ["Falls by reason: " + "; ".join(f"{k}: {v}" for k, v in sorted(reasons.items(), key=lambda x: -x[1]))
                  + ".", ""]
    lines += ["| episode file | id | plan success | tracked to goal | fall | COM err max m | seconds |",
              "|---|---|---|---|---|---|---|"]
    for r in rows:
        fall = f"{r['physics_fall_time_s']:.2f} s: {r['physics_fall_reason']}" if not r["physics_no_fall"] else ""
        lines.append(f"| {r['file']} | {r['episode_id']} | {r['success']:.0f} | {r['physics_success']:.0f} | {fall} | "
                     f"{r['physics_com_err_max_m']:.3f} | {r['physics_seconds']:.1f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--from-json", action="store_true", help="only re-render benchmarks/results/navbench.md")
    ap.add_argument("--physics", action="store_true",
                    help="track the ARMP motion in pybullet (resumable; results/navbench_physics.*)")
    ap.add_argument("--limit", type=int, default=None, help="with --physics: the first N episodes of each file")
    args = ap.parse_args()
    if args.physics:
        if not args.from_json:
            run_physics(args.limit)
        text = render_physics()
        write_text(RESULTS / "navbench_physics.md", text)
        print(text)
        return
    if not args.from_json:
        for m in MOTIONS:
            run(m)
    text = render()
    write_text((RESULTS / "navbench.md"), text)
    print(text)


if __name__ == "__main__":
    main()
