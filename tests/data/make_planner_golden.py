"""Golden ARMP rollouts: frames of four fixed scenarios (apartment velocity commands, a
mixed batch of 6 robots, the house stairs with the scene surface, the corridor jump).

``planner_golden.npz`` beside this file was written by the numpy implementation of
``ARMP.step`` (commit 456a977, the shipped model of that commit, kept beside this file
as ``armp_model_v1.safetensors``: its input layout is armp-input-v1, without the forward probes) with

    python tests/data/make_planner_golden.py OUT.npz

(then only the fields in ``KEEP``); tests/test_motion_kernels.py replays the scenarios
with the compiled step and the same (numpy float32) network and compares.
"""
import os, sys
from pathlib import Path
os.environ.setdefault("OMP_NUM_THREADS", "1")
import numpy as np
import armp_nav, navmesh
from armp_nav import scenes
from armp_nav.motion.planner import ARMP
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: the oracles
from oracles.mann import NumpyMANN  # noqa: E402

KEEP = ("base_pos", "base_quat", "feet_pos", "contacts", "joint_angles", "target", "guard_events",
        "reach_guarded", "locked")
FIELDS = ("base_pos", "base_quat", "base_vel", "feet_pos", "contacts", "joint_angles", "trajectory", "target",
          "guard_events", "reach_guarded", "locked")

MODEL = Path(__file__).resolve().parent / "armp_model_v1.safetensors"

def nmload(name):
    return navmesh.NavMesh.load(scenes.SCENES_DIR / f"{name}.navmesh")

def run(p, cmds, n):
    out = {k: [] for k in FIELDS}
    for i in range(n):
        f = p.step(cmds(i))
        for k in FIELDS:
            out[k].append(np.array(getattr(f, k), dtype=float))
    return {k: np.stack(v) for k, v in out.items()}

def scenarios():
    rng = np.random.default_rng(0)
    res = {}
    nm = nmload("apartment"); info = scenes.load_info("apartment")
    p = ARMP.load(MODEL)
    p.reset(position=info["start"]["position"], yaw=0.0, navmesh=nm)
    seq = [armp_nav.VelocityCommand(*v) for v in rng.uniform([-0.3, -0.2, -0.6], [0.8, 0.2, 0.6], (20, 3))]
    res["apartment_velocity"] = run(p, lambda i: seq[i // 15], 300)
    # batch: mixed commands, random starts
    starts = nm.sample_points(6, np.random.default_rng(3))
    pb = ARMP.load(MODEL)
    pb.reset(position=starts, yaw=np.random.default_rng(4).uniform(-3, 3, 6), navmesh=nm)
    paths = [nm.find_path(s, starts[(j + 1) % 6]).points for j, s in enumerate(starts)]
    cm = [armp_nav.VelocityCommand(0.6, 0.0, 0.0), armp_nav.VelocityCommand(0.3, 0.1, -0.3),
          armp_nav.HeadingCommand(1.0, 0.5), armp_nav.PathCommand(paths[3], 0.5),
          armp_nav.PathCommand(paths[4], 0.4), armp_nav.VelocityCommand(0.9, 0.0, 0.2)]
    res["apartment_batch"] = run(pb, lambda i: cm, 200)
    # stairs with the scene surface
    nmh = nmload("two_story_house"); ih = scenes.load_info("two_story_house")
    ph = ARMP.load(MODEL)
    start = ih["start"]["position"]
    tgt = ih["goals"]["upper_room"]
    path = nmh.find_path(start, tgt)
    ph.reset(position=start, yaw=0.0, navmesh=nmh, scene=scenes.resolve("two_story_house"))
    c = armp_nav.PathCommand(path.points, 0.3)
    res["house_stairs"] = run(ph, lambda i: c, 1800)
    # jump
    nmo = nmload("obstacle_corridor"); io = scenes.load_info("obstacle_corridor")
    po = ARMP.load(MODEL)
    po.reset(position=io["start"]["position"], yaw=0.0, navmesh=nmo, scene=scenes.resolve("obstacle_corridor"))
    res["corridor_jump"] = run(po, lambda i: armp_nav.VelocityCommand(0.3, 0.0, 0.0), 300)
    return res

if __name__ == "__main__":
    res = scenarios()
    np.savez_compressed(sys.argv[1], **{f"{s}/{k}": v for s, d in res.items() for k, v in d.items() if k in KEEP})
    for s, d in res.items():
        print(s, d["base_pos"][-1].round(3).tolist() if d["base_pos"].ndim == 2 else d["base_pos"][-1, :, :].round(2).tolist(), int(d["guard_events"].sum()))
