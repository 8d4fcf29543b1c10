"""The up-axis trap: a z-up room exported to glTF without the +Y-up conversion.

Each test builds a small room (6 x 4 m floor, 1.2 m walls, z-up) with trimesh, writes it
as a correct y-up glTF (:func:`armp_nav.scenes.to_y_up`) and as a z-up one written as is,
and checks where the floor ends up after loading.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import trimesh

from armp_nav import scenes
from armp_nav.errors import SceneFileError

ROOM_BOUNDS = np.array([[-0.1, -0.1, -0.1], [6.1, 4.1, 1.2]])  # z-up: floor top at z = 0


def room() -> trimesh.Scene:
    s = trimesh.Scene()
    for name, lo, hi in [
        ("floor", (-0.1, -0.1, -0.1), (6.1, 4.1, 0.0)),
        ("west", (-0.1, -0.1, 0.0), (0.0, 4.1, 1.2)),
        ("east", (6.0, -0.1, 0.0), (6.1, 4.1, 1.2)),
        ("south", (0.0, -0.1, 0.0), (6.0, 0.0, 1.2)),
        ("north", (0.0, 4.0, 0.0), (6.0, 4.1, 1.2)),
    ]:
        s.add_geometry(trimesh.creation.box(bounds=[lo, hi]), geom_name=name, node_name=name)
    return s


@pytest.fixture()
def files(tmp_path):
    yup = tmp_path / "room_yup.glb"
    zup = tmp_path / "room_zup.glb"
    scenes.to_y_up(room()).export(str(yup), file_type="glb")
    room().export(str(zup), file_type="glb")  # the trap: z-up coordinates in a y-up format
    return yup, zup


def test_y_up_gltf_loads_z_up_without_a_warning(files):
    yup, _ = files
    with warnings.catch_warnings():
        warnings.simplefilter("error", scenes.UpAxisWarning)
        loaded = scenes.load(yup)
        auto = scenes.load(yup, up_axis="auto")
    np.testing.assert_allclose(loaded.bounds, ROOM_BOUNDS, atol=1e-6)
    np.testing.assert_allclose(auto.bounds, ROOM_BOUNDS, atol=1e-6)


def test_z_up_gltf_warns_naming_the_file_and_the_fix(files):
    _, zup = files
    with pytest.warns(scenes.UpAxisWarning, match="room_zup.glb") as rec:
        loaded = scenes.load(zup)
    msg = str(rec[0].message)
    assert "looks z-up" in msg and "up_axis='z'" in msg and "Y up" in msg
    # read as the format says: the room stands on its side (its 4.2 m depth is now vertical)
    lo, hi = loaded.bounds
    assert hi[2] - lo[2] == pytest.approx(4.2, abs=1e-6)


@pytest.mark.parametrize("up_axis", ["z", "auto"])
def test_z_up_gltf_with_up_axis_z_or_auto_is_upright(files, up_axis):
    _, zup = files
    with warnings.catch_warnings():
        warnings.simplefilter("error", scenes.UpAxisWarning)
        loaded = scenes.load(zup, up_axis=up_axis)
    np.testing.assert_allclose(loaded.bounds, ROOM_BOUNDS, atol=1e-6)


def test_explicit_y_is_taken_as_said(files):
    _, zup = files
    with warnings.catch_warnings():
        warnings.simplefilter("error", scenes.UpAxisWarning)
        loaded = scenes.load(zup, up_axis="y")  # the caller decided: no second-guessing
    assert np.ptp(loaded.bounds[:, 2]) == pytest.approx(4.2, abs=1e-6)


def test_y_up_obj_read_z_up_warns(tmp_path):
    p = tmp_path / "room_yup.obj"
    scenes.to_y_up(room()).export(str(p))
    with pytest.warns(scenes.UpAxisWarning, match=r"room_yup\.obj.*looks y-up.*up_axis='y'"):
        scenes.load(p)
    with warnings.catch_warnings():
        warnings.simplefilter("error", scenes.UpAxisWarning)
        np.testing.assert_allclose(scenes.load(p, up_axis="auto").bounds, ROOM_BOUNDS, atol=1e-5)


def test_guess_up_axis_only_names_a_clearly_flat_axis():
    assert scenes.guess_up_axis(room()) == "z"
    assert scenes.guess_up_axis(scenes.to_y_up(room())) == "y"
    assert scenes.guess_up_axis(trimesh.creation.box(extents=(1, 1, 1))) is None  # a cube
    assert scenes.guess_up_axis(trimesh.creation.box(extents=(10, 1.7, 1.3))) is None  # corridor: 1.3 vs 1.7
    assert scenes.guess_up_axis(trimesh.creation.box(extents=(0.2, 5, 5))) is None  # flat along x: neither


def test_shipped_scenes_do_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error", scenes.UpAxisWarning)
        for name in scenes.SHIPPED_SCENES:
            scenes.load(name)


def test_load_navmesh_passes_up_axis(files):
    _, zup = files
    with warnings.catch_warnings():
        warnings.simplefilter("error", scenes.UpAxisWarning)
        nm, info = scenes.load_navmesh(zup, up_axis="auto")
    assert info["name"] == "room_zup"
    assert nm.is_navigable(np.array([3.0, 2.0, 0.0]))
    assert abs(float(nm.snap_point(np.array([3.0, 2.0, 0.5]))[2])) < 0.05  # the floor at z = 0


def test_bad_up_axis_is_a_typed_error(files):
    yup, _ = files
    for arg in (yup, room()):
        with pytest.raises(SceneFileError, match="up_axis must be None, 'y', 'z' or 'auto', got 'x'"):
            scenes.load(arg, up_axis="x")
    with pytest.raises(SceneFileError, match="up_axis"):
        scenes.load_navmesh(yup, up_axis="Z")
