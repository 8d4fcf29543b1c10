"""ARMP planner benchmark: path following, velocity tracking, turning, robustness, speed.

Runs the planner (the shipped model unless ``--model``) and writes
``benchmarks/results/armp.md`` with PNGs beside it:

* path following through ``apartment`` (navmesh ``find_path`` from the sidecar's start
  to ``simple_nav``, ``PathCommand``): max COM deviation from the path (paper 15.1 cm);
* a stepped forward-velocity profile on flat ground: max error of the base's forward
  velocity after 1 s of settling in each step, raw and averaged over 0.5 s (paper 0.065 m/s);
* a 360-degree turn on the spot (yaw-rate command): yaw reached, drift;
* climbing the house's 8 x 0.21 m stairs (``find_path`` start -> upper_room, ``PathCommand``;
  feet on the scene's surface, ``reset(scene=...)``), stance feet checked against the real treads;
* walking at the corridor's 0.2 x 0.4 m obstacle from 3 approach distances: crossed?
  feet or trunk inside the obstacle?
* random commands (``--random-minutes``, default 10) in apartment: divergence checks
  (base height range, NaN) and guard events;
* speed of the whole ``planner.step`` (targets, navmesh, blending, features, network,
  IK): frames/s for 1 robot (a velocity command, and a PathCommand of 4,000 points) and
  robot-frames/s for 256 batched, in apartment.

    python benchmarks/armp_bench.py                          # everything, shipped model
    python benchmarks/armp_bench.py --model /tmp/m.safetensors --out /tmp/armp.md --random-minutes 0.5

BLAS and torch threads are set to ``--threads`` (default 1: this box's 2 cores are shared)
before numpy loads.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _args():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", default=None, help="model file (default: the shipped one)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "armp.md"))
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--speed", type=float, default=0.3, help="path-following speed, m/s")
    ap.add_argument("--random-minutes", type=float, default=10.0)
    ap.add_argument("--speed-threads", type=int, nargs="+", default=[1, 2],
                    help="torch thread counts for the batched speed runs (numpy stays at --threads)")
    ap.add_argument("--jump-distances", type=float, nargs="+", default=[0.6, 1.2, 2.0],
                    help="approach distances (m) of the obstacle runs")
    ap.add_argument("--jump-speed", type=float, default=0.3, help="approach speed (m/s) of the obstacle runs")
    ap.add_argument("--jump-command", choices=["velocity", "path"], default="velocity",
                    help="obstacle runs under a VelocityCommand or a PathCommand along the corridor")
    ap.add_argument("--no-jump-target", action="store_true", help="obstacle runs with ARMPConfig(jump=False)")
    ap.add_argument("--skip", nargs="*", default=[],
                    choices=["path", "velocity", "turn", "stairs", "jump", "random", "speed"])
    return ap.parse_args()


ARGS = _args() if __name__ == "__main__" else None
if ARGS is not None:
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(ARGS.threads)
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import armp_nav  # noqa: E402
from armp_nav import scenes  # noqa: E402
from armp_nav.motion.planner import ARMP  # noqa: E402
from armp_nav.robot import aliengo  # noqa: E402
from _machine import write_text  # noqa: E402


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _navmesh(name: str):
    import navmesh

    return navmesh.NavMesh.load(scenes.SCENES_DIR / f"{name}.navmesh")


def com_of(frame) -> np.ndarray:
    """(3,) whole-body COM (nominal-stance composite offset in the trunk frame)."""
    from armp_nav.geometry import quat_to_matrix

    return frame.base_pos + quat_to_matrix(frame.base_quat) @ aliengo().com_offset


def dist_to_polyline(p: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """(n,) planar distance of points (n, 2) to the polyline (m, 2)."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    L2 = np.maximum((ab ** 2).sum(1), 1e-12)
    u = np.clip(((p[:, None] - a[None]) * ab[None]).sum(-1) / L2, 0, 1)
    q = a[None] + u[..., None] * ab[None]
    return np.linalg.norm(q - p[:, None], axis=-1).min(1)


# ----------------------------------------------------------------------------- path following
def bench_path(model, out_dir: Path, speed: float) -> dict:
    nm = _navmesh("apartment")
    info = scenes.load_info("apartment")
    start = np.array(info["start"]["position"], float)
    goal = np.array(info["goals"]["simple_nav"], float)
    path = nm.find_path(start, goal)
    pts = path.points
    planner = ARMP.load(model)
    planner.reset(position=start, yaw=info["start"]["yaw"], navmesh=nm)
    cmd = armp_nav.PathCommand(pts, speed=speed)
    coms, bases, guards = [], [], []
    max_frames = int((path.geodesic_distance / max(speed, 1e-3) * 2.0 + 20) * 30)
    reached = None
    t0 = time.perf_counter()
    for k in range(max_frames):
        f = planner.step(cmd)
        coms.append(com_of(f))
        bases.append(f.base_pos.copy())
        guards.append(f.guard_events)
        if np.linalg.norm(f.base_pos[:2] - goal[:2]) < 0.2 and reached is None:
            reached = f.t
            break
    wall = time.perf_counter() - t0
    coms = np.array(coms)
    dev = dist_to_polyline(coms[:, :2], pts[:, :2])
    res = dict(path_m=float(path.geodesic_distance), frames=len(coms), reached_s=reached,
               final_dist_m=float(np.linalg.norm(coms[-1, :2] - goal[:2])), max_dev_cm=float(dev.max() * 100),
               mean_dev_cm=float(dev.mean() * 100), p95_dev_cm=float(np.percentile(dev, 95) * 100),
               guard=f.guard, sim_s=float(f.t), wall_s=wall, speed=speed)
    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 6.4))
    img = nm.get_topdown_view(0.05, 0.0)
    ax.imshow(img, origin="upper", extent=nm.topdown_extent(0.05), cmap="Greys", alpha=0.35)
    ax.plot(pts[:, 0], pts[:, 1], "-", color="#d62728", lw=2, label="navmesh path (target)")
    sc = ax.scatter(coms[:, 0], coms[:, 1], c=dev * 100, s=2, cmap="viridis", label="COM (colour: deviation, cm)",
                    zorder=3)
    fig.colorbar(sc, ax=ax, label="COM deviation [cm]", shrink=0.7)
    worst = int(np.argmax(dev))
    ax.plot(*coms[worst, :2], "x", color="k", ms=10, label=f"max deviation {dev.max() * 100:.1f} cm")
    ax.plot(*start[:2], "o", color="#2ca02c", ms=8, label="start")
    ax.plot(*goal[:2], "*", color="#ff7f0e", ms=13, label="goal")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(f"ARMP following a navmesh path through apartment at {speed} m/s")
    fig.tight_layout()
    fig.savefig(out_dir / "armp_path.png", dpi=110)
    plt.close(fig)
    return res


# ----------------------------------------------------------------------------- velocity steps
PROFILE = ((2.0, 0.0), (4.0, 0.2), (4.0, 0.4), (4.0, 0.1), (4.0, 0.3), (4.0, 0.0))


def _forward_velocity(frames) -> np.ndarray:
    from armp_nav.geometry import quat_to_matrix
    from armp_nav.motion.frames import heading_of

    q = np.array([f.base_quat for f in frames])
    yaw = heading_of(quat_to_matrix(q))
    v = np.array([f.base_vel for f in frames])
    return np.cos(yaw) * v[:, 0] + np.sin(yaw) * v[:, 1]


def bench_velocity(model, out_dir: Path) -> dict:
    planner = ARMP.load(model)
    planner.reset(position=(0.0, 0.0, 0.0), yaw=0.0)
    frames, cmd_v = [], []
    for dur, v in PROFILE:
        for _ in range(int(round(dur * 30))):
            frames.append(planner.step(armp_nav.VelocityCommand(v, 0.0, 0.0)))
            cmd_v.append(v)
    cmd_v = np.array(cmd_v)
    vf = _forward_velocity(frames)
    w = 15
    avg = np.convolve(vf, np.ones(w) / w, mode="same")
    t = np.arange(len(vf)) / 30.0
    settled = np.zeros(len(vf), bool)
    t_start = 0.0
    per_step = []
    for dur, v in PROFILE:
        sel = (t >= t_start + 1.0) & (t < t_start + dur - w / 60.0)
        settled |= sel
        per_step.append(dict(cmd=v, max_err_avg=float(np.abs(avg[sel] - v).max()),
                             mean_avg=float(avg[sel].mean())))
        t_start += dur
    res = dict(max_err_raw=float(np.abs(vf - cmd_v)[settled].max()),
               max_err_avg=float(np.abs(avg - cmd_v)[settled].max()),
               rms_err_avg=float(np.sqrt(np.mean((avg - cmd_v)[settled] ** 2))), per_step=per_step,
               guard=frames[-1].guard)
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 3.8))
    ax.plot(t, cmd_v, "k--", lw=1.5, label="command vx")
    ax.plot(t, vf, color="#1f77b4", lw=0.6, alpha=0.6, label="base forward velocity")
    ax.plot(t, avg, color="#d62728", lw=1.6, label="0.5 s average")
    ax.fill_between(t, -0.05, 0.5, where=settled, color="#2ca02c", alpha=0.08, label="scored (after 1 s)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("m/s")
    ax.set_title(f"stepped velocity: max error {res['max_err_avg']:.3f} m/s (0.5 s avg), "
                 f"{res['max_err_raw']:.3f} m/s raw")
    ax.legend(fontsize=8, ncol=2)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out_dir / "armp_velocity.png", dpi=110)
    plt.close(fig)
    return res


# ----------------------------------------------------------------------------- turn on the spot
def bench_turn(model, out_dir: Path, rate: float = 0.5) -> dict:
    from armp_nav.geometry import quat_to_matrix
    from armp_nav.motion.frames import heading_of

    planner = ARMP.load(model)
    planner.reset(position=(0.0, 0.0, 0.0), yaw=0.0)
    n = int(round(2 * np.pi / rate * 30))
    fs = [planner.step(armp_nav.VelocityCommand(0.0, 0.0, rate)) for _ in range(n)]
    yaw = np.unwrap(heading_of(quat_to_matrix(np.array([f.base_quat for f in fs]))))
    xy = np.array([f.base_pos[:2] for f in fs])
    res = dict(commanded_deg=360.0, reached_deg=float(np.degrees(yaw[-1])), drift_m=float(np.linalg.norm(xy[-1])),
               max_drift_m=float(np.linalg.norm(xy, axis=1).max()), seconds=n / 30, guard=fs[-1].guard)
    plt = _plt()
    fig, axs = plt.subplots(1, 2, figsize=(9, 3.6))
    t = np.arange(n) / 30
    axs[0].plot(t, np.degrees(rate * t), "k--", label="command")
    axs[0].plot(t, np.degrees(yaw), label="ARMP heading")
    axs[0].set_xlabel("t [s]")
    axs[0].set_ylabel("yaw [deg]")
    axs[0].legend()
    axs[1].plot(xy[:, 0], xy[:, 1])
    axs[1].set_aspect("equal")
    axs[1].set_title("base xy drift [m]")
    fig.tight_layout()
    fig.savefig(out_dir / "armp_turn.png", dpi=110)
    plt.close(fig)
    return res


# ----------------------------------------------------------------------------- stairs
def bench_stairs(model, out_dir: Path, speed: float = 0.25) -> dict:
    nm = _navmesh("two_story_house")
    info = scenes.load_info("two_story_house")
    start = np.array(info["start"]["position"], float)
    goal = np.array(info["goals"]["upper_room"], float)
    path = nm.find_path(start, goal)
    planner = ARMP.load(model)
    planner.reset(position=start, yaw=info["start"]["yaw"], navmesh=nm, scene=scenes.load("two_story_house"))
    cmd = armp_nav.PathCommand(path.points, speed=speed)
    fs = []
    for _ in range(int((path.geodesic_distance / speed * 2 + 20) * 30)):
        f = planner.step(cmd)
        fs.append(f)
        if np.linalg.norm(f.base_pos[:2] - goal[:2]) < 0.25 and f.base_pos[2] > 1.68:
            break
    base = np.array([f.base_pos for f in fs])
    feet = np.array([f.feet_pos for f in fs])
    st = info["features"]["stairs"]
    on = (base[:, 0] > st["x_range"][0] - 0.5) & (base[:, 0] < st["x_range"][1] + 0.5) & \
         (base[:, 1] > st["y_range"][0] - 0.3)
    upper = base[:, 2] > 1.68 + 0.25
    # stance feet against the real treads (scene geometry, not the navmesh)
    contacts = np.array([f.contacts for f in fs])
    fx, fy, fz = feet[..., 0], feet[..., 1], feet[..., 2]
    tread = np.zeros_like(fx)
    for (x0, x1), h in zip(st["tread_x_ranges"], st["tread_heights"]):
        tread = np.where((fx >= x0) & (fx < x1), h, tread)
    tread = np.where(fx >= st["x_range"][1], st["top_z"], tread)
    on_stairs = (fy > st["y_range"][0]) & (fy < st["y_range"][1]) & (fx > st["x_range"][0] - 0.3) & \
        (fx < st["x_range"][1] + 0.3)
    guarded = np.array([f.reach_guarded for f in fs])
    depth = tread + aliengo().foot_radius - fz
    below = depth[contacts & on_stairs]
    below_free = depth[contacts & on_stairs & ~guarded]
    res = dict(path_m=float(path.geodesic_distance), reached_upper=bool(upper.any()),
               flight_frames=int((~contacts.any(1)).sum()),
               reached_goal=bool(np.linalg.norm(base[-1, :2] - goal[:2]) < 0.25 and upper[-1]),
               seconds=len(fs) / 30, max_base_z=float(base[:, 2].max()), guard=fs[-1].guard,
               final_xy=base[-1, :2].round(2).tolist(), stance_feet_on_stairs=int(below.size),
               stance_below_tread_1cm=int((below > 0.01).sum()),
               max_below_tread_cm=float(below.max() * 100) if below.size else 0.0,
               stance_below_tread_1cm_unguarded=int((below_free > 0.01).sum()),
               max_below_tread_unguarded_cm=float(below_free.max() * 100) if below_free.size else 0.0)
    plt = _plt()
    fig, axs = plt.subplots(1, 2, figsize=(11, 3.8))
    sel = on if on.any() else slice(None)
    axs[0].plot(base[sel, 0], base[sel, 2], label="base")
    for j, n in enumerate(("FR", "FL", "RR", "RL")):
        axs[0].plot(feet[sel, j, 0], feet[sel, j, 2], lw=0.7, label=f"{n} foot")
    xs = np.array([0.0] + [a for r in st["tread_x_ranges"] for a in r] + [7.0])
    zs = np.array([0.0] + [h for h in st["tread_heights"] for _ in (0, 1)] + [1.68])
    axs[0].step(xs, zs, "k", where="post", lw=1.5, label="treads")
    axs[0].set_xlim(st["x_range"][0] - 0.6, st["x_range"][1] + 0.6)
    axs[0].set_xlabel("x [m]")
    axs[0].set_ylabel("z [m]")
    axs[0].legend(fontsize=7)
    axs[0].set_title("stairs: base and feet heights")
    axs[1].plot(np.arange(len(base)) / 30, base[:, 2])
    axs[1].set_xlabel("t [s]")
    axs[1].set_ylabel("base z [m]")
    axs[1].set_title(f"reached upper floor: {res['reached_upper']}, goal: {res['reached_goal']}")
    fig.tight_layout()
    fig.savefig(out_dir / "armp_stairs.png", dpi=110)
    plt.close(fig)
    return res


# ----------------------------------------------------------------------------- obstacle
def _inside(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.all((p > lo) & (p < hi), axis=-1)


def bench_jump(model, out_dir: Path, distances=(0.6, 1.2, 2.0), speed: float = 0.3, command: str = "velocity",
               jump_target: bool = True) -> dict:
    from armp_nav.geometry import quat_to_matrix
    from armp_nav.motion.planner import ARMPConfig

    nm = _navmesh("obstacle_corridor")
    ob = scenes.load_info("obstacle_corridor")["features"]["obstacle"]
    r = aliengo()
    lo = np.array([ob["x"][0], ob["y"][0], 0.0])
    hi = np.array([ob["x"][1], ob["y"][1], ob["height"]])
    # trunk collision box sampled on its surface (body frame)
    g = np.stack(np.meshgrid(*[np.linspace(-0.5, 0.5, 5)] * 3, indexing="ij"), -1).reshape(-1, 3)
    g = g[np.abs(g).max(1) >= 0.5] * r.trunk_size
    out = []
    scene = scenes.load("obstacle_corridor")
    import trimesh

    from armp_nav.collision import CollisionChecker

    box = CollisionChecker(trimesh.creation.box(bounds=np.array([lo, hi])))  # the obstacle alone
    plt = _plt()
    fig, axs = plt.subplots(len(distances), 1, figsize=(9, 2.6 * len(distances)), sharex=True)
    for ax, d in zip(np.atleast_1d(axs), distances):
        x0 = ob["x"][0] - d
        planner = ARMP.load(model, config=ARMPConfig(jump=jump_target))
        planner.reset(position=(x0, 0.0, 0.0), yaw=0.0, navmesh=nm, scene=scene)
        cmd = (armp_nav.VelocityCommand(speed, 0.0, 0.0) if command == "velocity" else
               armp_nav.PathCommand(np.array([[x0, 0.0, 0.0], [ob["x"][1] + 3.0, 0.0, 0.0]]), speed))
        fs = [planner.step(cmd) for _ in range(int((d + 0.4 + 1.5) / speed * 30))]
        base = np.array([f.base_pos for f in fs])
        feet = np.array([f.feet_pos for f in fs])
        R = quat_to_matrix(np.array([f.base_quat for f in fs]))
        trunk = base[:, None] + np.einsum("tij,kj->tki", R, g)
        feet_in = _inside(feet, lo, hi - [0, 0, 0.0] + [0, 0, r.foot_radius - 0.01])
        trunk_in = _inside(trunk, lo, hi)
        crossed = bool(base[-1, 0] > ob["x"][1] + 0.3)
        # the whole robot (URDF collision shapes posed by the frame's joints) against the box
        clear = {"toe": np.inf, "body": np.inf}
        for f in fs:
            box.pose(f.base_pos, f.base_quat, f.joint_angles)
            clear["toe"] = min(clear["toe"], box.clearance(max_distance=0.3, body=False)[0])
            clear["body"] = min(clear["body"], box.clearance(max_distance=0.3, toes=False)[0])
        flight = np.array([not np.any(f.contacts) for f in fs])
        out.append(dict(distance_m=d, crossed=crossed, foot_frames_inside=int(feet_in.any(1).sum()),
                        flight_frames=int(flight.sum()), jumping_frames=int(sum(bool(f.jumping) for f in fs)),
                        trunk_frames_inside=int(trunk_in.any(1).sum()), max_base_z=float(base[:, 2].max()),
                        min_toe_clearance_cm=float(100 * clear["toe"]), min_body_clearance_cm=float(100 * clear["body"]),
                        final_x=float(base[-1, 0]), guard=fs[-1].guard))
        ax.fill_between([ob["x"][0], ob["x"][1]], 0, ob["height"], color="#d62728", alpha=0.4, label="obstacle")
        ax.plot(base[:, 0], base[:, 2], "k", label="base")
        for j in range(4):
            ax.plot(feet[:, j, 0], feet[:, j, 2], lw=0.7)
        ax.set_ylabel("z [m]")
        ax.set_title(f"start {d} m before: crossed {crossed}, min clearance toes {100 * clear['toe']:.1f} cm, "
                     f"legs/trunk {100 * clear['body']:.1f} cm, {out[-1]['flight_frames']} frames in the air",
                     fontsize=9)
    np.atleast_1d(axs)[-1].set_xlabel("x [m]")
    fig.tight_layout()
    fig.savefig(out_dir / "armp_jump.png", dpi=110)
    plt.close(fig)
    box.close()
    return dict(runs=out, speed=speed, command=command, jump_target=jump_target)


# ----------------------------------------------------------------------------- random commands
def bench_random(model, minutes: float, seed: int = 0) -> dict:
    nm = _navmesh("apartment")
    info = scenes.load_info("apartment")
    planner = ARMP.load(model)
    planner.reset(position=info["start"]["position"], yaw=0.0, navmesh=nm)
    rng = np.random.default_rng(seed)
    n = int(minutes * 60 * 30)
    heights, nonfinite = [], 0
    cmd = armp_nav.VelocityCommand()
    t0 = time.perf_counter()
    for k in range(n):
        if k % 60 == 0:
            cmd = armp_nav.VelocityCommand(float(rng.uniform(-0.1, 0.5)), float(rng.uniform(-0.15, 0.15)),
                                           float(rng.uniform(-0.6, 0.6)))
        f = planner.step(cmd)
        ground = nm.height_at(f.base_pos - [0, 0, 0.3])
        heights.append(f.base_pos[2] - (ground if np.isfinite(ground) else 0.0))
        nonfinite += int(not (np.isfinite(f.base_pos).all() and np.isfinite(f.joint_angles).all()))
    h = np.array(heights)
    return dict(minutes=minutes, frames=n, nonfinite_frames=nonfinite, base_height_min=float(h.min()),
                base_height_max=float(h.max()), guard=f.guard, wall_s=time.perf_counter() - t0)


# ----------------------------------------------------------------------------- speed
def _best_rate(fn, count: int, blocks: int) -> float:
    """Items per second of ``fn`` (``count`` items per call) over its fastest of ``blocks``
    calls: the box's cores are shared, and the fastest block is the least disturbed one."""
    best = np.inf
    for _ in range(blocks):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return count / best


def _step_rate(planner, cmd, steps: int, blocks: int, robots: int = 1) -> float:
    """Robot-steps per second of ``planner.step(cmd)`` (``robots`` robots a step, ``steps``
    steps a block), by :func:`_best_rate`."""

    def block():
        for _ in range(steps):
            planner.step(cmd)

    return _best_rate(block, steps * robots, blocks)


PATH_POINTS = 4000  # points of the speed run's PathCommand


def bench_speed(model, batch: int = 256) -> dict:
    import torch

    nm = _navmesh("apartment")
    info = scenes.load_info("apartment")
    planner = ARMP.load(model)
    planner.reset(position=info["start"]["position"], yaw=0.0, navmesh=nm)
    cmd = armp_nav.VelocityCommand(0.3, 0.0, 0.2)
    for _ in range(30):
        planner.step(cmd)
    n1 = 300

    single = _step_rate(planner, cmd, n1, 5)
    # the same single robot following a PathCommand of 4,000 points (the navmesh path from the
    # start to simple_nav, resampled evenly by arc length): a step's cost must not grow with them
    pts = nm.find_path(np.array(info["start"]["position"], float), np.array(info["goals"]["simple_nav"], float)).points
    cum = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pts[:, :2], axis=0), axis=1))]
    s = np.linspace(0.0, cum[-1], PATH_POINTS)
    path_cmd = armp_nav.PathCommand(np.column_stack([np.interp(s, cum, pts[:, j]) for j in range(3)]), speed=0.3)
    pp = ARMP.load(model)
    pp.reset(position=pts[0], yaw=info["start"]["yaw"], navmesh=nm)
    for _ in range(30):
        pp.step(path_cmd)

    path_single = _step_rate(pp, path_cmd, n1, 5)
    # the network alone, single sample (the compiled float32 MANN the step uses), for scale
    X = np.random.default_rng(0).normal(size=(1, planner.model.cfg.n_in))

    def net_block():
        for _ in range(n1):
            planner._np_net(X)

    net_single = _best_rate(net_block, n1, 5)
    rng = np.random.default_rng(1)
    starts = nm.sample_points(batch, rng)
    bp = ARMP.load(model)
    bp.reset(position=starts, yaw=rng.uniform(-np.pi, np.pi, batch), navmesh=nm)
    for _ in range(5):
        bp.step(cmd)
    nb = 20

    batched = _step_rate(bp, cmd, nb, 4, robots=batch)
    Xb = torch.randn(batch, planner.model.cfg.n_in)

    def net_batch_block():
        with torch.inference_mode():
            for _ in range(nb):
                planner.model(Xb)

    net_batched = _best_rate(net_batch_block, nb * batch, 4)
    return dict(single_fps=single, path_single_fps=path_single, path_points=PATH_POINTS, batched_robot_fps=batched, batch=batch, net_single_fps=net_single,
                net_batched_robot_fps=net_batched, torch_threads=torch.get_num_threads())


# ----------------------------------------------------------------------------- report
def main() -> int:
    a = ARGS
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    import torch

    torch.set_num_threads(a.threads)
    model = a.model
    t_load = time.perf_counter()
    probe = ARMP.load(model)
    load_s = time.perf_counter() - t_load  # torch is already imported above
    t_load = time.perf_counter()
    ARMP.load(model)
    reload_s = time.perf_counter() - t_load
    man = probe.manifest
    path = Path(model) if model else ROOT / "armp_nav" / "data" / "armp_model.safetensors"
    if path.with_suffix(".json").exists():  # the sidecar manifest is the fuller record
        man = json.loads(path.with_suffix(".json").read_text())
    results_load = dict(load_s=load_s, reload_s=reload_s, file_mb=path.stat().st_size / 1e6)
    results: dict = {}
    t0 = time.perf_counter()
    benches = {
        "path": lambda: bench_path(model, out.parent, a.speed),
        "velocity": lambda: bench_velocity(model, out.parent),
        "turn": lambda: bench_turn(model, out.parent),
        "stairs": lambda: bench_stairs(model, out.parent),
        "jump": lambda: bench_jump(model, out.parent, tuple(a.jump_distances), a.jump_speed, a.jump_command,
                                   not a.no_jump_target),
        "random": lambda: bench_random(model, a.random_minutes),
    }
    for name, run in benches.items():
        if name not in a.skip:
            results[name] = run()
            print(name, json.dumps(results[name]), flush=True)
    if "speed" not in a.skip:
        results["speed"] = []
        for th in a.speed_threads:
            torch.set_num_threads(th)
            results["speed"].append(bench_speed(model))
            print("speed", json.dumps(results["speed"][-1]), flush=True)
        torch.set_num_threads(a.threads)
    total = time.perf_counter() - t0
    results["load"] = results_load
    write_text((out.with_suffix(".json")), json.dumps(results, indent=1))
    write_text(out, report(results, man, a, total))
    print(out)
    return 0


def _g(d: dict) -> str:
    return ", ".join(f"{k} {v}" for k, v in d.items())


def report(r: dict, man: dict, a, total: float) -> str:
    lib = man.get("library", {})
    fig = man.get("figures", {})
    L = ["# ARMP planner benchmark", "",
         f"`python benchmarks/armp_bench.py{' --model ' + a.model if a.model else ''} --threads {a.threads}"
         f" --random-minutes {a.random_minutes} --speed {a.speed}` ({total:.0f} s), {platform.processor() or platform.machine()}, "
         f"{os.cpu_count()} CPUs (shared), BLAS/torch threads {a.threads}.", "",
         "## Model", "",
         f"- `{a.model or 'armp_nav/data/armp_model.safetensors'}`: {man.get('parameters', '?')} parameters, "
         f"trained by `{man.get('command', '?')}`",
         f"- library: {lib.get('n_traj')} trajectories, {lib.get('motion_s', 0) / 60:.1f} min of motion "
         f"({', '.join(lib.get('kinds', []))}; gaits {', '.join(lib.get('gaits', []))}); "
         f"rebuild: `{lib.get('rebuild', '?')}`",
         f"- training: {fig.get('epochs')} epochs, best validation MSE {fig.get('best_val', float('nan')):.4f} "
         f"(epoch {fig.get('best_epoch')}), {fig.get('train_seconds', 0):.0f} s of training",
         f"- file {r['load']['file_mb']:.1f} MB; `ARMP.load` {r['load']['load_s']:.2f} s the first time in this "
         f"process (torch already imported), {r['load']['reload_s']:.2f} s again",
         "- all training commands: " + "; ".join(f"`{c}`" for c in (man.get("commands") or [man.get("command", "?")])),
         ""]
    if (Path(a.out).parent / "armp_loss.png").exists():
        L += ["![training loss](armp_loss.png)", ""]
    if "path" in r:
        p = r["path"]
        L += ["## Path following (apartment, navmesh path start -> simple_nav)", "",
              "| path | speed | max COM deviation | mean | p95 | reached | final distance | guard |",
              "|---|---|---|---|---|---|---|---|",
              f"| {p['path_m']:.1f} m | {p['speed']} m/s | **{p['max_dev_cm']:.1f} cm** (paper 15.1, goal <= 10) | "
              f"{p['mean_dev_cm']:.1f} cm | {p['p95_dev_cm']:.1f} cm | "
              f"{'%.1f s' % p['reached_s'] if p['reached_s'] else 'no (%.0f s run)' % p['sim_s']} | "
              f"{p['final_dist_m']:.2f} m | {_g(p['guard'])} |", "", "![path](armp_path.png)", ""]
    if "velocity" in r:
        v = r["velocity"]
        rows = " | ".join(f"{s['cmd']:.1f}: {s['mean_avg']:.3f} (err {s['max_err_avg']:.3f})" for s in v["per_step"])
        L += ["## Stepped velocity profile (flat ground, vx steps 0 / 0.2 / 0.4 / 0.1 / 0.3 / 0 m/s)", "",
              f"- max |error| after 1 s of settling: **{v['max_err_avg']:.3f} m/s** on the 0.5 s average "
              f"(paper 0.065, goal <= 0.05); {v['max_err_raw']:.3f} m/s on the raw base velocity "
              f"(gait oscillation included); RMS {v['rms_err_avg']:.3f} m/s",
              f"- per step, command: settled mean (max error): {rows}", f"- guard: {_g(v['guard'])}", "",
              "![velocity](armp_velocity.png)", ""]
    if "turn" in r:
        t = r["turn"]
        L += ["## 360-degree turn on the spot (yaw rate 0.5 rad/s for 12.6 s)", "",
              f"- heading reached {t['reached_deg']:.0f} deg of 360; base drift {t['drift_m']:.2f} m "
              f"(max {t['max_drift_m']:.2f} m); guard: {_g(t['guard'])}", "", "![turn](armp_turn.png)", ""]
    if "stairs" in r:
        q = r["stairs"]
        L += ["## Stairs (two_story_house, find_path start -> upper_room over the 8 x 0.21 m stairs, 0.25 m/s)", "",
              f"- reached the upper floor: **{q['reached_upper']}**; reached the goal: {q['reached_goal']} "
              f"({q['seconds']:.0f} s, path {q['path_m']:.1f} m, max base z {q['max_base_z']:.2f} m, "
              f"final xy {q['final_xy']}); guard: {_g(q['guard'])}; frames with no foot down: "
              f"{q.get('flight_frames', '-')}",
              f"- stance feet on the stairs (foot-frames): {q['stance_feet_on_stairs']}; more than 1 cm below the "
              f"real tread (scene geometry): {q['stance_below_tread_1cm']}, at most {q['max_below_tread_cm']:.1f} cm; "
              f"of those not moved by the reach guard: {q['stance_below_tread_1cm_unguarded']}, at most "
              f"{q['max_below_tread_unguarded_cm']:.1f} cm",
              "", "![stairs](armp_stairs.png)", ""]
    if "jump" in r:
        q = r["jump"]
        cmd = (f"VelocityCommand({q.get('speed', 0.3)}, 0, 0)" if q.get("command", "velocity") == "velocity"
               else f"PathCommand along the corridor at {q.get('speed')} m/s")
        L += [f"## The 0.2 x 0.4 m obstacle (obstacle_corridor, {cmd}"
              f"{'' if q.get('jump_target', True) else ', ARMPConfig(jump=False)'})", "",
              "| start before the obstacle | crossed | frames with a toe inside | frames with the trunk inside "
              "| min toe clearance | min leg/trunk clearance | frames in the air | frames on the jump target "
              "| max base z | guard |", "|---|---|---|---|---|---|---|---|---|---|"]
        for q in r["jump"]["runs"]:
            L.append(f"| {q['distance_m']} m | {q['crossed']} | {q['foot_frames_inside']} | "
                     f"{q['trunk_frames_inside']} | {q.get('min_toe_clearance_cm', float('nan')):.1f} cm | "
                     f"{q.get('min_body_clearance_cm', float('nan')):.1f} cm | {q.get('flight_frames', '-')} | "
                     f"{q.get('jumping_frames', '-')} | "
                     f"{q['max_base_z']:.2f} m | {_g(q['guard'])} |")
        L += ["", "Clearances: the smallest signed distance between the posed URDF collision shapes (toe spheres; "
              "trunk, hips, thighs, calves) and the box over the run, pybullet closest points; negative = penetration depth. "
              "A toe resting on the box top is at about 0. Frames in the air: no foot in contact; on the jump target: "
              "the planner's target follows the library's mean jump (`ARMPConfig.jump`, `armp_nav/motion/jump.py`).",
              "", "![jump](armp_jump.png)", ""]
    if "random" in r:
        q = r["random"]
        L += [f"## Random velocity commands ({q['minutes']} min in apartment, a new command every 2 s)", "",
              f"- non-finite frames: {q['nonfinite_frames']} of {q['frames']}; base height above the navmesh "
              f"in [{q['base_height_min']:.3f}, {q['base_height_max']:.3f}] m; guard events: {_g(q['guard'])}", ""]
    if "speed" in r:
        L += ["## Speed of the whole planner step (apartment navmesh, CPU)", "",
              "Whole step = command target, navmesh constraint, blending, features, terrain queries, network, "
              "guard, foot locking, leg IK (two compiled kernels around the network, `pre_step` and `post_step` in "
              "`armp_nav/motion/_kernels/`). "
              "The single robot runs the compiled float32 network (one thread); the batch runs torch with the "
              "thread count given. Each figure is the fastest of several blocks (5 x 300 frames single, "
              "4 x 20 batched frames) on the shared 2-core box.", "",
              "| torch threads | 1 robot: whole step | 1 robot: network alone | 1 robot, PathCommand of "
              f"{r['speed'][0].get('path_points', 4000)} points | 256 robots: whole step "
              "| 256 robots: network alone |", "|---|---|---|---|---|---|"]
        for s in r["speed"]:
            L.append(f"| {s['torch_threads']} | **{s['single_fps']:.0f} frames/s** | {s['net_single_fps']:.0f} | "
                     f"{s.get('path_single_fps', float('nan')):.0f} frames/s | "
                     f"**{s['batched_robot_fps']:.0f} robot-frames/s** | {s['net_batched_robot_fps']:.0f} |")
        L += ["", "Targets: >= 2,000 frames/s single, >= 20,000 robot-frames/s batched. The box's 2 cores are "
              "shared with other work, so these numbers move with its load (`uptime` load average "
              f"{os.getloadavg()[0]:.1f} at the end of this run).", ""]
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    sys.exit(main())
