"""A trimesh scene's surfaces as the renderers draw them: world triangles, a colour per
face and, for textured meshes, texture coordinates and the texture image.

One reading of the scene for both renderers (:mod:`armp_nav.sim.render` writes it to
``.obj`` files for pybullet, :mod:`armp_nav.sim.raster` rasterises it directly):

- glTF base-colour textures (``PBRMaterial.baseColorTexture`` with ``TextureVisuals.uv``):
  the texture, multiplied by ``baseColorFactor`` (glTF's rule);
- OBJ + MTL textures (``SimpleMaterial.image``, ``map_Kd``): the texture as it is (``Kd``
  is not multiplied in: exporters write ``Kd 0.8`` beside a texture meaning the texture);
- per-vertex colours (PLY scans, OBJ ``v x y z r g b``): averaged over each face's corners;
- per-face colours: as they are;
- a mesh with none of these (or a texture visual without an image): its material's
  main colour, else :data:`DEFAULT_RGBA` grey.

Texture coordinates follow OBJ / OpenGL (u left to right, v bottom to top), as trimesh
keeps them for every format (it flips glTF's v on load).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

DEFAULT_RGBA = np.array([0.7, 0.7, 0.7, 1.0])
#: the egocentric camera's near plane, m (both renderers)
NEAR_PLANE = 0.05
#: most distinct face colours a scene's palette texture holds (more are quantized to fewer bits)
MAX_PALETTE_COLORS = 4096


class Surface(NamedTuple):
    """One geometry of the scene in world coordinates.

    vertices (v, 3) float64, faces (f, 3) int64; ``rgba`` (4,) float 0..1 for a surface of
    one colour (a texture's multiplier when ``texture`` is set) or (f, 4) per face;
    ``uv`` (v, 2) float64 and ``texture`` (h, w, 3) uint8 (row 0 = the image's top) for a
    textured surface, else None.
    """

    vertices: np.ndarray
    faces: np.ndarray
    rgba: np.ndarray
    uv: np.ndarray | None = None
    texture: np.ndarray | None = None


def _image_rgb(image) -> np.ndarray | None:
    """A PIL image (or array) -> (h, w, 3) uint8 RGB, None when there is none."""
    if image is None:
        return None
    if hasattr(image, "convert"):
        a = np.asarray(image.convert("RGB"), np.uint8)
    else:
        a = np.asarray(image)
        if a.ndim == 2:
            a = np.repeat(a[:, :, None], 3, axis=2)
        a = a[:, :, :3].astype(np.uint8)
    if a.ndim != 3 or a.shape[0] == 0 or a.shape[1] == 0:
        return None
    return np.ascontiguousarray(a)


def _cached_rgb(image, images: dict) -> np.ndarray | None:
    if image is None:
        return None
    key = id(image)
    if key not in images:
        images[key] = (image, _image_rgb(image))  # the object kept alive: its id stays unique
    return images[key][1]


def _texture(vis, images: dict | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(uv (v, 2), image (h, w, 3) uint8, multiplier rgba (4,) 0..1) of a textured visual, or
    None.  ``images`` maps ``id`` of an image object already converted to its array, so
    that geometries sharing a texture (a scan's atlas) share one array."""
    images = {} if images is None else images
    uv = getattr(vis, "uv", None)
    mat = getattr(vis, "material", None)
    if uv is None or mat is None:
        return None
    if hasattr(mat, "baseColorTexture"):  # PBRMaterial (glTF)
        image = _cached_rgb(mat.baseColorTexture, images)
        factor = getattr(mat, "baseColorFactor", None)
        rgba = np.ones(4) if factor is None else np.asarray(factor, float).reshape(-1)[:4]
        if factor is not None and rgba.max() > 1.0:  # trimesh keeps it as uint8
            rgba = rgba / 255.0
        if len(rgba) == 3:
            rgba = np.append(rgba, 1.0)
    else:  # SimpleMaterial (OBJ + MTL map_Kd)
        image = _cached_rgb(getattr(mat, "image", None), images)
        rgba = np.ones(4)
    if image is None:
        return None
    uv = np.asarray(uv, float)
    if uv.ndim != 2 or uv.shape[1] != 2 or not np.all(np.isfinite(uv)):
        return None
    return uv, image, rgba


def face_colors(g) -> np.ndarray:
    """(f, 4) float 0..255 RGBA of each face of an untextured geometry: face colours as
    they are, vertex colours averaged over each face's three corners, a texture visual
    without an image its material's main colour."""
    n = len(g.faces)
    try:
        vis = g.visual
        if vis.kind == "texture":  # no usable image: the material's colour
            color = getattr(getattr(vis, "material", None), "main_color", None)
            if color is not None:
                c = np.asarray(color, float).reshape(-1)
                if len(c) in (3, 4):
                    return np.tile(np.append(c[:3], 255.0 if len(c) == 3 else c[3]), (n, 1))
            vis = vis.to_color()
        elif vis.kind is None and hasattr(vis, "to_color"):
            vis = vis.to_color()
        if vis.kind == "vertex":
            vc = np.asarray(vis.vertex_colors, float)
            return vc[np.asarray(g.faces)].mean(axis=1)
        if vis.kind == "face":
            return np.asarray(vis.face_colors, float)
    except Exception:  # noqa: BLE001 - any odd visual keeps the default grey
        pass
    return np.tile(DEFAULT_RGBA * 255.0, (n, 1))


def transform(v: np.ndarray, t: np.ndarray) -> np.ndarray:
    return v @ t[:3, :3].T + t[:3, 3]


def surfaces(scene) -> list[Surface]:
    """The :class:`Surface` of every triangle geometry of a (z-up) ``trimesh.Scene``, in the
    scene graph's order.  Surfaces whose materials share an image share its array."""
    out = []
    images: dict = {}
    for node in scene.graph.nodes_geometry:
        t, name = scene.graph[node]
        g = scene.geometry[name]
        if not hasattr(g, "faces") or len(g.faces) == 0:
            continue
        v = transform(np.asarray(g.vertices, float), t)
        f = np.asarray(g.faces, np.int64)
        tex = _texture(g.visual, images) if getattr(g.visual, "kind", None) == "texture" else None
        if tex is not None and len(tex[0]) == len(v):
            uv, image, rgba = tex
            out.append(Surface(v, f, rgba, uv, image))
            continue
        fc = face_colors(g) / 255.0
        rgba = fc[0] if np.all(fc == fc[0]) else fc
        out.append(Surface(v, f, rgba))
    return out


def _palette(colors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(f, 4) float 0..1 face colours -> (palette (n, 3) uint8, index (f,) of each face), at
    most :data:`MAX_PALETTE_COLORS` colours (channels quantized to fewer bits if needed).
    Both renderers draw a per-face coloured surface in these colours."""
    c8 = np.clip(np.round(colors[:, :3] * 255.0), 0, 255).astype(np.uint8)
    for bits in range(8, 0, -1):
        shift = 8 - bits
        q = (c8 >> shift << shift) + (np.uint8((1 << shift) // 2) if shift else np.uint8(0))
        # rows packed into one integer: np.unique sorts them in the same (r, g, b) order, fast
        key = (q[:, 0].astype(np.int64) << 16) | (q[:, 1].astype(np.int64) << 8) | q[:, 2].astype(np.int64)
        keys, index = np.unique(key, return_inverse=True)
        if len(keys) <= MAX_PALETTE_COLORS:
            palette = np.column_stack([keys >> 16, (keys >> 8) & 255, keys & 255]).astype(np.uint8)
            return palette, index.reshape(-1)
    raise AssertionError("unreachable: 1 bit per channel gives at most 8 colours")


__all__ = ["Surface", "surfaces", "face_colors", "transform", "DEFAULT_RGBA", "NEAR_PLANE", "MAX_PALETTE_COLORS"]
