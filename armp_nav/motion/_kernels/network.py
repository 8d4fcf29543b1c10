"""The MANN forward pass compiled (numba, float32), for small batches.

For one robot, torch's per-call cost dominates the network; :class:`NumbaMANN` runs the
same eval-mode network (:class:`~armp_nav.motion.model.MANN`) in one compiled call. The
planner uses it for batches up to ``ARMPConfig.compiled_max_batch`` robots.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, fastmath=True)
def _affine(H, W, b, out):
    """out (B, m) = H (B, k) @ W (k, m) + b (float32): W (row-major) is streamed once
    for all B rows, each of its rows reused from cache by every sample."""
    B, m = out.shape
    for i in range(B):
        for j in range(m):
            out[i, j] = b[j]
    for r in range(W.shape[0]):
        w = W[r]
        for i in range(B):
            x = H[i, r]
            o = out[i]
            for j in range(m):
                o[j] += x * w[j]


@njit(cache=True, fastmath=True)
def _elu2(v):
    B, m = v.shape
    for i in range(B):
        for j in range(m):
            if not v[i, j] > 0:
                v[i, j] = np.expm1(min(v[i, j], np.float32(0.0)))


@njit(cache=True, fastmath=True)
def mann_forward(X, x_mean, x_std, y_mean, y_std, gi, g_w, g_b, g_n, e_w, e_b, e_in, e_out, E, Y):
    """The MANN forward pass (see :class:`~armp_nav.motion.model.MANN`) in float32 for
    the B rows of ``X`` together: gating MLP (ELU, softmax) -> per layer all experts'
    affine maps in one product, blended per sample, ELU between layers. Gating layers
    are packed in ``g_w`` / ``g_b`` with sizes ``g_n``; expert layers in ``e_w`` /
    ``e_b`` (flattened (in, E*out) and (E, out) each) with sizes e_in, e_out."""
    B, n_in = X.shape
    xn = np.empty((B, n_in), np.float32)
    for i in range(B):
        for j in range(n_in):
            xn[i, j] = (np.float32(X[i, j]) - x_mean[j]) / x_std[j]
    # gating
    g = np.empty((B, gi.shape[0]), np.float32)
    for i in range(B):
        for j in range(gi.shape[0]):
            g[i, j] = xn[i, gi[j]]
    wo = 0
    bo = 0
    nlg = g_n.shape[0] - 1
    for L in range(nlg):
        k_in, k_out = g_n[L], g_n[L + 1]
        nxt = np.empty((B, k_out), np.float32)
        _affine(g, g_w[wo:wo + k_in * k_out].reshape((k_in, k_out)), g_b[bo:bo + k_out], nxt)
        wo += k_in * k_out
        bo += k_out
        if L < nlg - 1:
            _elu2(nxt)
        g = nxt
    a = np.empty((B, E), np.float32)
    for i in range(B):
        mx = g[i, 0]
        for e in range(1, E):
            mx = max(mx, g[i, e])
        tot = np.float32(0.0)
        for e in range(E):
            a[i, e] = np.exp(g[i, e] - mx)
            tot += a[i, e]
        for e in range(E):
            a[i, e] = a[i, e] / tot
    # experts
    h = xn
    wo = 0
    bo = 0
    nl = e_out.shape[0]
    for L in range(nl):
        k_in, k_out = e_in[L], e_out[L]
        y = np.dot(h, e_w[wo:wo + k_in * E * k_out].reshape((k_in, E * k_out)))  # BLAS
        bias = e_b[bo:bo + E * k_out]
        for i in range(B):
            for j in range(E * k_out):
                y[i, j] += bias[j]
        wo += k_in * E * k_out
        bo += E * k_out
        out = np.empty((B, k_out), np.float32)
        for i in range(B):
            for j in range(k_out):
                acc = np.float32(0.0)
                for e in range(E):
                    acc += a[i, e] * y[i, e * k_out + j]
                out[i, j] = acc
        if L < nl - 1:
            _elu2(out)
        h = out
    for i in range(B):
        for j in range(Y.shape[1]):
            Y[i, j] = np.float64(h[i, j] * y_std[j] + y_mean[j])


class NumbaMANN:
    """The eval-mode MANN as :func:`mann_forward` (float32), for small batches: the same
    network as the torch :class:`~armp_nav.motion.model.MANN` without its per-call cost."""

    def __init__(self, model):
        sd = {k: v.detach().cpu().numpy().astype(np.float32) for k, v in model.state_dict().items()}
        self.gi = sd["gating_index"].astype(np.int64)
        self.x_mean, self.x_std, self.y_mean, self.y_std = (np.ascontiguousarray(sd[k]) for k in
                                                            ("x_mean", "x_std", "y_mean", "y_std"))
        gw, gb, gn = [], [], [len(self.gi)]
        for i in range(0, len(model.gate), 2):
            w = sd[f"gate.{i}.weight"].T  # (in, out)
            gw.append(w.reshape(-1))
            gb.append(sd[f"gate.{i}.bias"])
            gn.append(w.shape[1])
        self.g_w, self.g_b = np.concatenate(gw), np.concatenate(gb)
        self.g_n = np.array(gn, dtype=np.int64)
        ew, eb, ein, eout = [], [], [], []
        for i, layer in enumerate(model.layers):
            w = sd[f"layers.{i}.weight"]  # (in, E * out)
            ew.append(w.reshape(-1))
            eb.append(sd[f"layers.{i}.bias"].reshape(-1))  # (E, out) -> E * out, expert-major as y
            ein.append(w.shape[0])
            eout.append(layer.n_out)
        self.E = int(model.layers[0].E)
        self.e_w, self.e_b = np.concatenate(ew), np.concatenate(eb)
        self.e_in, self.e_out = np.array(ein, dtype=np.int64), np.array(eout, dtype=np.int64)
        self.n_out = int(eout[-1])

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """(B, n_in) raw float64 -> (B, n_out) raw float64 (float32 arithmetic)."""
        X = np.ascontiguousarray(X, dtype=np.float64)
        Y = np.empty((X.shape[0], self.n_out))
        mann_forward(X, self.x_mean, self.x_std, self.y_mean, self.y_std, self.gi, self.g_w, self.g_b, self.g_n,
                     self.e_w, self.e_b, self.e_in, self.e_out, self.E, Y)
        return Y

