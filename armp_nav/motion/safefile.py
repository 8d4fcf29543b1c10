"""Model and checkpoint files that cannot run code when read.

A file is a `safetensors <https://github.com/huggingface/safetensors>`_ container:
named tensors (raw little-endian arrays at offsets a JSON header gives) and the
header's ``__metadata__``, a flat ``{str: str}`` map. ``format`` holds the file's
format name as plain text; every other entry is one JSON document (only dicts,
lists, strings, numbers, booleans and null). Reading parses that header and JSON,
never a pickle, so no file can execute anything on load.

The old files (``torch.save``, a zip of pickles) are recognised by their first
bytes and read only through :func:`read_pickle` with ``trust_pickle=True``: a
pickle can call any function while it is read, so such a file is as trusted as
code you run. Convert it once (:mod:`armp_nav.motion.convert`) and load the result.
"""

from __future__ import annotations

import json
import os
import uuid
import warnings

import numpy as np
import torch

from armp_nav.errors import ModelFileError, PickleFileError

CONVERT_HINT = "armp-nav convert-model {path} NEW.safetensors --trust-pickle"


class PickleLoadWarning(UserWarning):
    """A pickle-based file is being unpickled because the caller passed ``trust_pickle=True``."""


def plain(obj, where: str = "value"):
    """``obj`` as plain JSON types (dict with str keys, list, str, int, float, bool, None):
    tuples become lists, str / int / float subclasses (``torch.__version__``) and numpy
    scalars their builtin value. :class:`ModelFileError` naming ``where`` for anything else."""
    if obj is None or isinstance(obj, bool):
        return obj
    if isinstance(obj, np.generic) and obj.shape == ():
        return plain(obj.item(), where)
    if isinstance(obj, str):
        return str(obj)
    if isinstance(obj, int):
        return int(obj)
    if isinstance(obj, float):
        return float(obj)
    if isinstance(obj, dict):
        out = {}
        for k, v in obj.items():
            if not isinstance(k, str):
                raise ModelFileError(f"{where}: key {k!r} is a {type(k).__name__}; file metadata keys must be strings")
            out[str(k)] = plain(v, f"{where}[{k!r}]")
        return out
    if isinstance(obj, (list, tuple)):
        return [plain(v, f"{where}[{i}]") for i, v in enumerate(obj)]
    raise ModelFileError(f"{where} is a {type(obj).__name__}; file metadata holds only plain JSON values "
                         "(dict, list, str, int, float, bool, None)")


def is_pickle(path: str) -> bool:
    """True when ``path`` starts like a ``torch.save`` file (a zip, or a bare pickle of
    protocol 2-5) and not like a safetensors file (an 8-byte header length, then ``{``)."""
    with open(path, "rb") as f:
        head = f.read(9)
    size = os.path.getsize(path)
    if len(head) == 9 and head[8:9] == b"{" and 8 + int.from_bytes(head[:8], "little") <= size:
        return False
    return head[:4] == b"PK\x03\x04" or (head[:1] == b"\x80" and head[1:2] in (b"\x02", b"\x03", b"\x04", b"\x05"))


def _canonical(blob: bytes) -> bytes:
    """``blob`` (a safetensors file) with its JSON header written in sorted key order and
    padded to 8 bytes, so that equal contents give equal files (the library orders its
    metadata map at random)."""
    n = int.from_bytes(blob[:8], "little")
    header = json.loads(blob[8:8 + n])
    text = json.dumps(header, sort_keys=True, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 8)
    return len(text).to_bytes(8, "little") + text + blob[8 + n:]


def write(path: str, fmt: str, tensors: dict[str, torch.Tensor], meta: dict) -> None:
    """Write ``tensors`` and the JSON ``meta`` entries under format name ``fmt``,
    atomically (a temporary file beside ``path``, flushed, then ``os.replace``);
    the same contents always give the same bytes."""
    from safetensors.torch import save

    header = {"format": str(fmt)}
    for key, value in meta.items():
        header[key] = json.dumps(plain(value, f"{path!r}: {key}"), sort_keys=True, separators=(",", ":"))
    data = {k: v.detach().cpu().contiguous().clone() for k, v in tensors.items()}
    blob = _canonical(save(data, metadata=header))
    tmp = f"{path}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp"  # beside it: os.replace stays on one file system
    try:
        with open(tmp, "wb") as f:
            f.write(blob)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def check_exists(path: str, what: str) -> None:
    if not isinstance(path, (str, os.PathLike)):
        raise ModelFileError(f"{what} path must be a str or os.PathLike, got {type(path).__name__}")
    if not os.path.exists(path):
        raise ModelFileError(f"{what} file {str(path)!r} does not exist")
    if not os.path.isfile(path):
        raise ModelFileError(f"{what} file {str(path)!r} is not a regular file")


def read(path: str, what: str, formats: tuple[str, ...]) -> tuple[str, dict[str, torch.Tensor], dict]:
    """(format, tensors, meta) of a file :func:`write` made. ``formats``: the accepted
    format names. Raises :class:`PickleFileError` for an old pickle-based file and
    :class:`ModelFileError` for anything else that is not such a file."""
    from safetensors import safe_open

    check_exists(path, what)
    path = str(path)
    if is_pickle(path):
        raise PickleFileError(
            f"{path!r} is an old pickle-based {what} file (torch.save). Unpickling can run any code the file "
            f"carries, so it is not read by default; convert it once, if you trust where it came from: "
            f"{CONVERT_HINT.format(path=path)} (or armp_nav.motion.convert.convert_file(OLD, NEW, trust_pickle=True))")
    try:
        with safe_open(path, framework="pt", device="cpu") as f:
            header = f.metadata() or {}
            tensors = {k: f.get_tensor(k) for k in f.keys()}
    except Exception as exc:  # the safetensors parser reports every malformed header as one error kind
        raise ModelFileError(f"{path!r} is not a readable ARMP {what} file (safetensors): {exc}") from exc
    fmt = header.get("format")
    if fmt not in formats:
        raise ModelFileError(f"{path!r} is not an ARMP {what} (format {fmt!r}, expected one of {list(formats)})")
    meta = {}
    for key, text in header.items():
        if key == "format":
            continue
        try:
            meta[key] = json.loads(text)
        except (ValueError, RecursionError) as exc:
            raise ModelFileError(f"{path!r}: metadata entry {key!r} is not valid JSON: {exc}") from None
    return fmt, tensors, meta


def read_pickle(path: str, what: str, trust_pickle: bool):
    """The object an old ``torch.save`` file holds, unpickled only when ``trust_pickle``
    is True (with a :class:`PickleLoadWarning`); :class:`PickleFileError` otherwise."""
    check_exists(path, what)
    path = str(path)
    if trust_pickle is not True:
        raise PickleFileError(
            f"{path!r} is an old pickle-based {what} file (torch.save); unpickling can run any code the file "
            f"carries, so it is read only with trust_pickle=True (got {trust_pickle!r}). Better, convert it once: "
            f"{CONVERT_HINT.format(path=path)}")
    warnings.warn(f"unpickling {path!r} because trust_pickle=True: a pickle can run arbitrary code while it is "
                  f"read; do this only for files you trust, and convert them ({CONVERT_HINT.format(path=path)})",
                  PickleLoadWarning, stacklevel=3)
    try:
        return torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:  # torch raises many kinds on a foreign file
        raise ModelFileError(f"{path!r} is not a readable ARMP {what} (pickle): {exc}") from exc


def check_finite(tensors: dict[str, torch.Tensor], path: str) -> None:
    """ModelFileError naming ``path`` and the tensor when a floating tensor holds NaN / inf."""
    for k, v in tensors.items():
        if v.is_floating_point() and not bool(torch.isfinite(v).all()):
            raise ModelFileError(f"{path!r}: tensor {k!r} holds {int((~torch.isfinite(v)).sum())} NaN / inf "
                                 "value(s); the file is corrupt")


__all__ = ["PickleLoadWarning", "plain", "is_pickle", "write", "read", "read_pickle", "check_exists",
           "check_finite", "CONVERT_HINT"]
