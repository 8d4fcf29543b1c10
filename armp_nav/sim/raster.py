"""``"raster"``: a compiled (numba) z-buffer rasteriser of the scene for the egocentric
RGB-D camera, a faster stand-in for pybullet's TinyRenderer that draws the same frames.

It follows TinyRenderer's pipeline (bullet3 ``examples/TinyRenderer``) so that RGB and
depth mean what they meant: the same projection (``computeProjectionMatrixFOV`` with the
vertical fov of the egocentric camera, near plane :data:`~armp_nav.sim.scene_geometry.NEAR_PLANE`,
far plane ``max_depth``), pixels sampled at the same screen points (integer viewport
coordinates), inclusive edges, a later triangle winning a depth tie, triangles clipped at
the near plane and fragments beyond the far plane dropped (background: white, depth
``max_depth``); the same shading: flat face normals, pybullet's default light direction
for a z-up world ``normalize(-50, 30, 100)``, intensity ``0.6 + min(0.35 diffuse + 0.05
specular, 0.4)`` (specular exponent 2 on the reflected light's world z), texel x intensity
truncated to 8 bits, then x the face colour truncated again; nearest-texel sampling with
wrap-around.  Depth is the z-depth in metres (what ``SceneRenderer`` derives from the
depth buffer), here from perspective-correct 1/z.

The robot is not drawn (it is hidden from its own head camera in TinyRenderer too).
The third-person view stays with pybullet.  Frames of n cameras are one call
(:meth:`RasterRenderer.views`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from armp_nav.sim.scene_geometry import NEAR_PLANE, _palette, surfaces

_JIT = dict(cache=True, nogil=True, error_model="numpy")

#: pybullet TinyRenderer's default light for a z-up world (its ``m_upAxis == 2`` case)
LIGHT_DIR = np.array([-50.0, 30.0, 100.0]) / np.linalg.norm([-50.0, 30.0, 100.0])
AMBIENT, DIFFUSE, SPECULAR = 0.6, 0.35, 0.05
BACKGROUND = 255
#: barycentric slack of the coverage test: a pixel centre on an edge shared by two
#: triangles is covered by one of them despite the rounding of the incremental sums
_EPS = 1e-7
#: triangles per run whose bounds are tested against the view before its triangles are
CHUNK = 64


def face_intensity(normals: np.ndarray) -> np.ndarray:
    """(f,) TinyRenderer's light intensity of faces with unit world normals (f, 3)."""
    nl = normals @ LIGHT_DIR
    diffuse = np.maximum(nl, 0.0)
    refl = normals * (2.0 * nl)[:, None] - LIGHT_DIR
    refl /= np.maximum(np.linalg.norm(refl, axis=1, keepdims=True), 1e-12)
    spec = np.maximum(refl[:, 2], 0.0) ** 2
    return AMBIENT + np.minimum(diffuse * DIFFUSE + spec * SPECULAR, 1.0 - AMBIENT)


class RasterScene:
    """The scene's triangles in the order pybullet draws them (the parts of
    :func:`~armp_nav.sim.render.scene_obj_files`: one-colour groups sorted by colour,
    then the per-face coloured ones, then each image-textured surface), with per-face
    shading and colours and the textures packed into one array."""

    def __init__(self, scene_or_surfaces) -> None:
        surfs = scene_or_surfaces if isinstance(scene_or_surfaces, list) else surfaces(scene_or_surfaces)
        groups: dict[tuple, list] = {}
        percolour, images = [], []
        for s in surfs:
            if s.texture is not None:
                images.append(s)
            elif s.rgba.ndim == 2:
                percolour.append(s)
            else:
                groups.setdefault(tuple(np.round(s.rgba, 3)), []).append(s)
        tris, base, mult, tex, uvs = [], [], [], [], []
        textures: list[np.ndarray] = []

        def add(v, f, b, m, t, uv):
            tris.append(v[f])
            base.append(b)
            mult.append(m)
            tex.append(np.full(len(f), t, np.int32))
            uvs.append(uv[f] if uv is not None else np.zeros((len(f), 3, 2)))

        for color, parts in sorted(groups.items()):
            for s in parts:  # white texel x the part's colour, as pybullet's untextured shape
                n = len(s.faces)
                add(s.vertices, s.faces, np.full((n, 3), 255.0), np.tile(np.array(color[:3]), (n, 1)), -1, None)
        if percolour:  # the palette: each face's quantized colour x white
            palette, index = _palette(np.concatenate([s.rgba for s in percolour]))
            start = 0
            for s in percolour:
                n = len(s.faces)
                add(s.vertices, s.faces, palette[index[start:start + n]].astype(float), np.ones((n, 3)), -1, None)
                start += n
        slot: dict[int, int] = {}  # one copy of a texture that several surfaces share
        for s in images:
            n = len(s.faces)
            if id(s.texture) not in slot:
                slot[id(s.texture)] = len(textures)
                textures.append(s.texture)
            add(s.vertices, s.faces, np.zeros((n, 3)), np.tile(np.asarray(s.rgba, float)[:3], (n, 1)),
                slot[id(s.texture)], s.uv)
        if tris:
            self.tris = np.ascontiguousarray(np.concatenate(tris), np.float64)
        else:
            self.tris = np.zeros((0, 3, 3))
        f = len(self.tris)
        self.base = np.ascontiguousarray(np.concatenate(base) if base else np.zeros((0, 3)), np.float32)
        self.mult = np.ascontiguousarray(np.concatenate(mult) if mult else np.zeros((0, 3)), np.float32)
        self.tex = np.ascontiguousarray(np.concatenate(tex) if tex else np.zeros(0, np.int32), np.int32)
        self.uv = np.ascontiguousarray(np.concatenate(uvs) if uvs else np.zeros((0, 3, 2)), np.float64)
        e1 = self.tris[:, 1] - self.tris[:, 0]
        e2 = self.tris[:, 2] - self.tris[:, 0]
        nrm = np.cross(e1, e2)
        nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
        nrm = np.round(nrm, 4)  # the .obj files' "vn" precision
        nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
        self.intensity = face_intensity(nrm).astype(np.float32) if f else np.zeros(0, np.float32)
        self.normals = np.ascontiguousarray(nrm, np.float64)
        # the final 8-bit colour of each untextured face (constant over it: flat shading)
        it = self.intensity[:, None]
        self.flat = np.floor(np.floor(self.base * it) * self.mult).astype(np.uint8)
        sizes = [t.shape[0] * t.shape[1] * 3 for t in textures]
        self.tex_offset = np.cumsum([0] + sizes[:-1]).astype(np.int64) if textures else np.zeros(0, np.int64)
        self.tex_w = np.array([t.shape[1] for t in textures], np.int64)
        self.tex_h = np.array([t.shape[0] for t in textures], np.int64)
        m = -(-f // CHUNK)
        self.boxes = np.zeros((m, 2, 3))
        for k in range(m):
            run = self.tris[k * CHUNK:(k + 1) * CHUNK].reshape(-1, 3)
            self.boxes[k, 0], self.boxes[k, 1] = run.min(axis=0), run.max(axis=0)
        self.tex_data = (np.concatenate([t.reshape(-1) for t in textures]) if textures else np.zeros(1)).astype(np.uint8)


@numba.njit(**_JIT)
def _shade(c, it, m):
    """TinyRenderer's 8-bit colour: texel x intensity truncated, x the face colour truncated."""
    return np.uint8(math.floor(math.floor(np.float32(c) * it) * m))


@numba.njit(**_JIT)
def _draw(px, py, iz, uu, vv, w, h, tri, flat, mult, tex, intensity, tex_data, tex_offset, tex_w, tex_h,
          izmin, izmax, rgb, izbuf):
    """Rasterise one screen-space triangle (px, py: viewport coordinates; iz: 1 / z-depth;
    uu, vv: texture coordinates at the corners) into ``rgb`` (h, w, 3) and the inverse
    depth buffer ``izbuf`` (h, w), TinyRenderer's coverage test on the covered span of
    each row only."""
    xmin = max(0.0, min(px[0], min(px[1], px[2])))
    xmax = min(w - 1.0, max(px[0], max(px[1], px[2])))
    ymin = max(0.0, min(py[0], min(py[1], py[2])))
    ymax = min(h - 1.0, max(py[0], max(py[1], py[2])))
    if xmin > xmax or ymin > ymax:
        return
    # TinyRenderer's barycentric(): u = (C - A, B - A, A - P)_x cross (...)_y
    ax, ay = px[0], py[0]
    s00, s01 = px[2] - ax, px[1] - ax
    s10, s11 = py[2] - ay, py[1] - ay
    uz = s00 * s11 - s01 * s10
    if abs(uz) <= 1e-2:
        return
    inv = 1.0 / uz
    d1, d2 = s10 * inv, s11 * inv
    t = tex[tri]
    it = intensity[tri]
    x0, x1 = int(xmin), int(xmax)
    if x1 > xmax:
        x1 -= 1
    # b1 = uy / uz, b2 = ux / uz, b0 = 1 - b1 - b2, each linear in x on a row: p + q x,
    # p linear in y; the span where all three are >= 0 is found per row, then tested
    q1, q2 = -d1, d2
    q0 = -q1 - q2
    r0 = 1.0 / q0 if q0 != 0.0 else 0.0  # reciprocal slopes (0: constant along the row)
    r1 = 1.0 / q1 if q1 != 0.0 else 0.0
    r2 = 1.0 / q2 if q2 != 0.0 else 0.0
    for y in range(int(ymin), int(ymax) + 1):
        if y > ymax:
            break
        s12 = ay - y
        p1 = (ax * s10 - s00 * s12) * inv
        p2 = (s01 * s12 - ax * s11) * inv
        p0 = 1.0 - p1 - p2
        lo, hi = xmin, xmax
        empty = False
        for pq in range(3):
            pp = p0 if pq == 0 else (p1 if pq == 1 else p2)
            rr = r0 if pq == 0 else (r1 if pq == 1 else r2)
            if rr > 0.0:
                lo = max(lo, -pp * rr)
            elif rr < 0.0:
                hi = min(hi, -pp * rr)
            elif pp < 0.0:
                empty = True
        if empty or lo > hi + 2.0:
            continue
        xa = max(x0, int(math.ceil(lo)) - 1)
        xb = min(x1, int(math.floor(hi)) + 1)
        row = h - 1 - y
        s02 = ax - xa
        b2 = (s01 * s12 - s02 * s11) * inv  # incremental in x: b2 += s11 / uz, b1 -= s10 / uz
        b1 = (s02 * s10 - s00 * s12) * inv
        for x in range(xa, xb + 1):
            b0 = 1.0 - b1 - b2
            if b0 < -_EPS or b1 < -_EPS or b2 < -_EPS:  # inclusive edges, as TinyRenderer's
                b2 += d2
                b1 -= d1
                continue
            c1, c2 = b1, b2
            b2 += d2
            b1 -= d1
            wz = b0 * iz[0] + c1 * iz[1] + c2 * iz[2]  # 1 / z, affine in the screen
            if wz < izbuf[row, x] or wz < izmin or wz > izmax:
                continue
            izbuf[row, x] = wz
            if t < 0:
                rgb[row, x, 0] = flat[tri, 0]
                rgb[row, x, 1] = flat[tri, 1]
                rgb[row, x, 2] = flat[tri, 2]
            else:
                z = 1.0 / wz
                u = (b0 * iz[0] * uu[0] + c1 * iz[1] * uu[1] + c2 * iz[2] * uu[2]) * z
                v = (b0 * iz[0] * vv[0] + c1 * iz[1] * vv[1] + c2 * iz[2] * vv[2]) * z
                u -= math.floor(u)
                v -= math.floor(v)
                tw, th = tex_w[t], tex_h[t]
                tx = min(int(u * tw), tw - 1)
                ty = min(int(v * th), th - 1)
                o = tex_offset[t] + ((th - 1 - ty) * tw + tx) * 3
                rgb[row, x, 0] = _shade(tex_data[o], it, mult[tri, 0])
                rgb[row, x, 1] = _shade(tex_data[o + 1], it, mult[tri, 1])
                rgb[row, x, 2] = _shade(tex_data[o + 2], it, mult[tri, 2])


@numba.njit(**_JIT)
def render_views(tris, normals, flat, mult, tex, uv, intensity, tex_data, tex_offset, tex_w, tex_h, boxes,
                 eyes, rots, fx, fy, near, far, rgb_out, depth_out):
    """Frames of k cameras: ``eyes`` (k, 3) world, ``rots`` (k, 3, 3) rows = the camera's
    right, up and forward axes in world; fx, fy the projection's x and y scale (ndc per
    unit of x / z).  Faces whose normal points away from the eye are culled, as
    TinyRenderer culls them; ``boxes`` (m, 2, 3) are the bounds of each run of
    :data:`CHUNK` consecutive triangles, skipped whole when outside the view (the
    triangles keep their order, so depth ties resolve as without).  Writes ``rgb_out`` (k, h, w, 3) uint8 and ``depth_out``
    (k, h, w) float32 (z-depth, m; ``far`` where nothing is drawn)."""
    for c in range(eyes.shape[0]):
        _render_one(c, tris, normals, flat, mult, tex, uv, intensity, tex_data, tex_offset, tex_w, tex_h, boxes,
                    eyes, rots, fx, fy, near, far, rgb_out, depth_out)


@numba.njit(parallel=True, **_JIT)
def render_views_parallel(tris, normals, flat, mult, tex, uv, intensity, tex_data, tex_offset, tex_w, tex_h, boxes,
                          eyes, rots, fx, fy, near, far, rgb_out, depth_out):
    """:func:`render_views` with the cameras spread over numba's threads (each frame is
    drawn by one thread alone, so the frames are the same bits)."""
    for c in numba.prange(eyes.shape[0]):
        _render_one(c, tris, normals, flat, mult, tex, uv, intensity, tex_data, tex_offset, tex_w, tex_h, boxes,
                    eyes, rots, fx, fy, near, far, rgb_out, depth_out)


@numba.njit(**_JIT)
def _render_one(c, tris, normals, flat, mult, tex, uv, intensity, tex_data, tex_offset, tex_w, tex_h, boxes,
                eyes, rots, fx, fy, near, far, rgb_out, depth_out):
    h, w = rgb_out.shape[1], rgb_out.shape[2]
    nt = tris.shape[0]
    cam = np.empty((4, 3))  # up to 4 clipped corners: x, y, z (camera: right, up, forward)
    cuv = np.empty((4, 2))
    px = np.empty(3)
    py = np.empty(3)
    iz = np.empty(3)
    uu = np.empty(3)
    vv = np.empty(3)
    src = np.empty((3, 3))
    izbuf = np.empty((h, w))
    izmin, izmax = 1.0 / far, 1.0 / near
    rgb = rgb_out[c]
    rgb[:] = BACKGROUND
    izbuf[:] = 0.0
    ex, ey, ez = eyes[c, 0], eyes[c, 1], eyes[c, 2]
    r = rots[c]
    for ch in range(boxes.shape[0]):
        if _box_outside(boxes[ch], ex, ey, ez, r, fx, fy, near, far):
            continue
        for i in range(ch * CHUNK, min(nt, (ch + 1) * CHUNK)):
            if (normals[i, 0] * (tris[i, 0, 0] - ex) + normals[i, 1] * (tris[i, 0, 1] - ey)
                    + normals[i, 2] * (tris[i, 0, 2] - ez)) >= 0.0:
                continue  # back face
            zmin = np.inf
            zmax = -np.inf
            for j in range(3):
                dx = tris[i, j, 0] - ex
                dy = tris[i, j, 1] - ey
                dz = tris[i, j, 2] - ez
                for a in range(3):
                    src[j, a] = r[a, 0] * dx + r[a, 1] * dy + r[a, 2] * dz
                zmin = min(zmin, src[j, 2])
                zmax = max(zmax, src[j, 2])
            if zmax < near or zmin > far:
                continue
            # frustum: all corners beyond one side plane (|x| <= z / fx, |y| <= z / fy)
            if (src[0, 0] * fx > src[0, 2] and src[1, 0] * fx > src[1, 2] and src[2, 0] * fx > src[2, 2]) or \
               (-src[0, 0] * fx > src[0, 2] and -src[1, 0] * fx > src[1, 2] and -src[2, 0] * fx > src[2, 2]) or \
               (src[0, 1] * fy > src[0, 2] and src[1, 1] * fy > src[1, 2] and src[2, 1] * fy > src[2, 2]) or \
               (-src[0, 1] * fy > src[0, 2] and -src[1, 1] * fy > src[1, 2] and -src[2, 1] * fy > src[2, 2]):
                continue
            # clip at the near plane (Sutherland-Hodgman on z >= near): 3 or 4 corners
            m = 0
            for j in range(3):
                jn = (j + 1) % 3
                za, zb = src[j, 2], src[jn, 2]
                if za >= near:
                    for a in range(3):
                        cam[m, a] = src[j, a]
                    cuv[m, 0] = uv[i, j, 0]
                    cuv[m, 1] = uv[i, j, 1]
                    m += 1
                if (za >= near) != (zb >= near):
                    s = (near - za) / (zb - za)
                    for a in range(3):
                        cam[m, a] = src[j, a] + s * (src[jn, a] - src[j, a])
                    cuv[m, 0] = uv[i, j, 0] + s * (uv[i, jn, 0] - uv[i, j, 0])
                    cuv[m, 1] = uv[i, j, 1] + s * (uv[i, jn, 1] - uv[i, j, 1])
                    m += 1
            for f in range(m - 2):  # a fan: (0, 1, 2), (0, 2, 3)
                for q in range(3):
                    j = 0 if q == 0 else f + q
                    z = cam[j, 2]
                    px[q] = 0.5 * w * (cam[j, 0] * fx / z) + 0.5 * w
                    py[q] = 0.5 * h * (cam[j, 1] * fy / z) + 0.5 * h
                    iz[q] = 1.0 / z
                    uu[q] = cuv[j, 0]
                    vv[q] = cuv[j, 1]
                # no pixel sample point (integer viewport coordinates) inside the bounds: nothing to draw
                if math.floor(max(px[0], max(px[1], px[2]))) < math.ceil(min(px[0], min(px[1], px[2]))) or \
                   math.floor(max(py[0], max(py[1], py[2]))) < math.ceil(min(py[0], min(py[1], py[2]))):
                    continue
                _draw(px, py, iz, uu, vv, w, h, i, flat, mult, tex, intensity, tex_data, tex_offset, tex_w, tex_h,
                      izmin, izmax, rgb, izbuf)
    d = depth_out[c]
    for y in range(h):
        for x in range(w):
            d[y, x] = far if izbuf[y, x] <= 0.0 else min(far, 1.0 / izbuf[y, x])


@numba.njit(**_JIT)
def _box_outside(box, ex, ey, ez, r, fx, fy, near, far):
    """Whether all 8 corners of an axis-aligned box lie beyond one plane of the view frustum."""
    n0 = n1 = n2 = n3 = n4 = n5 = 0
    for k in range(8):
        dx = (box[1, 0] if k & 1 else box[0, 0]) - ex
        dy = (box[1, 1] if k & 2 else box[0, 1]) - ey
        dz = (box[1, 2] if k & 4 else box[0, 2]) - ez
        x = r[0, 0] * dx + r[0, 1] * dy + r[0, 2] * dz
        y = r[1, 0] * dx + r[1, 1] * dy + r[1, 2] * dz
        z = r[2, 0] * dx + r[2, 1] * dy + r[2, 2] * dz
        n0 += z < near
        n1 += z > far
        n2 += x * fx > z
        n3 += -x * fx > z
        n4 += y * fy > z
        n5 += -y * fy > z
    return n0 == 8 or n1 == 8 or n2 == 8 or n3 == 8 or n4 == 8 or n5 == 8


class RasterRenderer:
    """The egocentric RGB-D camera of :class:`~armp_nav.sim.render.SceneRenderer` drawn by
    :func:`render_views` (same intrinsics: width, height, hfov degrees, max_depth m);
    with ``parallel`` the cameras of one :meth:`views` call are spread over numba's
    threads (``NUMBA_NUM_THREADS``, all cores by default; off by default: on a box
    whose cores other jobs share it measured slower than one thread)."""

    def __init__(self, scene, width: int = 128, height: int = 128, hfov: float = 90.0, max_depth: float = 10.0,
                 parallel: bool = False) -> None:
        self.parallel = bool(parallel)  # several cameras of one call on numba's threads
        self.scene = scene if isinstance(scene, RasterScene) else RasterScene(scene)
        self.width, self.height = int(width), int(height)
        self.hfov = float(hfov)
        self.max_depth = float(max_depth)
        self.vfov = math.degrees(2 * math.atan(math.tan(math.radians(self.hfov) / 2) * self.height / self.width))
        # pybullet's computeProjectionMatrixFOV: y scale 1 / tan(vfov / 2), x scale that / aspect
        self.fy = 1.0 / math.tan(math.radians(self.vfov) / 2)
        self.fx = self.fy / (self.width / self.height)

    def views(self, eyes, forwards, ups, depth: bool = True):
        """Frames of k cameras (eyes, forwards, ups: (k, 3) world; a camera's up need only
        not be parallel to its forward) -> (rgb (k, H, W, 3) uint8, depth (k, H, W, 1)
        float32 m or None)."""
        eyes = np.ascontiguousarray(np.asarray(eyes, float).reshape(-1, 3))
        fwd = np.asarray(forwards, float).reshape(-1, 3)
        up = np.asarray(ups, float).reshape(-1, 3)
        f = fwd / np.linalg.norm(fwd, axis=1, keepdims=True)
        s = np.cross(f, up)
        s /= np.linalg.norm(s, axis=1, keepdims=True)
        u = np.cross(s, f)  # computeViewMatrix's orthonormal camera frame
        rots = np.ascontiguousarray(np.stack([s, u, f], axis=1))
        k = len(eyes)
        rgb = np.empty((k, self.height, self.width, 3), np.uint8)
        dep = np.empty((k, self.height, self.width), np.float32)
        sc = self.scene
        kernel = render_views_parallel if (self.parallel and len(eyes) > 1) else render_views
        kernel(sc.tris, sc.normals, sc.flat, sc.mult, sc.tex, sc.uv, sc.intensity, sc.tex_data, sc.tex_offset, sc.tex_w,
                     sc.tex_h, sc.boxes, eyes, rots, self.fx, self.fy, NEAR_PLANE, self.max_depth, rgb, dep)
        return rgb, (dep[..., None] if depth else None)

    def view(self, eye, forward, up, depth: bool = True):
        """One camera -> (rgb (H, W, 3) uint8, depth (H, W, 1) float32 m or None)."""
        rgb, dep = self.views(eye, forward, up, depth)
        return rgb[0], (dep[0] if depth else None)


__all__ = ["RasterRenderer", "RasterScene", "render_views", "render_views_parallel", "face_intensity", "LIGHT_DIR"]
