"""The wheel's contents: every package folder listed in pyproject, the shipped scenes and
the model found from an installed copy with no checkout around."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _pyproject() -> dict:
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    with open(ROOT / "pyproject.toml", "rb") as fh:
        return tomllib.load(fh)


def test_listed_packages_are_the_package_folders():
    """setuptools' packages.find cannot see ``armp_nav._scenes`` (a package-dir mapping), so
    pyproject lists the packages: a package folder missing from the list would be missing
    from the wheel without a word."""
    tool = _pyproject()["tool"]["setuptools"]
    mapped = tool.get("package-dir", {})
    assert mapped == {"armp_nav._scenes": "scenes"}
    in_tree = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for top in ("armp_nav", "navmesh")
        for p in (ROOT / top).rglob("__init__.py")
        if "__pycache__" not in p.parts
    }
    assert set(tool["packages"]) == in_tree | set(mapped)
    assert (ROOT / "scenes" / "__init__.py").is_file()
    data = tool["package-data"]["armp_nav._scenes"]
    shipped = {p for p in (ROOT / "scenes").rglob("*") if p.is_file() and p.suffix != ".py" and "__pycache__" not in p.parts}
    matched = {p for pattern in data for p in (ROOT / "scenes").glob(pattern)}
    assert shipped and shipped == matched  # every shipped file is package data


@pytest.mark.slow
def test_installed_wheel_finds_scenes_and_model(tmp_path):
    """Build the wheel, ``pip install --target`` it (the layout ``--user`` gives: not under
    ``sys.prefix``) and load every shipped scene and the model from a folder with no checkout."""
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                    "-w", str(wheels), str(ROOT)], check=True, capture_output=True, cwd=tmp_path)
    target = tmp_path / "target"
    (whl,) = wheels.glob("armp_nav-*.whl")
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(whl)],
                   check=True, capture_output=True, cwd=tmp_path)
    code = (
        "import armp_nav, pathlib\n"
        "s = armp_nav.scenes\n"
        "print(pathlib.Path(armp_nav.__file__).parent)\n"
        "print(s.SCENES_DIR)\n"
        "for n in s.SHIPPED_SCENES:\n"
        "    assert s.resolve(n).is_file() and (s.SCENES_DIR / f'{n}.navmesh').is_file(), n\n"
        "    assert s.load_info(n)['name'] == n and len(s.load(n).geometry) > 0, n\n"
        "print(len(list((s.SCENES_DIR / 'episodes').glob('*/*.json.gz'))))\n"
        "from armp_nav.motion.planner import SHIPPED_MODEL\n"
        "print(pathlib.Path(SHIPPED_MODEL).is_file())\n"
    )
    run = tmp_path / "elsewhere"
    run.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "ARMP_NAV_SCENES_DIR")}
    env["PYTHONPATH"] = str(target)
    res = subprocess.run([sys.executable, "-c", code], cwd=run, env=env, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    pkg, scenes_dir, n_episode_files, model = res.stdout.splitlines()
    assert Path(pkg) == target / "armp_nav"
    assert Path(scenes_dir) == target / "armp_nav" / "_scenes"
    assert int(n_episode_files) == len(list((ROOT / "scenes" / "episodes").glob("*/*.json.gz")))
    assert model == "True"
