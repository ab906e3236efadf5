"""The ``debrisflow`` command (hazard.cli): run, demo, the core's subcommands, exit codes, the ensemble hook."""

from __future__ import annotations

import importlib.machinery
import json
import subprocess
import sys
import types

import hazard_scenes as hs
import pytest

from hazard import cli


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "hazard.cli", *args], capture_output=True, text=True, cwd=cwd,
                          check=False)


def test_run_writes_outputs_and_prints_the_table(tmp_path):
    scene = hs.write_scene(tmp_path)
    out = tmp_path / "result"
    p = _cli("run", str(scene), "--out", str(out), "--quiet")
    assert p.returncode == 0, p.stderr
    assert "released" in p.stdout and "checkpoint upper" in p.stdout and "outputs written to" in p.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["nodes"]["count"] > 100
    assert {"hazard.nc", "max_flow_height.tif", "quicklook.png", "checkpoints.nc"} <= set(summary["files"])


def test_bad_input_exits_2_without_output(tmp_path):
    scene = hs.write_scene(tmp_path)
    scene.write_text(scene.read_text().replace("friction_angle = 18.0", "friction_angle = -18.0"))
    out = tmp_path / "result"
    p = _cli("run", str(scene), "--out", str(out))
    assert p.returncode == 2
    assert "scene.toml: [material] friction_angle" in p.stderr and "Traceback" not in p.stderr
    assert not out.exists()
    p = _cli("run", str(tmp_path / "nope.toml"))
    assert p.returncode == 2 and "cannot read the scene file" in p.stderr


def test_core_subcommands_are_delegated(tmp_path):
    p = _cli("verify", "--cases", "nonsense", "--csv", str(tmp_path / "x.csv"))
    assert p.returncode == 2 and "unknown case" in p.stderr
    p = _cli("--help")
    assert p.returncode == 0 and all(c in p.stdout for c in ("run", "demo", "verify", "bench"))


def test_ensemble_is_registered_when_importable(monkeypatch, capsys):
    module = types.ModuleType("hazard.ensemble")
    module.__spec__ = importlib.machinery.ModuleSpec("hazard.ensemble", loader=None)

    def add_parser(subparsers):
        e = subparsers.add_parser("ensemble", help="screen-placement ensembles")
        e.add_argument("--members", type=int, default=2)

    module.add_parser = add_parser
    module.main = lambda args: 7 if args.members == 3 else 0
    monkeypatch.setitem(sys.modules, "hazard.ensemble", module)
    assert cli.main(["ensemble", "--members", "3"]) == 7


def test_entry_point_is_the_hazard_cli():
    import tomllib
    from pathlib import Path

    project = tomllib.loads((Path(__file__).resolve().parent.parent / "pyproject.toml").read_text())
    assert project["project"]["scripts"]["debrisflow"] == "hazard.cli:main"
    assert any(d.startswith("matplotlib") for d in project["project"]["dependencies"])


@pytest.mark.slow
def test_kot_demo_runs_in_under_two_minutes(tmp_path):
    import time

    t0 = time.perf_counter()
    p = _cli("demo", "--out", str(tmp_path / "demo"), "--quiet")
    assert p.returncode == 0, p.stderr
    assert time.perf_counter() - t0 < 120.0
    summary = json.loads((tmp_path / "demo" / "summary.json").read_text())
    assert summary["release"]["volume_m3"] == pytest.approx(summary["release"]["expected_volume_m3"], rel=0.01)
    assert len(summary["screens"]) == 2 and len(summary["checkpoints"]) == 1


def test_solver_failure_exits_1(tmp_path, monkeypatch, capsys):
    import debrisflow
    import hazard.run

    def fail(scene, out_dir=None, progress=False):
        raise debrisflow.SolverError("non-finite state at t = 12.5 s, step 900, near x = 1.0, y = 2.0 m")

    monkeypatch.setattr(hazard.run, "run_scene", fail)
    assert cli.main(["run", str(hs.write_scene(tmp_path)), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "solver failure: non-finite state at t = 12.5 s" in err
    assert not (tmp_path / "o").exists()
