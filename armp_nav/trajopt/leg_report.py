"""The leg report of a motion library: per box trajectory, how close the legs, hips, trunk and
swing toes come to the jump box, by the analytic shapes of :mod:`armp_nav.trajopt.legs` and
(optionally) by the URDF posed in pybullet (:class:`armp_nav.collision.CollisionChecker`).

An analysis tool over a built library file, not part of the solver:
``python -m armp_nav.trajopt.leg_report LIBRARY [--json OUT] [--no-pybullet]`` prints a
markdown table.
"""

from __future__ import annotations

import numpy as np

from armp_nav.collision import CollisionChecker
from armp_nav.geometry import quat_to_matrix
from armp_nav.robot import LEG_NAMES, leg_ik
from armp_nav.trajopt.gaits import GAIT_NAMES
from armp_nav.trajopt.legs import leg_clearances, obstacle_box
from armp_nav.trajopt.library_file import load_library

JUMP_PHASES = ("take-off", "flight 1 (front legs over)", "straddle (mid stance)", "flight 2 (hind legs over)",
               "landing")


def jump_phase_labels(contacts: np.ndarray, is_jump: np.ndarray) -> np.ndarray:
    """(T,) str: the jump phase of each frame (from the contact runs inside the jump frames),
    "approach" before the jump and "after" it."""
    T = contacts.shape[0]
    lab = np.full(T, "approach", dtype=object)
    idx = np.flatnonzero(is_jump)
    if not idx.size:
        return lab
    lab[idx[-1] + 1:] = "after"
    down = contacts[idx].all(1)
    run = np.r_[0, np.cumsum(down[1:] != down[:-1])]  # 0 stance, 1 flight, 2 stance, 3 flight, 4 stance
    for i, k in enumerate(idx):
        lab[k] = JUMP_PHASES[min(int(run[i]), len(JUMP_PHASES) - 1)]
    return lab


def library_leg_report(path: str, kinds: tuple[str, ...] = ("jump",), pybullet_check: bool = True) -> dict:
    """Per box trajectory of the library at ``path``: the worst clearance of each shape (thigh,
    calf, hip, toe; analytic capsules, see the module docstring) to the box and where (frame,
    phase, leg); with ``pybullet_check`` also the URDF posed by IK in pybullet at that frame
    (:class:`armp_nav.collision.CollisionChecker`, the box as a mesh), its smallest clearance
    over trunk/hips/thighs/calves and over the toes, minimised over the frames whose base is
    within 1.2 m of the box's centre (posed by ``CollisionChecker.pose``, trunk link frame at the base)."""
    lib = load_library(path)
    jump_idx = list(lib.arrays["gait_names"]).index("jump") if "jump" in lib.arrays["gait_names"] \
        else GAIT_NAMES.index("jump")
    rows = []
    for i, m in enumerate(lib.meta):
        if m["kind"] not in kinds or m["terrain"]["kind"] != "box":
            continue
        fr = lib.trajectory(i)
        terrain = lib.terrain(i)
        lo, hi = obstacle_box(terrain)
        R = quat_to_matrix(fr["base_quat"])
        cl = leg_clearances(fr["base_pos"], R, fr["feet_pos"], lo, hi)
        phase = jump_phase_labels(fr["contacts"], fr["gait"] == jump_idx)
        row = dict(traj_id=i, mirrored=bool(m.get("mirrored")), x_box=float(lo[0]))
        for shape, c in cl.items():
            if shape == "toe":  # stance toes stand on the ground next to the box by design
                c = np.where(fr["contacts"], np.inf, c)
            t, j = np.unravel_index(np.argmin(c), c.shape)
            row[shape] = dict(clearance_cm=float(100 * c[t, j]), frame=int(t), phase=str(phase[t]),
                              leg=LEG_NAMES[j])
        legs = np.minimum(cl["thigh"], cl["calf"])
        t = int(np.unravel_index(np.argmin(legs), legs.shape)[0])
        row["worst_leg_frame"] = t
        if pybullet_check:
            import trimesh

            checker = CollisionChecker(trimesh.creation.box(bounds=np.array([[lo[0], -2.0, 0.0],
                                                                             [hi[0], 2.0, hi[2]]])))
            near = np.flatnonzero(np.abs(fr["base_pos"][:, 0] - 0.5 * (lo[0] + hi[0])) < 1.2)
            body = np.einsum("tji,tkj->tki", R, fr["feet_pos"] - fr["base_pos"][:, None])
            best = dict(body_cm=np.inf, body_link="", body_frame=-1, toe_cm=np.inf, swing_toe_cm=np.inf)
            for t in near:
                checker.pose(fr["base_pos"][t], fr["base_quat"][t], leg_ik(body[t]))
                b_cl, b_link = checker.clearance(max_distance=0.5, toes=False)
                t_cl, _ = checker.clearance(max_distance=0.5, body=False)
                if 100 * b_cl < best["body_cm"]:
                    best.update(body_cm=100 * b_cl, body_link=b_link, body_frame=int(t), body_phase=str(phase[t]))
                best["toe_cm"] = min(best["toe_cm"], 100 * t_cl)
                if not fr["contacts"][t].all():
                    best["swing_toe_cm"] = min(best["swing_toe_cm"], 100 * t_cl)
            checker.close()
            best["frames"] = int(near.size)
            row["pybullet"] = best
        rows.append(row)
    return dict(library=path, trajectories=rows)


def main(argv=None) -> int:
    import argparse
    import json

    ap = argparse.ArgumentParser(description="leg/toe clearance of a library's box trajectories")
    ap.add_argument("library")
    ap.add_argument("--kinds", nargs="+", default=["jump"])
    ap.add_argument("--json", default=None, help="write the full report here")
    ap.add_argument("--no-pybullet", action="store_true")
    a = ap.parse_args(argv)
    rep = library_leg_report(a.library, tuple(a.kinds), pybullet_check=not a.no_pybullet)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rep, f, indent=1)
    print("| traj | mirrored | thigh cm (phase, leg) | calf cm (phase, leg) | hip cm | swing toe cm (phase, leg) "
          "| pybullet: trunk/hips/thighs/calves cm (link, phase) | pybullet: toes cm (swing) |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rep["trajectories"]:
        def f(s):
            return f"{r[s]['clearance_cm']:.1f} ({r[s]['phase']}, {r[s]['leg']})"
        pb = r.get("pybullet")
        pbs = (f"{pb['body_cm']:.1f} ({pb['body_link']}, {pb.get('body_phase', '')}) | {pb['toe_cm']:.1f} "
               f"({pb['swing_toe_cm']:.1f})") if pb else "- | -"
        print(f"| {r['traj_id']} | {r['mirrored']} | {f('thigh')} | {f('calf')} | {r['hip']['clearance_cm']:.1f} "
              f"| {f('toe')} | {pbs} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
