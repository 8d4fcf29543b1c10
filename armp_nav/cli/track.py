"""``armp-nav track``: plan motion with the shipped planner and track it in pybullet.

    armp-nav track --scenario turn360 [--controller qp|pd] [--plot P.png] [--video V.mp4] [--json R.json]
    armp-nav track --scene two_story_house --episode 3 [--episodes FILE.json.gz] [--plot ...] [--video ...]

``--scenario``: one of the scripted plans of :mod:`armp_nav.physics.scenarios`.
``--scene S --episode ID``: a navigation episode of the shipped episode files of scene S
(or of ``--episodes FILE``) run in the env with ARMP motion by the benchmark's oracle
agent (:func:`armp_nav.navbench.oracle_agent`), its recorded 30 Hz motion then tracked in
the scene (:mod:`armp_nav.physics.episode`). Writes the tracking plot (default
``track_<name>.png``) and, for an episode by default, a video (``track_<name>.mp4``).
Exit 0 when the tracked robot is feasible (scenario) / reaches the goal without a fall
(episode), 1 when not, 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from armp_nav.cli._common import UsageError

SUMMARY = ("feasible", "fall", "fall_time_s", "fall_reason", "frames_tracked", "frames_planned", "com_err_max_m",
           "com_err_mean_m", "yaw_err_max_deg", "orientation_err_max_deg", "foot_err_mean_m", "torque_saturation",
           "slip_max_m", "body_contact_fraction", "start_body_penetration_m", "steps_per_wall_s")


def add_parser(subparsers) -> argparse.ArgumentParser:
    from armp_nav.physics.scenarios import SCENARIOS

    p = subparsers.add_parser("track", help="track planned motion (a scenario or an episode) with the Aliengo in "
                              "pybullet physics", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--scenario", choices=sorted(SCENARIOS), help="a scripted plan to track")
    what.add_argument("--scene", help="a shipped scene whose navigation episode --episode to plan and track")
    p.add_argument("--episode", default=None, help="episode id (with --scene)")
    p.add_argument("--episodes", type=Path, default=None,
                   help="episode file to take --episode from (default: the scene's shipped files)")
    p.add_argument("--controller", default="qp", choices=("qp", "pd"), help="tracking controller (default qp)")
    p.add_argument("--plot", type=Path, default=None, help="tracking plot PNG (default track_<name>.png)")
    p.add_argument("--video", type=Path, default=None,
                   help="MP4 of the tracked run (default for an episode: track_<name>.mp4; a scenario: none)")
    p.add_argument("--no-video", action="store_true", help="no video")
    p.add_argument("--video-fps", type=float, default=15.0, help="video frames per second (default 15)")
    p.add_argument("--json", type=Path, default=None, help="write the full report as JSON here")
    return p


def find_episode(scene: str, episode_id: str, episodes_file: Path | None = None):
    """The episode ``episode_id`` of ``scene`` (its shipped files, or ``episodes_file``).
    Raises UsageError when the scene, the file or the id is not there (or is ambiguous)."""
    from armp_nav import scenes
    from armp_nav.sim import episodes as ep

    if episodes_file is None:
        if scene not in scenes.SHIPPED_SCENES:
            raise UsageError(f"--scene {scene!r} is not a shipped scene; choose one of "
                             f"{', '.join(sorted(scenes.SHIPPED_SCENES))} (or give --episodes FILE)")
        files = sorted((scenes.SCENES_DIR / "episodes" / scene).glob("*.json.gz"))
        if not files:
            raise UsageError(f"--scene {scene!r} has no shipped episode files; give --episodes FILE")
    else:
        if not episodes_file.is_file():
            raise UsageError(f"--episodes {str(episodes_file)!r} is not a file")
        files = [episodes_file]
    hits = [(f, e) for f in files for e in ep.read(f) if e.episode_id == episode_id and e.scene_id == scene]
    if not hits:
        raise UsageError(f"--episode {episode_id!r}: no episode of scene {scene!r} with that id in "
                         f"{', '.join(str(f) for f in files)}")
    if len(hits) > 1:
        raise UsageError(f"--episode {episode_id!r} is in {len(hits)} files ({', '.join(str(f) for f, _ in hits)}); "
                         "choose one with --episodes FILE")
    return hits[0]


def plan_episode(episode, time_step: float = 0.5):
    """Run ``episode`` in the env with ARMP motion and the oracle agent -> (navbench metrics,
    recorded states)."""
    import gymnasium as gym

    import armp_nav  # noqa: F401  (registers the env)
    from armp_nav import navbench

    cfg = navbench.NavBenchConfig(motion="armp", time_step=time_step, feasibility=False)
    env = gym.make("armp_nav/PointNav-v0", scene=episode.scene_id, motion="armp", action_mode="waypoint",
                   time_step=cfg.time_step, waypoint_speed=cfg.speed, waypoint_range=max(1.0, 1.5 * cfg.lookahead),
                   sensors=("pointgoal_with_gps_compass", "proprio"), max_episode_steps=cfg.max_steps)
    try:
        states: list = []
        res = navbench.run_episode(env, episode, cfg, states_out=states)
        success_distance = env.unwrapped.config.success_distance
    finally:
        env.close()
    return res, states, success_distance


def run(args: argparse.Namespace) -> int:
    from armp_nav import physics
    from armp_nav.physics.plot import tracking_plot

    cfg = physics.TrackConfig(controller=args.controller)
    if args.scenario:
        if args.episode is not None or args.episodes is not None:
            raise UsageError("--episode / --episodes go with --scene, not --scenario")
        from armp_nav.physics import scenarios

        sc = scenarios.make(args.scenario)
        name, scene, description = sc.name, sc.scene, sc.description
        res = physics.track(sc.frames, scene=scene, config=cfg)
        ok = res.report["feasible"]
        extra = {}
    else:
        if args.episode is None:
            raise UsageError("--scene needs --episode ID")
        from armp_nav import scenes
        from armp_nav.physics.episode import episode_figures, frames_from_states

        f, episode = find_episode(args.scene, str(args.episode), args.episodes)
        nav, states, success_distance = plan_episode(episode)
        name = f"{args.scene}_{f.name.split('.')[0]}_{episode.episode_id}"
        scene = scenes.load(episode.scene_id)
        description = (f"episode {episode.episode_id} of {f}: oracle agent, ARMP motion, plan success "
                       f"{nav['success']:.0f}, {len(states)} frames")
        res = physics.track(frames_from_states(states), scene=scene, config=cfg)
        extra = episode_figures(res, episode.goal, success_distance)
        ok = bool(extra["physics_success"])
    rep = res.report
    print(f"{name}: {description}")
    for k in SUMMARY:
        v = rep[k]
        print(f"  {k:24s} {round(v, 4) if isinstance(v, float) else v}")
    for k, v in extra.items():
        print(f"  {k:24s} {round(v, 4) if isinstance(v, float) else v}")
    plot = args.plot or Path(f"track_{name}.png")
    tracking_plot(res, plot, name)
    print(f"  plot                     {plot}")
    video = None if args.no_video else (args.video or (Path(f"track_{name}.mp4") if not args.scenario else None))
    if video is not None:
        from armp_nav.physics.video import tracking_video

        print(f"  video                    {tracking_video(res, video, scene=scene, fps=args.video_fps)}")
    if args.json:
        args.json.write_text(json.dumps({**rep, **extra}, indent=1, default=str))
    return 0 if ok else 1


def register(subparsers) -> None:
    """The ``armp_nav.cli`` hook: add the parser, run with :func:`run`."""
    add_parser(subparsers).set_defaults(func=run)
