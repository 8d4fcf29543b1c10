"""The ONE place that defines ARMP's feature layout: names, sizes, slices, mirroring.

Everything is in the robot's local frame at step i: origin at the base projected on
the ground, x along the heading (yaw of the trunk's x axis), z up. The ground of
the frame is ``ground_ref``: the mean terrain height over ``GROUND_SAMPLES`` points
on the heading line under the trunk, so that walking up a step raises the frame
continuously instead of by one jump when the base crosses the edge.

Input ``X`` (``INPUT``) = the state x_i (``STATE_BLOCKS``) + the root trajectory t_i
over K = 12 samples (6 past, 6 future, ``SAMPLE_OFFSETS`` frames at 30 Hz):
planar positions, directions, velocities, speeds, and terrain heights under each
sample (left / centre / right, ``TERRAIN_LATERAL`` m across the sample's heading,
relative to ``ground_ref``), and the forward terrain probes (``probe_terrain``): the
terrain height minus ``ground_ref`` at ``PROBE_AHEAD`` (21 points, 0 to 1 m ahead on
the heading line, the paper's 21 obstacle sensors within 1 m), which let the network
tell a 0.4 m-deep box (up, then down again) from a stair (up, then up again) before
the trajectory samples reach it. ``INPUT_V1`` is the layout without them; models
saved with it still load and run.

Output ``Y`` (``OUTPUT``) = x_{i+1} in the frame of step i+1, the frame's motion
(dx, dy in frame i, dyaw) and the predicted future trajectory t'_{i+1} (6 future
samples, positions / directions / velocities) in frame i+1.

Blocks are declared once below; every slice, size, gating index and mirror rule is
derived from them. :func:`Layout.signature` is what a checkpoint stores and a load
compares.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

FPS = 30.0
DT = 1.0 / FPS
K = 12
SAMPLE_OFFSETS = np.array([-30, -25, -20, -15, -10, -5, 5, 10, 15, 20, 25, 30])
"""(K,) frame offsets of the trajectory samples: 6 past, 6 future (2 s at 30 Hz)."""
N_PAST = 6
FUTURE_OFFSETS = SAMPLE_OFFSETS[N_PAST:]
FUTURE_Z = FUTURE_OFFSETS / FPS
"""(6,) time z in s of each future sample, in (0, 1]: the blending variable."""
TERRAIN_LATERAL = np.array([-0.2, 0.0, 0.2])
"""(3,) lateral offsets (m, left positive: right, centre, left) of the terrain samples."""
PROBE_AHEAD = np.linspace(0.0, 1.0, 21)
"""(21,) distances (m, along the heading from the base) of the forward terrain probes."""
GROUND_SAMPLES = np.linspace(-0.3, 0.3, 9)
"""(9,) offsets (m, along the heading) averaged into the frame's ground height."""
SMOOTH_FRAMES = 9
"""Centred moving-average width (frames) of the trajectory velocities."""
N_LEGS = 4
LEG_MIRROR = np.array([1, 0, 3, 2])  # FR<->FL, RR<->RL


def heading_vec(yaw: np.ndarray) -> np.ndarray:
    """(...,) rad -> (..., 2) unit heading vectors (cos, sin), in the yaw's frame (the
    ``traj_dir`` feature before it is rotated into the local frame)."""
    c = np.cos(yaw)
    out = np.empty(np.shape(c) + (2,), dtype=np.result_type(c))
    out[..., 0] = c
    out[..., 1] = np.sin(yaw)
    return out


@dataclass(frozen=True)
class Block:
    """One named feature block.

    size : number of columns. mirror_sign : (size,) sign applied under the
    left/right mirror (y -> -y); mirror_perm : (size,) column permutation under it
    (legs / lateral samples swap), applied before the sign.
    """

    name: str
    size: int
    doc: str
    mirror_sign: tuple[float, ...]
    mirror_perm: tuple[int, ...]


def _xy(n: int) -> tuple[tuple[float, ...], tuple[int, ...]]:
    """n planar vectors (x, y) interleaved: mirror negates y."""
    return (1.0, -1.0) * n, tuple(range(2 * n))


def _vec3_per_leg(sign3: tuple[float, float, float]) -> tuple[tuple[float, ...], tuple[int, ...]]:
    perm = tuple(int(LEG_MIRROR[leg]) * 3 + c for leg in range(N_LEGS) for c in range(3))
    return sign3 * N_LEGS, perm


def _block(name: str, size: int, doc: str, mirror=None) -> Block:
    sign, perm = mirror if mirror is not None else ((1.0,) * size, tuple(range(size)))
    if len(sign) != size or sorted(perm) != list(range(size)):
        raise ValueError(f"block {name}: mirror rule does not match size {size}")  # pragma: no cover
    return Block(name, size, doc, tuple(float(s) for s in sign), tuple(perm))


def _terrain_mirror() -> tuple[tuple[float, ...], tuple[int, ...]]:
    # (K, 3) lateral samples per trajectory sample; mirror swaps right <-> left
    perm = tuple(k * 3 + (2 - j) for k in range(K) for j in range(3))
    return (1.0,) * (3 * K), perm


# 6D orientation = first two columns of R (r00, r10, r20, r01, r11, r21), column-major
_ROT6D_MIRROR = ((1.0, -1.0, 1.0, -1.0, 1.0, -1.0), tuple(range(6)))  # M R M, M = diag(1, -1, 1)

STATE_BLOCKS: tuple[Block, ...] = (
    _block("root_height", 1, "base z minus ground_ref, m"),
    _block("root_vel", 3, "base velocity, local, m/s", ((1.0, -1.0, 1.0), (0, 1, 2))),
    _block("root_rot6d", 6, "trunk orientation relative to the heading frame, 6D", _ROT6D_MIRROR),
    _block("root_angvel", 3, "trunk angular velocity, local, rad/s", ((-1.0, 1.0, -1.0), (0, 1, 2))),
    _block("feet_pos", 12, "toe centres (FR, FL, RR, RL) x (x, y, z), local, m", _vec3_per_leg((1.0, -1.0, 1.0))),
    _block("feet_vel", 12, "toe velocities, local, m/s", _vec3_per_leg((1.0, -1.0, 1.0))),
    _block("contacts", 4, "foot contacts (1 stance, 0 swing)", ((1.0,) * 4, tuple(int(i) for i in LEG_MIRROR))),
)

TRAJ_BLOCKS: tuple[Block, ...] = (
    _block("traj_pos", 2 * K, "sample base xy, local, m (K x (x, y))", _xy(K)),
    _block("traj_dir", 2 * K, "sample heading unit vectors, local (K x (x, y))", _xy(K)),
    _block("traj_vel", 2 * K, "sample planar base velocity, local, m/s (K x (x, y))", _xy(K)),
    _block("traj_speed", K, "sample planar speed, m/s"),
    _block("traj_terrain", 3 * K, "terrain height minus ground_ref at (right, centre, left) of each sample, m",
           _terrain_mirror()),
)

PROBE_BLOCKS: tuple[Block, ...] = (
    _block("probe_terrain", len(PROBE_AHEAD), "terrain height minus ground_ref at PROBE_AHEAD m ahead on the "
           "heading line, m"),
)
"""Last in the input, so every other column keeps its place in ``INPUT_V1``."""

NF = len(FUTURE_OFFSETS)
OUTPUT_EXTRA: tuple[Block, ...] = (
    _block("delta", 3, "next frame origin (dx, dy) in this frame, m, and dyaw, rad", ((1.0, -1.0, -1.0), (0, 1, 2))),
    _block("future_pos", 2 * NF, "predicted future sample xy, next frame, m", _xy(NF)),
    _block("future_dir", 2 * NF, "predicted future heading vectors, next frame", _xy(NF)),
    _block("future_vel", 2 * NF, "predicted future planar velocity, next frame, m/s", _xy(NF)),
)

GATING_BLOCKS: tuple[str, ...] = ("root_vel", "feet_vel", "contacts", "traj_vel", "traj_speed")
"""Input blocks the gating network sees (MANN: foot velocities and the command)."""


class Layout:
    """An ordered set of :class:`Block` s laid out side by side in one vector."""

    def __init__(self, name: str, blocks: tuple[Block, ...]):
        names = [b.name for b in blocks]
        if len(set(names)) != len(names):
            raise ValueError(f"layout {name}: duplicate block names {names}")  # pragma: no cover
        self.name = name
        self.blocks = blocks
        self.slices: dict[str, slice] = {}
        at = 0
        for b in blocks:
            self.slices[b.name] = slice(at, at + b.size)
            at += b.size
        self.size = at

    def __repr__(self) -> str:
        return f"Layout({self.describe()})"

    def describe(self) -> str:
        """``name: block[size] ...`` (what error messages print)."""
        return f"{self.name}[{self.size}]: " + " ".join(f"{b.name}[{b.size}]" for b in self.blocks)

    def signature(self) -> list[list]:
        """JSON-able [[name, size], ...]: what a checkpoint stores and a load compares."""
        return [[b.name, b.size] for b in self.blocks]

    def __contains__(self, name: str) -> bool:
        return name in self.slices

    def get(self, arr: np.ndarray, name: str) -> np.ndarray:
        """View of block ``name`` in ``arr (..., size)``."""
        return arr[..., self.slices[name]]

    def pack(self, parts: dict[str, np.ndarray]) -> np.ndarray:
        """(n, size) from ``{name: (n, block size)}``; every block exactly once."""
        missing = [b.name for b in self.blocks if b.name not in parts]
        extra = sorted(set(parts) - set(self.slices))
        if missing or extra:
            raise ValueError(f"{self.name}.pack: missing blocks {missing}, unknown blocks {extra}")
        n = next(iter(parts.values())).shape[0]
        out = np.empty((n, self.size), dtype=np.float64)
        for b in self.blocks:
            v = np.asarray(parts[b.name], dtype=np.float64).reshape(n, -1)
            if v.shape[1] != b.size:
                raise ValueError(f"{self.name}.pack: block {b.name} has {v.shape[1]} columns, expected {b.size}")
            out[:, self.slices[b.name]] = v
        return out

    def indices(self, names) -> np.ndarray:
        """Column indices of the named blocks, in order."""
        return np.concatenate([np.arange(self.size)[self.slices[n]] for n in names])

    @cached_property
    def _mirror(self) -> tuple[np.ndarray, np.ndarray]:
        perm = np.empty(self.size, dtype=np.int64)
        sign = np.empty(self.size)
        for b in self.blocks:
            s = self.slices[b.name]
            perm[s] = s.start + np.asarray(b.mirror_perm)
            sign[s] = b.mirror_sign
        return perm, sign

    def mirror(self, arr: np.ndarray) -> np.ndarray:
        """Left/right mirror image (y -> -y, legs and lateral samples swapped) of ``arr (..., size)``."""
        perm, sign = self._mirror
        return arr[..., perm] * sign


STATE = Layout("state", STATE_BLOCKS)
INPUT = Layout("armp-input-v2", STATE_BLOCKS + TRAJ_BLOCKS + PROBE_BLOCKS)
INPUT_V1 = Layout("armp-input-v1", STATE_BLOCKS + TRAJ_BLOCKS)
"""The input before the forward probes (the same columns, less the last block)."""
INPUT_LAYOUTS: tuple[Layout, ...] = (INPUT, INPUT_V1)
"""Input layouts this code runs: a model's is the one whose size is its input size."""
OUTPUT = Layout("armp-output-v1", STATE_BLOCKS + OUTPUT_EXTRA)
GATING_INDEX = INPUT.indices(GATING_BLOCKS)
"""(G,) columns of ``X`` fed to the gating network (the same in every input layout)."""


def input_layout(n_in: int) -> Layout:
    """The :data:`INPUT_LAYOUTS` entry of ``n_in`` columns (ValueError when none)."""
    for lay in INPUT_LAYOUTS:
        if lay.size == n_in:
            return lay
    raise ValueError(f"no input layout has {n_in} columns; known: "
                     + "; ".join(lay.describe() for lay in INPUT_LAYOUTS))

__all__ = ["Block", "Layout", "STATE", "INPUT", "INPUT_V1", "INPUT_LAYOUTS", "input_layout", "PROBE_AHEAD", "OUTPUT", "GATING_BLOCKS", "GATING_INDEX", "K", "FPS", "DT",
           "SAMPLE_OFFSETS", "FUTURE_OFFSETS", "FUTURE_Z", "N_PAST", "NF", "TERRAIN_LATERAL", "GROUND_SAMPLES",
           "SMOOTH_FRAMES", "heading_vec"]
