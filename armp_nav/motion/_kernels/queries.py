"""The navmesh and scene-surface queries of the planner step, compiled.

What ``NavMesh.height_at`` / ``snap_point`` / ``try_step`` and
``SurfaceHeights.below`` answer, for one point at a time inside the step's loops, on a
:class:`~.groups.NavView` / :class:`~.groups.SurfaceView` (the navmesh's own kernels do
the work); the ground mean of the ground samples; and the target constraint
(:func:`constrain`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from navmesh import kernels as _nk
from navmesh.kernels import MAX_Y_DELTA as _MAX_DZ
from navmesh.kernels import RAY_LIFT as _LIFT

FEET_SNAP = 0.5  # m: a foot off the navmesh takes the height of its nearest point this close
SURF_DIST = 1.0  # m: the feet's rays to the scene surface reach this far down


@njit(cache=True)
def nav_height(x, y, z, nav):
    """``NavMesh.height_at((x, y, z))`` on ``nav`` (``NavView.kd``): NaN off the navmesh."""
    ox, oy, cs, nx, ny, col_start, zs, cheb = nav
    s = _nk.locate1(x, y, z, _MAX_DZ, ox, oy, cs, nx, ny, col_start, zs)
    return zs[s] if s >= 0 else np.nan


@njit(cache=True)
def nav_snap(x, y, z, radius, nav, q, out, span):
    """``NavMesh.snap_point((x, y, z), radius)`` into out[0] (NaN none); q, out (1, 3), span (1,) scratch."""
    ox, oy, cs, nx, ny, col_start, zs, cheb = nav
    q[0, 0], q[0, 1], q[0, 2] = x, y, z
    _nk.snap(q, radius, _MAX_DZ, out, span, ox, oy, cs, nx, ny, col_start, zs, cheb)


@njit(cache=True)
def off_mesh(h, x, y, zq, radius, fallback, nav, q, out, span):
    """A height ``h`` of a point (x, y) looked up near ``zq``: h if finite (on the navmesh),
    else the nearest navigable height within radius, else fallback."""
    if np.isfinite(h):
        return h
    nav_snap(x, y, zq, radius, nav, q, out, span)
    return out[0, 2] if np.isfinite(out[0, 2]) else fallback


@njit(cache=True)
def surface(h, x, y, ray_z, surf, q, z1):
    """The scene surface (``SurfaceView.buckets``) below (x, y, ray_z) within ``SURF_DIST``
    where a ray hits it, else h."""
    bx0, by0, bsize, bnx, bny, bstart, btri, tri, nrm = surf
    q[0, 0], q[0, 1], q[0, 2] = x, y, ray_z
    _nk.first_below(q, _LIFT, SURF_DIST, z1, bx0, by0, bsize, bnx, bny, bstart, btri, tri, nrm)
    return z1[0] if np.isfinite(z1[0]) else h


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
def constrain(anchor, b_xy, slide, margin, nv, clearance, out):
    """Targets ``b_xy (n, k, 2)`` world xy held on the navmesh ``nv`` (a
    :class:`~.groups.NavView`) from ``anchor (n, 3)``, into ``out``: what ``try_step``
    (``slide``) or ``try_step_no_sliding`` gives, with two shortcuts that skip it.

    A robot whose targets all lie within its anchor's clearance (distance to the
    navmesh boundary, less ``margin``) keeps them: inside that disc nothing can block or
    deflect a straight step. Failing that, a target on the navmesh whose own clearance
    disc overlaps the anchor's (``|a - b| < c_a + c_b - margin``) is reached unchanged
    too: the segment lies in the two boundary-free discs. The anchor's clearance is
    cached in ``clearance`` (a :class:`~.groups.Clearance`) and queried again only when
    its lower bound (last clearance minus the anchor's motion since) gets too small."""
    n, k = b_xy.shape[0], b_xy.shape[1]
    ox, oy, cs, nx, ny, col_start, zs, _ = nv.kd
    col, lk = nv.links
    obx, oby, bsize, nbx, nby, bstart, ea, eb, ez, cheb = nv.obstacles
    has_boundary, agent_height, max_r = nv.has_boundary, nv.agent_height, nv.max_r
    clear, clear_at = clearance.clear, clearance.clear_at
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
            on_nav = _nk.locate1(bx, by, az, _MAX_DZ, ox, oy, cs, nx, ny, col_start, zs) >= 0
            dx, dy = bx - ax, by - ay
            if on_nav and np.sqrt(dx * dx + dy * dy) + margin < clear[i] + cb:
                continue
            pa[0, 0], pa[0, 1], pa[0, 2] = ax, ay, az
            pb[0, 0], pb[0, 1], pb[0, 2] = bx, by, az
            _nk.move(pa, pb, slide, _MAX_DZ, res, ox, oy, cs, nx, ny, col_start, zs, col, lk)
            out[i, j, 0], out[i, j, 1] = res[0, 0], res[0, 1]

