"""Versioned navmesh files (``.navmesh``, by convention): a NumPy ``.npz`` archive holding the grid, the spans and the bake settings.

Layout (format 1): ``magic`` = "navmesh.NavMesh", ``format_version`` = 1,
``settings`` (JSON of :class:`NavMeshSettings`), ``source`` (what was baked),
``grid`` = [origin_x, origin_y, cell_size, nx, ny], ``col (S,) int64``, ``z (S,)``,
``ceil (S,)``, ``links (S, 4) int64``, ``island (S,) int64``.

Reading never unpickles and never trusts the file: every member's ``.npy`` header is
checked against its size in the archive before its data is read (read with
``allow_pickle=False``), and the arrays must satisfy the invariants a bake leaves
(:func:`check_invariants`).  Anything else -- a missing, truncated, bit-flipped or
foreign file, a Detour / habitat-sim binary navmesh -- raises one
:class:`~navmesh.errors.NavMeshFileError` naming the file and the reason.
"""

from __future__ import annotations

import json
import math
import os
import uuid
import zipfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, NamedTuple

import numpy as np

from navmesh.errors import DetourNavMeshFileError, NavMeshError, NavMeshFileError, SceneNotFoundError
from navmesh.heightfield import OPPOSITE, Grid, Spans
from navmesh.settings import MAX_GRID_COLUMNS, NavMeshSettings

MAGIC = "navmesh.NavMesh"
FORMAT_VERSION = 1

#: the largest archive member read (bytes, uncompressed): a navmesh of MAX_GRID_COLUMNS cells fits
MAX_MEMBER_BYTES = 8 * 4 * MAX_GRID_COLUMNS + 4096

#: first 4 bytes of a Recast/Detour binary navmesh: habitat-sim's tile set ('MSET') and a
#: bare Detour tile ('DNAV'), each as a little- or big-endian int32
DETOUR_MAGICS = {b"TESM": "MSET", b"MSET": "MSET", b"VAND": "DNAV", b"DNAV": "DNAV"}

_ARRAYS = ("magic", "format_version", "settings", "grid", "col", "z", "ceil", "links", "island")


class NavMeshData(NamedTuple):
    """What a navmesh file holds (the arguments of :class:`~navmesh.NavMesh`)."""

    grid: Grid
    spans: Spans
    island: np.ndarray
    settings: NavMeshSettings
    source: str


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; on a normal exit it is flushed to disk
    and renamed onto ``path`` (``os.replace``: readers see the old file or the new one,
    never half of one, and an interrupted write leaves no partial file); on an exception
    (an interrupt included) it is removed."""
    path = Path(path)
    # the same suffix: writers that pick the format by the file name (cv2.imwrite) still work
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp{path.suffix}")
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write(path: str | Path, grid: Grid, spans: Spans, island: np.ndarray, settings: NavMeshSettings,
          source: str, meta: str | None = None, compress: bool = True) -> Path:
    """Write a navmesh file (format 1), atomically (:func:`atomic_path`); returns the path written.

    meta : an optional string stored as the extra member ``meta`` (the navmesh cache keeps
        its key there, :mod:`navmesh.cache`); readers of format 1 ignore it.
    compress : zlib-compress the members (False: a file about 5x larger that reads without
        decompressing, what the cache writes)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    g, s = grid, spans
    arrays = dict(
        magic=np.array(MAGIC),
        format_version=np.array(FORMAT_VERSION),
        settings=np.array(json.dumps(settings.to_dict(), sort_keys=True)),
        source=np.array(source),
        grid=np.array([g.origin[0], g.origin[1], g.cell_size, g.nx, g.ny], dtype=np.float64),
        col=s.col.astype(np.int64),
        z=s.z.astype(np.float64),
        ceil=s.ceil.astype(np.float64),
        links=s.links.astype(np.int64),
        island=np.asarray(island).astype(np.int64),
        **({} if meta is None else {"meta": np.array(str(meta))}),
    )
    with atomic_path(path) as tmp:
        _write_npz(tmp, arrays, compress)
    return path


#: the date every member of a navmesh file carries: the same navmesh gives the same bytes
ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def _write_npz(path: Path, arrays: dict, compress: bool) -> None:
    """``np.savez[_compressed]``'s layout (one ``NAME.npy`` member per array, no pickles) with
    fixed member dates and order, so that writing the same arrays twice gives the same bytes."""
    import io

    mode = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(path, "w", mode, allowZip64=True) as zf:
        for name, arr in arrays.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asanyarray(arr), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=ZIP_DATE)
            info.compress_type = mode
            info.external_attr = 0o600 << 16
            zf.writestr(info, buf.getvalue())


def read_meta(path: str | Path) -> str | None:
    """The ``meta`` string of a navmesh file written with one (None when it has none).
    Reads only that member, with the checks of :func:`read` (no pickles, sizes checked);
    anything unreadable raises :class:`~navmesh.errors.NavMeshFileError`."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as zf:
            if "meta.npy" not in zf.namelist():
                return None
            meta = _read_member(zf, "meta")
    except Exception as exc:  # zip, zlib and .npy header errors of a corrupt file, whatever their type
        raise _fail(path, f"has no readable meta member: {type(exc).__name__}: {exc}") from exc
    if meta.shape != () or meta.dtype.kind != "U":
        raise _fail(path, "has a meta member that is not a string")
    return str(meta)


def _fail(path: Path, reason: str, cls=NavMeshFileError) -> NavMeshFileError:
    return cls(f"navmesh file {str(path)!r} {reason}", path=str(path), reason=reason)


def _detour_error(path: Path, kind: str) -> NavMeshFileError:
    what = "habitat-sim / Detour tile set ('MSET')" if kind == "MSET" else "Detour navmesh tile ('DNAV')"
    return _fail(
        path,
        f"is a Recast/Detour binary navmesh (a {what}, what habitat-sim writes as .navmesh), not this "
        "package's format; rebake it from the scene mesh: navmesh.bake('<scene>.glb', navmesh.NavMeshSettings(...))"
        ".save('<scene>.navmesh'), or load the mesh itself (armp_nav.scenes.load_navmesh('<scene>.glb') bakes it "
        "once into the navmesh cache; `armp-nav scenes bake DIR` pre-bakes a whole dataset)",
        DetourNavMeshFileError,
    )


def npy_header(fh, what: str) -> tuple[tuple[int, ...], np.dtype]:
    """(shape, dtype) of the ``.npy`` stream ``fh`` (read from its start; left just past the
    header).  ValueError, naming ``what``, for a format version other than 1.0 or 2.0."""
    major, minor = np.lib.format.read_magic(fh)
    if (major, minor) == (1, 0):
        shape, _, dtype = np.lib.format.read_array_header_1_0(fh)
    elif (major, minor) == (2, 0):
        shape, _, dtype = np.lib.format.read_array_header_2_0(fh)
    else:
        raise ValueError(f"{what} has .npy format version {major}.{minor} (expected 1.0 or 2.0)")
    return shape, dtype


def _read_member(zf: zipfile.ZipFile, name: str) -> np.ndarray:
    """One ``.npy`` member: header checked against the member's size first, no pickles."""
    info = zf.getinfo(name + ".npy")
    if info.file_size > MAX_MEMBER_BYTES:
        raise ValueError(f"array {name!r} claims {info.file_size} bytes (more than {MAX_MEMBER_BYTES})")
    with zf.open(info) as fh:
        shape, dtype = npy_header(fh, f"array {name!r}")
        if dtype.hasobject:
            raise ValueError(f"array {name!r} holds Python objects (dtype {dtype}); refusing to unpickle")
        need = math.prod(shape) * dtype.itemsize
        if need > info.file_size:
            raise ValueError(f"array {name!r} of shape {shape} needs {need} bytes; the archive holds {info.file_size}")
    with zf.open(info) as fh:
        return np.lib.format.read_array(fh, allow_pickle=False)


def read(path: str | Path) -> NavMeshData:
    """Read and check a navmesh file; see the module docstring for what is refused."""
    path = Path(path)
    if not path.exists() and path.with_name(path.name + ".npz").exists():
        path = path.with_name(path.name + ".npz")
    if not path.exists():
        raise SceneNotFoundError(f"navmesh file {str(path)!r} does not exist")
    if not path.is_file():
        raise _fail(path, "is not a file")
    try:
        with open(path, "rb") as fh:
            head = fh.read(4)
    except OSError as exc:
        raise _fail(path, f"could not be read: {exc}") from exc
    if head in DETOUR_MAGICS:
        raise _detour_error(path, DETOUR_MAGICS[head])
    if head[:2] != b"PK":
        raise _fail(path, f"is not a readable .npz navmesh (it starts with {head!r}, not a zip archive)")
    try:
        with zipfile.ZipFile(path) as zf:
            files = {n[:-4] for n in zf.namelist() if n.endswith(".npy")}
            if "magic" not in files:
                raise _fail(path, f"is not a navmesh file (no {MAGIC!r} magic)")
            magic = _read_member(zf, "magic")
            if magic.shape != () or magic.dtype.kind != "U" or str(magic) != MAGIC:
                raise _fail(path, f"is not a navmesh file (no {MAGIC!r} magic)")
            version = _read_member(zf, "format_version") if "format_version" in files else None
            if version is None or version.shape != () or version.dtype.kind not in "iu":
                raise _fail(path, "has no integer format_version")
            if int(version) != FORMAT_VERSION:
                raise _fail(path, f"has format version {int(version)}; this navmesh reads version {FORMAT_VERSION}")
            missing = sorted(set(_ARRAYS) - files)
            if missing:
                raise _fail(path, f"lacks arrays {missing}")
            arrays = {name: _read_member(zf, name) for name in _ARRAYS[2:]}
            source = _read_member(zf, "source") if "source" in files else np.array("")
    except NavMeshFileError:
        raise
    except Exception as exc:  # zip, zlib, .npy header and read errors of a corrupt archive, whatever their type
        raise _fail(path, f"is not a readable .npz navmesh: {type(exc).__name__}: {exc}") from exc
    try:
        return check_invariants(arrays, source)
    except (ValueError, TypeError, NavMeshError) as exc:
        raise _fail(path, f"is corrupt: {exc}") from exc


def _want(a: np.ndarray, name: str, kinds: str, ndim: int) -> None:
    if a.dtype.kind not in kinds or a.ndim != ndim:
        kind = {"iu": "integer", "f": "float", "fiu": "numeric", "U": "string"}[kinds]
        raise ValueError(f"{name} must be a {ndim}-d {kind} array, got {a.ndim}-d {a.dtype}")


def check_invariants(arrays: dict, source: np.ndarray) -> NavMeshData:
    """The invariants a bake leaves, checked on arrays read from a file -> :class:`NavMeshData`.

    settings valid; grid [ox, oy, cs, nx, ny] finite with cs the settings' cell size and
    1 <= nx, ny, nx * ny <= ``MAX_GRID_COLUMNS``; at least one cell; col sorted, inside
    the grid; heights finite, ceilings above them (inf allowed), a column's spans in
    rising order; links -1 or a span of the neighbouring column in that direction,
    symmetric; islands numbered 0..k-1, all used, linked cells on one island.
    Raises ValueError (or InvalidSettingsError) naming the first broken one.
    """
    if source.shape != () or source.dtype.kind != "U":
        raise ValueError("source must be a string")
    settings_json = arrays["settings"]
    if settings_json.shape != () or settings_json.dtype.kind != "U":
        raise ValueError("settings must be a JSON string")
    try:
        data = json.loads(str(settings_json))
    except json.JSONDecodeError as exc:
        raise ValueError(f"settings are not valid JSON ({exc})") from exc
    settings = NavMeshSettings.from_dict(data)
    grid_a = arrays["grid"]
    _want(grid_a, "grid", "fiu", 1)
    if grid_a.shape != (5,) or not np.isfinite(grid_a).all():
        raise ValueError(f"grid must be 5 finite numbers [ox, oy, cell_size, nx, ny], got {grid_a.tolist()}")
    ox, oy, cs, nx, ny = (float(v) for v in grid_a)
    if not cs == settings.cell_size:
        raise ValueError(f"grid cell size {cs!r} is not the settings' cell_size {settings.cell_size!r}")
    if nx != int(nx) or ny != int(ny) or nx < 1 or ny < 1 or nx * ny > MAX_GRID_COLUMNS:
        raise ValueError(f"grid size {nx!r} x {ny!r} must be whole numbers >= 1 with at most {MAX_GRID_COLUMNS} columns")
    grid = Grid(origin=(ox, oy), cell_size=cs, nx=int(nx), ny=int(ny))
    col, z, ceil, links, island = (arrays[k] for k in ("col", "z", "ceil", "links", "island"))
    _want(col, "col", "iu", 1)
    _want(z, "z", "f", 1)
    _want(ceil, "ceil", "f", 1)
    _want(links, "links", "iu", 2)
    _want(island, "island", "iu", 1)
    S = len(col)
    if not (len(z) == len(ceil) == len(island) == S and links.shape == (S, 4)):
        raise ValueError(f"arrays of inconsistent lengths (col {col.shape}, z {z.shape}, ceil {ceil.shape}, "
                         f"links {links.shape}, island {island.shape})")
    if S == 0:
        raise ValueError("it holds no navigable cell")
    col, links, island = col.astype(np.int64), links.astype(np.int64), island.astype(np.int64)
    z, ceil = z.astype(np.float64), ceil.astype(np.float64)
    if col.min() < 0 or col.max() >= grid.ncols or np.any(np.diff(col) < 0):
        raise ValueError("column ids outside its grid or unsorted")
    if not np.isfinite(z).all():
        raise ValueError(f"{int((~np.isfinite(z)).sum())} cell heights are NaN or inf")
    if not (ceil >= z).all():  # NaN fails too
        raise ValueError("cell ceilings below their surfaces or NaN")
    same = col[1:] == col[:-1]
    if np.any(same & ~(z[1:] > z[:-1])):
        raise ValueError("spans of one column not in rising order")
    if links.min() < -1 or links.max() >= S:
        raise ValueError(f"links outside its {S} cells")
    dcol = np.array([1, grid.nx, -1, -grid.nx])
    ix = col % grid.nx
    s_idx, d_idx = np.nonzero(links >= 0)
    t = links[s_idx, d_idx]
    edge_ok = np.where(d_idx == 0, ix[s_idx] < grid.nx - 1, True) & np.where(d_idx == 2, ix[s_idx] > 0, True)
    if not (edge_ok & (col[t] == col[s_idx] + dcol[d_idx])).all():
        raise ValueError("links to cells that are not the neighbour in their direction")
    if not (links[t, OPPOSITE[d_idx]] == s_idx).all():
        raise ValueError("links that are not symmetric")
    k = int(island.max()) + 1
    if island.min() < 0 or k > S:
        raise ValueError(f"island ids outside [0, {S}) (its cells)")
    if len(np.unique(island)) != k:
        raise ValueError(f"island ids not numbered 0..{k - 1} without gaps")
    if not (island[t] == island[s_idx]).all():
        raise ValueError("linked cells on different islands")
    col_start = np.searchsorted(col, np.arange(grid.ncols + 1)).astype(np.int64)
    spans = Spans(col=col, z=z, ceil=ceil, links=links, col_start=col_start)
    return NavMeshData(grid, spans, island, settings, str(source))
