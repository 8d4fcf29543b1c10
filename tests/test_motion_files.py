"""Model and checkpoint files: nothing in a file runs code on load (pickle payloads
through every loader, with a control that the payload is live), bad models are
refused at load naming the file, old files convert bit for bit, and ``train``
stops on SIGINT / SIGTERM with a consistent checkpoint that resumes exactly."""

from __future__ import annotations

import builtins
import json
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

import armp_nav
from armp_nav import cli
from armp_nav.errors import (
    FeatureLayoutError, InvalidConfigError, ModelFileError, PickleFileError, TrainingInterrupted,
)
from armp_nav.motion import safefile
from armp_nav.motion.convert import convert_file
from armp_nav.motion.features import GATING_INDEX, INPUT, OUTPUT
from armp_nav.motion.model import (
    LEGACY_MODEL_FORMAT, MANN, MODEL_FORMAT, ModelConfig, expected_shapes, layout_record, load_model, save_model,
)
from armp_nav.motion.planner import ARMP, SHIPPED_MODEL
from armp_nav.motion.train import CHECKPOINT_FORMAT, TrainConfig, _load_checkpoint, file_sha256, train
from test_motion_data import synthetic_library

ROOT = Path(__file__).resolve().parents[1]
SPECS = [dict(vx=0.4, vy=0.0, wz=0.0, seconds=3.0), dict(vx=0.2, vy=0.0, wz=0.5, seconds=3.0)]
SMALL = dict(hidden=(16, 16))


class Payload:
    """Unpickling this calls ``open(marker, "w")``: the marker file appears."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (builtins.open, (self.marker, "w"))


def _tiny(seed=0, **kw) -> MANN:
    torch.manual_seed(seed)
    cfg = ModelConfig(n_in=INPUT.size, n_out=OUTPUT.size, n_gating_in=len(GATING_INDEX), hidden=(8, 8), **kw)
    m = MANN(cfg, GATING_INDEX)
    rng = np.random.default_rng(seed)
    m.set_normalization(rng.normal(size=INPUT.size), rng.uniform(0.5, 2, INPUT.size),
                        rng.normal(size=OUTPUT.size), rng.uniform(0.5, 2, OUTPUT.size))
    return m.eval()


def _legacy_payload(model: MANN, manifest=None) -> dict:
    """What the old ``save_model`` pickled (format armp-model-v1)."""
    return {"format": LEGACY_MODEL_FORMAT, "config": model.cfg.to_dict(), "layout": layout_record(),
            "state_dict": {k: v.clone() for k, v in model.state_dict().items()},
            "manifest": {"environment": {"torch": torch.__version__}} if manifest is None else manifest}


@pytest.fixture(scope="module")
def lib_path(tmp_path_factory):
    return synthetic_library(tmp_path_factory.mktemp("lib") / "syn.npz", SPECS)


@pytest.fixture()
def payload_files(tmp_path):
    """{name: path} of files that carry a live payload, and the marker path they would create."""
    marker = tmp_path / "PWNED"
    blob = pickle.dumps(Payload(marker), protocol=2)
    pickle.loads(blob)  # control: the payload is live ...
    assert marker.exists()
    marker.unlink()  # ... and the marker is gone again before the loaders run
    files = {}
    files["raw_pickle"] = tmp_path / "raw.pt"
    files["raw_pickle"].write_bytes(blob)
    files["zip_pickle"] = tmp_path / "zip.pt"
    torch.save(Payload(marker), files["zip_pickle"])
    files["manifest_payload"] = tmp_path / "manifest.pt"  # a working old-format model, the payload in its manifest
    torch.save(_legacy_payload(_tiny(), manifest={"note": Payload(marker)}), files["manifest_payload"])
    st = tmp_path / "header.safetensors"  # the pickle as a metadata value and as a tensor's bytes
    safefile.write(str(st), MODEL_FORMAT, {"x": torch.frombuffer(bytearray(blob), dtype=torch.uint8)},
                   {"manifest": blob.decode("latin-1"), "config": {"__reduce__": blob.hex()}})
    files["safetensors_header"] = st
    return files, marker


def test_no_loader_runs_a_pickle_payload(payload_files, lib_path, tmp_path):
    from armp_nav.sim.env import PointNavEnv

    files, marker = payload_files
    for name, path in files.items():
        for load in (lambda p: load_model(p), lambda p: ARMP.load(p), lambda p: ARMP.load(str(p)),
                     lambda p: PointNavEnv(scene="obstacle_corridor", motion="armp", armp_model=str(p),
                                           sensors=("pointgoal_with_gps_compass",))):
            with pytest.raises(ModelFileError, match=str(path.name)):
                load(path)
            assert not marker.exists(), name
        if name != "safetensors_header":
            with pytest.raises(PickleFileError, match="convert-model"):
                load_model(path)
    # train --resume on a payload checkpoint
    out = tmp_path / "m.safetensors"
    for name in ("zip_pickle", "manifest_payload", "safetensors_header"):
        (tmp_path / "m.safetensors.ckpt").write_bytes(files[name].read_bytes())
        with pytest.raises(ModelFileError, match="m.safetensors.ckpt"):
            train(lib_path, str(out), TrainConfig(epochs=1, **SMALL), resume=True, progress=False)
        assert not marker.exists(), name
        rc = cli.main(["train", "--library", lib_path, "--out", str(out), "--epochs", "1", "--resume",
                       "--no-progress"])
        assert rc == 1 and not marker.exists()
    # demo --armp-model fails with the error (no teleport fallback), and convert-model needs the opt-in
    rc = cli.main(["demo", "--armp-model", str(files["manifest_payload"]), "--no-video", "--out", str(tmp_path)])
    assert rc == 1 and not marker.exists()
    assert cli.main(["convert-model", str(files["manifest_payload"]), str(tmp_path / "c.safetensors")]) == 1  # a typed error: exit 1 (2 is a usage error)
    assert not marker.exists() and not (tmp_path / "c.safetensors").exists()


def test_trust_pickle_is_explicit_and_warns(tmp_path):
    m = _tiny()
    old = tmp_path / "old.pt"
    torch.save(_legacy_payload(m), old)
    with pytest.raises(PickleFileError, match=r"unpickling can run any code.*armp-nav convert-model"):
        ARMP.load(old)
    with pytest.raises(ModelFileError, match="trust_pickle must be True or False"):
        load_model(old, trust_pickle="yes")
    with pytest.warns(safefile.PickleLoadWarning, match="can run arbitrary code"):
        back, manifest = load_model(old, trust_pickle=True)
    for (k, a), b in zip(m.state_dict().items(), back.state_dict().values()):
        assert torch.equal(a, b), k
    with pytest.warns(safefile.PickleLoadWarning):
        assert isinstance(ARMP.load(old, trust_pickle=True), ARMP)


def test_convert_model_is_bit_exact_and_records_itself(tmp_path, capsys):
    m = _tiny(3)
    old, new = tmp_path / "old.pt", tmp_path / "new.safetensors"
    torch.save(_legacy_payload(m), old)
    with pytest.raises(PickleFileError):
        convert_file(old, new)
    with pytest.warns(safefile.PickleLoadWarning):
        rc = cli.main(["convert-model", str(old), str(new), "--trust-pickle"])
    assert rc == 0
    info = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert info["format"] == MODEL_FORMAT and info["sha256"] == file_sha256(str(new))
    assert info["from_sha256"] == file_sha256(str(old))
    back, manifest = load_model(new)
    for (k, a), b in zip(m.state_dict().items(), back.state_dict().values()):
        assert a.dtype == b.dtype and torch.equal(a, b), k
    assert type(manifest["environment"]["torch"]) is str  # a TorchVersion became a plain string
    assert manifest["converted"]["from_sha256"] == info["from_sha256"]
    assert manifest["converted"]["command"].startswith("armp-nav convert-model")
    # the same contents give the same bytes (no random metadata order)
    again = tmp_path / "again.safetensors"
    with pytest.warns(safefile.PickleLoadWarning):
        convert_file(old, again, trust_pickle=True, command=manifest["converted"]["command"])
    assert again.read_bytes() == new.read_bytes()
    with pytest.raises(ModelFileError, match="nothing to convert"):
        convert_file(new, tmp_path / "x.safetensors", trust_pickle=True)


def test_a_converted_old_checkpoint_resumes_exactly(lib_path, tmp_path, monkeypatch):
    """An old pickle checkpoint (written here as the old code did) converts to the new
    format and resumes to the weights of an uninterrupted run, bit for bit."""
    import armp_nav.motion.train as tr

    monkeypatch.setattr(tr, "plot_losses", lambda *a, **k: None)
    straight, split = str(tmp_path / "a.safetensors"), str(tmp_path / "b.safetensors")
    train(lib_path, straight, TrainConfig(epochs=2, seed=5, **SMALL), progress=False)
    train(lib_path, split, TrainConfig(epochs=1, seed=5, **SMALL), progress=False)
    ck = _load_checkpoint(split + ".ckpt")
    legacy = {"format": "armp-checkpoint-v1", "layout": layout_record(), "config": ck["config"].to_dict(),
              "model": ck["model"], "optimizer": ck["optimizer"], "scheduler": ck["scheduler"], "epoch": ck["epoch"],
              "history": ck["history"], "best_val": ck["best_val"], "best_epoch": ck["best_epoch"],
              "best_state": ck["best_state"], "library_sha256": ck["library_sha256"],
              "train_config": dict(ck["train_config"], oversample=()), "torch_rng": ck["torch_rng"],
              "commands": ck["commands"]}
    old = tmp_path / "old.ckpt"
    torch.save(legacy, old)
    os.replace(old, split + ".ckpt")
    with pytest.raises(PickleFileError, match="convert-model"):
        train(lib_path, split, TrainConfig(epochs=2, seed=5, **SMALL), resume=True, progress=False)
    os.replace(split + ".ckpt", old)
    with pytest.warns(safefile.PickleLoadWarning):
        assert convert_file(old, split + ".ckpt", trust_pickle=True)["format"] == CHECKPOINT_FORMAT
    train(lib_path, split, TrainConfig(epochs=2, seed=5, **SMALL), resume=True, progress=False)
    a, b = load_model(straight)[0].state_dict(), load_model(split)[0].state_dict()
    for k in a:
        assert torch.equal(a[k], b[k]), k


def _write(path, tensors, meta, fmt=MODEL_FORMAT):
    safefile.write(str(path), fmt, tensors, meta)
    return path


def _parts(model: MANN):
    return ({k: v.clone() for k, v in model.state_dict().items()},
            {"config": model.cfg.to_dict(), "layout": layout_record(), "manifest": {}})


def test_bad_models_are_refused_at_load_naming_the_file(tmp_path):
    m = _tiny()
    cases = []
    t, meta = _parts(m)
    t["layers.1.weight"][3, 5] = float("nan")
    cases.append(("nan.safetensors", t, meta, ModelFileError, r"'layers.1.weight' holds 1 NaN / inf"))
    t, meta = _parts(m)
    t["x_std"][0] = float("inf")
    cases.append(("inf.safetensors", t, meta, ModelFileError, r"'x_std' holds 1 NaN / inf"))
    t, meta = _parts(m)
    t["y_std"][2] = 0.0
    cases.append(("zero_std.safetensors", t, meta, ModelFileError, r"'y_std' \(normalisation std\) must be > 0"))
    t, meta = _parts(m)
    t["layers.0.weight"] = t["layers.0.weight"][:, :-1].contiguous()
    cases.append(("shape.safetensors", t, meta, ModelFileError, r"'layers.0.weight' has shape \(182, 31\), "
                                                                  r"expected \(182, 32\)"))
    t, meta = _parts(m)
    del t["gate.2.bias"]
    cases.append(("missing.safetensors", t, meta, ModelFileError, r"missing \['gate.2.bias'\]"))
    t, meta = _parts(m)
    t["extra"] = torch.zeros(1)
    cases.append(("extra.safetensors", t, meta, ModelFileError, r"unexpected \['extra'\]"))
    t, meta = _parts(m)
    t["x_mean"] = t["x_mean"].double()
    cases.append(("dtype.safetensors", t, meta, ModelFileError, r"'x_mean' is torch.float64, expected torch.float32"))
    t, meta = _parts(m)
    t["gating_index"] = t["gating_index"] + 1
    cases.append(("gating.safetensors", t, meta, ModelFileError, "not this code's gating columns"))
    t, meta = _parts(m)
    del meta["config"]
    cases.append(("noconfig.safetensors", t, meta, ModelFileError, "holds no network config"))
    t, meta = _parts(m)
    meta["config"]["hidden"] = "abc"
    cases.append(("badconfig.safetensors", t, meta, ModelFileError, "bad network config: ModelConfig.hidden"))
    t, meta = _parts(m)
    meta["config"]["colour"] = 1
    cases.append(("unknownkey.safetensors", t, meta, ModelFileError, r"unknown keys \['colour'\]"))
    t, meta = _parts(m)
    meta["layout"] = {"input": [["a", 3]], "output": OUTPUT.signature(), "gating": [], "input_name": "x"}
    cases.append(("layout.safetensors", t, meta, FeatureLayoutError, "input layout x: a\\[3\\]"))
    t, meta = _parts(m)
    meta["layout"] = "armp-input-v2"
    cases.append(("layout2.safetensors", t, meta, FeatureLayoutError, "not a mapping"))
    t, meta = _parts(m)
    meta["manifest"] = {"jump": {"speed": [float("nan")], "first": 0, "takeoff_m": 0, "height": [0, 0],
                                 "depth": [0, 0], "n": 1}}
    cases.append(("jump.safetensors", t, meta, ModelFileError, "manifest entry 'jump'"))
    t, meta = _parts(m)
    meta["manifest"] = [1, 2]
    cases.append(("manifest.safetensors", t, meta, ModelFileError, "manifest is a list"))
    t, meta = _parts(m)
    cases.append(("format.safetensors", t, meta, ModelFileError, "format 'armp-model-v9'"))
    for name, t, meta, err, match in cases:
        path = _write(tmp_path / name, t, meta, "armp-model-v9" if name == "format.safetensors" else MODEL_FORMAT)
        for load in (load_model, ARMP.load):
            with pytest.raises(err, match=match) as info:
                load(path)
            assert name in str(info.value)
    # save_model refuses to write weights that are not finite
    with torch.no_grad():
        m.layers[0].bias[0, 0] = float("nan")
    with pytest.raises(ModelFileError, match="'layers.0.bias' holds 1 NaN"):
        save_model(str(tmp_path / "never.safetensors"), m)
    assert not (tmp_path / "never.safetensors").exists()


def test_the_expected_shapes_are_the_networks():
    for kw in (dict(hidden=(8,), gating_hidden=()), dict(hidden=(8, 4, 6), gating_hidden=(5,), n_experts=3)):
        cfg = ModelConfig(n_in=7, n_out=3, n_gating_in=2, **kw)
        net = MANN(cfg, np.arange(2))
        assert expected_shapes(cfg) == {k: tuple(v.shape) for k, v in net.state_dict().items()}


def test_planner_config_and_reset_arguments_are_typed(tmp_path):
    from armp_nav.errors import InvalidStartError

    path = tmp_path / "m.safetensors"
    save_model(str(path), _tiny())
    for bad in ("x", 3, {"jump": False}):
        with pytest.raises(InvalidConfigError, match="config must be an ARMPConfig or None"):
            ARMP.load(path, config=bad)
    p = ARMP.load(path)
    for kw, match in ((dict(navmesh="foo"), "navmesh.NavMesh or None, got str"),
                      (dict(position=(1 + 2j, 0, 0)), "position.*real numbers"),
                      (dict(position="abc"), "position.*real numbers"),
                      (dict(position=np.array([True, False, True])), "position.*real numbers"),
                      (dict(position=(1e9, 0, 0)), r"position.*\+-1e\+06"),
                      (dict(yaw=np.nan), "yaw.*NaN"), (dict(yaw=1e300), "yaw"),
                      (dict(yaw=True), "yaw.*real numbers")):
        with pytest.raises(InvalidStartError, match=match):
            p.reset(**kw)


def test_a_header_length_that_starts_like_a_pickle_still_reads(tmp_path):
    """A safetensors header length whose low byte is 0x80 (a pickle's first byte) is not
    mistaken for a pickle file."""
    m = _tiny()
    path = tmp_path / "m.safetensors"
    for k in range(300):
        save_model(str(path), m, {"pad": "x" * k})
        if path.read_bytes()[:1] == b"\x80":
            break
    else:  # pragma: no cover
        pytest.fail("no padding gave a header length starting like a pickle")
    assert load_model(path)[1]["pad"] == "x" * k


def test_the_shipped_model_is_the_safe_format_with_its_conversion_recorded():
    assert SHIPPED_MODEL.suffix == ".safetensors" and not safefile.is_pickle(str(SHIPPED_MODEL))
    assert not list((ROOT / "armp_nav" / "data").glob("*.pt"))
    side = json.loads((SHIPPED_MODEL.parent / "armp_model.json").read_text())
    assert side["sha256"] == file_sha256(str(SHIPPED_MODEL)) and side["file_bytes"] == SHIPPED_MODEL.stat().st_size
    _, manifest = load_model(SHIPPED_MODEL)
    assert manifest["converted"]["command"] == side["converted"]["command"] == (
        "armp-nav convert-model armp_nav/data/armp_model.pt armp_nav/data/armp_model.safetensors --trust-pickle")


# ---------------------------------------------------------------------- interrupts
_TRAIN = """
import sys, torch
torch.set_num_threads(1)
from armp_nav.errors import TrainingInterrupted
from armp_nav.motion import train as tr
from armp_nav.motion.train import TrainConfig, train
tr.plot_losses = lambda *a, **k: None  # the loss figure plays no part in the weights (and is slow)
try:
    train(sys.argv[1], sys.argv[2], TrainConfig(epochs=int(sys.argv[3]), seed=2, hidden=(16, 16)), progress=False)
except TrainingInterrupted as exc:
    print(exc, file=sys.stderr)
    sys.exit(exc.exit_code)
"""


EPOCHS = 8


@pytest.fixture(scope="module")
def reference_run(lib_path, tmp_path_factory):
    """An uninterrupted run of the interrupted ones' settings: (manifest, weights)."""
    import armp_nav.motion.train as tr

    out = str(tmp_path_factory.mktemp("ref") / "ref.safetensors")
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(tr, "plot_losses", lambda *a, **k: None)
            ref = train(lib_path, out, TrainConfig(epochs=EPOCHS, seed=2, **SMALL), progress=False)
    finally:
        torch.set_num_threads(threads)
    return ref, load_model(out)[0].state_dict()


@pytest.mark.parametrize("sig", [signal.SIGINT, pytest.param(signal.SIGTERM, marks=pytest.mark.slow)])
def test_train_stops_on_a_signal_and_resumes_bit_for_bit(lib_path, tmp_path, sig, reference_run, monkeypatch):
    import armp_nav.motion.train as tr

    epochs = EPOCHS
    out = str(tmp_path / "m.safetensors")
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen([sys.executable, "-c", _TRAIN, lib_path, out, str(epochs)], env=env,
                            stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while not os.path.exists(out + ".ckpt") and proc.poll() is None and time.monotonic() - t0 < 900:
        time.sleep(0.005)  # (a loaded machine can take minutes to import torch and build the dataset)
    assert proc.poll() is None and os.path.exists(out + ".ckpt"), "the run ended or wrote no checkpoint"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, err
    assert f"training stopped by {signal.Signals(sig).name}" in err and "--resume" in err
    assert not os.path.exists(out)  # the run did not finish: no model file
    assert not [p for p in os.listdir(tmp_path) if p.endswith(".tmp")]  # no half-written file left
    ck = _load_checkpoint(out + ".ckpt")  # consistent: loads, every part checked
    done = ck["epoch"] + 1
    assert 1 <= done < epochs and [h["epoch"] for h in ck["history"]] == list(range(1, done + 1))

    monkeypatch.setattr(tr, "plot_losses", lambda *a, **k: None)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        resumed = train(lib_path, out, TrainConfig(epochs=epochs, seed=2, **SMALL), resume=True, progress=False)
    finally:
        torch.set_num_threads(threads)
    ref, b = reference_run
    a = load_model(out)[0].state_dict()
    for k in a:
        assert torch.equal(a[k], b[k]), k
    strip = lambda h: [(e["epoch"], e["train"], e["val"], e["lr"]) for e in h]  # noqa: E731
    assert strip(resumed["history"]) == strip(ref["history"])


def test_a_signal_during_a_write_waits_for_the_write(lib_path, tmp_path, monkeypatch):
    """SIGINT raised while the checkpoint is being written takes effect right after it:
    the file on disk is the complete epoch."""
    import armp_nav.motion.train as tr

    real = tr.write_checkpoint

    def write_then_signal(path, **kw):
        os.kill(os.getpid(), signal.SIGINT)  # arrives in the middle of the write
        real(path, **kw)

    monkeypatch.setattr(tr, "write_checkpoint", write_then_signal)
    monkeypatch.setattr(tr, "plot_losses", lambda *a, **k: None)
    before = signal.getsignal(signal.SIGINT)
    out = str(tmp_path / "m.safetensors")
    with pytest.raises(TrainingInterrupted, match="holds the 1 complete epoch") as info:
        train(lib_path, out, TrainConfig(epochs=3, seed=0, **SMALL), progress=False)
    assert info.value.exit_code == 130
    assert _load_checkpoint(out + ".ckpt")["epoch"] == 0
    assert signal.getsignal(signal.SIGINT) is before  # the handlers are restored


def _signal_at_evaluation(monkeypatch, sig, at: int):
    """Send ``sig`` to this process when the ``at``-th epoch ends (before its validation)."""
    import armp_nav.motion.train as tr

    real, calls = tr.evaluate, []

    def evaluate(*a, **kw):
        calls.append(1)
        if len(calls) == at:
            os.kill(os.getpid(), sig)
        return real(*a, **kw)

    monkeypatch.setattr(tr, "evaluate", evaluate)
    monkeypatch.setattr(tr, "plot_losses", lambda *a, **k: None)


def test_sigterm_in_an_epoch_loses_only_that_epoch_and_resumes_bit_for_bit(lib_path, tmp_path, reference_run,
                                                                           monkeypatch):
    out = str(tmp_path / "m.safetensors")
    _signal_at_evaluation(monkeypatch, signal.SIGTERM, at=3)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        with pytest.raises(TrainingInterrupted, match="stopped by SIGTERM.*holds the 2 complete epoch") as info:
            train(lib_path, out, TrainConfig(epochs=EPOCHS, seed=2, **SMALL), progress=False)
        assert info.value.exit_code == 143 and not os.path.exists(out)
        assert _load_checkpoint(out + ".ckpt")["epoch"] == 1
        monkeypatch.undo()
        import armp_nav.motion.train as tr

        monkeypatch.setattr(tr, "plot_losses", lambda *a, **k: None)
        train(lib_path, out, TrainConfig(epochs=EPOCHS, seed=2, **SMALL), resume=True, progress=False)
    finally:
        torch.set_num_threads(threads)
    a, b = load_model(out)[0].state_dict(), reference_run[1]
    for k in a:
        assert torch.equal(a[k], b[k]), k


def test_the_train_cli_exits_130_on_ctrl_c(lib_path, tmp_path, monkeypatch, capsys):
    _signal_at_evaluation(monkeypatch, signal.SIGINT, at=1)
    out = str(tmp_path / "m.safetensors")
    rc = cli.main(["train", "--library", lib_path, "--out", out, "--epochs", "2", "--no-progress"])
    assert rc == 130
    assert "training stopped by SIGINT: no epoch was complete" in capsys.readouterr().err
    assert not os.path.exists(out) and not os.path.exists(out + ".ckpt")


def test_demo_with_a_broken_model_fails_instead_of_teleporting(tmp_path, capsys):
    t, meta = _parts(_tiny())
    t["layers.0.weight"][0, 0] = float("nan")
    bad = _write(tmp_path / "broken.safetensors", t, meta)
    rc = cli.main(["demo", "--armp-model", str(bad), "--no-video", "--out", str(tmp_path / "out")])
    out = capsys.readouterr()
    assert rc == 1
    assert "broken.safetensors" in out.err and "'layers.0.weight' holds 1 NaN" in out.err
    assert "teleport" not in out.out
