"""The ARMP network: a MANN-style mixture of experts (Zhang et al. 2018).

A gating MLP (ELU, softmax) on a few input blocks (``features.GATING_BLOCKS``)
gives per-sample blend weights ``a (B, E)``; every layer of the motion network is
the blend of the E experts' layers, ``W(a) = sum_e a_e W_e``. Since a layer is
linear in its weights, ``W(a) h = sum_e a_e (W_e h)``: all experts run in one
matmul against their concatenated weights and the results are blended, which is
exact and never forms the ``(B, in, out)`` per-sample weight tensor.

Input / output normalisation lives in the model (buffers), so ``forward`` maps raw
features to raw outputs; training uses :meth:`MANN.forward_normalized`.
:class:`NumpyMANN` is the same network in float32 numpy (the reference the compiled
:class:`armp_nav.motion._kernels.NumbaMANN` is checked against).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

from armp_nav.errors import InvalidConfigError


@dataclass(frozen=True)
class ModelConfig:
    """Network shape. ``hidden`` : expert hidden sizes; ``gating_hidden`` : gating MLP sizes."""

    n_in: int
    n_out: int
    n_gating_in: int
    n_experts: int = 4
    hidden: tuple[int, ...] = (512, 512)
    gating_hidden: tuple[int, ...] = (32, 32)
    dropout: float = 0.1

    def __post_init__(self) -> None:
        for name in ("n_in", "n_out", "n_gating_in", "n_experts"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 1:
                raise InvalidConfigError(f"ModelConfig.{name} must be an int >= 1, got {v!r}")
        if not self.hidden or any(int(h) < 1 for h in self.hidden):
            raise InvalidConfigError(f"ModelConfig.hidden must be positive sizes, got {self.hidden!r}")
        if not 0.0 <= self.dropout < 1.0:
            raise InvalidConfigError(f"ModelConfig.dropout must be in [0, 1), got {self.dropout!r}")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["hidden"], d["gating_hidden"] = list(self.hidden), list(self.gating_hidden)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "ModelConfig":
        d = dict(d)
        d["hidden"], d["gating_hidden"] = tuple(d["hidden"]), tuple(d["gating_hidden"])
        return cls(**d)


class ExpertLinear(nn.Module):
    """E experts' ``(n_in -> n_out)`` layers, blended per sample by ``a (B, E)``."""

    def __init__(self, n_experts: int, n_in: int, n_out: int):
        super().__init__()
        self.E, self.n_out = n_experts, n_out
        bound = (6.0 / (n_in + n_out)) ** 0.5  # Glorot uniform per expert, as MANN
        self.weight = nn.Parameter(torch.empty(n_in, n_experts * n_out).uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.zeros(n_experts, n_out))

    def forward(self, h: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        y = (h @ self.weight).view(h.shape[0], self.E, self.n_out) + self.bias
        return torch.einsum("be,beo->bo", a, y)


class MANN(nn.Module):
    """Gating network + E blended experts. ``gating_index`` : (G,) input columns of the gate."""

    def __init__(self, cfg: ModelConfig, gating_index: np.ndarray):
        super().__init__()
        self.cfg = cfg
        self.register_buffer("gating_index", torch.as_tensor(np.asarray(gating_index), dtype=torch.long))
        for name, n in (("x_mean", cfg.n_in), ("x_std", cfg.n_in), ("y_mean", cfg.n_out), ("y_std", cfg.n_out)):
            self.register_buffer(name, torch.zeros(n) if "mean" in name else torch.ones(n))
        g, sizes = [], (cfg.n_gating_in,) + tuple(cfg.gating_hidden)
        for a, b in zip(sizes[:-1], sizes[1:]):
            g += [nn.Linear(a, b), nn.ELU()]
        g.append(nn.Linear(sizes[-1], cfg.n_experts))
        self.gate = nn.Sequential(*g)
        sizes = (cfg.n_in,) + tuple(cfg.hidden) + (cfg.n_out,)
        self.layers = nn.ModuleList(ExpertLinear(cfg.n_experts, a, b) for a, b in zip(sizes[:-1], sizes[1:]))
        self.drop = nn.Dropout(cfg.dropout)

    def set_normalization(self, x_mean, x_std, y_mean, y_std) -> None:
        for name, v in (("x_mean", x_mean), ("x_std", x_std), ("y_mean", y_mean), ("y_std", y_std)):
            getattr(self, name).copy_(torch.as_tensor(np.asarray(v), dtype=torch.float32))

    def blend_weights(self, xn: torch.Tensor) -> torch.Tensor:
        """(B, E) softmax expert weights from normalised inputs."""
        return torch.softmax(self.gate(xn[:, self.gating_index]), dim=-1)

    def forward_normalized(self, xn: torch.Tensor) -> torch.Tensor:
        a = self.blend_weights(xn)
        h = xn
        for k, layer in enumerate(self.layers):
            h = layer(self.drop(h), a)
            if k < len(self.layers) - 1:
                h = nn.functional.elu(h)
        return h

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Raw features (B, n_in) -> raw outputs (B, n_out)."""
        return self.forward_normalized((x - self.x_mean) / self.x_std) * self.y_std + self.y_mean

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())


class NumpyMANN:
    """float32 numpy twin of an eval-mode :class:`MANN` (no dropout), for small batches."""

    def __init__(self, model: MANN):
        sd = {k: v.detach().cpu().numpy().astype(np.float32) for k, v in model.state_dict().items()}
        self.gi = sd["gating_index"].astype(np.int64)
        self.x_mean, self.x_std, self.y_mean, self.y_std = sd["x_mean"], sd["x_std"], sd["y_mean"], sd["y_std"]
        self.gate = [(sd[f"gate.{i}.weight"].T.copy(), sd[f"gate.{i}.bias"])
                     for i in range(0, len(model.gate), 2)]
        self.layers = [(sd[f"layers.{i}.weight"], sd[f"layers.{i}.bias"], layer.E, layer.n_out)
                       for i, layer in enumerate(model.layers)]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """(B, n_in) raw -> (B, n_out) raw, float32 arithmetic."""
        xn = ((np.asarray(x, dtype=np.float32) - self.x_mean) / self.x_std).astype(np.float32)
        g = xn[:, self.gi]
        for k, (w, b) in enumerate(self.gate):
            g = g @ w + b
            if k < len(self.gate) - 1:
                g = np.where(g > 0, g, np.expm1(np.minimum(g, 0)))
        g = np.exp(g - g.max(-1, keepdims=True))
        a = g / g.sum(-1, keepdims=True)
        h = xn
        for k, (w, b, E, n_out) in enumerate(self.layers):
            y = (h @ w).reshape(h.shape[0], E, n_out) + b
            h = np.einsum("be,beo->bo", a, y)
            if k < len(self.layers) - 1:
                h = np.where(h > 0, h, np.expm1(np.minimum(h, 0)))
        return h * self.y_std + self.y_mean


__all__ = ["ModelConfig", "ExpertLinear", "MANN", "NumpyMANN"]


# ---------------------------------------------------------------------- files
MODEL_FORMAT = "armp-model-v1"


def layout_record(input_layout=None) -> dict:
    """The feature layouts a model uses (stored in every model / checkpoint); the
    input layout is :data:`~armp_nav.motion.features.INPUT` unless given."""
    from armp_nav.motion.features import GATING_BLOCKS, INPUT, OUTPUT

    inp = INPUT if input_layout is None else input_layout
    return {"input": inp.signature(), "output": OUTPUT.signature(), "gating": list(GATING_BLOCKS),
            "input_name": inp.name, "output_name": OUTPUT.name}


def _describe(sig: list) -> str:
    return " ".join(f"{n}[{s}]" for n, s in sig)


def check_layout(stored: dict | None, path: str):
    """The input :class:`~armp_nav.motion.features.Layout` of ``stored`` (one of
    ``INPUT_LAYOUTS``); :class:`FeatureLayoutError` naming both layouts when it, the
    output or the gating blocks differ from what this code runs."""
    from armp_nav.errors import FeatureLayoutError
    from armp_nav.motion.features import INPUT_LAYOUTS

    ours = layout_record()
    if stored is None:
        raise FeatureLayoutError(f"{path!r} records no feature layout; this code expects input "
                                 f"{ours['input_name']}: {_describe(ours['input'])}")
    sig = stored.get("input")
    sig = None if sig is None else [list(x) for x in sig]
    found = next((lay for lay in INPUT_LAYOUTS if sig == lay.signature()), None)
    if found is not None:
        ours = layout_record(found)
    for key in ("input", "output", "gating"):
        a, b = stored.get(key), ours[key]
        same = a is not None and (a == b if key == "gating" else [list(x) for x in a] == [list(x) for x in b])
        if not same:
            desc = (lambda s: " ".join(s)) if key == "gating" else _describe
            raise FeatureLayoutError(
                f"{path!r} was saved with {key} layout {stored.get(key + '_name', key)}: {desc(a or [])}; "
                f"this code uses {ours.get(key + '_name', key)}: {desc(b)}")
    return found


def _layout_of(model: MANN):
    from armp_nav.motion.features import input_layout

    return input_layout(model.cfg.n_in)


def save_model(path: str, model: MANN, manifest: dict | None = None) -> None:
    """Weights (float32), config, normalisation and the feature layout, one torch file."""
    import os

    payload = {"format": MODEL_FORMAT, "config": model.cfg.to_dict(), "layout": layout_record(_layout_of(model)),
               "state_dict": {k: v.detach().cpu().clone() for k, v in model.state_dict().items()},
               "manifest": manifest or {}}
    tmp = f"{path}.tmp"
    torch.save(payload, tmp)
    os.replace(tmp, path)


def load_model(path: str) -> tuple[MANN, dict]:
    """(eval-mode MANN, manifest) from :func:`save_model`'s file (or a training checkpoint)."""
    import os

    from armp_nav.errors import ModelFileError

    if not os.path.exists(path):
        raise ModelFileError(f"model file {path!r} does not exist")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:  # torch raises many kinds on a foreign file
        raise ModelFileError(f"{path!r} is not a readable ARMP model: {exc}") from exc
    if not isinstance(payload, dict) or payload.get("format") not in (MODEL_FORMAT, "armp-checkpoint-v1"):
        fmt = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
        raise ModelFileError(f"{path!r} is not an ARMP model (format {fmt!r}, expected {MODEL_FORMAT!r})")
    lay = check_layout(payload.get("layout"), path)
    cfg = ModelConfig.from_dict(payload["config"])
    if cfg.n_in != lay.size:
        raise ModelFileError(f"{path!r}: network input size {cfg.n_in} does not match its layout "
                             f"{lay.describe()}")
    from armp_nav.motion.features import GATING_INDEX

    model = MANN(cfg, GATING_INDEX)
    model.load_state_dict(payload["state_dict"] if "state_dict" in payload else payload["model"])
    model.eval()
    return model, payload.get("manifest", {})


__all__ += ["MODEL_FORMAT", "layout_record", "check_layout", "save_model", "load_model"]
