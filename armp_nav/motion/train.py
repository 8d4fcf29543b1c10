"""Supervised training of the ARMP network on a motion library.

``train(library, out, TrainConfig(...))`` builds the (mirrored) dataset, holds out
whole trajectories for validation, fits per-block normalisation on the training
part, and trains with AdamW + cosine warm restarts (MANN's AdamWR). After every
epoch it writes a resumable checkpoint ``<out>.ckpt`` (model, optimizer, scheduler,
history, the torch RNG; shuffling is seeded by (seed, epoch)) and the loss curve
``<out>.loss.png``; the model file ``out`` holds the best-validation weights with
a manifest of how they were made. Every file is written atomically (a temporary
file, then ``os.replace``), and both the model and the checkpoint are safetensors
files with JSON metadata (:mod:`armp_nav.motion.safefile`): reading one runs no code.

SIGINT (Ctrl-C) and SIGTERM stop training at once with :class:`TrainingInterrupted`
(``exit_code`` 130 / 143; a signal that arrives while a file is being written is
held until the write is done), so the checkpoint on disk is always the last complete
epoch, and ``resume=True`` continues from it to the same weights, bit for bit, as a
run that was never interrupted (on the same device and thread count).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import platform
import signal
import threading
import time
from dataclasses import asdict, dataclass

import numpy as np
import torch

from armp_nav.errors import InvalidConfigError, ModelFileError, TrainingInterrupted
from armp_nav.interrupts import signal_name
from armp_nav.motion import safefile
from armp_nav.motion.dataset import build_dataset, split_by_trajectory
from armp_nav.motion.features import GATING_INDEX, INPUT, OUTPUT
from armp_nav.motion.model import (
    CHECKPOINT_FORMAT, MANN, ModelConfig, check_layout, check_state, config_from_record, layout_record, save_model,
)

LEGACY_CHECKPOINT_FORMAT = "armp-checkpoint-v1"
"""The old ``torch.save`` pickle checkpoint (convert with ``armp-nav convert-model``)."""


@dataclass(frozen=True)
class TrainConfig:
    """Training settings (defaults in one place)."""

    epochs: int = 30
    batch_size: int = 256
    lr: float = 1e-3
    weight_decay: float = 1e-4
    restart_epochs: int = 10  # first cosine period; then doubled (AdamWR)
    dropout: float = 0.1
    val_fraction: float = 0.1
    mirror: bool = True
    seed: int = 0
    device: str = "cpu"
    hidden: tuple[int, ...] = (512, 512)
    n_experts: int = 4
    oversample: tuple[tuple[str, int], ...] = ()  # ((kind, factor), ...): training pairs of that kind repeated
    oversample_flight: int = 1  # training pairs within 1 s of a flight phase (no foot in contact) repeated


    def __post_init__(self) -> None:
        def need(ok: bool, name: str, what: str) -> None:
            if not ok:
                raise InvalidConfigError(f"TrainConfig.{name} must be {what}, got {getattr(self, name)!r}")

        need(isinstance(self.epochs, int) and self.epochs >= 1, "epochs", "an int >= 1")
        need(isinstance(self.batch_size, int) and self.batch_size >= 1, "batch_size", "an int >= 1")
        need(self.lr > 0, "lr", "> 0")
        need(self.weight_decay >= 0, "weight_decay", ">= 0")
        need(isinstance(self.restart_epochs, int) and self.restart_epochs >= 1, "restart_epochs", "an int >= 1")
        need(0 <= self.dropout < 1, "dropout", "in [0, 1)")
        need(0 < self.val_fraction < 1, "val_fraction", "in (0, 1)")
        need(isinstance(self.seed, int) and self.seed >= 0, "seed", "an int >= 0")
        need(self.device in ("cpu", "cuda"), "device", "'cpu' or 'cuda'")
        need(all(isinstance(k, str) and isinstance(f, int) and f >= 1 for k, f in self.oversample)
             and len({k for k, _ in self.oversample}) == len(self.oversample),
             "oversample", "distinct (kind, int factor >= 1) pairs")
        need(isinstance(self.oversample_flight, int) and self.oversample_flight >= 1, "oversample_flight", "an int >= 1")


FLIGHT_WINDOW = 30  # frames (1 s) either side of a flight frame that ``oversample_flight`` repeats


def _near_flight(contacts: np.ndarray, traj_id: np.ndarray, window: int) -> np.ndarray:
    """(N,) bool: library rows within ``window`` frames of a row with no foot in contact,
    in the same trajectory."""
    flight = ~(np.asarray(contacts) > 0.5).any(1)
    near = np.zeros(len(flight), dtype=bool)
    for r in np.nonzero(flight)[0]:
        lo, hi = max(r - window, 0), min(r + window + 1, len(flight))
        near[lo:hi] |= traj_id[lo:hi] == traj_id[r]
    return near


def file_sha256(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def block_normalization(arr: np.ndarray, layout) -> tuple[np.ndarray, np.ndarray]:
    """Per-column mean and per-block pooled std (a block with no spread gets std 1),
    as PFNN/MANN do, so rarely-varying columns are not blown up."""
    mean = arr.mean(0)
    std = np.ones(arr.shape[1])
    for b in layout.blocks:
        s = layout.slices[b.name]
        pooled = float(np.sqrt(np.mean((arr[:, s] - mean[s]) ** 2)))
        std[s] = pooled if pooled > 1e-6 else 1.0
    return mean, std


def _resolve_device(name: str) -> torch.device:
    if name == "cuda" and not torch.cuda.is_available():
        raise InvalidConfigError("--device cuda was asked for but torch sees no CUDA device; use --device cpu")
    return torch.device(name)


def plot_losses(history: list[dict], png: str, title: str = "") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ep = [h["epoch"] for h in history]
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.semilogy(ep, [h["train"] for h in history], "o-", label="train")
    ax.semilogy(ep, [h["val"] for h in history], "s-", label="validation (held-out trajectories)")
    ax.set_xlabel("epoch")
    ax.set_ylabel("MSE (normalised outputs)")
    ax.set_title(title or "ARMP training")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    tmp = f"{png}.{os.getpid()}.tmp"
    fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    os.replace(tmp, png)


class _Interrupts:
    """SIGINT / SIGTERM handlers for one training run (installed only in the main thread,
    restored after): a signal raises :class:`TrainingInterrupted` at once, or, while a
    file is being written (:meth:`writing`), as soon as the write is complete."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.pending: int | None = None
        self.depth = 0
        self.epochs_done = 0
        self._old: dict = {}

    def __enter__(self) -> "_Interrupts":
        if threading.current_thread() is threading.main_thread():
            for s in self.SIGNALS:
                self._old[s] = signal.signal(s, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)

    def _handle(self, signum, frame) -> None:
        if self.depth:
            self.pending = signum
            return
        raise TrainingInterrupted(signum)

    @contextlib.contextmanager
    def writing(self):
        self.depth += 1
        try:
            yield
        finally:
            self.depth -= 1
            if self.depth == 0 and self.pending is not None:
                signum, self.pending = self.pending, None
                raise TrainingInterrupted(signum)


def train(library_path: str, out: str, cfg: TrainConfig, resume: bool = False, progress: bool = True,
          command: str = "") -> dict:
    """Train and write ``out`` (best-validation model + manifest). Returns the manifest.

    Raises :class:`TrainingInterrupted` on SIGINT / SIGTERM (the checkpoint ``<out>.ckpt``
    then holds the last complete epoch; ``resume=True`` continues it exactly)."""
    with _Interrupts() as stop:
        try:
            return _train(library_path, out, cfg, resume, progress, command, stop)
        except TrainingInterrupted as exc:
            name = signal_name(exc.signum)
            ck = out + ".ckpt"
            where = (f"the checkpoint {ck!r} holds the {stop.epochs_done} complete epoch(s); continue with "
                     "--resume (resume=True)" if stop.epochs_done else "no epoch was complete, no checkpoint written")
            raise TrainingInterrupted(exc.signum, f"training stopped by {name}: {where}") from None


def _train(library_path: str, out: str, cfg: TrainConfig, resume: bool, progress: bool, command: str,
           stop: _Interrupts) -> dict:
    from tqdm import tqdm

    from armp_nav.trajopt.library_file import load_library

    t_start = time.perf_counter()
    device = _resolve_device(cfg.device)
    lib = load_library(library_path)
    lib_sha = file_sha256(library_path)
    ds = build_dataset(lib, mirror=cfg.mirror)
    rng = np.random.default_rng(cfg.seed)
    val_mask = split_by_trajectory(ds.traj, ds.frame, cfg.val_fraction, rng)
    tr, va = ds.subset(~val_mask), ds.subset(val_mask)
    if cfg.oversample or cfg.oversample_flight > 1:  # rare motions seen more often; validation as the library is
        kinds = np.array([m["kind"] for m in lib.meta])
        known = sorted(set(kinds.tolist()))
        rep = np.ones(len(tr), dtype=np.int64)
        for kind, factor in cfg.oversample:
            if kind not in known:
                raise InvalidConfigError(f"TrainConfig.oversample names kind {kind!r}; the library holds {known}")
            rep[kinds[tr.traj] == kind] = factor
        if cfg.oversample_flight > 1:
            near = _near_flight(np.asarray(lib.arrays["contacts"]), np.asarray(lib.arrays["traj_id"]), FLIGHT_WINDOW)
            rep = np.where(near[tr.frame], np.maximum(rep, cfg.oversample_flight), rep)
        tr = tr.subset(np.repeat(np.arange(len(tr)), rep))
    x_mean, x_std = block_normalization(tr.X, INPUT)
    y_mean, y_std = block_normalization(tr.Y, OUTPUT)

    torch.manual_seed(cfg.seed)
    mcfg = ModelConfig(n_in=INPUT.size, n_out=OUTPUT.size, n_gating_in=len(GATING_INDEX),
                       n_experts=cfg.n_experts, hidden=tuple(cfg.hidden), dropout=cfg.dropout)
    model = MANN(mcfg, GATING_INDEX)
    model.set_normalization(x_mean, x_std, y_mean, y_std)
    model.to(device)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.CosineAnnealingWarmRestarts(opt, T_0=cfg.restart_epochs, T_mult=2)

    def norm(a, m, s):
        return torch.as_tensor((a - m) / s, dtype=torch.float32, device=device)

    Xt, Yt = norm(tr.X, x_mean, x_std), norm(tr.Y, y_mean, y_std)
    Xv, Yv = norm(va.X, x_mean, x_std), norm(va.Y, y_mean, y_std)

    ckpt_path = out + ".ckpt"
    history: list[dict] = []
    best = {"val": float("inf"), "epoch": -1, "state": None}
    start_epoch = 0
    commands: list[str] = []
    if resume and os.path.exists(ckpt_path):
        ck = _load_checkpoint(ckpt_path, mcfg)
        if ck["library_sha256"] != lib_sha:
            raise ModelFileError(f"checkpoint {ckpt_path!r} was trained on another library "
                                 f"(sha256 {ck['library_sha256'][:12]}, this one {lib_sha[:12]}); "
                                 "train from scratch without --resume")
        if ck["train_config"] != _cfg_dict(cfg, ignore=("epochs", "device")):
            raise ModelFileError(f"checkpoint {ckpt_path!r} used settings {ck['train_config']}; "
                                 f"now {_cfg_dict(cfg, ignore=('epochs', 'device'))}: they must match to resume")
        model.load_state_dict(ck["model"])
        opt.load_state_dict(_check_optimizer(ck["optimizer"], opt, model, ckpt_path))
        sched.load_state_dict(_check_plain_state(ck["scheduler"], sched.state_dict(), ckpt_path, "scheduler"))
        history, start_epoch = ck["history"], ck["epoch"] + 1
        commands = list(ck.get("commands", []))
        torch.set_rng_state(ck["torch_rng"])  # dropout masks continue as in an uninterrupted run
        best = {"val": ck["best_val"], "epoch": ck["best_epoch"], "state": ck["best_state"]}

    n = Xt.shape[0]
    steps = (n + cfg.batch_size - 1) // cfg.batch_size
    png = os.path.splitext(out)[0] + ".loss.png"
    commands.append(command)
    bar = tqdm(total=max(cfg.epochs - start_epoch, 0) * steps, disable=not progress, unit="batch",
               desc="train", dynamic_ncols=True)
    train_time = sum(h.get("seconds", 0.0) for h in history)
    for epoch in range(start_epoch, cfg.epochs):
        t0 = time.perf_counter()
        model.train()
        g = torch.Generator().manual_seed(cfg.seed * 100003 + epoch)
        perm = torch.randperm(n, generator=g).to(device)
        tot = 0.0
        for k in range(steps):
            idx = perm[k * cfg.batch_size:(k + 1) * cfg.batch_size]
            loss = torch.mean((model.forward_normalized(Xt[idx]) - Yt[idx]) ** 2)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step(epoch + (k + 1) / steps)
            tot += float(loss.detach()) * len(idx)
            bar.update(1)
            if k % 20 == 0:
                bar.set_postfix(epoch=epoch + 1, train=f"{float(loss.detach()):.4f}",
                                val=f"{history[-1]['val']:.4f}" if history else "-")
        train_loss = tot / n
        val_loss, _ = evaluate(model, Xv, Yv)
        dt = time.perf_counter() - t0
        train_time += dt
        history.append({"epoch": epoch + 1, "train": train_loss, "val": val_loss, "seconds": dt,
                        "lr": opt.param_groups[0]["lr"]})
        bar.set_postfix(epoch=epoch + 1, train=f"{train_loss:.4f}", val=f"{val_loss:.4f}")
        if val_loss < best["val"]:
            best = {"val": val_loss, "epoch": epoch + 1,
                    "state": {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}}
        with stop.writing():
            _save_checkpoint(ckpt_path, model, opt, sched, epoch, history, best, lib_sha, cfg, commands)
            stop.epochs_done = epoch + 1
            plot_losses(history, png, f"ARMP: {os.path.basename(library_path)}, {len(tr)} train / {len(va)} val pairs")
    bar.close()

    if best["state"] is not None:
        model.load_state_dict(best["state"])
    model.eval()
    _, per_block = evaluate(model, Xv, Yv)
    manifest = {
        "command": command,
        "commands": commands,  # every invocation that contributed epochs (resumes included)
        "code_commit": _git_commit(),
        "library": {"path": os.path.abspath(library_path), "sha256": lib_sha, "n_traj": len(lib.meta),
                    "n_frames": int(len(lib.arrays["traj_id"])),
                    "motion_s": float(len(lib.arrays["traj_id"]) / lib.fps),
                    "kinds": sorted({m["kind"] for m in lib.meta}),
                    "gaits": sorted({g for m in lib.meta for g in m["gaits"]}),
                    "build": {k: lib.build.get(k) for k in ("n_traj", "motion_s", "solves", "failed", "wall_s")},
                    "build_config": lib.build.get("library", {}),
                    "rebuild": "armp-nav build-library --out {} --minutes {} --seed {} --workers 1".format(
                        os.path.basename(library_path), lib.build.get("library", {}).get("minutes"),
                        lib.build.get("library", {}).get("seed"))},
        "train_config": asdict(cfg),
        "model_config": mcfg.to_dict(),
        "parameters": model.num_parameters(),
        "layout": layout_record(),
        "dataset": {"pairs": len(ds), "train_pairs": len(tr), "val_pairs": len(va),
                    "val_trajectories": sorted(int(t) for t in np.unique(va.traj)), "mirrored": cfg.mirror,
                    "mirrored_pairs": int(ds.mirrored.sum()),
                    "library_mirrored": bool(any(m.get("mirrored") for m in lib.meta))},
        "figures": {"epochs": len(history), "best_epoch": best["epoch"], "best_val": best["val"],
                    "final_train": history[-1]["train"] if history else None,
                    "final_val": history[-1]["val"] if history else None,
                    "val_per_block": per_block, "train_seconds": train_time,
                    "wall_seconds_this_run": time.perf_counter() - t_start},
        "environment": {"torch": str(torch.__version__), "threads": torch.get_num_threads(), "device": str(device),
                        "python": platform.python_version(), "machine": platform.machine()},
        "history": history,
    }
    from armp_nav.motion.jump import jump_template

    tpl = jump_template(lib)
    if tpl is not None:
        manifest["jump"] = tpl.to_dict()  # the planner's jump target (armp_nav.motion.jump)
    with stop.writing():
        save_model(out, model.cpu(), manifest)
        manifest["file_bytes"] = os.path.getsize(out)
        side = os.path.splitext(out)[0] + ".json"
        with open(side + ".tmp", "w") as f:
            json.dump(manifest, f, indent=1)
        os.replace(side + ".tmp", side)
    return manifest


@torch.no_grad()
def evaluate(model: MANN, Xn: torch.Tensor, Yn: torch.Tensor, batch: int = 4096) -> tuple[float, dict]:
    """Normalised MSE overall and per output block (eval mode, restored after)."""
    was = model.training
    model.eval()
    se = torch.zeros(Yn.shape[1], device=Yn.device)
    for k in range(0, Xn.shape[0], batch):
        se += ((model.forward_normalized(Xn[k:k + batch]) - Yn[k:k + batch]) ** 2).sum(0)
    model.train(was)
    mse = (se / max(Xn.shape[0], 1)).cpu().numpy()
    per = {b.name: float(mse[OUTPUT.slices[b.name]].mean()) for b in OUTPUT.blocks}
    return float(mse.mean()), per


def _git_commit() -> str | None:
    """The repository commit of this code, if it runs from a git checkout."""
    import subprocess

    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=os.path.dirname(__file__), capture_output=True,
                             text=True, timeout=5)
        return out.stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def _cfg_dict(cfg: TrainConfig, ignore=()) -> dict:
    """The settings a resume must match, as plain JSON values (what a checkpoint stores)."""
    d = json.loads(json.dumps(safefile.plain(asdict(cfg), "TrainConfig")))
    return {k: v for k, v in d.items() if k not in ignore}


def _save_checkpoint(path, model, opt, sched, epoch, history, best, lib_sha, cfg, commands) -> None:
    write_checkpoint(path, config=model.cfg.to_dict(), model_state=model.state_dict(),
                     optimizer_state=opt.state_dict(), scheduler_state=sched.state_dict(),
                     torch_rng=torch.get_rng_state(), best_state=best["state"],
                     progress={"epoch": epoch, "history": history, "best_val": best["val"],
                               "best_epoch": best["epoch"], "library_sha256": lib_sha,
                               "train_config": _cfg_dict(cfg, ignore=("epochs", "device")), "commands": commands})


def write_checkpoint(path: str, *, config: dict, model_state: dict, optimizer_state: dict, scheduler_state: dict,
                     torch_rng: torch.Tensor, progress: dict, best_state: dict | None = None) -> None:
    """A :data:`CHECKPOINT_FORMAT` file from plain parts (``progress``: epoch, history,
    best_val, best_epoch, library_sha256, train_config, commands), written atomically."""
    tensors = {f"model/{k}": v for k, v in model_state.items()}
    if best_state is not None:
        tensors.update({f"best/{k}": v for k, v in best_state.items()})
    opt_state = {}
    for idx, entries in optimizer_state["state"].items():
        rec = {}
        for name, v in entries.items():
            if isinstance(v, torch.Tensor):
                tensors[f"optimizer/{int(idx)}/{name}"] = v
                rec[name] = {"tensor": True}
            else:
                rec[name] = {"value": v}
        opt_state[str(int(idx))] = rec
    tensors["torch_rng"] = torch_rng
    safefile.write(path, CHECKPOINT_FORMAT, tensors, {
        "config": config, "layout": layout_record(),
        "optimizer": {"param_groups": optimizer_state["param_groups"], "state": opt_state},
        "scheduler": scheduler_state, "progress": dict(progress, has_best=best_state is not None)})


def _load_checkpoint(path: str, expect: ModelConfig | None = None) -> dict:
    """A checkpoint's parts, every one checked (tensor names, shapes, finite values, the
    types of the plain entries); :class:`ModelFileError` naming the file. ``expect``:
    the network config the resuming run builds (it must match)."""
    from armp_nav.errors import FeatureLayoutError

    fmt, tensors, meta = safefile.read(path, "training checkpoint", (CHECKPOINT_FORMAT,))
    safefile.check_finite(tensors, path)
    lay = check_layout(meta.get("layout"), path)
    if lay is not INPUT:
        raise FeatureLayoutError(f"checkpoint {path!r} was saved with input layout {lay.name}; "
                                 f"training resumes only in this code's {INPUT.describe()}")
    cfg = config_from_record(meta.get("config"), path)
    if expect is not None and cfg != expect:
        raise ModelFileError(f"checkpoint {path!r} holds a network {cfg.to_dict()}; this run builds "
                             f"{expect.to_dict()}: they must match to resume")
    prog = meta.get("progress")
    kinds = {"epoch": int, "history": list, "best_val": (int, float), "best_epoch": int, "library_sha256": str,
             "train_config": dict, "commands": list, "has_best": bool}
    if not isinstance(prog, dict) or any(not isinstance(prog.get(k), t) for k, t in kinds.items()):
        raise ModelFileError(f"checkpoint {path!r}: its progress record is missing or mistyped "
                             f"(expected {sorted(kinds)})")
    if prog["epoch"] < 0 or not all(isinstance(h, dict) for h in prog["history"]):
        raise ModelFileError(f"checkpoint {path!r}: bad epoch {prog['epoch']!r} or history")

    def part(prefix):
        return {k[len(prefix):]: v for k, v in tensors.items() if k.startswith(prefix)}

    ck = dict(prog, config=cfg, model=check_state(part("model/"), cfg, path, "model tensor"),
              best_state=check_state(part("best/"), cfg, path, "best-model tensor") if prog["has_best"] else None)
    opt = meta.get("optimizer")
    if not isinstance(opt, dict) or not isinstance(opt.get("param_groups"), list) or not isinstance(
            opt.get("state"), dict):
        raise ModelFileError(f"checkpoint {path!r}: its optimizer record is missing or mistyped")
    state = {}
    for idx, rec in opt["state"].items():
        if not idx.isdigit() or not isinstance(rec, dict):
            raise ModelFileError(f"checkpoint {path!r}: bad optimizer state entry {idx!r}")
        entry = {}
        for name, v in rec.items():
            if isinstance(v, dict) and v.get("tensor") is True:
                key = f"optimizer/{idx}/{name}"
                if key not in tensors:
                    raise ModelFileError(f"checkpoint {path!r}: optimizer tensor {key!r} is missing")
                entry[name] = tensors[key]
            elif isinstance(v, dict) and "value" in v:
                entry[name] = v["value"]
            else:
                raise ModelFileError(f"checkpoint {path!r}: bad optimizer state {idx}/{name}")
        state[int(idx)] = entry
    ck["optimizer"] = {"state": state, "param_groups": opt["param_groups"]}
    ck["scheduler"] = meta.get("scheduler")
    rng = tensors.get("torch_rng")
    fresh = torch.get_rng_state()
    if rng is None or rng.dtype != fresh.dtype or rng.shape != fresh.shape:
        raise ModelFileError(f"checkpoint {path!r}: 'torch_rng' is missing or not a {tuple(fresh.shape)} "
                             f"{fresh.dtype} tensor")
    ck["torch_rng"] = rng
    return ck


def _same_kind(fresh, stored) -> bool:
    """``stored`` (from JSON) has the kind of value ``fresh`` (a live state entry) has."""
    if fresh is None or isinstance(fresh, bool):
        return type(stored) is type(fresh)
    if isinstance(fresh, (int, float)):
        return isinstance(stored, (int, float)) and not isinstance(stored, bool)
    if isinstance(fresh, (list, tuple)):
        return isinstance(stored, list) and len(stored) == len(fresh) and all(
            _same_kind(a, b) for a, b in zip(fresh, stored))
    return isinstance(stored, type(fresh))


def _check_plain_state(stored, fresh: dict, path: str, what: str) -> dict:
    """``stored`` with the keys and value kinds of ``fresh`` (tuples restored); ModelFileError otherwise."""
    if not isinstance(stored, dict) or set(stored) != set(fresh):
        got = sorted(stored) if isinstance(stored, dict) else type(stored).__name__
        raise ModelFileError(f"checkpoint {path!r}: {what} state has entries {got}, expected {sorted(fresh)}")
    for k, v in fresh.items():
        if not _same_kind(v, stored[k]):
            raise ModelFileError(f"checkpoint {path!r}: {what} entry {k!r} is {stored[k]!r:.80}, expected a value "
                                 f"like {v!r:.80}")
    return {k: tuple(stored[k]) if isinstance(v, tuple) else stored[k] for k, v in fresh.items()}


def _check_optimizer(stored: dict, opt, model: MANN, path: str) -> dict:
    """The optimizer state dict of a checkpoint, checked against this run's optimizer:
    the same groups and settings, per-parameter tensors of the parameter's shape, finite."""
    fresh = opt.state_dict()
    groups = stored["param_groups"]
    if len(groups) != len(fresh["param_groups"]):
        raise ModelFileError(f"checkpoint {path!r}: {len(groups)} optimizer groups, expected "
                             f"{len(fresh['param_groups'])}")
    groups = [_check_plain_state(g, f, path, "optimizer group") for g, f in zip(groups, fresh["param_groups"])]
    for g, f in zip(groups, fresh["param_groups"]):
        if g["params"] != f["params"]:
            raise ModelFileError(f"checkpoint {path!r}: optimizer group parameters {g['params']!r:.80} are not "
                                 f"this network's {f['params']!r:.80}")
    params = list(model.parameters())
    for idx, entry in stored["state"].items():
        if not 0 <= idx < len(params):
            raise ModelFileError(f"checkpoint {path!r}: optimizer state for parameter {idx} of {len(params)}")
        for name, v in entry.items():
            if not isinstance(v, torch.Tensor):
                continue
            shape = () if name == "step" else tuple(params[idx].shape)
            if tuple(v.shape) != shape or v.dtype != torch.float32 or not bool(torch.isfinite(v).all()):
                raise ModelFileError(f"checkpoint {path!r}: optimizer tensor {idx}/{name} is {v.dtype} "
                                     f"{tuple(v.shape)} (finite float32 {shape} expected)")
    return {"state": stored["state"], "param_groups": groups}


__all__ = ["TrainConfig", "train", "evaluate", "block_normalization", "plot_losses", "file_sha256",
           "CHECKPOINT_FORMAT", "LEGACY_CHECKPOINT_FORMAT", "write_checkpoint", "TrainingInterrupted"]
