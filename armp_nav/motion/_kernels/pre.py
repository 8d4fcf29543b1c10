"""Steps 1-3 of the planner step, compiled: the command's target held on the navmesh,
blended with the network's prediction, the trajectory window, terrain heights and
forward probes, packed into the network's input. Also the velocity command's target.

Each kernel mirrors a stretch of :meth:`armp_nav.motion.planner.ARMP.step` and says
which; the groups it takes are :mod:`.groups`'. Block offsets into the input come from
:mod:`armp_nav.motion.features` (``StepLayout.in_off``), never written here.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from armp_nav.motion._kernels.groups import StepConfig, StepInputs, StepLayout, NavView, Targets, planner_state
from armp_nav.motion._kernels.queries import constrain, nav_height, off_mesh


@njit(cache=True)
def traj_inputs(robots, window, tgt, inp, slots, sm, cfg, lay):
    """Steps 1-3 of ``ARMP.step``: the constrained target's (``inp.target``) velocities
    (finite differences where the navmesh moved a sample), the blend with the prediction
    (``window``; ``cfg.blend_w`` (3, F) the weights z^sigma of pos, dir, vel), the past
    samples from the history (``slots (6,)`` its slots, ``sm (6, SMOOTH_FRAMES)`` those
    averaged into each velocity) and the terrain sample points. Fills ``inp.pos``,
    ``dirs``, ``vel`` (n, K, 2) and ``pts`` (n, K, L, 2)."""
    origin = robots.origin
    t_pos, t_yaw, t_vel = tgt.pos, tgt.yaw, tgt.vel
    c_pos, pos, dirs, vel, pts = inp.target, inp.pos, inp.dirs, inp.vel, inp.pts
    pred_pos, pred_dir, pred_vel = window.pred_pos, window.pred_dir, window.pred_vel
    hist_xy, hist_yaw, hist_vel = window.hist_xy, window.hist_yaw, window.hist_vel
    w, dz, lateral = cfg.blend_w, lay.dz, lay.lateral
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
def pack_input(robots, inp, off):
    """``encode_state`` + ``traj_blocks`` + ``INPUT.pack`` into ``inp.X (n, layout size)``
    (``off`` = ``StepLayout.in_off``); ``inp.probes (n, P)`` the forward probes' terrain
    heights (P = 0: a layout without them)."""
    X, pos, dirs, vel, h, ph = inp.X, inp.pos, inp.dirs, inp.vel, inp.terrain, inp.probes
    origin, yaw = robots.origin, robots.yaw
    base_pos, base_rot, base_vel, base_angvel = robots.base_pos, robots.base_rot, robots.base_vel, robots.base_angvel
    feet_pos, feet_vel, contacts = robots.feet_pos, robots.feet_vel, robots.contacts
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


@njit(cache=True)
def network_input(robots, window, tgt, inp, slots, sm, cfg, lay, nv):
    """Steps 2-3 of ``ARMP.step``: :func:`traj_inputs`, the terrain heights under the
    samples (navmesh; samples in its eroded margin take the nearest navigable height
    within ``cfg.snap_r``, else the frame's own; no navmesh: the frame's plane), the forward
    probes at ``lay.probe`` m ahead on the heading line (each looked up near the
    previous probe's height, so that a flight of stairs is followed up or down beyond the
    navmesh's layer tolerance; off the navmesh -- a wall, its eroded margin -- the
    previous probe's, as if the ground went on) and :func:`pack_input`."""
    traj_inputs(robots, window, tgt, inp, slots, sm, cfg, lay)
    origin, yaw = robots.origin, robots.yaw
    pts, h, ph = inp.pts, inp.terrain, inp.probes
    snap_r, has_nav, nav, probe = cfg.snap_r, nv.has_nav, nv.kd, lay.probe
    q, out, span = np.empty((1, 3)), np.empty((1, 3)), np.empty(1, np.int64)
    for i in range(pts.shape[0]):
        zq = origin[i, 2]
        for k in range(pts.shape[1]):
            for j in range(pts.shape[2]):
                if has_nav:
                    x, y = pts[i, k, j, 0], pts[i, k, j, 1]
                    h[i, k, j] = off_mesh(nav_height(x, y, zq, nav), x, y, zq, snap_r, zq, nav, q, out, span)
                else:
                    h[i, k, j] = zq
        c, s = np.cos(yaw[i]), np.sin(yaw[i])
        zp = zq
        for p in range(probe.shape[0]):
            if has_nav:
                x, y = origin[i, 0] + probe[p] * c, origin[i, 1] + probe[p] * s
                hp = nav_height(x, y, zp, nav)
                if np.isfinite(hp):
                    zp = hp
            ph[i, p] = zp
    pack_input(robots, inp, lay.in_off)


@njit(cache=True)
def pre_step(state, inputs, targets, slots, sm, cfg, lay, nav):
    """Steps 1-3 of ``ARMP.step``, from the planner's state ``state`` (a
    :class:`~.groups.PlannerState`) and the command's ``targets`` into ``inputs`` (all
    groups as plain tuples, :func:`~.groups.args`): the target held on the navmesh
    (:func:`~.queries.constrain`), then :func:`network_input` (blend, features, terrain
    heights, the input vector ``StepInputs.X``)."""
    st = planner_state(state)
    inp, tgt, cfg, lay, nv = StepInputs(*inputs), Targets(*targets), StepConfig(*cfg), StepLayout(*lay), NavView(*nav)
    if nv.has_nav:
        constrain(st.robots.anchor, tgt.pos, cfg.slide, cfg.margin, nv, st.clearance, inp.target)
    else:
        inp.target[:] = tgt.pos
    network_input(st.robots, st.window, tgt, inp, slots, sm, cfg, lay, nv)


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

