"""Plans to track, made with the shipped planner (``armp_nav.ARMP.load()``).

Each scenario returns a :class:`Scenario`: the planned frames (one robot, 30 Hz), the
scene to simulate in (None: the flat plane the planner assumed without a navmesh) and
a line saying what was commanded. Every scenario starts and ends with the robot
standing still (``STILL_S`` seconds) so the tracker starts from the plan's rest pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from armp_nav.errors import InvalidCommandError
from armp_nav.motion.features import DT

STILL_S = 1.0


@dataclass
class Scenario:
    name: str
    frames: list
    scene: object
    description: str
    target: dict  # figures the scenario must meet (com_err_max_m, yaw_err_max_deg, no fall)


def _planner(**reset):
    import armp_nav

    planner = armp_nav.ARMP.load()
    first = planner.reset(**reset)
    return planner, [first]


def _run(planner, frames, commands) -> list:
    for cmd, seconds in commands:
        for _ in range(int(round(seconds / DT))):
            frames.append(planner.step(cmd))
    return frames


def turn360(rate: float = 0.5) -> Scenario:
    """A 360-degree turn on the spot at ``rate`` rad/s (the paper's tracking figure)."""
    from armp_nav import VelocityCommand

    planner, fs = _planner(position=(0.0, 0.0, 0.0), yaw=0.0)
    still = VelocityCommand(0.0, 0.0, 0.0)
    _run(planner, fs, [(still, STILL_S), (VelocityCommand(0.0, 0.0, rate), 2 * np.pi / rate), (still, STILL_S)])
    return Scenario("turn360", fs, None, f"VelocityCommand(0, 0, {rate}) for {2 * np.pi / rate:.1f} s on a plane",
                    dict(com_err_max_m=0.05, yaw_err_max_deg=10.0))


def figure8(speed: float = 0.6, radius: float = 1.0) -> Scenario:
    """Two circles of ``radius`` at ``speed`` m/s, left then right."""
    from armp_nav import VelocityCommand

    planner, fs = _planner(position=(0.0, 0.0, 0.0), yaw=0.0)
    w = speed / radius
    loop = 2 * np.pi / w
    _run(planner, fs, [(VelocityCommand(0, 0, 0), STILL_S), (VelocityCommand(speed, 0, w), loop),
                       (VelocityCommand(speed, 0, -w), loop), (VelocityCommand(0, 0, 0), STILL_S)])
    return Scenario("figure8", fs, None, f"VelocityCommand({speed}, 0, +-{w:.2f}) one loop each ({loop:.1f} s) "
                    "on a plane", dict(com_err_max_m=0.10))


def straight(speed: float = 0.5, seconds: float = 8.0) -> Scenario:
    """Straight walking at ``speed`` m/s."""
    from armp_nav import VelocityCommand

    planner, fs = _planner(position=(0.0, 0.0, 0.0), yaw=0.0)
    _run(planner, fs, [(VelocityCommand(0, 0, 0), STILL_S), (VelocityCommand(speed, 0, 0), seconds),
                       (VelocityCommand(0, 0, 0), STILL_S)])
    return Scenario("straight", fs, None, f"VelocityCommand({speed}, 0, 0) for {seconds} s on a plane",
                    dict(com_err_max_m=0.10))


def stairs(direction: str = "up", speed: float = 0.25) -> Scenario:
    """The two_story_house staircase (scene mesh as collision geometry), PathCommand."""
    import navmesh

    from armp_nav import PathCommand, scenes

    nm = navmesh.NavMesh.load(scenes.SCENES_DIR / "two_story_house.navmesh")
    info = scenes.load_info("two_story_house")
    lower = np.array(info["start"]["position"], float)
    upper = np.array(info["goals"]["upper_room"], float)
    a, b = (lower, upper) if direction == "up" else (upper, lower)
    path = nm.find_path(a, b)
    scene = scenes.load("two_story_house")
    d = path.points[min(1, len(path.points) - 1)] - path.points[0]
    yaw = float(np.arctan2(d[1], d[0]))
    planner, fs = _planner(position=a, yaw=yaw, navmesh=nm, scene=scene)
    cmd = PathCommand(path.points, speed=speed)
    for _ in range(int((path.geodesic_distance / speed * 2 + 10) / DT)):
        f = planner.step(cmd)
        fs.append(f)
        if np.linalg.norm(f.base_pos[:2] - b[:2]) < 0.25 and abs(f.base_pos[2] - b[2] - 0.36) < 0.2:
            break
    return Scenario(f"stairs_{direction}", fs, scene, f"PathCommand at {speed} m/s, two_story_house "
                    f"{'start -> upper_room' if direction == 'up' else 'upper_room -> start'}",
                    dict(com_err_max_m=0.10))


def jump(distance: float = 1.2, speed: float = 0.3) -> Scenario:
    """The obstacle_corridor box jumped from ``distance`` m before it (VelocityCommand)."""
    import navmesh

    from armp_nav import VelocityCommand, scenes

    nm = navmesh.NavMesh.load(scenes.SCENES_DIR / "obstacle_corridor.navmesh")
    ob = scenes.load_info("obstacle_corridor")["features"]["obstacle"]
    scene = scenes.load("obstacle_corridor")
    planner, fs = _planner(position=(ob["x"][0] - distance, 0.0, 0.0), yaw=0.0, navmesh=nm, scene=scene)
    _run(planner, fs, [(VelocityCommand(speed, 0, 0), (distance + 0.4 + 1.5) / speed)])
    return Scenario(f"jump_{distance:g}", fs, scene, f"VelocityCommand({speed}, 0, 0) from {distance} m before "
                    "the obstacle_corridor box", dict(com_err_max_m=0.10))


def random_commands(minutes: float = 10.0, seed: int = 0, scene: str | None = "apartment") -> Scenario:
    """``minutes`` of random VelocityCommands (``round(minutes * 30)`` of them), a new one every 2 s (as
    ``benchmarks/armp_bench.py``'s random run: vx in [-0.1, 0.5], vy in [-0.15, 0.15] m/s,
    yaw rate in [-0.6, 0.6] rad/s, from ``numpy.random.default_rng(seed)``), in ``scene``
    from its start (its navmesh keeps the robot inside; its mesh is the collision
    geometry), or on a plane for ``scene=None``."""
    from armp_nav import VelocityCommand

    if not (isinstance(minutes, (int, float)) and np.isfinite(minutes) and 0 < minutes <= 60):
        raise InvalidCommandError(f"random scenario: minutes must be in (0, 60], got {minutes!r}")
    rng = np.random.default_rng(seed)
    if scene is None:
        planner, fs = _planner(position=(0.0, 0.0, 0.0), yaw=0.0)
        mesh = None
    else:
        import navmesh

        from armp_nav import scenes

        nm = navmesh.NavMesh.load(scenes.SCENES_DIR / f"{scene}.navmesh")
        mesh = scenes.load(scene)
        planner, fs = _planner(position=scenes.load_info(scene)["start"]["position"], yaw=0.0, navmesh=nm, scene=mesh)
    still = VelocityCommand(0.0, 0.0, 0.0)
    cmds = [(still, STILL_S)]
    for _ in range(int(round(minutes * 60 / 2.0))):
        cmds.append((VelocityCommand(float(rng.uniform(-0.1, 0.5)), float(rng.uniform(-0.15, 0.15)),
                                     float(rng.uniform(-0.6, 0.6))), 2.0))
    cmds.append((still, STILL_S))
    _run(planner, fs, cmds)
    where = "a plane" if scene is None else scene
    name = "random" if minutes == 10 else f"random_{minutes:g}min"
    return Scenario(name + ("_plane" if scene is None else ""), fs, mesh,
                    f"{minutes:g} min of random VelocityCommands (new every 2 s, seed {seed}) in {where}",
                    dict(com_err_max_m=0.10))


#: the obstacle jump's approach distances (m), as ``benchmarks/armp_bench.py``
JUMP_DISTANCES = (0.6, 1.2, 2.0)

SCENARIOS = {"turn360": turn360, "figure8": figure8, "straight": straight,
             "stairs_up": lambda: stairs("up"), "stairs_down": lambda: stairs("down"), "jump": jump,
             **{f"jump_{d:g}": (lambda d=d: jump(d)) for d in JUMP_DISTANCES},
             "random": random_commands, "random_plane": lambda: random_commands(scene=None),
             "random_short": lambda: random_commands(0.25, scene=None)}


def make(name: str) -> Scenario:
    """The scenario called ``name`` (one of :data:`SCENARIOS`)."""
    if name not in SCENARIOS:
        raise InvalidCommandError(f"unknown physics scenario {name!r}; choose one of {', '.join(SCENARIOS)}")
    return SCENARIOS[name]()
