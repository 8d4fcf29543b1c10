"""The ``armp-nav`` command line: entry points, exit codes, shared flags, goal parsing,
progress bars, reproducible demo, episode files usable from any folder."""

from __future__ import annotations

import argparse
import io
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import armp_nav
from armp_nav.cli import build_parser, main
from armp_nav.cli._common import UsageError, parse_goal, progress_enabled

ROOT = Path(__file__).resolve().parents[1]
DEPRECATED = ("--armp-model", "--rrt-time", "--no-progress", "--max-iter")


def _env() -> dict:
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))


def _subparsers(parser: argparse.ArgumentParser, prefix: str = "") -> dict[str, argparse.ArgumentParser]:
    out = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                out[f"{prefix}{name}"] = sub
                out.update(_subparsers(sub, f"{prefix}{name} "))
    return out


def _visible_options(p: argparse.ArgumentParser) -> set[str]:
    return {s for a in p._actions if a.help != argparse.SUPPRESS for s in a.option_strings}


# ---------------------------------------------------------------- entry points, version


def test_python_dash_m_runs_the_cli_and_subpackages_need_no_import():
    """``python -m armp_nav`` and ``python -m armp_nav.cli`` run ``main`` (their ``__main__``
    modules); ``armp_nav.scenes`` is reachable after a bare ``import armp_nav``."""
    code = (
        "import runpy, sys\n"
        "import armp_nav\n"
        "print(armp_nav.scenes.SHIPPED_SCENES[0], hasattr(armp_nav, 'nope'))\n"
        "for module in ('armp_nav', 'armp_nav.cli'):\n"
        "    sys.argv = [module, '--version']\n"
        "    try:\n"
        "        runpy.run_module(module, run_name='__main__')\n"
        "    except SystemExit as exc:\n"
        "        print('exit', exc.code)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=_env(), cwd=ROOT)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.strip().splitlines()
    assert lines[0].split()[1] == "False" and lines[0].split()[0]
    want = f"armp-nav {armp_nav.__version__}"
    assert lines[1:] == [want, "exit 0", want, "exit 0"]


def test_the_version_is_written_once():
    """pyproject takes the version from armp_nav.__version__ (no second literal) and the
    entry point is armp_nav.cli:main."""
    try:
        import tomllib
    except ImportError:  # Python 3.10
        pytest.importorskip("tomli")
        import tomli as tomllib
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in meta["project"] and "version" in meta["project"]["dynamic"]
    assert meta["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "armp_nav.__version__"}
    assert meta["project"]["scripts"]["armp-nav"] == "armp_nav.cli:main"
    assert meta["project"]["license"] == "MIT" and meta["project"]["license-files"] == ["LICENSE"]
    assert "MIT License" in (ROOT / "LICENSE").read_text()
    assert re.fullmatch(r"\d+\.\d+\.\d+", armp_nav.__version__)
    hits = [p for p in (ROOT / "armp_nav").rglob("*.py")
            if re.search(r"""__version__\s*=\s*["']""", p.read_text())]
    assert hits == [ROOT / "armp_nav" / "__init__.py"]


# ---------------------------------------------------------------- exit codes


def test_no_command_and_bad_flags_are_usage_errors(capsys):
    assert main([]) == 2
    assert main(["demo", "--no-such-flag"]) == 2
    assert "unrecognized arguments: --no-such-flag" in capsys.readouterr().err
    assert main(["plan", "--scene", "obstacle_corridor", "--max-iterations", "many"]) == 2
    assert main(["--help"]) == 0


def test_a_bad_argument_value_is_a_usage_error_on_one_line(capsys):
    rc = main(["plan", "--scene", "obstacle_corridor", "--max-iterations", "0"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "armp-nav plan: error: --max-iterations must be >= 1, got 0" in err
    assert "Traceback" not in err and err.startswith("usage: armp-nav plan")


def test_a_project_error_is_one_clean_line_and_exit_1(tmp_path, capsys):
    missing = tmp_path / "no_such_scene.glb"
    rc = main(["plan", "--scene", str(missing), "--start", "0", "0", "0", "--goal", "1", "0", "0",
               "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("armp-nav: error: ") and "no_such_scene.glb" in lines[0]


def test_an_interrupt_exits_130(monkeypatch, capsys):
    from armp_nav.cli import plan

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(plan, "_cmd_plan", interrupted)
    assert main(["plan", "--scene", "obstacle_corridor"]) == 130
    assert "interrupted" in capsys.readouterr().err


# ---------------------------------------------------------------- one flag name per concept


def test_one_flag_name_per_concept_across_subcommands():
    subs = _subparsers(build_parser())
    visible = {name: _visible_options(p) for name, p in subs.items()}
    for name, opts in visible.items():
        assert not opts & set(DEPRECATED), (name, opts & set(DEPRECATED))
        assert "--png" not in opts or name == "demo", name  # demo --png: write frames; outputs are --out
    for name in ("demo", "benchmark nav"):
        assert "--model" in visible[name]
    for name in ("demo", "plan"):
        assert {"--max-iterations", "--time-budget", "--start", "--goal", "--seed", "--out"} <= visible[name]
    for name in ("demo", "benchmark nav", "build-library", "train"):
        assert {"--quiet", "--progress"} <= visible[name], name
    for name in ("benchmark nav", "build-library"):
        assert {"--executor", "--workers", "--address"} <= visible[name]
        executor = next(a for a in subs[name]._actions if "--executor" in a.option_strings)
        assert tuple(executor.choices) == ("process", "ray")
    assert "--out" in visible["show-trajectory"] and "--out" in visible["episodes"]


@pytest.mark.parametrize(
    "argv, dest, value",
    [
        (["demo", "--rrt-time", "0.3"], "time_budget", 0.3),
        (["demo", "--armp-model", "m.pt"], "model", "m.pt"),
        (["train", "--library", "l.npz", "--out", "m.pt", "--no-progress"], "quiet", True),
        (["show-trajectory", "lib.npz", "--id", "0", "--png", "t.png"], "out", "t.png"),
        (["build-library", "--out", "l.npz", "--max-iter", "7"], "ipopt_max_iter", 7),
        (["benchmark", "nav", "--episodes", "e.json.gz", "--executor", "local"], "executor", "process"),
    ],
)
def test_old_spellings_still_work_with_a_warning(argv, dest, value, capsys):
    args = build_parser().parse_args(argv)
    assert getattr(args, dest) == value
    assert "deprecated" in capsys.readouterr().err


def test_quiet_and_progress_exclude_each_other(capsys):
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(["demo", "--quiet", "--progress"])
    assert exc.value.code == 2


# ---------------------------------------------------------------- progress bars


class _Stream(io.StringIO):
    def __init__(self, tty: bool) -> None:
        super().__init__()
        self._tty = tty

    def isatty(self) -> bool:
        return self._tty


@pytest.mark.parametrize(
    "flags, tty, want",
    [({}, True, True), ({}, False, False), ({"quiet": True}, True, False), ({"progress": True}, False, True)],
)
def test_progress_bars_only_on_a_terminal_unless_asked(flags, tty, want):
    args = argparse.Namespace(quiet=flags.get("quiet", False), progress=flags.get("progress", False))
    assert progress_enabled(args, _Stream(tty)) is want


# ---------------------------------------------------------------- goals: the same parsing in plan and demo


INFO = {"goals": {"kitchen": [1.0, 2.0, 0.0], "attic": [3.0, 4.0, 2.5]}}


def test_parse_goal():
    np.testing.assert_array_equal(parse_goal(None, INFO, "s")[0], [1.0, 2.0, 0.0])
    assert parse_goal(None, INFO, "s")[1] == "kitchen"
    xyz, name = parse_goal(["attic"], INFO, "s")
    assert name == "attic" and xyz.tolist() == [3.0, 4.0, 2.5]
    xyz, name = parse_goal(["1", "-2.5", "0.25"], INFO, "s")
    assert name == "goal" and xyz.tolist() == [1.0, -2.5, 0.25]
    with pytest.raises(UsageError, match=r"'garage' is not a goal of 's'; its goals are \['attic', 'kitchen'\]"):
        parse_goal(["garage"], INFO, "s")
    for bad in (["1", "2"], ["1", "2", "x"], ["1", "nan", "0"], ["a", "b", "c", "d"]):
        with pytest.raises(UsageError, match="goal name or three finite numbers"):
            parse_goal(bad, INFO, "s")
    with pytest.raises(UsageError, match="names no goal"):
        parse_goal(None, {}, "s")


def test_plan_takes_a_goal_name_as_demo_does(tmp_path, capsys):
    """`plan --goal simple_nav` plans to the sidecar's point: the same path as `--goal X Y Z`."""
    goal = json.loads((ROOT / "scenes" / "apartment.json").read_text())["goals"]["simple_nav"]
    by_name, by_xyz = tmp_path / "name", tmp_path / "xyz"
    common = ["plan", "--scene", "apartment", "--max-iterations", "200", "--seed", "3"]
    rc = main(common + ["--goal", "simple_nav", "--out", str(by_name)])
    assert rc in (0, 1)  # 1: no path within 200 samples, the same answer either way
    assert main(common + ["--goal", *map(str, goal), "--out", str(by_xyz)]) == rc
    a = json.loads((by_name / "plan_apartment.json").read_text())
    b = json.loads((by_xyz / "plan_apartment.json").read_text())
    assert a["goal"] == goal and a["points"] == b["points"] and a["iterations"] == b["iterations"] == 200
    assert a["success"] == b["success"] == (rc == 0)
    assert main(common + ["--goal", "kitchen", "--out", str(by_name)]) == 2
    assert "simple_nav" in capsys.readouterr().err


# ---------------------------------------------------------------- the demo: reproducible, PNGs optional, fallback


def _summary(text: str) -> dict[str, str]:
    """The demo's summary lines by label, wall-clock figures removed."""
    out = {}
    for line in text.splitlines():
        label, _, rest = line.partition(" ")
        out[label] = re.sub(r"in [0-9.]+ s$", "", rest.strip())
    out.pop("wall", None)
    out.pop("wrote", None)  # the output folder differs
    return out


def test_demo_and_plan_default_to_the_iteration_budget():
    for cmd in (["demo"], ["plan", "--scene", "apartment"]):
        args = build_parser().parse_args(cmd)
        assert args.time_budget is None and args.max_iterations is None  # RRTStar: default_max_iterations


@pytest.mark.slow
def test_default_demo_does_not_depend_on_the_clock(tmp_path, capsys, monkeypatch):
    """With the default (iteration) budget the demo gives the same plan and episode even when
    the clock runs 1000 times faster (a loaded machine): no time budget cuts the search short."""
    argv = ["demo", "--scene", "apartment", "--motion", "teleport", "--no-video", "--speed", "1.0",
            "--time-step", "1.0"]
    assert main(argv + ["--out", str(tmp_path / "a")]) == 0
    first = _summary(capsys.readouterr().out)
    from armp_nav.planning import RRTStarConfig

    assert f"{RRTStarConfig().default_max_iterations} samples" in first["plan"]
    real = time.perf_counter
    monkeypatch.setattr(time, "perf_counter", lambda: 1000.0 * real())
    assert main(argv + ["--out", str(tmp_path / "b")]) == 0
    second = _summary(capsys.readouterr().out)
    assert first == second


def test_demo_pngs_are_optional_and_auto_fallback_is_loud(tmp_path, capsys):
    """No --png: a video and a contact sheet but no frames/ folder.  --motion auto with a model
    that does not load walks with teleport and says so on stderr and in the summary.  stderr
    is no terminal here (captured): the progress bar stays silent."""
    out = tmp_path / "demo"
    rc = main(["demo", "--scene", "obstacle_corridor", "--motion", "auto", "--model", str(tmp_path / "none.pt"),
               "--width", "32", "--height", "32", "--speed", "1.0", "--time-step", "1.0", "--max-iterations", "300",
               "--out", str(out)])
    cap = capsys.readouterr()
    assert rc == 0, cap.out + cap.err
    assert "armp-nav: warning: ARMP is not available" in cap.err and "falls back to teleport" in cap.err
    assert "fallback     ARMP is not available" in cap.out and "motion teleport" in cap.out
    assert (out / "demo.mp4").is_file() and (out / "demo_contact_sheet.png").is_file()
    assert not (out / "frames").exists()
    assert "demo (teleport)" not in cap.err and "\r" not in cap.err  # no tqdm bar in a log


def test_demo_armp_with_a_missing_model_fails_cleanly(tmp_path, capsys):
    rc = main(["demo", "--scene", "obstacle_corridor", "--model", str(tmp_path / "none.pt"), "--no-video",
               "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 1 and "Traceback" not in err
    assert err.strip().startswith("armp-nav: error: ") and "none.pt" in err


def test_demo_png_needs_video(tmp_path, capsys):
    assert main(["demo", "--png", "--no-video", "--out", str(tmp_path)]) == 2
    assert "--png" in capsys.readouterr().err


# ---------------------------------------------------------------- episode files work from any folder


def test_episodes_store_a_scene_id_that_works_from_another_folder(tmp_path, monkeypatch, capsys):
    import trimesh

    from armp_nav.scenes import to_y_up
    from armp_nav.sim import episodes as ep

    work, other = tmp_path / "work", tmp_path / "elsewhere"
    (work / "meshes").mkdir(parents=True)
    other.mkdir()
    floor = trimesh.creation.box(extents=(6.0, 4.0, 0.1))
    floor.apply_translation((3.0, 2.0, -0.05))
    to_y_up(trimesh.Scene(floor)).export(str(work / "meshes" / "room.glb"), file_type="glb")
    monkeypatch.chdir(work)
    assert main(["episodes", "--scene", "meshes/room.glb", "--num", "3", "--near", "1.0", "--far", "5.0",
                 "--out", "room.json.gz"]) == 0
    eps = ep.read(work / "room.json.gz")
    want = str((work / "meshes" / "room.glb").resolve())
    assert {e.scene_id for e in eps} == {want} and Path(want).is_absolute()
    monkeypatch.chdir(other)
    rc = main(["benchmark", "nav", "--episodes", str(work / "room.json.gz"), "--motion", "teleport", "--limit", "1",
               "--no-feasibility", "--quiet"])
    assert rc == 0, capsys.readouterr().err


def test_episodes_of_a_shipped_scene_keep_its_name():
    from armp_nav import scenes
    from armp_nav.cli.episodes import scene_id

    assert scene_id("apartment") == "apartment"
    shipped = Path(scenes.SCENES_DIR) / "apartment.glb"
    assert shipped.is_file() and scene_id(str(shipped)) == "apartment"
    assert scene_id(os.path.relpath(shipped)) == "apartment"


# ---------------------------------------------------------------- README and CI agree


def test_ci_runs_the_readme_install_and_test_commands():
    readme = (ROOT / "README.md").read_text()
    quick = readme.split("## Quickstart", 1)[1].split("```bash", 1)[1].split("```", 1)[0]
    install = re.search(r'pip install torch==[\d.]+ && (pip install -e "[^"]+")', quick)
    test = re.search(r"^(python -m pytest[^#\n]*?)\s+#", quick, re.M)
    assert install and test, quick
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert install.group(1) in ci and test.group(1).strip() in ci
    assert re.search(r"pip install torch==[\d.]+", quick).group(0) in ci


def test_demo_auto_with_a_broken_model_fails_instead_of_teleporting(tmp_path, capsys):
    """--motion auto falls back only when ARMP is absent (no model file, no dependency): a model
    file that exists but does not load is an error, never a reason to teleport."""
    bad = tmp_path / "broken.safetensors"
    bad.write_bytes(b"not a model at all")
    rc = main(["demo", "--scene", "obstacle_corridor", "--motion", "auto", "--model", str(bad), "--no-video",
               "--out", str(tmp_path / "out")])
    cap = capsys.readouterr()
    assert rc == 1 and "broken.safetensors" in cap.err and "falls back to teleport" not in cap.err
