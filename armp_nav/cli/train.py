"""``armp-nav train``: fit the ARMP network to a motion library."""

from __future__ import annotations

import argparse
import json
import shlex
import sys

from armp_nav.cli._common import add_progress_flags, progress_enabled


def register(subparsers) -> None:
    p = subparsers.add_parser("train", help="train the ARMP motion planner on a motion library (npz)")
    p.add_argument("--library", required=True, help="motion library .npz (armp-nav build-library)")
    p.add_argument("--out", required=True, help="model file to write (a <out>.ckpt checkpoint, "
                                                "<out stem>.loss.png and <out stem>.json go beside it)")
    p.add_argument("--epochs", type=int, default=30)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    p.add_argument("--batch-size", type=int, default=256)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--dropout", type=float, default=0.1)
    p.add_argument("--no-mirror", action="store_true", help="do not add left/right mirrored pairs")
    p.add_argument("--oversample-flight", type=int, default=1, metavar="N",
                   help="repeat the training pairs within 1 s of a flight phase (jumps) N times")
    p.add_argument("--oversample", action="append", default=[], metavar="KIND=N",
                   help="repeat the training pairs of trajectories of this kind N times (e.g. jump=10); repeatable")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1: a shared box)")
    p.add_argument("--resume", action="store_true", help="continue from <out>.ckpt if it exists")
    add_progress_flags(p)
    p.set_defaults(func=_train)


def _oversample(items: list[str]) -> tuple[tuple[str, int], ...]:
    from armp_nav.errors import InvalidConfigError

    out = []
    for it in items:
        kind, sep, n = it.partition("=")
        if not sep or not kind or not n.isdigit() or int(n) < 1:
            raise InvalidConfigError(f"--oversample takes KIND=N with N an int >= 1 (e.g. jump=10), got {it!r}")
        out.append((kind, int(n)))
    return tuple(out)


def _train(args: argparse.Namespace) -> int:
    import torch

    from armp_nav.motion.train import TrainConfig, TrainingInterrupted, train

    torch.set_num_threads(max(1, args.threads))
    cfg = TrainConfig(epochs=args.epochs, seed=args.seed, device=args.device, batch_size=args.batch_size,
                      lr=args.lr, dropout=args.dropout, mirror=not args.no_mirror,
                      oversample=_oversample(args.oversample), oversample_flight=args.oversample_flight)
    command = "armp-nav " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv else ""
    try:
        m = train(args.library, args.out, cfg, resume=args.resume, progress=progress_enabled(args), command=command)
    except TrainingInterrupted as exc:  # Ctrl-C / SIGTERM: 130 / 143, the checkpoint is the last whole epoch
        print(f"armp-nav train: {exc}", file=sys.stderr)
        return exc.exit_code
    f = m["figures"]
    print(json.dumps({"out": args.out, "epochs": f["epochs"], "best_epoch": f["best_epoch"],
                      "best_val": round(f["best_val"], 5), "final_train": round(f["final_train"], 5),
                      "train_seconds": round(f["train_seconds"], 1), "bytes": m["file_bytes"]}))
    return 0
