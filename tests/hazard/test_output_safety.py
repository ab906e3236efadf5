"""A user's files are never lost: output folders, unwritable outputs, interrupts, the memory refusal, honest notes.

Each case is run as a careless user would, through the command line where that is what a user types.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import hazard_scenes as hs
import pytest

from hazard import cli
from hazard.common.errors import HazardInputError
from hazard.common.interrupts import RunInterrupted, interruption
from hazard.pipeline.outdir import MARKER, check_output_folder, read_marker

_cli = hs.run_cli


def _tree(folder):
    """Every file under ``folder`` with its bytes, to compare before and after."""
    out = {}
    for root, _, files in os.walk(folder):
        for f in files:
            p = os.path.join(root, f)
            with open(p, "rb") as fh:
                out[os.path.relpath(p, folder)] = fh.read()
    return out


def test_out_dot_in_the_scene_folder_keeps_every_file(tmp_path):
    scene = hs.write_scene(tmp_path)
    (tmp_path / "README.md").write_text("my notes")
    before = _tree(tmp_path)
    p = _cli("run", str(scene), "--out", ".", "--quiet", cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    assert "holds files debrisflow did not write" in p.stderr and "--overwrite" in p.stderr
    assert "Traceback" not in p.stderr
    assert _tree(tmp_path) == before


def test_out_non_empty_folder_and_existing_file_are_refused(tmp_path):
    scene = hs.write_scene(tmp_path)
    user = tmp_path / "userdir"
    user.mkdir()
    (user / "notes.txt").write_text("keep me")
    (user / "dtm.tif").write_bytes(b"not really a tif")
    p = _cli("run", str(scene), "--out", str(user), "--quiet")
    assert p.returncode == 2 and "notes.txt" in p.stderr and "nothing was written" in p.stderr
    assert sorted(os.listdir(user)) == ["dtm.tif", "notes.txt"]
    afile = tmp_path / "afile"
    afile.write_text("a file")
    p = _cli("run", str(scene), "--out", str(afile), "--quiet")
    assert p.returncode == 2 and "is an existing file" in p.stderr
    assert afile.read_text() == "a file"
    assert not [n for n in os.listdir(tmp_path) if n.startswith(".afile")]


def test_own_folder_is_rewritten_and_overwrite_keeps_user_files(tmp_path):
    scene = hs.write_scene(tmp_path)
    out = tmp_path / "result"
    p = _cli("run", str(scene), "--out", str(out), "--quiet")
    assert p.returncode == 0, p.stderr
    marker = read_marker(out)
    assert marker["kind"] == "run" and "hazard.nc" in marker["files"] and "summary.json" in marker["files"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["output_dir"] == str(out)
    # the same folder again: only its own outputs, no --overwrite needed
    p = _cli("run", str(scene), "--out", str(out), "--quiet")
    assert p.returncode == 0, p.stderr
    # a user's file put there since: refused again unless --overwrite, and then the file stays
    (out / "my_notes.txt").write_text("mine")
    p = _cli("run", str(scene), "--out", str(out), "--quiet")
    assert p.returncode == 2 and "my_notes.txt" in p.stderr
    p = _cli("run", str(scene), "--out", str(out), "--quiet", "--overwrite")
    assert p.returncode == 0, p.stderr
    assert (out / "my_notes.txt").read_text() == "mine"
    # --overwrite writes beside user files, but a name clash with a file it did not write is still refused
    user = tmp_path / "shared"
    user.mkdir()
    (user / "notes.txt").write_text("keep me")
    p = _cli("run", str(scene), "--out", str(user), "--quiet", "--overwrite")
    assert p.returncode == 0, p.stderr
    assert (user / "notes.txt").read_text() == "keep me" and (user / "hazard.nc").exists()
    clash = tmp_path / "clash"
    clash.mkdir()
    (clash / "hazard.nc").write_text("a user's own file")
    p = _cli("run", str(scene), "--out", str(clash), "--quiet", "--overwrite")
    assert p.returncode == 2 and "hazard.nc" in p.stderr and "not written by debrisflow" in p.stderr
    assert (clash / "hazard.nc").read_text() == "a user's own file"


def test_stale_own_files_go_only_when_the_marker_lists_them(tmp_path):
    out = tmp_path / "o"
    folder = check_output_folder(out)
    stage = folder.staging()
    for name in ("a.nc", "b.tif"):
        (stage / name).write_text(name)
    folder.commit(stage, ["a.nc", "b.tif"])
    (out / "user.txt").write_text("u")
    again = check_output_folder(out, overwrite=True)  # user.txt is not its own
    assert sorted(again.own_files) == ["a.nc", "b.tif"]
    stage = again.staging()
    (stage / "a.nc").write_text("new")
    again.commit(stage, ["a.nc"])
    assert sorted(os.listdir(out)) == sorted([MARKER, "a.nc", "user.txt"])
    assert (out / "a.nc").read_text() == "new"


def test_unwritable_output_is_refused_before_the_run(tmp_path):
    scene = hs.write_scene(tmp_path)
    target = _unwritable(tmp_path) / "out"
    with pytest.raises(HazardInputError, match="cannot be written"):
        check_output_folder(target)
    p = _cli("run", str(scene), "--out", str(target), "--quiet")
    assert p.returncode == 2 and "cannot be written" in p.stderr and "nothing was run" in p.stderr
    assert "Traceback" not in p.stderr


def _unwritable(tmp_path):
    """A folder nothing can be written into: a read-only one for a normal user; for root, who writes through
    permission bits, /proc/self, which refuses new files as a read-only mount does."""
    if os.geteuid() == 0:
        return type(tmp_path)("/proc/self")
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    return locked


def test_memory_estimate_refuses_a_40_million_node_scene(tmp_path):
    import psutil

    scene = hs.write_scene(tmp_path)
    text = scene.read_text()
    scene.write_text(text.replace("node_spacing = 3.0", "node_spacing = 0.0058"))
    # 40 M one-phase nodes need about 25 GB; on a machine with more free memory than that, refuse at 16 GB so the
    # test never starts the run it is about
    extra = ["--memory-limit", "16G"] if psutil.virtual_memory().available > 24 * 2 ** 30 else []
    p = _cli("run", str(scene), "--out", str(tmp_path / "big"), "--quiet", *extra, timeout=120)
    assert p.returncode == 2, p.stdout + p.stderr
    assert "of memory" in p.stderr and "node_spacing" in p.stderr and "nothing was run" in p.stderr
    count = int(p.stderr.split("about ")[1].split(" nodes")[0].replace(",", ""))
    assert 38e6 < count < 43e6  # 40 m x 30 m release at 5.8 mm on the hexagonal lattice: 41.2 M
    assert not (tmp_path / "big").exists()
    # an explicit limit refuses a modest scene too
    p = _cli("run", str(scene), "--out", str(tmp_path / "small"), "--quiet", "--memory-limit", "1k",
             "--node-spacing", "3")
    assert p.returncode == 2 and "more than the memory limit (1.0 kB)" in p.stderr


def test_estimate_is_printed_before_the_run(tmp_path):
    scene = hs.write_scene(tmp_path)
    p = _cli("run", str(scene), "--out", str(tmp_path / "o"), "--quiet")
    assert p.returncode == 0, p.stderr
    line = next(ln for ln in p.stdout.splitlines() if "estimate:" in ln)
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    est = int(line.split("estimate: ")[1].split(" nodes")[0].replace(",", ""))
    # the estimate from the plan area is within a few per cent of the nodes seeded
    assert abs(est - summary["nodes"]["count"]) <= 0.1 * summary["nodes"]["count"]


def test_interruption_is_found_behind_the_kernels_system_error():
    stop = RunInterrupted("SIGTERM")
    try:
        try:
            raise stop
        except RunInterrupted as e:
            raise SystemError("CPUDispatcher(<function advance>) returned a result with an exception set") from e
    except SystemError as wrapped:
        assert interruption(wrapped) is stop
    assert interruption(ValueError("x")) is None


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_ends_a_run_in_one_line_and_keeps_the_earlier_outputs(tmp_path, sig):
    scene = hs.write_scene(tmp_path)
    scene.write_text(scene.read_text().replace("end_time = 25.0", "end_time = 100000.0")
                     .replace("[run]", "[run]\nstop_at_rest = false"))
    out = tmp_path / "result"
    out.mkdir()
    check_output_folder(out).mark(["hazard.nc"])
    (out / "hazard.nc").write_text("an earlier run's maps")
    before = _tree(out)
    proc = subprocess.Popen([sys.executable, "-m", "hazard.cli", "run", str(scene), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for_progress(proc)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    last = [ln for ln in stderr.strip().splitlines() if ln.strip()][-1]
    assert last.startswith(f"interrupted ({signal.Signals(sig).name})") and "nothing was written" in last
    assert "Traceback" not in stderr and "SystemError" not in stderr
    assert _tree(out) == before


def _wait_for_progress(proc, timeout=300):  # a log gets a progress line at least every 30 s
    """Block until the run prints its progress bar past t = 0 (the solver is stepping)."""
    fd = proc.stderr.fileno()
    os.set_blocking(fd, False)
    seen = b""
    t0 = time.time()
    try:
        while time.time() - t0 < timeout:
            try:
                chunk = os.read(fd, 65536)
            except BlockingIOError:
                chunk = b""
            seen += chunk or b""
            lines = [ln for ln in seen.replace(b"\r", b"\n").split(b"\n") if ln.strip()]
            bar = lines[-1] if lines else b""  # a terminal's bar redrawn in place, or a log's last line
            if b"/ 100000 s" in bar and b"t =     0.0" not in bar:
                return
            if proc.poll() is not None:
                raise AssertionError(f"the run ended before it could be interrupted: {seen!r}")
            time.sleep(0.2)
        raise AssertionError(f"no progress within {timeout} s: {seen!r}")
    finally:
        os.set_blocking(fd, True)


def test_summary_notes_say_what_a_reader_must_know(tmp_path):
    scene = hs.write_scene(tmp_path)
    # 4 s on a 25° slope: still moving; the path ends at 395 m of the 400 m DTM
    scene.write_text(scene.read_text().replace("end_time = 25.0", "end_time = 4.0"))
    p = _cli("run", str(scene), "--out", str(tmp_path / "o"), "--quiet")
    assert p.returncode == 0, p.stderr
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    moving = [n for n in summary["notes"] if "still moving" in n]
    assert moving and "deposit_height" in moving[0] and "end_time" in moving[0]
    assert "note: still moving at the end time" in p.stdout
    import xarray as xr

    with xr.open_dataset(tmp_path / "o" / "hazard.nc") as ds:
        assert "NOT a final deposit" in ds["deposit_height"].attrs["comment"]


def test_summary_notes_flow_leaving_the_dtm_and_past_the_path(tmp_path):
    import geopandas as gpd
    import numpy as np

    scene = hs.write_scene(tmp_path)
    # a 35° chute cut off 300 m down, with a path line that ends 150 m down: the flow runs past both
    scene.write_text(scene.read_text().replace("friction_angle = 18.0", "friction_angle = 5.0")
                     .replace("end_time = 25.0", "end_time = 40.0"))
    dtm = hs.plane_dtm().isel(x=slice(0, 60))
    dtm = dtm.copy(data=np.tile(1500.0 - np.tan(np.radians(35.0)) * (dtm.x.values - hs.X0), (dtm.y.size, 1)))
    hs.write_dtm(tmp_path / "dtm.tif", dtm)
    gpd.GeoDataFrame(geometry=[hs.line(30.0, 75.0, 150.0, 75.0)], crs=hs.CRS).to_file(tmp_path / "layers.gpkg",
                                                                                      layer="path")
    gpd.GeoDataFrame({"name": ["upper"]}, geometry=[hs.line(120.0, 10.0, 120.0, 140.0)], crs=hs.CRS).to_file(
        tmp_path / "layers.gpkg", layer="checkpoints")
    p = _cli("run", str(scene), "--out", str(tmp_path / "o"), "--quiet")
    assert p.returncode == 0, p.stderr
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    notes = " | ".join(summary["notes"])
    assert summary["volumes_m3"]["left_terrain"] > 0
    assert "flow left the DTM" in notes and "flow at the DTM's edge" in notes and "flow past the path's end" in notes
    assert "note:" in p.stdout and "left the DTM" in p.stdout


def test_run_scene_api_refuses_a_foreign_folder(tmp_path):
    import hazard

    scene_file = hs.write_scene(tmp_path)
    scene = hazard.Scene.from_toml(scene_file)
    with pytest.raises(HazardInputError, match="did not write"):
        hazard.run_scene(scene, out_dir=tmp_path)
    assert not (tmp_path / "hazard.nc").exists()


def test_cli_main_maps_an_interrupt_to_130(monkeypatch, tmp_path, capsys):
    scene = hs.write_scene(tmp_path)

    def interrupted(*a, **k):
        raise RunInterrupted("SIGINT")

    monkeypatch.setattr("hazard.pipeline.run.run_prepared", interrupted)
    assert cli.main(["run", str(scene), "--out", str(tmp_path / "o"), "--quiet"]) == 130
    err = capsys.readouterr().err
    assert err.strip().splitlines()[-1].startswith("interrupted (SIGINT): the run stopped and nothing was written")
    assert not (tmp_path / "o").exists()


ENSEMBLE_SCENE = hs.saturated_scene()


# Ctrl-C at a fixed point: the ensemble's process sends itself SIGINT right after it has written the first finished
# scenario into its index, while the others are pending (no race between a watcher and the run).
_INTERRUPT_AFTER_FIRST = """
import os, signal, sys
import hazard.studies.ensemble as ens
from hazard.cli import main

write = ens.write_index

def write_then_interrupt(path, index):
    write(path, index)
    if any(r.get("status") == "ok" for r in index["scenarios"].values()):
        ens.write_index = write
        os.kill(os.getpid(), signal.SIGINT)

ens.write_index = write_then_interrupt
sys.exit(main(sys.argv[1:]))
"""


def test_ctrl_c_on_an_ensemble_keeps_finished_scenarios_and_says_how_to_resume(tmp_path):
    scene = hs.write_scene(tmp_path, ENSEMBLE_SCENE)
    out = tmp_path / "store"
    cli_args = ["ensemble", str(scene), "--stations", "150,170,190,210", "--threads", "--workers", "1", "--out",
                str(out)]
    args = [sys.executable, "-m", "hazard.cli", *cli_args]
    proc = subprocess.run([sys.executable, "-c", _INTERRUPT_AFTER_FIRST, *cli_args], capture_output=True, text=True, check=False,
                          timeout=600)
    stderr = proc.stderr
    index = out / "index.json"
    assert proc.returncode == 130, stderr
    last = [ln for ln in stderr.strip().splitlines() if ln.strip()][-1]
    assert last == (f"interrupted (SIGINT): finished scenarios are kept in {out}; run the same command again to "
                    "resume the rest")
    assert "Traceback" not in stderr
    kept = json.loads(index.read_text())["scenarios"]
    assert 1 <= sum(r["status"] == "ok" for r in kept.values()) < 5  # interrupted with scenarios still to run
    again = subprocess.run(args, capture_output=True, text=True, timeout=600, check=False)
    assert again.returncode == 0, again.stderr
    assert "resuming:" in again.stderr and "already done" in again.stderr
    # 25 s on the plane does not bring the flow to rest: the ensemble says so under its ranking
    assert "  note: 5 of 5 scenarios: still moving at the end time" in again.stdout


def test_a_signal_during_the_final_renames_waits_until_they_are_done(tmp_path):
    from hazard.common.interrupts import handled

    out = tmp_path / "o"
    folder = check_output_folder(out)
    stage = folder.staging()
    names = [f"f{k}.nc" for k in range(20)]
    for name in names:
        (stage / name).write_text(name)
    real_replace = os.replace
    calls = []

    def replace_and_interrupt(src, dst):
        calls.append(dst)
        if len(calls) == 3:
            os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C half-way through moving the files into place
        real_replace(src, dst)

    with handled():
        os.replace = replace_and_interrupt
        try:
            with pytest.raises(RunInterrupted) as caught:
                folder.commit(stage, names)
        finally:
            os.replace = real_replace
    assert caught.value.committed
    assert sorted(read_marker(out)["files"]) == sorted(names)
    assert all((out / n).read_text() == n for n in names)
