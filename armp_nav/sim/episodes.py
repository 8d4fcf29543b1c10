"""PointNav episodes: habitat-lab's generator on our navmesh, and its ``.json.gz`` format.

File format (Habitat's ``PointNavDatasetV1``, positions **z-up** world metres)::

    {"episodes": [
        {"episode_id": "0", "scene_id": "two_story_house",
         "start_position": [x, y, z], "start_rotation": [qx, qy, qz, qw],
         "goals": [{"position": [x, y, z], "radius": null}],
         "info": {"geodesic_distance": d, "euclidean_distance": e, "split": "same_floor"},
         "shortest_paths": null, "start_room": null}, ...]}

``scene_id`` is a shipped scene name or a mesh path; ``start_rotation`` is a quaternion
(x, y, z, w) about +z (Habitat's is about +y, its up axis).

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
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from armp_nav.errors import EpisodeFileError
from navmesh.fileio import atomic_path

ISLAND_RADIUS_LIMIT = 1.5
SAME_FLOOR_DZ = 0.5


@dataclass(frozen=True)
class Episode:
    """One PointNav episode (z-up world).  start_position / goal : (3,) float; start_yaw rad."""

    episode_id: str
    scene_id: str
    start_position: tuple[float, float, float]
    start_yaw: float
    goal: tuple[float, float, float]
    geodesic_distance: float
    euclidean_distance: float = 0.0
    split: str = ""
    extra: dict = field(default_factory=dict, compare=False)

    def to_habitat(self) -> dict:
        y = self.start_yaw
        return {
            "episode_id": self.episode_id,
            "scene_id": self.scene_id,
            "start_position": [round(float(v), 5) for v in self.start_position],
            "start_rotation": [0.0, 0.0, round(float(np.sin(y / 2)), 7), round(float(np.cos(y / 2)), 7)],
            "goals": [{"position": [round(float(v), 5) for v in self.goal], "radius": None}],
            "info": {
                "geodesic_distance": round(float(self.geodesic_distance), 5),
                "euclidean_distance": round(float(self.euclidean_distance), 5),
                "split": self.split,
            },
            "shortest_paths": None,
            "start_room": None,
        }

    @classmethod
    def from_habitat(cls, d: Any) -> "Episode":
        """Parse one Habitat episode dict; a malformed one raises EpisodeFileError."""
        eid = str(d.get("episode_id", "?")) if isinstance(d, dict) else "?"
        try:
            yaw = rotation_yaw(d["start_rotation"])
            start = tuple(float(v) for v in d["start_position"])
            goal = tuple(float(v) for v in d["goals"][0]["position"])
            if len(start) != 3 or len(goal) != 3:
                raise ValueError("positions need 3 numbers (x, y, z)")
            if not np.isfinite(start + goal + (yaw,)).all():
                raise ValueError("positions or rotation hold NaN or inf")
            info = d.get("info") or {}
            return cls(
                episode_id=eid, scene_id=str(d["scene_id"]), start_position=start, start_yaw=yaw, goal=goal,
                geodesic_distance=float(info.get("geodesic_distance", np.nan)),
                euclidean_distance=float(info.get("euclidean_distance", np.nan)),
                split=str(info.get("split", "")),
            )
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise EpisodeFileError(f"episode {eid!r} is malformed: {exc}") from exc


#: how far from 1 a start_rotation's norm, and from 0 its x and y, may be
QUAT_TOLERANCE = 1e-3


def rotation_yaw(q: Any) -> float:
    """The yaw (rad) of a ``start_rotation`` quaternion (x, y, z, w) about +z.  It must be
    four finite numbers of norm 1 and a rotation about +z (x, y = 0), each within
    :data:`QUAT_TOLERANCE`; anything else raises ValueError saying which."""
    if isinstance(q, (str, bytes)) or not hasattr(q, "__len__"):
        raise ValueError(f"start_rotation must be 4 numbers (x, y, z, w), got {q!r}")
    vals = []
    for v in q:
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise ValueError(f"start_rotation must be 4 real numbers (x, y, z, w), got {q!r}")
        vals.append(float(v))
    if len(vals) != 4:
        raise ValueError(f"start_rotation needs 4 numbers (x, y, z, w), got {len(vals)}")
    x, y, z, w = vals
    if not np.isfinite(vals).all():
        raise ValueError(f"start_rotation holds NaN or inf: {vals}")
    norm = float(np.sqrt(x * x + y * y + z * z + w * w))
    if abs(norm - 1.0) > QUAT_TOLERANCE:
        raise ValueError(f"start_rotation {vals} is not a unit quaternion (norm {norm:.6g}; expected 1 within "
                         f"{QUAT_TOLERANCE})")
    if abs(x) > QUAT_TOLERANCE or abs(y) > QUAT_TOLERANCE:
        raise ValueError(f"start_rotation {vals} is not a rotation about +z (x and y must be 0 within "
                         f"{QUAT_TOLERANCE}; z-up world)")
    return float(2 * np.arctan2(z, w))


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
    """Write Habitat's PointNav ``.json.gz`` (or plain ``.json``)."""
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


def read(path: str | Path) -> list[Episode]:
    """Parse an episode file (no scene checks; see :func:`load`)."""
    path = Path(path)
    try:
        data = json.loads(_file_bytes(path))
    except EpisodeFileError:
        raise
    except (OSError, ValueError, EOFError, RecursionError, zlib.error) as exc:
        raise EpisodeFileError(f"could not read episode file {str(path)!r}: {exc}") from exc
    if not isinstance(data, dict) or not isinstance(data.get("episodes"), list):
        raise EpisodeFileError(f"episode file {str(path)!r} holds no 'episodes' list (Habitat PointNav format)")
    try:
        eps = [Episode.from_habitat(d) for d in data["episodes"]]
    except EpisodeFileError as exc:
        raise EpisodeFileError(f"episode file {str(path)!r}: {exc}") from exc
    ids = [e.episode_id for e in eps]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise EpisodeFileError(f"episode file {str(path)!r} repeats episode ids {dup[:10]}")
    return eps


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
        raise EpisodeFileError(f"{source}: {' and '.join(msg)} are off the navmesh of {scene!r}")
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


__all__ = ["Episode", "generate", "save", "read", "load", "validate", "shipped_path", "check_episode", "content_id",
           "rotation_yaw", "ISLAND_RADIUS_LIMIT", "QUAT_TOLERANCE"]
