"""A tiny library build under a local Ray (about 15 s, mostly Ray start-up)."""

from __future__ import annotations

import numpy as np
import pytest

from armp_nav.trajopt.library import TASK_KINDS, LibraryConfig, build_library, load_library
from armp_nav.trajopt.srbd import TrajOptConfig


def test_tiny_build_under_local_ray(tmp_path):
    pytest.importorskip("ray", reason="the ray extra is not installed: pip install 'armp_nav[ray]'")
    weights = tuple(1.0 if k == "locomotion" else 0.0 for k in TASK_KINDS)
    kw = dict(minutes=4.0 / 60.0, seed=5, traj_s=(2.0, 2.0), task_weights=weights)
    ray_out, local_out = str(tmp_path / "ray.npz"), str(tmp_path / "local.npz")
    s = build_library(ray_out, LibraryConfig(executor="ray", workers=1, **kw), TrajOptConfig(), progress=False)
    assert s["n_traj"] == 4 and s["n_mirrored"] == 2 and s["failed"] == 0
    build_library(local_out, LibraryConfig(**kw), TrajOptConfig(), progress=False)
    np.testing.assert_array_equal(load_library(ray_out).arrays["base_pos"],
                                  load_library(local_out).arrays["base_pos"])
