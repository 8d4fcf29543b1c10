"""Headless rendering in pybullet DIRECT mode: the scene with its colours, the Aliengo
URDF posed from joint angles, an egocentric RGB-D camera on the robot's head and a
third-person follow camera.

pybullet cannot read ``.glb``, so the scene's geometries are written once, in world
coordinates, to ``.obj`` files in a cache folder keyed by a hash of the geometry
(``$ARMP_NAV_CACHE`` or ``~/.cache/armp_nav/render/<hash>/``): geometries of one colour
grouped by colour, each group one visual shape with its ``rgbaColor``; geometries whose
faces differ in colour (per-vertex colours, as OBJ ``v x y z r g b`` lines or PLY scans
carry them, per-face colours, textures) one shape whose faces sample their colour
(per-vertex colours averaged over the face) from a palette texture.

Renderers of the egocentric camera: ``"raster"`` (:mod:`armp_nav.sim.raster`, a compiled
rasteriser drawing TinyRenderer's frames), ``"tiny"`` (TinyRenderer, CPU) and ``"egl"``
(the EGL plugin, for a GPU; when it cannot be loaded a warning says so and TinyRenderer
is used).  The third-person view is always pybullet's.  The egocentric depth is
Habitat's (:func:`armp_nav.sim.sensors.habitat_depth`: clipped to ``[min_depth,
max_depth]``, optionally normalized); :meth:`SceneRenderer.view` gives metres.
"""

from __future__ import annotations

import hashlib
import math
import os
import warnings
from pathlib import Path
from typing import NamedTuple

import numpy as np

from armp_nav.geometry import quat_to_matrix
from armp_nav.sim.backends import RobotState
from armp_nav.sim.scene_geometry import (  # noqa: F401 - DEFAULT_RGBA, face_colors: the names render had
    DEFAULT_RGBA,
    MAX_PALETTE_COLORS,
    NEAR_PLANE,
    Surface,
    _palette,
    face_colors,
    surfaces,
    transform,
)
from navmesh.fileio import atomic_path

#: egocentric camera in the trunk frame: just ahead of the head, looking along +x
HEAD_CAMERA_OFFSET = np.array([0.34, 0.0, 0.05])


def cache_root() -> Path:
    env = os.environ.get("ARMP_NAV_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "armp_nav"


#: texels per side of one palette colour (so the EGL renderer's filtering stays inside it)
PALETTE_BLOCK = 4


class ObjPart(NamedTuple):
    """One ``.obj`` pybullet loads as a visual shape: drawn in ``rgba`` (0..1), or, when
    ``texture`` is set, in the colours of that PNG times ``rgba`` (the palette's ``rgba``
    is white; an image texture's is its base-colour factor)."""

    path: Path
    rgba: np.ndarray
    texture: Path | None = None


def _world_geometries(scene) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """[(vertices (v, 3) world, faces (f, 3), rgba)] of the untextured surfaces of a
    trimesh.Scene; ``rgba`` is (4,) float 0..1 for a geometry of one colour, else (f, 4)."""
    return [(s.vertices, s.faces, s.rgba) for s in surfaces(scene) if s.texture is None]


def trimesh_transform(v: np.ndarray, t: np.ndarray) -> np.ndarray:
    return transform(v, t)


def _obj_lines(v: np.ndarray, f: np.ndarray, base: int, nbase: int, uv: np.ndarray | None = None) -> list[str]:
    """OBJ lines of one mesh: vertices, one normal per face (flat shading; shared box corners
    would smear it), faces; with ``uv`` (f,) the texture coordinate index of each face."""
    e1 = v[f[:, 1]] - v[f[:, 0]]
    e2 = v[f[:, 2]] - v[f[:, 0]]
    nrm = np.cross(e1, e2)
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
    lines = [f"v {x:.5f} {y:.5f} {z:.5f}" for x, y, z in v]
    lines += [f"vn {x:.4f} {y:.4f} {z:.4f}" for x, y, z in nrm]
    if uv is None:
        lines += [f"f {a + base}//{k + nbase} {b + base}//{k + nbase} {c + base}//{k + nbase}"
                  for k, (a, b, c) in enumerate(f)]
    else:
        lines += [f"f {a + base}/{t}/{k + nbase} {b + base}/{t}/{k + nbase} {c + base}/{t}/{k + nbase}"
                  for k, ((a, b, c), t) in enumerate(zip(f, uv + 1))]
    return lines


def _write_atomic(path: Path, write) -> None:
    with atomic_path(path) as tmp:
        write(tmp)


def scene_obj_files(scene) -> list[ObjPart]:
    """Write (once) the scene's geometry as ``.obj`` files -> [:class:`ObjPart`].

    Geometries of one colour are grouped into one ``.obj`` per colour; geometries whose
    faces or vertices differ in colour go into one ``textured.obj`` whose faces point at
    their colour in a palette texture ``palette.png`` (per-vertex colours are averaged
    over each face); each image-textured geometry (glTF base-colour texture, OBJ + MTL
    ``map_Kd``) is its own ``image<k>.obj`` with its texture coordinates and
    ``image<k>.png`` (:mod:`armp_nav.sim.scene_geometry` reads the scene).
    """
    return _obj_parts(surfaces(scene))


def _folder(surfs: list[Surface]) -> Path:
    h = hashlib.sha1(b"obj-v2 face normals")
    for s in surfs:
        h.update(np.round(s.vertices, 5).tobytes())
        h.update(s.faces.tobytes())
        if s.rgba.ndim == 2:
            h.update(b"per-face colours")
        h.update(np.round(s.rgba, 4).tobytes())
        if s.texture is not None:
            h.update(b"image texture")
            h.update(np.round(s.uv, 6).tobytes())
            h.update(np.asarray(s.texture.shape, np.int64).tobytes())
            h.update(hashlib.sha1(s.texture.tobytes()).digest())
    return cache_root() / "render" / h.hexdigest()[:16]


def _obj_parts(surfs: list[Surface]) -> list[ObjPart]:
    folder = _folder(surfs)
    groups: dict[tuple, list] = {}
    textured, images = [], []
    for s in surfs:
        if s.texture is not None:
            images.append(s)
        elif s.rgba.ndim == 2:
            textured.append((s.vertices, s.faces, s.rgba))
        else:
            groups.setdefault(tuple(np.round(s.rgba, 3)), []).append((s.vertices, s.faces))
    out = []
    for k, (color, parts) in enumerate(sorted(groups.items())):
        path = folder / f"part{k:03d}.obj"
        if not path.is_file():
            folder.mkdir(parents=True, exist_ok=True)
            lines = []
            base, nbase = 1, 1
            for v, f in parts:
                lines += _obj_lines(v, f, base, nbase)
                base += len(v)
                nbase += len(f)
            _write_atomic(path, lambda p: p.write_text("\n".join(lines) + "\n"))
        out.append(ObjPart(path, np.array(color)))
    if textured:
        out.append(_textured_part(folder, textured))
    pngs: dict[int, Path] = {}  # one PNG of a texture that several surfaces share
    for k, s in enumerate(images):
        out.append(_image_part(folder, k, s, pngs))
    return out


def _image_part(folder: Path, k: int, s: Surface, pngs: dict) -> ObjPart:
    """One image-textured surface as ``image<k>.obj`` (a ``vt`` per vertex) + ``image<j>.png``
    (``j``: the first surface with that texture)."""
    path = folder / f"image{k:03d}.obj"
    png = pngs.setdefault(id(s.texture), folder / f"image{k:03d}.png")
    if not png.is_file():
        import cv2

        folder.mkdir(parents=True, exist_ok=True)
        _write_atomic(png, lambda p: cv2.imwrite(str(p), s.texture[:, :, ::-1]))
    if not path.is_file():
        folder.mkdir(parents=True, exist_ok=True)
        v, f = s.vertices, s.faces
        e1 = v[f[:, 1]] - v[f[:, 0]]
        e2 = v[f[:, 2]] - v[f[:, 0]]
        nrm = np.cross(e1, e2)
        nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
        lines = [f"v {x:.5f} {y:.5f} {z:.5f}" for x, y, z in v]
        lines += [f"vt {a:.6f} {b:.6f}" for a, b in s.uv]
        lines += [f"vn {x:.4f} {y:.4f} {z:.4f}" for x, y, z in nrm]
        lines += [f"f {a + 1}/{a + 1}/{j + 1} {b + 1}/{b + 1}/{j + 1} {c + 1}/{c + 1}/{j + 1}"
                  for j, (a, b, c) in enumerate(f)]
        _write_atomic(path, lambda p: p.write_text("\n".join(lines) + "\n"))
    return ObjPart(path, np.asarray(s.rgba, float), png)


def _textured_part(folder: Path, geoms: list) -> ObjPart:
    """The per-face-coloured geometries as ``textured.obj`` + ``palette.png``."""
    path, png = folder / "textured.obj", folder / "palette.png"
    if not (path.is_file() and png.is_file()):
        import cv2

        folder.mkdir(parents=True, exist_ok=True)
        palette, index = _palette(np.concatenate([c for _, _, c in geoms]))
        b = PALETTE_BLOCK
        cols = int(math.ceil(math.sqrt(len(palette))))
        rows = int(math.ceil(len(palette) / cols))
        image = np.zeros((rows * b, cols * b, 3), np.uint8)
        r, c = np.divmod(np.arange(len(palette)), cols)
        for k in range(len(palette)):
            image[r[k] * b:(r[k] + 1) * b, c[k] * b:(c[k] + 1) * b] = palette[k]
        # OBJ texture coordinates: u left to right, v bottom to top, at each block's centre
        uv = np.column_stack([(c * b + b / 2) / image.shape[1], 1.0 - (r * b + b / 2) / image.shape[0]])
        lines = [f"vt {u:.6f} {w:.6f}" for u, w in uv]
        base, nbase, start = 1, 1, 0
        for v, f, _ in geoms:
            lines += _obj_lines(v, f, base, nbase, index[start:start + len(f)])
            base += len(v)
            nbase += len(f)
            start += len(f)
        _write_atomic(png, lambda p: cv2.imwrite(str(p), image[:, :, ::-1]))
        _write_atomic(path, lambda p: p.write_text("\n".join(lines) + "\n"))
    return ObjPart(path, np.ones(4), png)


class SceneRenderer:
    """One pybullet DIRECT client holding the scene and one Aliengo (with ``"raster"``,
    connected only when the robot is posed or the follow camera wanted).

    scene : a z-up ``trimesh.Scene``.  width, height, hfov (degrees), max_depth (m) set the
    egocentric camera; renderer ``"raster"``, ``"tiny"`` or ``"egl"``; min_depth and
    normalize_depth the depth observation (:mod:`armp_nav.sim.sensors`).  The follow camera is kept on the
    robot's side of walls and ceilings by a ray cast on the scene mesh.
    """

    def __init__(self, scene, width: int = 128, height: int = 128, hfov: float = 90.0, max_depth: float = 10.0,
                 renderer: str = "tiny", min_depth: float = 0.0, normalize_depth: bool = False) -> None:
        self.width, self.height = int(width), int(height)
        self.hfov = float(hfov)
        self.max_depth = float(max_depth)
        self.min_depth = float(min_depth)
        self.normalize_depth = bool(normalize_depth)
        if renderer not in ("raster", "tiny", "egl"):
            from armp_nav.errors import InvalidConfigError

            raise InvalidConfigError(f"renderer={renderer!r} is not valid; choose one of 'raster', 'tiny', 'egl'")
        self._scene = scene
        self._egl = renderer == "egl"
        self.cid = None
        self.pb = None
        self.surfaces = surfaces(scene)
        self.vfov = math.degrees(2 * math.atan(math.tan(math.radians(self.hfov) / 2) * self.height / self.width))
        self._raster = None
        self.renderer_name = "tiny"
        if renderer == "raster":  # pybullet waits until the posed robot is wanted (pose, third_person)
            from armp_nav.sim.raster import RasterRenderer

            self._raster = RasterRenderer(self.surfaces, self.width, self.height, self.hfov, self.max_depth)
            self.renderer_name = "raster"
        else:
            self._ensure_pb()

    def _ensure_pb(self) -> None:
        """Connect pybullet and load the scene and the Aliengo (once)."""
        if self.pb is not None:
            return
        import pybullet as pb

        from armp_nav.robot import LEG_NAMES, urdf_path

        self.pb = pb
        self.cid = pb.connect(pb.DIRECT)
        self._renderer = pb.ER_TINY_RENDERER
        if self._egl:
            self._try_egl()
        scene = self._scene
        self._mesh = scene.to_geometry() if hasattr(scene, "to_geometry") else scene.dump(concatenate=True)
        textures: dict[Path, int] = {}
        for part in _obj_parts(self.surfaces):
            vs = pb.createVisualShape(pb.GEOM_MESH, fileName=str(part.path), rgbaColor=[float(c) for c in part.rgba],
                                      physicsClientId=self.cid)
            body = pb.createMultiBody(baseMass=0, baseVisualShapeIndex=vs, physicsClientId=self.cid)
            if part.texture is not None:
                if part.texture not in textures:
                    textures[part.texture] = pb.loadTexture(str(part.texture), physicsClientId=self.cid)
                tex = textures[part.texture]
                pb.changeVisualShape(body, -1, textureUniqueId=tex, physicsClientId=self.cid)
        self.robot = pb.loadURDF(urdf_path(), [0, 0, 0], [0, 0, 0, 1], useFixedBase=True, physicsClientId=self.cid)
        names = {pb.getJointInfo(self.robot, j, physicsClientId=self.cid)[1].decode(): j
                 for j in range(pb.getNumJoints(self.robot, physicsClientId=self.cid))}
        self.joints = [names[f"{n}_{p}_joint"] for n in LEG_NAMES for p in ("hip", "upper", "lower")]
        # pybullet places the base's inertial frame; the state gives the trunk link frame
        self._com = np.array(pb.getDynamicsInfo(self.robot, -1, physicsClientId=self.cid)[3])
        # the robot's own colours, to hide it from its head camera (it cannot see itself
        # there: the toes stay behind and below the 45-degree lower edge of the view) and
        # show it again for the follow camera; hiding saves about a quarter of the render
        self._robot_colors = [(d[1], tuple(d[7])) for d in pb.getVisualShapeData(self.robot, physicsClientId=self.cid)]
        self._robot_visible = True
        self._proj = pb.computeProjectionMatrixFOV(self.vfov, self.width / self.height, NEAR_PLANE, self.max_depth)

    def _try_egl(self) -> None:
        pb = self.pb
        try:
            import pkgutil

            egl = pkgutil.get_loader("eglRenderer")
            plugin = pb.loadPlugin(egl.get_filename(), "_eglRendererPlugin", physicsClientId=self.cid) if egl else -1
        except Exception as exc:  # noqa: BLE001
            plugin = -1
            why = str(exc)
        else:
            why = "the plugin did not load (no EGL device?)"
        if plugin < 0:
            warnings.warn(f"renderer='egl' is not available ({why}); falling back to TinyRenderer", RuntimeWarning,
                          stacklevel=3)
            return
        self.renderer_name = "egl"
        self._renderer = pb.ER_BULLET_HARDWARE_OPENGL

    # ------------------------------------------------------------------ posing
    def pose(self, state: RobotState, i: int = 0) -> None:
        """Put the robot at agent ``i``'s base pose and joint angles."""
        self._ensure_pb()
        pb = self.pb
        q = state.base_quat[i]
        p = state.base_pos[i] + quat_to_matrix(q) @ self._com
        pb.resetBasePositionAndOrientation(self.robot, p.tolist(), q.tolist(), physicsClientId=self.cid)
        pb.resetJointStatesMultiDof(self.robot, self.joints, [[float(a)] for a in state.joint_angles[i]],
                                    physicsClientId=self.cid)

    def _show_robot(self, visible: bool) -> None:
        self._ensure_pb()
        if visible == self._robot_visible:
            return
        for link, rgba in self._robot_colors:
            color = list(rgba) if visible else [rgba[0], rgba[1], rgba[2], 0.0]
            self.pb.changeVisualShape(self.robot, link, rgbaColor=color, physicsClientId=self.cid)
        self._robot_visible = visible

    # ------------------------------------------------------------------ cameras
    def _image(self, view, proj, width: int, height: int, want_depth: bool):
        self._ensure_pb()
        pb = self.pb
        flags = pb.ER_NO_SEGMENTATION_MASK
        _, _, rgba, depth, _ = pb.getCameraImage(width, height, view, proj, renderer=self._renderer, flags=flags,
                                                 shadow=0, physicsClientId=self.cid)
        rgb = np.asarray(rgba, np.uint8).reshape(height, width, 4)[:, :, :3]
        if not want_depth:
            return rgb, None
        zb = np.asarray(depth, np.float32).reshape(height, width)
        far, near = self.max_depth, NEAR_PLANE
        d = far * near / (far - (far - near) * zb)
        return rgb, np.clip(d, 0.0, self.max_depth).astype(np.float32)[:, :, None]

    def head_camera(self, state: RobotState, i: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(eye (3,), forward (3,), up (3,)) of agent ``i``'s egocentric camera, world."""
        r = quat_to_matrix(state.base_quat[i])
        eye = state.base_pos[i] + r @ HEAD_CAMERA_OFFSET
        return eye, r[:, 0], r[:, 2]

    def egocentric(self, state: RobotState, i: int = 0, depth: bool = True, pose: bool = True):
        """Agent ``i``'s head camera -> (rgb (H, W, 3) uint8, depth (H, W, 1) float32 m or None)."""
        if pose:
            self.pose(state, i)
        eye, fwd, up = self.head_camera(state, i)
        rgb, d = self.view(eye, fwd, up, depth)
        return rgb, self._sensor_depth(d)

    def egocentric_many(self, state: RobotState, rows, depth: bool = True):
        """The head cameras of agents ``rows`` (k,) -> (rgb (k, H, W, 3) uint8, depth
        (k, H, W, 1) float32 or None); one compiled call for the ``"raster"`` renderer.
        The robot is not posed (it is hidden from these cameras)."""
        rows = [int(i) for i in rows]
        if self._raster is not None:
            r = quat_to_matrix(state.base_quat[rows]).reshape(-1, 3, 3)
            eyes = state.base_pos[rows] + r @ HEAD_CAMERA_OFFSET
            rgb, d = self._raster.views(eyes, r[:, :, 0], r[:, :, 2], depth)
            return rgb, self._sensor_depth(d)
        rgbs, depths = [], []
        for i in rows:
            rgb, d = self.egocentric(state, i, depth=depth, pose=False)
            rgbs.append(rgb)
            depths.append(d)
        if not rows:
            return (np.zeros((0, self.height, self.width, 3), np.uint8),
                    np.zeros((0, self.height, self.width, 1), np.float32) if depth else None)
        return np.stack(rgbs), (np.stack(depths) if depth else None)

    def _sensor_depth(self, d):
        if d is None or (self.min_depth == 0.0 and not self.normalize_depth):
            return d  # already in [0, max_depth]: the far plane is max_depth
        from armp_nav.sim.sensors import habitat_depth

        return habitat_depth(d, self.min_depth, self.max_depth, self.normalize_depth)

    def view(self, eye, forward, up, depth: bool = True):
        """The scene (the robot hidden) from a camera at ``eye`` looking along ``forward``
        with ``up`` (world, 3 each) and the egocentric camera's intrinsics -> (rgb (H, W, 3)
        uint8, depth (H, W, 1) float32 m or None)."""
        if self._raster is not None:
            return self._raster.view(eye, forward, up, depth)
        self._ensure_pb()
        self._show_robot(False)
        eye = np.asarray(eye, float)
        view = self.pb.computeViewMatrix(eye.tolist(), (eye + np.asarray(forward, float)).tolist(),
                                         np.asarray(up, float).tolist())
        return self._image(view, self._proj, self.width, self.height, depth)

    def third_person(self, state: RobotState, i: int = 0, width: int = 320, height: int = 240,
                     distance: float = 1.6, elevation: float = 0.9, pose: bool = True) -> np.ndarray:
        """A follow camera behind and above agent ``i``, looking at its trunk -> (h, w, 3) uint8."""
        self._ensure_pb()
        if pose:
            self.pose(state, i)
        self._show_robot(True)
        yaw = state.yaw[i]
        target = state.base_pos[i]
        eye = self._follow_eye(target, yaw, distance, elevation)
        view = self.pb.computeViewMatrix(eye.tolist(), target.tolist(), [0, 0, 1])
        proj = self.pb.computeProjectionMatrixFOV(60.0, width / height, 0.05, 30.0)
        return self._image(view, proj, width, height, False)[0]

    def _follow_eye(self, target: np.ndarray, yaw: float, distance: float, elevation: float) -> np.ndarray:
        """The follow camera's eye: behind and above ``target``; where a wall or ceiling is
        in the way, a closer and higher spot, else the first spot pulled in to 85 % of the
        first surface between the trunk and the camera."""
        back = np.array([-math.cos(yaw), -math.sin(yaw), 0.0])
        first = None
        for scale_d, scale_e in ((1.0, 1.0), (0.6, 1.3), (0.25, 1.6)):
            eye = target + back * distance * scale_d + np.array([0.0, 0.0, elevation * scale_e])
            d = eye - target
            length = float(np.linalg.norm(d))
            hit, _, _ = self._mesh.ray.intersects_location(target[None], (d / length)[None], multiple_hits=False)
            near = float(np.linalg.norm(hit - target, axis=1).min()) if len(hit) else np.inf
            if near >= length:
                return eye
            if first is None:
                first = target + d * (0.85 * near / length)
        return first

    def close(self) -> None:
        if self.cid is not None:
            try:
                self.pb.disconnect(self.cid)
            except Exception:  # noqa: BLE001 - already gone
                pass
            self.cid = None

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:  # noqa: BLE001
            pass


class TopDownMap:
    """A top-down picture for people: the navigable area of the robot's floor (grey),
    the planned path, the walked trajectory, the goal and the robot (numpy + opencv)."""

    def __init__(self, navmesh, floors: list[tuple[str, float]], meters_per_pixel: float = 0.05) -> None:
        from armp_nav.topdown import floor_image

        self.nm = navmesh
        self.floors = floors
        self.mpp = float(meters_per_pixel)
        self.extent = navmesh.topdown_extent(self.mpp)
        self.heights = [h for _, h in floors]
        self._images = []
        for k in range(len(floors)):
            img = floor_image(navmesh, floors, k, self.mpp)
            rgb = np.where(img[..., None], np.array([235, 235, 235], np.uint8), np.array([70, 70, 70], np.uint8))
            self._images.append(np.ascontiguousarray(rgb[::-1]))  # row 0 = max y (image convention)

    def _px(self, pts: np.ndarray) -> np.ndarray:
        x0, _, _, y1 = self.extent
        p = np.asarray(pts, float).reshape(-1, 3)
        return np.column_stack([(p[:, 0] - x0) / self.mpp, (y1 - p[:, 1]) / self.mpp]).astype(np.int32)

    def draw(self, position: np.ndarray, yaw: float, goal: np.ndarray | None = None, path: np.ndarray | None = None,
             trajectory: np.ndarray | None = None) -> np.ndarray:
        """(h, w, 3) uint8 RGB of the floor under ``position`` with the overlays."""
        import cv2

        from armp_nav.topdown import floor_index

        k = int(floor_index([position[2]], self.heights)[0])
        img = self._images[k].copy()
        if path is not None and len(path) > 1:
            cv2.polylines(img, [self._px(path)], False, (214, 39, 40), 2, cv2.LINE_AA)
        if trajectory is not None and len(trajectory) > 1:
            cv2.polylines(img, [self._px(trajectory)], False, (31, 119, 180), 2, cv2.LINE_AA)
        if goal is not None:
            g = self._px(goal)[0]
            cv2.drawMarker(img, (int(g[0]), int(g[1])), (255, 160, 0), cv2.MARKER_STAR, 14, 2)
        p = self._px(position)[0]
        tip = p + (np.array([math.cos(yaw), -math.sin(yaw)]) * 0.45 / self.mpp).astype(np.int32)
        cv2.circle(img, (int(p[0]), int(p[1])), max(3, int(0.2 / self.mpp)), (44, 160, 44), -1, cv2.LINE_AA)
        cv2.line(img, (int(p[0]), int(p[1])), (int(tip[0]), int(tip[1])), (0, 90, 0), 2, cv2.LINE_AA)
        cv2.putText(img, self.floors[k][0], (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
        return img


__all__ = ["SceneRenderer", "TopDownMap", "ObjPart", "scene_obj_files", "HEAD_CAMERA_OFFSET"]
