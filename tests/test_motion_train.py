"""ARMP network and training: MANN blending is the per-sample weight blend, numpy twin
parity, the CLI (progress, loss PNG, checkpoint, manifest), exact resume, and the typed
errors for a checkpoint of another feature layout."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import torch

import armp_nav
from armp_nav import cli
from armp_nav.errors import FeatureLayoutError, ModelFileError
from armp_nav.motion.features import GATING_INDEX, INPUT, OUTPUT
from armp_nav.motion import safefile
from armp_nav.motion.model import MODEL_FORMAT, MANN, ModelConfig, load_model, save_model
from oracles.mann import NumpyMANN
from armp_nav.motion.train import TrainConfig, train
from test_motion_data import synthetic_library

SPECS = [dict(vx=0.4, vy=0.0, wz=0.0, seconds=3.0), dict(vx=0.2, vy=0.0, wz=0.5, seconds=3.0),
         dict(vx=0.0, vy=0.15, wz=0.0, seconds=3.0)]
SMALL = dict(hidden=(32, 32))


@pytest.fixture(scope="module")
def lib_path(tmp_path_factory):
    return synthetic_library(tmp_path_factory.mktemp("lib") / "syn.npz", SPECS)


def _model(seed=0, **kw) -> MANN:
    torch.manual_seed(seed)
    cfg = ModelConfig(n_in=INPUT.size, n_out=OUTPUT.size, n_gating_in=len(GATING_INDEX), **kw)
    m = MANN(cfg, GATING_INDEX)
    rng = np.random.default_rng(seed)
    m.set_normalization(rng.normal(size=INPUT.size), rng.uniform(0.5, 2, INPUT.size),
                        rng.normal(size=OUTPUT.size), rng.uniform(0.5, 2, OUTPUT.size))
    return m.eval()


def test_expert_blend_equals_blending_the_weights_per_sample():
    m = _model(hidden=(16, 16), dropout=0.0)
    x = torch.randn(5, INPUT.size)
    xn = (x - m.x_mean) / m.x_std
    a = m.blend_weights(xn)
    assert torch.allclose(a.sum(1), torch.ones(5))
    # reference: form each sample's blended weights explicitly, as MANN's paper writes it
    h = xn
    for k, layer in enumerate(m.layers):
        W = layer.weight.view(layer.weight.shape[0], layer.E, layer.n_out)  # (in, E, out)
        Wb = torch.einsum("be,ieo->bio", a, W)
        bb = a @ layer.bias
        h = torch.einsum("bi,bio->bo", h, Wb) + bb
        if k < len(m.layers) - 1:
            h = torch.nn.functional.elu(h)
    ref = h * m.y_std + m.y_mean
    with torch.no_grad():
        assert torch.allclose(m(x), ref, atol=1e-5)


def test_paper_size_network_and_numpy_twin():
    m = _model()
    assert m.cfg.n_experts == 4 and m.cfg.hidden == (512, 512)
    assert 1.4e6 < m.num_parameters() < 1.7e6
    x = np.random.default_rng(1).normal(size=(3, INPUT.size))
    with torch.no_grad():
        ref = m(torch.as_tensor(x, dtype=torch.float32)).numpy()
    np.testing.assert_allclose(NumpyMANN(m)(x), ref, rtol=1e-4, atol=1e-4)


def test_train_cli_writes_model_checkpoint_curve_and_manifest(lib_path, tmp_path, capsys):
    out = str(tmp_path / "m.pt")
    rc = cli.main(["train", "--library", lib_path, "--out", out, "--epochs", "2", "--seed", "1", "--no-progress"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["epochs"] == 2
    for p in (out, out + ".ckpt", str(tmp_path / "m.loss.png"), str(tmp_path / "m.json")):
        assert os.path.exists(p), p
    model, manifest = load_model(out)
    assert manifest["library"]["n_traj"] == 3 and manifest["train_config"]["seed"] == 1
    assert len(manifest["history"]) == 2 and np.isfinite(manifest["figures"]["best_val"])
    assert manifest["dataset"]["val_pairs"] > 0 and manifest["dataset"]["mirrored"]
    assert os.path.getsize(out) < 10e6
    assert model.cfg.hidden == (512, 512)


def test_resume_continues_exactly(lib_path, tmp_path):
    straight = str(tmp_path / "a.pt")
    split = str(tmp_path / "b.pt")
    train(lib_path, straight, TrainConfig(epochs=2, seed=3, **SMALL), progress=False)
    train(lib_path, split, TrainConfig(epochs=1, seed=3, **SMALL), progress=False)
    m = train(lib_path, split, TrainConfig(epochs=2, seed=3, **SMALL), resume=True, progress=False)
    assert [h["epoch"] for h in m["history"]] == [1, 2]
    a, _ = load_model(straight)
    b, _ = load_model(split)
    for (k, va), vb in zip(a.state_dict().items(), b.state_dict().values()):
        assert torch.allclose(va, vb, atol=1e-6), k


def test_resume_refuses_other_settings(lib_path, tmp_path):
    out = str(tmp_path / "c.pt")
    train(lib_path, out, TrainConfig(epochs=1, seed=0, **SMALL), progress=False)
    with pytest.raises(ModelFileError, match="must match to resume"):
        train(lib_path, out, TrainConfig(epochs=2, seed=0, lr=5e-4, **SMALL), resume=True, progress=False)


def test_a_model_of_another_layout_names_both_layouts(tmp_path):
    out = str(tmp_path / "m.pt")
    save_model(out, _model(hidden=(8, 8)))
    fmt, tensors, payload = safefile.read(out, "model", (MODEL_FORMAT,))
    payload["layout"]["input"] = [["root_height", 1], ["old_block", 7]]
    payload["layout"]["input_name"] = "armp-input-v0"
    safefile.write(out, fmt, tensors, payload)
    with pytest.raises(FeatureLayoutError, match=r"armp-input-v0: root_height\[1\] old_block\[7\].*"
                                                 r"this code uses armp-input-v2: root_height\[1\]"):
        load_model(out)


def test_a_model_of_the_layout_before_the_probes_loads_and_runs(tmp_path):
    """An armp-input-v1 model (no forward probes) still loads; the planner packs its
    inputs without the probe block (every other column in the same place)."""
    from armp_nav.motion.features import INPUT_V1, input_layout
    from armp_nav.motion.planner import ARMP

    cfg = ModelConfig(n_in=INPUT_V1.size, n_out=OUTPUT.size, n_gating_in=len(GATING_INDEX), hidden=(8, 8))
    out = str(tmp_path / "v1.pt")
    save_model(out, MANN(cfg, GATING_INDEX))
    assert safefile.read(out, "model", (MODEL_FORMAT,))[2]["layout"]["input_name"] == "armp-input-v1"
    model, _ = load_model(out)
    assert input_layout(model.cfg.n_in) is INPUT_V1
    p = ARMP(model)
    p.reset(position=(0.0, 0.0, 0.0), yaw=0.0)
    f = p.step(armp_nav.VelocityCommand(0.3, 0.0, 0.0))
    assert p._inputs.X.shape == (1, INPUT_V1.size) and np.isfinite(f.base_pos).all()
    with pytest.raises(FeatureLayoutError, match="no input layout has 5 columns"):
        ARMP(MANN(ModelConfig(n_in=5, n_out=OUTPUT.size, n_gating_in=3, hidden=(8, 8)),
                  np.arange(3)))


def test_bad_model_files(tmp_path):
    with pytest.raises(ModelFileError, match="does not exist"):
        load_model(str(tmp_path / "nope.pt"))
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a torch file")
    with pytest.raises(ModelFileError, match="not a readable ARMP model"):
        load_model(str(junk))
    safefile.write(str(tmp_path / "other.pt"), "something-else", {"w": torch.zeros(2)}, {})
    with pytest.raises(ModelFileError, match="not an ARMP model"):
        load_model(str(tmp_path / "other.pt"))
    torch.save({"format": "something-else"}, tmp_path / "other_pickle.pt")  # an old-style file, trusted
    with pytest.warns(UserWarning, match="trust_pickle=True"), pytest.raises(ModelFileError, match="not an ARMP model"):
        load_model(str(tmp_path / "other_pickle.pt"), trust_pickle=True)


def test_oversample_repeats_the_training_pairs_of_a_kind(lib_path, tmp_path):
    from armp_nav.cli.train import _oversample
    from armp_nav.errors import InvalidConfigError

    base = train(lib_path, str(tmp_path / "a.pt"), TrainConfig(epochs=1, seed=0, **SMALL), progress=False)
    more = train(lib_path, str(tmp_path / "b.pt"),
                 TrainConfig(epochs=1, seed=0, oversample=(("locomotion", 3),), **SMALL), progress=False)
    assert more["dataset"]["train_pairs"] == 3 * base["dataset"]["train_pairs"]  # every trajectory is locomotion
    assert more["dataset"]["val_pairs"] == base["dataset"]["val_pairs"]  # validation as the library is
    with pytest.raises(InvalidConfigError, match="holds \\['locomotion'\\]"):
        train(lib_path, str(tmp_path / "c.pt"), TrainConfig(epochs=1, oversample=(("jump", 2),), **SMALL),
              progress=False)
    with pytest.raises(InvalidConfigError, match="oversample"):
        TrainConfig(oversample=(("jump", 0),))
    assert _oversample(["jump=10", "stairs_up=2"]) == (("jump", 10), ("stairs_up", 2))
    for bad in ("jump", "jump=", "=3", "jump=x", "jump=0"):
        with pytest.raises(InvalidConfigError, match="KIND=N"):
            _oversample([bad])


def test_near_flight_marks_a_second_either_side_within_the_trajectory():
    from armp_nav.motion.train import _near_flight

    contacts = np.ones((200, 4))
    contacts[50:56] = 0.0  # a flight in trajectory 0
    contacts[98] = 0.0  # one at its very end
    contacts[150, :2] = 0.0  # two feet down: not a flight
    tid = np.repeat([0, 1], 100)
    near = _near_flight(contacts, tid, 30)
    want = np.zeros(200, dtype=bool)
    want[20:86] = True
    want[68:100] = True  # ... not spilling into trajectory 1
    np.testing.assert_array_equal(near, want)
    with pytest.raises(Exception, match="oversample_flight"):
        TrainConfig(oversample_flight=0)
