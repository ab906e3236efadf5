"""The demo from any install: the Kot scene and the core demo's terrain ship inside the packages (package data),
so a plain ``pip install .`` (or a wheel) runs ``debrisflow demo`` in any folder, not only an editable install.

The packages are built as an install copies them (setuptools' ``build_py``, the step a wheel is made of, into a
temporary folder: a few seconds), and the demo's scene is resolved from that copy, in another working folder.
"""

from __future__ import annotations

import subprocess
import sys
import tomllib
from fnmatch import fnmatch
from pathlib import Path, PurePosixPath

import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_every_data_file_is_package_data():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    globs = config["package-data"]
    for package in ("hazard", "debrisflow"):
        files = [p for p in (ROOT / package / "data").rglob("*") if p.is_file() and "__pycache__" not in p.parts]
        assert files, package
        for f in files:
            rel = f.relative_to(ROOT / package).as_posix()
            # setuptools' globs: "*" stays within one folder
            assert any(len(PurePosixPath(g).parts) == len(PurePosixPath(rel).parts) and fnmatch(rel, g)
                       for g in globs[package]), \
                f"{package}/{rel} is not package data: a non-editable install would miss it"
    assert not (ROOT / "data").exists(), "one copy of the data: inside the packages"


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The packages as an install lays them out (only what setuptools copies)."""
    tmp = tmp_path_factory.mktemp("build")
    p = subprocess.run([sys.executable, "-c", "from setuptools import setup; setup()", "-q", "egg_info",
                        "--egg-base", str(tmp), "build_py", "--build-lib", str(tmp / "lib")],
                       cwd=ROOT, capture_output=True, text=True, check=False)
    assert p.returncode == 0, p.stderr
    return tmp / "lib"


def test_the_demo_scene_resolves_from_the_installed_package_data(built, tmp_path):
    code = ("import hazard.scene.demo, debrisflow.demo; from hazard import Scene; "
            "s = Scene.from_toml(hazard.scene.demo.scene_path()); "
            "print(hazard.scene.demo.data_dir()); print(s.dtm.path); print(debrisflow.demo.data_dir())")
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=False,
                       env={"PYTHONPATH": str(built), "PATH": "/usr/bin:/bin"})
    assert p.returncode == 0, p.stderr
    kot, dtm, core = p.stdout.split()
    assert Path(kot) == built / "hazard" / "data" / "kot" and Path(dtm) == Path(kot) / "dtm.tif"
    assert Path(core) == built / "debrisflow" / "data"
    shipped = {f.name for f in (ROOT / "hazard" / "data" / "kot").iterdir() if f.is_file()}
    assert {f.name for f in Path(kot).iterdir()} == shipped
