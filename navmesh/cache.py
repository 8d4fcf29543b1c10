"""A user cache of baked navmeshes: a scene is baked once per (mesh content, settings,
up-axis, bake code) and read back from disk afterwards.

Where: ``directory`` if given, else ``$ARMP_NAV_CACHE_DIR``, else
``$XDG_CACHE_HOME/armp_nav/navmesh``, else ``~/.cache/armp_nav/navmesh``
(:func:`default_cache_dir`).  ``ARMP_NAV_CACHE_DIR=off`` (or ``0`` / ``none``) turns the
cache off; so does passing ``directory=False`` to the functions that take one.

Key: the SHA-256 of the mesh file's bytes (:func:`file_digest`; for a ``.gltf`` also the
bytes of the buffers it references), the settings (JSON, sorted keys), the up-axis argument
and a caller-chosen ``extra`` string name the entry (``<key>.navmesh``).  File bytes, not a
canonicalised geometry: hashing them needs no parse (a 500k-triangle scan hashes in tens of
milliseconds, loading it takes seconds), so a warm scene switch never reads the mesh; the
price is that the same geometry saved differently is baked once more.

Each entry is a navmesh file of :mod:`navmesh.fileio` (never a pickle) whose ``meta``
member holds the key's parts and :func:`bake_code_version` (a hash of the bake's source).
Entries are written atomically (:func:`navmesh.fileio.atomic_path`: a temporary file
beside the entry, fsynced, then ``os.replace``), so parallel processes, vector-env workers
and Ray workers sharing the directory only ever read whole files; two processes that miss
at once both bake and the last rename wins (the files are identical).  An entry that is
corrupt, truncated, foreign (not this cache's, or another key's), or stale (baked by other
bake code) is reported with a :class:`NavMeshCacheWarning` and rebaked over; a directory
that cannot be written is reported the same way and the bake returned uncached.  Nothing
about the cache raises.
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings
from functools import lru_cache
from pathlib import Path
from typing import Callable

from navmesh import fileio
from navmesh.errors import NavMeshError
from navmesh.navmesh import NavMesh
from navmesh.settings import NavMeshSettings

#: the cache's own layout version (part of every key)
CACHE_FORMAT = 1
ENV_DIR = "ARMP_NAV_CACHE_DIR"
#: values of ``$ARMP_NAV_CACHE_DIR`` that turn the cache off
OFF_VALUES = ("off", "0", "none", "false")
#: the modules whose source decides what a bake returns (their bytes make the bake code version)
BAKE_MODULES = ("bake.py", "heightfield.py", "meshio.py", "settings.py", "_kernels.py")


class NavMeshCacheWarning(UserWarning):
    """A cache entry was unusable (corrupt, foreign, stale) or could not be written; the
    scene was (re)baked."""


@lru_cache(maxsize=1)
def bake_code_version() -> str:
    """SHA-256 (16 hex digits) of the source of :data:`BAKE_MODULES` and the file format
    version: any edit of the bake code makes older entries stale."""
    h = hashlib.sha256(f"navmesh-file-{fileio.FORMAT_VERSION}".encode())
    here = Path(__file__).resolve().parent
    for name in BAKE_MODULES:
        p = here / name
        h.update(name.encode())
        h.update(p.read_bytes() if p.is_file() else b"<missing>")
    return h.hexdigest()[:16]


def source_version(*modules: str) -> str:
    """SHA-256 (16 hex digits) of the source of ``modules`` (file names in this package): the
    code version of something else derived from a mesh and cached (an array entry's key)."""
    h = hashlib.sha256()
    here = Path(__file__).resolve().parent
    for name in modules:
        p = here / name
        h.update(name.encode())
        h.update(p.read_bytes() if p.is_file() else b"<missing>")
    return h.hexdigest()[:16]


def default_cache_dir() -> Path | None:
    """The cache directory the environment names (see the module docstring); None when
    ``$ARMP_NAV_CACHE_DIR`` turns the cache off."""
    env = os.environ.get(ENV_DIR)
    if env is not None and env.strip():
        if env.strip().lower() in OFF_VALUES:
            return None
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg and Path(xdg).is_absolute() else Path.home() / ".cache"
    return base / "armp_nav" / "navmesh"


def resolve_dir(directory: str | Path | bool | None) -> Path | None:
    """``directory`` -> the directory to use, or None for no cache: a path is used as it is,
    False means off, None (or True) the :func:`default_cache_dir`."""
    if directory is False:
        return None
    if directory is None or directory is True:
        return default_cache_dir()
    return Path(directory).expanduser()


def file_digest(path: str | Path) -> str:
    """SHA-256 hex of a mesh file's bytes (read in 1 MiB blocks); a ``.gltf`` adds the bytes
    of every buffer file its JSON references by a relative ``uri``."""
    path = Path(path)
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    if path.suffix.lower() == ".gltf":
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
            uris = [b.get("uri", "") for b in doc.get("buffers", []) if isinstance(b, dict)]
        except (ValueError, UnicodeDecodeError, AttributeError):
            uris = []  # unreadable JSON: the loader will say so; the bytes above still key it
        for uri in uris:
            if isinstance(uri, str) and uri and not uri.startswith("data:"):
                ref = path.parent / uri
                h.update(uri.encode())
                h.update(ref.read_bytes() if ref.is_file() else b"<missing>")
    return h.hexdigest()


def _settings_json(settings: NavMeshSettings) -> str:
    return json.dumps(settings.to_dict(), sort_keys=True)


class NavMeshCache:
    """Baked navmeshes in ``directory`` (see the module docstring).

    ``get`` / ``put`` work on a key from :meth:`key`; :meth:`get_or_bake` is the one call
    most code needs.
    """

    def __init__(self, directory: str | Path) -> None:
        self.directory = Path(directory).expanduser()

    def __repr__(self) -> str:
        return f"NavMeshCache({str(self.directory)!r})"

    @staticmethod
    def key_parts(mesh_digest: str, settings: NavMeshSettings, up_axis: str | None, extra: str = "") -> dict:
        return {"cache_format": CACHE_FORMAT, "mesh_sha256": str(mesh_digest), "settings": _settings_json(settings),
                "up_axis": up_axis, "extra": str(extra)}

    @classmethod
    def key(cls, mesh_digest: str, settings: NavMeshSettings, up_axis: str | None, extra: str = "") -> str:
        """The entry's name: SHA-256 (32 hex digits) of the key parts (not the bake code
        version, so an entry of older bake code is found, reported stale and replaced)."""
        parts = json.dumps(cls.key_parts(mesh_digest, settings, up_axis, extra), sort_keys=True)
        return hashlib.sha256(parts.encode()).hexdigest()[:32]

    def path(self, key: str) -> Path:
        return self.directory / f"{key}.navmesh"

    def _warn(self, path: Path, what: str) -> None:
        warnings.warn(f"navmesh cache entry {str(path)!r} {what}; rebaking the scene", NavMeshCacheWarning,
                      stacklevel=3)

    def get(self, key: str, parts: dict) -> NavMesh | None:
        """The entry for ``key`` (whose :meth:`key_parts` are ``parts``), or None when there is
        none or it is unusable (then with a :class:`NavMeshCacheWarning` saying why)."""
        path = self.path(key)
        if not path.is_file():
            return None
        try:
            meta_s = fileio.read_meta(path)
            if meta_s is None:
                self._warn(path, "is foreign (a navmesh file without this cache's meta member)")
                return None
            try:
                meta = json.loads(meta_s)
            except ValueError:
                meta = None
            if not isinstance(meta, dict) or meta.get("key") != parts:
                self._warn(path, "is foreign (its meta names another key)")
                return None
            if meta.get("bake_code") != bake_code_version():
                self._warn(path, f"is stale (baked by bake code {meta.get('bake_code')!r}, this is "
                                 f"{bake_code_version()!r})")
                return None
            nm = NavMesh.load(path)
        except (NavMeshError, OSError) as exc:
            self._warn(path, f"is unreadable ({type(exc).__name__}: {exc})")
            return None
        if _settings_json(nm.settings) != parts["settings"]:
            self._warn(path, "is foreign (its navmesh was baked with other settings)")
            return None
        return nm

    def put(self, key: str, parts: dict, nm: NavMesh) -> Path | None:
        """Write ``nm`` as the entry for ``key``, atomically; None (with a warning) when the
        directory cannot be written."""
        path = self.path(key)
        meta = json.dumps({"key": parts, "bake_code": bake_code_version()}, sort_keys=True)
        try:
            return fileio.write(path, nm.grid, nm._spans, nm._island, nm.settings, nm.source, meta=meta,
                                compress=False)  # reads without decompressing: a warm scene switch
        except OSError as exc:
            warnings.warn(f"navmesh cache: could not write {str(path)!r} ({type(exc).__name__}: {exc}); "
                          "the bake is used uncached", NavMeshCacheWarning, stacklevel=2)
            return None

    # ------------------------------------------------------------ other derived arrays
    def array_path(self, key: str) -> Path:
        return self.directory / f"{key}.npz"

    def get_arrays(self, key: str, parts: dict, names: tuple[str, ...]) -> dict | None:
        """The arrays ``names`` of the array entry ``key`` (an uncompressed ``.npz`` read with
        ``allow_pickle=False``, whose ``meta`` member must equal ``parts``), or None when there
        is none or it is unusable (then with a :class:`NavMeshCacheWarning`).  The caller
        checks the arrays' shapes and ranges."""
        import numpy as np

        path = self.array_path(key)
        if not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"])) if "meta" in z.files else None
                if meta != parts:
                    self._warn(path, "is foreign (its meta names another key, or none)")
                    return None
                missing = [n for n in names if n not in z.files]
                if missing:
                    self._warn(path, f"is foreign (lacks arrays {missing})")
                    return None
                return {n: z[n] for n in names}
        except Exception as exc:  # zip, zlib, .npy header and JSON errors of a damaged file, whatever their type
            self._warn(path, f"is unreadable ({type(exc).__name__}: {exc})")
            return None

    def put_arrays(self, key: str, parts: dict, arrays: dict) -> Path | None:
        """Write ``arrays`` (name -> ndarray, no object dtypes) as the array entry ``key``,
        atomically; None (with a warning) when the directory cannot be written."""
        import numpy as np

        path = self.array_path(key)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with fileio.atomic_path(path) as tmp, open(tmp, "wb") as fh:
                np.savez(fh, meta=np.array(json.dumps(parts, sort_keys=True)), **arrays)
            return path
        except OSError as exc:
            warnings.warn(f"navmesh cache: could not write {str(path)!r} ({type(exc).__name__}: {exc}); "
                          "the result is used uncached", NavMeshCacheWarning, stacklevel=2)
            return None

    def get_or_bake(self, mesh_digest: str, settings: NavMeshSettings, up_axis: str | None,
                    bake: Callable[[], NavMesh], extra: str = "") -> tuple[NavMesh, bool]:
        """``(navmesh, hit)``: the cached entry, or ``bake()`` written to the cache."""
        parts = self.key_parts(mesh_digest, settings, up_axis, extra)
        key = self.key(mesh_digest, settings, up_axis, extra)
        nm = self.get(key, parts)
        if nm is not None:
            return nm, True
        nm = bake()
        self.put(key, parts, nm)
        return nm, False


def cached_bake(path: str | Path, settings: NavMeshSettings | None = None, up_axis: str | None = None,
                directory: str | Path | bool | None = None) -> tuple[NavMesh, bool]:
    """``(navmesh.bake(path, settings, up_axis), hit)`` through the cache in ``directory``
    (:func:`resolve_dir`; off: always bakes, hit False)."""
    from navmesh.bake import bake

    settings = NavMeshSettings() if settings is None else settings
    d = resolve_dir(directory)
    if d is None:
        return bake(path, settings, up_axis), False
    return NavMeshCache(d).get_or_bake(file_digest(path), settings, up_axis, lambda: bake(path, settings, up_axis),
                                       extra="navmesh.bake")


__all__ = ["CACHE_FORMAT", "ENV_DIR", "NavMeshCache", "NavMeshCacheWarning", "bake_code_version", "cached_bake",
           "default_cache_dir", "file_digest", "resolve_dir", "source_version"]
