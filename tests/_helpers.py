"""Small helpers several test files share (importable as ``_helpers``; see conftest.py)."""

from __future__ import annotations

import contextlib
import signal

import pytest
import trimesh

from armp_nav import scenes


@contextlib.contextmanager
def no_hang(seconds: float):
    """TimeoutError if the block runs longer than ``seconds`` (SIGALRM): a hang guard, not a speed test."""

    def fire(signum, frame):
        raise TimeoutError(f"no answer within {seconds} s")

    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def export_scene(tmp_path_factory, scene: trimesh.Scene, filename: str) -> str:
    """Writes a Z-up test scene as the Y-up glb ``filename`` in a fresh temporary folder; returns its path."""
    path = tmp_path_factory.mktemp(filename.split(".")[0]) / filename
    scenes.to_y_up(scene).export(str(path), file_type="glb")
    return str(path)


def scene_file_fixture(name: str, build, filename: str):
    """A module-scoped fixture ``name``: the path of ``build()`` exported by :func:`export_scene`."""

    @pytest.fixture(scope="module", name=name)
    def scene_file(tmp_path_factory) -> str:
        return export_scene(tmp_path_factory, build(), filename)

    return scene_file

