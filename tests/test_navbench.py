"""The navigation benchmark runner on shipped episodes with the teleport backend."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armp_nav import navbench
from armp_nav.cli import main
from armp_nav.errors import InvalidConfigError
from armp_nav.scenes import SCENES_DIR
from armp_nav.sim import episodes as ep

CORRIDOR = SCENES_DIR / "episodes" / "obstacle_corridor" / "same_floor.json.gz"
HOUSE_CROSS = SCENES_DIR / "episodes" / "two_story_house" / "cross_floor.json.gz"


def test_oracle_reaches_goals_and_teleport_is_infeasible():
    eps = ep.read(HOUSE_CROSS)[:2]
    res = navbench.run(eps, navbench.NavBenchConfig(motion="teleport"), progress=False)
    assert [r["episode_id"] for r in res] == [e.episode_id for e in eps]
    for r in res:
        assert r["success"] == 1.0 and 0.9 < r["spl"] <= 1.0
        # every frame in which a teleporting robot moves is a jump nothing physical makes
        assert r["feasible_fraction"] == 0.0
        assert r["max_slip_cm"] > 25.0
        assert 0.0 <= r["body_collision_fraction"] <= 1.0 and np.isfinite(r["max_body_penetration_cm"])
        assert 0.0 <= r["kinematic_feasible_fraction"] <= 1.0
    s = navbench.summarize(res)
    assert s["all"]["episodes"] == 2 and s["cross_floor"]["success"] == 1.0
    assert "| cross_floor |" in navbench.table(s)


def test_oracle_rounds_a_corner_it_stands_beside():
    """Regression: in house episode 24 the robot reached the wall face 2 cm short of a
    door jamb's corner; the oracle skipped that bend (closer than its reach) and aimed
    through the jamb, so every step slid on the wall (400 steps, both backends)."""
    e = [x for x in ep.read(SCENES_DIR / "episodes" / "two_story_house" / "same_floor.json.gz") if x.episode_id == "24"]
    res = navbench.run(e, navbench.NavBenchConfig(motion="teleport", feasibility=False), progress=False)
    assert res[0]["success"] == 1.0 and res[0]["spl"] > 0.9 and res[0]["collisions"] < 10


def test_cli_writes_results(tmp_path, capsys):
    out = tmp_path / "nav.json"
    rc = main(["benchmark", "nav", "--episodes", str(CORRIDOR), "--motion", "teleport", "--limit", "1",
               "--no-feasibility", "--out", str(out)])
    assert rc == 0
    data = json.loads(out.read_text())
    assert len(data["episodes"]) == 1 and data["summary"]["all"]["success"] == 1.0
    assert "| all |" in capsys.readouterr().out


def test_bad_config():
    with pytest.raises(InvalidConfigError, match="motion='walk'"):
        navbench.NavBenchConfig(motion="walk")
    with pytest.raises(InvalidConfigError, match="executor='slurm'"):
        navbench.run([], navbench.NavBenchConfig(), executor="slurm")
    with pytest.raises(InvalidConfigError, match="workers must be"):
        navbench.run([], navbench.NavBenchConfig(), workers=0)
    with pytest.raises(InvalidConfigError, match="armp_model"):
        navbench.NavBenchConfig(motion="armp", armp_model="/no/such/model.pt")
    assert np.isnan(navbench.summarize([{"success": float("nan")}])["all"]["success"])


def test_ray_sweep_equals_the_local_one():
    pytest.importorskip("ray", reason="the ray extra is not installed: pip install 'armp_nav[ray]'")
    eps = ep.read(CORRIDOR)[:2]
    cfg = navbench.NavBenchConfig(motion="teleport", feasibility=False)
    local = navbench.run(eps, cfg, progress=False)
    remote = navbench.run(eps, cfg, executor="ray", workers=2, progress=False)
    drop = lambda r: {k: v for k, v in r.items() if k != "wall_s"}  # noqa: E731
    assert [drop(r) for r in remote] == [drop(r) for r in local]
