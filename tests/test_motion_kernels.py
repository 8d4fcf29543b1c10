"""The compiled planner step and network against the numpy implementation they replace."""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

import numpy as np
import pytest
import torch

from armp_nav.motion import planner as P
from armp_nav.motion._kernels import NumbaMANN
from oracles.mann import NumpyMANN

DATA = Path(__file__).parent / "data"


def _golden_module():
    spec = importlib.util.spec_from_file_location("make_planner_golden", DATA / "make_planner_golden.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_compiled_step_reproduces_the_numpy_step(monkeypatch):
    """Same network (numpy float32), so any difference is the compiled step's: the four
    scenarios (stairs with re-steps and reach events, a mixed batch near walls, a jump)
    must replay the numpy implementation's frames, 1800 frames of stairs included."""
    init = P.ARMP.__init__

    def numpy_net(self, *a, **k):
        init(self, *a, **k)
        # batches too; the toe clearance (after this recording) off, the v1 model has no jump
        self.config = dataclasses.replace(self.config, compiled_max_batch=64, toe_clearance=False)
        net = NumpyMANN(self.model)
        self._np_net = lambda X: net(X).astype(np.float64)

    monkeypatch.setattr(P.ARMP, "__init__", numpy_net)
    res = _golden_module().scenarios()
    gold = np.load(DATA / "planner_golden.npz")
    for scenario, frames in res.items():
        for key in ("base_pos", "base_quat", "feet_pos", "joint_angles", "target"):
            np.testing.assert_allclose(frames[key], gold[f"{scenario}/{key}"], rtol=0, atol=1e-9,
                                       err_msg=f"{scenario}: {key}")
        for key in ("contacts", "guard_events", "reach_guarded", "locked"):
            np.testing.assert_array_equal(frames[key], gold[f"{scenario}/{key}"], err_msg=f"{scenario}: {key}")
    assert gold["house_stairs/base_pos"][:, 2].max() > 1.9  # the replay does climb to the upper floor
    assert gold["house_stairs/guard_events"].sum() > 100  # ... through reach / re-step events


@pytest.mark.parametrize("batch", [1, 3, 8])
def test_numba_network_matches_torch(batch):
    model = P.ARMP.load().model
    rng = np.random.default_rng(batch)
    x_mean, x_std = model.x_mean.numpy(), model.x_std.numpy()
    X = x_mean + x_std * rng.normal(size=(batch, len(x_mean)))
    with torch.inference_mode():
        ref = model(torch.from_numpy(X.astype(np.float32))).double().numpy()
    got = NumbaMANN(model)(X)
    scale = model.y_std.numpy().astype(float)
    assert got.shape == ref.shape and got.dtype == np.float64
    assert np.all(np.abs(got - ref) <= 1e-4 * scale + 1e-6)
    # and the numpy twin (what the golden replay uses) is the same network
    np.testing.assert_allclose(NumpyMANN(model)(X.astype(np.float32)), ref, atol=1e-4 * scale.max())


def test_velocity_target_kernel_equals_the_numpy_targets():
    from armp_nav.motion import _kernels as K
    from armp_nav.motion.commands import velocity_targets
    from armp_nav.motion.features import DT, FUTURE_OFFSETS

    rng = np.random.default_rng(0)
    n = 50
    xy, yaw = rng.normal(size=(n, 2)), rng.uniform(-4, 4, n)
    vx, vy, wz = rng.uniform(-1, 1, n), rng.uniform(-0.5, 0.5, n), rng.uniform(-2, 2, n)
    wz[:5] = 0.0  # the straight-line limit of the chord
    ref = velocity_targets(xy, yaw, vx, vy, wz, FUTURE_OFFSETS - 1)
    out = (np.empty((n, 6, 2)), np.empty((n, 6)), np.empty((n, 6, 2)))
    K.velocity_targets(xy, yaw, vx, vy, wz, FUTURE_OFFSETS * DT, *out)
    for a, b in zip(out, ref):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
