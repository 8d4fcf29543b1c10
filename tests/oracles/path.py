"""The PathCommand queries as first written, over every point and segment of the path
(O(m) per call): the oracle ``PathCommand.at`` / ``project``, which touch only the
points and segments near the query, must equal bit for bit."""

from __future__ import annotations

import numpy as np


def at(points: np.ndarray, cum: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(..., 2) xy at arc lengths ``s`` (clamped) of the polyline ``points (m, 3)``, ``cum (m,)``."""
    if len(points) == 1:
        return np.broadcast_to(points[0, :2], np.shape(s) + (2,)).copy()
    s = np.clip(s, 0.0, cum[-1])
    return np.stack([np.interp(s, cum, points[:, 0]), np.interp(s, cum, points[:, 1])], -1)


def project(points: np.ndarray, cum: np.ndarray, xy: np.ndarray, s_lo: float, s_hi: float) -> float:
    """Arc length of the point of the polyline within [s_lo, s_hi] nearest ``xy (2,)``."""
    if len(points) == 1:
        return 0.0
    a, b = points[:-1, :2], points[1:, :2]
    ab = b - a
    L2 = np.maximum((ab ** 2).sum(1), 1e-12)
    u = np.clip(((xy - a) * ab).sum(1) / L2, 0.0, 1.0)
    s = cum[:-1] + u * np.sqrt(L2)
    s = np.clip(s, s_lo, s_hi)
    d = np.linalg.norm(at(points, cum, s) - xy, axis=1)
    return float(s[int(np.argmin(d))])
