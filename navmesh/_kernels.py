"""Compiled (numba) kernels behind the navmesh's point queries.

Each kernel answers a whole batch in one call, so a query costs one dispatch plus
its per-point work.  They reproduce the pure numpy / plain-float code they replaced
(kept in the tests, ``tests/oracles/navmesh_reference``) operation for operation, so the answers are the
same to the last bit:

* code that was numpy squares with ``x * x`` and takes ``math.sqrt``;
* code that was plain Python floats squares and roots with ``pow`` (Python's
  ``x ** 2`` and ``x ** 0.5`` are libm's ``pow``, which is not always the correctly
  rounded ``x * x`` / ``sqrt``), so those exponents come in at run time (``prm``
  arrays) where numba cannot fold them into ``x * x`` / ``sqrt``;
* Python's ``min`` / ``max`` keep their first argument on ties.

The nearest-point searches (``snap``, ``obstacle_distance``) are exact grid ring
searches: a cell or block is skipped only when its box is farther than the best
answer found, and the search stops when no unsearched ring can be nearer.

Kernels are compiled on first use and cached on disk (``cache=True``); there are
few of them, each taking the navmesh arrays it needs as arguments (the fields of the
views in :mod:`navmesh.kernels`, which is how code outside this package reaches them).
The module is one idea -- the compiled queries -- and so stays one file.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_JIT = dict(cache=True, nogil=True, error_model="numpy")  # IEEE division (x / 0 -> inf / nan), as numpy
_HELPER = dict(nogil=True, error_model="numpy")

#: the box test of the ring searches gives this much slack (m) against rounding
_SLACK = 1e-9


@numba.njit(**_JIT)
def all_finite(a):
    """Whether every entry of the (n, 3) array is finite."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not math.isfinite(a[i, j]):
                return False
    return True


@numba.njit(**_JIT)
def longest_xy(pa, pb):
    """(row, length) of the longest xy distance between rows of pa and pb (n, 3); (-1, 0) for n = 0."""
    best, at = 0.0, -1
    for i in range(pa.shape[0]):
        dx, dy = pb[i, 0] - pa[i, 0], pb[i, 1] - pa[i, 1]
        d = math.sqrt(dx * dx + dy * dy)
        if at < 0 or d > best:
            best, at = d, i
    return at, best


@numba.njit(**_HELPER)
def _cell(v, o, cs, n):
    """Cell index of coordinate v on an axis of n cells, -1 outside (as floor((v - o) / cs))."""
    f = math.floor((v - o) / cs)
    if f >= 0.0 and f < n:
        return int(f)
    return -1


@numba.njit(**_HELPER)
def _locate1(x, y, z, max_dz, ox, oy, cs, nx, ny, col_start, zs):
    """Span under (x, y) whose surface is nearest z within max_dz (the first of equals), -1 none."""
    ix = _cell(x, ox, cs, nx)
    iy = _cell(y, oy, cs, ny)
    best = -1
    if ix >= 0 and iy >= 0:
        c = iy * nx + ix
        best_dz = math.inf
        for j in range(col_start[c], col_start[c + 1]):
            dz = abs(zs[j] - z)
            if dz <= max_dz and dz < best_dz:
                best = j
                best_dz = dz
    return best


@numba.njit(**_JIT)
def locate(pts, max_dz, span_out, h_out, nav_out, ox, oy, cs, nx, ny, col_start, zs):
    """Locate each point (n, 3) on its span (:func:`_locate1`): span_out (n,) the span,
    -1 none; h_out (n,) its surface height, NaN none; nav_out (n,) bool whether there is
    one.  An output of length 0 is not written.  Returns the height of point 0 (NaN none)."""
    first = np.nan
    for i in range(pts.shape[0]):
        s = _locate1(pts[i, 0], pts[i, 1], pts[i, 2], max_dz, ox, oy, cs, nx, ny, col_start, zs)
        h = zs[s] if s >= 0 else np.nan
        if i == 0:
            first = h
        if span_out.shape[0]:
            span_out[i] = s
        if h_out.shape[0]:
            h_out[i] = h
        if nav_out.shape[0]:
            nav_out[i] = s >= 0
    return first


@numba.njit(**_HELPER)
def _ring_start(x, y, ox, oy, size, nbx, nby, cheb):
    """Where a ring search over a grid of nbx x nby cells of ``size`` m starts for (x, y).

    Returns (virtual cell vx, vy of the point, possibly off the grid; first ring that can
    hold an item; last ring that touches the grid), or a first ring above the last (no
    search) when the point is more than 1e15 cells off the grid.
    """
    fx = math.floor((x - ox) / size)
    fy = math.floor((y - oy) / size)
    off = max(0.0, -fx, fx - (nbx - 1), -fy, fy - (nby - 1))  # Chebyshev distance to the grid, in cells
    if off > 1e15:
        return 0, 0, 1, 0
    vx, vy = int(fx), int(fy)
    cx = min(max(vx, 0), nbx - 1)
    cy = min(max(vy, 0), nby - 1)
    d = int(off)
    r0 = max(d, cheb[cy * nbx + cx] - d)  # cheb: Chebyshev distance to the nearest non-empty cell
    r1 = max(vx, nbx - 1 - vx, vy, nby - 1 - vy)
    return vx, vy, r0, r1


@numba.njit(**_JIT)
def snap(pts, max_r, max_dz, out, span, ox, oy, cs, nx, ny, col_start, zs, cheb):
    """Nearest navigable point (out (n, 3), NaN none; span (n,), -1 none) of each point.

    A point located on a span (within max_dz) keeps its xy on that surface; any other
    gets the nearest point of any cell (its square shrunk by 1e-6 of a cell) at that
    cell's surface height, by 3D distance, if within max_r.  Equally near candidates:
    the one whose cell centre is nearer, then the lower span index.
    """
    n = pts.shape[0]
    h = 0.5 * cs
    eps = 1e-6 * cs
    empty = col_start[-1] == 0
    for i in range(n):
        x, y, z = pts[i, 0], pts[i, 1], pts[i, 2]
        out[i, 0] = out[i, 1] = out[i, 2] = np.nan
        span[i] = -1
        s = _locate1(x, y, z, max_dz, ox, oy, cs, nx, ny, col_start, zs)
        if s >= 0:
            out[i, 0] = x
            out[i, 1] = y
            out[i, 2] = zs[s]
            span[i] = s
            continue
        if empty:
            continue
        vx, vy, r0, r1 = _ring_start(x, y, ox, oy, cs, nx, ny, cheb)
        best, best_c, best_s = math.inf, math.inf, -1
        bx = by = bz = 0.0
        for r in range(r0, r1 + 1):
            lb = (r - 1) * cs - _SLACK  # every cell of ring r is at least this far in xy
            if lb > best or lb > max_r:
                break
            for iy in range(max(vy - r, 0), min(vy + r, ny - 1) + 1):
                full_row = iy == vy - r or iy == vy + r
                ix0 = max(vx - r, 0) if full_row else vx - r
                ix1 = min(vx + r, nx - 1) if full_row else vx + r
                step = 1 if full_row else max(2 * r, 1)
                for ix in range(ix0, ix1 + 1, step):
                    if ix < 0 or ix >= nx:
                        continue
                    c = iy * nx + ix
                    j0, j1 = col_start[c], col_start[c + 1]
                    if j1 == j0:
                        continue
                    cx = ox + (ix + 0.5) * cs
                    cy = oy + (iy + 0.5) * cs
                    qx = min(max(x, cx - h + eps), cx + h - eps)
                    qy = min(max(y, cy - h + eps), cy + h - eps)
                    dxy = (qx - x) * (qx - x) + (qy - y) * (qy - y)
                    if math.sqrt(dxy) > best:
                        continue
                    for j in range(j0, j1):
                        dz = zs[j] - z
                        qd = math.sqrt(dxy + dz * dz)
                        if qd <= best:
                            cd = (cx - x) * (cx - x) + (cy - y) * (cy - y) + dz * dz
                            if qd < best or cd < best_c or (cd == best_c and j < best_s):
                                best, best_c, best_s = qd, cd, j
                                bx, by, bz = qx, qy, zs[j]
        if best_s >= 0 and best <= max_r:
            out[i, 0] = bx
            out[i, 1] = by
            out[i, 2] = bz
            span[i] = best_s


@numba.njit(**_JIT)
def obstacle_distance(pts, max_r, max_dz, res, ox, oy, bsize, nbx, nby, bstart, ea, eb, ez, cheb):
    """Distance (n,) in xy from each point to the nearest boundary edge whose height is
    within max_dz of the point's, capped at max_r.

    Edges are bucketed by blocks of ``bsize`` m (``bstart`` CSR over block ids, ``cheb``
    the Chebyshev distance in blocks to the nearest non-empty block).  Writes ``res``
    (n,) when it is not empty; returns the distance of point 0.
    """
    n = pts.shape[0]
    first = np.nan
    for i in range(n):
        x, y, z = pts[i, 0], pts[i, 1], pts[i, 2]
        vx, vy, r0, r1 = _ring_start(x, y, ox, oy, bsize, nbx, nby, cheb)
        best = math.inf
        for r in range(r0, r1 + 1):
            lb = (r - 1) * bsize - _SLACK
            if lb > best or lb > max_r:
                break
            for iby in range(max(vy - r, 0), min(vy + r, nby - 1) + 1):
                full_row = iby == vy - r or iby == vy + r
                ibx0 = max(vx - r, 0) if full_row else vx - r
                ibx1 = min(vx + r, nbx - 1) if full_row else vx + r
                step = 1 if full_row else max(2 * r, 1)
                for ibx in range(ibx0, ibx1 + 1, step):
                    if ibx < 0 or ibx >= nbx:
                        continue
                    blk = iby * nbx + ibx
                    k0, k1 = bstart[blk], bstart[blk + 1]
                    if k1 == k0:
                        continue
                    x0 = ox + ibx * bsize
                    y0 = oy + iby * bsize
                    gx = max(x0 - x, 0.0, x - (x0 + bsize))
                    gy = max(y0 - y, 0.0, y - (y0 + bsize))
                    if math.sqrt(gx * gx + gy * gy) - _SLACK > best:
                        continue
                    for k in range(k0, k1):
                        if abs(ez[k] - z) <= max_dz:
                            ax, ay = ea[k, 0], ea[k, 1]
                            abx, aby = eb[k, 0] - ax, eb[k, 1] - ay
                            t = ((x - ax) * abx + (y - ay) * aby) / (abx * abx + aby * aby)
                            t = min(max(t, 0.0), 1.0)
                            qx = ax + t * abx - x
                            qy = ay + t * aby - y
                            d = math.sqrt(qx * qx + qy * qy)
                            if d < best:
                                best = d
        d = min(best, max_r)
        if i == 0:
            first = d
        if res.shape[0]:
            res[i] = d
    return first


# --------------------------------------------------------------------------- stepping


@numba.njit(**_HELPER)
def _pmin(a, b):  # Python's min(a, b)
    return b if b < a else a


@numba.njit(**_HELPER)
def _pmax(a, b):  # Python's max(a, b)
    return b if b > a else a


@numba.njit(**_JIT)
def move(pa, pb, slide, max_dz, out, ox, oy, cs, nx, ny, col_start, zs, col, links):
    """``try_step`` of each query (n, 3) into out (n, 3): the tests' oracle
    ``navmesh_stepping.move_one`` from the span under each start (within max_dz); a start
    off the navmesh is returned unchanged.  Sub-steps are shorter than half a cell; a
    sliding point that stops moving ends the walk (every further sub-step would repeat
    the last), so the work is bounded by the step's length and the walls it meets."""
    n = pa.shape[0]
    eps = 1e-7 * cs  # the oracle's _EDGE_EPS
    for i in range(n):
        out[i, 0], out[i, 1], out[i, 2] = pa[i, 0], pa[i, 1], pa[i, 2]
        s = _locate1(pa[i, 0], pa[i, 1], pa[i, 2], max_dz, ox, oy, cs, nx, ny, col_start, zs)
        if s < 0:
            continue
        x, y = pa[i, 0], pa[i, 1]
        dx, dy = pb[i, 0] - x, pb[i, 1] - y
        steps = max(1, math.ceil(_pmax(abs(dx), abs(dy)) / (0.45 * cs)))
        sx, sy = dx / steps, dy / steps
        blocked = False
        dir_x = 0 if sx > 0 else 2
        dir_y = 1 if sy > 0 else 3
        for _ in range(steps):
            c = col[s]
            lx0 = ox + (c % nx) * cs
            ly0 = oy + (c // nx) * cs
            nxp, nyp = x + sx, y + sy
            rx, ry = (nxp - lx0) / cs, (nyp - ly0) / cs
            cross_x = rx < 0 or rx >= 1
            cross_y = ry < 0 or ry >= 1
            if cross_x and sx != 0:
                tx = ((lx0 + cs if sx > 0 else lx0) - x) / sx
            else:
                tx = -math.inf if cross_x else math.inf
            if cross_y and sy != 0:
                ty = ((ly0 + cs if sy > 0 else ly0) - y) / sy
            else:
                ty = -math.inf if cross_y else math.inf
            lx = links[s, dir_x]
            ly = links[s, dir_y]
            if cross_x and cross_y:
                if tx <= ty:
                    target = links[lx, dir_y] if lx >= 0 else -1
                else:
                    target = links[ly, dir_x] if ly >= 0 else -1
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
                    px = _pmin(_pmax(x + sx, lx0 + eps), lx0 + cs - eps)
                    s2 = s
                c2 = col[s2]
                ly0b = oy + (c2 // nx) * cs
                ny_ = y + sy
                rel_y = (ny_ - ly0b) / cs
                my = rel_y < 0 or rel_y >= 1
                lyb = links[s2, dir_y]
                if not my or lyb >= 0:
                    py = ny_
                    if my:
                        s2 = lyb
                else:
                    py = _pmin(_pmax(ny_, ly0b + eps), ly0b + cs - eps)
                if px == x and py == y and s2 == s:
                    break  # stuck: every further sub-step is this same one (the work is bounded)
                x, y, s = px, py, s2
            else:
                first_ok = (lx >= 0 if tx <= ty else ly >= 0) and cross_x and cross_y
                t_stop = _pmax(tx, ty) if first_ok else _pmin(tx, ty)
                t_stop = _pmin(_pmax(t_stop, 0.0), 1.0)
                px, py = x + t_stop * sx, y + t_stop * sy
                s2 = (lx if tx <= ty else ly) if first_ok else s
                c2 = col[s2]
                lx2 = ox + (c2 % nx) * cs
                ly2 = oy + (c2 // nx) * cs
                x = _pmin(_pmax(px, lx2 + eps), lx2 + cs - eps)
                y = _pmin(_pmax(py, ly2 + eps), ly2 + cs - eps)
                s = s2
                break
        if not blocked:
            x, y = pb[i, 0], pb[i, 1]
        out[i, 0] = x
        out[i, 1] = y
        out[i, 2] = zs[s]


@numba.njit(**_JIT)
def segments(pa, pb, max_dz, start_dz, out, ox, oy, cs, nx, ny, col_start, zs, col, links):
    """``segments_navigable`` (n,) bool into out (unless empty): the DDA of
    the oracle's ``navmesh_stepping.segment_clear`` from the span under each start (within start_dz), then the
    end's surface within max_dz.  Returns the answer of segment 0."""
    n = pa.shape[0]
    first = False
    for i in range(n):
        if out.shape[0]:
            out[i] = False
        ax, ay = pa[i, 0], pa[i, 1]
        s = _locate1(ax, ay, pa[i, 2], start_dz, ox, oy, cs, nx, ny, col_start, zs)
        if s < 0:
            continue
        dx, dy = pb[i, 0] - ax, pb[i, 1] - ay
        c = col[s]
        ix, iy = c % nx, c // nx
        dir_x = 0 if dx > 0 else 2
        dir_y = 1 if dy > 0 else 3
        inv_x = 1.0 / dx if dx != 0 else math.inf
        inv_y = 1.0 / dy if dy != 0 else math.inf
        next_x = ox + (ix + 1) * cs if dx > 0 else ox + ix * cs
        next_y = oy + (iy + 1) * cs if dy > 0 else oy + iy * cs
        tx = (next_x - ax) * inv_x if dx != 0 else math.inf
        ty = (next_y - ay) * inv_y if dy != 0 else math.inf
        dtx = abs(cs * inv_x)
        dty = abs(cs * inv_y)
        ok = True
        # while np.minimum(tx, ty) < 1 (NaN stops it)
        while not (tx != tx or ty != ty) and (tx < 1.0 or ty < 1.0):
            take_x = tx <= ty
            nb = links[s, dir_x if take_x else dir_y]
            if nb < 0:
                ok = False
                break
            s = nb
            if take_x:
                tx += dtx
            else:
                ty += dty
        ok = ok and abs(zs[s] - pb[i, 2]) <= max_dz
        if i == 0:
            first = ok
        if out.shape[0]:
            out[i] = ok
    return first


# --------------------------------------------------------------------------- geodesic distance to a goal

# goal_query's inputs, packed to keep its call cheap (each array argument costs ~50 ns):
# prm (float64): the constants below, then the offsets of the pieces of I and F;
# I (int64): col_start | rect of each span | island of each span | gstart | portal neighbour;
# F (float64): span heights | rectangle boxes (R x [x0, x1, y0, y1]) | portals (E x [lo, hi, z0, dz]),
#   portals sorted by (rect * 4 + side, lo), gstart the CSR over those groups;
# crn (C, 7): corner x, y, z, goal distance, quadrant sx, sy, steady rect (-2: none);
# last (6,): valid, x, y, z, distance, rect of the previous finite answer.
_P_OX, _P_OY, _P_CS, _P_EPS, _P_TOL, _P_HALF, _P_TWO, _P_SLACK, _P_HAIR, _P_ONC = range(10)
_P_GX, _P_GY, _P_GZ, _P_GRECT, _P_ISLAND, _P_MAXDZ, _P_NX, _P_NY = range(10, 18)
_P_I = 18  # 5 offsets: end of col_start, rect, island, gstart, portal neighbour in I
_P_F = 23  # 3 offsets: end of heights, boxes, portals in F
PRM_SIZE = 26


@numba.njit(**_HELPER)
def _sx_locate(x, y, z, ox, oy, cs, nx, ny, col_start, zs, rect):
    """The oracle's ``ScalarIndex.locate`` (tests/oracles): the rectangle of the span nearest z
    within 0.5 m (the last of equals)."""
    ix = _cell(x, ox, cs, nx)
    iy = _cell(y, oy, cs, ny)
    if ix < 0 or iy < 0:
        return -1
    c = iy * nx + ix
    best, best_dz = -1, 0.5
    for s in range(col_start[c], col_start[c + 1]):
        dz = abs(zs[s] - z)
        if dz <= best_dz:
            best, best_dz = s, dz
    return rect[best] if best >= 0 else -1


@numba.njit(**_HELPER)
def _steady_rect(x, y, z, ox, oy, cs, nx, ny, col_start, zs, rect):
    """The oracle's ``ScalarIndex.steady_rect`` with -2 for None."""
    fx = (x - ox) / cs
    fy = (y - oy) / cs
    fx -= math.floor(fx)
    fy -= math.floor(fy)
    if min(fx, fy, 1.0 - fx, 1.0 - fy) <= 5e-6:
        return -2
    return _sx_locate(x, y, z, ox, oy, cs, nx, ny, col_start, zs, rect)


@numba.njit(**_HELPER)
def _portal(g, along, tol, gstart, por, pnb):
    """The portal of group g (rect * 4 + side) containing ``along``: (neighbour or -1, height)."""
    lo, hi = gstart[g], gstart[g + 1]
    if lo == hi:
        return -1, 0.0
    g0 = lo
    v = along + tol
    while lo < hi:  # bisect_right
        mid = (lo + hi) // 2
        if v < por[4 * mid]:
            hi = mid
        else:
            lo = mid + 1
    k = lo - 1
    if k < g0 or along > por[4 * k + 1] + tol:
        return -1, 0.0
    return pnb[k], por[4 * k + 2] + (along - por[4 * k]) * por[4 * k + 3]


@numba.njit(**_JIT)
def _walk(a0, a1, a2, b0, b1, b2, ra, rb, prm, nx, ny, col_start, zs, rect, box, gstart, por, pnb):
    """The oracle's ``ScalarIndex.walk`` (ra / rb -2 for None)."""
    ox, oy, cs, eps, tol = prm[_P_OX], prm[_P_OY], prm[_P_CS], prm[_P_EPS], prm[_P_TOL]
    half, two = prm[_P_HALF], prm[_P_TWO]
    inf = math.inf
    dx, dy = b0 - a0, b1 - a1
    L = (dx * dx + dy * dy) ** half
    if L < 1e-12:
        return abs(b2 - a2)
    ux, uy = dx / L, dy / L
    ax, ay = a0 + eps * ux, a1 + eps * uy
    bx, by = b0 - eps * ux, b1 - eps * uy
    r = _sx_locate(ax, ay, a2, ox, oy, cs, nx, ny, col_start, zs, rect) if ra == -2 else ra
    if r < 0:
        return inf
    if rb == -2:
        rb = _sx_locate(bx, by, b2, ox, oy, cs, nx, ny, col_start, zs, rect)
    if rb < 0:
        return inf
    dx, dy = bx - ax, by - ay
    movx, movy = dx != 0, dy != 0
    inv_x = 1.0 / dx if movx else 0.0
    inv_y = 1.0 / dy if movy else 0.0
    bcol_x = 1 if dx > 0 else 0
    bcol_y = 3 if dy > 0 else 2
    side_x = 0 if dx > 0 else 2
    side_y = 1 if dy > 0 else 3
    px, py, pz = a0, a1, a2
    length, t = 0.0, 0.0
    for _ in range(box.shape[0] + 8):  # 4 * rectangles + 8
        tx = (box[4 * r + bcol_x] - ax) * inv_x if movx else inf
        ty = (box[4 * r + bcol_y] - ay) * inv_y if movy else inf
        te = tx if tx <= ty else ty
        if te >= 1.0:
            if r != rb:
                return inf
            return length + ((b0 - px) ** two + (b1 - py) ** two + (b2 - pz) ** two) ** half
        if te < t:
            te = t
        ex, ey = ax + te * dx, ay + te * dy
        if tx <= ty:
            side, along = side_x, ey - oy
        else:
            side, along = side_y, ex - ox
        nb, z = _portal(r * 4 + side, along, tol, gstart, por, pnb)
        if nb < 0 and abs(tx - ty) < 1e-12:
            if tx <= ty:
                nb, z = _portal(r * 4 + side_y, ex - ox, tol, gstart, por, pnb)
            else:
                nb, z = _portal(r * 4 + side_x, ey - oy, tol, gstart, por, pnb)
        if nb < 0:
            return inf
        length += ((ex - px) ** two + (ey - py) ** two + (z - pz) ** two) ** half
        px, py, pz, t, r = ex, ey, z, te, nb
    return inf


@numba.njit(**_HELPER)
def _sift_down(heap, j, m, key):
    """Restore the min-heap (by key, then index) of heap[:m] below position j."""
    while True:
        c = 2 * j + 1
        if c >= m:
            return
        a, b = heap[c], heap[c + 1] if c + 1 < m else -1
        if b >= 0 and (key[b] < key[a] or (key[b] == key[a] and b < a)):
            c, a = c + 1, b
        h = heap[j]
        if key[h] < key[a] or (key[h] == key[a] and h < a):
            return
        heap[j], heap[c] = a, h
        j = c


@numba.njit(**_JIT)
def goal_query(q, on_mesh, prm, last, crn, I, F):
    """``GoalDistance.query`` of q (1, 3) over the span ``NavMesh._locate`` gives it
    (found here, within prm's max dz).  ``on_mesh``: the distance callable's call (a
    point off the navmesh returns NaN, untouched state, for the caller to snap; one on
    it is put on its span's surface); else ``GoalDistance.__call__``."""
    i0, i1, i2, i3, i4 = int(prm[_P_I]), int(prm[_P_I + 1]), int(prm[_P_I + 2]), int(prm[_P_I + 3]), int(prm[_P_I + 4])
    col_start, rect, sisland, gstart, pnb = I[:i0], I[i0:i1], I[i1:i2], I[i2:i3], I[i3:i4]
    f0, f1, f2 = int(prm[_P_F]), int(prm[_P_F + 1]), int(prm[_P_F + 2])
    zs, box, por = F[:f0], F[f0:f1], F[f1:f2]
    nx, ny = int(prm[_P_NX]), int(prm[_P_NY])
    x, y, z = q[0, 0], q[0, 1], q[0, 2]
    ox, oy, cs = prm[_P_OX], prm[_P_OY], prm[_P_CS]
    s = _locate1(x, y, z, prm[_P_MAXDZ], ox, oy, cs, nx, ny, col_start, zs)
    if on_mesh:
        if s < 0:
            return np.nan
        z = zs[s]
    island = int(prm[_P_ISLAND])
    if s < 0 or island < 0 or sisland[s] != island:
        last[0] = 0.0
        return math.inf
    two = prm[_P_TWO]
    rp = _steady_rect(x, y, z, ox, oy, cs, nx, ny, col_start, zs, rect)
    best = math.inf
    if last[0] != 0.0:
        best = last[4] + _walk(last[1], last[2], last[3], x, y, z, int(last[5]), rp, prm, nx, ny, col_start, zs, rect,
                               box, gstart, por, pnb)
    C = crn.shape[0]
    lb = np.empty(C)
    d2 = np.empty(C)
    ks = np.empty(C, dtype=np.int64)
    m = 0
    slack, hair = prm[_P_SLACK], prm[_P_HAIR]
    for k in range(C):
        dx = crn[k, 0] - x
        dy = crn[k, 1] - y
        dd = dx * dx + dy * dy
        d2[k] = dd
        sq = math.sqrt(dd)
        lb[k] = sq + crn[k, 3]
        ok = (crn[k, 4] * dx) * (crn[k, 5] * dy) <= slack * dd + hair * sq + 1e-15
        if best < math.inf:
            ok = ok and lb[k] < best - 1e-12
        if ok:
            ks[m] = k
            m += 1
    # best-first by (bound, index): a binary heap, the order of a stable sort of the bounds
    for j in range(m // 2 - 1, -1, -1):
        _sift_down(ks, j, m, lb)
    gx, gy, gz = prm[_P_GX], prm[_P_GY], prm[_P_GZ]
    if math.hypot(gx - x, gy - y) < best:
        v = _walk(x, y, z, gx, gy, gz, rp, int(prm[_P_GRECT]), prm, nx, ny, col_start, zs, rect, box, gstart, por, pnb)
        if v < best:
            best = v
    onc = prm[_P_ONC]
    for k in range(C):
        if d2[k] < onc * onc:  # standing on a corner: its distance plus the hair
            v = math.sqrt(d2[k] + (crn[k, 2] - z) ** two)
            if v < onc:
                v += crn[k, 3]
                if v < best:
                    best = v
    while m > 0:
        k = ks[0]
        m -= 1
        ks[0] = ks[m]
        _sift_down(ks, 0, m, lb)
        if lb[k] >= best - 1e-12:
            break
        v = _walk(x, y, z, crn[k, 0], crn[k, 1], crn[k, 2], rp, int(crn[k, 6]), prm, nx, ny, col_start, zs, rect,
                  box, gstart, por, pnb) + crn[k, 3]
        if v < best:
            best = v
    if best < math.inf:
        last[0] = 1.0
        last[1] = x
        last[2] = y
        last[3] = z
        last[4] = best
        last[5] = rp
    else:
        last[0] = 0.0
    return best


# --------------------------------------------------------------------------- vertical rays


@numba.njit(**_HELPER)
def _edge(px, py, qx, qy, x, y):
    """Orientation of (x, y) against the edge p -> q, evaluated in a canonical vertex
    order so the two triangles sharing an edge get the same number (watertight)."""
    if px < qx or (px == qx and py < qy):
        return (qx - px) * (y - py) - (qy - py) * (x - px)
    return -((px - qx) * (y - qy) - (py - qy) * (x - qx))


@numba.njit(**_JIT)
def first_below(pts, lift, max_distance, out, bx0, by0, bsize, bnx, bny, bstart, btri, tri, nrm):
    """Height (n,) of the first surface at or below each point: the highest triangle
    plane at or below the point's z + ``lift`` whose xy projection holds the point's xy
    (edges included), NaN when there is none or it lies more than ``max_distance`` below.

    Triangles are bucketed by xy box (``bstart`` CSR over buckets into ``btri``); the
    height is the plane of the triangle (normal ``nrm``) at the point's xy.
    """
    n = pts.shape[0]
    for i in range(n):
        out[i] = np.nan
        x, y, oz = pts[i, 0] + 0.0, pts[i, 1] + 0.0, pts[i, 2] + lift
        ix = _cell(x, bx0, bsize, bnx)
        iy = _cell(y, by0, bsize, bny)
        if ix < 0 or iy < 0:
            continue
        b = iy * bnx + ix
        best = -math.inf
        for k in range(bstart[b], bstart[b + 1]):
            t = btri[k]
            ax, ay = tri[t, 0, 0], tri[t, 0, 1]
            bx, by = tri[t, 1, 0], tri[t, 1, 1]
            cx, cy = tri[t, 2, 0], tri[t, 2, 1]
            e0 = _edge(ax, ay, bx, by, x, y)
            e1 = _edge(bx, by, cx, cy, x, y)
            e2 = _edge(cx, cy, ax, ay, x, y)
            if not ((e0 >= 0 and e1 >= 0 and e2 >= 0) or (e0 <= 0 and e1 <= 0 and e2 <= 0)):
                continue
            nz = nrm[t, 2] if abs(nrm[t, 2]) > 1e-12 else 1e-12
            zz = tri[t, 0, 2] - (nrm[t, 0] * (x - ax) + nrm[t, 1] * (y - ay)) / nz
            if zz <= oz and zz > best:
                best = zz
        if best > -math.inf and not (pts[i, 2] - best > max_distance):
            out[i] = best
