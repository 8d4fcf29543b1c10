"""SIGINT / SIGTERM during a library build: the build stops (IPOPT included), caches only
genuine solver outcomes, exits 130 / 143, and a resumed build equals an uninterrupted one."""

from __future__ import annotations

import argparse
import glob
import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from armp_nav import interrupts
from armp_nav.interrupts import Interrupted, stop_on_signals
from armp_nav.trajopt import srbd
from armp_nav.trajopt.library import (
    TASK_KINDS, LibraryConfig, build_library, initial_state, load_library, plan_trajectories, window_schedule,
    window_target,
)

TCFG = srbd.TrajOptConfig()
# one locomotion trajectory of two 2 s windows (and its mirror image): a few seconds to build
SMALL = LibraryConfig(minutes=4.0 / 60.0, seed=3, traj_s=(4.0, 4.0),
                      task_weights=tuple(1.0 if k == "locomotion" else 0.0 for k in TASK_KINDS))
GENUINE = ("Solve_Succeeded", "Solved_To_Acceptable_Level", "Infeasible_Problem_Detected", "Maximum_Iterations_Exceeded",
           "Restoration_Failed", "Maximum_WallTime_Exceeded", "Search_Direction_Becomes_Too_Small",
           "Error_In_Step_Computation", "Invalid_Number_Detected", "Diverging_Iterates")


def _signal_during_solve(monkeypatch, signum: int, nth: int = 1, delay: float = 0.05) -> dict:
    """From the ``nth`` IPOPT solve on (counted from 1), send ``signum`` to this process
    ``delay`` seconds into the solve. Returns a dict that records the solvers' statuses."""
    real = srbd.get_solver
    seen = {"calls": 0, "status": []}

    class Solver:
        def __init__(self, inner):
            self.inner = inner

        def __call__(self, **kw):
            seen["calls"] += 1
            done = threading.Event()
            if seen["calls"] == nth:  # only while the solve still runs: a late signal would hit pytest
                threading.Timer(delay, lambda: done.is_set() or os.kill(os.getpid(), signum)).start()
            try:
                return self.inner(**kw)
            finally:
                done.set()
                seen["status"].append(self.inner.stats()["return_status"])

        def stats(self):
            return self.inner.stats()

    def get_solver(*a, **kw):
        solver, *rest = real(*a, **kw)
        return (Solver(solver), *rest)

    monkeypatch.setattr(srbd, "get_solver", get_solver)
    return seen


def _cache_entries(out: str) -> list[str]:
    """The window cache's entries (not a ``.tmp.npz`` being written)."""
    return sorted(f for f in glob.glob(out + ".cache/*.npz") if not f.endswith(".tmp.npz"))


def _cache_statuses(out: str) -> list[str]:
    statuses = []
    for f in _cache_entries(out):
        with np.load(f) as z:
            statuses.append(str(z["status"]))
    return statuses


def _same_library(a: str, b: str) -> None:
    la, lb = load_library(a), load_library(b)
    assert sorted(la.arrays) == sorted(lb.arrays)
    for k in la.arrays:
        if k in ("meta_json", "build_json"):  # timings
            continue
        np.testing.assert_array_equal(la.arrays[k], lb.arrays[k], err_msg=k)
        assert la.arrays[k].dtype == lb.arrays[k].dtype, k

    def strip(meta):
        return [{k: v for k, v in m.items() if k != "stats"} for m in meta]

    assert strip(la.meta) == strip(lb.meta)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("ref") / "ref.npz")
    build_library(out, SMALL, TCFG, progress=False)
    return out


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_stops_ipopt_and_raises(monkeypatch, signum):
    """IPOPT sees the signal, stops and reports a failure (the bug: it was recorded as one);
    solve_window raises Interrupted instead, and the previous handlers are back."""
    spec = plan_trajectories(SMALL)[0]
    start = initial_state(spec.terrain)
    contacts, _ = window_schedule(spec.windows[0], 0.0, TCFG.dt)
    target = window_target(start, spec.windows[0], spec, 0)
    before = signal.getsignal(signum)
    seen = _signal_during_solve(monkeypatch, signum)
    with pytest.raises(Interrupted) as info:
        srbd.solve_window(contacts, start, target, spec.terrain, TCFG)
    assert info.value.signum == signum and info.value.exit_code == 128 + signum
    assert seen["status"] == ["NonIpopt_Exception_Thrown"]  # IPOPT was stopped mid-solve and swallowed it
    assert signal.getsignal(signum) is before and not interrupts.interrupted()


def test_interrupted_build_caches_nothing_false_and_resumes_bit_for_bit(monkeypatch, tmp_path, reference):
    out = str(tmp_path / "lib.npz")
    seen = _signal_during_solve(monkeypatch, signal.SIGINT, nth=2)  # during the second window
    with pytest.raises(Interrupted):
        build_library(out, SMALL, TCFG, progress=False)
    assert seen["status"][-1] == "NonIpopt_Exception_Thrown" and not os.path.exists(out)
    assert _cache_statuses(out) == seen["status"][:-1]  # the solves before it, not the interrupted one
    assert all(s in GENUINE for s in _cache_statuses(out))
    monkeypatch.undo()
    summary = build_library(out, SMALL, TCFG, progress=False)
    assert summary["cached"] == len(seen["status"]) - 1
    _same_library(out, reference)


def test_cli_exit_code_after_sigterm(monkeypatch, tmp_path, capsys):
    from armp_nav.cli import library as cmd

    parser = argparse.ArgumentParser()
    cmd.register(parser.add_subparsers(dest="command"))
    out = str(tmp_path / "cli.npz")
    _signal_during_solve(monkeypatch, signal.SIGTERM)
    # seed 3: one window with the schedule of SMALL's (its solver is built once per process)
    args = parser.parse_args(["build-library", "--out", out, "--minutes", "0.034", "--seed", "3", "--no-progress"])
    assert args.func(args) == 143
    err = capsys.readouterr().err
    assert "interrupted by SIGTERM" in err and "resumes" in err
    assert not os.path.exists(out) and not os.path.exists(out + ".manifest.json")


def test_stop_on_signals_raises_a_swallowed_signal_on_exit():
    """The context remembers a signal whose exception native code swallowed."""
    with pytest.raises(Interrupted, match="SIGINT"):
        with stop_on_signals():
            try:
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(1.0)  # the handler runs here
            except Interrupted:
                pass  # what casadi does
    assert not interrupts.interrupted()


def test_interrupted_pickles_with_its_signal():
    import pickle

    back = pickle.loads(pickle.dumps(Interrupted(signal.SIGTERM)))
    assert isinstance(back, KeyboardInterrupt) and back.signum == signal.SIGTERM and back.exit_code == 143


def test_stop_on_signals_keeps_an_ignored_signal_ignored():
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with stop_on_signals():
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            assert signal.getsignal(signal.SIGTERM) is interrupts._handler
    finally:
        signal.signal(signal.SIGINT, old)


def test_out_under_a_regular_file_is_a_typed_error(tmp_path):
    from armp_nav.errors import LibraryFileError

    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(LibraryFileError, match="is a file, not a folder"):
        build_library(str(f / "sub" / "lib.npz"), SMALL, TCFG, progress=False)
    with pytest.raises(LibraryFileError, match="not a folder"):
        build_library(str(tmp_path), SMALL, TCFG, progress=False)


# ------------------------------------------------------------------ a real process, real signals

def _cli(out: str, *extra: str) -> list[str]:
    # seed 8: one trajectory of three trot windows
    return [sys.executable, "-m", "armp_nav.cli", "build-library", "--out", out, "--minutes", "0.1",
            "--seed", "8", "--no-progress", *extra]


def _env() -> dict:
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    return dict(os.environ, PYTHONPATH=root + os.pathsep + os.environ.get("PYTHONPATH", ""))


@pytest.mark.slow
@pytest.mark.parametrize("signum,workers", [(signal.SIGINT, 1), (signal.SIGTERM, 1), (signal.SIGINT, 2)])
def test_cli_build_killed_by_a_signal_exits_and_resumes_bit_for_bit(tmp_path, signum, workers):
    ref = str(tmp_path / "ref.npz")
    subprocess.run(_cli(ref), check=True, env=_env(), capture_output=True, timeout=900)
    out = str(tmp_path / "lib.npz")
    p = subprocess.Popen(_cli(out, "--workers", str(workers)), env=_env(), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        while not _cache_entries(out):  # mid-build: the first window is solved
            assert p.poll() is None, p.communicate()
            time.sleep(0.05)
        p.send_signal(signum)
        _, err = p.communicate(timeout=60)  # promptly, not after the remaining solves
    finally:
        p.kill()
    assert p.returncode == 128 + signum, err
    assert not os.path.exists(out)
    assert all(s in GENUINE for s in _cache_statuses(out))
    done = subprocess.run(_cli(out), env=_env(), capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout.splitlines()[0])["cached"] >= 1
    _same_library(out, ref)
