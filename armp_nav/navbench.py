"""The multi-floor navigation benchmark: an episode set, an agent, a motion backend.

Each episode runs in ``armp_nav/PointNav-v0`` with waypoint actions.  The built-in
*oracle* agent follows the navmesh's geodesic path by pure pursuit (so the benchmark
measures the motion layer, as the paper does); any policy can be plugged in as a
callable ``agent(env, episode) -> callable(obs, info) -> action``.  Per episode it
reports Habitat's success, SPL and soft SPL, time to goal (simulated), the ratio of
the walked length to the geodesic, collisions, planner guard events, and the
physical feasibility of the motion the robot actually made
(:mod:`armp_nav.feasibility`: the fraction of the 30 Hz frames in which the base
moves that have admissible contact forces and reachable legs, the largest
stance-foot slip, the deepest toe penetration).  A teleporting robot is sampled at
30 Hz too: it holds its pose and jumps once per step, which is what it does, so
its moving frames are its jumps.

Sweeps run in local processes (``concurrent.futures``) or as Ray tasks.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from typing import Any, Callable, Sequence

import numpy as np

from armp_nav.errors import InvalidConfigError
from armp_nav.motion.features import FPS

EXECUTORS = ("local", "ray")
COLLISION_STRIDE = 3  # body collisions are checked every 3rd frame (10 Hz)
BODY_COLLISION_DEPTH = 0.01  # m: a frame whose trunk or legs go deeper into the scene counts as a collision


@dataclass(frozen=True)
class NavBenchConfig:
    """motion : "armp" or "teleport"; time_step : seconds per env step; lookahead : m
    along the path the oracle aims; speed : m/s the waypoint is walked at; max_steps :
    env steps before an episode is cut; feasibility : measure the motion (slower);
    armp_model : ARMP weights path for motion "armp" (None: the shipped model);
    physics : also track the robot's motion in pybullet (:mod:`armp_nav.physics.episode`,
    motion "armp" only; much slower: about the episode's duration in CPU time)."""

    motion: str = "teleport"
    time_step: float = 0.5
    lookahead: float = 0.8
    speed: float = 0.5
    max_steps: int = 400
    feasibility: bool = True
    armp_model: str | None = None
    physics: bool = False

    def __post_init__(self) -> None:
        if self.armp_model is not None:
            from pathlib import Path

            if not Path(self.armp_model).is_file():
                raise InvalidConfigError(f"NavBenchConfig.armp_model={self.armp_model!r} is not a file; "
                                         "give a .safetensors written by `armp-nav train`, or None for the shipped model")
        if self.motion not in ("armp", "teleport"):
            raise InvalidConfigError(f"motion={self.motion!r} is not valid; choose 'armp' or 'teleport'")
        for name in ("time_step", "lookahead", "speed"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise InvalidConfigError(f"NavBenchConfig.{name} must be a positive number, got {v!r}")
        if not (isinstance(self.max_steps, int) and self.max_steps > 0):
            raise InvalidConfigError(f"NavBenchConfig.max_steps must be a positive int, got {self.max_steps!r}")
        if not isinstance(self.physics, bool):
            raise InvalidConfigError(f"NavBenchConfig.physics must be True or False, got {self.physics!r}")
        if self.physics and self.motion != "armp":
            raise InvalidConfigError("NavBenchConfig.physics tracks planned motion: it needs motion='armp', "
                                     f"got motion={self.motion!r}")


def oracle_agent(env, episode, cfg: NavBenchConfig) -> Callable[[Any, dict], np.ndarray]:
    """Greedy geodesic follower (as habitat's ShortestPathFollower, with waypoints): each
    step it replans the navmesh's shortest path from where the robot is and aims
    ``lookahead`` m along it, never past the path's next bend (the straight line to a
    bend is clear, beyond it may cut a corner).  STOP within the success distance."""
    sim = env.unwrapped.sim
    nm = sim.navmesh
    goal = np.asarray(episode.goal, float)
    conf = env.unwrapped.config
    reach = max(conf.min_waypoint_distance * 1.5, 1e-3)

    def act(obs, info) -> np.ndarray:
        st = sim.state
        p = np.asarray(st.position[0], float)
        path = nm.find_path(p, goal)
        if not path.found or path.geodesic_distance < conf.success_distance:
            return np.zeros(2, np.float32)  # under min_waypoint_distance: STOP
        pts = path.points
        target = pts[-1]
        travelled = 0.0
        prev_dir = None
        for a, b in zip(pts[:-1], pts[1:]):
            seg = b[:2] - a[:2]
            L = float(np.hypot(*seg))
            if L < 1e-9:
                continue
            d = seg / L
            if prev_dir is not None and float(d @ prev_dir) < np.cos(np.radians(5.0)) and travelled >= reach:
                target = a  # the next bend
                break
            if travelled + L >= cfg.lookahead:
                target = a + (cfg.lookahead - travelled) / L * (b - a)
                break
            travelled += L
            prev_dir = d
        if not nm.segments_navigable(p[None], np.asarray(target, float)[None])[0]:
            # the straight line cuts a corner the navmesh filter will not let pass (a bend
            # skipped for being closer than ``reach``): aim at the farthest path point the
            # robot can walk to straight, so it rounds the corner instead of sliding on it
            ahead = [q for q in pts[1:] if float(np.hypot(*(q[:2] - p[:2]))) <= cfg.lookahead + 1e-9]
            for q in reversed(ahead):
                if nm.segments_navigable(p[None], q[None])[0]:
                    target = q
                    break
        w = target[:2] - p[:2]
        c, s_ = np.cos(st.yaw[0]), np.sin(st.yaw[0])
        local = np.array([c * w[0] + s_ * w[1], -s_ * w[0] + c * w[1]])
        n = float(np.hypot(*local))
        if n < reach:  # a bend right here: step a little past it along the path instead
            local = local / max(n, 1e-9) * reach
        return np.clip(local / conf.waypoint_range, -1.0, 1.0).astype(np.float32)

    return act


def _motion_from_states(states: list, teleport: bool, frames_per_step: int) -> dict:
    from armp_nav.geometry import quat_to_matrix
    from armp_nav.robot import leg_fk

    base = np.array([s.base_pos[0] for s in states])
    quat = np.array([s.base_quat[0] for s in states])
    joints = np.array([s.joint_angles[0] for s in states])
    contacts = np.array([s.contacts[0] for s in states], bool)
    if teleport:  # one pose per step, held for the step's frames
        rep = lambda a: np.repeat(a, frames_per_step, axis=0)  # noqa: E731
        base, quat, joints, contacts = rep(base), rep(quat), rep(joints), rep(contacts)
    R = quat_to_matrix(quat)
    feet = np.einsum("tij,tkj->tki", R, leg_fk(joints)) + base[:, None, :]
    return {"base_pos": base, "base_quat": quat, "feet_pos": feet, "contacts": contacts}


def run_episode(env, episode, cfg: NavBenchConfig, agent=None, surface=None, collisions=None,
                physics_scene=None, states_out: list | None = None) -> dict:
    """Run one episode; returns its metrics (floats/ints/strs).  ``surface``: the scene's
    ``below(points)`` for toe penetration; ``collisions``: an
    :class:`armp_nav.collision.CollisionChecker` of the scene for the trunk's and legs'
    penetration (both only with ``cfg.feasibility``); ``physics_scene``: the scene mesh
    the motion is tracked on with ``cfg.physics`` (the ``physics_*`` metrics);
    ``states_out``: a list the recorded 30 Hz robot states are appended to (recorded when
    given, as with ``cfg.feasibility``)."""
    t0 = time.perf_counter()
    obs, info = env.reset(options={"episode": episode})
    sim = env.unwrapped.sim
    record = cfg.feasibility or cfg.physics or states_out is not None
    sim.record = record
    act = (agent or oracle_agent)(env, episode, cfg)
    states = [sim.state.copy()]
    steps = 0
    terminated = truncated = False
    while not (terminated or truncated) and steps < cfg.max_steps:
        obs, _, terminated, truncated, info = env.step(act(obs, info))
        steps += 1
        out = sim.last_outcome
        if record:
            states += out.trajectory if out is not None and out.trajectory else [sim.state.copy()]
    geo = float(episode.geodesic_distance)
    res = {
        "episode_id": episode.episode_id,
        "split": episode.split or "",
        "success": float(info["success"]),
        "spl": float(info["spl"]),
        "soft_spl": float(info["soft_spl"]),
        "time_to_goal_s": float(steps * cfg.time_step) if info["success"] else float("nan"),
        "path_length_ratio": float(info["path_length"] / geo) if geo > 0 else float("nan"),
        "collisions": int(info["collisions"]),
        "guard_events": int(sum(v for k, v in info.items() if k.startswith("guard_"))),
        "steps": steps,
        "wall_s": 0.0,
    }
    if cfg.feasibility and len(states) >= 3:
        from armp_nav.feasibility import evaluate

        frames = int(round(cfg.time_step * FPS))
        motion = _motion_from_states(states, cfg.motion == "teleport", frames)
        rep = evaluate(motion, FPS, surface_below=surface).summary()
        res.update(
            feasible_fraction=rep["feasible_fraction_moving"],
            feasible_fraction_all_frames=rep["feasible_fraction"],
            dynamic_feasible_fraction=rep["dynamic_feasible_fraction"],
            kinematic_feasible_fraction=rep["kinematic_feasible_fraction"],
            max_slip_cm=rep["max_slip_cm"],
            max_penetration_cm=rep["max_penetration_cm"],
        )
        if collisions is not None:  # trunk, hips, thighs, calves against the scene (toes excluded)
            col = collisions.check(motion, stride=COLLISION_STRIDE)
            res.update(max_body_penetration_cm=float(100 * col["depth"].max(initial=0.0)),
                       body_collision_fraction=float(np.mean(col["depth"] > BODY_COLLISION_DEPTH)))
    if states_out is not None:
        states_out.extend(states)
    if cfg.physics:
        from armp_nav.physics.episode import track_states

        _, figs = track_states(states, physics_scene, episode.goal, env.unwrapped.config.success_distance)
        res.update(figs)
    res["wall_s"] = time.perf_counter() - t0
    return res


def _run_chunk(scene: str, episodes: list, cfg_dict: dict, on_done=None, on_result=None) -> list[dict]:
    import gymnasium as gym

    import armp_nav  # noqa: F401  (registers the env)
    from armp_nav import scenes
    from navmesh.raycast import SurfaceHeights

    cfg = NavBenchConfig(**cfg_dict)
    env = gym.make(
        "armp_nav/PointNav-v0", scene=scene, motion=cfg.motion, action_mode="waypoint",
        time_step=cfg.time_step, waypoint_speed=cfg.speed, waypoint_range=max(1.0, 1.5 * cfg.lookahead),
        sensors=("pointgoal_with_gps_compass", "proprio"), max_episode_steps=cfg.max_steps,
        armp_model=cfg.armp_model,
    )
    collisions = None
    if cfg.feasibility:
        from armp_nav.collision import CollisionChecker

        mesh = scenes.load(scene)
        surface = SurfaceHeights(mesh).below
        collisions = CollisionChecker(mesh)
    else:
        surface = None
    physics_scene = scenes.load(scene) if cfg.physics else None
    try:
        out = []
        for e in episodes:
            out.append(run_episode(env, e, cfg, surface=surface, collisions=collisions, physics_scene=physics_scene))
            if on_result is not None:
                on_result(out[-1])
            if on_done is not None:
                on_done()
        return out
    finally:
        env.close()
        if collisions is not None:
            collisions.close()


def run(episodes: Sequence, cfg: NavBenchConfig, executor: str = "local", workers: int = 1,
        address: str | None = None, progress: bool = True) -> list[dict]:
    """Run episodes (all of one scene or mixed) in ``workers`` chunks; results in input order."""
    if executor not in EXECUTORS:
        raise InvalidConfigError(f"executor={executor!r} is not valid; choose one of {EXECUTORS}")
    if not (isinstance(workers, int) and workers >= 1):
        raise InvalidConfigError(f"workers must be an int >= 1, got {workers!r}")
    by_scene: dict[str, list] = {}
    for i, e in enumerate(episodes):
        by_scene.setdefault(e.scene_id, []).append((i, e))
    jobs = []
    for scene, items in by_scene.items():
        k = max(1, min(workers, len(items)))
        for part in np.array_split(np.arange(len(items)), k):
            if len(part):
                jobs.append((scene, [items[j] for j in part]))
    cfg_dict = asdict(cfg)
    results: list[dict | None] = [None] * len(episodes)
    from tqdm import tqdm

    bar = tqdm(total=len(episodes), desc=f"nav benchmark ({cfg.motion})", disable=not progress)
    if executor == "ray":
        import ray

        if not ray.is_initialized():
            ray.init(address=address, include_dashboard=False, log_to_driver=False)
        task = ray.remote(_run_chunk)
        refs = {task.remote(scene, [e for _, e in items], cfg_dict): items for scene, items in jobs}
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                for (i, _), r in zip(refs[ref], ray.get(ref)):
                    results[i] = r
                bar.update(len(refs[ref]))
    elif workers == 1:
        for scene, items in jobs:
            for (i, _), r in zip(items, _run_chunk(scene, [e for _, e in items], cfg_dict,
                                                   on_done=lambda: bar.update(1))):
                results[i] = r
    else:
        from armp_nav.interrupts import pool_map

        calls = [(scene, [e for _, e in items], cfg_dict) for scene, items in jobs]
        for j, chunk in pool_map(_run_chunk, calls, workers):  # an interrupt stops the workers at once
            for (i, _), r in zip(jobs[j][1], chunk):
                results[i] = r
            bar.update(len(jobs[j][1]))
    bar.close()
    return results  # type: ignore[return-value]


METRICS = ("success", "spl", "soft_spl", "time_to_goal_s", "path_length_ratio", "collisions",
           "feasible_fraction", "max_slip_cm", "body_collision_fraction", "guard_events", "wall_s")
#: with ``NavBenchConfig.physics`` (means over the episodes that have them)
PHYSICS_METRICS = ("physics_success", "physics_no_fall", "physics_feasible", "physics_com_err_max_m",
                   "physics_com_err_mean_m", "physics_foot_err_mean_m", "physics_steps_per_cpu_s")


def summarize(results: Sequence[dict]) -> dict[str, dict[str, float]]:
    """Mean of each metric per split and over all episodes (NaNs ignored)."""
    groups: dict[str, list[dict]] = {"all": list(results)}
    for r in results:
        groups.setdefault(r.get("split") or "unsplit", []).append(r)
    out = {}
    for name, rs in groups.items():
        row = {"episodes": float(len(rs))}
        physics = [m for m in PHYSICS_METRICS if any(m in r for r in rs)]
        for m in METRICS + tuple(physics):
            vals = np.array([r.get(m, np.nan) for r in rs], float)
            row[m] = float(np.nanmean(vals)) if np.isfinite(vals).any() else float("nan")
        out[name] = row
    return out


def table(summary: dict[str, dict[str, float]], title: str = "") -> str:
    cols = ("episodes",) + METRICS + tuple(m for m in PHYSICS_METRICS if any(m in row for row in summary.values()))
    lines = [f"### {title}"] if title else []
    lines += ["| split | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    for name, row in summary.items():
        lines.append(f"| {name} | " + " | ".join(f"{row[c]:.3g}" for c in cols) + " |")
    return "\n".join(lines)
