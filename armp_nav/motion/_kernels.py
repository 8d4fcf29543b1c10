"""Compiled (numba) pieces of the planner step and the network, for small batches.

The planner's frame is a few hundred small array operations; in numpy each costs
its call overhead, which for one robot dominates the frame. These kernels do the
same arithmetic in loops over robots, legs and samples, between the navmesh
queries (which stay calls into :mod:`navmesh`). Each kernel mirrors one stretch of
:meth:`armp_nav.motion.planner.ARMP.step` and says which; the formulas, their
order and the guards are those of the numpy code they replace (see the planner's
docstrings for what they mean). Block offsets into the feature vectors come from
:mod:`.features` (``input_offsets`` / ``output_offsets``), never written here.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from armp_nav.motion.features import INPUT, OUTPUT

_IN_NAMES = ("root_height", "root_vel", "root_rot6d", "root_angvel", "feet_pos", "feet_vel", "contacts",
             "traj_pos", "traj_dir", "traj_vel", "traj_speed", "traj_terrain", "probe_terrain")
_IN_OPTIONAL = ("probe_terrain",)  # absent from INPUT_V1 (offset -1)
_OUT_NAMES = ("root_height", "root_vel", "root_rot6d", "root_angvel", "feet_pos", "feet_vel", "contacts",
              "delta", "future_pos", "future_dir", "future_vel")


def input_offsets(layout=INPUT) -> np.ndarray:
    """Start column of each ``_IN_NAMES`` block in ``layout`` (checked to be all of it;
    -1 for an optional block it lacks)."""
    names = [b.name for b in layout.blocks]
    need = [n for n in _IN_NAMES if n not in _IN_OPTIONAL]
    if any(n not in _IN_NAMES for n in names) or any(n not in names for n in need):  # pragma: no cover
        raise RuntimeError(f"planner kernels know blocks {_IN_NAMES}, the layout is {layout.describe()}")
    return np.array([layout.slices[n].start if n in layout else -1 for n in _IN_NAMES], dtype=np.int64)


def output_offsets() -> np.ndarray:
    if sorted(_OUT_NAMES) != sorted(b.name for b in OUTPUT.blocks):  # pragma: no cover - layout guard
        raise RuntimeError(f"planner kernels know blocks {_OUT_NAMES}, the layout is {OUTPUT.describe()}")
    return np.array([OUTPUT.slices[n].start for n in _OUT_NAMES], dtype=np.int64)


# ---------------------------------------------------------------------------- trajectory
@njit(cache=True)
def traj_inputs(origin, t_pos, t_yaw, t_vel, c_pos, pred_pos, pred_dir, pred_vel, hist_xy, hist_yaw, hist_vel,
                slots, sm, w, dz, lateral, pos, dirs, vel, pts):
    """Step 1-3 of ``ARMP.step``: the constrained target's velocities (finite differences
    where the navmesh moved a sample), the blend with the prediction, the past samples
    from the history and the terrain sample points. Fills pos, dirs, vel (n, K, 2) and
    pts (n, K, 3, 2); ``w`` (3, F) are the blend weights z^sigma (pos, dir, vel)."""
    n, nf = c_pos.shape[0], c_pos.shape[1]
    npast = slots.shape[0]
    nsm = sm.shape[1]
    for i in range(n):
        for k in range(npast):
            s = slots[k]
            pos[i, k, 0] = hist_xy[i, s, 0]
            pos[i, k, 1] = hist_xy[i, s, 1]
            dirs[i, k, 0] = np.cos(hist_yaw[i, s])
            dirs[i, k, 1] = np.sin(hist_yaw[i, s])
            vx = 0.0
            vy = 0.0
            for m in range(nsm):
                vx += hist_vel[i, sm[k, m], 0]
                vy += hist_vel[i, sm[k, m], 1]
            vel[i, k, 0] = vx / nsm
            vel[i, k, 1] = vy / nsm
        px = origin[i, 0]
        py = origin[i, 1]
        for f in range(nf):
            cx, cy = c_pos[i, f, 0], c_pos[i, f, 1]
            ex, ey = cx - t_pos[i, f, 0], cy - t_pos[i, f, 1]
            tvx, tvy = t_vel[i, f, 0], t_vel[i, f, 1]
            if np.sqrt(ex * ex + ey * ey) > 1e-4:
                tvx = (cx - px) / dz
                tvy = (cy - py) / dz
            px, py = cx, cy
            k = npast + f
            wp, wd, wv = w[0, f], w[1, f], w[2, f]
            pos[i, k, 0] = (1.0 - wp) * pred_pos[i, f, 0] + wp * cx
            pos[i, k, 1] = (1.0 - wp) * pred_pos[i, f, 1] + wp * cy
            tdx, tdy = np.cos(t_yaw[i, f]), np.sin(t_yaw[i, f])
            dx = (1.0 - wd) * pred_dir[i, f, 0] + wd * tdx
            dy = (1.0 - wd) * pred_dir[i, f, 1] + wd * tdy
            nrm = np.sqrt(dx * dx + dy * dy)
            if nrm > 1e-6:
                nrm = max(nrm, 1e-12)
                dirs[i, k, 0] = dx / nrm
                dirs[i, k, 1] = dy / nrm
            else:
                dirs[i, k, 0] = tdx
                dirs[i, k, 1] = tdy
            vel[i, k, 0] = (1.0 - wv) * pred_vel[i, f, 0] + wv * tvx
            vel[i, k, 1] = (1.0 - wv) * pred_vel[i, f, 1] + wv * tvy
        for k in range(pos.shape[1]):
            lx, ly = -dirs[i, k, 1], dirs[i, k, 0]
            for j in range(lateral.shape[0]):
                pts[i, k, j, 0] = pos[i, k, 0] + lateral[j] * lx
                pts[i, k, j, 1] = pos[i, k, 1] + lateral[j] * ly


@njit(cache=True)
def pack_input(X, off, base_pos, base_rot, base_vel, base_angvel, feet_pos, feet_vel, contacts, origin, yaw,
               pos, dirs, vel, h, ph):
    """``encode_state`` + ``traj_blocks`` + ``INPUT.pack`` into ``X (n, layout size)``;
    ``ph (n, P)`` the forward probes' terrain heights (P = 0: a layout without them)."""
    n = X.shape[0]
    K = pos.shape[1]
    for i in range(n):
        c = np.cos(-yaw[i])
        s = np.sin(-yaw[i])
        ox, oy, oz = origin[i, 0], origin[i, 1], origin[i, 2]
        X[i, off[0]] = base_pos[i, 2] - oz
        o = off[1]
        vx, vy = base_vel[i, 0], base_vel[i, 1]
        X[i, o] = c * vx - s * vy
        X[i, o + 1] = s * vx + c * vy
        X[i, o + 2] = base_vel[i, 2]
        # r_local = rotz(-yaw) @ R: rows 0, 1 rotate, row 2 stays; 6D = columns 0 and 1
        o = off[2]
        for col in range(2):
            r0, r1, r2 = base_rot[i, 0, col], base_rot[i, 1, col], base_rot[i, 2, col]
            X[i, o + 3 * col] = c * r0 + (-s) * r1 + 0.0 * r2
            X[i, o + 3 * col + 1] = s * r0 + c * r1 + 0.0 * r2
            X[i, o + 3 * col + 2] = 0.0 * r0 + 0.0 * r1 + 1.0 * r2
        o = off[3]
        ax, ay = base_angvel[i, 0], base_angvel[i, 1]
        X[i, o] = c * ax - s * ay
        X[i, o + 1] = s * ax + c * ay
        X[i, o + 2] = base_angvel[i, 2]
        for leg in range(4):
            o = off[4] + 3 * leg
            fx, fy = feet_pos[i, leg, 0] - ox, feet_pos[i, leg, 1] - oy
            X[i, o] = c * fx - s * fy
            X[i, o + 1] = s * fx + c * fy
            X[i, o + 2] = feet_pos[i, leg, 2] - oz
            o = off[5] + 3 * leg
            fx, fy = feet_vel[i, leg, 0], feet_vel[i, leg, 1]
            X[i, o] = c * fx - s * fy
            X[i, o + 1] = s * fx + c * fy
            X[i, o + 2] = feet_vel[i, leg, 2]
            X[i, off[6] + leg] = contacts[i, leg]
        for k in range(K):
            px, py = pos[i, k, 0] - ox, pos[i, k, 1] - oy
            X[i, off[7] + 2 * k] = c * px - s * py
            X[i, off[7] + 2 * k + 1] = s * px + c * py
            dx, dy = dirs[i, k, 0], dirs[i, k, 1]
            X[i, off[8] + 2 * k] = c * dx - s * dy
            X[i, off[8] + 2 * k + 1] = s * dx + c * dy
            vx, vy = vel[i, k, 0], vel[i, k, 1]
            X[i, off[9] + 2 * k] = c * vx - s * vy
            X[i, off[9] + 2 * k + 1] = s * vx + c * vy
            X[i, off[10] + k] = np.sqrt(vx * vx + vy * vy)
            for j in range(h.shape[2]):
                X[i, off[11] + 3 * k + j] = h[i, k, j] - oz
        for p in range(ph.shape[1]):
            X[i, off[12] + p] = ph[i, p] - oz


# ---------------------------------------------------------------------------- network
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
    network as :class:`~armp_nav.motion.model.NumpyMANN` without numpy's per-call cost."""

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


# ---------------------------------------------------------------------------- the next frame
@njit(cache=True)
def next_frame(Y, off, origin, yaw, max_step, max_dyaw, contact_threshold, foot_lock, lock_release,
               prev_feet, prev_contacts, ground_samples,
               big, new_xy, new_yaw, base_pos, base_rot, base_vel, base_angvel, feet_pos, feet_vel, contacts,
               lock, restep, shown, disp_xy, qxy, qz, qplane):
    """Step 4-5 of ``ARMP.step`` up to the ground query: the frame-jump guard on the
    network's delta (``big``, in place in Y), the next frame, the world state decoded in
    it (heights still relative to its ground, contacts clipped), foot locking and
    re-steps, and the ground query points ``qxy (n, G + 4, 2)`` at heights ``qz`` (plane
    ``qplane``): the G ground samples on the new heading line, then the displayed feet."""
    n = Y.shape[0]
    ng = ground_samples.shape[0]
    od = off[7]
    for i in range(n):
        dx, dy, dw = Y[i, od], Y[i, od + 1], Y[i, od + 2]
        step_len = np.sqrt(dx * dx + dy * dy)
        big[i] = (step_len > max_step) or (abs(dw) > max_dyaw)
        if big[i]:
            f = min(1.0, max_step / max(step_len, 1e-12))
            dx *= f
            dy *= f
            dw = min(max(dw, -max_dyaw), max_dyaw)
            Y[i, od], Y[i, od + 1], Y[i, od + 2] = dx, dy, dw
        c, s = np.cos(yaw[i]), np.sin(yaw[i])
        nx = origin[i, 0] + (c * dx - s * dy)
        ny = origin[i, 1] + (s * dx + c * dy)
        new_xy[i, 0], new_xy[i, 1] = nx, ny
        nw = yaw[i] + dw
        new_yaw[i] = nw
        c, s = np.cos(nw), np.sin(nw)
        base_pos[i, 0], base_pos[i, 1] = nx, ny
        base_pos[i, 2] = 0.0 + Y[i, off[0]]
        # from_rot6d (Gram-Schmidt), then rotz(new_yaw) @ it
        o = off[2]
        a0, a1, a2 = Y[i, o], Y[i, o + 1], Y[i, o + 2]
        b0, b1, b2 = Y[i, o + 3], Y[i, o + 4], Y[i, o + 5]
        na = max(np.sqrt(a0 * a0 + a1 * a1 + a2 * a2), 1e-9)
        x0, x1, x2 = a0 / na, a1 / na, a2 / na
        dot = x0 * b0 + x1 * b1 + x2 * b2
        b0, b1, b2 = b0 - dot * x0, b1 - dot * x1, b2 - dot * x2
        nb_ = max(np.sqrt(b0 * b0 + b1 * b1 + b2 * b2), 1e-9)
        y0, y1, y2 = b0 / nb_, b1 / nb_, b2 / nb_
        z0, z1, z2 = x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0
        for col, (m0, m1, m2) in enumerate(((x0, x1, x2), (y0, y1, y2), (z0, z1, z2))):
            base_rot[i, 0, col] = c * m0 + (-s) * m1 + 0.0 * m2
            base_rot[i, 1, col] = s * m0 + c * m1 + 0.0 * m2
            base_rot[i, 2, col] = 0.0 * m0 + 0.0 * m1 + 1.0 * m2
        o = off[1]
        base_vel[i, 0] = c * Y[i, o] - s * Y[i, o + 1]
        base_vel[i, 1] = s * Y[i, o] + c * Y[i, o + 1]
        base_vel[i, 2] = Y[i, o + 2]
        o = off[3]
        base_angvel[i, 0] = c * Y[i, o] - s * Y[i, o + 1]
        base_angvel[i, 1] = s * Y[i, o] + c * Y[i, o + 1]
        base_angvel[i, 2] = Y[i, o + 2]
        for g in range(ng):
            qxy[i, g, 0] = nx + ground_samples[g] * c
            qxy[i, g, 1] = ny + ground_samples[g] * s
            qz[i, g] = origin[i, 2]
            qplane[i, g] = origin[i, 2]
        for leg in range(4):
            o = off[4] + 3 * leg
            fx, fy = Y[i, o], Y[i, o + 1]
            feet_pos[i, leg, 0] = (c * fx - s * fy) + nx
            feet_pos[i, leg, 1] = (s * fx + c * fy) + ny
            feet_pos[i, leg, 2] = Y[i, o + 2] + 0.0
            o = off[5] + 3 * leg
            fx, fy = Y[i, o], Y[i, o + 1]
            feet_vel[i, leg, 0] = c * fx - s * fy
            feet_vel[i, leg, 1] = s * fx + c * fy
            feet_vel[i, leg, 2] = Y[i, o + 2]
            ct = min(max(Y[i, off[6] + leg], 0.0), 1.0)
            contacts[i, leg] = ct
            con = ct > contact_threshold
            lock[i, leg] = False
            restep[i, leg] = False
            if foot_lock:
                ex = prev_feet[i, leg, 0] - feet_pos[i, leg, 0]
                ey = prev_feet[i, leg, 1] - feet_pos[i, leg, 1]
                near = np.sqrt(ex * ex + ey * ey) < lock_release
                lock[i, leg] = con and prev_contacts[i, leg] and near
                restep[i, leg] = con and prev_contacts[i, leg] and not near
            shown[i, leg] = con and not restep[i, leg]
            if lock[i, leg]:
                disp_xy[i, leg, 0], disp_xy[i, leg, 1] = prev_feet[i, leg, 0], prev_feet[i, leg, 1]
                qz[i, ng + leg] = prev_feet[i, leg, 2]
            else:
                disp_xy[i, leg, 0], disp_xy[i, leg, 1] = feet_pos[i, leg, 0], feet_pos[i, leg, 1]
                qz[i, ng + leg] = origin[i, 2] + feet_pos[i, leg, 2]
            qxy[i, ng + leg, 0], qxy[i, ng + leg, 1] = disp_xy[i, leg, 0], disp_xy[i, leg, 1]
            qplane[i, ng + leg] = origin[i, 2]


@njit(cache=True)
def _pairwise_sum(v, m):
    """numpy's summation order for a contiguous row of m < 128 values (``np.sum``)."""
    if m < 8:
        res = 0.0
        for j in range(m):
            res += v[j]
        return res
    r = np.empty(8)
    for j in range(8):
        r[j] = v[j]
    top = m - m % 8
    for k in range(8, top, 8):
        for j in range(8):
            r[j] += v[k + j]
    res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    for j in range(top, m):
        res += v[j]
    return res


@njit(cache=True)
def mean_ground(hg, fallback, out):
    """``_mean_ground`` then ``fallback`` where no sample is known: out (n,) the mean of
    the finite samples of each row of ``hg (n, G)``."""
    v = np.empty(hg.shape[1])
    for i in range(hg.shape[0]):
        cnt = 0
        for g in range(hg.shape[1]):
            if np.isfinite(hg[i, g]):
                v[g] = hg[i, g]
                cnt += 1
            else:
                v[g] = 0.0
        out[i] = _pairwise_sum(v, hg.shape[1]) / max(cnt, 1) if cnt > 0 else fallback[i]


@njit(cache=True)
def _ik_leg(px, py, pz, hx, hy, hz, l1, l2, l3, side, lo0, lo1, lo2, hi0, hi1, hi2):
    """One leg of ``robot._ik_arrays``: (q0, q1, q2, reachable)."""
    x, py, pz = px - hx, py - hy, pz - hz
    ryz2 = py ** 2 + pz ** 2 - l1 ** 2
    close = ryz2 < 0.0
    zp = -np.sqrt(max(ryz2, 0.0))
    q0 = np.arctan2(pz, py) - np.arctan2(zp, side * l1)
    q0 = (q0 + np.pi) % (2 * np.pi) - np.pi
    cos_k = (x ** 2 + zp ** 2 - l2 ** 2 - l3 ** 2) / (2 * l2 * l3)
    far = abs(cos_k) > 1.0
    q2 = -np.arccos(min(max(cos_k, -1.0), 1.0))
    q1 = np.arctan2(-x, -zp) - np.arctan2(l3 * np.sin(q2), l2 + l3 * np.cos(q2))
    tol = 1e-9
    outside = (q0 < lo0 - tol or q0 > hi0 + tol or q1 < lo1 - tol or q1 > hi1 + tol
               or q2 < lo2 - tol or q2 > hi2 + tol)
    return q0, q1, q2, not (close or far or outside)


@njit(cache=True)
def _reach(body, i, leg, hip, l1, l2, l3, side, lo, hi):
    return _ik_leg(body[i, leg, 0], body[i, leg, 1], body[i, leg, 2], hip[leg, 0], hip[leg, 1], hip[leg, 2],
                   l1, l2, l3, side[leg], lo[3 * leg], lo[3 * leg + 1], lo[3 * leg + 2],
                   hi[3 * leg], hi[3 * leg + 1], hi[3 * leg + 2])[3]


@njit(cache=True)
def _pull_back(body, i, ok, nominal, hip, l1, l2, l3, side, lo, hi):
    """``ARMP._pull_feet_back`` for robot i: unreachable feet toward the nominal stance
    (fractions 0.2 ... 1.0) until IK reaches them; ``ok (4,)`` bool of robot i."""
    for leg in range(4):
        if ok[leg]:
            continue
        sx, sy, sz = body[i, leg, 0], body[i, leg, 1], body[i, leg, 2]
        for f in (0.2, 0.4, 0.6, 0.8, 1.0):
            tx = (1 - f) * sx + f * nominal[leg, 0]
            ty = (1 - f) * sy + f * nominal[leg, 1]
            tz = (1 - f) * sz + f * nominal[leg, 2]
            if _ik_leg(tx, ty, tz, hip[leg, 0], hip[leg, 1], hip[leg, 2], l1, l2, l3, side[leg],
                       lo[3 * leg], lo[3 * leg + 1], lo[3 * leg + 2], hi[3 * leg], hi[3 * leg + 1],
                       hi[3 * leg + 2])[3]:
                body[i, leg, 0], body[i, leg, 1], body[i, leg, 2] = tx, ty, tz
                break


@njit(cache=True)
def _to_body(feet, base, R, i, leg, body):
    """Robot i's foot ``leg`` (world) into ``body[0, leg]``: R^T (foot - base)."""
    ex = feet[i, leg, 0] - base[i, 0]
    ey = feet[i, leg, 1] - base[i, 1]
    ez = feet[i, leg, 2] - base[i, 2]
    for q in range(3):
        body[0, leg, q] = R[i, 0, q] * ex + R[i, 1, q] * ey + R[i, 2, q] * ez


@njit(cache=True)
def _reach_or_pull(feet, base, R, i, body, okr, hip, l1, l2, l3, side, lo, hi, nominal):
    """Robot i's feet (world) into ``body[0]`` (R^T (feet - base)), which legs reach them
    (``okr``); if any does not, :func:`_pull_back` and the world feet updated. Returns
    whether all reached."""
    allok = True
    for leg in range(4):
        _to_body(feet, base, R, i, leg, body)
        okr[leg] = _reach(body, 0, leg, hip, l1, l2, l3, side, lo, hi)
        allok = allok and okr[leg]
    if not allok:
        _pull_back(body, 0, okr, nominal, hip, l1, l2, l3, side, lo, hi)
        for leg in range(4):
            for r in range(3):
                feet[i, leg, r] = base[i, r] + (R[i, r, 0] * body[0, leg, 0] + R[i, r, 1] * body[0, leg, 1]
                                                + R[i, r, 2] * body[0, leg, 2])
    return allok


@njit(cache=True)
def guard_state(new_ground, new_yaw, h_lo, h_hi, cos_tilt, base_pos, base_rot, base_vel, base_angvel, feet_pos,
                lock, prev_feet, disp_xy, hip, l1, l2, l3, side, lo, hi, nominal,
                out_h, tilt, ok, hit, feet, moved):
    """Step 5 of ``ARMP.step`` after the ground query: heights onto the new ground, the
    base height and tilt guards, the reach guard on the network's own feet (pulled back
    toward the nominal stance, world feet updated), the displayed feet's xy (locked
    ones held) and which feet the reach guard moved off their queried xy."""
    n = base_pos.shape[0]
    body = np.empty((1, 4, 3))
    okr = np.empty(4, np.bool_)
    for i in range(n):
        g = new_ground[i]
        base_pos[i, 2] += g
        for leg in range(4):
            feet_pos[i, leg, 2] += g
        hgt = base_pos[i, 2] - g
        out_h[i] = (hgt < h_lo) or (hgt > h_hi)
        if out_h[i]:
            base_pos[i, 2] = g + min(max(hgt, h_lo), h_hi)
            base_vel[i, 2] = 0.0
        tilt[i] = base_rot[i, 2, 2] < cos_tilt
        if tilt[i]:
            c, s = np.cos(new_yaw[i]), np.sin(new_yaw[i])
            for r in range(3):
                for q in range(3):
                    base_rot[i, r, q] = 0.0
                base_angvel[i, r] = 0.0
            base_rot[i, 0, 0], base_rot[i, 0, 1], base_rot[i, 1, 0], base_rot[i, 1, 1] = c, -s, s, c
            base_rot[i, 2, 2] = 1.0
        allok = _reach_or_pull(feet_pos, base_pos, base_rot, i, body, okr, hip, l1, l2, l3, side, lo, hi, nominal)
        for leg in range(4):
            ok[i, leg] = okr[leg]
        hit[i] = not allok
        for leg in range(4):
            feet[i, leg, 2] = feet_pos[i, leg, 2]
            if lock[i, leg]:
                feet[i, leg, 0], feet[i, leg, 1] = prev_feet[i, leg, 0], prev_feet[i, leg, 1]
            else:
                feet[i, leg, 0], feet[i, leg, 1] = feet_pos[i, leg, 0], feet_pos[i, leg, 1]
            moved[i, leg] = (not lock[i, leg]) and (feet[i, leg, 0] != disp_xy[i, leg, 0]
                                                   or feet[i, leg, 1] != disp_xy[i, leg, 1])


@njit(cache=True)
def _quat(R, i, q):
    """``armp_nav.geometry.matrix_to_quat`` of R[i] into q (4,): (x, y, z, w), w >= 0."""
    d0, d1, d2 = R[i, 0, 0], R[i, 1, 1], R[i, 2, 2]
    w = 0.5 * np.sqrt(max(0.0, 1.0 + d0 + d1 + d2))
    x = np.copysign(0.5 * np.sqrt(max(0.0, 1.0 + d0 - d1 - d2)), R[i, 2, 1] - R[i, 1, 2])
    y = np.copysign(0.5 * np.sqrt(max(0.0, 1.0 - d0 + d1 - d2)), R[i, 0, 2] - R[i, 2, 0])
    z = np.copysign(0.5 * np.sqrt(max(0.0, 1.0 - d0 - d1 + d2)), R[i, 1, 0] - R[i, 0, 1])
    nq = np.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / nq, y / nq, z / nq, w / nq
    if w < 1e-3:  # Shepperd near half turns
        tr = d0 + d1 + d2
        best = 0
        top = tr
        for k, v in enumerate((d0, d1, d2)):
            if v > top:
                top = v
                best = k + 1
        if best == 0:
            x, y, z, w = R[i, 2, 1] - R[i, 1, 2], R[i, 0, 2] - R[i, 2, 0], R[i, 1, 0] - R[i, 0, 1], 1 + tr
        elif best == 1:
            x, y, z, w = 1 + d0 - d1 - d2, R[i, 0, 1] + R[i, 1, 0], R[i, 0, 2] + R[i, 2, 0], R[i, 2, 1] - R[i, 1, 2]
        elif best == 2:
            x, y, z, w = R[i, 0, 1] + R[i, 1, 0], 1 + d1 - d0 - d2, R[i, 1, 2] + R[i, 2, 1], R[i, 0, 2] - R[i, 2, 0]
        else:
            x, y, z, w = R[i, 0, 2] + R[i, 2, 0], R[i, 1, 2] + R[i, 2, 1], 1 + d2 - d0 - d1, R[i, 1, 0] - R[i, 0, 1]
        nq = np.sqrt(x * x + y * y + z * z + w * w)
        sg = -1.0 if w / nq < 0 else 1.0
        x, y, z, w = x / nq * sg, y / nq * sg, z / nq * sg, w / nq * sg
    q[0], q[1], q[2], q[3] = x, y, z, w


@njit(cache=True)
def display(fg, shown, restep, ok, feet, base_pos, base_rot, lift, foot_radius, restep_lift, min_clear, lift_rate,
            folded, hip, l1, l2, l3, side, lo, hi, nominal, dbase, joints, dok, quat, toes, ray_above, surf):
    """Step 6 of ``ARMP.step``: displayed feet on the terrain ``fg`` (stance on it, swing
    above it, re-steps lifted), the trunk lift (stairs: at least ``min_clear`` above the
    highest stance foot's ground, within the stance legs' reach, rate-limited; updates
    ``lift``), the leg IK of the displayed frame (feet IK cannot reach pulled back, shown
    as re-steps), swing toes lifted clear of edges they would reach into (``toes``:
    a scene surface and ``ARMPConfig.toe_clearance``; :func:`_toe_reach`) and the trunk
    quaternion. Returns whether any display foot was pulled."""
    n = fg.shape[0]
    far = (0.95 * (l2 + l3)) ** 2 + l1 * l1
    near = (folded * (l2 + l3)) ** 2 + l1 * l1
    body = np.empty((1, 4, 3))
    okr = np.empty(4, np.bool_)
    hxyz = np.empty(3)
    anyp = False
    q, z1, dirs = np.empty((1, 3)), np.empty(1), np.empty(_TOE_DIRS)
    for i in range(n):
        top = -np.inf
        for leg in range(4):
            floor = fg[i, leg] + foot_radius
            if shown[i, leg]:
                feet[i, leg, 2] = floor
                top = max(top, fg[i, leg])
            else:
                feet[i, leg, 2] = max(feet[i, leg, 2], floor + (restep_lift if restep[i, leg] else 0.0))
        want = max(0.0, top + min_clear - base_pos[i, 2])
        if not np.isfinite(want):
            want = 0.0
        # _reachable_lift
        lo_l = -np.inf
        hi_l = np.inf
        for leg in range(4):
            if not shown[i, leg]:
                continue
            for r in range(3):
                hxyz[r] = base_pos[i, r] + (base_rot[i, r, 0] * hip[leg, 0] + base_rot[i, r, 1] * hip[leg, 1]
                                            + base_rot[i, r, 2] * hip[leg, 2])
            dxy2 = (feet[i, leg, 0] - hxyz[0]) ** 2 + (feet[i, leg, 1] - hxyz[1]) ** 2
            dz = feet[i, leg, 2] - hxyz[2]
            hi_l = min(hi_l, dz + np.sqrt(max(far - dxy2, 0.0)))
            lo_l = max(lo_l, dz + np.sqrt(max(near - dxy2, 0.0)))
        if lo_l <= hi_l:
            want = min(max(want, lo_l), hi_l)
        else:
            want = 0.5 * (max(lo_l, -1e9) + min(hi_l, 1e9))
        lift[i] = min(max(want, lift[i] - lift_rate), lift[i] + lift_rate)
        dbase[i, 0], dbase[i, 1], dbase[i, 2] = base_pos[i, 0], base_pos[i, 1], base_pos[i, 2] + lift[i]
        allok = _reach_or_pull(feet, dbase, base_rot, i, body, okr, hip, l1, l2, l3, side, lo, hi, nominal)
        for leg in range(4):
            dok[i, leg] = okr[leg]
        if not allok:
            anyp = True
            for leg in range(4):
                if not okr[leg] and shown[i, leg]:
                    shown[i, leg] = False
                    restep[i, leg] = True
        if toes:
            for leg in range(4):
                if shown[i, leg]:
                    continue
                up = _toe_reach(feet[i, leg, 0], feet[i, leg, 1], feet[i, leg, 2], foot_radius,
                                dbase[i, 2] + ray_above, surf, q, z1, dirs)
                if up > feet[i, leg, 2]:
                    feet[i, leg, 2] = up + 1e-3
                    _to_body(feet, dbase, base_rot, i, leg, body)  # what the IK below reads
        for leg in range(4):
            q0, q1, q2, _ = _ik_leg(body[0, leg, 0], body[0, leg, 1], body[0, leg, 2], hip[leg, 0], hip[leg, 1],
                                    hip[leg, 2], l1, l2, l3, side[leg], lo[3 * leg], lo[3 * leg + 1],
                                    lo[3 * leg + 2], hi[3 * leg], hi[3 * leg + 1], hi[3 * leg + 2])
            joints[i, 3 * leg], joints[i, 3 * leg + 1], joints[i, 3 * leg + 2] = q0, q1, q2
        _quat(base_rot, i, quat[i])
    return anyp


@njit(cache=True)
def advance(Y, off, new_xy, new_yaw, new_ground, base_vel, pred_pos, pred_dir, pred_vel, hist_xy, hist_yaw,
            hist_vel, slot, anchor, anchor_new, centre_ok, snapped):
    """End of ``ARMP.step``: the network's predicted future into the world (next frame,
    directions renormalised), the history slot, the navigable anchor."""
    n = Y.shape[0]
    nf = pred_pos.shape[1]
    for i in range(n):
        c, s = np.cos(new_yaw[i]), np.sin(new_yaw[i])
        for f in range(nf):
            px, py = Y[i, off[8] + 2 * f], Y[i, off[8] + 2 * f + 1]
            pred_pos[i, f, 0] = new_xy[i, 0] + (c * px - s * py)
            pred_pos[i, f, 1] = new_xy[i, 1] + (s * px + c * py)
            dx, dy = Y[i, off[9] + 2 * f], Y[i, off[9] + 2 * f + 1]
            rx, ry = c * dx - s * dy, s * dx + c * dy
            nrm = np.sqrt(rx * rx + ry * ry)
            if nrm > 1e-6:
                nrm = max(nrm, 1e-12)
                pred_dir[i, f, 0], pred_dir[i, f, 1] = rx / nrm, ry / nrm
            else:
                pred_dir[i, f, 0], pred_dir[i, f, 1] = c, s
            vx, vy = Y[i, off[10] + 2 * f], Y[i, off[10] + 2 * f + 1]
            pred_vel[i, f, 0] = c * vx - s * vy
            pred_vel[i, f, 1] = s * vx + c * vy
        hist_xy[i, slot, 0], hist_xy[i, slot, 1] = new_xy[i, 0], new_xy[i, 1]
        hist_yaw[i, slot] = new_yaw[i]
        hist_vel[i, slot, 0], hist_vel[i, slot, 1] = base_vel[i, 0], base_vel[i, 1]
        if not snapped[i]:
            anchor_new[i, 2] = new_ground[i]
        if centre_ok[i] or snapped[i]:
            anchor[i, 0], anchor[i, 1], anchor[i, 2] = anchor_new[i, 0], anchor_new[i, 1], anchor_new[i, 2]


# ---------------------------------------------------------------------------- command targets
@njit(cache=True)
def velocity_targets(xy0, yaw0, vx, vy, wz, z, pos, yaw, vel):
    """:func:`armp_nav.motion.commands.velocity_targets` at times ``z (F,)`` into pos (n, F, 2),
    yaw (n, F), vel (n, F, 2): the unicycle's exact chord of the arc."""
    for i in range(xy0.shape[0]):
        for f in range(z.shape[0]):
            zf = z[f]
            yw = yaw0[i] + wz[i] * zf
            yaw[i, f] = yw
            half = 0.5 * wz[i] * zf
            x = half / np.pi
            y = np.pi * (x if x != 0 else 1.0e-20)  # np.sinc
            chord = zf * (np.sin(y) / y)
            mid = yaw0[i] + half
            c, s = np.cos(mid), np.sin(mid)
            pos[i, f, 0] = xy0[i, 0] + chord * (c * vx[i] - s * vy[i])
            pos[i, f, 1] = xy0[i, 1] + chord * (s * vx[i] + c * vy[i])
            cy, sy = np.cos(yw), np.sin(yw)
            vel[i, f, 0] = cy * vx[i] - sy * vy[i]
            vel[i, f, 1] = sy * vx[i] + cy * vy[i]


# ---------------------------------------------------------------------------- fused step
# The navmesh and scene-surface queries of the step, inside the kernels, through the
# navmesh's public kernel views (navmesh.kernels): ``nav`` is ``tuple(NavMesh.kernel_view.spans)``,
# ``obst`` ``tuple(....obstacles)``, ``links`` ``tuple(....links)`` and ``surf``
# ``tuple(SurfaceHeights.kernel_view)`` (``*.empty()`` stand-ins when absent, with
# ``has_nav`` / ``has_surf`` False).
from navmesh import kernels as _nk  # noqa: E402
from navmesh.kernels import MAX_Y_DELTA as _MAX_DZ  # noqa: E402
from navmesh.kernels import RAY_LIFT as _LIFT  # noqa: E402

_FEET_SNAP = 0.5  # m: ``_Ground.off_mesh``'s default search radius (feet)
_SURF_DIST = 1.0  # m: ``_Ground.feet``'s ray length


@njit(cache=True)
def _nav_height(x, y, z, nav):
    """``NavMesh.height_at((x, y, z))``: NaN off the navmesh."""
    ox, oy, cs, nx, ny, col_start, zs, cheb = nav
    s = _nk.locate1(x, y, z, _MAX_DZ, ox, oy, cs, nx, ny, col_start, zs)
    return zs[s] if s >= 0 else np.nan


@njit(cache=True)
def _nav_snap(x, y, z, radius, nav, q, out, span):
    """``NavMesh.snap_point((x, y, z), radius)`` into out[0] (NaN none); q, out (1, 3), span (1,) scratch."""
    ox, oy, cs, nx, ny, col_start, zs, cheb = nav
    q[0, 0], q[0, 1], q[0, 2] = x, y, z
    _nk.snap(q, radius, _MAX_DZ, out, span, ox, oy, cs, nx, ny, col_start, zs, cheb)


@njit(cache=True)
def _off_mesh(h, x, y, zq, radius, fallback, nav, q, out, span):
    """``_Ground.off_mesh`` for one point: h if finite, else the nearest navigable
    height within radius, else fallback."""
    if np.isfinite(h):
        return h
    _nav_snap(x, y, zq, radius, nav, q, out, span)
    return out[0, 2] if np.isfinite(out[0, 2]) else fallback


@njit(cache=True)
def _surface(h, x, y, ray_z, surf, q, z1):
    """``_Ground.feet`` for one point: the scene surface below (x, y, ray_z) within
    ``_SURF_DIST`` where hit, else h."""
    bx0, by0, bsize, bnx, bny, bstart, btri, tri, nrm = surf
    q[0, 0], q[0, 1], q[0, 2] = x, y, ray_z
    _nk.first_below(q, _LIFT, _SURF_DIST, z1, bx0, by0, bsize, bnx, bny, bstart, btri, tri, nrm)
    return z1[0] if np.isfinite(z1[0]) else h


@njit(cache=True)
def _pre(origin, yaw, t_pos, t_yaw, t_vel, c_pos, pred_pos, pred_dir, pred_vel, hist_xy, hist_yaw, hist_vel,
             slots, sm, w, dz, lateral, snap_r, has_nav, nav,
             base_pos, base_rot, base_vel, base_angvel, feet_pos, feet_vel, contacts, off, X, pos, dirs, vel, pts, h,
             probe, ph):
    """Steps 2-3 of ``ARMP.step``: :func:`traj_inputs`, the terrain heights under the
    samples (navmesh; samples in its eroded margin take the nearest navigable height
    within ``snap_r``, else the frame's own; no navmesh: the frame's plane), the forward
    probes ``ph`` at ``probe`` m ahead on the heading line (each looked up near the
    previous probe's height, so that a flight of stairs is followed up or down beyond the
    navmesh's layer tolerance; off the navmesh -- a wall, its eroded margin -- the
    previous probe's, as if the ground went on) and :func:`pack_input` into X."""
    traj_inputs(origin, t_pos, t_yaw, t_vel, c_pos, pred_pos, pred_dir, pred_vel, hist_xy, hist_yaw, hist_vel,
                slots, sm, w, dz, lateral, pos, dirs, vel, pts)
    q, out, span = np.empty((1, 3)), np.empty((1, 3)), np.empty(1, np.int64)
    for i in range(pts.shape[0]):
        zq = origin[i, 2]
        for k in range(pts.shape[1]):
            for j in range(pts.shape[2]):
                if has_nav:
                    x, y = pts[i, k, j, 0], pts[i, k, j, 1]
                    h[i, k, j] = _off_mesh(_nav_height(x, y, zq, nav), x, y, zq, snap_r, zq, nav, q, out, span)
                else:
                    h[i, k, j] = zq
        c, s = np.cos(yaw[i]), np.sin(yaw[i])
        zp = zq
        for p in range(probe.shape[0]):
            if has_nav:
                x, y = origin[i, 0] + probe[p] * c, origin[i, 1] + probe[p] * s
                hp = _nav_height(x, y, zp, nav)
                if np.isfinite(hp):
                    zp = hp
            ph[i, p] = zp
    pack_input(X, off, base_pos, base_rot, base_vel, base_angvel, feet_pos, feet_vel, contacts, origin, yaw,
               pos, dirs, vel, h, ph)


_TOE_RINGS = (1.0, 0.75, 0.5, 0.25)  # of the toe radius: where clear_toes samples the surface
_TOE_DIRS = 8
_TOE_COS = np.cos(2.0 * np.pi * np.arange(_TOE_DIRS) / _TOE_DIRS)
_TOE_SIN = np.sin(2.0 * np.pi * np.arange(_TOE_DIRS) / _TOE_DIRS)


@njit(cache=True)
def _toe_reach(x, y, z, r, ray_z, surf, q, z1, dirs):
    """The surface around a toe sphere (centre x, y, z, radius r) on ``_TOE_RINGS`` x
    ``_TOE_DIRS`` points: per direction the push (m) that takes its innermost sample the
    sphere reaches into out of the sphere (``dirs (D,)``, 0: none); returns the height
    the sphere's centre would need to clear every sample it reaches, as if the edge lay
    at the ring inside it (-inf: none). Both err on the safe side by up to a ring (r / 4)."""
    lift = -np.inf
    for k in range(_TOE_DIRS):
        cx, cy = _TOE_COS[k], _TOE_SIN[k]
        dirs[k] = 0.0
        for m in range(len(_TOE_RINGS)):
            rho = _TOE_RINGS[len(_TOE_RINGS) - 1 - m] * r  # inner rings first
            h = _surface(-np.inf, x + rho * cx, y + rho * cy, ray_z, surf, q, z1)
            if not np.isfinite(h):
                continue
            dz = np.sqrt(max(r * r - rho * rho, 0.0))
            if h > z - dz + 1e-4:
                inner = max(rho - 0.25 * r, 0.0)  # the edge may lie as close as the ring inside
                lift = max(lift, h + np.sqrt(r * r - inner * inner))
                if dirs[k] == 0.0:
                    dirs[k] = r - rho + 0.25 * r + 1e-3  # the edge lies within 0.25 r inside this sample
    return lift


@njit(cache=True)
def clear_toes(feet, fg, shown, lock, ray_z, r, surf, q, z1):
    """Landing toes clear of the scene's edges (step 6 of ``ARMP.step``, with a scene
    surface and ``ARMPConfig.toe_clearance``): a stance foot that is not locked (it lands
    in this frame) whose sphere, on ``fg``, reaches into the surface around it -- a
    riser or a box face beside it, closer than its radius -- is moved horizontally away
    from the samples it reaches (up to 3 times). Locked feet stay where they stood;
    swing feet are lifted over edges by :func:`display` (after its reach pull-back)."""
    n = feet.shape[0]
    dirs = np.empty(_TOE_DIRS)
    for i in range(n):
        for leg in range(4):
            if lock[i, leg] or not shown[i, leg]:
                continue
            for _ in range(3):
                x, y = feet[i, leg, 0], feet[i, leg, 1]
                lift = _toe_reach(x, y, fg[i, leg] + r, r, ray_z[i], surf, q, z1, dirs)
                if lift == -np.inf:
                    break
                ux, uy, need = 0.0, 0.0, 0.0
                for k in range(_TOE_DIRS):
                    if dirs[k] > 0.0:
                        ux -= dirs[k] * _TOE_COS[k]
                        uy -= dirs[k] * _TOE_SIN[k]
                        need = max(need, dirs[k])
                nrm = np.sqrt(ux * ux + uy * uy)
                if nrm < 1e-9:
                    break
                feet[i, leg, 0] = x + need * ux / nrm
                feet[i, leg, 1] = y + need * uy / nrm


@njit(cache=True)
def _post(Y, off, origin, yaw, max_step, max_dyaw, contact_threshold, foot_lock, lock_release,
              prev_feet, prev_contacts, ground_samples, centre, snap_r, ray_above, h_lo, h_hi, cos_tilt,
              has_nav, nav, has_surf, surf, hip, l1, l2, l3, side, lo, hi, nominal,
              lift, foot_radius, restep_lift, min_clear, lift_rate, folded,
              pred_pos, pred_dir, pred_vel, hist_xy, hist_yaw, hist_vel, slot, anchor,
              big, new_xy, new_yaw, new_ground, base_pos, base_rot, base_vel, base_angvel, feet_pos, feet_vel,
              contacts, lock, restep, shown, out_h, tilt, ok, hit, feet, dbase, joints, dok, quat, toes):
    """Steps 4-6 of ``ARMP.step`` after the network: :func:`next_frame`, the new frame's
    ground (navmesh heights under the ground samples and the displayed feet, the same
    off-navmesh rules as ``_Ground.off_mesh``: ground samples within ``snap_r`` else
    unknown, feet within 0.5 m else the frame's ground; the anchor snapped when the base
    itself is off), the scene surface under the feet, :func:`guard_state`, the terrain
    of feet the reach guard moved, :func:`display` and :func:`advance`."""
    n = Y.shape[0]
    ng = ground_samples.shape[0]
    disp_xy = np.empty((n, 4, 2))
    qxy, qz, qplane = np.empty((n, ng + 4, 2)), np.empty((n, ng + 4)), np.empty((n, ng + 4))
    next_frame(Y, off, origin, yaw, max_step, max_dyaw, contact_threshold, foot_lock, lock_release,
               prev_feet, prev_contacts, ground_samples, big, new_xy, new_yaw, base_pos, base_rot, base_vel,
               base_angvel, feet_pos, feet_vel, contacts, lock, restep, shown, disp_xy, qxy, qz, qplane)
    q, out, span, z1 = np.empty((1, 3)), np.empty((1, 3)), np.empty(1, np.int64), np.empty(1)
    hg = np.empty((1, ng))
    g1 = np.empty(1)
    fb = np.empty(1)
    fg = np.empty((n, 4))
    anchor_new = np.empty((n, 3))
    centre_ok = np.empty(n, np.bool_)
    snapped = np.zeros(n, np.bool_)
    for i in range(n):
        oz = origin[i, 2]
        for g in range(ng):
            if has_nav:
                x, y = qxy[i, g, 0], qxy[i, g, 1]
                hg[0, g] = _nav_height(x, y, qz[i, g], nav)
            else:
                hg[0, g] = qplane[i, g]
        centre_ok[i] = np.isfinite(hg[0, centre])
        anchor_new[i, 0], anchor_new[i, 1], anchor_new[i, 2] = new_xy[i, 0], new_xy[i, 1], 0.0
        if has_nav:
            for g in range(ng):
                hg[0, g] = _off_mesh(hg[0, g], qxy[i, g, 0], qxy[i, g, 1], oz, snap_r, np.nan, nav, q, out, span)
            if not centre_ok[i]:
                _nav_snap(new_xy[i, 0], new_xy[i, 1], oz, snap_r, nav, q, out, span)
                if np.isfinite(out[0, 0]) and np.isfinite(out[0, 1]) and np.isfinite(out[0, 2]):
                    anchor_new[i, 0], anchor_new[i, 1], anchor_new[i, 2] = out[0, 0], out[0, 1], out[0, 2]
                    snapped[i] = True
        fb[0] = oz
        mean_ground(hg, fb, g1)
        ng_i = g1[0]
        new_ground[i] = ng_i
        for leg in range(4):
            x, y = qxy[i, ng + leg, 0], qxy[i, ng + leg, 1]
            if has_nav:
                fg[i, leg] = _off_mesh(_nav_height(x, y, qz[i, ng + leg], nav), x, y, qz[i, ng + leg], _FEET_SNAP,
                                       ng_i, nav, q, out, span)
            else:
                fg[i, leg] = qplane[i, ng + leg]
            if has_surf:
                fg[i, leg] = _surface(fg[i, leg], x, y, base_pos[i, 2] + ng_i + ray_above, surf, q, z1)
    moved = np.empty((n, 4), np.bool_)
    guard_state(new_ground, new_yaw, h_lo, h_hi, cos_tilt, base_pos, base_rot, base_vel, base_angvel, feet_pos,
                lock, prev_feet, disp_xy, hip, l1, l2, l3, side, lo, hi, nominal, out_h, tilt, ok, hit, feet, moved)
    for i in range(n):
        for leg in range(4):
            if not moved[i, leg]:
                continue
            x, y, z = feet[i, leg, 0], feet[i, leg, 1], feet[i, leg, 2]
            if has_nav:
                v = _off_mesh(_nav_height(x, y, z, nav), x, y, z, _FEET_SNAP, z, nav, q, out, span)
            else:
                v = new_ground[i]
            if has_surf:
                v = _surface(v, x, y, base_pos[i, 2] + ray_above, surf, q, z1)
            fg[i, leg] = v
    if has_surf and toes:
        ray_z = np.empty(n)
        for i in range(n):
            ray_z[i] = base_pos[i, 2] + ray_above
        clear_toes(feet, fg, shown, lock, ray_z, foot_radius, surf, q, z1)
    anyp = display(fg, shown, restep, ok, feet, base_pos, base_rot, lift, foot_radius, restep_lift, min_clear,
                   lift_rate, folded, hip, l1, l2, l3, side, lo, hi, nominal, dbase, joints, dok, quat,
                   has_surf and toes, ray_above, surf)
    advance(Y, off, new_xy, new_yaw, new_ground, base_vel, pred_pos, pred_dir, pred_vel, hist_xy, hist_yaw,
            hist_vel, slot, anchor, anchor_new, centre_ok, snapped)
    return anyp


@njit(cache=True)
def constrain(anchor, b_xy, slide, margin, agent_height, max_r, has_boundary, obst, nav, links, clear, clear_at, out):
    """``_Ground.constrain`` (see its docstring): targets ``b_xy (n, k, 2)`` held on the
    navmesh from ``anchor (n, 3)`` into ``out``; ``clear`` / ``clear_at`` (n,), (n, 2) the
    cached anchor clearances, updated. ``obst`` is ``tuple(NavMesh.kernel_view.obstacles)``, ``nav`` as
    for :func:`_nav_height`, ``links`` ``tuple(NavMesh.kernel_view.links)``."""
    n, k = b_xy.shape[0], b_xy.shape[1]
    ox, oy, cs, nx, ny, col_start, zs, _ = nav
    col, lk = links
    obx, oby, bsize, nbx, nby, bstart, ea, eb, ez, cheb = obst
    p = np.empty((1, 3))
    r = np.empty(1)
    pa, pb, res = np.empty((1, 3)), np.empty((1, 3)), np.empty((1, 3))
    for i in range(n):
        ax, ay, az = anchor[i, 0], anchor[i, 1], anchor[i, 2]
        reach = 0.0
        for j in range(k):
            out[i, j, 0], out[i, j, 1] = b_xy[i, j, 0], b_xy[i, j, 1]
            dx, dy = b_xy[i, j, 0] - ax, b_xy[i, j, 1] - ay
            reach = max(reach, np.sqrt(dx * dx + dy * dy))
        reach += margin
        dx, dy = ax - clear_at[i, 0], ay - clear_at[i, 1]
        if reach < clear[i] - np.sqrt(dx * dx + dy * dy):
            continue
        if has_boundary:
            p[0, 0], p[0, 1], p[0, 2] = ax, ay, az
            _nk.obstacle_distance(p, max_r, agent_height, r, obx, oby, bsize, nbx, nby, bstart, ea, eb, ez, cheb)
            clear[i] = r[0]
        else:
            clear[i] = max_r
        clear_at[i, 0], clear_at[i, 1] = ax, ay
        if reach < clear[i]:
            continue
        for j in range(k):
            bx, by = b_xy[i, j, 0], b_xy[i, j, 1]
            if has_boundary:
                p[0, 0], p[0, 1], p[0, 2] = bx, by, az
                _nk.obstacle_distance(p, max_r, agent_height, r, obx, oby, bsize, nbx, nby, bstart, ea, eb, ez,
                                      cheb)
                cb = r[0]
            else:
                cb = max_r
            nav = _nk.locate1(bx, by, az, _MAX_DZ, ox, oy, cs, nx, ny, col_start, zs) >= 0
            dx, dy = bx - ax, by - ay
            if nav and np.sqrt(dx * dx + dy * dy) + margin < clear[i] + cb:
                continue
            pa[0, 0], pa[0, 1], pa[0, 2] = ax, ay, az
            pb[0, 0], pb[0, 1], pb[0, 2] = bx, by, az
            _nk.move(pa, pb, slide, _MAX_DZ, res, ox, oy, cs, nx, ny, col_start, zs, col, lk)
            out[i, j, 0], out[i, j, 1] = res[0, 0], res[0, 1]


_G_NAN, _G_STEP, _G_HEIGHT, _G_TILT, _G_REACH, _G_RECOVER, _G_RESTEP = range(7)  # planner.GUARD_KINDS order


@njit(cache=True)
def pre_step(st, sc, t_pos, t_yaw, t_vel, slots, sm, w, dz, lateral, snap_r, has_nav, nav, off,
             slide, margin, agent_height, max_r, has_boundary, obst, links, probe):
    """Steps 1-3 of ``ARMP.step`` on the planner's state ``st`` (see ``ARMP._state``) into
    its scratch ``sc``: the target held on the navmesh (:func:`constrain`), then
    :func:`_pre` (blend, features, terrain heights, the input vector ``sc[9]``)."""
    (origin, yaw, anchor, clear, clear_at, base_pos, base_rot, base_vel, base_angvel, feet_pos, feet_vel,
     contacts, pred_pos, pred_dir, pred_vel, hist_xy, hist_yaw, hist_vel, disp_feet, disp_contacts, disp_base,
     quat, joints, lift, reach_guarded, locked, guard, events, streak, recover) = st
    c_pos, pos, dirs, vel, pts, h, X, ph = sc
    if has_nav:
        constrain(anchor, t_pos, slide, margin, agent_height, max_r, has_boundary, obst, nav, links, clear, clear_at,
                  c_pos)
    else:
        c_pos[:] = t_pos
    _pre(origin, yaw, t_pos, t_yaw, t_vel, c_pos, pred_pos, pred_dir, pred_vel, hist_xy, hist_yaw, hist_vel,
         slots, sm, w, dz, lateral, snap_r, has_nav, nav, base_pos, base_rot, base_vel, base_angvel, feet_pos,
         feet_vel, contacts, off, X, pos, dirs, vel, pts, h, probe, ph)


@njit(cache=True)
def post_step(Y, bad, st, off, max_step, max_dyaw, contact_threshold, foot_lock, lock_release, ground_samples,
              centre, snap_r, ray_above, h_lo, h_hi, cos_tilt, has_nav, nav, has_surf, surf,
              hip, l1, l2, l3, side, lo, hi, nominal, foot_radius, restep_lift, min_clear, lift_rate, folded,
              slot, recover_after, toes):
    """Steps 4-6 of ``ARMP.step`` (:func:`_post`) on the planner's state ``st``, then its
    bookkeeping: guard counts and this frame's events per robot (``bad``: rows whose
    network output was not finite and was replaced), the streak of severe corrections,
    the reach-guarded / locked feet, and the new frame committed into the state.
    Returns how many robots reached ``recover_after`` severe frames in a row (marked in
    ``st``'s ``recover``; 0 disables)."""
    (origin, yaw, anchor, clear, clear_at, base_pos, base_rot, base_vel, base_angvel, feet_pos, feet_vel,
     contacts, pred_pos, pred_dir, pred_vel, hist_xy, hist_yaw, hist_vel, disp_feet, disp_contacts, disp_base,
     quat, joints, lift, reach_guarded, locked, guard, events, streak, recover) = st
    n = Y.shape[0]
    big, out_h, tilt, hit = np.empty(n, np.bool_), np.empty(n, np.bool_), np.empty(n, np.bool_), np.empty(n, np.bool_)
    lock, restep, shown = np.empty((n, 4), np.bool_), np.empty((n, 4), np.bool_), np.empty((n, 4), np.bool_)
    ok, dok = np.empty((n, 4), np.bool_), np.empty((n, 4), np.bool_)
    new_xy, new_yaw, new_ground = np.empty((n, 2)), np.empty(n), np.empty(n)
    feet = np.empty((n, 4, 3))
    _post(Y, off, origin, yaw, max_step, max_dyaw, contact_threshold, foot_lock, lock_release,
          disp_feet, disp_contacts, ground_samples, centre, snap_r, ray_above, h_lo, h_hi, cos_tilt,
          has_nav, nav, has_surf, surf, hip, l1, l2, l3, side, lo, hi, nominal,
          lift, foot_radius, restep_lift, min_clear, lift_rate, folded,
          pred_pos, pred_dir, pred_vel, hist_xy, hist_yaw, hist_vel, slot, anchor,
          big, new_xy, new_yaw, new_ground, base_pos, base_rot, base_vel, base_angvel, feet_pos, feet_vel,
          contacts, lock, restep, shown, out_h, tilt, ok, hit, feet, disp_base, joints, dok, quat, toes)
    nrec = 0
    for i in range(n):
        ev = 0
        reach = hit[i]
        rs = False
        for leg in range(4):
            reach = reach or not dok[i, leg]
            rs = rs or restep[i, leg]
            rg = not (ok[i, leg] and dok[i, leg])
            reach_guarded[i, leg] = rg
            locked[i, leg] = lock[i, leg] and not rg
            disp_contacts[i, leg] = shown[i, leg]
            for q in range(3):
                disp_feet[i, leg, q] = feet[i, leg, q]
        for kind, flag in ((_G_NAN, bad[i]), (_G_STEP, big[i]), (_G_HEIGHT, out_h[i]), (_G_TILT, tilt[i]),
                           (_G_REACH, reach), (_G_RESTEP, rs)):
            if flag:
                guard[kind, i] += 1
                ev += 1
        events[i] = ev
        if bad[i] or big[i] or out_h[i] or tilt[i]:
            streak[i] += 1
        else:
            streak[i] = 0
        recover[i] = recover_after > 0 and streak[i] >= recover_after
        if recover[i]:
            nrec += 1
        origin[i, 0], origin[i, 1], origin[i, 2] = new_xy[i, 0], new_xy[i, 1], new_ground[i]
        yaw[i] = new_yaw[i]
    return nrec
