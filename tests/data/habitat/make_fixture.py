"""Write the test dataset in habitat-lab's exact layout (run from the repository root)::

    python tests/data/habitat/make_fixture.py

    tests/data/habitat/data/scene_datasets/fixture/
        room_yup.glb                 two rooms and a door, y-up glTF as the spec says, textured floor
        room_zup.glb                 two rooms with no door (two islands), stored z-up (Gibson / MP3D style)
        room_zup.stage_config.json   habitat-sim's stage config: up +z, front +y
    tests/data/habitat/data/datasets/pointnav/fixture/v1/
        val/val.json.gz              episodes of both scenes in the top file
        train/train.json.gz          {"episodes": []}
        train/content/room_yup.json.gz, room_zup.json.gz   one file per scene

Everything a file holds is written here in Habitat's conventions by hand, not through
``armp_nav.datasets``: meshes in the file's own axes (y-up: ``(x, y, z)_file = (x, z, -y)``
of the z-up layout below; z-up: as laid out), episodes as habitat-lab's
``generate_pointnav_episode`` writes them (``start_rotation = [0, sin(a/2), 0, cos(a/2)]``
with ``a`` uniform in [0, 2 pi), goal ``radius`` 0.2, ``info`` with ``geodesic_distance``,
positions in Habitat's frame ``(x, z, -y)`` of the sampled z-up point).  Start/goal pairs
are sampled by ``armp_nav.sim.episodes.generate`` (habitat-lab's filters) on a navmesh baked
from the z-up layout itself.  Same seed, same bytes.
"""

from __future__ import annotations

import gzip
import io
import json
import math
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image

HERE = Path(__file__).resolve().parent
SCENES = HERE / "data" / "scene_datasets" / "fixture"
DATASET = HERE / "data" / "datasets" / "pointnav" / "fixture" / "v1"
WALL_H = 1.0

#: z-up layouts (x forward, y left, z up; metres): boxes (lo, hi)
YUP_LAYOUT = [  # two 4 x 3 m rooms side by side, a 1 m door in the wall between them at y in [2, 3]
    ((0.0, 0.0, -0.1), (8.0, 3.0, 0.0)),     # floor
    ((-0.1, -0.1, 0.0), (0.0, 3.1, WALL_H)),
    ((8.0, -0.1, 0.0), (8.1, 3.1, WALL_H)),
    ((0.0, -0.1, 0.0), (8.0, 0.0, WALL_H)),
    ((0.0, 3.0, 0.0), (8.0, 3.1, WALL_H)),
    ((3.95, 0.0, 0.0), (4.05, 2.0, WALL_H)),  # the dividing wall, door above y = 2
]
ZUP_LAYOUT = [  # two closed 4 x 3.5 m rooms, 1 m apart: two islands
    ((0.0, 0.0, -0.1), (4.0, 3.5, 0.0)),
    ((5.0, 0.0, -0.1), (9.0, 3.5, 0.0)),
    ((-0.1, -0.1, 0.0), (0.0, 3.6, WALL_H)),
    ((4.0, -0.1, 0.0), (4.1, 3.6, WALL_H)),
    ((0.0, -0.1, 0.0), (4.0, 0.0, WALL_H)),
    ((0.0, 3.5, 0.0), (4.0, 3.6, WALL_H)),
    ((4.9, -0.1, 0.0), (5.0, 3.6, WALL_H)),
    ((9.0, -0.1, 0.0), (9.1, 3.6, WALL_H)),
    ((5.0, -0.1, 0.0), (9.0, 0.0, WALL_H)),
    ((5.0, 3.5, 0.0), (9.0, 3.6, WALL_H)),
    ((6.5, 1.2, 0.0), (7.5, 2.3, WALL_H)),  # a pillar in the second room
]


def _zup_box_to_yup(lo, hi):
    """Bounds of the z-up box in y-up file axes: (x, y, z)_file = (x, z, -y)."""
    return (lo[0], lo[2], -hi[1]), (hi[0], hi[2], -lo[1])


def _checker() -> Image.Image:
    a = np.zeros((8, 8, 3), np.uint8)
    a[:] = (200, 60, 40)
    a[(np.add.outer(np.arange(8), np.arange(8)) % 2) == 1] = (40, 90, 200)
    return Image.fromarray(a)


def build_scene(layout, y_up: bool, textured_floor: bool) -> trimesh.Scene:
    s = trimesh.Scene()
    for i, (lo, hi) in enumerate(layout):
        if y_up:
            lo, hi = _zup_box_to_yup(lo, hi)
        box = trimesh.creation.box(bounds=[lo, hi])
        if i == 0 and textured_floor:
            v = box.vertices
            up_axis = 1 if y_up else 2
            flat = [k for k in range(3) if k != up_axis]
            uv = (v[:, flat] - v[:, flat].min(0)) / np.ptp(v[:, flat], axis=0)
            mat = trimesh.visual.material.PBRMaterial(baseColorTexture=_checker(), metallicFactor=0.0,
                                                      roughnessFactor=1.0)
            box.visual = trimesh.visual.TextureVisuals(uv=uv, material=mat)
        else:
            box.visual.face_colors = (180, 180, 170, 255) if i else (120, 110, 100, 255)
        s.add_geometry(box, geom_name=f"part{i}", node_name=f"part{i}")
    return s


def _habitat_position(p) -> list[float]:
    """A z-up point in Habitat's frame: (x, y, z)_h = (x, z, -y)."""
    x, y, z = (float(v) for v in p)
    return [x, z, -y + 0.0]


def habitat_episodes(layout, scene_id: str, n: int, rng: np.random.Generator, first_id: int = 0,
                     full_fields: bool = False) -> list[dict]:
    """``n`` episodes as habitat-lab's generator writes them (module docstring)."""
    import navmesh
    from armp_nav.sim import episodes as ep

    nm = navmesh.bake(build_scene(layout, y_up=False, textured_floor=False), navmesh.NavMeshSettings())
    out = []
    for e in ep.generate(nm, n, rng, scene_id, "same_floor", near=1.0, far=30.0):
        angle = float(rng.uniform(0, 2 * np.pi))
        d = {
            "episode_id": str(first_id + len(out)),
            "scene_id": scene_id,
            "start_position": _habitat_position(e.start_position),
            "start_rotation": [0.0, math.sin(angle / 2), 0, math.cos(angle / 2)],
            "info": {"geodesic_distance": e.geodesic_distance},
            "goals": [{"position": _habitat_position(e.goal), "radius": 0.2}],
            "shortest_paths": None,
            "start_room": None,
        }
        if full_fields:  # habitat-lab's DatasetJSONEncoder writes every attrs field
            d = {"episode_id": d["episode_id"], "scene_id": scene_id, "scene_dataset_config": "default",
                 "additional_obj_config_paths": [], **{k: d[k] for k in list(d)[2:]}}
        out.append(d)
    return out


def _write_json_gz(path: Path, doc: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = json.dumps(doc).encode()
    buf = io.BytesIO()
    with gzip.GzipFile(fileobj=buf, mode="wb", mtime=0, filename="") as gz:
        gz.write(raw)
    path.write_bytes(buf.getvalue())


def main(out: Path = HERE) -> None:
    """Write the fixture under ``out`` (default: beside this script)."""
    scenes_dir = out / SCENES.relative_to(HERE)
    dataset = out / DATASET.relative_to(HERE)
    scenes_dir.mkdir(parents=True, exist_ok=True)
    build_scene(YUP_LAYOUT, y_up=True, textured_floor=True).export(str(scenes_dir / "room_yup.glb"), file_type="glb")
    build_scene(ZUP_LAYOUT, y_up=False, textured_floor=False).export(str(scenes_dir / "room_zup.glb"),
                                                                     file_type="glb")
    (scenes_dir / "room_zup.stage_config.json").write_text(json.dumps(
        {"render_asset": "room_zup.glb", "up": [0.0, 0.0, 1.0], "front": [0.0, 1.0, 0.0]}, indent=2) + "\n")
    rng = np.random.default_rng(0)
    val = (habitat_episodes(YUP_LAYOUT, "data/scene_datasets/fixture/room_yup.glb", 3, rng)
           + habitat_episodes(ZUP_LAYOUT, "data/scene_datasets/fixture/room_zup.glb", 3, rng, first_id=3))
    _write_json_gz(dataset / "val" / "val.json.gz", {"episodes": val})
    _write_json_gz(dataset / "train" / "train.json.gz", {"episodes": []})
    _write_json_gz(dataset / "train" / "content" / "room_yup.json.gz",
                   {"episodes": habitat_episodes(YUP_LAYOUT, "fixture/room_yup.glb", 4, rng)})
    _write_json_gz(dataset / "train" / "content" / "room_zup.json.gz",
                   {"episodes": habitat_episodes(ZUP_LAYOUT, "fixture/room_zup.glb", 4, rng, full_fields=True)})
    total = sum(f.stat().st_size for f in (out / "data").rglob("*") if f.is_file())
    print(f"wrote the fixture under {out} ({total} bytes)")


if __name__ == "__main__":
    main()
