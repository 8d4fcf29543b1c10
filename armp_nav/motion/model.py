"""The ARMP network: a MANN-style mixture of experts (Zhang et al. 2018).

A gating MLP (ELU, softmax) on a few input blocks (``features.GATING_BLOCKS``)
gives per-sample blend weights ``a (B, E)``; every layer of the motion network is
the blend of the E experts' layers, ``W(a) = sum_e a_e W_e``. Since a layer is
linear in its weights, ``W(a) h = sum_e a_e (W_e h)``: all experts run in one
matmul against their concatenated weights and the results are blended, which is
exact and never forms the ``(B, in, out)`` per-sample weight tensor.

Input / output normalisation lives in the model (buffers), so ``forward`` maps raw
features to raw outputs; training uses :meth:`MANN.forward_normalized`.
:class:`armp_nav.motion._kernels.NumbaMANN` is the compiled float32 twin for small
batches (tests check it against a numpy reference, ``tests/oracles/mann.py``).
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
        def size(v) -> bool:
            return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) and v >= 1

        for name in ("n_in", "n_out", "n_gating_in", "n_experts"):
            v = getattr(self, name)
            if not size(v):
                raise InvalidConfigError(f"ModelConfig.{name} must be an int >= 1, got {v!r}")
            object.__setattr__(self, name, int(v))
        for name, empty_ok in (("hidden", False), ("gating_hidden", True)):
            v = getattr(self, name)
            if not isinstance(v, (tuple, list)) or (not v and not empty_ok) or not all(size(h) for h in v):
                raise InvalidConfigError(f"ModelConfig.{name} must be a tuple of ints >= 1"
                                         f"{'' if empty_ok else ' (at least one)'}, got {v!r}")
            object.__setattr__(self, name, tuple(int(h) for h in v))
        d = self.dropout
        if isinstance(d, (bool, np.bool_)) or not isinstance(d, (int, float, np.floating)) or not 0.0 <= d < 1.0:
            raise InvalidConfigError(f"ModelConfig.dropout must be a number in [0, 1), got {d!r}")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["hidden"], d["gating_hidden"] = list(self.hidden), list(self.gating_hidden)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "ModelConfig":
        """From :meth:`to_dict`'s plain form; :class:`InvalidConfigError` for a non-mapping,
        unknown or missing keys, or any value :class:`ModelConfig` refuses."""
        from dataclasses import fields

        if not isinstance(d, dict):
            raise InvalidConfigError(f"a ModelConfig record must be a mapping, got {type(d).__name__}")
        names = [f.name for f in fields(cls)]
        unknown = sorted(set(d) - set(names))
        missing = [n for n in ("n_in", "n_out", "n_gating_in") if n not in d]
        if unknown or missing:
            raise InvalidConfigError(f"a ModelConfig record has unknown keys {unknown} / lacks {missing}; "
                                     f"expected keys {names}")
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


__all__ = ["ModelConfig", "ExpertLinear", "MANN"]



# ---------------------------------------------------------------------- files
MODEL_FORMAT = "armp-model-v2"
"""A safetensors file: the network's tensors (``state_dict`` names) and metadata
``format``, ``config`` (:meth:`ModelConfig.to_dict`), ``layout`` (:func:`layout_record`)
and ``manifest`` (how it was made), each JSON (:mod:`armp_nav.motion.safefile`)."""
LEGACY_MODEL_FORMAT = "armp-model-v1"
"""The old ``torch.save`` pickle of the same four entries (read only with ``trust_pickle=True``)."""
CHECKPOINT_FORMAT = "armp-checkpoint-v2"
"""A training checkpoint (:mod:`armp_nav.motion.train`): a safetensors file with tensors
``model/<name>``, ``best/<name>`` (best-validation weights), ``optimizer/<param index>/<name>``
and ``torch_rng``; JSON metadata ``config``, ``layout``, ``optimizer`` (param groups, and
which state entries are tensors), ``scheduler`` (its state dict) and ``progress`` (epoch,
history, best, library sha256, settings, commands)."""


def layout_record(input_layout=None) -> dict:
    """The feature layouts a model uses (stored in every model / checkpoint); the
    input layout is :data:`~armp_nav.motion.features.INPUT` unless given."""
    from armp_nav.motion.features import GATING_BLOCKS, INPUT, OUTPUT

    inp = INPUT if input_layout is None else input_layout
    return {"input": inp.signature(), "output": OUTPUT.signature(), "gating": list(GATING_BLOCKS),
            "input_name": inp.name, "output_name": OUTPUT.name}


def _describe(sig: list) -> str:
    return " ".join(f"{n}[{s}]" for n, s in sig)


def _signature(sig, path: str, key: str):
    """A stored layout signature as ``[[name, size], ...]`` (None when absent)."""
    from armp_nav.errors import FeatureLayoutError

    if sig is None:
        return None
    ok = isinstance(sig, (list, tuple)) and all(isinstance(x, (list, tuple)) and len(x) == 2 and isinstance(x[0], str)
                                       and isinstance(x[1], int) and not isinstance(x[1], bool) for x in sig)
    if not ok:
        raise FeatureLayoutError(f"{path!r}: its {key} layout is not a list of [block name, size] pairs: {sig!r:.200}")
    return [list(x) for x in sig]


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
    if not isinstance(stored, dict):
        raise FeatureLayoutError(f"{path!r}: its feature layout record is a {type(stored).__name__}, not a mapping")
    sigs = {k: _signature(stored.get(k), path, k) for k in ("input", "output")}
    gating = stored.get("gating")
    if gating is not None and not (isinstance(gating, list) and all(isinstance(g, str) for g in gating)):
        raise FeatureLayoutError(f"{path!r}: its gating layout is not a list of block names: {gating!r:.200}")
    found = next((lay for lay in INPUT_LAYOUTS if sigs["input"] == lay.signature()), None)
    if found is not None:
        ours = layout_record(found)
    for key in ("input", "output", "gating"):
        a, b = (gating if key == "gating" else sigs[key]), ours[key]
        same = a is not None and (a == b if key == "gating" else a == [list(x) for x in b])
        if not same:
            desc = (lambda s: " ".join(s)) if key == "gating" else _describe
            raise FeatureLayoutError(
                f"{path!r} was saved with {key} layout {stored.get(key + '_name', key)}: {desc(a or [])}; "
                f"this code uses {ours.get(key + '_name', key)}: {desc(b)}")
    return found


def _layout_of(model: MANN):
    from armp_nav.motion.features import input_layout

    return input_layout(model.cfg.n_in)


def expected_shapes(cfg: ModelConfig) -> dict[str, tuple[int, ...]]:
    """``{state_dict name: shape}`` of ``MANN(cfg, ...)``, computed without building it."""
    out = {"gating_index": (cfg.n_gating_in,), "x_mean": (cfg.n_in,), "x_std": (cfg.n_in,),
           "y_mean": (cfg.n_out,), "y_std": (cfg.n_out,)}
    sizes = (cfg.n_gating_in,) + tuple(cfg.gating_hidden) + (cfg.n_experts,)
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        out[f"gate.{2 * i}.weight"], out[f"gate.{2 * i}.bias"] = (b, a), (b,)
    sizes = (cfg.n_in,) + tuple(cfg.hidden) + (cfg.n_out,)
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        out[f"layers.{i}.weight"], out[f"layers.{i}.bias"] = (a, cfg.n_experts * b), (cfg.n_experts, b)
    return out


def check_state(state, cfg: ModelConfig, path: str, what: str = "tensor") -> dict[str, torch.Tensor]:
    """``state`` ({name: tensor}) checked against ``cfg``: the same names and shapes as
    :func:`expected_shapes`, float32 weights (int64 ``gating_index`` equal to
    :data:`~armp_nav.motion.features.GATING_INDEX`), every value finite and the
    normalisation std > 0. :class:`ModelFileError` naming ``path`` and the tensor."""
    from armp_nav.errors import ModelFileError
    from armp_nav.motion.features import GATING_INDEX

    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise ModelFileError(f"{path!r}: the network weights are not a mapping of tensors")
    want = expected_shapes(cfg)
    missing, extra = sorted(set(want) - set(state)), sorted(set(state) - set(want))
    if missing or extra:
        raise ModelFileError(f"{path!r}: {what}s do not match its config {cfg.to_dict()}: missing {missing}, "
                             f"unexpected {extra}")
    for name, shape in want.items():
        t = state[name]
        dtype = torch.int64 if name == "gating_index" else torch.float32
        if t.dtype != dtype:
            raise ModelFileError(f"{path!r}: {what} {name!r} is {t.dtype}, expected {dtype}")
        if tuple(t.shape) != shape:
            raise ModelFileError(f"{path!r}: {what} {name!r} has shape {tuple(t.shape)}, expected {shape} "
                                 f"for its config")
        if dtype == torch.float32:
            bad = int((~torch.isfinite(t)).sum())
            if bad:
                raise ModelFileError(f"{path!r}: {what} {name!r} holds {bad} NaN / inf value(s); "
                                     "the weights are corrupt")
            if name in ("x_std", "y_std") and not bool((t > 0).all()):
                raise ModelFileError(f"{path!r}: {what} {name!r} (normalisation std) must be > 0 everywhere")
    if not np.array_equal(state["gating_index"].numpy(), GATING_INDEX):
        raise ModelFileError(f"{path!r}: {what} 'gating_index' is not this code's gating columns "
                             f"({len(GATING_INDEX)} columns of the gating blocks)")
    return {k: state[k] for k in want}


def config_from_record(record, path: str) -> ModelConfig:
    """A stored ``config`` record as a :class:`ModelConfig`; ModelFileError naming ``path``."""
    from armp_nav.errors import ModelFileError

    if record is None:
        raise ModelFileError(f"{path!r} holds no network config (expected a ModelConfig record)")
    try:
        return ModelConfig.from_dict(record)
    except InvalidConfigError as exc:
        raise ModelFileError(f"{path!r}: bad network config: {exc}") from None


def _check_manifest(manifest, path: str) -> dict:
    from armp_nav.errors import ModelFileError

    if manifest is None:
        return {}
    if not isinstance(manifest, dict):
        raise ModelFileError(f"{path!r}: its manifest is a {type(manifest).__name__}, expected a mapping")
    jt = manifest.get("jump")
    if jt is not None:
        from armp_nav.motion.jump import JumpTemplate

        try:
            tpl = JumpTemplate.from_dict(jt)
            ok = (len(tpl.speed) > 0 and np.isfinite(tpl.speed).all() and abs(tpl.first) <= len(tpl.speed)
                  and np.isfinite([tpl.takeoff_m, *tpl.height, *tpl.depth]).all()
                  and len(tpl.height) == 2 and len(tpl.depth) == 2)
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise ModelFileError(f"{path!r}: manifest entry 'jump' is not a jump template: {exc!r}") from None
        if not ok:
            raise ModelFileError(f"{path!r}: manifest entry 'jump' holds non-finite or inconsistent values")
    return manifest


def build_model(path: str, config, layout, state, manifest=None) -> tuple[MANN, dict]:
    """(eval-mode MANN, manifest) from a file's parts, each checked first (see
    :func:`check_state`, :func:`check_layout`); typed errors naming ``path``."""
    from armp_nav.errors import ModelFileError
    from armp_nav.motion.features import GATING_INDEX, OUTPUT

    lay = check_layout(layout, path)
    cfg = config_from_record(config, path)
    if cfg.n_in != lay.size:
        raise ModelFileError(f"{path!r}: network input size {cfg.n_in} does not match its layout "
                             f"{lay.describe()}")
    if cfg.n_out != OUTPUT.size or cfg.n_gating_in != len(GATING_INDEX):
        raise ModelFileError(f"{path!r}: network output / gating sizes {cfg.n_out} / {cfg.n_gating_in} are not "
                             f"this code's {OUTPUT.size} / {len(GATING_INDEX)}")
    state = check_state(state, cfg, path)
    manifest = _check_manifest(manifest, path)
    model = MANN(cfg, GATING_INDEX)
    model.load_state_dict(state)
    model.eval()
    return model, manifest


def save_model(path: str, model: MANN, manifest: dict | None = None) -> None:
    """Weights (float32), config, normalisation, the feature layout and ``manifest``
    (plain JSON values only) in one safetensors file (:data:`MODEL_FORMAT`), written
    atomically. Weights that are not finite are refused (:class:`ModelFileError`)."""
    from armp_nav.motion import safefile

    state = {k: v.detach().cpu() for k, v in model.state_dict().items()}
    check_state(state, model.cfg, str(path))
    safefile.write(str(path), MODEL_FORMAT, state,
                   {"config": model.cfg.to_dict(), "layout": layout_record(_layout_of(model)),
                    "manifest": manifest or {}})


def load_model(path: str, *, trust_pickle: bool = False) -> tuple[MANN, dict]:
    """(eval-mode MANN, manifest) from :func:`save_model`'s file or a training checkpoint.

    Nothing in the file can run code: it is a safetensors container with JSON metadata.
    Everything is checked before use (config, layout, tensor names, shapes, dtypes,
    finite values): :class:`ModelFileError` (or :class:`FeatureLayoutError`) naming the file.

    trust_pickle : read an old ``torch.save`` file (:data:`LEGACY_MODEL_FORMAT`). Unpickling
        runs whatever code the file carries, so this is off by default and such a file
        raises :class:`PickleFileError` saying how to convert it
        (``armp-nav convert-model OLD NEW --trust-pickle``); with True it is unpickled
        (warning :class:`~armp_nav.motion.safefile.PickleLoadWarning`) and checked the same way.
    """
    from armp_nav.errors import ModelFileError
    from armp_nav.motion import safefile

    if not isinstance(trust_pickle, bool):
        raise ModelFileError(f"trust_pickle must be True or False, got {trust_pickle!r}")
    safefile.check_exists(path, "model")
    path = str(path)
    if safefile.is_pickle(path):
        payload = safefile.read_pickle(path, "model", trust_pickle)
        fmt = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
        if not isinstance(payload, dict) or fmt not in (LEGACY_MODEL_FORMAT, "armp-checkpoint-v1"):
            raise ModelFileError(f"{path!r} is not an ARMP model (format {fmt!r}, expected {LEGACY_MODEL_FORMAT!r})")
        state = payload.get("state_dict") if "state_dict" in payload else payload.get("model")
        return build_model(path, payload.get("config"), payload.get("layout"), state, payload.get("manifest"))
    fmt, tensors, meta = safefile.read(path, "model", (MODEL_FORMAT, CHECKPOINT_FORMAT))
    if fmt == CHECKPOINT_FORMAT:  # a training checkpoint: its current (not best) weights
        safefile.check_finite(tensors, path)  # a corrupt part anywhere refuses the file
        tensors = {k[len("model/"):]: v for k, v in tensors.items() if k.startswith("model/")}
    return build_model(path, meta.get("config"), meta.get("layout"), tensors, meta.get("manifest"))


__all__ += ["MODEL_FORMAT", "LEGACY_MODEL_FORMAT", "CHECKPOINT_FORMAT", "layout_record", "check_layout", "expected_shapes",
            "check_state", "config_from_record", "build_model", "save_model", "load_model"]
