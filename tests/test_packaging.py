"""The built wheel, installed outside the repository, is the whole tool.

Builds the wheel, installs it (without dependencies, which come from the test
environment through a ``.pth`` line) into a fresh virtual environment, and runs the
commands a new user would, from an empty folder that holds an ``analysis.py`` (a common
module name that must not shadow anything).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(bin folder of a fresh venv with the wheel installed, the wheel's path)."""
    root = tmp_path_factory.mktemp("wheel")
    # Build from a copy: setuptools' build/ folder would otherwise keep stale modules
    # between builds in the repository, and the wheel would ship them.
    source = root / "source"
    shutil.copytree(REPO, source, ignore=shutil.ignore_patterns(
        ".git", ".venv", ".venv-*", "build", "out", "*.egg-info", "__pycache__", ".*_cache"))
    dist = root / "dist"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(dist), str(source)],
        check=True, capture_output=True, cwd=root,
    )
    wheel = next(dist.glob("mi_gabor-*.whl"))
    venv = root / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    bindir = venv / "bin"
    site = Path(sysconfig.get_path("purelib", vars={"base": str(venv), "platbase": str(venv)}))
    # Dependencies (mitsuba, drjit, numpy, ...) from the test environment. A plain path
    # line: the test environment's own .pth files (its editable mi_gabor) are not run.
    (site / "deps.pth").write_text(sysconfig.get_path("purelib") + "\n")
    subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(bindir / "python"), "install", "-q",
         "--no-deps", "--no-index", str(wheel)],
        check=True, capture_output=True,
    )
    return bindir, wheel


def test_wheel_has_one_top_level_name_and_the_data(installed):
    _, wheel = installed
    names = zipfile.ZipFile(wheel).namelist()
    top = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert top == {"mi_gabor"}
    for needed in ("mi_gabor/scenes/plane.xml", "mi_gabor/scenes/examples/wood.png",
                   "mi_gabor/scenes/descriptors/wood.json", "mi_gabor/scenes/examples/README.md",
                   "mi_gabor/analysis/pipeline.py", "mi_gabor/comparisons/figure3.py",
                   "mi_gabor/export/gabor.py"):
        assert needed in names


def test_commands_work_from_any_folder(installed, tmp_path):
    bindir, _ = installed
    work = tmp_path / "elsewhere"
    work.mkdir()
    (work / "analysis.py").write_text("raise ImportError('the wrong analysis module')\n")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = f"{bindir}{os.pathsep}{env.get('PATH', '')}"

    def run(*argv: str) -> str:
        p = subprocess.run(list(argv), cwd=work, env=env, capture_output=True, text=True,
                           timeout=600)
        assert p.returncode == 0, f"{argv}: {p.stderr[-2000:]}"
        return p.stdout

    where = run(str(bindir / "python"), "-c", "import mi_gabor; print(mi_gabor.__file__)")
    assert str(REPO) not in where
    run("mi-gabor", "demo", "--out", "demo", "--spp", "1")
    assert (work / "demo" / "plane.png").stat().st_size > 0
    assert (work / "demo" / "wood.json").stat().st_size > 0
    run("mi-gabor", "figure", "2", "--out", "fig")
    assert list((work / "fig").glob("figure2*.png"))
    run("mi-gabor", "figure", "4", "--fast", "--out", "fig")
    assert list((work / "fig").glob("figure4*.png"))
    run("mi-gabor", "render", "plane", "-o", "plane.png", "--spp", "1", "-D", "res=32")
    assert (work / "plane.png").stat().st_size > 0
    run("mi-gabor", "scenes", "--copy", "myscenes")
    assert (work / "myscenes" / "plane.xml").is_file()
    run("mi-gabor", "render", "myscenes/plane.xml", "-o", "copy.png", "--spp", "1",
        "-D", "res=16")
    desc = run(str(bindir / "python"), "-c",
               "from mi_gabor import scenes; print(scenes.descriptor('wood'))").strip()
    out = run(str(bindir / "python"), "-m", "mi_gabor", "info", desc)
    assert "noises" in out
