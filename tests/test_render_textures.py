"""Textured, vertex-coloured and flat surfaces in the egocentric RGB, both renderers.

A 2 x 2 m quad at x = 2 faces a camera at (0, 0, 1) looking along +x; it fills the
middle half of a 64 x 64 frame (pixels 16..48 each way).  Its texture is a 2 x 2 checker
of four colours, so each quarter of the quad shows one colour.  The expected pixel is
pybullet TinyRenderer's shading of that colour on a face whose normal is -x, written out
here from bullet3's ``examples/TinyRenderer``: intensity ``0.6 + min(0.35 max(0, n.L) +
0.05 max(0, r_z)^2, 0.4)`` with the light ``L = normalize(-50, 30, 100)`` and ``r`` the
light reflected about ``n``; each channel ``floor(floor(texel * intensity) * factor)``.
Tolerance: 3 levels of 255 on every pixel of a 6 x 6 block at each quarter's centre
(rounding of float32 arithmetic), and no pixel of the block may show another quarter.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from PIL import Image

from armp_nav import scenes
from armp_nav.sim.render import SceneRenderer
from navmesh.meshio import Y_UP_TO_Z_UP

#: the checker, rows top to bottom as seen: red | green over blue | yellow
CHECKER = np.array([[[220, 40, 40], [40, 200, 60]], [[40, 60, 220], [230, 210, 40]]], np.uint8)
RENDERERS = ("tiny", "raster")
EYE, FORWARD, UP = (0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)
CENTRES = {(0, 0): (24, 24), (0, 1): (24, 40), (1, 0): (40, 24), (1, 1): (40, 40)}  # checker cell -> (row, col)


def intensity(normal) -> float:
    n = np.asarray(normal, float)
    light = np.array([-50.0, 30.0, 100.0]) / math.sqrt(50.0 ** 2 + 30.0 ** 2 + 100.0 ** 2)
    nl = float(n @ light)
    r = n * 2 * nl - light
    r /= np.linalg.norm(r)
    return 0.6 + min(0.35 * max(0.0, nl) + 0.05 * max(0.0, r[2]) ** 2, 0.4)


def expected(texel, factor=(1.0, 1.0, 1.0)) -> np.ndarray:
    i = intensity((-1.0, 0.0, 0.0))
    return np.floor(np.floor(np.asarray(texel, float) * i) * np.asarray(factor, float))


def quad_geometry():
    """Vertices of the quad (y from +1 on the left to -1 on the right as seen, z 0..2),
    two triangles facing -x, uv (0, 0) at the bottom left."""
    v = np.array([[2, 1, 0], [2, -1, 0], [2, -1, 2], [2, 1, 2]], float)
    f = np.array([[0, 1, 2], [0, 2, 3]])
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    return v, f, uv


def checker_image(n: int = 64) -> Image.Image:
    return Image.fromarray(np.repeat(np.repeat(CHECKER, n // 2, axis=0), n // 2, axis=1))


def render(scene, renderer: str) -> np.ndarray:
    r = SceneRenderer(scene, 64, 64, hfov=90.0, max_depth=10.0, renderer=renderer)
    try:
        rgb, depth = r.view(EYE, FORWARD, UP)
    finally:
        r.close()
    # the quad's plane is 2 m ahead: its z-depth is 2 at every pixel on it
    np.testing.assert_allclose(depth[20:44, 20:44, 0], 2.0, atol=1e-3)
    return rgb


def assert_quarters(rgb: np.ndarray, colours: dict) -> None:
    for cell, (row, col) in CENTRES.items():
        block = rgb[row - 3:row + 3, col - 3:col + 3].reshape(-1, 3).astype(float)
        want = colours[cell]
        assert np.abs(block - want).max() <= 3, (cell, block[:3], want)


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("ARMP_NAV_CACHE", str(tmp_path / "cache"))


@pytest.mark.parametrize("renderer", RENDERERS)
def test_gltf_base_colour_texture_with_factor(tmp_path, renderer):
    v, f, uv = quad_geometry()
    factor = np.array([255, 128, 255, 255], np.uint8)  # the green channel halved (glTF: factor x texture)
    mat = trimesh.visual.material.PBRMaterial(baseColorTexture=checker_image(), baseColorFactor=factor)
    mesh = trimesh.Trimesh(v, f, process=False, visual=trimesh.visual.TextureVisuals(uv=uv, material=mat))
    mesh.apply_transform(np.linalg.inv(Y_UP_TO_Z_UP))  # glTF is y-up; scenes.load converts back
    mesh.export(tmp_path / "quad.glb")
    scene = scenes.load(tmp_path / "quad.glb")
    rgb = render(scene, renderer)
    assert_quarters(rgb, {c: expected(CHECKER[c], factor[:3] / 255.0) for c in CENTRES})


@pytest.mark.parametrize("renderer", RENDERERS)
def test_obj_mtl_texture(tmp_path, renderer):
    v, f, uv = quad_geometry()
    mesh = trimesh.Trimesh(v, f, process=False, visual=trimesh.visual.TextureVisuals(uv=uv, image=checker_image()))
    mesh.export(tmp_path / "quad.obj")
    assert "map_Kd" in next(tmp_path.glob("*.mtl")).read_text()
    rgb = render(scenes.load(tmp_path / "quad.obj"), renderer)
    assert_quarters(rgb, {c: expected(CHECKER[c]) for c in CENTRES})


@pytest.mark.parametrize("renderer", RENDERERS)
def test_ply_vertex_colours(tmp_path, renderer):
    """Four sub-quads, each with its own four vertices in one checker colour (a scan's
    per-vertex colours; each face averages its corners' colours)."""
    verts, faces, colours = [], [], []
    for (r, c) in CENTRES:
        y0, y1 = 1.0 - c, 0.0 - c  # column 0: y 1 .. 0 (left), column 1: y 0 .. -1
        z0, z1 = 1.0 - r, 2.0 - r  # row 0: z 1 .. 2 (top)
        o = len(verts)
        verts += [[2, y0, z0], [2, y1, z0], [2, y1, z1], [2, y0, z1]]
        faces += [[o, o + 1, o + 2], [o, o + 2, o + 3]]
        colours += [list(CHECKER[r, c]) + [255]] * 4
    mesh = trimesh.Trimesh(np.array(verts, float), np.array(faces), vertex_colors=np.array(colours, np.uint8),
                           process=False)
    mesh.export(tmp_path / "scan.ply")
    scene = scenes.load(tmp_path / "scan.ply")
    assert {g.visual.kind for g in scene.geometry.values()} == {"vertex"}
    rgb = render(scene, renderer)
    assert_quarters(rgb, {c: expected(CHECKER[c]) for c in CENTRES})


@pytest.mark.parametrize("renderer", RENDERERS)
def test_flat_colour_fallback(tmp_path, renderer):
    """A mesh file without colours or texture is drawn in the default grey (0.7); a
    texture visual whose material has no image in its material's colour."""
    v, f, uv = quad_geometry()
    (tmp_path / "plain.obj").write_text("".join(f"v {x} {y} {z}\n" for x, y, z in v)
                                        + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f))
    rgb = render(scenes.load(tmp_path / "plain.obj"), renderer)
    grey = np.floor(np.floor(255 * intensity((-1, 0, 0))) * 0.7)
    assert_quarters(rgb, {c: np.full(3, grey) for c in CENTRES})

    mat = trimesh.visual.material.PBRMaterial(baseColorFactor=[30, 160, 90, 255])  # no texture image
    mesh = trimesh.Trimesh(v, f, process=False, visual=trimesh.visual.TextureVisuals(uv=uv, material=mat))
    s = trimesh.Scene()
    s.add_geometry(mesh, geom_name="q", node_name="q")
    rgb = render(s, renderer)
    want = np.floor(np.floor(255 * intensity((-1, 0, 0))) * np.array([30, 160, 90]) / 255.0)
    assert_quarters(rgb, {c: want for c in CENTRES})


def test_surfaces_sharing_a_texture_share_one_copy(tmp_path):
    """Two quads with one material (a scan's texture atlas): one texture array in the
    rasteriser, one PNG for pybullet, and both quads drawn with it."""
    from armp_nav.sim.raster import RasterScene
    from armp_nav.sim.render import scene_obj_files

    v, f, uv = quad_geometry()
    mat = trimesh.visual.material.PBRMaterial(baseColorTexture=checker_image())
    s = trimesh.Scene()
    for k, dy in enumerate((0.0, 3.0)):
        m = trimesh.Trimesh(v + [0.0, dy, 0.0], f, process=False, visual=trimesh.visual.TextureVisuals(uv=uv, material=mat))
        s.add_geometry(m, geom_name=f"q{k}", node_name=f"q{k}")
    assert len(RasterScene(s).tex_w) == 1
    parts = [p for p in scene_obj_files(s) if p.texture is not None]
    assert len(parts) == 2 and parts[0].texture == parts[1].texture
    for renderer in RENDERERS:
        assert_quarters(render(s, renderer), {c: expected(CHECKER[c]) for c in CENTRES})
