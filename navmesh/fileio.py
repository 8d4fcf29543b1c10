"""Versioned navmesh files (``.navmesh``, by convention): a NumPy ``.npz`` archive holding the grid, the spans and the bake settings.

Layout (format 1): ``magic`` = "navmesh.NavMesh", ``format_version`` = 1,
``settings`` (JSON of :class:`NavMeshSettings`), ``source`` (what was baked),
``grid`` = [origin_x, origin_y, cell_size, nx, ny], ``col (S,) int64``, ``z (S,)``,
``ceil (S,)``, ``links (S, 4) int64``, ``island (S,) int64``.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from navmesh.errors import NavMeshFileError, SceneNotFoundError
from navmesh.heightfield import Grid, Spans
from navmesh.settings import NavMeshSettings

MAGIC = "navmesh.NavMesh"
FORMAT_VERSION = 1


def save(nm, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    g = nm.grid
    s = nm._spans
    with open(path, "wb") as fh:
        np.savez_compressed(
            fh,
            magic=np.array(MAGIC),
            format_version=np.array(FORMAT_VERSION),
            settings=np.array(json.dumps(nm.settings.to_dict(), sort_keys=True)),
            source=np.array(nm.source),
            grid=np.array([g.origin[0], g.origin[1], g.cell_size, g.nx, g.ny], dtype=np.float64),
            col=s.col.astype(np.int64),
            z=s.z.astype(np.float64),
            ceil=s.ceil.astype(np.float64),
            links=s.links.astype(np.int64),
            island=nm._island.astype(np.int64),
        )
    return path


def load(path: str | Path):
    from navmesh.navmesh import NavMesh

    path = Path(path)
    if not path.exists() and path.with_name(path.name + ".npz").exists():
        path = path.with_name(path.name + ".npz")
    if not path.exists():
        raise SceneNotFoundError(f"navmesh file {str(path)!r} does not exist")
    try:
        data = np.load(path, allow_pickle=False)
        files = set(data.files)
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise NavMeshFileError(f"navmesh file {str(path)!r} is not a readable .npz navmesh: {exc}") from exc
    need = {"magic", "format_version", "settings", "grid", "col", "z", "ceil", "links", "island"}
    if "magic" not in files or str(data["magic"]) != MAGIC:
        raise NavMeshFileError(f"{str(path)!r} is not a navmesh file (no {MAGIC!r} magic)")
    version = int(data["format_version"])
    if version != FORMAT_VERSION:
        raise NavMeshFileError(
            f"navmesh file {str(path)!r} has format version {version}; this navmesh reads version {FORMAT_VERSION}"
        )
    missing = sorted(need - files)
    if missing:
        raise NavMeshFileError(f"navmesh file {str(path)!r} lacks arrays {missing}")
    try:
        settings = NavMeshSettings.from_dict(json.loads(str(data["settings"])))
        ox, oy, cs, nx, ny = data["grid"].tolist()
        grid = Grid(origin=(float(ox), float(oy)), cell_size=float(cs), nx=int(nx), ny=int(ny))
        col = data["col"].astype(np.int64)
        z = data["z"].astype(np.float64)
        ceil = data["ceil"].astype(np.float64)
        links = data["links"].astype(np.int64)
        island = data["island"].astype(np.int64)
    except Exception as exc:
        raise NavMeshFileError(f"navmesh file {str(path)!r} is corrupt: {exc}") from exc
    S = len(col)
    if not (len(z) == len(ceil) == len(island) == S and links.shape == (S, 4)):
        raise NavMeshFileError(f"navmesh file {str(path)!r} has arrays of inconsistent lengths")
    if S and (col.min() < 0 or col.max() >= grid.ncols or np.any(np.diff(col) < 0)):
        raise NavMeshFileError(f"navmesh file {str(path)!r} has column ids outside its grid or unsorted")
    if S and (links.min() < -1 or links.max() >= S):
        raise NavMeshFileError(f"navmesh file {str(path)!r} has links outside its {S} cells")
    col_start = np.searchsorted(col, np.arange(grid.ncols + 1)).astype(np.int64)
    spans = Spans(col=col, z=z, ceil=ceil, links=links, col_start=col_start)
    return NavMesh(grid, spans, island, settings, source=str(data["source"]) if "source" in files else "")
