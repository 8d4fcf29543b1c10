"""``armp-nav convert-model``: rewrite an old pickle-based model or checkpoint in the safe format."""

from __future__ import annotations

import argparse
import json
import shlex


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "convert-model", help="convert an old .pt model or .ckpt checkpoint (pickle) to safetensors + JSON",
        description="Unpickle OLD (a torch.save model or checkpoint of an earlier armp_nav), check it, and write "
                    "NEW in the safe format (safetensors tensors + JSON metadata, read without running code). "
                    "Unpickling runs whatever code OLD carries, so this needs --trust-pickle: convert only "
                    "files you trust.")
    p.add_argument("old", help="the old pickle-based file (.pt / .ckpt)")
    p.add_argument("new", help="the file to write (e.g. model.safetensors, or OUT.ckpt for a checkpoint)")
    p.add_argument("--trust-pickle", action="store_true",
                   help="unpickle OLD (it can run code: only for files from a source you trust)")
    p.set_defaults(func=_convert)


def _convert(args: argparse.Namespace) -> int:
    from armp_nav.motion.convert import convert_file

    command = f"armp-nav convert-model {shlex.quote(args.old)} {shlex.quote(args.new)} --trust-pickle"
    info = convert_file(args.old, args.new, trust_pickle=args.trust_pickle, command=command)
    print(json.dumps({"old": args.old, "new": args.new} | info))
    return 0
