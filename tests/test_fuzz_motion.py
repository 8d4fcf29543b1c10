"""Fuzzing the motion boundary (hypothesis): model / checkpoint loaders fed truncated,
bit-flipped, foreign, NaN-filled and pickle-payload files, commands and planner resets
fed arbitrary values (huge, NaN, inf, complex, bool, strings). Each call must give a
typed error of the documented family or a valid answer, within a hang bound, and no
file may run code. Acceptance is checked against an independent statement of the
documented ranges, not against the code's own answers.

The default run takes a few examples of each; ``pytest -m slow`` runs many more."""

from __future__ import annotations

import builtins
import itertools
import json
import math
import pickle
import zipfile

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from _helpers import no_hang

import armp_nav
from armp_nav.errors import InvalidCommandError, InvalidStartError, ModelFileError
from armp_nav.motion.features import GATING_INDEX, INPUT, OUTPUT
from armp_nav.motion.model import MANN, ModelConfig, load_model, save_model
from armp_nav.motion.planner import ARMP
from armp_nav.motion.train import _load_checkpoint

FAST = settings(max_examples=25, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
SLOW = settings(max_examples=400, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
HANG_S = 60.0  # far above any answer's time: only a hang reaches it
MAX_SPEED, MAX_YAW_RATE, MAX_ANGLE = 2.0, math.pi, 1e6  # the documented command ranges (commands.py)


class Payload:
    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (builtins.open, (self.marker, "w"))


# ---------------------------------------------------------------------- values
def _real(v) -> bool:
    """The documented notion of a real number: int / float / numpy int or float scalar, not bool."""
    return (isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))) or (
        isinstance(v, np.ndarray) and v.ndim == 0 and v.dtype.kind in "iuf")


def _within(v, lo, hi) -> bool:
    if not _real(v):
        return False
    try:
        f = float(v)
    except OverflowError:  # an int beyond float range
        return False
    return math.isfinite(f) and lo <= f <= hi


scalars = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-3.5, max_value=3.5),  # near the range edges
    st.sampled_from([0.0, 2.0, -2.0, math.pi, -math.pi, 2.0000001, 1e10, 1e150, -1e308, 5e-324]),
    st.integers(min_value=-10, max_value=10), st.integers(), st.booleans(),
    st.complex_numbers(max_magnitude=3), st.text(max_size=4), st.none(),
    st.builds(np.float32, st.floats(-3, 3, width=32)), st.builds(np.int64, st.integers(-3, 3)),
    st.just(np.bool_(True)), st.builds(np.array, st.floats(-3, 3)), st.just([0.3]),
)


@pytest.fixture(scope="module")
def shipped():
    return ARMP.load()


def _command_or_refusal(cls, args: tuple, ok: bool):
    """``cls(*args)``, or None when it raised InvalidCommandError; either must agree with
    ``ok`` (whether ``args`` lie in the documented ranges)."""
    try:
        cmd = cls(*args)
    except InvalidCommandError as exc:
        assert not ok, f"refused a documented-valid command {args!r}: {exc}"
        return None
    assert ok, f"accepted {args!r}"
    return cmd


def _steps_stay_finite(planner, cmd, steps: int) -> None:
    planner.reset(position=(0.0, 0.0, 0.0), yaw=0.0)
    with no_hang(HANG_S):
        for _ in range(steps):
            f = planner.step(cmd)
    assert np.isfinite(f.base_pos).all() and np.isfinite(f.joint_angles).all()


def _check_velocity(vx, vy, wz, planner):
    ok = (_within(vx, -MAX_SPEED, MAX_SPEED) and _within(vy, -MAX_SPEED, MAX_SPEED)
          and _within(wz, -MAX_YAW_RATE, MAX_YAW_RATE) and math.hypot(float(vx), float(vy)) <= MAX_SPEED)
    cmd = _command_or_refusal(armp_nav.VelocityCommand, (vx, vy, wz), ok)
    if cmd is None:
        return
    assert all(type(getattr(cmd, n)) is float for n in ("vx", "vy", "yaw_rate"))
    _steps_stay_finite(planner, cmd, 3)


def _check_heading(h, speed, rate, planner):
    ok = (_within(h, -MAX_ANGLE, MAX_ANGLE) and _within(speed, 0.0, MAX_SPEED)
          and _within(rate, 0.0, MAX_YAW_RATE) and float(rate) > 0)
    cmd = _command_or_refusal(armp_nav.HeadingCommand, (h, speed, rate), ok)
    if cmd is not None:
        _steps_stay_finite(planner, cmd, 1)


@FAST
@given(scalars, scalars, scalars)
def test_velocity_commands(shipped, vx, vy, wz):
    _check_velocity(vx, vy, wz, shipped)


@FAST
@given(scalars, scalars, scalars)
def test_heading_commands(shipped, h, speed, rate):
    _check_heading(h, speed, rate, shipped)


@pytest.mark.slow
@SLOW
@given(scalars, scalars, scalars, scalars, scalars, scalars)
def test_commands_many(shipped, a, b, c, d, e, f):
    _check_velocity(a, b, c, shipped)
    _check_heading(d, e, f, shipped)


def test_the_issue_commands_are_refused_before_any_work():
    for args in ((1e10, 0, 0), (1e150, 0, 0), (True, 0, 0), (0, 0, 1 + 0j), (np.nan, 0, 0), ("0.3", 0, 0),
                 (1.5, 1.5, 0), (0, 0, 3.2)):
        with pytest.raises(InvalidCommandError, match="VelocityCommand"):
            armp_nav.VelocityCommand(*args)
    assert armp_nav.VelocityCommand(2.0, 0.0, math.pi).vx == 2.0  # the range's edge is inside it


positions = st.one_of(
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=4),
    st.lists(st.floats(-50, 50), min_size=3, max_size=3),
    st.lists(st.sampled_from([0.0, 1e6, -1e6, 1.000001e6, 1e9, 1e300]), min_size=3, max_size=3),
    st.lists(st.complex_numbers(max_magnitude=5), min_size=3, max_size=3),
    st.lists(st.booleans(), min_size=3, max_size=3).map(np.array),
    st.text(max_size=3), st.none(), st.integers(),
)
yaws = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.booleans(), st.complex_numbers(max_magnitude=3),
                 st.text(max_size=2), st.sampled_from([0.0, 1e6, 1e7, -1e300]))
navmeshes = st.one_of(st.none(), st.text(max_size=3), st.integers(), st.just(object()), st.just({}))


def _reset_ok(position, yaw, nm) -> bool:
    try:
        p = np.asarray(position)
        y = np.asarray(yaw)
    except (TypeError, ValueError):
        return False
    if p.dtype.kind not in "iuf" or y.dtype.kind not in "iuf" or p.shape != (3,) or y.shape != ():
        return False
    return bool(np.isfinite(p).all() and np.abs(p).max() <= 1e6 and np.isfinite(y) and abs(float(y)) <= 1e6
                and nm is None)


@FAST
@given(positions, yaws, navmeshes)
def test_planner_resets(shipped, position, yaw, nm):
    ok = _reset_ok(position, yaw, nm)
    try:
        with no_hang(HANG_S):
            f = shipped.reset(position=position, yaw=yaw, navmesh=nm)
    except InvalidStartError as exc:
        assert not ok, f"refused a valid start {position!r} {yaw!r}: {exc}"
        return
    assert ok, f"accepted position={position!r} yaw={yaw!r} navmesh={nm!r}"
    assert np.isfinite(f.base_pos).all()


# ---------------------------------------------------------------------- files
@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A valid tiny model file, a valid checkpoint, and a scratch folder."""
    from armp_nav.motion.train import TrainConfig, train
    from test_motion_data import synthetic_library

    d = tmp_path_factory.mktemp("fuzz")
    torch.manual_seed(0)
    cfg = ModelConfig(n_in=INPUT.size, n_out=OUTPUT.size, n_gating_in=len(GATING_INDEX), hidden=(4,),
                      gating_hidden=(4,))
    model = MANN(cfg, GATING_INDEX).eval()
    save_model(str(d / "m.safetensors"), model, {"note": "fuzz"})
    lib = synthetic_library(d / "syn.npz", [dict(vx=0.3, vy=0.0, wz=0.0, seconds=2.0)])
    import armp_nav.motion.train as tr

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(tr, "plot_losses", lambda *a, **k: None)  # the loss figure is not under test here
        train(lib, str(d / "t.safetensors"), TrainConfig(epochs=1, hidden=(4,)), progress=False)
    return Files({"model": (d / "m.safetensors").read_bytes(), "ckpt": (d / "t.safetensors.ckpt").read_bytes(),
                  "dir": d, "n": itertools.count()})


class Files(dict):
    def __repr__(self) -> str:  # hypothesis prints the arguments of a failing example: keep it short
        return "<fuzz files>"


LOADERS = {"load_model": load_model, "ARMP.load": ARMP.load, "checkpoint": _load_checkpoint}


def _try_all(files, blob: bytes, marker=None):
    """Every loader on ``blob``: a ModelFileError naming the file, or a valid model."""
    path = files["dir"] / f"f{next(files['n'])}.bin"
    path.write_bytes(blob)
    for name, load in LOADERS.items():
        try:
            with no_hang(HANG_S):
                out = load(str(path))
        except ModelFileError as exc:
            assert path.name in str(exc), (name, str(exc))
        else:
            net = out.model if name == "ARMP.load" else out["model"] if name == "checkpoint" else out[0]
            state = net if isinstance(net, dict) else net.state_dict()
            assert all(torch.isfinite(v).all() for v in state.values() if v.is_floating_point()), name
        if marker is not None:
            assert not marker.exists(), name


mutations = st.one_of(
    st.tuples(st.just("truncate"), st.floats(0, 1, exclude_max=True)),
    st.tuples(st.just("flip"), st.lists(st.tuples(st.floats(0, 1, exclude_max=True), st.integers(0, 7)),
                                        min_size=1, max_size=8)),
    st.tuples(st.just("header_flip"), st.lists(st.tuples(st.integers(0, 400), st.integers(0, 7)), min_size=1,
                                               max_size=4)),
)


def _mutate(blob: bytes, m) -> bytes:
    kind, arg = m
    b = bytearray(blob)
    if kind == "truncate":
        return bytes(b[:int(arg * len(b))])
    for pos, bit in arg:
        i = int(pos * len(b)) if kind == "flip" else min(pos, len(b) - 1)
        b[i] ^= 1 << bit
    return bytes(b)


@FAST
@given(st.sampled_from(["model", "ckpt"]), mutations)
def test_corrupt_model_files(files, which, m):
    _try_all(files, _mutate(files[which], m))


@FAST
@given(st.one_of(st.binary(max_size=200), st.just(b""), st.just(b"\x00" * 8 + b"{}"),
                 st.builds(lambda v: json.dumps(v).encode(), st.dictionaries(st.text(max_size=4), st.integers()))))
def test_foreign_files(files, blob):
    _try_all(files, blob)


@FAST
@given(st.sampled_from(["model", "ckpt"]), st.data())
def test_nan_filled_tensors_are_refused(files, which, data):
    from armp_nav.motion import safefile

    path = files["dir"] / f"src{next(files['n'])}.bin"
    path.write_bytes(files[which])
    fmt, tensors, meta = safefile.read(str(path), "model", (_fmt(files, which),))
    floats = sorted(k for k, v in tensors.items() if v.is_floating_point() and v.numel() and v.dim())
    key = data.draw(st.sampled_from(floats))
    t = tensors[key].clone().reshape(-1)
    idx = data.draw(st.lists(st.integers(0, t.numel() - 1), min_size=1, max_size=5))
    t[idx] = data.draw(st.sampled_from([float("nan"), float("inf"), -float("inf")]))
    tensors[key] = t.reshape(tensors[key].shape)
    safefile.write(str(path), fmt, tensors, meta)
    for name, load in LOADERS.items():
        with pytest.raises(ModelFileError):
            load(str(path))


def _fmt(files, which):
    from armp_nav.motion.model import MODEL_FORMAT
    from armp_nav.motion.train import CHECKPOINT_FORMAT

    return MODEL_FORMAT if which == "model" else CHECKPOINT_FORMAT


@FAST
@given(st.integers(0, 5), st.sampled_from(["raw", "torch", "zip_member", "in_dict"]))
def test_pickle_payloads_never_run(files, protocol, how):
    marker = files["dir"] / f"PWNED{next(files['n'])}"
    p = Payload(marker)
    if how == "raw":
        blob = pickle.dumps(p, protocol=protocol)
    elif how == "in_dict":
        blob = pickle.dumps({"format": "armp-model-v1", "manifest": {"x": p}}, protocol=protocol)
    else:
        import io

        buf = io.BytesIO()
        if how == "torch":
            torch.save({"format": "armp-model-v1", "config": p}, buf)
        else:
            with zipfile.ZipFile(buf, "w") as z:
                z.writestr("archive/data.pkl", pickle.dumps(p, protocol=max(protocol, 2)))
        blob = buf.getvalue()
    _try_all(files, blob, marker)


@pytest.mark.slow
@SLOW
@given(st.sampled_from(["model", "ckpt"]), mutations)
def test_corrupt_model_files_many(files, which, m):
    _try_all(files, _mutate(files[which], m))
