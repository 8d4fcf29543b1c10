"""The egocentric camera's observations as Habitat gives them, and their spaces.

``rgb``: ``Box(0, 255, (H, W, 3), uint8)``, channel-last (Habitat's layout; what
Stable-Baselines3 recognises as an image and transposes for its CNN itself).

``depth``: ``Box(low, high, (H, W, 1), float32)``, habitat-lab's ``HabitatSimDepthSensor``
rule: the z-depth in metres clipped to ``[min_depth, max_depth]`` and, with
``normalize_depth``, mapped to ``[0, 1]`` by ``(d - min_depth) / (max_depth -
min_depth)``; the space is ``[min_depth, max_depth]`` or ``[0, 1]`` to match.  Where
nothing is within ``max_depth`` the depth is ``max_depth`` (1 normalized): the camera's
far plane is ``max_depth``.  (Habitat-sim reports 0 for "no surface", which the clip
turns into ``min_depth``; a closed indoor scene has no such pixel.)
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces


def rgb_space(height: int, width: int) -> spaces.Box:
    return spaces.Box(0, 255, (int(height), int(width), 3), np.uint8)


def depth_space(height: int, width: int, min_depth: float, max_depth: float, normalize: bool) -> spaces.Box:
    lo, hi = (0.0, 1.0) if normalize else (float(min_depth), float(max_depth))
    return spaces.Box(np.float32(lo), np.float32(hi), (int(height), int(width), 1), np.float32)


def habitat_depth(depth: np.ndarray, min_depth: float, max_depth: float, normalize: bool) -> np.ndarray:
    """z-depth (m, any shape) -> Habitat's depth observation (float32, same shape)."""
    d = np.clip(np.asarray(depth, np.float32), np.float32(min_depth), np.float32(max_depth))
    if normalize:
        d = (d - np.float32(min_depth)) / np.float32(max_depth - min_depth)
        np.clip(d, 0.0, 1.0, out=d)  # float32 rounding may put an end a hair outside
    return d


def camera_spaces(cfg) -> dict[str, spaces.Box]:
    """The ``rgb`` / ``depth`` entries of the observation space an :class:`EnvConfig` asks for."""
    out: dict[str, spaces.Box] = {}
    if "rgb" in cfg.sensors:
        out["rgb"] = rgb_space(cfg.height, cfg.width)
    if "depth" in cfg.sensors:
        out["depth"] = depth_space(cfg.height, cfg.width, cfg.min_depth, cfg.max_depth, cfg.normalize_depth)
    return out


__all__ = ["rgb_space", "depth_space", "habitat_depth", "camera_spaces"]
