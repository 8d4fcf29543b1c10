"""A scene's up axis as habitat-sim would read it: stage configs and scene dataset configs.

habitat-sim orients a stage with its attributes' ``up`` and ``front`` (file axes that
become Habitat's +y and -z; :func:`armp_nav.datasets.habitat_frame.frame_rotation`).
A stage config (``<name>.stage_config.json`` beside the mesh, or any
``*.stage_config.json`` there whose ``render_asset`` is the mesh) gives them per stage;
a scene dataset config (``*.scene_dataset_config.json``, searched from the mesh's folder
up to the scenes folder) gives defaults in ``stages.default_attributes``.  A config that
names neither has habitat-sim's default frame, up +y and front -z (a y-up glTF).

Only the two frames scenes come in are supported: ``up +y, front -z`` (``"y"``: read
like any glTF) and ``up +z, front +y`` (``"z"``: Gibson, MP3D; habitat-sim's own legacy
default for a config-less ``.glb``).  Any other pair raises
:class:`~armp_nav.errors.DatasetError` naming the config.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from armp_nav.errors import DatasetError

STAGE_CONFIG_SUFFIX = ".stage_config.json"
SCENE_DATASET_CONFIG_SUFFIX = ".scene_dataset_config.json"
#: (up, front) of the supported stage frames, in the file's axes
FRAMES: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "y": ((0.0, 1.0, 0.0), (0.0, 0.0, -1.0)),
    "z": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
}
#: the most bytes a config file may hold (habitat's are a few KB)
MAX_CONFIG_BYTES = 1 << 24


def _read_json(path: Path) -> dict:
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_CONFIG_BYTES + 1)
        if len(raw) > MAX_CONFIG_BYTES:
            raise ValueError(f"larger than {MAX_CONFIG_BYTES} bytes")
        data = json.loads(raw)
    except (OSError, ValueError, RecursionError) as exc:
        raise DatasetError(f"could not read habitat config {str(path)!r} as JSON: {exc}") from exc
    if not isinstance(data, dict):
        raise DatasetError(f"habitat config {str(path)!r} must hold a JSON object, got {type(data).__name__}")
    return data


def _vector(value: Any, key: str, path: Path) -> tuple[float, float, float]:
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        v = np.zeros(0)
    if v.shape != (3,) or not np.isfinite(v).all() or np.linalg.norm(v) < 1e-9:
        raise DatasetError(f"habitat config {str(path)!r}: {key!r} must be 3 finite numbers, not all 0, got {value!r}")
    v = v / np.linalg.norm(v)
    return tuple(float(x) for x in v)  # type: ignore[return-value]


def axis_of(up: Any, front: Any, path: Path) -> str:
    """``"y"`` or ``"z"`` for a stage frame (:data:`FRAMES`); DatasetError naming ``path`` otherwise."""
    u, f = _vector(up, "up", path), _vector(front, "front", path)
    for name, (fu, ff) in FRAMES.items():
        if np.allclose(u, fu, atol=1e-6) and np.allclose(f, ff, atol=1e-6):
            return name
    raise DatasetError(
        f"habitat config {str(path)!r}: stage frame up {list(u)}, front {list(f)} is not supported; expected "
        "up [0, 1, 0] with front [0, 0, -1] (y-up) or up [0, 0, 1] with front [0, 1, 0] (z-up, Gibson / MP3D)")


def _frame_keys(attrs: Any) -> tuple[Any, Any] | None:
    if not isinstance(attrs, dict) or ("up" not in attrs and "front" not in attrs):
        return None
    return attrs.get("up"), attrs.get("front")


def stage_config_for(scene: Path) -> Path | None:
    """The stage config of mesh ``scene`` (module docstring), or None."""
    same = scene.parent / (scene.name.split(".")[0] + STAGE_CONFIG_SUFFIX)
    if same.is_file():
        return same
    if not scene.parent.is_dir():
        return None
    for cfg in sorted(scene.parent.glob("*" + STAGE_CONFIG_SUFFIX)):
        asset = _read_json(cfg).get("render_asset")
        if isinstance(asset, str) and (cfg.parent / asset).resolve() == scene.resolve():
            return cfg
    return None


def dataset_configs_for(scene: Path, scenes_dir: str | Path | None) -> list[Path]:
    """Scene dataset configs in the mesh's folder and its parents up to ``scenes_dir``, nearest first."""
    out: list[Path] = []
    top = Path(scenes_dir).resolve() if scenes_dir is not None else None
    folder = scene.resolve().parent
    while True:
        out += sorted(folder.glob("*" + SCENE_DATASET_CONFIG_SUFFIX)) if folder.is_dir() else []
        if top is None or folder == top or folder.parent == folder or top not in folder.parents:
            break
        folder = folder.parent
    return out


def stage_up_axis(scene: str | Path, scenes_dir: str | Path | None = None,
                  dataset_config: str | Path | None = None) -> str | None:
    """``"y"`` / ``"z"`` from the habitat configs that describe mesh ``scene``, or None when
    it has none.  Precedence as habitat-sim's: the stage's own config, then the scene
    dataset config's ``stages.default_attributes`` (``dataset_config``, the episode's
    ``scene_dataset_config``, when given; else the nearest one found from the mesh's folder
    up to ``scenes_dir``); a stage config naming neither ``up`` nor ``front`` has habitat's
    default frame (``"y"``)."""
    path = Path(scene)
    cfg = stage_config_for(path)
    own = _frame_keys(_read_json(cfg)) if cfg is not None else None
    defaults = None
    candidates = [Path(dataset_config)] if dataset_config is not None else dataset_configs_for(path, scenes_dir)
    for dcfg in candidates:
        stages = _read_json(dcfg).get("stages")
        keys = _frame_keys(stages.get("default_attributes")) if isinstance(stages, dict) else None
        if keys is not None:
            defaults = (keys, dcfg)
            break
    base_up, base_front = FRAMES["y"]
    if defaults is not None:
        (d_up, d_front), dpath = defaults
        base_up = base_up if d_up is None else d_up
        base_front = base_front if d_front is None else d_front
    if own is not None:
        up, front = own
        return axis_of(base_up if up is None else up, base_front if front is None else front, cfg)
    if defaults is not None:
        return axis_of(base_up, base_front, defaults[1])
    if cfg is not None:
        return "y"
    return None


__all__ = ["stage_up_axis", "stage_config_for", "dataset_configs_for", "axis_of", "FRAMES", "STAGE_CONFIG_SUFFIX",
           "SCENE_DATASET_CONFIG_SUFFIX"]
