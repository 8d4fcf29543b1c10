"""Motion-library builder: randomised tasks -> stitched SRBD windows -> one npz file.

The file it writes: :mod:`armp_nav.trajopt.library_file` (format, validated loader).

Trajectories are lists of windows (``window_s`` seconds each) solved in order,
each starting from the previous window's final knot (position, velocity,
orientation, angular velocity, feet and swing-foot velocity), so stitched motion is
continuous (forces too, softly: the first knot's force is pulled towards the previous
window's last); the shared knot is kept once. Each window is warm-started from the last
solved window of the trajectory with the same contact schedule. A jump lands into the
next window's commanded speed. A window whose solve fails or whose
frames fail :func:`armp_nav.trajopt.check.check_motion` is retried once, cold, with
its command halfway from the previous window's (the speed it starts with; a window with the
leg-clearance constraint also samples its legs one point denser, see :func:`_retry_config`) and
otherwise ends its trajectory there (its prefix is kept if at
least ``min_traj_s`` long). Solved windows are cached under ``<out>.cache/`` keyed
by a hash of everything that determines them (each entry written atomically, and only for a
genuine solver outcome: a solve stopped by SIGINT / SIGTERM raises instead, see
:mod:`armp_nav.interrupts`), so a build interrupted by SIGINT, SIGTERM or SIGKILL resumes
to the file an uninterrupted build writes. The same seed and settings give the same file.

With ``mirror`` (the default) every kept trajectory is followed by its left/right mirror
image (:mod:`armp_nav.trajopt.mirror`), re-checked like a solve; ``mirrored_of`` in its
metadata names the original.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import time
from dataclasses import asdict, dataclass

import numpy as np

from armp_nav.errors import InvalidConfigError, LibraryFileError
from armp_nav.geometry import matrix_to_quat
from armp_nav.interrupts import pool_map, stop_on_signals
from armp_nav.robot import aliengo
from armp_nav.trajopt.check import CheckLimits, check_motion
from armp_nav.trajopt.gaits import GAIT_NAMES, jump_schedule, periodic_schedule
from armp_nav.trajopt.library_file import (  # the file it writes; re-exported for the builder's callers
    FORMAT_VERSION, Library, library_manifest, load_library, terrain_of,
)
from armp_nav.trajopt.mirror import mirror_frames
from armp_nav.trajopt.srbd import (
    SolveResult, StartState, TrajOptConfig, rotation_zyx, solve_window, uses_leg_clearance,
)
from armp_nav.trajopt.terrain import BOX_DEPTH, Terrain, make_terrain

SOLVER_VERSION = 9  # bump when a change to the problem invalidates cached windows
TERRAIN_OFFSETS = np.array([(x, y) for x in (-0.4, 0.0, 0.4, 0.8, 1.2) for y in (-0.2, 0.0, 0.2)])
TASK_KINDS = ("locomotion", "turn", "slope", "stairs_up", "stairs_down", "jump")

# command ranges (vx max, vy max, yaw-rate max) and gait-frequency ranges per gait
_GAIT_RANGES = {
    "stand": ((0.0, 0.0, 0.0), (1.0, 1.0)),
    "walk": ((0.4, 0.15, 0.5), (1.0, 1.4)),
    "trot": ((0.8, 0.25, 0.8), (1.8, 2.5)),
    "pace": ((0.4, 0.1, 0.4), (2.0, 2.5)),
    "bound": ((0.5, 0.0, 0.3), (2.0, 2.5)),
    "pronk": ((0.4, 0.1, 0.3), (2.0, 2.5)),
}


@dataclass(frozen=True)
class LibraryConfig:
    """What to build. ``minutes`` of planned motion over randomised trajectories."""

    minutes: float = 45.0
    seed: int = 0
    traj_s: tuple[float, float] = (20.0, 60.0)  # planned trajectory length range, s
    window_s: float = 2.0
    min_traj_s: float = 2.0
    task_weights: tuple[float, ...] = (0.35, 0.1, 0.1, 0.15, 0.15, 0.15)  # TASK_KINDS order
    workers: int = 1
    executor: str = "process"
    address: str | None = None
    mirror: bool = True  # also store each trajectory's left/right mirror image (re-checked)

    def __post_init__(self) -> None:
        def need(cond: bool, name: str, what: str) -> None:
            if not cond:
                raise InvalidConfigError(f"LibraryConfig.{name} must be {what}, got {getattr(self, name)!r}")

        need(self.minutes > 0, "minutes", "> 0")
        need(isinstance(self.seed, int) and self.seed >= 0, "seed", "an int >= 0")
        need(len(self.traj_s) == 2 and 0 < self.traj_s[0] <= self.traj_s[1], "traj_s",
             "(lo, hi) with 0 < lo <= hi seconds")
        need(1.0 <= self.window_s <= 6.0 and abs(self.window_s * 2 - round(self.window_s * 2)) < 1e-9,
             "window_s", "a multiple of 0.5 s in [1, 6]")
        need(len(self.task_weights) == len(TASK_KINDS) and all(w >= 0 for w in self.task_weights)
             and sum(self.task_weights) > 0, "task_weights",
             f"{len(TASK_KINDS)} non-negative weights for {TASK_KINDS}")
        need(isinstance(self.workers, int) and self.workers >= 1, "workers", "an int >= 1")
        need(self.executor in ("process", "ray"), "executor", "'process' or 'ray'")
        need(self.address is None or self.executor == "ray", "address", "None unless executor is 'ray'")


@dataclass(frozen=True)
class WindowSpec:
    gait: str
    freq: float
    command: tuple[float, float, float]  # vx, vy (local), yaw rate
    duration: float


@dataclass(frozen=True)
class TrajectorySpec:
    index: int
    kind: str
    seed: int
    terrain: Terrain
    windows: tuple[WindowSpec, ...]
    jump_window: int = -1  # index of the jump window, -1 if none


def plan_trajectories(cfg: LibraryConfig) -> list[TrajectorySpec]:
    """Deterministic list of trajectory specs totalling at least ``cfg.minutes``."""
    rng = np.random.default_rng(cfg.seed)
    weights = np.asarray(cfg.task_weights, dtype=float) / sum(cfg.task_weights)
    specs: list[TrajectorySpec] = []
    total = 0.0
    while total < cfg.minutes * 60.0 - 1e-9:
        i = len(specs)
        kind = str(rng.choice(TASK_KINDS, p=weights))
        budget = min(float(rng.uniform(*cfg.traj_s)), cfg.minutes * 60.0 - total)
        n_win = max(1, int(round(budget / cfg.window_s)))
        specs.append(_plan_one(i, kind, n_win, cfg, rng))
        total += sum(w.duration for w in specs[-1].windows)
    return specs


def _plan_one(i: int, kind: str, n_win: int, cfg: LibraryConfig, rng: np.random.Generator) -> TrajectorySpec:
    spec = _plan_raw(i, kind, n_win, cfg, rng)
    # whole gait cycles per window: every window starts and ends at phase 0, feet down
    wins = tuple(w if w.gait == "jump" else
                 dataclasses.replace(w, freq=max(1.0, round(w.freq * w.duration)) / w.duration)
                 for w in spec.windows)
    return dataclasses.replace(spec, windows=wins)


def _plan_raw(i: int, kind: str, n_win: int, cfg: LibraryConfig, rng: np.random.Generator) -> TrajectorySpec:
    seed = int(rng.integers(2**31))
    W = cfg.window_s
    if kind in ("locomotion", "turn"):
        gait = "trot" if kind == "turn" else str(rng.choice(["walk", "trot", "trot", "pace", "bound", "pronk", "stand"]))
        (vx, vy, wz), fr = _GAIT_RANGES[gait]
        freq = float(rng.uniform(*fr)) if gait != "stand" else 1.0
        wins = []
        for _ in range(n_win):
            if kind == "turn":
                cmd = (0.0, 0.0, float(rng.choice([-1, 1]) * rng.uniform(0.3, wz)))
            else:
                cmd = (float(rng.uniform(-0.3 * vx, vx)), float(rng.uniform(-vy, vy)), float(rng.uniform(-wz, wz)))
            wins.append(WindowSpec(gait, freq, cmd, W))
        return TrajectorySpec(i, kind, seed, make_terrain("flat"), tuple(wins))
    if kind == "slope":
        deg = float(rng.choice([-1, 1]) * rng.uniform(5.0, 12.0))
        freq = float(rng.uniform(1.8, 2.3))
        wins = tuple(WindowSpec("trot", freq, (float(rng.uniform(0.1, 0.4)), 0.0, 0.0), W) for _ in range(n_win))
        return TrajectorySpec(i, kind, seed, make_terrain("slope", slope_deg=deg), wins)
    if kind in ("stairs_up", "stairs_down"):
        # approach, then one window per step, then walk off; steps start 0.5 m ahead
        n_steps = int(np.clip(n_win - 2, 1, 8))
        # whole cycles per window: 1.5 or 2 Hz up; down 2 or 2.5 Hz (at 1.5 Hz the third window
        # down, both front feet a step below the hind ones, often does not converge)
        freq = float(rng.uniform(1.6, 2.0) if kind == "stairs_up" else rng.uniform(1.8, 2.6))
        wins = [WindowSpec("trot", freq, (0.25, 0.0, 0.0), W)]
        wins += [WindowSpec("trot", freq, (0.15, 0.0, 0.0), W) for _ in range(n_steps)]
        wins += [WindowSpec("trot", freq, (0.25, 0.0, 0.0), W)]
        return TrajectorySpec(i, kind, seed, make_terrain(kind, x0=0.75, n_steps=n_steps), tuple(wins))
    # jump: stand or trot towards the box (0-2 windows at 0.2-0.5 m/s, ending 0.35-0.55 m
    # before it), two-hop over it landing into the next window's speed, trot on
    freq = float(rng.uniform(1.8, 2.5))
    n_before = int(rng.integers(0, 3)) if n_win > 2 else 0
    speed = float(rng.uniform(0.2, 0.5)) if n_before else 0.0
    gap = float(rng.uniform(0.35, 0.55)) if n_before else 0.45
    wins = [WindowSpec("trot", freq, (speed, 0.0, 0.0), W) for _ in range(n_before)]
    wins.append(WindowSpec("jump", freq, (0.0, 0.0, 0.0), 1.5))
    wins += [WindowSpec("trot", freq, (float(rng.uniform(0.1, 0.4)), 0.0, 0.0), W)
             for _ in range(max(1, n_win - n_before - 1))]
    x_box = speed * W * n_before + gap
    return TrajectorySpec(i, kind, seed, make_terrain("box", x0=x_box), tuple(wins), jump_window=n_before)


def initial_state(terrain: Terrain | None = None) -> StartState:
    """Standing at the origin, heading +x, trunk level, feet at the nominal stance's xy on the
    terrain (z = 0 without one), the trunk ``standing_height`` above the feet's mean height."""
    rob = aliengo()
    feet = rob.nominal_feet + np.array([0.0, 0.0, rob.standing_height + rob.foot_radius])
    if terrain is not None:
        feet[:, 2] += terrain.height(feet[:, :2])
    base = np.array([0.0, 0.0, feet[:, 2].mean() + rob.standing_height])
    forces = np.zeros((4, 3))
    forces[:, 2] = rob.mass * 9.81 / 4.0  # standing still: the first forces continue these
    return StartState(com=base + rob.com_offset, vel=np.zeros(3), euler=np.zeros(3), omega=np.zeros(3),
                      feet=feet, feet_vel=np.zeros((4, 3)), forces=forces)


def window_target(start: StartState, w: WindowSpec, spec: TrajectorySpec, k: int,
                  heading: float | None = None) -> np.ndarray:
    """(3,) target base (x, y, yaw) of window k.

    ``heading``: the planned heading at the window start (the integrated yaw-rate commands);
    by default the start state's yaw. Using the plan keeps goal-tolerance drift from adding up.
    """
    rob = aliengo()
    base = start.com - rotation_zyx(start.euler) @ rob.com_offset
    yaw = start.euler[2] if heading is None else heading
    if w.gait == "jump":
        x_box = spec.terrain.edges[0]
        return np.array([x_box + BOX_DEPTH / 2 + 0.65, base[1], 0.0])
    vx, vy, wz = w.command
    # integrate the unicycle command over the window (midpoint heading)
    yaw_end = yaw + wz * w.duration
    mid = yaw + 0.5 * wz * w.duration
    d = np.array([np.cos(mid) * vx - np.sin(mid) * vy, np.sin(mid) * vx + np.cos(mid) * vy]) * w.duration
    return np.array([base[0] + d[0], base[1] + d[1], yaw_end])


def window_schedule(w: WindowSpec, phase0: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    if w.gait == "jump":
        return jump_schedule(dt)
    n = int(round(w.duration / dt)) + 1
    return periodic_schedule(w.gait, w.freq, n, dt, phase0)


def _frames_from(res, phase: np.ndarray, terrain: Terrain, gait_idx: int, command) -> dict[str, np.ndarray]:
    rob = aliengo()
    R = rotation_zyx(res.euler)
    base = res.com - R @ rob.com_offset
    w_world = np.einsum("tij,tj->ti", R, res.omega)
    base_vel = res.vel - np.cross(w_world, R @ rob.com_offset)
    quat = matrix_to_quat(R)
    T = base.shape[0]
    yaw = res.euler[:, 2]
    c, s = np.cos(yaw), np.sin(yaw)
    pts = base[:, None, :2] + np.stack([c[:, None] * TERRAIN_OFFSETS[:, 0] - s[:, None] * TERRAIN_OFFSETS[:, 1],
                                        s[:, None] * TERRAIN_OFFSETS[:, 0] + c[:, None] * TERRAIN_OFFSETS[:, 1]], -1)
    heights = terrain.height(pts) - terrain.height(base[:, :2])[:, None]
    return dict(base_pos=base, base_quat=quat, base_vel=base_vel, base_angvel=w_world,
                feet_pos=res.feet, feet_force=res.forces, contacts=res.contacts, phase=phase,
                gait=np.full(T, gait_idx), terrain_heights=heights,
                command=np.tile(np.asarray(command, dtype=float), (T, 1)),
                _com=res.com, _vel=res.vel, _euler=res.euler, _omega=res.omega, _ref=res.info["ref"])


def _cache_key(*parts) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(repr(p).encode() if not isinstance(p, np.ndarray) else np.ascontiguousarray(p).tobytes())
    return h.hexdigest()[:24]


# m: the check accepts legs this much closer than the NLP's margin: up to 1.9 mm where a segment
# sweeps past a box edge between two of the NLP's points (7 per segment), and the mirror image's
# trunk origin, rebuilt from the reflected COM (1.8 mm off the mid-plane), moves the legs ~0.5 mm
LEG_CHECK_TOLERANCE = 3e-3


def check_frames(frames, terrain: Terrain, tcfg: TrajOptConfig):
    """:func:`check_motion` with the limits ``tcfg`` implies (on a box terrain with
    ``leg_margin`` > 0: legs, trunk and swing toes clear of the box by the margins, less
    ``LEG_CHECK_TOLERANCE``)."""
    rob = aliengo()
    legs = tcfg.leg_margin > 0
    limits = CheckLimits(leg_clearance=tcfg.leg_margin - LEG_CHECK_TOLERANCE if legs else None,
                         toe_clearance=tcfg.toe_margin - LEG_CHECK_TOLERANCE if legs else None)
    return check_motion(frames, terrain, fps=1.0 / tcfg.dt, mu=tcfg.mu,
                        max_force=tcfg.max_force_factor * rob.mass * 9.81,
                        foot_box=np.asarray(tcfg.foot_box) + 1e-4, limits=limits)


def _retry_command(spec: TrajectorySpec, k: int) -> tuple[float, float, float]:
    """The command of window k's second attempt: halfway from the previous window's command
    (the speed the robot starts with) to its own, or half its own for a first window."""
    prev = spec.windows[k - 1].command if k > 0 and spec.windows[k - 1].gait != "jump" else (0.0, 0.0, 0.0)
    return tuple(0.5 * (a + b) for a, b in zip(prev, spec.windows[k].command))


def _retry_config(tcfg: TrajOptConfig) -> TrajOptConfig:
    """The settings of a window's second attempt: for a window with the leg-clearance constraint
    one more sample point per leg segment, a different discretisation of the same constraint
    (the check measures the exact clearance either way), so that a jump window, whose retry
    command changes nothing, does not repeat the same failing solve; the same for any other."""
    return dataclasses.replace(tcfg, leg_samples=tcfg.leg_samples + 1 if tcfg.leg_samples < 50 else 49)


def _jump_end_velocity(spec: TrajectorySpec, k: int, target: np.ndarray) -> np.ndarray:
    """(3,) world: a jump lands into the next window's commanded speed (standing if none)."""
    if k + 1 >= len(spec.windows):
        return np.zeros(3)
    vx, vy, _ = spec.windows[k + 1].command
    c, s = np.cos(target[2]), np.sin(target[2])
    return np.array([c * vx - s * vy, s * vx + c * vy, 0.0])


def _as_guess(frames: dict) -> SolveResult:
    """A solved window's frames as the warm start of the next window with the same schedule."""
    return SolveResult(success=True, status="", iterations=0, solve_time=0.0, build_time=0.0,
                       com=frames["_com"], vel=frames["_vel"], euler=frames["_euler"], omega=frames["_omega"],
                       feet=frames["feet_pos"], forces=frames["feet_force"], contacts=frames["contacts"],
                       info={"ref": frames["_ref"]})


def _tcfg_key(tcfg: TrajOptConfig, terrain: Terrain, start: StartState, target: np.ndarray) -> dict:
    """The settings that determine a window, for its cache key: a window without the leg-clearance
    constraint (:func:`armp_nav.trajopt.srbd.uses_leg_clearance`) is blind to the leg settings,
    so they are left out and its key stays what it was before they existed."""
    d = asdict(tcfg)
    if not uses_leg_clearance(terrain, float(start.com[0]), float(target[0]), tcfg):
        for name in tcfg.leg_fields():
            d.pop(name)
    return d


def _guess_digest(guess: SolveResult | None) -> str:
    if guess is None:
        return "none"
    return _cache_key(guess.com, guess.euler, guess.omega, guess.feet, guess.forces, guess.info["ref"])


def build_trajectory(spec: TrajectorySpec, tcfg: TrajOptConfig, cache_dir: str | None = None) -> dict:
    """Solve one trajectory's windows in order. Returns frames + metadata (+ stats).

    Each window starts from the previous window's last knot (state, feet, swing-foot
    velocity and forces, the latter softly continued) and is warm-started from the last
    solved window with the same contact schedule. A failed window is retried once, without
    the warm start, its command halfway from the previous window's (:func:`_retry_command`).
    """
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    start = initial_state(spec.terrain)
    phase0 = 0.0
    heading = 0.0
    chunks: list[dict] = []
    stats = dict(solves=0, failed=0, solve_time=0.0, build_time=0.0, statuses=[], cached=0, windows=[])
    gait_of = {g: i for i, g in enumerate(GAIT_NAMES)}
    guesses: dict[bytes, SolveResult] = {}
    for k, w in enumerate(spec.windows):
        done = False
        for attempt in range(2):
            ws = w if attempt == 0 else dataclasses.replace(w, command=_retry_command(spec, k))
            wcfg = tcfg if attempt == 0 else _retry_config(tcfg)
            contacts, phase = window_schedule(ws, phase0, tcfg.dt)
            target = window_target(start, ws, spec, k, heading)
            guess = guesses.get(contacts.tobytes()) if attempt == 0 else None
            end_vel = _jump_end_velocity(spec, k, target) if ws.gait == "jump" else None
            key = _cache_key(FORMAT_VERSION, SOLVER_VERSION, _tcfg_key(wcfg, spec.terrain, start, target),
                             spec.terrain, ws, phase0, contacts,
                             target, start.com, start.vel, start.euler, start.omega, start.feet, start.feet_vel,
                             start.forces, _guess_digest(guess), end_vel)
            path = os.path.join(cache_dir, key + ".npz") if cache_dir else None
            frames = None
            rec = dict(window=k, gait=ws.gait, attempt=attempt, warm=guess is not None)
            if path and os.path.exists(path):
                with np.load(path) as z:
                    if bool(z["ok"]):
                        frames = {n: z[n] for n in z.files if n not in ("ok", "status", "iters", "time")}
                    status = str(z["status"])
                    rec.update(iters=int(z["iters"]) if "iters" in z.files else -1,
                               solve_time=float(z["time"]) if "time" in z.files else 0.0)
                stats["cached"] += 1
                rec["cached"] = True
            else:
                res = solve_window(contacts, start, target, spec.terrain, wcfg, guess=guess, end_vel=end_vel)
                stats["solves"] += 1
                stats["solve_time"] += res.solve_time
                stats["build_time"] += res.build_time
                status = res.status
                rec.update(iters=res.iterations, solve_time=res.solve_time, build_time=res.build_time)
                if res.success:
                    frames = _frames_from(res, phase, spec.terrain, gait_of[ws.gait], ws.command)
                    rep = check_frames(frames, spec.terrain, tcfg)
                    if not rep.ok:
                        status = "check_failed: " + "; ".join(rep.violations)
                        frames = None
                if frames is None:
                    stats["failed"] += 1
                if path:
                    tmp = path + ".tmp.npz"
                    np.savez(tmp, ok=frames is not None, status=status, iters=res.iterations,
                             time=res.solve_time, **(frames or {}))
                    os.replace(tmp, path)
            rec["status"] = status
            stats["statuses"].append(status)
            stats["windows"].append(rec)
            if frames is not None:
                done = True
                break
        if not done:
            break
        chunks.append(frames)
        guesses[contacts.tobytes()] = _as_guess(frames)
        fv = (frames["feet_pos"][-1] - frames["feet_pos"][-2]) / tcfg.dt
        fv = fv * (~frames["contacts"][-1])[:, None]
        start = StartState(com=frames["_com"][-1], vel=frames["_vel"][-1], euler=frames["_euler"][-1],
                           omega=frames["_omega"][-1], feet=frames["feet_pos"][-1], feet_vel=fv,
                           forces=frames["feet_force"][-1])
        phase0 = float(frames["phase"][-1]) if ws.gait != "jump" else 0.0
        heading = float(target[2]) if ws.gait != "jump" else float(start.euler[2])
    out: dict = {"spec_index": spec.index, "stats": stats, "frames": None}
    if chunks:
        merged = {n: np.concatenate([c[n] if i == len(chunks) - 1 else c[n][:-1] for i, c in enumerate(chunks)])
                  for n in chunks[0] if not n.startswith("_")}
        out["frames"] = merged
    out["meta"] = dict(kind=spec.kind, seed=spec.seed, gaits=sorted({w.gait for w in spec.windows}),
                       terrain=dict(kind=spec.terrain.kind, edges=list(spec.terrain.edges),
                                    rises=list(spec.terrain.rises), slope=list(spec.terrain.slope)),
                       commands=[list(w.command) for w in spec.windows[:len(chunks)]],
                       windows_planned=len(spec.windows), windows_solved=len(chunks),
                       jump_window=spec.jump_window,
                       frames=0 if not chunks else int(out["frames"]["base_pos"].shape[0]))
    return out


def _ray_map(specs, tcfg, cache_dir, cfg: LibraryConfig):
    try:
        import ray
    except ImportError as exc:  # pragma: no cover - depends on the optional extra
        raise InvalidConfigError("executor 'ray' needs the ray extra: pip install 'armp_nav[ray]'") from exc
    started = False
    if not ray.is_initialized():
        kw = {"address": cfg.address} if cfg.address else {"num_cpus": cfg.workers, "include_dashboard": False}
        ray.init(runtime_env={"env_vars": {"OMP_NUM_THREADS": "1"}}, log_to_driver=False, **kw)
        started = True
    try:
        remote = ray.remote(num_cpus=1)(build_trajectory)
        refs = [remote.remote(s, tcfg, cache_dir) for s in specs]
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            yield ray.get(ready[0])
    finally:
        if started:
            ray.shutdown()


def _process_map(specs, tcfg, cache_dir, workers: int):
    if workers == 1:
        for s in specs:
            yield build_trajectory(s, tcfg, cache_dir)
        return
    os.environ["OMP_NUM_THREADS"] = "1"
    for _, result in pool_map(build_trajectory, [(s, tcfg, cache_dir) for s in specs], workers):
        yield result  # an interrupt kills the workers at once; the cache stays consistent (atomic entries)


def build_library(out: str, cfg: LibraryConfig, tcfg: TrajOptConfig | None = None,
                  progress: bool = True) -> dict:
    """Build the library file at ``out``; returns the build summary (also stored).

    SIGINT or SIGTERM stops the build promptly (a running IPOPT solve included) with
    :class:`armp_nav.interrupts.Interrupted`; the windows solved so far stay in ``<out>.cache/``
    and the interrupted solve is not recorded, so the same call resumes to the file an
    uninterrupted build writes. Raises :class:`LibraryFileError` if ``out`` cannot be written.
    """
    tcfg = tcfg or TrajOptConfig()
    with stop_on_signals():
        return _build_library(out, cfg, tcfg, progress)


def _prepare_output(out: str) -> str:
    """Check that ``out`` can be written and create its cache folder; returns the folder."""
    out = os.fspath(out)
    if not out or os.path.isdir(out):
        raise LibraryFileError(f"library output {out!r} must be a file path, not a folder")
    cache_dir = out + ".cache"
    try:
        os.makedirs(cache_dir, exist_ok=True)
    except OSError as exc:
        parent = os.path.dirname(os.path.abspath(out))
        while parent and not os.path.exists(parent):
            parent = os.path.dirname(parent)
        why = f"{parent!r} is a file, not a folder" if os.path.isfile(parent) else exc.strerror or str(exc)
        raise LibraryFileError(f"cannot write the library {out!r} (its cache {cache_dir!r}): {why}") from exc
    return cache_dir


def _build_library(out: str, cfg: LibraryConfig, tcfg: TrajOptConfig, progress: bool) -> dict:
    specs = plan_trajectories(cfg)
    cache_dir = _prepare_output(out)
    t0 = time.perf_counter()
    from tqdm import tqdm

    results: dict[int, dict] = {}
    tot = dict(solves=0, failed=0, cached=0, motion_s=0.0)
    # longest first, so the last busy worker does not finish long after the others; the file
    # is written in plan order whatever order the trajectories finish in
    order = sorted(specs, key=_expected_cost, reverse=True) if cfg.workers > 1 else specs
    mapper = (_ray_map(order, tcfg, cache_dir, cfg) if cfg.executor == "ray"
              else _process_map(order, tcfg, cache_dir, cfg.workers))
    try:
        with tqdm(total=len(specs), desc="trajectories", disable=not progress, unit="traj") as bar:
            for r in mapper:
                results[r["spec_index"]] = r
                for n in ("solves", "failed", "cached"):
                    tot[n] += r["stats"][n]
                tot["motion_s"] += r["meta"]["frames"] * tcfg.dt
                bar.set_postfix(solves=tot["solves"], failed=tot["failed"], motion_s=f"{tot['motion_s']:.0f}")
                bar.update(1)
    finally:
        mapper.close()  # an interrupt here stops the workers now, not when the traceback is freed
    wall = time.perf_counter() - t0
    by_case = _by_case(specs, results, tcfg)
    arrays: dict[str, list] = {}
    meta = []
    mirror_dropped = 0

    def keep(fr: dict, m: dict) -> None:
        tid = len(meta)
        meta.append(dict(m, traj_id=tid))
        arrays.setdefault("traj_id", []).append(np.full(fr["base_pos"].shape[0], tid))
        for n, v in fr.items():
            arrays.setdefault(n, []).append(v)

    for i in range(len(specs)):
        r = results[i]
        fr = r["frames"]
        if fr is None or fr["base_pos"].shape[0] * tcfg.dt < cfg.min_traj_s:
            continue
        m = dict(r["meta"], mirrored=False, mirrored_of=-1, stats={k: v for k, v in r["stats"].items()})
        keep(fr, m)
        if cfg.mirror:
            terrain = terrain_of(m["terrain"])
            fm, tm = mirror_frames(fr, terrain, GAIT_NAMES, TERRAIN_OFFSETS)
            if not check_frames(fm, tm, tcfg).ok:
                mirror_dropped += 1
                continue
            mm = dict(m, mirrored=True, mirrored_of=meta[-1]["traj_id"],
                      terrain=dict(m["terrain"], slope=list(tm.slope)),
                      commands=[[c[0], -c[1], -c[2]] for c in m["commands"]])
            keep(fm, mm)
    if not meta:
        raise LibraryFileError("no trajectory survived the solves and checks; nothing to write")
    data = {n: np.concatenate(v) for n, v in arrays.items()}
    data["feet_vel"] = _feet_vel(data["feet_pos"], data["traj_id"], tcfg.dt)
    data["contacts"] = data["contacts"].astype(bool)
    summary = dict(library=asdict(cfg), trajopt=asdict(tcfg), wall_s=wall, n_traj=len(meta),
                   n_frames=int(data["traj_id"].shape[0]), motion_s=float(data["traj_id"].shape[0] * tcfg.dt),
                   by_case=by_case, n_mirrored=sum(bool(m["mirrored"]) for m in meta), mirror_dropped=mirror_dropped,
                   **{k: tot[k] for k in ("solves", "failed", "cached")})
    tmp = out + ".tmp.npz"
    np.savez_compressed(tmp, format_version=np.int64(FORMAT_VERSION), fps=np.float64(1.0 / tcfg.dt),
                        gait_names=np.array(GAIT_NAMES), terrain_offsets=TERRAIN_OFFSETS,
                        meta_json=np.array(json.dumps(meta)), build_json=np.array(json.dumps(summary)),
                        **data)
    os.replace(tmp, out if out.endswith(".npz") else out)
    return summary


def _expected_cost(spec: TrajectorySpec) -> float:
    """Rough solve seconds of a trajectory (stairs and jump windows are ~5x a flat window)."""
    slow = spec.terrain.kind in ("stairs_up", "stairs_down")
    return sum(w.duration * (5.0 if slow or w.gait == "jump" else 1.0) for w in spec.windows)


def _by_case(specs: list[TrajectorySpec], results: dict[int, dict], tcfg: TrajOptConfig) -> dict[str, dict]:
    """Per "gait/terrain kind": windows tried, failed attempts, solve seconds, motion seconds kept."""
    out: dict[str, dict] = {}
    for spec in specs:
        r = results[spec.index]
        for rec in r["stats"]["windows"]:
            w = spec.windows[rec["window"]]
            c = out.setdefault(f"{w.gait}/{spec.terrain.kind}",
                               dict(windows=0, attempts=0, failed=0, solve_s=0.0, motion_s=0.0))
            c["attempts"] += 1
            c["windows"] += rec["attempt"] == 0
            c["solve_s"] += rec.get("solve_time", 0.0)
            if rec["status"] == "Solve_Succeeded":
                c["motion_s"] += w.duration
            else:
                c["failed"] += 1
    return out


def _feet_vel(feet: np.ndarray, tid: np.ndarray, dt: float) -> np.ndarray:
    v = np.zeros_like(feet)
    v[:-1] = (feet[1:] - feet[:-1]) / dt
    last = np.r_[tid[1:] != tid[:-1], True]
    idx = np.where(last)[0]
    v[idx] = v[np.maximum(idx - 1, 0)]
    return v


__all__ = ["FORMAT_VERSION", "LEG_CHECK_TOLERANCE", "SOLVER_VERSION", "TASK_KINDS", "TERRAIN_OFFSETS", "Library",
           "LibraryConfig", "TrajectorySpec", "WindowSpec", "build_library", "build_trajectory", "check_frames",
           "initial_state", "library_manifest", "load_library", "plan_trajectories", "window_schedule",
           "window_target"]
