"""Tracking plot like the paper's figure: planned (dashed) vs tracked (solid) COM and feet."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from armp_nav.geometry import quat_to_matrix
from armp_nav.motion.frames import heading_of
from armp_nav.robot import LEG_NAMES


def tracking_plot(result, path: str | Path, title: str = "") -> Path:
    """Write a PNG: COM x / y / z, yaw, feet heights and contacts over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plan, n = result.plan, len(result.t)
    t = result.t
    tp = plan.t
    fig = plt.figure(figsize=(12, 7.5))
    gs = fig.add_gridspec(3, 3)
    ax_xy = fig.add_subplot(gs[0:2, 0])
    ax_xy.plot(plan.com[:, 0], plan.com[:, 1], "k--", lw=1.2, label="planned COM")
    ax_xy.plot(result.com[:, 0], result.com[:, 1], "C0", lw=1.2, label="tracked COM")
    for k in range(4):
        ax_xy.plot(plan.feet_pos[:, k, 0], plan.feet_pos[:, k, 1], "--", color=f"C{k + 1}", lw=0.6)
        ax_xy.plot(result.feet_pos[:, k, 0], result.feet_pos[:, k, 1], color=f"C{k + 1}", lw=0.6, alpha=0.8)
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.set_xlabel("x [m]")
    ax_xy.set_ylabel("y [m]")
    ax_xy.legend(fontsize=7)
    ax_xy.set_title("top view (feet thin)", fontsize=9)
    for a, (k, lab) in enumerate(((0, "COM x [m]"), (1, "COM y [m]"), (2, "COM z [m]"))):
        ax = fig.add_subplot(gs[a, 1])
        ax.plot(tp, plan.com[:, k], "k--", lw=1.0, label="planned")
        ax.plot(t, result.com[:, k], "C0", lw=1.0, label="tracked")
        ax.set_ylabel(lab)
        if a == 0:
            ax.legend(fontsize=7)
    ax = fig.add_subplot(gs[2, 0])
    ax.plot(tp, np.degrees(np.unwrap(heading_of(plan.R))), "k--", lw=1.0, label="planned")
    ax.plot(t, np.degrees(np.unwrap(heading_of(quat_to_matrix(result.base_quat)))), "C0", lw=1.0,
            label="tracked")
    ax.set_ylabel("yaw [deg]")
    ax.set_xlabel("t [s]")
    ax = fig.add_subplot(gs[0:2, 2])
    for k in range(4):
        off = 0.15 * (3 - k)
        ax.plot(tp, plan.feet_pos[:, k, 2] + off, "--", color=f"C{k + 1}", lw=0.8)
        ax.plot(t, result.feet_pos[:, k, 2] + off, color=f"C{k + 1}", lw=0.8, label=LEG_NAMES[k])
    ax.set_ylabel("foot z [m] (legs offset 0.15 m)")
    ax.legend(fontsize=7, loc="upper right")
    ax.set_title("feet heights: planned -- tracked", fontsize=9)
    ax = fig.add_subplot(gs[2, 2])
    for k in range(4):
        ax.fill_between(tp, k + 0.05, k + 0.45, where=plan.contacts[:, k], color="0.6", step="mid")
        ax.fill_between(t, k + 0.5, k + 0.95, where=result.contacts[:, k], color=f"C{k + 1}", step="mid")
    ax.set_yticks(np.arange(4) + 0.5, LEG_NAMES)
    ax.set_xlabel("t [s]")
    ax.set_title("contacts: planned (grey) / simulated", fontsize=9)
    rep = result.report
    head = (f"{title}  no fall: {not rep['fall']}  COM err max {100 * rep['com_err_max_m']:.1f} cm, "
            f"yaw err max {rep['yaw_err_max_deg']:.1f} deg, foot err mean {100 * rep['foot_err_mean_m']:.1f} cm, "
            f"torque sat. {100 * rep['torque_saturation']:.2f} %")
    if rep["fall"]:
        head += f"\nFELL at {rep['fall_time_s']:.2f} s: {rep['fall_reason']}"
    fig.suptitle(head, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
