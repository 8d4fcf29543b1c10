"""Trajectory pictures: base height & pitch, foot heights with stance shading, normal forces."""

from __future__ import annotations

import numpy as np

from armp_nav.geometry import quat_to_matrix
from armp_nav.robot import LEG_NAMES


def plot_trajectory(frames: dict[str, np.ndarray], fps: float, path: str, title: str = "") -> str:
    """Write a PNG of one trajectory's frames to ``path``; returns ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.arange(frames["base_pos"].shape[0]) / fps
    R = quat_to_matrix(frames["base_quat"])
    pitch = np.degrees(np.arcsin(np.clip(-R[:, 2, 0], -1, 1)))
    con = frames["contacts"].astype(bool)
    fig, ax = plt.subplots(4, 1, figsize=(11, 10), sharex=True)
    ax[0].plot(t, frames["base_pos"][:, 2], label="base z")
    ax[0].plot(t, frames["base_pos"][:, 0], "--", label="base x")
    ax[0].set_ylabel("m")
    ax[0].legend(loc="upper left")
    ax[1].plot(t, pitch, color="tab:red")
    ax[1].set_ylabel("pitch (deg)")
    colors = ["tab:blue", "tab:orange", "tab:green", "tab:purple"]
    for j, name in enumerate(LEG_NAMES):
        ax[2].plot(t, frames["feet_pos"][:, j, 2], color=colors[j], label=name)
        ax[2].fill_between(t, j * 0.02 - 0.1, j * 0.02 - 0.085, where=con[:, j], color=colors[j],
                           step="mid", alpha=0.8)
        ax[3].plot(t, frames["feet_force"][:, j, 2], color=colors[j], label=name)
    ax[2].set_ylabel("foot z (m); bars: stance")
    ax[2].legend(loc="upper left", ncol=4)
    ax[3].set_ylabel("normal force (N)")
    ax[3].set_xlabel("time (s)")
    flight = ~con.any(1)  # grey: all feet off the ground
    for a in ax:
        a.grid(alpha=0.3)
        a.fill_between(t, 0, 1, where=flight, transform=a.get_xaxis_transform(), color="grey", alpha=0.15,
                       step="mid")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
