"""The ARMP network in float32 numpy: the reference the compiled
:class:`armp_nav.motion._kernels.NumbaMANN` is checked against (test-only)."""

from __future__ import annotations

import numpy as np

from armp_nav.motion.model import MANN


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
