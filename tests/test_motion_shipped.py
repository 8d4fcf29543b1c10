"""The shipped ARMP model (armp_nav/data/): present, small, documented, and it walks."""

from __future__ import annotations

import json

import numpy as np

import armp_nav
from armp_nav.motion.features import INPUT, OUTPUT
from armp_nav.motion.planner import SHIPPED_MODEL


def test_shipped_model_is_small_and_has_a_manifest():
    assert SHIPPED_MODEL.exists(), f"{SHIPPED_MODEL} is part of the package"
    assert SHIPPED_MODEL.stat().st_size <= 10e6
    manifest = json.loads(SHIPPED_MODEL.with_suffix(".json").read_text())
    assert manifest["command"].startswith("armp-nav train")
    assert manifest["library"]["n_traj"] > 0 and manifest["library"]["motion_s"] > 0
    assert manifest["library"]["rebuild"].startswith("armp-nav build-library")
    assert isinstance(manifest["train_config"]["seed"], int)
    assert manifest["figures"]["epochs"] >= 1 and np.isfinite(manifest["figures"]["best_val"])
    assert manifest["layout"]["input"] == INPUT.signature() and manifest["layout"]["output"] == OUTPUT.signature()


def test_shipped_model_walks_forward_with_a_gait():
    planner = armp_nav.ARMP.load()
    planner.reset(position=(0.0, 0.0, 0.0), yaw=0.0)
    frames = [planner.step(armp_nav.VelocityCommand(0.3, 0.0, 0.0)) for _ in range(120)]
    v = np.array([f.base_vel[0] for f in frames[60:]])
    assert 0.15 < v.mean() < 0.45
    contacts = np.array([f.contacts for f in frames[30:]])
    assert (~contacts).any(0).all(), "every foot swings at some point"
    assert frames[-1].guard["nan"] == 0
