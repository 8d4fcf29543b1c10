"""Egocentric RGB-D rendering: the compiled rasteriser (``renderer="raster"``) against
pybullet's TinyRenderer on the same frames in the same run, and the vector env with
128 x 128 RGB-D over 16 envs (issue 17's target: >= 400 steps/s).

    python benchmarks/render_bench.py                 # -> benchmarks/results/render.md, .json, render_frames.png
    python benchmarks/render_bench.py --scan 500000   # -> render_scan.md, render_scan.png (the synthetic scan)

Frames: ``--frames`` head-camera poses drawn on the scene's navmesh (seeded).  The two
renderers are timed (CPU time of the process) in alternating rounds (tiny, raster, raster batched, ...), so load
from other jobs falls on both alike; each number is the median round, with the load
average (``os.getloadavg``) at the time.  Env rows: ``gym.make_vec`` with ``renderer=``
each, ARMP (or ``--motion``) velocity actions, back to back, and the same env without
cameras as the limit rendering can approach.  Writes a picture of some frames (tiny |
raster | difference x 4) to look at.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"
TARGET_SPS = 400.0  # issue 17: 128 x 128 RGB-D, 16 envs


def load() -> str:
    return "%.2f %.2f %.2f" % os.getloadavg()


def poses(scene: str, n: int, seed: int):
    """``n`` RobotStates (teleport stance) at random navmesh points and headings."""
    from armp_nav.scenes import load_navmesh
    from armp_nav.sim import teleport
    from armp_nav.sim.config import EnvConfig

    nm, _ = load_navmesh(scene)
    rng = np.random.default_rng(seed)
    pts = nm.sample_points(n, rng)
    yaw = rng.uniform(-math.pi, math.pi, n)
    params = teleport.init(nm, n, EnvConfig(motion="teleport"))
    return teleport.stance(params, np.asarray(pts, float), yaw)


def frames(scene: str, width: int, n: int, rounds: int, seed: int) -> dict:
    from armp_nav import scenes
    from armp_nav.sim.render import SceneRenderer

    st = poses(scene, n, seed)
    sc = scenes.load(scene)
    tiny = SceneRenderer(sc, width, width, renderer="tiny")
    raster = SceneRenderer(sc, width, width, renderer="raster")
    rows = list(range(n))
    raster.egocentric_many(st, rows)  # compile / load the cache
    clock = time.process_time  # CPU time of this process: other jobs on a shared box count less
    timings: dict[str, list[float]] = {"tiny": [], "raster": [], "raster_batch": []}
    loads = []
    for _ in range(rounds):
        loads.append(os.getloadavg()[0])
        t = clock()
        for i in rows:
            tiny.egocentric(st, i, pose=False)
        timings["tiny"].append((clock() - t) / n)
        t = clock()
        for i in rows:
            raster.egocentric(st, i, pose=False)
        timings["raster"].append((clock() - t) / n)
        t = clock()
        raster.egocentric_many(st, rows)
        timings["raster_batch"].append((clock() - t) / n)
    med = {k: statistics.median(v) * 1e3 for k, v in timings.items()}
    # agreement on these frames
    diff_px, depth_err = [], []
    pics = []
    for i in rows:
        rt, dt = tiny.egocentric(st, i, pose=False)
        rr, dr = raster.egocentric(st, i, pose=False)
        cd = np.abs(rt.astype(int) - rr.astype(int)).max(axis=2)
        dd = np.abs(dt - dr)[..., 0]
        diff_px.append(float(((cd > 2) | (dd > 1e-3 + 1e-4 * dt[..., 0])).mean()))
        depth_err.append(float(np.median(dd)))
        if len(pics) < 4:
            pics.append(np.concatenate([rt, rr, np.repeat(np.minimum(cd * 4, 255).astype(np.uint8)[..., None], 3, 2)],
                                       axis=1))
    tiny.close()
    raster.close()
    return {"ms": med, "load": statistics.median(loads), "differing_pixels_max": max(diff_px),
            "differing_pixels_mean": float(np.mean(diff_px)), "median_depth_error_m": float(np.median(depth_err)),
            "picture": np.concatenate(pics, axis=0)}


def textured_room(seed: int = 0):
    """A 4 x 4 x 2.5 m room whose floor and walls carry seeded 8 x 8 checker textures
    (glTF-style PBR base-colour textures) and a vertex-coloured box in it."""
    import trimesh
    from PIL import Image

    rng = np.random.default_rng(seed)
    s = trimesh.Scene()
    quads = {  # corners around each quad (wound to face the room's centre below)
        "floor": [[0, 0, 0], [4, 0, 0], [4, 4, 0], [0, 4, 0]],
        "east": [[4, 0, 0], [4, 4, 0], [4, 4, 2.5], [4, 0, 2.5]],
        "north": [[4, 4, 0], [0, 4, 0], [0, 4, 2.5], [4, 4, 2.5]],
        "west": [[0, 4, 0], [0, 0, 0], [0, 0, 2.5], [0, 4, 2.5]],
        "south": [[0, 0, 0], [4, 0, 0], [4, 0, 2.5], [0, 0, 2.5]],
    }
    for name, v in quads.items():
        cells = rng.integers(30, 255, (8, 8, 3)).astype(np.uint8)
        img = Image.fromarray(np.repeat(np.repeat(cells, 16, 0), 16, 1))
        mat = trimesh.visual.material.PBRMaterial(baseColorTexture=img)
        uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
        v = np.array(v, float)
        faces = np.array([[0, 1, 2], [0, 2, 3]])
        if np.cross(v[1] - v[0], v[2] - v[0]) @ (np.array([2.0, 2.0, 1.25]) - v[0]) < 0:
            faces = faces[:, ::-1]  # face the room's centre (back faces are culled)
        m = trimesh.Trimesh(v, faces, process=False, visual=trimesh.visual.TextureVisuals(uv=uv, material=mat))
        s.add_geometry(m, geom_name=name, node_name=name)
    box = trimesh.creation.box(bounds=[[2.5, 1.5, 0], [3.2, 2.4, 0.8]])
    box.visual.vertex_colors = rng.integers(0, 255, (len(box.vertices), 4)).astype(np.uint8)
    s.add_geometry(box, geom_name="box", node_name="box")
    return s


def textured_frames(width: int) -> tuple[np.ndarray, float]:
    """(tiny | raster | 4 x difference) of two views of :func:`textured_room`, and the
    largest fraction of differing pixels."""
    from armp_nav.sim.render import SceneRenderer

    s = textured_room()
    tiny = SceneRenderer(s, width, width, renderer="tiny")
    raster = SceneRenderer(s, width, width, renderer="raster")
    rows, worst = [], 0.0
    for eye, fwd in (((0.6, 0.8, 0.45), (1.0, 0.6, -0.1)), ((3.6, 3.5, 1.2), (-0.8, -0.9, -0.4))):
        cam = (np.array(eye), np.array(fwd), np.array([0.0, 0.0, 1.0]))
        rt, dt = tiny.view(*cam)
        rr, dr = raster.view(*cam)
        cd = np.abs(rt.astype(int) - rr.astype(int)).max(axis=2)
        worst = max(worst, float(((cd > 2) | (np.abs(dt - dr)[..., 0] > 1e-3 + 1e-4 * dt[..., 0])).mean()))
        rows.append(np.concatenate([rt, rr, np.repeat(np.minimum(cd * 4, 255).astype(np.uint8)[..., None], 3, 2)], 1))
    tiny.close()
    raster.close()
    return np.concatenate(rows, 0), worst


def scan_frames(triangles: int, width: int, seed: int, out: Path) -> list[str]:
    """TinyRenderer and the rasteriser on the synthetic two-floor scan
    (:func:`armp_nav.scenes.scan.make_scan`: per-vertex colours, holes, noise) -> markdown
    lines; writes ``render_scan.png`` (tiny | raster | 4 x difference)."""
    import tempfile

    import cv2

    from armp_nav import scenes
    from armp_nav.scenes.scan import make_scan, write_scan
    from armp_nav.sim.render import SceneRenderer
    from navmesh.fileio import atomic_path

    with tempfile.TemporaryDirectory() as tmp:
        sc = scenes.load(write_scan(make_scan(seed, triangles), Path(tmp) / "scan.ply"))
    n = sum(len(g.faces) for g in sc.geometry.values())
    t = time.perf_counter()
    tiny = SceneRenderer(sc, width, width, renderer="tiny")
    t_tiny = time.perf_counter() - t
    t = time.perf_counter()
    raster = SceneRenderer(sc, width, width, renderer="raster")
    t_raster = time.perf_counter() - t
    cams = [((3.0, 3.0, 0.45), (1.0, 0.4, 0.0)), ((12.0, 10.0, 0.45), (-0.6, 1.0, 0.0)),
            ((20.0, 5.0, 0.45), (-1.0, 0.2, -0.1)), ((5.0, 15.0, 3.25), (1.0, -0.5, 0.0))]
    raster.view(np.array(cams[0][0]), np.array(cams[0][1]), np.array([0.0, 0.0, 1.0]))
    a = b = 0.0
    worst = 0.0
    rows = []
    for eye, fwd in cams:
        cam = (np.array(eye), np.array(fwd), np.array([0.0, 0.0, 1.0]))
        c = time.process_time()
        rt, dt = tiny.view(*cam)
        a += time.process_time() - c
        c = time.process_time()
        rr, dr = raster.view(*cam)
        b += time.process_time() - c
        cd = np.abs(rt.astype(int) - rr.astype(int)).max(axis=2)
        worst = max(worst, float(((cd > 2) | (np.abs(dt - dr)[..., 0] > 1e-3 + 1e-4 * dt[..., 0])).mean()))
        rows.append(np.concatenate([rt, rr, np.repeat(np.minimum(cd * 4, 255).astype(np.uint8)[..., None], 3, 2)], 1))
    tiny.close()
    raster.close()
    png = out / "render_scan.png"
    with atomic_path(png) as tmp:
        cv2.imwrite(str(tmp), cv2.resize(np.concatenate(rows, 0)[:, :, ::-1], None, fx=2, fy=2,
                                         interpolation=cv2.INTER_NEAREST))
    k = len(cams)
    return ["", f"The synthetic two-floor scan (`armp_nav.scenes.scan.make_scan({seed}, {triangles})`: {n:,} triangles, "
            f"per-vertex colours, holes), {k} views at {width} x {width}, load average {load()}:", "",
            "| renderer | setup s (wall) | CPU ms / frame | TinyRenderer / this |", "| --- | --- | --- | --- |",
            f"| TinyRenderer | {t_tiny:.1f} | {a / k * 1e3:.1f} | 1.0 |",
            f"| raster | {t_raster:.1f} | {b / k * 1e3:.1f} | {a / b:.1f} |", "",
            f"Differing pixels (as above) at most {worst * 100:.2f} % of a frame; `{png.name}`."]


def env_sps(renderer: str | None, motion: str, num_envs: int, scene: str, width: int, seconds: float) -> dict:
    import gymnasium as gym

    import armp_nav  # noqa: F401

    sensors = ("rgb", "depth", "pointgoal_with_gps_compass", "proprio") if renderer else (
        "pointgoal_with_gps_compass", "proprio")
    kw = dict(scene=scene, motion=motion, action_mode="velocity", sensors=sensors, width=width, height=width)
    if renderer:
        kw["renderer"] = renderer
    env = gym.make_vec("armp_nav/PointNav-v0", num_envs=num_envs, **kw)
    env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(3):
        env.step(env.action_space.sample())
    steps, load0 = 0, os.getloadavg()[0]
    t0, c0 = time.perf_counter(), time.process_time()
    while True:
        env.step(env.action_space.sample())
        steps += 1
        dt = time.perf_counter() - t0
        if dt > seconds and steps >= 5:
            break
    cpu = time.process_time() - c0
    env.close()
    return {"sps": steps * num_envs / cpu, "wall_sps": steps * num_envs / dt, "steps": steps,
            "load": (load0 + os.getloadavg()[0]) / 2}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="two_story_house")
    ap.add_argument("--width", type=int, default=128)
    ap.add_argument("--frames", type=int, default=16)
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--motion", default="armp", choices=("armp", "teleport"))
    ap.add_argument("--envs", type=int, default=16)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--no-env", action="store_true", help="frames only")
    ap.add_argument("--threads", type=int, default=1,
                    help="torch and numba threads (1: CPU time = one core's time; a shared box's load "
                         "makes spinning worker threads cost more than they give)")
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--scan", type=int, default=0, metavar="TRIANGLES",
                    help="instead: draw the synthetic scan of about this many triangles (render_scan.md)")
    args = ap.parse_args(argv)
    import cv2
    import numba
    import torch

    torch.set_num_threads(args.threads)
    numba.set_num_threads(min(args.threads, numba.config.NUMBA_NUM_THREADS))

    from navmesh.fileio import atomic_path

    cmd = "python benchmarks/render_bench.py" + ("" if argv is None and len(sys.argv) == 1 else " " + " ".join(
        sys.argv[1:] if argv is None else argv))
    print(f"load average {load()}", flush=True)
    if args.scan:  # only the scan: render_scan.md
        args.out.mkdir(parents=True, exist_ok=True)
        scan_lines = [f"Command: `{cmd}`"] + scan_frames(args.scan, args.width, args.seed, args.out)
        with atomic_path(args.out / "render_scan.md") as tmp:
            Path(tmp).write_text("\n".join(scan_lines) + "\n")
        print("\n".join(scan_lines[1:]))
        return 0
    f = frames(args.scene, args.width, args.frames, args.rounds, args.seed)
    ms = f["ms"]
    print(f"CPU time per frame, {args.width} x {args.width} RGB-D, {args.scene}, {args.frames} poses, median of {args.rounds} rounds, "
          f"load {f['load']:.2f}")
    for k, v in ms.items():
        print(f"  {k:22s} {v:7.3f} ms/frame   TinyRenderer / this = {ms['tiny'] / v:5.1f}")
    print(f"  differing pixels (rgb > 2 levels or depth > 1 mm): max {f['differing_pixels_max']:.4f}, "
          f"mean {f['differing_pixels_mean']:.5f}; median depth error {f['median_depth_error_m']:.1e} m")
    tex_pic, tex_worst = textured_frames(args.width)
    print(f"  textured room (glTF textures, vertex colours): differing pixels max {tex_worst:.4f}", flush=True)
    env_rows = []
    if not args.no_env:
        for r in (None, "raster", "tiny"):
            res = env_sps(r, args.motion, args.envs, args.scene, args.width, args.seconds)
            env_rows.append((r or "none (limit)", res))
            print(f"  env {args.motion} {args.envs} envs, camera {r or 'none':7s}: {res['sps']:7.1f} steps per CPU s, "
                  f"{res['wall_sps']:7.1f} per wall s (load {res['load']:.2f})", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    pic = args.out / "render_frames.png"
    with atomic_path(pic) as tmp:
        cv2.imwrite(str(tmp), cv2.resize(f["picture"][:, :, ::-1], None, fx=2, fy=2,
                                         interpolation=cv2.INTER_NEAREST))
    tex_png = args.out / "render_textured.png"
    with atomic_path(tex_png) as tmp:
        cv2.imwrite(str(tmp), cv2.resize(tex_pic[:, :, ::-1], None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST))
    lines = [
        f"Command: `{cmd}`",
        "",
        f"Egocentric {args.width} x {args.width} RGB-D frames of `{args.scene}` at {args.frames} seeded navmesh poses, "
        f"the renderers alternating in {args.rounds} rounds (median round, CPU time of one thread); load average {f['load']:.2f} "
        f"on {os.cpu_count()} cores.",
        "",
        "| renderer | CPU ms / frame | TinyRenderer / this |",
        "| --- | --- | --- |",
    ]
    names = {"tiny": "TinyRenderer (pybullet), one frame a call", "raster": "raster, one frame a call",
             "raster_batch": f"raster, {args.frames} frames a call (`egocentric_many`, as the env calls it)"}
    for k, v in ms.items():
        lines.append(f"| {names[k]} | {v:.3f} | {ms['tiny'] / v:.1f} |")
    lines += ["", f"Agreement on these frames: pixels with RGB > 2 levels or depth > 1 mm + 1e-4 d apart: "
              f"max {f['differing_pixels_max'] * 100:.2f} % of a frame, mean {f['differing_pixels_mean'] * 100:.3f} %; "
              f"median depth difference {f['median_depth_error_m']:.1e} m.  Frames: `{pic.name}` "
              f"(TinyRenderer | raster | 4 x difference).  A room with seeded checker textures on every wall "
              f"and a vertex-coloured box (`render_textured.png`): differing pixels at most {tex_worst * 100:.2f} %."]
    if env_rows:
        lines += ["", f"Vector env, {args.motion} motion, {args.envs} envs, velocity actions, "
                  f"{args.width} x {args.width} RGB-D (target >= {TARGET_SPS:.0f} steps/s), {args.threads} thread(s) "
                  "(torch, numba); agent-steps per second of the process's CPU time, and of wall time:", "",
                  "| camera | steps / CPU s | steps / wall s | load average |", "| --- | --- | --- | --- |"]
        for name, res in env_rows:
            lines.append(f"| {name} | {res['sps']:.1f} | {res['wall_sps']:.1f} | {res['load']:.2f} |")
    md = args.out / "render.md"
    with atomic_path(md) as tmp:
        Path(tmp).write_text("\n".join(lines) + "\n")
    js = args.out / "render.json"
    payload = {"command": cmd, "frames_ms": ms, "frames_load": f["load"],
               "differing_pixels_max": f["differing_pixels_max"],
               "textured_differing_pixels_max": tex_worst, "env": {n: r for n, r in env_rows}}
    with atomic_path(js) as tmp:
        Path(tmp).write_text(json.dumps(payload, indent=1) + "\n")
    print(f"wrote {md}, {js.name}, {pic.name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
