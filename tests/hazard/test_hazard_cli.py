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


_cli = hs.run_cli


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
    module = types.ModuleType("hazard.studies.ensemble")
    module.__spec__ = importlib.machinery.ModuleSpec("hazard.studies.ensemble", loader=None)

    def add_parser(subparsers):
        e = subparsers.add_parser("ensemble", help="screen-placement ensembles")
        e.add_argument("--members", type=int, default=2)

    module.add_parser = add_parser
    module.main = lambda args: 7 if args.members == 3 else 0
    monkeypatch.setitem(sys.modules, "hazard.studies.ensemble", module)
    assert cli.main(["ensemble", "--members", "3"]) == 7


def test_entry_point_is_the_hazard_cli():
    import tomllib
    from pathlib import Path

    project = tomllib.loads((Path(__file__).resolve().parents[2] / "pyproject.toml").read_text())
    assert project["project"]["scripts"]["debrisflow"] == "hazard.cli:main"
    assert any(d.startswith("matplotlib") for d in project["project"]["dependencies"])


def test_kot_demo_writes_georeferenced_maps_a_user_can_open(kot_demo):
    import rioxarray
    import xarray as xr

    p, out = kot_demo
    assert p.returncode == 0, p.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["release"]["volume_m3"] == pytest.approx(summary["release"]["expected_volume_m3"], rel=0.01)
    assert len(summary["screens"]) == 2 and len(summary["checkpoints"]) == 1
    assert summary["output_dir"] == str(out)
    # opened as a user opens them, without decode_coords: the Tyrol DTM's CRS
    with xr.open_dataset(out / "hazard.nc") as ds:
        assert ds.rio.crs == "EPSG:31287" and ds["max_flow_height"].rio.crs == "EPSG:31287"
    with rioxarray.open_rasterio(out / "max_flow_height.tif") as tif:
        assert tif.rio.crs == "EPSG:31287"


def test_kot_demo_runs_until_the_flow_has_stopped(kot_demo):
    """The demo's maps are of a deposit: the run ends by the energy criterion well before its end time, with a
    sliver of the volume still creeping and its fastest node a small fraction of the peak speed, and no note
    that the flow was still moving (a run cut at 150 s had 35 % of the volume moving, the fastest at 9.2 m/s)."""
    import xarray as xr

    p, out = kot_demo
    assert p.returncode == 0, p.stderr
    summary = json.loads((out / "summary.json").read_text())
    run, v = summary["run"], summary["volumes_m3"]
    assert run["status"] == "kinetic energy below threshold"
    assert run["simulated_time_s"] < 0.9 * run["end_time_s"]
    assert run["moving_volume_at_end_m3"] < 0.05 * v["final"]  # 3.8 % measured
    assert run["max_speed_at_end_m_s"] < 0.05 * summary["peaks"]["max_flow_speed_m_s"]
    assert not any(n.startswith("still moving") for n in summary["notes"])
    assert any(n.startswith("practically at rest: ") for n in summary["notes"])
    with xr.open_dataset(out / "hazard.nc") as ds:
        assert "NOT a final deposit" not in ds["deposit_height"].attrs.get("comment", "")
        assert "still_moving_at_end" not in ds.attrs


def test_solver_failure_exits_1(tmp_path, monkeypatch, capsys):
    import debrisflow
    import hazard.pipeline.run

    def fail(scene, out_dir=None, progress=False, **options):
        raise debrisflow.SolverError("non-finite state at t = 12.5 s, step 900, near x = 1.0, y = 2.0 m")

    monkeypatch.setattr(hazard.pipeline.run, "run_scene", fail)
    assert cli.main(["run", str(hs.write_scene(tmp_path)), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "solver failure: non-finite state at t = 12.5 s" in err
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------ issue 11, point 10
def test_version_is_the_package_version(capsys):
    import importlib.metadata

    import debrisflow

    with pytest.raises(SystemExit) as e:
        cli.main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out == f"debrisflow {debrisflow.__version__}\n"
    assert importlib.metadata.version("debrisflow") == debrisflow.__version__  # pyproject and the package agree


def test_help_shows_defaults_examples_and_the_output_rules(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["--help"])
    out = capsys.readouterr().out
    assert e.value.code == 0
    assert "--version" in out and "examples:\n  debrisflow demo" in out and "exit codes: 0 done, 2 bad input" in out
    assert "ensemble            rank placements of screens and dams" in out
    with pytest.raises(SystemExit):
        cli.main(["run", "--help"])
    out = " ".join(capsys.readouterr().out.split())  # argparse wraps to the terminal's width
    assert "--node-spacing M spacing of the release's node lattice, m, > 0; overrides the scene's [run] " \
           "node_spacing" in out
    assert "--out DIR output folder, relative to the working directory (default: the scene's [output] dir, " \
           "relative to the scene file)" in out
    assert "which, like every path in a scene file, is relative to the scene file's folder" in out
    assert "summary.json records the absolute folder the files were written to (output_dir)" in out
    with pytest.raises(SystemExit):
        cli.main(["demo", "--help"])
    assert "(default: debrisflow-out)" in " ".join(capsys.readouterr().out.split())


@pytest.mark.parametrize("argv", [["--help"], ["run", "--help"], ["demo", "--help"], ["--version"]])
def test_help_and_version_import_neither_the_core_nor_the_gis_stack(argv):
    code = ("import sys\nfrom hazard import cli\ntry:\n    cli.main(%r)\nexcept SystemExit:\n    pass\n"
            "print(sorted(m for m in ('numba', 'numpy', 'xarray', 'dask', 'geopandas', 'debrisflow', "
            "'hazard.studies.ensemble', 'hazard.scene.scene') if m in sys.modules), file=sys.stderr)" % argv)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert p.returncode == 0, p.stderr
    assert p.stderr.strip().splitlines()[-1] == "[]"


def test_plugin_help_matches_the_plugin_own():
    import argparse

    from hazard.studies import ensemble

    parser = cli.build_parser({"ensemble": ensemble})
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {a.dest: a.help for a in sub._choices_actions}
    assert helps["ensemble"] == cli.PLUGIN_HELP["ensemble"]


@pytest.mark.parametrize("option, value, words", [
    ("--node-spacing", "0", "command line: --node-spacing: must be > 0, got 0.0; give spacing of the release's"),
    ("--node-spacing", "-2", "command line: --node-spacing: must be > 0, got -2.0"),
    ("--end-time", "-5", "command line: --end-time: must be > 0, got -5.0; give simulated time at which the run "
                         "ends (earlier if the flow comes to rest) (s)"),
    ("--end-time", "nan", "command line: --end-time: is NaN"),
])
def test_overrides_are_checked_like_scene_keys(tmp_path, capsys, option, value, words):
    out = tmp_path / "o"
    assert cli.main(["run", str(hs.write_scene(tmp_path)), "--out", str(out), option, value, "--quiet"]) == 2
    assert words in capsys.readouterr().err
    assert not out.exists()


def test_overrides_and_the_output_folder_are_recorded(tmp_path, monkeypatch, capsys):
    from hazard import Scene

    sub = tmp_path / "scenes"
    sub.mkdir()
    scene_file = hs.write_scene(sub)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    # --out is relative to the working directory; the overrides change the run and the scene's hash.
    assert cli.main(["run", str(scene_file), "--out", "rel", "--node-spacing", "4", "--end-time", "3",
                     "--quiet"]) == 0
    summary = json.loads((work / "rel" / "summary.json").read_text())
    assert summary["output_dir"] == str(work / "rel")
    assert summary["scene_content"]["output"]["dir"] == str(work / "rel")
    assert summary["nodes"]["spacing_m"] == 4.0 and summary["run"]["end_time_s"] == 3.0
    assert summary["scene_content"]["run"]["node_spacing"] == 4.0
    assert summary["scene_content"]["run"]["end_time"] == 3.0
    original = Scene.from_toml(scene_file)
    assert summary["scene_hash"] == original.replace(run_node_spacing=4.0, run_end_time=3.0).hash()
    assert summary["scene_hash"] != original.hash()
    # without --out: the scene's [output] dir, relative to the scene file, not to the working directory
    assert cli.main(["run", str(scene_file), "--end-time", "1", "--quiet"]) == 0
    assert not (work / "out").exists()
    summary = json.loads((sub / "out" / "summary.json").read_text())
    assert summary["output_dir"] == str(sub / "out") == summary["scene_content"]["output"]["dir"]
    assert summary["nodes"]["spacing_m"] == 3.0  # the scene's own
    capsys.readouterr()
