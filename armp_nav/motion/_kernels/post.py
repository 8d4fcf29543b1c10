"""Steps 4-6 of the planner step, compiled: from the network's output to the next frame.

The frame-jump guard and the next frame (:func:`next_frame`), its ground from the
navmesh and the scene surface, the height / tilt / reach guards (:func:`guard_state`),
the displayed frame -- stance feet locked and on the terrain, the stairs' trunk lift,
leg IK (:func:`display`) -- the prediction into the world (:func:`advance`) and the
guard's bookkeeping (:func:`post_step`). Each kernel mirrors a stretch of
:meth:`armp_nav.motion.planner.ARMP.step` and says which; the groups it takes are
:mod:`.groups`'. Output block offsets come from ``StepLayout.out_off``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from armp_nav.motion._kernels.groups import (
    LegModel, NavView, NextFrame, StepConfig, StepLayout, SurfaceView, planner_state,
)
from armp_nav.motion._kernels.legs import leg_ik, quat_of, reach_or_pull, to_body
from armp_nav.motion._kernels.queries import FEET_SNAP, mean_ground, nav_height, nav_snap, off_mesh, surface
from armp_nav.motion._kernels.toes import TOE_DIRS, clear_toes, toe_reach

_G_NAN, _G_STEP, _G_HEIGHT, _G_TILT, _G_REACH, _G_RECOVER, _G_RESTEP = range(7)  # planner.GUARD_KINDS order


@njit(cache=True)
def next_frame(Y, off, cfg, lay, robots, disp, nf):
    """Step 4-5 of ``ARMP.step`` up to the ground query: the frame-jump guard on the
    network's delta (``nf.big``, in place in Y), the next frame (``nf.new_xy``,
    ``new_yaw``), the world state decoded in it into ``robots`` (heights still relative
    to its ground, contacts clipped), foot locking and re-steps against the displayed
    frame ``disp`` (``nf.lock``, ``restep``, ``shown``, ``disp_xy``), and the ground
    query points ``nf.qxy (n, G + 4, 2)`` at heights ``qz`` (plane ``qplane``): the G
    ground samples on the new heading line, then the displayed feet."""
    origin, yaw = robots.origin, robots.yaw
    max_step, max_dyaw, contact_threshold = cfg.max_step, cfg.max_dyaw, cfg.contact_threshold
    foot_lock, lock_release = cfg.foot_lock, cfg.lock_release
    prev_feet, prev_contacts, ground_samples = disp.feet, disp.contacts, lay.ground_samples
    big, new_xy, new_yaw = nf.big, nf.new_xy, nf.new_yaw
    base_pos, base_rot, base_vel, base_angvel = robots.base_pos, robots.base_rot, robots.base_vel, robots.base_angvel
    feet_pos, feet_vel, contacts = robots.feet_pos, robots.feet_vel, robots.contacts
    lock, restep, shown, disp_xy, qxy, qz, qplane = nf.lock, nf.restep, nf.shown, nf.disp_xy, nf.qxy, nf.qz, nf.qplane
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
def guard_state(nf, cfg, legs, robots, prev_feet):
    """Step 5 of ``ARMP.step`` after the ground query (``nf.new_ground``): heights onto
    the new ground, the base height and tilt guards (``nf.out_h``, ``tilt``), the reach
    guard on the network's own feet (pulled back toward the nominal stance, world feet
    in ``robots`` updated; ``nf.ok``, ``hit``), the displayed feet's xy (``nf.feet``,
    locked ones held at ``prev_feet``) and which feet the reach guard moved off their
    queried xy (``nf.moved``)."""
    new_ground, new_yaw, h_lo, h_hi, cos_tilt = nf.new_ground, nf.new_yaw, cfg.h_lo, cfg.h_hi, cfg.cos_tilt
    base_pos, base_rot, base_vel, base_angvel = robots.base_pos, robots.base_rot, robots.base_vel, robots.base_angvel
    feet_pos, lock, disp_xy = robots.feet_pos, nf.lock, nf.disp_xy
    out_h, tilt, ok, hit, feet, moved = nf.out_h, nf.tilt, nf.ok, nf.hit, nf.feet, nf.moved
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
        allok = reach_or_pull(feet_pos, base_pos, base_rot, i, body, okr, legs)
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
def display(nf, cfg, legs, robots, disp, toes, surf):
    """Step 6 of ``ARMP.step``: displayed feet ``nf.feet`` on the terrain ``nf.fg``
    (stance on it, swing above it, re-steps lifted), the trunk lift (stairs: at least
    ``cfg.min_clear`` above the highest stance foot's ground, within the stance legs'
    reach, rate-limited; updates ``disp.lift``), the leg IK of the displayed frame (feet
    IK cannot reach pulled back, shown as re-steps; ``nf.dok``), swing toes lifted clear
    of edges they would reach into (``toes``: a scene surface ``surf`` and
    ``ARMPConfig.toe_clearance``; :func:`~.toes.toe_reach`) and the trunk quaternion,
    into ``disp.base``, ``joints``, ``quat``. Returns whether any display foot was pulled."""
    fg, shown, restep, ok, feet, dok = nf.fg, nf.shown, nf.restep, nf.ok, nf.feet, nf.dok
    base_pos, base_rot = robots.base_pos, robots.base_rot
    lift, dbase, joints, quat = disp.lift, disp.base, disp.joints, disp.quat
    foot_radius, hip, l1, l2, l3 = legs.foot_radius, legs.hip, legs.l1, legs.l2, legs.l3
    restep_lift, min_clear, lift_rate, folded, ray_above = (cfg.restep_lift, cfg.min_clear, cfg.lift_rate, cfg.folded,
                                                            cfg.ray_above)
    n = fg.shape[0]
    far = (0.95 * (l2 + l3)) ** 2 + l1 * l1
    near = (folded * (l2 + l3)) ** 2 + l1 * l1
    body = np.empty((1, 4, 3))
    okr = np.empty(4, np.bool_)
    hxyz = np.empty(3)
    anyp = False
    q, z1, dirs = np.empty((1, 3)), np.empty(1), np.empty(TOE_DIRS)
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
        allok = reach_or_pull(feet, dbase, base_rot, i, body, okr, legs)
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
                up = toe_reach(feet[i, leg, 0], feet[i, leg, 1], feet[i, leg, 2], foot_radius,
                               dbase[i, 2] + ray_above, surf, q, z1, dirs)
                if up > feet[i, leg, 2]:
                    feet[i, leg, 2] = up + 1e-3
                    to_body(feet, dbase, base_rot, i, leg, body)  # what the IK below reads
        for leg in range(4):
            q0, q1, q2, _ = leg_ik(body[0, leg, 0], body[0, leg, 1], body[0, leg, 2], leg, legs)
            joints[i, 3 * leg], joints[i, 3 * leg + 1], joints[i, 3 * leg + 2] = q0, q1, q2
        quat_of(base_rot, i, quat[i])
    return anyp

@njit(cache=True)
def advance(Y, off, nf, robots, window, slot):
    """End of ``ARMP.step``: the network's predicted future into the world (``window``;
    next frame, directions renormalised), the history slot ``slot``, the navigable
    anchor (``robots.anchor``)."""
    new_xy, new_yaw, new_ground, anchor_new = nf.new_xy, nf.new_yaw, nf.new_ground, nf.anchor_new
    centre_ok, snapped, base_vel, anchor = nf.centre_ok, nf.snapped, robots.base_vel, robots.anchor
    pred_pos, pred_dir, pred_vel = window.pred_pos, window.pred_dir, window.pred_vel
    hist_xy, hist_yaw, hist_vel = window.hist_xy, window.hist_yaw, window.hist_vel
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


@njit(cache=True)
def next_state(Y, st, nf, cfg, lay, legs, nv, sv, slot):
    """Steps 4-6 of ``ARMP.step`` after the network, on the planner state ``st``:
    :func:`next_frame`, the new frame's ground (navmesh heights under the ground samples
    and the displayed feet: ground samples off the navmesh take the nearest navigable
    height within ``cfg.snap_r`` else are unknown, feet within ``FEET_SNAP`` else the
    frame's ground; the anchor snapped when the base itself is off), the scene surface
    under the feet, :func:`guard_state`, the terrain of feet the reach guard moved,
    the toe clearance, :func:`display` and :func:`advance`. Returns whether any
    display foot was pulled back."""
    robots, disp = st.robots, st.display
    off, ground_samples, centre = lay.out_off, lay.ground_samples, lay.centre
    snap_r, ray_above, toes = cfg.snap_r, cfg.ray_above, cfg.toes
    has_nav, nav, has_surf, surf = nv.has_nav, nv.kd, sv.has_surf, sv.buckets
    origin, base_pos = robots.origin, robots.base_pos
    qxy, qz, qplane, new_xy, new_ground = nf.qxy, nf.qz, nf.qplane, nf.new_xy, nf.new_ground
    fg, anchor_new, centre_ok, snapped, feet, moved = nf.fg, nf.anchor_new, nf.centre_ok, nf.snapped, nf.feet, nf.moved
    n = Y.shape[0]
    ng = ground_samples.shape[0]
    next_frame(Y, off, cfg, lay, robots, disp, nf)
    q, out, span, z1 = np.empty((1, 3)), np.empty((1, 3)), np.empty(1, np.int64), np.empty(1)
    hg = np.empty((1, ng))
    g1 = np.empty(1)
    fb = np.empty(1)
    for i in range(n):
        oz = origin[i, 2]
        for g in range(ng):
            if has_nav:
                x, y = qxy[i, g, 0], qxy[i, g, 1]
                hg[0, g] = nav_height(x, y, qz[i, g], nav)
            else:
                hg[0, g] = qplane[i, g]
        centre_ok[i] = np.isfinite(hg[0, centre])
        anchor_new[i, 0], anchor_new[i, 1], anchor_new[i, 2] = new_xy[i, 0], new_xy[i, 1], 0.0
        if has_nav:
            for g in range(ng):
                hg[0, g] = off_mesh(hg[0, g], qxy[i, g, 0], qxy[i, g, 1], oz, snap_r, np.nan, nav, q, out, span)
            if not centre_ok[i]:
                nav_snap(new_xy[i, 0], new_xy[i, 1], oz, snap_r, nav, q, out, span)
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
                fg[i, leg] = off_mesh(nav_height(x, y, qz[i, ng + leg], nav), x, y, qz[i, ng + leg], FEET_SNAP,
                                       ng_i, nav, q, out, span)
            else:
                fg[i, leg] = qplane[i, ng + leg]
            if has_surf:
                fg[i, leg] = surface(fg[i, leg], x, y, base_pos[i, 2] + ng_i + ray_above, surf, q, z1)
    guard_state(nf, cfg, legs, robots, disp.feet)
    for i in range(n):
        for leg in range(4):
            if not moved[i, leg]:
                continue
            x, y, z = feet[i, leg, 0], feet[i, leg, 1], feet[i, leg, 2]
            if has_nav:
                v = off_mesh(nav_height(x, y, z, nav), x, y, z, FEET_SNAP, z, nav, q, out, span)
            else:
                v = new_ground[i]
            if has_surf:
                v = surface(v, x, y, base_pos[i, 2] + ray_above, surf, q, z1)
            fg[i, leg] = v
    if has_surf and toes:
        ray_z = np.empty(n)
        for i in range(n):
            ray_z[i] = base_pos[i, 2] + ray_above
        clear_toes(feet, fg, nf.shown, nf.lock, ray_z, legs.foot_radius, surf, q, z1)
    anyp = display(nf, cfg, legs, robots, disp, has_surf and toes, surf)
    advance(Y, off, nf, robots, st.window, slot)
    return anyp


@njit(cache=True)
def post_step(Y, bad, state, cfg, lay, legs, nav, surf, slot):
    """Steps 4-6 of ``ARMP.step`` (:func:`next_state`) on the planner's state ``state``
    (a :class:`~.groups.PlannerState`; all groups as plain tuples, :func:`~.groups.args`),
    then its bookkeeping: guard counts and this frame's events per robot (``bad (n,)``:
    rows of ``Y (n, n_out)`` whose network output was not finite and was replaced), the
    streak of severe corrections, the reach-guarded / locked feet, and the new frame
    committed into the state. Returns how many robots reached ``cfg.recover_after``
    severe frames in a row (marked in ``GuardState.recover``; 0 disables)."""
    st = planner_state(state)
    cfg, lay, legs, nv, sv = StepConfig(*cfg), StepLayout(*lay), LegModel(*legs), NavView(*nav), SurfaceView(*surf)
    robots, disp, gs = st.robots, st.display, st.guard
    origin, yaw = robots.origin, robots.yaw
    disp_feet, disp_contacts, reach_guarded, locked = disp.feet, disp.contacts, disp.reach_guarded, disp.locked
    guard, events, streak, recover, recover_after = gs.counts, gs.events, gs.streak, gs.recover, cfg.recover_after
    n = Y.shape[0]
    ng4 = lay.ground_samples.shape[0] + 4
    nf = NextFrame(big=np.empty(n, np.bool_), new_xy=np.empty((n, 2)), new_yaw=np.empty(n), new_ground=np.empty(n),
                   lock=np.empty((n, 4), np.bool_), restep=np.empty((n, 4), np.bool_), shown=np.empty((n, 4), np.bool_),
                   disp_xy=np.empty((n, 4, 2)), qxy=np.empty((n, ng4, 2)), qz=np.empty((n, ng4)),
                   qplane=np.empty((n, ng4)), out_h=np.empty(n, np.bool_), tilt=np.empty(n, np.bool_),
                   ok=np.empty((n, 4), np.bool_), hit=np.empty(n, np.bool_), feet=np.empty((n, 4, 3)),
                   fg=np.empty((n, 4)), moved=np.empty((n, 4), np.bool_), dok=np.empty((n, 4), np.bool_),
                   anchor_new=np.empty((n, 3)), centre_ok=np.empty(n, np.bool_), snapped=np.zeros(n, np.bool_))
    next_state(Y, st, nf, cfg, lay, legs, nv, sv, slot)
    big, out_h, tilt, hit, ok, dok = nf.big, nf.out_h, nf.tilt, nf.hit, nf.ok, nf.dok
    lock, restep, shown, feet, new_xy, new_yaw, new_ground = (nf.lock, nf.restep, nf.shown, nf.feet, nf.new_xy,
                                                              nf.new_yaw, nf.new_ground)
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
