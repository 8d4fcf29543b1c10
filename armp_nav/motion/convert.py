"""Convert an old pickle-based model or checkpoint to the safe format.

``convert_file(old, new, trust_pickle=True)`` (CLI: ``armp-nav convert-model OLD NEW
--trust-pickle``) unpickles ``old`` — a ``torch.save`` file of format ``armp-model-v1``
or ``armp-checkpoint-v1`` — checks every part as a load does, and writes ``new`` as
:data:`~armp_nav.motion.model.MODEL_FORMAT` / :data:`~armp_nav.motion.train.CHECKPOINT_FORMAT`
(safetensors + JSON). The tensors are copied unchanged (bit for bit; the new file is
read back and compared), and a model's manifest gains ``converted``: the source file's
name and sha256 and the command that converted it. Unpickling runs whatever code the
old file carries: convert only files you trust, once, and ship the result.
"""

from __future__ import annotations

import os

import torch

from armp_nav.errors import ModelFileError
from armp_nav.motion import safefile
from armp_nav.motion.model import LEGACY_MODEL_FORMAT, MODEL_FORMAT, build_model, load_model, save_model
from armp_nav.motion.train import (
    CHECKPOINT_FORMAT, LEGACY_CHECKPOINT_FORMAT, _load_checkpoint, file_sha256, write_checkpoint,
)


def convert_file(old: str, new: str, *, trust_pickle: bool = False, command: str = "") -> dict:
    """Rewrite ``old`` (pickle) as ``new`` (safe format); returns ``{"format", "from_sha256",
    "sha256", "tensors"}``. ``trust_pickle`` must be True (unpickling runs code); ``command``
    is recorded in a model's manifest (``converted.command``)."""
    safefile.check_exists(old, "model")
    old, new = str(old), str(new)
    if os.path.abspath(old) == os.path.abspath(new):
        raise ModelFileError(f"convert-model writes a new file; OLD and NEW are both {old!r}")
    if not safefile.is_pickle(old):
        raise ModelFileError(f"{old!r} is not an old pickle-based (torch.save) file; nothing to convert")
    payload = safefile.read_pickle(old, "model", trust_pickle)
    fmt = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
    src_sha = file_sha256(old)
    if fmt == LEGACY_MODEL_FORMAT:
        model, manifest = build_model(old, payload.get("config"), payload.get("layout"), payload.get("state_dict"),
                                      payload.get("manifest"))
        manifest = safefile.plain(manifest, f"{old!r}: manifest")
        manifest["converted"] = {"from": os.path.basename(old), "from_format": LEGACY_MODEL_FORMAT,
                                 "from_sha256": src_sha, "command": command or
                                 f"armp-nav convert-model {os.path.basename(old)} {os.path.basename(new)} "
                                 "--trust-pickle"}
        save_model(new, model, manifest)
        back, _ = load_model(new)
        source = payload["state_dict"]
        written = back.state_dict()
        out_fmt = MODEL_FORMAT
    elif fmt == LEGACY_CHECKPOINT_FORMAT:
        source = payload.get("model")
        build_model(old, payload.get("config"), payload.get("layout"), source)  # checks the weights
        if payload.get("best_state") is not None:
            build_model(old, payload.get("config"), payload.get("layout"), payload["best_state"])
        try:
            progress = {k: payload[k] for k in ("epoch", "history", "best_val", "best_epoch", "library_sha256",
                                                "train_config", "commands")}
            write_checkpoint(new, config=payload["config"], model_state=source, optimizer_state=payload["optimizer"],
                             scheduler_state=payload["scheduler"], torch_rng=payload["torch_rng"],
                             progress=progress, best_state=payload.get("best_state"))
        except (KeyError, TypeError, AttributeError) as exc:
            raise ModelFileError(f"{old!r} is an incomplete {LEGACY_CHECKPOINT_FORMAT} checkpoint: {exc!r}") from None
        written = _load_checkpoint(new)["model"]
        out_fmt = CHECKPOINT_FORMAT
    else:
        raise ModelFileError(f"{old!r} is not an ARMP model or checkpoint (format {fmt!r}, expected "
                             f"{LEGACY_MODEL_FORMAT!r} or {LEGACY_CHECKPOINT_FORMAT!r})")
    for k, v in source.items():
        w = written[k]
        if v.dtype != w.dtype or v.shape != w.shape or not torch.equal(v.cpu(), w):
            raise ModelFileError(f"converting {old!r}: tensor {k!r} did not survive bit for bit")  # pragma: no cover
    return {"format": out_fmt, "from_sha256": src_sha, "sha256": file_sha256(new), "tensors": len(source)}


__all__ = ["convert_file"]
