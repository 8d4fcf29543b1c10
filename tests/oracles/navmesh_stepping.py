"""Moving along the navmesh surface: Habitat's ``try_step`` (slide along the boundary)
and ``try_step_no_sliding`` (stop at the boundary), batched.

A move from ``a`` to ``b`` is walked in sub-steps shorter than half a cell, so each
sub-step crosses at most one cell edge per axis.  Crossing an edge is allowed only
through a span link (the same links the bake made: climbable rise, enough head
room), so a result can never pass through a wall or drop off a ledge.  Where a
sub-step is blocked:

* sliding: the blocked axis is clamped to the cell edge and the free axis keeps its
  motion, so against a wall the tangential component survives (Detour's
  ``moveAlongSurface`` on an axis-aligned boundary gives the same point);
* no sliding: the point stops where the segment meets the boundary.

An unblocked move ends exactly at ``b``'s xy.  The returned z is the surface height
of the span the point ends on.

:class:`~navmesh.NavMesh` answers through the compiled :func:`navmesh._kernels.move`
and :func:`navmesh._kernels.segments`: :func:`move_one` and :func:`segment_clear`
operation for operation, for batches of any size.  The functions here stay (in the
tests, not the package) as the readable statement of the rules and the kernels' oracle.
"""

from __future__ import annotations

import math

import numpy as np

from navmesh.heightfield import Grid

_EDGE_EPS = 1e-7  # how far inside a cell a clamped point is kept, in cells


def _edge_crossing(cur: np.ndarray, step: np.ndarray, cell_lo: np.ndarray, cs: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For a sub-step ``cur -> cur + step`` starting inside the cell with lower corner
    ``cell_lo``: (crosses_x, crosses_y, t_x, t_y) with the fraction of the step at
    which each edge is met (inf when not crossed)."""
    nxt = cur + step
    rel = (nxt - cell_lo) / cs
    cross_x = (rel[:, 0] < 0) | (rel[:, 0] >= 1)
    cross_y = (rel[:, 1] < 0) | (rel[:, 1] >= 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ex = np.where(step[:, 0] > 0, cell_lo[:, 0] + cs, cell_lo[:, 0])
        ey = np.where(step[:, 1] > 0, cell_lo[:, 1] + cs, cell_lo[:, 1])
        tx = np.where(cross_x, (ex - cur[:, 0]) / step[:, 0], np.inf)
        ty = np.where(cross_y, (ey - cur[:, 1]) / step[:, 1], np.inf)
    return cross_x, cross_y, tx, ty


def move_along_surface(
    grid: Grid,
    col: np.ndarray,
    z: np.ndarray,
    links: np.ndarray,
    start_span: np.ndarray,
    a_xy: np.ndarray,
    b_xy: np.ndarray,
    slide: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """Walk each query from ``a_xy`` (inside span ``start_span``) toward ``b_xy``.

    grid, col, z, links : the navmesh's spans (see :mod:`navmesh.heightfield`).
    start_span : (n,) int, span containing each start (must be >= 0).
    a_xy, b_xy : (n, 2) float world xy.
    Returns (end xy (n, 2), end span (n,)).
    """
    cs = grid.cell_size
    origin = np.asarray(grid.origin)
    nx = grid.nx
    n = len(start_span)
    delta = b_xy - a_xy
    length = np.abs(delta).max(axis=1) if n else np.zeros(0)
    h = 0.45 * cs
    nsteps = np.maximum(1, np.ceil(length / h).astype(np.int64))
    step = delta / nsteps[:, None]
    cur = a_xy.astype(np.float64).copy()
    span = start_span.astype(np.int64).copy()
    blocked = np.zeros(n, dtype=bool)
    stopped = np.zeros(n, dtype=bool)
    remaining = nsteps.copy()
    active = np.nonzero(remaining > 0)[0]
    lo_eps = _EDGE_EPS * cs
    while active.size:
        c = cur[active]
        sp = span[active]
        st = step[active].copy()
        cl = col[sp]
        cell_lo = np.stack([origin[0] + (cl % nx) * cs, origin[1] + (cl // nx) * cs], axis=1)
        cross_x, cross_y, tx, ty = _edge_crossing(c, st, cell_lo, cs)
        dir_x = np.where(st[:, 0] > 0, 0, 2)
        dir_y = np.where(st[:, 1] > 0, 1, 3)
        lx = links[sp, dir_x]
        ly = links[sp, dir_y]
        # full move: through x then y, or y then x, in the order the edges are met
        x_first = tx <= ty
        via_x = np.where(lx >= 0, links[np.maximum(lx, 0), dir_y], -1)
        via_y = np.where(ly >= 0, links[np.maximum(ly, 0), dir_x], -1)
        both = cross_x & cross_y
        target = np.where(
            both,
            np.where(x_first, via_x, via_y),
            np.where(cross_x, lx, np.where(cross_y, ly, sp)),
        )
        ok = target >= 0
        new_c = c + st
        new_sp = np.where(ok, target, sp)
        bad = ~ok
        if bad.any():
            bi = np.nonzero(bad)[0]
            blocked[active[bi]] = True
            cb = c[bi]
            sb = st[bi]
            lo = cell_lo[bi]
            if slide:
                # x-only move, then y-only move from wherever x left us
                px = cb.copy()
                spx = sp[bi].copy()
                mx = cross_x[bi]
                lxb = lx[bi]
                can_x = ~mx | (lxb >= 0)
                px[:, 0] = np.where(
                    can_x,
                    cb[:, 0] + sb[:, 0],
                    np.clip(cb[:, 0] + sb[:, 0], lo[:, 0] + lo_eps, lo[:, 0] + cs - lo_eps),
                )
                spx = np.where(mx & can_x, lxb, spx)
                clx = col[spx]
                lo2 = np.stack([origin[0] + (clx % nx) * cs, origin[1] + (clx // nx) * cs], axis=1)
                ny_ = cb[:, 1] + sb[:, 1]
                rel_y = (ny_ - lo2[:, 1]) / cs
                my = (rel_y < 0) | (rel_y >= 1)
                dy = np.where(sb[:, 1] > 0, 1, 3)
                lyb = links[spx, dy]
                can_y = ~my | (lyb >= 0)
                px[:, 1] = np.where(can_y, ny_, np.clip(ny_, lo2[:, 1] + lo_eps, lo2[:, 1] + cs - lo_eps))
                spx = np.where(my & can_y, lyb, spx)
                new_c[bi] = px
                new_sp[bi] = spx
            else:
                t_hit = np.minimum(tx[bi], ty[bi])
                # the first edge met may itself be passable (diagonal case): walk to the
                # second edge then; otherwise stop at the first
                first_ok = np.where(tx[bi] <= ty[bi], lx[bi] >= 0, ly[bi] >= 0) & cross_x[bi] & cross_y[bi]
                t_stop = np.where(first_ok, np.maximum(tx[bi], ty[bi]), t_hit)
                p = cb + np.clip(t_stop, 0.0, 1.0)[:, None] * sb
                sp_stop = np.where(first_ok, np.where(tx[bi] <= ty[bi], lx[bi], ly[bi]), sp[bi])
                cl2 = col[sp_stop]
                lo2 = np.stack([origin[0] + (cl2 % nx) * cs, origin[1] + (cl2 // nx) * cs], axis=1)
                p = np.clip(p, lo2 + lo_eps, lo2 + cs - lo_eps)
                new_c[bi] = p
                new_sp[bi] = sp_stop
                stopped[active[bi]] = True
        cur[active] = new_c
        span[active] = new_sp
        remaining[active] -= 1
        active = active[(remaining[active] > 0) & ~stopped[active]]
    clean = ~blocked
    cur[clean] = b_xy[clean]
    return cur, span


def segment_clear(
    grid: Grid, col: np.ndarray, links: np.ndarray, start_span: np.ndarray, a_xy: np.ndarray, b_xy: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Whether the straight segment ``a -> b`` stays on the navmesh (the same answer as
    :func:`move_along_surface` without sliding reaching ``b``), by walking the cell
    edges it crosses in order (a DDA over the grid, one link lookup per crossing).

    Returns (clear (n,) bool, span containing b (n,), -1 where not clear).
    """
    cs = grid.cell_size
    ox, oy = grid.origin
    nx = grid.nx
    n = len(start_span)
    span = start_span.astype(np.int64).copy()
    ok = np.ones(n, dtype=bool)
    d = b_xy - a_xy
    ix = (col[span] % nx).astype(np.int64)
    iy = (col[span] // nx).astype(np.int64)
    dir_x = np.where(d[:, 0] > 0, 0, 2)
    dir_y = np.where(d[:, 1] > 0, 1, 3)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_x = np.where(d[:, 0] != 0, 1.0 / d[:, 0], np.inf)
        inv_y = np.where(d[:, 1] != 0, 1.0 / d[:, 1], np.inf)
        # parameter of the next vertical / horizontal grid line, and the step between lines
        next_x = np.where(d[:, 0] > 0, ox + (ix + 1) * cs, ox + ix * cs)
        next_y = np.where(d[:, 1] > 0, oy + (iy + 1) * cs, oy + iy * cs)
        tx = np.where(d[:, 0] != 0, (next_x - a_xy[:, 0]) * inv_x, np.inf)
        ty = np.where(d[:, 1] != 0, (next_y - a_xy[:, 1]) * inv_y, np.inf)
        dtx = np.abs(cs * inv_x)
        dty = np.abs(cs * inv_y)
    active = np.nonzero(np.minimum(tx, ty) < 1.0)[0]
    while active.size:
        take_x = tx[active] <= ty[active]
        dirs = np.where(take_x, dir_x[active], dir_y[active])
        nb = links[span[active], dirs]
        blocked = nb < 0
        ok[active[blocked]] = False
        go = active[~blocked]
        gx = take_x[~blocked]
        span[go] = nb[~blocked]
        tx[go[gx]] += dtx[go[gx]]
        ty[go[~gx]] += dty[go[~gx]]
        active = go[np.minimum(tx[go], ty[go]) < 1.0]
    return ok, np.where(ok, span, -1)


def move_one(
    grid: Grid, col: np.ndarray, links: np.ndarray, span: int, a: tuple[float, float], b: tuple[float, float], slide: bool
) -> tuple[float, float, int]:
    """:func:`move_along_surface` for one query in plain Python floats (the same
    sub-steps and rules, so the same answer; ~30x faster than numpy for n = 1).
    ``col`` (S,) and ``links`` (S, 4) may be arrays or (faster) plain lists."""
    cs = grid.cell_size
    ox, oy = grid.origin
    nx = grid.nx
    eps = _EDGE_EPS * cs
    dx, dy = float(b[0] - a[0]), float(b[1] - a[1])
    n = max(1, math.ceil(max(abs(dx), abs(dy)) / (0.45 * cs)))
    sx, sy = dx / n, dy / n
    x, y = float(a[0]), float(a[1])
    s = int(span)
    blocked = False
    dir_x = 0 if sx > 0 else 2
    dir_y = 1 if sy > 0 else 3
    for _ in range(n):
        c = int(col[s])
        lx0 = ox + (c % nx) * cs
        ly0 = oy + (c // nx) * cs
        nxp, nyp = x + sx, y + sy
        rx, ry = (nxp - lx0) / cs, (nyp - ly0) / cs
        cross_x = rx < 0 or rx >= 1
        cross_y = ry < 0 or ry >= 1
        # a zero step component that "crosses" (a point left on a cell edge by rounding)
        # meets that edge at once, as the batched version's -inf / nan compares
        tx = ((lx0 + cs if sx > 0 else lx0) - x) / sx if (cross_x and sx != 0) else (-math.inf if cross_x else math.inf)
        ty = ((ly0 + cs if sy > 0 else ly0) - y) / sy if (cross_y and sy != 0) else (-math.inf if cross_y else math.inf)
        lx = int(links[s][dir_x])
        ly = int(links[s][dir_y])
        if cross_x and cross_y:
            if tx <= ty:
                target = int(links[lx][dir_y]) if lx >= 0 else -1
            else:
                target = int(links[ly][dir_x]) if ly >= 0 else -1
        elif cross_x:
            target = lx
        elif cross_y:
            target = ly
        else:
            target = s
        if target >= 0:
            x, y, s = nxp, nyp, target
            continue
        blocked = True
        if slide:
            # x-only move, then y-only move from wherever x left us
            if not cross_x or lx >= 0:
                px = x + sx
                s2 = lx if cross_x else s
            else:
                px = min(max(x + sx, lx0 + eps), lx0 + cs - eps)
                s2 = s
            c2 = int(col[s2])
            ly0b = oy + (c2 // nx) * cs
            ny_ = y + sy
            rel_y = (ny_ - ly0b) / cs
            my = rel_y < 0 or rel_y >= 1
            lyb = int(links[s2][dir_y])
            if not my or lyb >= 0:
                py = ny_
                s2 = lyb if my else s2
            else:
                py = min(max(ny_, ly0b + eps), ly0b + cs - eps)
            x, y, s = px, py, s2
        else:
            first_ok = (lx >= 0 if tx <= ty else ly >= 0) and cross_x and cross_y
            t_stop = max(tx, ty) if first_ok else min(tx, ty)
            t_stop = min(max(t_stop, 0.0), 1.0)
            px, py = x + t_stop * sx, y + t_stop * sy
            s2 = (lx if tx <= ty else ly) if first_ok else s
            c2 = int(col[s2])
            lx2 = ox + (c2 % nx) * cs
            ly2 = oy + (c2 // nx) * cs
            x = min(max(px, lx2 + eps), lx2 + cs - eps)
            y = min(max(py, ly2 + eps), ly2 + cs - eps)
            s = s2
            break
    if not blocked:
        x, y = float(b[0]), float(b[1])
    return x, y, s
