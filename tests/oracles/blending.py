"""Numpy reference of the target-trajectory blend (paper, "Target Trajectory Blending"),
the oracle the compiled blend in ``armp_nav/motion/_kernels`` (``traj_inputs``) is
checked against: t(z) = (1 - z^sigma) t'(z) + z^sigma t^(z), directions renormalised."""

from __future__ import annotations

import numpy as np

from armp_nav.motion.blending import blend_weight


def blend(pred: np.ndarray, target: np.ndarray, z: np.ndarray, sigma: float) -> np.ndarray:
    """(1 - z^sigma) pred + z^sigma target. pred, target : (n, Z, d); z : (Z,)."""
    w = blend_weight(z, sigma)[None, :, None]
    return (1.0 - w) * pred + w * target


def blend_directions(pred: np.ndarray, target: np.ndarray, z: np.ndarray, sigma: float) -> np.ndarray:
    """Blend unit vectors (n, Z, 2) and renormalise; a degenerate blend keeps the target."""
    d = blend(pred, target, z, sigma)
    n = np.linalg.norm(d, axis=-1, keepdims=True)
    return np.where(n > 1e-6, d / np.maximum(n, 1e-12), target)
