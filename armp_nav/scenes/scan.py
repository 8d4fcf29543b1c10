"""A synthetic scan of a two-floor house (about 25 m x 20 m) for testing and benchmarking
navmesh bakes and queries on scan-like meshes: many small triangles, vertex noise of a
few millimetres, holes, per-vertex colours.

:func:`make_scan` builds it (z-up, x forward, metres; every box face tessellated into a
grid of quads so the whole mesh holds about ``triangles`` triangles), :func:`write_scan`
writes a binary PLY with vertex colours (z-up, as this project reads PLY) or a ``.glb``
(y-up, as glTF requires).  The same seed gives the same mesh and the same file bytes.

The layout is fixed and described analytically in :attr:`Scan.info` (the geometry the
tests compare the bake against): the ground floor at z = 0 and the upper floor at
z = :data:`UPPER_Z`, each split into four rooms by walls with 1.2 m doorways, a straight
flight of :data:`N_STEPS` steps along +x against the north wall, furniture, and the holes
the seed cut.  The seed draws only the noise, the holes and the colour variation.

Holes are cut as a scanner leaves them: every triangle of one box face whose centroid
lies within the hole radius of a point on that face is removed (so a hole in one face of a
wall leaves the other face standing).  Floor holes keep 1 m from walls, doorways,
furniture and the stairs, so they never disconnect the house.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from armp_nav.errors import InvalidConfigError

#: house footprint (inside the outer walls), m
SIZE_X, SIZE_Y = 25.0, 20.0
WALL_T = 0.1
FLOOR_T = 0.1
STEP_RISE = 0.175  # 45 mm under the Aliengo's agent_max_climb of 0.22 m, so scan noise keeps the steps climbable
STEP_RUN = 0.25
N_STEPS = 16
UPPER_Z = round(N_STEPS * STEP_RISE, 6)  # 2.8
SLAB_T = 0.2
UPPER_WALL_H = 2.4
DOOR_W = 1.2
#: stairs: first riser at x = STAIR_X0, treads across y in [STAIR_Y0, SIZE_Y]
STAIR_X0 = 4.0
STAIR_X1 = round(STAIR_X0 + N_STEPS * STEP_RUN, 6)  # 8.0
STAIR_Y0 = 18.7
RAIL_Y0 = STAIR_Y0 - WALL_T  # the railing south of the flight, y in [RAIL_Y0, STAIR_Y0]
RAIL_TOP = round(UPPER_Z + 0.9, 6)
MID_X, MID_Y = 12.5, 10.0  # interior walls

#: doorways: (wall, along-axis interval) per floor; wall "x=12.5" runs along y, "y=10" along x
DOORS = {
    "ground": {"x": [(4.0, 5.2), (14.5, 15.7)], "y": [(5.5, 6.7), (18.0, 19.2)]},
    "upper": {"x": [(4.0, 5.2), (14.5, 15.7)], "y": [(2.0, 3.2), (18.0, 19.2)]},
}
#: furniture footprints (x0, y0, x1, y1, height) per floor (heights above that floor)
FURNITURE = {
    "ground": [(3.0, 3.0, 4.6, 3.9, 0.75), (20.0, 1.0, 22.2, 1.9, 0.8), (13.0, 19.4, 17.0, 20.0, 0.9),
               (9.0, 12.0, 9.8, 12.8, 0.6)],
    "upper": [(19.0, 2.0, 21.0, 3.6, 0.5), (1.0, 1.0, 2.4, 1.7, 0.75), (24.4, 12.0, 25.0, 14.0, 2.0),
              (0.0, 12.0, 0.4, 14.0, 1.8)],
}
#: an episode across floors: ground-floor south-east room -> upper-floor north-east room
START = (22.0, 6.0, 0.0)
GOAL = (20.0, 16.0, UPPER_Z)

_COLORS = {"floor": (150, 111, 80), "slab": (170, 150, 120), "wall": (215, 205, 185), "stairs": (120, 120, 125),
           "railing": (90, 70, 60), "furniture": (80, 100, 140)}


@dataclass(frozen=True)
class Scan:
    """mesh : ``trimesh.Trimesh`` in the z-up world frame with ``visual.vertex_colors``
    (n, 4) uint8; info : the analytic layout (floors, rooms' obstacles, stairs, holes,
    start and goal), JSON-serialisable."""

    mesh: trimesh.Trimesh
    info: dict


def _boxes() -> list[tuple[str, tuple[float, float, float], tuple[float, float, float]]]:
    """Every solid of the house as (kind, lo, hi), z-up."""
    X, Y, T, U = SIZE_X, SIZE_Y, WALL_T, UPPER_Z
    top = U + UPPER_WALL_H
    out = [("floor", (-T, -T, -FLOOR_T), (X + T, Y + T, 0.0))]
    # upper slab minus the stairwell (over the flight and its railing)
    hx0, hy0, hx1 = STAIR_X0, RAIL_Y0, STAIR_X1
    z0 = U - SLAB_T
    out += [("slab", (-T, -T, z0), (hx0, Y + T, U)), ("slab", (hx1, -T, z0), (X + T, Y + T, U)),
            ("slab", (hx0, -T, z0), (hx1, hy0, U)), ("slab", (hx0, Y, z0), (hx1, Y + T, U))]
    # outer walls, both floors
    out += [("wall", (-T, -T, 0.0), (0.0, Y + T, top)), ("wall", (X, -T, 0.0), (X + T, Y + T, top)),
            ("wall", (0.0, -T, 0.0), (X, 0.0, top)), ("wall", (0.0, Y, 0.0), (X, Y + T, top))]
    for floor, z_lo, z_hi in (("ground", 0.0, U - SLAB_T), ("upper", U, top)):
        h = T / 2
        for along, at, span, gaps in (("y", MID_X, (0.0, Y), DOORS[floor]["x"]),
                                      ("x", MID_Y, (0.0, X), DOORS[floor]["y"])):
            s = span[0]
            for g0, g1 in sorted(gaps) + [(span[1], span[1])]:
                if g0 > s:
                    if along == "y":
                        out.append(("wall", (at - h, s, z_lo), (at + h, g0, z_hi)))
                    else:
                        out.append(("wall", (s, at - h, z_lo), (g0, at + h, z_hi)))
                s = g1
        base = 0.0 if floor == "ground" else U
        for x0, y0, x1, y1, hgt in FURNITURE[floor]:
            out.append(("furniture", (x0, y0, base), (x1, y1, base + hgt)))
    for i in range(N_STEPS):  # each step one rise tall: a scan has no faces inside the flight
        out.append(("stairs", (STAIR_X0 + i * STEP_RUN, STAIR_Y0, i * STEP_RISE),
                    (STAIR_X0 + (i + 1) * STEP_RUN, Y, (i + 1) * STEP_RISE)))
    out.append(("railing", (STAIR_X0, RAIL_Y0, 0.0), (STAIR_X1, STAIR_Y0, RAIL_TOP)))
    out.append(("railing", (STAIR_X0 - T, RAIL_Y0, U), (STAIR_X0, Y, RAIL_TOP)))
    return [(k, tuple(round(v, 6) for v in lo), tuple(round(v, 6) for v in hi)) for k, lo, hi in out]


def _faces_of(lo, hi):
    """The six faces of a box as (origin, u edge, v edge, outward normal axis sign) with
    u x v along the outward normal."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    d = hi - lo
    ex, ey, ez = np.diag(d)
    return [
        (np.array([lo[0], lo[1], hi[2]]), ex, ey),  # +z
        (lo.copy(), ey, ex),  # -z
        (np.array([hi[0], lo[1], lo[2]]), ey, ez),  # +x
        (lo.copy(), ez, ey),  # -x
        (np.array([lo[0], hi[1], lo[2]]), ez, ex),  # +y
        (lo.copy(), ex, ez),  # -y
    ]


def _grid_counts(boxes, h: float) -> list[tuple[int, int, bool]]:
    """(quads along u, quads along v, scanned) per box face; the undersides of everything but
    the slab are not scanned."""
    out = []
    for kind, lo, hi in boxes:
        for _, u, v in _faces_of(lo, hi):
            n = np.cross(u, v)
            seen = (kind == "slab" or n[2] >= 0) and not (kind == "stairs" and n[0] > 0)  # a step's back is inside the flight
            out.append((max(1, math.ceil(np.linalg.norm(u) / h - 1e-9)), max(1, math.ceil(np.linalg.norm(v) / h - 1e-9)), seen))
    return out


def _tessellation(boxes, triangles: int) -> float:
    """The grid spacing h (bisection) whose tessellation holds about ``triangles`` triangles."""
    lo_h, hi_h = 1e-3, 30.0
    for _ in range(60):
        mid = math.sqrt(lo_h * hi_h)
        n = sum(2 * a * b for a, b, seen in _grid_counts(boxes, mid) if seen)
        if n > triangles:
            lo_h = mid
        else:
            hi_h = mid
    return hi_h


def _check(name: str, value, lo: float, integer: bool = False) -> None:
    bad = isinstance(value, bool) or not isinstance(value, (int, float) if not integer else (int, np.integer))
    if bad or not math.isfinite(value) or value < lo:
        kind = "an int" if integer else "a finite number"
        raise InvalidConfigError(f"make_scan: {name} must be {kind} >= {lo}, got {value!r}")


def make_scan(seed: int, triangles: int = 500_000, *, noise: float = 0.003, wall_holes: int = 30,
              floor_holes: int = 4, hole_radius: tuple[float, float] = (0.08, 0.2),
              stair_noise: bool = True) -> Scan:
    """The house scan for ``seed``.

    seed : int, draws the vertex noise, the holes and the colour variation.
    triangles : about how many triangles before holes (the tessellation's spacing is chosen
        so the count lands within a few per cent; holes then remove a few hundred).
    noise : standard deviation of the Gaussian vertex noise, m (each axis), clipped at 3 sigma.
    stair_noise : False leaves the flight's vertices exact (risers on the bake's 5 cm cell
        borders).  With noise on the risers the navmesh bake of this version cuts the flight
        into pieces, so the floors are not connected (tests/test_scan.py marks that xfail).
    wall_holes : holes in walls (0.6 m or more above their floor) and in the slab's underside.
    floor_holes : holes in each walkable floor, radii drawn in ``hole_radius`` (m) and raised to
        at least the tessellation spacing so every hole removes triangles (``info["holes"]``
        records each hole's centre, radius and removed triangle count).
    """
    _check("seed", seed, 0, integer=True)
    _check("triangles", triangles, 1000, integer=True)
    _check("noise", noise, 0.0)
    _check("wall_holes", wall_holes, 0, integer=True)
    _check("floor_holes", floor_holes, 0, integer=True)
    r_lo, r_hi = (float(v) for v in hole_radius)
    if not (0 < r_lo <= r_hi <= 0.5):
        raise InvalidConfigError(f"make_scan: hole_radius must be (lo, hi) with 0 < lo <= hi <= 0.5 m, got {hole_radius!r}")
    rng = np.random.default_rng(seed)
    boxes = _boxes()
    h = _tessellation(boxes, triangles)
    counts = iter(_grid_counts(boxes, h))
    verts, faces, face_id, vkind = [], [], [], []
    face_frames = []  # (kind, origin, u, v) per box face, indexed by face id
    nv = 0
    kinds = list(_COLORS)
    footprints = {z: [r for r in obstacles(floor) if not (floor == "upper" and r[0] == STAIR_X0 and r[3] == SIZE_Y)]
                  for floor, z in (("ground", 0.0), ("upper", UPPER_Z))}
    for kind, lo, hi in boxes:
        for origin, u, v in _faces_of(lo, hi):
            a, b, seen = next(counts)
            down = np.cross(u, v)[2] < 0
            if not seen:
                continue  # the underside of what stands on a floor is never scanned
            s, t = np.meshgrid(np.linspace(0, 1, a + 1), np.linspace(0, 1, b + 1), indexing="ij")
            p = origin + s.reshape(-1, 1) * u + t.reshape(-1, 1) * v
            idx = np.arange((a + 1) * (b + 1)).reshape(a + 1, b + 1) + nv
            q00, q10, q11, q01 = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
            f = np.concatenate([np.stack([q00, q10, q11], -1).reshape(-1, 3), np.stack([q00, q11, q01], -1).reshape(-1, 3)])
            if kind in ("floor", "slab") and not down:  # nor the floor under walls, furniture and stairs
                c = p[f - nv]  # (m, 3 corners, 3)
                hidden = np.zeros(len(f), bool)
                for x0, y0, x1, y1 in footprints.get(float(hi[2]), []):  # triangles wholly under it
                    e = 1e-9
                    hidden |= ((c[..., 0] >= x0 - e) & (c[..., 0] <= x1 + e) & (c[..., 1] >= y0 - e)
                               & (c[..., 1] <= y1 + e)).all(axis=1)
                f = f[~hidden]
            verts.append(p)
            faces.append(f)
            face_id.append(np.full(len(f), len(face_frames)))
            vkind.append(np.full(len(p), kinds.index(kind)))
            face_frames.append((kind, origin, u, v))
            nv += len(p)
    V = np.concatenate(verts)
    F = np.concatenate(faces)
    fid = np.concatenate(face_id)
    vk = np.concatenate(vkind)

    # ---- holes -------------------------------------------------------------
    cent = V[F].mean(axis=1)
    remove = np.zeros(len(F), bool)
    holes = []

    def cut(face: int, center: np.ndarray, radius: float, where: str) -> None:
        sel = (fid == face) & (np.linalg.norm(cent - center, axis=1) <= radius)
        remove[sel] = True
        holes.append({"where": where, "center": [round(float(c), 6) for c in center], "radius": round(radius, 6),
                      "triangles": int(sel.sum())})

    top_faces = {"ground": [], "upper": []}
    for i, (kind, origin, u, v) in enumerate(face_frames):
        n = np.cross(u, v)
        if kind in ("floor", "slab") and n[2] > 0:
            top_faces["ground" if kind == "floor" else "upper"].append(i)
    for floor in ("ground", "upper"):
        z = 0.0 if floor == "ground" else UPPER_Z
        obst = obstacles(floor)
        placed = 0
        for _ in range(10_000):
            if placed == floor_holes:
                break
            c = np.array([rng.uniform(1.0, SIZE_X - 1.0), rng.uniform(1.0, SIZE_Y - 1.0), z])
            if any(_rect_dist(c[:2], r) < 1.0 for r in obst) or any(np.hypot(*(c[:2] - np.array(d[:2]))) < 1.5 for d in door_centres(floor)):
                continue
            if floor == "upper" and np.hypot(c[0] - STAIR_X1, c[1] - 19.35) < 2.0:
                continue
            face = next(i for i in top_faces[floor]
                        if np.all(c[:2] >= face_frames[i][1][:2] - 1e-9)
                        and np.all(c[:2] <= (face_frames[i][1] + face_frames[i][2] + face_frames[i][3])[:2] + 1e-9))
            cut(face, c, max(float(rng.uniform(r_lo, r_hi)), h), f"{floor} floor")
            placed += 1
    vertical = [i for i, (kind, _, u, v) in enumerate(face_frames) if kind == "wall" and abs(np.cross(u, v)[2]) < 1e-9
                and np.linalg.norm(u) > 1.0 and np.linalg.norm(v) > 1.0]
    under = [i for i, (kind, _, u, v) in enumerate(face_frames) if kind == "slab" and np.cross(u, v)[2] < 0]
    for k in range(wall_holes):
        face = int(rng.choice(under if k % 5 == 4 else vertical))
        _, origin, u, v = face_frames[face]
        r = max(float(rng.uniform(0.05, 0.3)), h)
        for _ in range(100):
            c = origin + rng.uniform(0, 1) * u + rng.uniform(0, 1) * v
            floor_z = UPPER_Z if c[2] >= UPPER_Z else 0.0
            if face in under or c[2] - floor_z >= 0.6 + r:
                break
        else:
            continue
        cut(face, c, r, "slab underside" if face in under else "wall")
    keep = ~remove
    F = F[keep]

    # ---- noise and colours ---------------------------------------------------
    if noise > 0:
        d = np.clip(rng.normal(0.0, noise, V.shape), -3 * noise, 3 * noise)
        if not stair_noise:
            d[vk == kinds.index("stairs")] = 0.0
        V = V + d
    base = np.array([_COLORS[k] for k in kinds], float)[vk]
    shade = 0.85 + 0.15 * np.sin(0.7 * V[:, 0] + 0.3) * np.cos(0.5 * V[:, 1])  # a scan's uneven lighting
    col = base * shade[:, None] + rng.normal(0.0, 6.0, (len(V), 3))
    rgba = np.concatenate([np.clip(np.rint(col), 0, 255), np.full((len(V), 1), 255.0)], axis=1).astype(np.uint8)
    used = np.zeros(len(V), bool)
    used[F.ravel()] = True
    remap = np.cumsum(used) - 1
    mesh = trimesh.Trimesh(vertices=V[used], faces=remap[F], vertex_colors=rgba[used], process=False)
    info = {
        "name": f"house_scan_{seed}",
        "seed": int(seed),
        "triangles": int(len(F)),
        "tessellation_m": round(h, 6),
        "noise_m": float(noise),
        "stair_noise": bool(stair_noise),
        "size_xy": [SIZE_X, SIZE_Y],
        "floors": [{"name": "ground", "height": 0.0}, {"name": "upper", "height": UPPER_Z}],
        "start": {"position": list(START), "yaw": 0.0},
        "goals": {"upper_north_east": list(GOAL)},
        "stairs": {"x_range": [STAIR_X0, STAIR_X1], "y_range": [STAIR_Y0, SIZE_Y], "steps": N_STEPS,
                   "rise": STEP_RISE, "run": STEP_RUN, "railing_y_range": [RAIL_Y0, STAIR_Y0]},
        "holes": holes,
    }
    return Scan(mesh, info)


def door_centres(floor: str) -> list[tuple[float, float]]:
    """(x, y) of each doorway's centre on ``floor`` ("ground" or "upper")."""
    out = [(MID_X, (a + b) / 2) for a, b in DOORS[floor]["x"]]
    out += [((a + b) / 2, MID_Y) for a, b in DOORS[floor]["y"]]
    return out


def obstacles(floor: str) -> list[tuple[float, float, float, float]]:
    """Footprints (x0, y0, x1, y1) of everything standing on ``floor`` that the agent cannot
    enter (walls, furniture, the railings, the stairwell opening on the upper floor, the
    stairs on the ground floor), z-up world frame.  The floor itself spans
    [0, SIZE_X] x [0, SIZE_Y] inside the outer walls."""
    U = UPPER_Z
    out = []
    for kind, lo, hi in _boxes():
        if kind in ("floor", "slab"):
            continue
        on_ground = lo[2] < 0.5 and hi[2] > 0.05
        on_upper = lo[2] < U + 0.5 and hi[2] > U + 0.05
        if kind == "stairs":
            on_upper = False  # the flight arrives flush with the upper floor
        if (floor == "ground" and on_ground) or (floor == "upper" and on_upper):
            out.append((lo[0], lo[1], hi[0], hi[1]))
    if floor == "upper":
        out.append((STAIR_X0, RAIL_Y0, STAIR_X1, SIZE_Y))  # the stairwell: not upper floor
    return out


def _rect_dist(p: np.ndarray, r: tuple[float, float, float, float]) -> float:
    dx = max(r[0] - p[0], 0.0, p[0] - r[2])
    dy = max(r[1] - p[1], 0.0, p[1] - r[3])
    return math.hypot(dx, dy)


def write_scan(scan: Scan, path: str | Path) -> Path:
    """Write ``scan`` to ``path``: ``.ply`` (binary, vertex colours, z-up) or ``.glb``
    (y-up, vertex colours as COLOR_0), atomically.  Returns the path."""
    from navmesh.fileio import atomic_path
    from navmesh.meshio import Y_UP_TO_Z_UP

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".ply", ".glb"):
        raise InvalidConfigError(f"write_scan: {str(path)!r} must end in .ply or .glb")
    mesh = scan.mesh
    if suffix == ".glb":
        mesh = mesh.copy()
        mesh.apply_transform(np.linalg.inv(Y_UP_TO_Z_UP))
    data = mesh.export(file_type=suffix[1:])
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return path


__all__ = ["Scan", "make_scan", "write_scan", "obstacles", "door_centres", "UPPER_Z", "SIZE_X", "SIZE_Y",
           "START", "GOAL", "N_STEPS", "STEP_RISE", "STEP_RUN"]
