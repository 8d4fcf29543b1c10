"""PointNav episodes: habitat-lab's generator on our navmesh, and its ``.json.gz`` format.

Files are in **Habitat's own frame** (y-up, -z forward; habitat-lab's ``PointNavDatasetV1``
reads them and places the agent right); an :class:`Episode` in memory is in ours (z-up,
x forward).  The conversion is :mod:`armp_nav.datasets.habitat_frame`, applied here and
nowhere else: ``start_position`` / goal ``position`` ``(x, y, z)_h = (x, z, -y)``,
``start_rotation = [0, sin(a/2), 0, cos(a/2)]`` with ``a = start_yaw - pi/2``::

    {"episodes": [
        {"episode_id": "0", "scene_id": "two_story_house",
         "start_position": [x_h, y_h, z_h], "start_rotation": [0, sin(a/2), 0, cos(a/2)],
         "goals": [{"position": [x_h, y_h, z_h], "radius": 0.2}],
         "info": {"geodesic_distance": d, "euclidean_distance": e, "split": "same_floor"},
         "shortest_paths": null, "start_room": null}, ...]}

``radius`` is written as habitat-lab's generator writes it (its
``shortest_path_success_distance``, :data:`GOAL_RADIUS`).  ``scene_id`` is a shipped
scene name or a mesh path.  Numbers are written at full precision, and the fields of a
read file that :class:`Episode` does not model (other goals, ``shortest_paths``,
``scene_dataset_config``, extra ``info`` keys, the exact ``start_rotation``) are kept in
``Episode.extra["habitat"]``, so a file read and written again is the same bytes.

The project's old dialect (positions z-up, ``start_rotation`` about +z) is refused by
:func:`read` with an :class:`~armp_nav.errors.EpisodeFileError` naming the converter
(``armp-nav episodes convert OLD NEW --from zup``); :func:`read_zup` reads it.

The generator follows habitat-lab's ``generate_pointnav_episode``: sample a goal whose
island radius is at least ``ISLAND_RADIUS_LIMIT``; for up to ``retries`` sampled starts
accept the first with finite geodesic distance in ``[near, far]`` whose
geodesic/euclidean ratio is at least ``min_ratio`` (lower ratios survive with Habitat's
probability ``20 (ratio - 0.98)^2``).  Split ``same_floor`` keeps Habitat's height check
(``|dz| <= 0.5`` m); ``cross_floor`` requires start and goal on different floors
(``|dz| > 0.5`` m).  Randomness comes only from the generator passed in.
"""

from __future__ import annotations

import gzip
import io
import json
import math
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from armp_nav.datasets import habitat_frame as hf
from armp_nav.errors import EpisodeFileError
from navmesh.fileio import atomic_path

ISLAND_RADIUS_LIMIT = 1.5
SAME_FLOOR_DZ = 0.5
#: the goal ``radius`` habitat-lab's generator writes (``shortest_path_success_distance``)
GOAL_RADIUS = 0.2
#: the command that rewrites a file of the old z-up dialect in Habitat's frame
CONVERT_COMMAND = "armp-nav episodes convert OLD NEW --from zup"

#: the top-level episode keys habitat-lab's ``NavigationEpisode`` accepts (others make it fail)
HABITAT_EPISODE_KEYS = ("episode_id", "scene_id", "scene_dataset_config", "additional_obj_config_paths",
                        "start_position", "start_rotation", "info", "goals", "start_room", "shortest_paths")


def _num(v: float) -> float:
    """A finite float for the file (``-0.0`` written as ``0.0``)."""
    return float(v) + 0.0


@dataclass(frozen=True)
class Episode:
    """One PointNav episode (z-up world).  start_position / goal : (3,) float; start_yaw rad
    about +z (0 faces +x).  goal_radius : the file's goal ``radius`` (m) or None.
    extra["habitat"] : the file's own episode dict when read from one (kept for writing back)."""

    episode_id: str
    scene_id: str
    start_position: tuple[float, float, float]
    start_yaw: float
    goal: tuple[float, float, float]
    geodesic_distance: float
    euclidean_distance: float = 0.0
    split: str = ""
    extra: dict = field(default_factory=dict, compare=False)
    goal_radius: float | None = field(default=GOAL_RADIUS, compare=False)

    def to_habitat(self) -> dict:
        """This episode as a Habitat episode dict (Habitat's frame)."""
        raw = self.extra.get("habitat")
        raw = raw if isinstance(raw, dict) else {}
        d: dict = dict(raw)
        d["episode_id"] = self.episode_id
        sid = self.scene_id
        if "scene_id" in raw and sid == self.extra.get("resolved_scene_id", raw["scene_id"]):
            sid = raw["scene_id"]  # resolved against scenes_dir on reading: write back what the file said
        d["scene_id"] = sid
        d["start_position"] = [_num(v) for v in hf.point_to_habitat(self.start_position)]
        q = raw.get("start_rotation")
        try:
            keep = q is not None and hf.yaw_from_habitat(q) == self.start_yaw
        except ValueError:
            keep = False
        d["start_rotation"] = list(q) if keep else [_num(v) for v in hf.yaw_to_habitat(self.start_yaw)]
        goals = [dict(g) if isinstance(g, dict) else g for g in raw.get("goals", [{}])] or [{}]
        g0 = goals[0] if isinstance(goals[0], dict) else {}
        g0["position"] = [_num(v) for v in hf.point_to_habitat(self.goal)]
        g0["radius"] = None if self.goal_radius is None else _same(g0.get("radius"), self.goal_radius)
        goals[0] = g0
        d["goals"] = goals
        info = dict(raw["info"]) if isinstance(raw.get("info"), dict) else {}
        for key, value in (("geodesic_distance", self.geodesic_distance),
                           ("euclidean_distance", self.euclidean_distance)):
            if math.isfinite(value):
                info[key] = _same(info.get(key), value)
            else:
                info.pop(key, None)
        if self.split or "split" in info:
            info["split"] = self.split
        d["info"] = info
        d.setdefault("shortest_paths", None)
        d.setdefault("start_room", None)
        return d

    @classmethod
    def from_habitat(cls, d: Any) -> "Episode":
        """Parse one Habitat episode dict (Habitat's frame); a malformed one, or one in the
        old z-up dialect, raises EpisodeFileError."""
        eid = str(d.get("episode_id", "?")) if isinstance(d, dict) else "?"
        try:
            if not isinstance(d, dict):
                raise TypeError(f"an episode must be a JSON object, got {type(d).__name__}")
            yaw = _habitat_yaw(d["start_rotation"])
            start, goal = _positions(d)
            g0 = d["goals"][0]
            radius = g0.get("radius")
            if radius is not None and (isinstance(radius, bool) or not isinstance(radius, (int, float))
                                       or not math.isfinite(radius) or radius < 0):
                raise ValueError(f"goal radius must be a finite number >= 0 or null, got {radius!r}")
            info = d.get("info") or {}
            if not isinstance(info, dict):
                raise TypeError(f"info must be a JSON object or null, got {type(info).__name__}")
            return cls(
                episode_id=eid, scene_id=_scene_id(d), start_position=hf.point_from_habitat(start),
                start_yaw=yaw, goal=hf.point_from_habitat(goal),
                geodesic_distance=float(info.get("geodesic_distance", np.nan)),
                euclidean_distance=float(info.get("euclidean_distance", np.nan)),
                split=str(info.get("split", "")), extra={"habitat": d},
                goal_radius=None if radius is None else float(radius),
            )
        except OldDialectError as exc:
            raise EpisodeFileError(f"episode {eid!r}: {exc}") from exc
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            raise EpisodeFileError(f"episode {eid!r} is malformed: {exc}") from exc


class OldDialectError(ValueError):
    """An episode's ``start_rotation`` is about +z: the project's old z-up dialect."""


def _same(old: Any, new: float) -> Any:
    """``old`` when it is the number ``new`` already (keeps ``3`` as ``3``), else ``new``."""
    if isinstance(old, (int, float)) and not isinstance(old, bool) and float(old) == new:
        return old
    return _num(new)


def _scene_id(d: dict) -> str:
    sid = d["scene_id"]
    if not isinstance(sid, str) or not sid:
        raise ValueError(f"scene_id must be a non-empty string, got {sid!r}")
    return sid


def _positions(d: dict) -> tuple[list[float], list[float]]:
    out = []
    for name, v in (("start_position", d["start_position"]), ("goal position", d["goals"][0]["position"])):
        if isinstance(v, (str, bytes, dict)) or not hasattr(v, "__len__") or len(v) != 3:
            raise ValueError(f"{name} needs 3 numbers (x, y, z), got {v!r}")
        if any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v):
            raise ValueError(f"{name} must be 3 real numbers, got {v!r}")
        vals = [float(x) for x in v]
        if not all(math.isfinite(x) for x in vals):
            raise ValueError(f"{name} holds NaN or inf: {vals}")
        out.append(vals)
    return out[0], out[1]


def _habitat_yaw(q: Any) -> float:
    """:func:`hf.yaw_from_habitat`, with a rotation about +z named as the old dialect."""
    try:
        return hf.yaw_from_habitat(q)
    except ValueError as exc:
        habitat_error = exc
    try:
        rotation_yaw(q)
    except ValueError:
        raise habitat_error from None
    raise OldDialectError(
        f"start_rotation {list(q)} is a rotation about +z: this file is in the project's old z-up dialect, "
        f"not Habitat's frame (rotations about +y). Convert it once with `{CONVERT_COMMAND}`")


#: how far from 1 a start_rotation's norm, and from 0 its x and y, may be
QUAT_TOLERANCE = hf.QUAT_TOLERANCE


def rotation_yaw(q: Any) -> float:
    """The yaw (rad) of an **old z-up dialect** ``start_rotation`` (x, y, z, w) about +z.  It
    must be four finite numbers of norm 1 and a rotation about +z (x, y = 0), each within
    :data:`QUAT_TOLERANCE`; anything else raises ValueError saying which."""
    x, y, z, w = hf._quat_values(q)
    if abs(x) > QUAT_TOLERANCE or abs(y) > QUAT_TOLERANCE:
        raise ValueError(f"start_rotation {[x, y, z, w]} is not a rotation about +z (x and y must be 0 within "
                         f"{QUAT_TOLERANCE}; z-up world)")
    return float(2 * np.arctan2(z, w))


def from_zup(d: Any) -> Episode:
    """Parse one episode dict of the project's **old z-up dialect** (positions z-up,
    ``start_rotation`` about +z, the format before Habitat's frame); EpisodeFileError if malformed."""
    eid = str(d.get("episode_id", "?")) if isinstance(d, dict) else "?"
    try:
        if not isinstance(d, dict):
            raise TypeError(f"an episode must be a JSON object, got {type(d).__name__}")
        yaw = rotation_yaw(d["start_rotation"])
        start, goal = _positions(d)
        info = d.get("info") or {}
        return Episode(
            episode_id=eid, scene_id=_scene_id(d), start_position=tuple(start), start_yaw=yaw, goal=tuple(goal),
            geodesic_distance=float(info.get("geodesic_distance", np.nan)),
            euclidean_distance=float(info.get("euclidean_distance", np.nan)),
            split=str(info.get("split", "")),
        )
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        raise EpisodeFileError(f"episode {eid!r} is malformed (old z-up dialect): {exc}") from exc


def check_episode(e: Any, source: str = "episode") -> None:
    """An :class:`Episode` given directly must hold finite numbers of the right shapes;
    raises EpisodeFileError naming ``source`` and the field."""
    eid = getattr(e, "episode_id", "?")
    for name, want in (("start_position", 3), ("goal", 3)):
        v = getattr(e, name)
        try:
            a = np.asarray(v)
            ok = a.dtype.kind in "fiu" and a.shape == (want,) and bool(np.isfinite(a).all())
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise EpisodeFileError(f"{source}: episode {eid!r} {name} must be {want} finite numbers, got {v!r}")
    y = e.start_yaw
    if isinstance(y, (bool, np.bool_)) or not isinstance(y, (int, float, np.integer, np.floating)) or not np.isfinite(y):
        raise EpisodeFileError(f"{source}: episode {eid!r} start_yaw must be a finite number (rad), got {y!r}")


def content_id(e: Episode) -> str:
    """A generated episode's id from its content (scene, split, start, yaw, goal): the
    same episode always gets the same id, different ones (almost surely) different ids."""
    import hashlib

    key = json.dumps([e.scene_id, e.split, [round(float(v), 6) for v in (*e.start_position, e.start_yaw, *e.goal)]])
    return "gen-" + hashlib.sha1(key.encode()).hexdigest()[:12]


def _ratio_sample_rate(ratio: float) -> float:
    return 20.0 * (ratio - 0.98) ** 2


#: candidate starts of one goal answered by find_path before the goal's distance field
#: (``NavMesh.distance_to``: a few ms to build, then tens of us a start) takes over
FIELD_AFTER = 4


def _near_a_threshold(d: float, e: float, near: float, far: float, min_ratio: float) -> bool:
    """Whether a distance-field answer ``d`` (within 1e-6 relative of find_path's) is too
    near a decision of :func:`generate` to take it without asking find_path."""
    if not np.isfinite(d):
        return False
    tol = 1e-5 * max(1.0, d)
    return abs(d - near) <= tol or abs(d - far) <= tol or abs(d - min_ratio * max(e, 1e-9)) <= tol


def generate(
    navmesh,
    num_episodes: int,
    rng: np.random.Generator,
    scene_id: str,
    split: str = "same_floor",
    near: float = 1.0,
    far: float = 30.0,
    min_ratio: float = 1.1,
    retries: int = 10,
    island_radius_limit: float = ISLAND_RADIUS_LIMIT,
    max_tries: int = 20000,
    first_id: int = 0,
) -> list[Episode]:
    """``num_episodes`` episodes sampled as habitat-lab's generator does (module docstring).

    Raises EpisodeFileError when ``max_tries`` goals give too few episodes (e.g. a
    single-floor scene asked for ``cross_floor``).
    """
    if split not in ("same_floor", "cross_floor"):
        raise EpisodeFileError(f"split must be 'same_floor' or 'cross_floor', got {split!r}")
    out: list[Episode] = []
    tries = 0
    while len(out) < num_episodes:
        tries += 1
        if tries > max_tries:
            raise EpisodeFileError(
                f"found only {len(out)} of {num_episodes} {split} episodes in {scene_id!r} after {max_tries} goals; "
                "the scene may have no such start/goal pairs"
            )
        goal = navmesh.get_random_navigable_point(rng)
        if navmesh.island_radius(goal) < island_radius_limit:
            continue
        field, asked = None, 0  # the goal's distance field, built once it has answered a few candidates
        for _ in range(retries):
            s = navmesh.get_random_navigable_point(rng)
            dz = abs(s[2] - goal[2])
            if (split == "same_floor") != (dz <= SAME_FLOOR_DZ):
                continue
            if navmesh.island_radius(s) < island_radius_limit:
                continue
            asked += 1
            if field is None and asked > FIELD_AFTER and hasattr(navmesh, "distance_to"):
                field = navmesh.distance_to(goal)
            e = float(np.linalg.norm(s - goal))
            if field is None:
                d = navmesh.geodesic_distance(s, goal)
            else:
                d = field(s)  # geodesic_distance(s, goal) within 1e-6 relative, without a path query
                if _near_a_threshold(d, e, near, far, min_ratio):
                    d = navmesh.geodesic_distance(s, goal)  # decide as find_path would
            if not np.isfinite(d) or not near <= d <= far:
                continue
            ratio = d / max(e, 1e-9)
            if ratio < min_ratio:
                r = rng.random()
                if field is not None and abs(r - _ratio_sample_rate(ratio)) <= 1e-5:
                    d = navmesh.geodesic_distance(s, goal)
                    ratio = d / max(e, 1e-9)
                if r > _ratio_sample_rate(ratio):
                    continue
            if field is not None:
                d = navmesh.geodesic_distance(s, goal)  # the accepted episode keeps find_path's distance
            yaw = float(rng.uniform(-np.pi, np.pi))
            out.append(Episode(str(first_id + len(out)), scene_id, tuple(map(float, s)), yaw, tuple(map(float, goal)),
                               float(d), e, split))
            break
    return out


def save(path: str | Path, episodes: Sequence[Episode]) -> Path:
    """Write Habitat's PointNav ``.json.gz`` (or plain ``.json``), in Habitat's frame."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = json.dumps({"episodes": [e.to_habitat() for e in episodes]}, indent=None).encode()
    if path.suffix == ".gz":
        data = gzip.compress(data, mtime=0)  # no name, no time: same bytes for the same episodes
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return path


#: the most bytes an episode file may hold once decompressed (habitat's largest PointNav
#: splits are a few hundred MB); a larger one, or a gzip bomb, is refused before it fills memory
MAX_EPISODE_FILE_BYTES = 2**30


def _file_bytes(path: Path) -> bytes:
    """The file's bytes, gunzipped when it is gzip, at most :data:`MAX_EPISODE_FILE_BYTES`."""
    with open(path, "rb") as fh:
        raw = fh.read(MAX_EPISODE_FILE_BYTES + 1)
    if raw[:2] == b"\x1f\x8b":
        with gzip.GzipFile(fileobj=io.BytesIO(raw)) as gz:
            raw = gz.read(MAX_EPISODE_FILE_BYTES + 1)
    if len(raw) > MAX_EPISODE_FILE_BYTES:
        raise EpisodeFileError(f"episode file {str(path)!r} holds more than {MAX_EPISODE_FILE_BYTES} bytes "
                               "(MAX_EPISODE_FILE_BYTES); split it into per-scene content files")
    return raw


def read_document(path: str | Path) -> dict:
    """The JSON object of an episode file (any frame) holding an ``episodes`` list (and,
    in a dataset's top file, perhaps ``content_scenes_path``); EpisodeFileError naming it."""
    path = Path(path)
    try:
        data = json.loads(_file_bytes(path))
    except EpisodeFileError:
        raise
    except (OSError, ValueError, EOFError, RecursionError, zlib.error) as exc:
        raise EpisodeFileError(f"could not read episode file {str(path)!r}: {exc}") from exc
    if not isinstance(data, dict) or not isinstance(data.get("episodes"), list):
        raise EpisodeFileError(f"episode file {str(path)!r} holds no 'episodes' list (Habitat PointNav format)")
    return data


def _episode_dicts(path: Path) -> list:
    return read_document(path)["episodes"]


def parse(dicts: Sequence[Any], path: str | Path) -> list[Episode]:
    """Episodes from the episode dicts of file ``path`` (Habitat's frame); errors name the
    file and the episode, and ids repeated within the file are an error."""
    path = Path(path)
    try:
        eps = [Episode.from_habitat(d) for d in dicts]
    except EpisodeFileError as exc:
        raise EpisodeFileError(f"episode file {str(path)!r}: {exc}") from exc
    return _check_ids(path, eps)


def _check_ids(path: Path, eps: list[Episode]) -> list[Episode]:
    ids = [e.episode_id for e in eps]
    seen: set[str] = set()
    dup = sorted({i for i in ids if i in seen or seen.add(i)})
    if dup:
        raise EpisodeFileError(f"episode file {str(path)!r} repeats episode ids {dup[:10]}")
    return eps


def read(path: str | Path) -> list[Episode]:
    """Parse an episode file in Habitat's frame (no scene checks; see :func:`load`).  A file
    of the old z-up dialect raises EpisodeFileError naming :data:`CONVERT_COMMAND`."""
    return parse(_episode_dicts(Path(path)), path)


def read_zup(path: str | Path) -> list[Episode]:
    """Parse an episode file of the project's **old z-up dialect** (:func:`from_zup`); only
    the converter (``armp-nav episodes convert``) needs this."""
    path = Path(path)
    try:
        eps = [from_zup(d) for d in _episode_dicts(path)]
    except EpisodeFileError as exc:
        if str(path) in str(exc):
            raise
        raise EpisodeFileError(f"episode file {str(path)!r}: {exc}") from exc
    return _check_ids(path, eps)


def validate(episodes: Iterable[Episode], navmesh, scene: str, source: str = "episodes") -> None:
    """Reject episodes of another scene or with a start/goal off ``navmesh``, naming the ids."""
    from armp_nav import scenes

    eps = list(episodes)
    want = _scene_key(scene)
    other = [e for e in eps if _scene_key(e.scene_id) != want]
    if other:
        names = sorted({e.scene_id for e in other})
        known = [n for n in names if n in scenes.SHIPPED_SCENES or Path(n).is_file()]
        unknown = [n for n in names if n not in known]
        what = f"unknown scene(s) {unknown}" if unknown else f"scene(s) {known}, not {scene!r}"
        raise EpisodeFileError(
            f"{source}: episodes {[e.episode_id for e in other][:20]} name {what}; "
            f"shipped scenes: {', '.join(scenes.SHIPPED_SCENES)}"
        )
    if not eps:
        raise EpisodeFileError(f"{source}: no episodes")
    starts = np.array([e.start_position for e in eps])
    goals = np.array([e.goal for e in eps])
    off_s = ~np.asarray(navmesh.is_navigable(starts)).reshape(-1)
    off_g = ~np.asarray(navmesh.is_navigable(goals)).reshape(-1)
    if off_s.any() or off_g.any():
        msg = []
        if off_s.any():
            msg.append(f"starts of episodes {[eps[i].episode_id for i in np.nonzero(off_s)[0]][:20]}")
        if off_g.any():
            msg.append(f"goals of episodes {[eps[i].episode_id for i in np.nonzero(off_g)[0]][:20]}")
        raise EpisodeFileError(f"{source}: {' and '.join(msg)} are off the navmesh of {scene!r} (expected every "
                               "start and goal on it; episodes are never moved). A file written in the project's "
                               f"old z-up dialect reads like this: convert it once with `{CONVERT_COMMAND}`")
    isl_s = np.asarray(navmesh.get_island(starts)).reshape(-1)
    isl_g = np.asarray(navmesh.get_island(goals)).reshape(-1)
    apart = np.nonzero(isl_s != isl_g)[0]
    if apart.size:
        raise EpisodeFileError(
            f"{source}: episodes {[eps[i].episode_id for i in apart][:20]} have start and goal on different islands"
        )


def _scene_key(scene: str) -> str:
    from armp_nav import scenes

    if scene in scenes.SHIPPED_SCENES:
        return scene
    p = Path(scene)
    return str(p.resolve()) if p.exists() else scene


def load(path: str | Path, navmesh, scene: str) -> list[Episode]:
    """Read and :func:`validate` an episode file for ``scene``."""
    eps = read(path)
    validate(eps, navmesh, scene, source=f"episode file {str(path)!r}")
    return eps


def shipped_path(scene: str, split: str) -> Path:
    """``<scenes dir>/episodes/<scene>/<split>.json.gz``."""
    from armp_nav import scenes

    return scenes.SCENES_DIR / "episodes" / scene / f"{split}.json.gz"


__all__ = ["Episode", "generate", "save", "read", "read_zup", "from_zup", "load", "validate", "shipped_path",
           "check_episode", "content_id", "read_document", "parse", "rotation_yaw", "ISLAND_RADIUS_LIMIT", "QUAT_TOLERANCE", "GOAL_RADIUS",
           "CONVERT_COMMAND", "HABITAT_EPISODE_KEYS"]
