"""Compiled (numba) kernels behind ``find_path`` and the corner visibility graph.

They do, ray for ray, what the numpy code before them did (kept as the tests'
oracle, ``tests/oracles/navmesh_path``): the same float operations in the same
order, one ray at a time instead of a batch of rays a step at a time, so each ray's
visibility, length and portal crossings are the same to the last bit.

* :func:`walk_one` walks a straight xy segment rectangle by rectangle (the numpy
  ``visibility.walk``), portal lookups by bisection over the same sorted keys
  (``group * stride + along``, ``searchsorted(side="right")``); a piece's length is
  ``sqrt((x * x + z * z) + y * y)``, the order numpy's ``einsum("ij,ij->i")`` sums
  a row of three in;
* :func:`graph_edges` walks every tangent corner pair (the graph's edges);
* :func:`shortest` is ``find_path``'s corner search: its upper bound, the start and
  goal legs, the best ``leg + D[i, j] + leg`` over visible corner pairs;
* :func:`walk_points` re-walks the legs the search chose, recording their crossings.

The index arrays (RectIndex fields, spans, grid) come as arguments; see
:class:`navmesh.visibility.PathArrays` for their order.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from navmesh._kernels import _locate1, goal_query

_JIT = dict(cache=True, nogil=True, error_model="numpy")
_HELPER = dict(nogil=True, error_model="numpy")
#: the per-crossing helpers are inlined into their callers (numba IR): a call that
#: passes arrays costs ~0.2 us (reference counting), ten times the lookup itself
_INLINE = dict(_HELPER, inline="always")

#: the constants of visibility.py (kept equal there: ``tests`` checks)
_TOL = 1e-7
ON_CORNER = 1e-4
TANGENT_SLACK = 1e-4
TANGENT_HAIR = 2e-6
#: locating a ray's end: its own surface within this (m)
_LOCATE_DZ = 0.5


@numba.njit(**_INLINE)
def _lookup(rect, side, along, key, group, gstart, lo, hi, nb, z0, dz, stride):
    """Portal of ``rect`` on ``side`` containing ``along``: (neighbour rect or -1, height).

    ``searchsorted(key, g * stride + along + tol, "right") - 1`` over all portals, the
    bisection narrowed to the group's own portals (``gstart``) where the keys around
    them show that the answer lies there."""
    E = key.shape[0]
    if E == 0:
        return -1, 0.0
    g = rect * 4 + side
    v = g * stride + along + _TOL
    a, b = gstart[g], gstart[g + 1]
    if not ((a == 0 or key[a - 1] <= v) and (b >= E or key[b] > v)):
        a, b = 0, E
    while a < b:  # searchsorted(key, v, side="right")
        m = (a + b) >> 1
        if v < key[m]:
            b = m
        else:
            a = m + 1
    pos = a - 1
    if pos < 0:
        pos = 0
    lo_ = lo[pos]
    z = z0[pos] + (along - lo_) * dz[pos]
    if group[pos] == g and lo_ - _TOL <= along and along <= hi[pos] + _TOL:
        return nb[pos], z
    return -1, z


@numba.njit(**_INLINE)
def _tangent(qx, qy, ux, uy):
    """``visibility.tangent`` for one corner quadrant (qx, qy) and direction (ux, uy)."""
    u2 = ux * ux + uy * uy
    return (qx * ux) * (qy * uy) <= TANGENT_SLACK * u2 + TANGENT_HAIR * math.sqrt(u2) + 1e-15


@numba.njit(**_INLINE)
def _nudge(px, py, qx, qy, eps):
    """``visibility.nudged`` for one segment: its xy ends moved ``eps`` toward each other."""
    dx, dy = qx - px, qy - py
    L = math.sqrt(dx * dx + dy * dy)
    if L < 1e-300:
        L = 1e-300
    ux, uy = dx / L, dy / L
    return px + eps * ux, py + eps * uy, qx - eps * ux, qy - eps * uy


@numba.njit(**_INLINE)
def _locate_rect(x, y, z, ox, oy, cs, nx, ny, col_start, zs, rect):
    """Rectangle of the span ``navmesh._kernels._locate1`` finds under (x, y, z) within
    0.5 m (the first of the nearest), -1 none (its code, inlined)."""
    ix = math.floor((x - ox) / cs)
    iy = math.floor((y - oy) / cs)
    if not (ix >= 0.0 and ix < nx and iy >= 0.0 and iy < ny):
        return -1
    c = int(iy) * nx + int(ix)
    best = -1
    best_dz = math.inf
    for j in range(col_start[c], col_start[c + 1]):
        dz = abs(zs[j] - z)
        if dz <= _LOCATE_DZ and dz < best_dz:
            best = j
            best_dz = dz
    return rect[best] if best >= 0 else -1


@numba.njit(**_INLINE)
def walk_one(ax, ay, az, bx, by, bz, r, rb, box, key, group, gstart, lo, hi, nb, z0, dz, stride, ox, oy, rec, nrec):
    """Walk the segment a -> b from rectangle ``r``; visible when it ends in ``rb``.

    Returns (visible, length, nrec): crossings are written to ``rec[nrec:]`` (an
    (k, 3) buffer, grown by the caller: ``rec.shape[0] == 0`` records nothing) and
    ``nrec`` is moved past them.  ``length`` sums the 3D pieces between crossings
    (``visibility.walk`` for one ray)."""
    if r < 0:
        return False, 0.0, nrec
    inf = math.inf
    dx, dy = bx - ax, by - ay
    movx, movy = dx != 0, dy != 0
    invx = 1.0 / dx if movx else 0.0
    invy = 1.0 / dy if movy else 0.0
    colx = 1 if dx > 0 else 0
    coly = 3 if dy > 0 else 2
    sidex = 0 if dx > 0 else 2
    sidey = 1 if dy > 0 else 3
    px, py, pz = ax, ay, az
    t = 0.0
    length = 0.0
    cap = rec.shape[0]
    for _ in range(4 * box.shape[0] + 8):
        tx = (box[r, colx] - ax) * invx if movx else inf
        ty = (box[r, coly] - ay) * invy if movy else inf
        te = tx if tx <= ty else ty  # np.minimum (tx, ty are never NaN)
        if te >= 1.0:
            qx, qy, qz = bx - px, by - py, bz - pz
            length += math.sqrt((qx * qx + qz * qz) + qy * qy)  # einsum's order
            return r == rb, length, nrec
        if te < t:
            te = t
        xside = tx <= ty
        ex, ey = ax + te * dx, ay + te * dy
        eox, eoy = ex - ox, ey - oy
        if xside:
            n, z = _lookup(r, sidex, eoy, key, group, gstart, lo, hi, nb, z0, dz, stride)
        else:
            n, z = _lookup(r, sidey, eox, key, group, gstart, lo, hi, nb, z0, dz, stride)
        if n < 0 and abs(tx - ty) < 1e-12:
            if xside:
                n2, z2 = _lookup(r, sidey, eox, key, group, gstart, lo, hi, nb, z0, dz, stride)
            else:
                n2, z2 = _lookup(r, sidex, eoy, key, group, gstart, lo, hi, nb, z0, dz, stride)
            if n2 >= 0:
                n, z = n2, z2
        if n < 0:
            return False, length, nrec
        qx, qy, qz = ex - px, ey - py, z - pz
        length += math.sqrt((qx * qx + qz * qz) + qy * qy)  # einsum's order
        px, py, pz = ex, ey, z
        t = te
        r = n
        if cap:
            if nrec < cap:
                rec[nrec, 0] = ex
                rec[nrec, 1] = ey
                rec[nrec, 2] = z
            nrec += 1
    return False, length, nrec


@numba.njit(**_INLINE)
def _ray(ax, ay, az, bx, by, bz, eps, grid, col_start, zs, rect, box, key, group, gstart, lo, hi, nb, z0, dz, stride,
         rec, nrec):
    """Nudge, locate both ends' rectangles and walk (``shortest``'s / ``build_graph``'s
    ray): (visible, length, nrec)."""
    ox, oy, cs, nx, ny = grid[0], grid[1], grid[2], int(grid[3]), int(grid[4])
    sx, sy, ex, ey = _nudge(ax, ay, bx, by, eps)
    r1 = _locate_rect(sx, sy, az, ox, oy, cs, nx, ny, col_start, zs, rect)
    r2 = _locate_rect(ex, ey, bz, ox, oy, cs, nx, ny, col_start, zs, rect)
    vis, L, n = walk_one(sx, sy, az, ex, ey, bz, r1, r2, box, key, group, gstart, lo, hi, nb, z0, dz, stride, ox, oy,
                         rec,
                         nrec)
    return vis and r1 >= 0 and r2 >= 0, L, n


@numba.njit(**_JIT)
def graph_edges(xyz, quad, isl, eps, grid, col_start, zs, rect, box, key, group, gstart, lo, hi, nb, z0, dz, stride):
    """Every corner pair i < j of one island, tangent at both ends, that sees each other
    (the visibility graph's edges, in ``numpy.triu_indices`` order).

    Returns (src (E,), dst (E,), length (E,) + 2 eps, edge_start (E + 1,), crossings (K, 3))."""
    C = xyz.shape[0]
    cap_e = 1024
    src = np.empty(cap_e, dtype=np.int64)
    dst = np.empty(cap_e, dtype=np.int64)
    w = np.empty(cap_e)
    est = np.empty(cap_e + 1, dtype=np.int64)
    est[0] = 0
    rec = np.empty((4096, 3))
    E = 0
    K = 0
    for i in range(C):
        xi, yi, zi = xyz[i, 0], xyz[i, 1], xyz[i, 2]
        for j in range(i + 1, C):
            if isl[i] != isl[j]:
                continue
            ux, uy = xyz[j, 0] - xi, xyz[j, 1] - yi
            if not (_tangent(quad[i, 0], quad[i, 1], ux, uy) and _tangent(quad[j, 0], quad[j, 1], ux, uy)):
                continue
            if not abs(ux) + abs(uy) > 0:
                continue
            while True:
                vis, L, k2 = _ray(xi, yi, zi, xyz[j, 0], xyz[j, 1], xyz[j, 2], eps, grid, col_start, zs, rect, box,
                                  key, group, gstart, lo, hi, nb, z0, dz, stride, rec, K)
                if k2 <= rec.shape[0]:
                    break
                bigger = np.empty((2 * k2, 3))  # the buffer was short: grow it and walk again
                bigger[:K] = rec[:K]
                rec = bigger
            if not vis:
                continue
            if E == src.shape[0]:
                src = _grow_i(src, E)
                dst = _grow_i(dst, E)
                w = _grow_f(w, E)
                est = _grow_i(est, E + 1)
            src[E], dst[E], w[E] = i, j, L + 2 * eps
            K = k2
            E += 1
            est[E] = K
    return src[:E].copy(), dst[:E].copy(), w[:E].copy(), est[: E + 1].copy(), rec[:K].copy()


@numba.njit(**_HELPER)
def _grow_i(a, n):
    b = np.empty(2 * a.shape[0] + 1, dtype=np.int64)
    b[:n] = a[:n]
    return b


@numba.njit(**_HELPER)
def _grow_f(a, n):
    b = np.empty(2 * a.shape[0] + 1)
    b[:n] = a[:n]
    return b


@numba.njit(**_INLINE)
def _leg_floor(dxy, eps):
    """A lower bound of a leg's walked length from its ends' xy distance (the walk
    starts and ends ``eps`` inside; rounding slack)."""
    v = (dxy - 2.0 * eps) * (1.0 - 1e-12) - 1e-12
    return v if v > 0.0 else 0.0


@numba.njit(**_JIT)
def shortest(a, b, ra, rb, xyz, quad, cisl, dist, rstart, rcorner, eps, grid, col_start, zs, rect, sisland, box,
             key, group, gstart, lo, hi, nb, z0, dz, stride):
    """``find_path``'s corner search from a to b (3,), on rectangles ``ra`` != ``rb``.

    Returns (kind, length, i, j, on_i, on_j): kind 0 none found (the caller falls back
    to the corridor), 1 the straight segment is clear, 2 the path a -> corner i ->
    graph -> corner j -> b with that length (``on_i`` / ``on_j``: the end stands on its
    corner, so that leg has no crossings).

    The answer of ``visibility.shortest`` (numpy, every candidate leg walked): the
    least ``(leg_a + D[i, j]) + leg_b`` over the visible tangent corners within the
    ellipse of ``visibility.upper_bound``, none above that bound.  Here a leg is walked
    only when its lower bound (its ends' xy distance plus the best the graph offers)
    could still win: the goal's legs first, those that could come in under the bound,
    then the start's best-first until no bound beats the best total.  The minimum is
    the same float; between exactly equal totals the pair may differ."""
    none = (0, math.inf, -1, -1, False, False)
    ax, ay, az, bx, by, bz = a[0], a[1], a[2], b[0], b[1], b[2]
    # the upper bound: a -> a corner of ra -> graph -> a corner of rb -> b
    ub = math.inf
    ca0, ca1, cb0, cb1 = rstart[ra], rstart[ra + 1], rstart[rb], rstart[rb + 1]
    if ca1 > ca0 and cb1 > cb0:
        for p in range(ca0, ca1):
            ci = rcorner[p]
            qx, qy, qz = xyz[ci, 0] - ax, xyz[ci, 1] - ay, xyz[ci, 2] - az
            la = math.sqrt(qx * qx + qy * qy + qz * qz)
            for q in range(cb0, cb1):
                cj = rcorner[q]
                rx, ry, rz = xyz[cj, 0] - bx, xyz[cj, 1] - by, xyz[cj, 2] - bz
                v = (la + dist[ci, cj]) + math.sqrt(rx * rx + ry * ry + rz * rz)
                if v < ub:
                    ub = v
    bound = ub * (1 + 1e-6) + 1e-6
    cap = bound + 1e-9
    ox, oy, cs, nx, ny = grid[0], grid[1], grid[2], int(grid[3]), int(grid[4])
    s = _locate1(ax, ay, az, _LOCATE_DZ, ox, oy, cs, nx, ny, col_start, zs)
    isl = sisland[s] if s >= 0 else sisland[sisland.shape[0] - 1]
    norec = np.empty((0, 3))
    vis0, _, _ = _ray(ax, ay, az, bx, by, bz, eps, grid, col_start, zs, rect, box, key, group, gstart, lo, hi, nb, z0,
                      dz, stride, norec, 0)
    if vis0:  # the straight segment is clear: nothing else is walked
        return (1, math.inf, -1, -1, False, False)
    # the candidates: corners of the island in the ellipse, tangent from a / toward b
    C = xyz.shape[0]
    ka = np.empty(C, dtype=np.int64)
    kb = np.empty(C, dtype=np.int64)
    fa = np.empty(C)  # leg lower bounds
    fb = np.empty(C)
    on_a = np.empty(C, dtype=np.bool_)
    on_b = np.empty(C, dtype=np.bool_)
    na = 0
    nbk = 0
    for c in range(C):
        if cisl[c] != isl:
            continue
        cx, cy, cz = xyz[c, 0], xyz[c, 1], xyz[c, 2]
        ux, uy = cx - ax, cy - ay
        vx, vy = cx - bx, cy - by
        da = math.sqrt(ux * ux + uy * uy)
        db = math.sqrt(vx * vx + vy * vy)
        if not da + db <= cap:
            continue
        wa, wb = cz - az, cz - bz
        oa = math.sqrt(ux * ux + uy * uy + wa * wa) < ON_CORNER
        ob = math.sqrt(vx * vx + vy * vy + wb * wb) < ON_CORNER
        if oa or _tangent(quad[c, 0], quad[c, 1], ux, uy):
            ka[na], fa[na], on_a[na] = c, _leg_floor(da, eps), oa
            na += 1
        if ob or _tangent(quad[c, 0], quad[c, 1], -vx, -vy):
            kb[nbk], fb[nbk], on_b[nbk] = c, _leg_floor(db, eps), ob
            nbk += 1
    if na == 0 or nbk == 0:
        return none
    # the goal's legs that could come in under the bound
    ib = np.empty(nbk, dtype=np.int64)
    dB = np.empty(nbk)
    oB = np.empty(nbk, dtype=np.bool_)
    m = 0
    for q in range(nbk):
        cj = kb[q]
        low = math.inf
        for p in range(na):
            v = fa[p] + dist[ka[p], cj]
            if v < low:
                low = v
        if not low + fb[q] <= cap:
            continue
        cx, cy, cz = xyz[cj, 0], xyz[cj, 1], xyz[cj, 2]
        if on_b[q]:
            vx, vy, vz = cx - bx, cy - by, cz - bz
            ok, L = True, math.sqrt(vx * vx + vy * vy + vz * vz)
        else:
            ok, L, _ = _ray(cx, cy, cz, bx, by, bz, eps, grid, col_start, zs, rect, box, key, group, gstart, lo, hi,
                            nb, z0, dz, stride, norec, 0)
        if ok:
            ib[m], dB[m], oB[m] = cj, L, on_b[q]
            m += 1
    if m == 0:
        return none
    # the start's legs, best-first by their lower bound
    low_a = np.empty(na)
    for p in range(na):
        ci = ka[p]
        h = math.inf
        for q in range(m):
            v = dist[ci, ib[q]] + dB[q]
            if v < h:
                h = v
        low_a[p] = fa[p] + h
    order = np.argsort(low_a)
    best, bi, bj, bon = math.inf, -1, -1, False
    for t in range(na):
        p = order[t]
        lim = best if best < cap else cap
        if low_a[p] > lim:
            break
        ci = ka[p]
        cx, cy, cz = xyz[ci, 0], xyz[ci, 1], xyz[ci, 2]
        if on_a[p]:
            ux, uy, uz = cx - ax, cy - ay, cz - az
            ok, L = True, math.sqrt(ux * ux + uy * uy + uz * uz)
        else:
            ok, L, _ = _ray(ax, ay, az, cx, cy, cz, eps, grid, col_start, zs, rect, box, key, group, gstart, lo, hi,
                            nb, z0, dz, stride, norec, 0)
        if not ok:
            continue
        for q in range(m):
            v = (L + dist[ci, ib[q]]) + dB[q]
            if v < best:
                best, bi, bj, bon = v, ci, q, on_a[p]
    if bi < 0 or not best <= cap:
        return none
    return (2, best, bi, ib[bj], bon, oB[bj])


@numba.njit(**_JIT)
def walk_points(ax, ay, az, bx, by, bz, eps, grid, col_start, zs, rect, box, key, group, gstart, lo, hi, nb, z0, dz,
                stride):
    """The portal crossings (k, 3) of the ray a -> b, as :func:`shortest` walked it."""
    rec = np.empty((64, 3))
    while True:
        _, _, n = _ray(ax, ay, az, bx, by, bz, eps, grid, col_start, zs, rect, box, key, group, gstart, lo, hi, nb,
                       z0, dz, stride, rec, 0)
        if n <= rec.shape[0]:
            return rec[:n].copy()
        rec = np.empty((2 * n, 3))


@numba.njit(**_JIT)
def rays(a, b, eps, vis, length, grid, col_start, zs, rect, box, key, group, gstart, lo, hi, nb, z0, dz, stride):
    """:func:`_ray` for each row of a -> b (n, 3): vis (n,) and length (n,) written."""
    norec = np.empty((0, 3))
    for k in range(a.shape[0]):
        v, L, _ = _ray(a[k, 0], a[k, 1], a[k, 2], b[k, 0], b[k, 1], b[k, 2], eps, grid, col_start, zs, rect, box, key,
                       group, gstart, lo, hi, nb, z0, dz, stride, norec, 0)
        vis[k] = v
        length[k] = L


@numba.njit(**_JIT)
def all_pairs(indptr, indices, weight):
    """All-pairs shortest distances (C, C) and predecessors (C, C) int32 (-9999 none, as
    scipy's ``dijkstra``) over the graph in CSR (an undirected one with both directions
    stored): Dijkstra from every node with a binary heap.  The distances are scipy's to
    the last bit (each is the least float sum ``d[u] + w`` over its neighbours, whatever
    the order equal keys leave the heap in); a predecessor may differ where two paths
    tie exactly."""
    C = indptr.shape[0] - 1
    dist = np.full((C, C), math.inf)
    pred = np.full((C, C), -9999, dtype=np.int32)
    heap_d = np.empty(indices.shape[0] + C + 1)
    heap_v = np.empty(indices.shape[0] + C + 1, dtype=np.int64)
    done = np.zeros(C, dtype=np.bool_)
    seen = np.empty(C, dtype=np.int64)
    for s in range(C):
        d = dist[s]
        pr = pred[s]
        d[s] = 0.0
        m = 0
        heap_d[0], heap_v[0] = 0.0, s
        m = 1
        ns = 0
        while m > 0:
            du, u = heap_d[0], heap_v[0]
            m -= 1
            if m > 0:  # pop: move the last to the root and sift it down
                hd, hv = heap_d[m], heap_v[m]
                j = 0
                while True:
                    c = 2 * j + 1
                    if c >= m:
                        break
                    if c + 1 < m and heap_d[c + 1] < heap_d[c]:
                        c += 1
                    if heap_d[c] < hd:
                        heap_d[j], heap_v[j] = heap_d[c], heap_v[c]
                        j = c
                    else:
                        break
                heap_d[j], heap_v[j] = hd, hv
            if done[u] or du > d[u]:
                continue
            done[u] = True
            seen[ns] = u
            ns += 1
            for e in range(indptr[u], indptr[u + 1]):
                v = indices[e]
                if done[v]:
                    continue
                nd = du + weight[e]
                if nd < d[v]:
                    d[v] = nd
                    pr[v] = u
                    j = m  # push: sift up
                    m += 1
                    while j > 0:
                        p = (j - 1) >> 1
                        if heap_d[p] <= nd:
                            break
                        heap_d[j], heap_v[j] = heap_d[p], heap_v[p]
                        j = p
                    heap_d[j], heap_v[j] = nd, v
        for k in range(ns):
            done[seen[k]] = False
    return dist, pred


@numba.njit(**_JIT)
def goal_distances(q, out, prm, last, crn, I, F):
    """``navmesh._kernels.goal_query`` (not on_mesh) for each row of q (n, 3) into out (n,):
    one distance field (a goal's distances to the corners), many points."""
    for k in range(q.shape[0]):
        out[k] = goal_query(q[k : k + 1], False, prm, last, crn, I, F)
