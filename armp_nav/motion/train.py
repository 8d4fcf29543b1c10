"""Supervised training of the ARMP network on a motion library.

``train(library, out, TrainConfig(...))`` builds the (mirrored) dataset, holds out
whole trajectories for validation, fits per-block normalisation on the training
part, and trains with AdamW + cosine warm restarts (MANN's AdamWR). After every
epoch it writes a resumable checkpoint ``<out>.ckpt`` (model, optimizer, scheduler,
history, the torch RNG; shuffling is seeded by (seed, epoch)) and the loss curve
``<out>.loss.png``; the model file ``out`` holds the best-validation weights with
a manifest of how they were made.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import time
from dataclasses import asdict, dataclass

import numpy as np
import torch

from armp_nav.errors import InvalidConfigError, ModelFileError
from armp_nav.motion.dataset import build_dataset, split_by_trajectory
from armp_nav.motion.features import GATING_INDEX, INPUT, OUTPUT
from armp_nav.motion.model import MANN, ModelConfig, check_layout, layout_record, save_model

CHECKPOINT_FORMAT = "armp-checkpoint-v1"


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
    fig.savefig(png, dpi=110)
    plt.close(fig)


def train(library_path: str, out: str, cfg: TrainConfig, resume: bool = False, progress: bool = True,
          command: str = "") -> dict:
    """Train and write ``out`` (best-validation model + manifest). Returns the manifest."""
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
        ck = _load_checkpoint(ckpt_path)
        if ck["library_sha256"] != lib_sha:
            raise ModelFileError(f"checkpoint {ckpt_path!r} was trained on another library "
                                 f"(sha256 {ck['library_sha256'][:12]}, this one {lib_sha[:12]}); "
                                 "train from scratch without --resume")
        if ck["train_config"] != _cfg_dict(cfg, ignore=("epochs", "device")):
            raise ModelFileError(f"checkpoint {ckpt_path!r} used settings {ck['train_config']}; "
                                 f"now {_cfg_dict(cfg, ignore=('epochs', 'device'))}: they must match to resume")
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        sched.load_state_dict(ck["scheduler"])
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
        _save_checkpoint(ckpt_path, model, opt, sched, epoch, history, best, lib_sha, cfg, commands)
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
        "environment": {"torch": torch.__version__, "threads": torch.get_num_threads(), "device": str(device),
                        "python": platform.python_version(), "machine": platform.machine()},
        "history": history,
    }
    from armp_nav.motion.jump import jump_template

    tpl = jump_template(lib)
    if tpl is not None:
        manifest["jump"] = tpl.to_dict()  # the planner's jump target (armp_nav.motion.jump)
    save_model(out, model.cpu(), manifest)
    manifest["file_bytes"] = os.path.getsize(out)
    with open(os.path.splitext(out)[0] + ".json", "w") as f:
        json.dump(manifest, f, indent=1)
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
    d = asdict(cfg)
    d["hidden"] = list(d["hidden"])
    return {k: v for k, v in d.items() if k not in ignore}


def _save_checkpoint(path, model, opt, sched, epoch, history, best, lib_sha, cfg, commands) -> None:
    payload = {"format": CHECKPOINT_FORMAT, "layout": layout_record(), "config": model.cfg.to_dict(),
               "model": model.state_dict(), "optimizer": opt.state_dict(), "scheduler": sched.state_dict(),
               "epoch": epoch, "history": history, "best_val": best["val"], "best_epoch": best["epoch"],
               "best_state": best["state"], "library_sha256": lib_sha,
               "train_config": _cfg_dict(cfg, ignore=("epochs", "device")), "torch_rng": torch.get_rng_state(), "commands": commands}
    tmp = path + ".tmp"
    torch.save(payload, tmp)
    os.replace(tmp, path)


def _load_checkpoint(path: str) -> dict:
    try:
        ck = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:
        raise ModelFileError(f"checkpoint {path!r} is unreadable: {exc}") from exc
    if not isinstance(ck, dict) or ck.get("format") != CHECKPOINT_FORMAT:
        raise ModelFileError(f"{path!r} is not an ARMP training checkpoint (expected {CHECKPOINT_FORMAT!r})")
    if check_layout(ck.get("layout"), path) is not INPUT:
        from armp_nav.errors import FeatureLayoutError

        raise FeatureLayoutError(f"checkpoint {path!r} was saved with input layout {ck['layout'].get('input_name')}; "
                                 f"training resumes only in this code's {INPUT.describe()}")
    return ck


__all__ = ["TrainConfig", "train", "evaluate", "block_normalization", "plot_losses", "file_sha256",
           "CHECKPOINT_FORMAT"]
