"""A signal stops any ``armp-nav`` command with 128 + signum and leaves no half-written file.

The signal is sent by the process to itself from inside the navmesh file write of
``armp-nav scenes build`` (deterministic: no timing race), the worst moment for a
partial file. What must hold: exit code 143 (SIGTERM) / 130 (SIGINT), no temporary or
truncated file left in the output folder, and the same command run again writing files
equal to those of a build that was never interrupted.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import numpy as np
import pytest

import navmesh
from armp_nav.cli import main
from navmesh import fileio

SCENE = "obstacle_corridor"


def _build(out: Path) -> int:
    return main(["scenes", "build", "--names", SCENE, "--out", str(out), "--quiet"])


def _navmesh_arrays(path: Path) -> dict[str, np.ndarray]:
    nm = navmesh.NavMesh.load(path)
    return {k: np.asarray(v) for k, v in nm.kernel_view.spans._asdict().items()} | {
        "island": np.asarray(nm._island)}


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("uninterrupted")
    assert _build(out) == 0
    return out


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_during_a_file_write_stops_the_build_without_a_partial_file(
        signum, reference, tmp_path, monkeypatch, capsys):
    real = fileio._write_npz
    sent = []

    def write_then_signal(path, arrays, compress):
        real(path, {k: arrays[k] for k in list(arrays)[: len(arrays) // 2]}, compress)  # half the archive written ...
        sent.append(signum)
        os.kill(os.getpid(), signum)  # ... and the signal arrives (its handler raises here)
        real(path, arrays, compress)

    monkeypatch.setattr(fileio, "_write_npz", write_then_signal)
    rc = _build(tmp_path)
    monkeypatch.undo()
    assert sent == [signum]
    assert rc == 128 + signum
    assert signal.Signals(signum).name in capsys.readouterr().err
    left = sorted(p.name for p in tmp_path.iterdir())
    assert not [n for n in left if ".tmp" in n], left  # no temporary file stays behind
    assert f"{SCENE}.navmesh" not in left  # and no truncated navmesh under the real name

    assert _build(tmp_path) == 0  # the same command again
    for name in (f"{SCENE}.glb", f"{SCENE}.json"):
        assert (tmp_path / name).read_bytes() == (reference / name).read_bytes(), name
    got, want = _navmesh_arrays(tmp_path / f"{SCENE}.navmesh"), _navmesh_arrays(reference / f"{SCENE}.navmesh")
    assert got.keys() == want.keys()
    for k in want:
        np.testing.assert_array_equal(got[k], want[k], err_msg=k)
    assert signal.getsignal(signum) in (signal.default_int_handler, signal.SIG_DFL)  # handlers restored


def test_a_signal_stops_a_process_pool_at_once_not_after_its_calls():
    """``pool_map`` (build-library's and benchmark nav's pools): a SIGTERM while workers run
    60 s calls ends the map within seconds, with the workers gone, not after the calls."""
    import threading
    import time

    from _pool_calls import sleep_and_return

    from armp_nav.interrupts import Interrupted, pool_map, stop_on_signals

    assert list(pool_map(sleep_and_return, [(0.0, 1), (0.0, 2)], 2)) in ([(0, 1), (1, 2)], [(1, 2), (0, 1)])
    timer = threading.Timer(5.0, os.kill, (os.getpid(), signal.SIGTERM))
    t0 = time.monotonic()
    with pytest.raises(Interrupted, match="SIGTERM"):
        with stop_on_signals():
            timer.start()
            for _ in pool_map(sleep_and_return, [(60.0, i) for i in range(4)], 2):
                pass
    assert time.monotonic() - t0 < 30.0
    import multiprocessing as mp

    assert not mp.active_children()
