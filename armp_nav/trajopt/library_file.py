"""The motion-library file: its format, and the one loader, which refuses what it cannot trust.

File format (``format_version`` 1, numpy ``.npz``, all frames at ``fps`` = 30)::

    format_version  ()        int   1
    fps             ()        float 30
    traj_id         (N,)      int   trajectory of each frame (0..n_traj-1, frames contiguous)
    base_pos        (N, 3)    world, trunk-frame origin, m
    base_quat       (N, 4)    world, (x, y, z, w), unit
    base_vel        (N, 3)    world, trunk origin velocity, m/s
    base_angvel     (N, 3)    world, rad/s
    feet_pos        (N, 4, 3) world, toe-sphere centres (FR, FL, RR, RL), m
    feet_vel        (N, 4, 3) world, m/s (forward differences, last frame repeated)
    feet_force      (N, 4, 3) world, ground reaction on each foot, N
    contacts        (N, 4)    bool
    phase           (N,)      gait phase in [0, 1)
    gait            (N,)      int index into ``gait_names``
    terrain_heights (N, S)    terrain height minus the base's ground height at the
                              ``terrain_offsets (S, 2)`` points of the robot's local
                              frame (x along heading, y left), m
    command         (N, 3)    the window's command (vx, vy, yaw rate), local frame
    gait_names      (G,)      str
    terrain_offsets (S, 2)    m, local frame
    meta_json       ()        str, JSON list, one dict per trajectory: gait(s),
                              terrain (kind, edges, rises, slope), seed, windows,
                              frames, solve statistics (per window: status,
                              iterations, seconds), ``mirrored`` (bool) and
                              ``mirrored_of`` (traj_id of the original, -1)
    build_json      ()        str, JSON: LibraryConfig, TrajOptConfig, totals

:func:`load_library` is the only reader. Whatever is wrong with a file -- missing, not a
zip, truncated, flipped bytes, a foreign ``.npz``, a missing key, a wrong shape or dtype,
a pickled (object) array, NaN or inf in a frame, a non-unit quaternion, metadata that does
not match the frames -- it raises :class:`armp_nav.errors.LibraryFileError` naming the
file and the reason (and the trajectory, for a bad frame), before any array is used.
Arrays are read with ``allow_pickle=False``, so loading never runs code from the file, and
each array's declared size is checked against the zip member before it is read (at most
``MAX_LIBRARY_BYTES`` uncompressed in all), so a forged header cannot exhaust memory.
"""

from __future__ import annotations

import hashlib
import json
import lzma
import math
import os
import struct
import zipfile
import zlib
from dataclasses import dataclass

import numpy as np

from navmesh.fileio import npy_header
from armp_nav.errors import InvalidConfigError, LibraryFileError
from armp_nav.trajopt.terrain import Terrain

FORMAT_VERSION = 1
MAX_LIBRARY_BYTES = 16 * 2**30  # uncompressed; a 45-minute library holds ~80 MB

# per-frame arrays: trailing shape (None: any size, checked against terrain_offsets) and dtype kinds
FRAME_ARRAYS: dict[str, tuple[tuple, str]] = {
    "traj_id": ((), "iu"),
    "base_pos": ((3,), "f"),
    "base_quat": ((4,), "f"),
    "base_vel": ((3,), "f"),
    "base_angvel": ((3,), "f"),
    "feet_pos": ((4, 3), "f"),
    "feet_vel": ((4, 3), "f"),
    "feet_force": ((4, 3), "f"),
    "contacts": ((4,), "b"),
    "phase": ((), "f"),
    "gait": ((), "iu"),
    "terrain_heights": ((None,), "f"),
    "command": ((3,), "f"),
}
OTHER_ARRAYS = ("format_version", "fps", "gait_names", "terrain_offsets", "meta_json", "build_json")
QUAT_NORM_TOL = 1e-6

# what reading a damaged zip / npy member raises, besides OSError and ValueError
_READ_ERRORS = (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error, lzma.LZMAError,
                struct.error, NotImplementedError, RuntimeError, OverflowError)


@dataclass
class Library:
    """A loaded, validated library file; ``trajectory(i)`` returns one trajectory's frames."""

    arrays: dict[str, np.ndarray]
    meta: list[dict]
    build: dict

    @property
    def fps(self) -> float:
        return float(self.arrays["fps"])

    def trajectory(self, i: int) -> dict[str, np.ndarray]:
        """Trajectory ``i``'s per-frame arrays, (T, ...) each."""
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i < len(self.meta):
            raise LibraryFileError(f"trajectory id must be an int in [0, {len(self.meta) - 1}], got {i!r}")
        sel = self.arrays["traj_id"] == i
        n = sel.shape[0]
        return {k: v[sel] for k, v in self.arrays.items() if v.ndim >= 1 and v.shape[0] == n}

    def terrain(self, i: int) -> Terrain:
        return terrain_of(self.meta[i]["terrain"])


def terrain_of(t: dict) -> Terrain:
    """The :class:`Terrain` of a trajectory's ``meta["terrain"]`` dict."""
    forbidden = ((t["edges"][0], t["edges"][1]),) if t["kind"] == "box" else ()
    return Terrain(t["kind"], tuple(t["slope"]), tuple(t["edges"]), tuple(t["rises"]), forbidden)


def load_library(path: str) -> Library:
    """Read and validate the library file at ``path`` (see the module docstring)."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise LibraryFileError(f"library file {path!r} does not exist")
    if not os.path.isfile(path):
        raise LibraryFileError(f"library file {path!r} is not a regular file")
    arrays = _read_npz(path)
    v = arrays.get("format_version")
    if v is None or v.shape != () or v.dtype.kind not in "iu":
        raise LibraryFileError(f"{path!r} is not a motion library: no integer format_version "
                               f"(keys: {sorted(arrays)[:8]})")
    if int(v) != FORMAT_VERSION:
        raise LibraryFileError(f"{path!r} has format_version {int(v)}, this code reads {FORMAT_VERSION}")
    missing = [k for k in (*FRAME_ARRAYS, *OTHER_ARRAYS) if k not in arrays]
    if missing:
        raise LibraryFileError(f"{path!r} lacks {missing}; a format-{FORMAT_VERSION} library has "
                               f"{sorted((*FRAME_ARRAYS, *OTHER_ARRAYS))}")
    meta, build = _check_arrays(path, arrays)
    return Library(arrays, meta, build)


def _read_npz(path: str) -> dict[str, np.ndarray]:
    """Every array of the ``.npz`` at ``path``, no pickles, sizes checked before reading."""
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
            total = sum(i.file_size for i in infos)
            if total > MAX_LIBRARY_BYTES:
                raise LibraryFileError(f"{path!r} unpacks to {total / 2**30:.1f} GiB, more than the "
                                       f"{MAX_LIBRARY_BYTES / 2**30:.0f} GiB a library may hold")
            arrays = {}
            for info in infos:
                name = info.filename
                if not name.endswith(".npy") or name[:-4] in arrays:
                    raise LibraryFileError(f"{path!r} is not a numpy .npz archive: it holds {name!r}")
                with zf.open(info) as f:
                    shape, dtype = npy_header(f, f"array {name[:-4]!r}")
                    shape, offset = tuple(int(n) for n in shape), f.tell()
                if dtype.hasobject:
                    raise LibraryFileError(f"{path!r}: array {name[:-4]!r} holds Python objects; "
                                           "a library holds only numbers and strings (pickles are never loaded)")
                if offset + math.prod(shape) * dtype.itemsize != info.file_size:
                    raise LibraryFileError(f"{path!r}: array {name[:-4]!r} declares shape {shape} {dtype}, "
                                           f"which does not match its {info.file_size} bytes (truncated or corrupt)")
                with zf.open(info) as f:
                    arrays[name[:-4]] = np.lib.format.read_array(f, allow_pickle=False)
    except LibraryFileError:
        raise
    except _READ_ERRORS as exc:
        raise LibraryFileError(f"{path!r} is not a readable npz library: {type(exc).__name__}: {exc}") from exc
    return arrays


def _check_arrays(path: str, a: dict[str, np.ndarray]) -> tuple[list[dict], dict]:
    """Shapes, dtypes, finiteness and metadata of a format-1 library; returns (meta, build)."""

    def fail(why: str) -> None:
        raise LibraryFileError(f"{path!r}: {why}")

    for key, kinds in (("fps", "f"), ("meta_json", "U"), ("build_json", "U")):
        if a[key].shape != () or a[key].dtype.kind not in kinds:
            fail(f"{key} must be a scalar of kind {kinds!r}, got shape {a[key].shape} dtype {a[key].dtype}")
    fps = float(a["fps"])
    if not 1.0 <= fps <= 1000.0:
        fail(f"fps must be in [1, 1000], got {fps}")
    if a["gait_names"].ndim != 1 or a["gait_names"].dtype.kind != "U" or a["gait_names"].size == 0:
        fail(f"gait_names must be a non-empty (G,) str array, got shape {a['gait_names'].shape} "
             f"dtype {a['gait_names'].dtype}")
    off = a["terrain_offsets"]
    if off.ndim != 2 or off.shape[1] != 2 or off.dtype.kind != "f" or not np.isfinite(off).all():
        fail(f"terrain_offsets must be a finite (S, 2) float array, got shape {off.shape} dtype {off.dtype}")
    tid = a["traj_id"]
    n = tid.shape[0] if tid.ndim == 1 else -1
    if n < 1:
        fail(f"traj_id must be a non-empty (N,) int array, got shape {tid.shape}")
    for key, (trail, kinds) in FRAME_ARRAYS.items():
        want = (n,) + tuple(off.shape[0] if t is None else t for t in trail)
        v = a[key]
        if v.shape != want or v.dtype.kind not in kinds:
            fail(f"{key} must have shape {want} and dtype kind {kinds!r}, got shape {v.shape} dtype {v.dtype}")
    steps = np.diff(tid)
    if tid[0] != 0 or ((steps != 0) & (steps != 1)).any():
        fail("traj_id must run 0, 1, 2, ... with each trajectory's frames contiguous")
    n_traj = int(tid[-1]) + 1
    first = np.r_[0, np.flatnonzero(steps) + 1]  # first frame of each trajectory

    def where(frame: int) -> str:
        t = int(tid[frame])
        return f"trajectory {t} (frame {frame - first[t]} of it)"

    for key, (_, kinds) in FRAME_ARRAYS.items():
        if kinds == "f":
            bad = ~np.isfinite(a[key].reshape(n, -1)).all(1)
            if bad.any():
                k = int(np.argmax(bad))
                others = len(np.unique(tid[bad])) - 1
                fail(f"{where(k)} has non-finite {key}" + (f" (and {others} more trajectories)" if others else ""))
    norm = np.linalg.norm(a["base_quat"], axis=1)
    bad = np.abs(norm - 1.0) > QUAT_NORM_TOL
    if bad.any():
        k = int(np.argmax(bad))
        fail(f"{where(k)} has a base_quat of norm {norm[k]:.6g}, not a unit quaternion")
    bad = (a["phase"] < 0.0) | (a["phase"] > 1.0)
    if bad.any():
        k = int(np.argmax(bad))
        fail(f"{where(k)} has gait phase {a['phase'][k]:.6g} outside [0, 1]")
    if (a["gait"] < 0).any():
        fail(f"{where(int(np.argmax(a['gait'] < 0)))} has a negative gait index")
    try:
        meta = json.loads(str(a["meta_json"]))
        build = json.loads(str(a["build_json"]))
    except ValueError as exc:
        fail(f"meta_json / build_json is not JSON: {exc}")
    if not isinstance(build, dict):
        fail(f"build_json must hold a JSON object, got {type(build).__name__}")
    if not isinstance(meta, list) or len(meta) != n_traj:
        fail(f"meta_json must be a list of {n_traj} trajectory dicts (one per traj_id), got "
             f"{len(meta) if isinstance(meta, list) else type(meta).__name__}")
    for i, m in enumerate(meta):
        _check_meta(fail, i, m, n_traj)
    return meta, build


def _check_meta(fail, i: int, m, n_traj: int) -> None:
    """One trajectory's metadata: what the loaders and trainers read from it."""
    if not isinstance(m, dict):
        fail(f"trajectory {i}'s metadata must be a JSON object, got {type(m).__name__}")
    if not isinstance(m.get("kind"), str):
        fail(f"trajectory {i}'s metadata lacks a 'kind' string")
    gaits = m.get("gaits")
    if not isinstance(gaits, list) or not all(isinstance(g, str) for g in gaits):
        fail(f"trajectory {i}'s metadata lacks a 'gaits' list of strings")
    if m.get("mirrored"):
        src = m.get("mirrored_of")
        if isinstance(src, bool) or not isinstance(src, int) or not 0 <= src < n_traj:
            fail(f"trajectory {i} is mirrored but its 'mirrored_of' {src!r} is not a trajectory id")
    t = m.get("terrain")
    ok = isinstance(t, dict) and isinstance(t.get("kind"), str) and all(
        isinstance(t.get(k), list) and all(_finite_number(x) for x in t[k]) for k in ("edges", "rises", "slope"))
    if not ok or len(t["slope"]) != 2 or (t["kind"] == "box" and len(t["edges"]) < 2):
        fail(f"trajectory {i}'s terrain must be {{kind, edges, rises, slope (2)}} with finite numbers, got {t!r}"[:400])
    try:
        terrain_of(t)
    except InvalidConfigError as exc:
        fail(f"trajectory {i}'s terrain is invalid: {exc}")


def _finite_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def library_manifest(path: str, command: str | None = None) -> dict:
    """A small JSON-able description of a library file, to ship beside what is trained
    from it (the library itself stays out of git): how to rebuild it, what is in it,
    its sha256."""
    import subprocess

    import armp_nav

    lib = load_library(path)
    build, meta = lib.build, lib.meta
    with open(path, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5,
                                cwd=os.path.dirname(os.path.abspath(__file__))).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        commit = None
    cfg = build.get("library", {})
    kinds: dict[str, int] = {}
    for m in meta:
        kinds[m.get("kind", "?")] = kinds.get(m.get("kind", "?"), 0) + 1
    n_frames = len(lib.arrays["traj_id"])
    return {
        "file": os.path.basename(path),
        "sha256": digest,
        "format_version": int(lib.arrays["format_version"]),
        "command": command or (
            f"armp-nav build-library --out {os.path.basename(path)} --minutes {cfg.get('minutes')} "
            f"--workers {cfg.get('workers')} --seed {cfg.get('seed')}" + ("" if cfg.get("mirror", True) else " --no-mirror")
        ),
        "armp_nav_version": armp_nav.__version__,
        "code_commit": commit,
        "frames": int(build.get("n_frames", n_frames)),
        "trajectories": int(build.get("n_traj", len(meta))),
        "mirrored": int(build.get("n_mirrored", 0)),
        "motion_s": float(build.get("motion_s", n_frames / lib.fps)),
        "solves": build.get("solves"),
        "failed": build.get("failed"),
        "build_wall_s": build.get("wall_s"),
        "trajectories_by_kind": kinds,
        "by_case": build.get("by_case", {}),
        "library_config": cfg,
    }


__all__ = ["FORMAT_VERSION", "MAX_LIBRARY_BYTES", "Library", "library_manifest", "load_library", "terrain_of"]
