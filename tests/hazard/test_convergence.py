"""``debrisflow run SCENE --convergence`` (hazard.studies.convergence): the observed order and the error estimate on
hand-made numbers, and a two-level study of a small synthetic scene through the command line."""

from __future__ import annotations

import json
import math

import hazard_scenes as hs
import numpy as np
import pytest
import xarray as xr

from hazard.studies import convergence as cv

R = math.sqrt(2.0)


@pytest.mark.parametrize("order", [1.0, 2.0, 0.7, 3.5])
def test_richardson_recovers_a_clean_order_and_the_converged_value(order):
    exact, c = 120.0, -7.5
    values = [exact + c * h ** order for h in (1.0, R, 2.0)]  # finest first
    p, reason = cv.observed_order(values)
    assert p == pytest.approx(order, rel=1e-10) and reason == ""
    est = cv.error_estimate(values)
    assert est.method == "richardson"
    assert est.order == pytest.approx(order, rel=1e-10)
    assert est.extrapolated == pytest.approx(exact, rel=1e-12)
    assert est.error == pytest.approx(abs(c), rel=1e-10)  # the finest level's own error, C h1^p with h1 = 1


def test_a_sequence_that_is_not_monotone_gives_the_raw_difference():
    est = cv.error_estimate([10.0, 10.4, 10.1])
    assert est.method == "raw difference" and est.order is None and est.extrapolated is None
    assert est.error == pytest.approx(0.4) and est.reason == "not monotone"


@pytest.mark.parametrize("values, reason", [
    ([1.0, 1.001, 2.0], "outside"),          # p = 20: the coarse level is far off the asymptotic range
    ([1.0, 2.0, 2.1], "outside"),            # p < 0: the change grows with refinement
    ([1.0, 1.0, 2.0], "no change"),
])
def test_an_unclean_order_gives_the_raw_difference(values, reason):
    est = cv.error_estimate(values)
    assert est.method == "raw difference" and reason in est.reason
    assert est.error == pytest.approx(abs(values[1] - values[0]))


def test_two_levels_and_no_change():
    est = cv.error_estimate([3.0, 3.5])
    assert (est.method, est.error, est.reason) == ("raw difference", 0.5, "two levels")
    assert cv.error_estimate([2.0, 2.0, 2.0]) == cv.ErrorEstimate(0.0, "no change")
    assert cv.map_order([0.2, 0.4]) == (pytest.approx(2.0), "")
    assert cv.map_order([0.2, 0.2 * 1.01])[0] is None  # p = 0.03: not clean
    assert cv.spacings(4.0, 3) == pytest.approx((4.0, 4.0 * R, 8.0))


def test_convergence_through_the_command_line(tmp_path):
    """Two levels (6 m and 8.49 m) of the synthetic plane, 10 s: the files, the table, the difference maps equal
    finer minus coarser, the areas and the runout angle of the plane (its front is still on the 25° slope), and a
    second call that reuses both levels."""
    scene = hs.write_scene(tmp_path)
    out = tmp_path / "study"
    args = ("run", str(scene), "--convergence", "--levels", "2", "--node-spacing", "6", "--end-time", "10",
            "--threads", "--workers", "1", "--out", str(out), "--quiet")
    p = hs.run_cli(*args)
    assert p.returncode == 0, p.stderr
    fine, coarse = "spacing-6.000m", "spacing-8.485m"
    for name in ("convergence.nc", "convergence.json", f"{fine}/hazard.nc", f"{coarse}/hazard.nc",
                 f"{fine}/summary.json"):
        assert (out / name).is_file(), name
    marker = json.loads((out / ".debrisflow-output.json").read_text())
    assert marker["kind"] == "convergence"
    assert set(marker["files"]) == {"convergence.nc", "convergence.json", fine, coarse}
    assert "node spacing" in p.stdout and "8.49 m" in p.stdout and "change with refinement" in p.stdout
    assert "area > 0.1 m (m²)" in p.stdout and "raw difference, two levels" in p.stdout
    assert "2 levels (2 run, 0 already done, 0 failed)" in p.stdout

    record = json.loads((out / "convergence.json").read_text())
    levels = record["levels"]
    assert [lv["spacing_m"] for lv in levels] == pytest.approx([6.0, 6.0 * R])
    a = xr.load_dataset(out / fine / "hazard.nc")
    b = xr.load_dataset(out / coarse / "hazard.nc")
    diffs = xr.load_dataset(out / "convergence.nc", decode_coords="all")
    assert diffs.rio.crs.to_epsg() == 32632 and list(diffs["pair"].values) == ["8.485m->6.000m"]
    for layer in ("max_flow_height", "max_flow_speed", "deposit_height"):
        want = a[layer].values.astype(np.float64) - b[layer].values.astype(np.float64)
        got = diffs[f"{layer}_difference"].isel(pair=0).values
        assert np.nanmax(np.abs(got - want)) < 1e-5, layer
        assert np.nanmax(np.abs(want)) > 0.01  # the two levels do differ
        np.testing.assert_allclose(diffs[f"{layer}_error"].values, np.abs(want), atol=1e-5)
        assert diffs[f"{layer}_error"].attrs["method"] == "raw difference"
    for lv, maps in zip(levels, (a, b), strict=True):
        h = np.nan_to_num(maps["max_flow_height"].values)
        assert lv["area_above_0.1m_m2"] == pytest.approx(np.count_nonzero(h > 0.1) * hs.CELL ** 2)
        assert lv["area_above_1m_m2"] == pytest.approx(np.count_nonzero(h > 1.0) * hs.CELL ** 2)
        assert lv["runout_angle_deg"] == pytest.approx(hs.SLOPE_DEG, abs=0.01)
        assert lv["nodes"] > 10 and lv["steps"] > 0 and lv["cpu_time_s"] > 0
    q = record["quantities"]["area_above_0.1m_m2"]
    assert q["changes"][0]["change"] == pytest.approx(levels[0]["area_above_0.1m_m2"]
                                                      - levels[1]["area_above_0.1m_m2"])
    assert q["method"] == "raw difference" and q["error"] == pytest.approx(abs(q["changes"][0]["change"]))

    again = hs.run_cli(*args)
    assert again.returncode == 0, again.stderr
    assert "2 levels (0 run, 2 already done, 0 failed)" in again.stdout


def test_study_options_without_convergence_and_bad_input_are_refused(tmp_path):
    scene = hs.write_scene(tmp_path)
    p = hs.run_cli("run", str(scene), "--levels", "2", "--out", str(tmp_path / "x"))
    assert p.returncode == 2
    assert "--levels: is an option of a convergence study; add --convergence, or leave it out" in p.stderr
    assert not (tmp_path / "x").exists()
    p = hs.run_cli("run", str(scene), "--convergence", "--node-spacing", "0", "--out", str(tmp_path / "x"))
    assert p.returncode == 2 and "command line: --node-spacing" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "x").exists()


def test_a_failed_level_is_reported_and_run_again_next_time(tmp_path, monkeypatch):
    """The coarse level fails on its worker: the study finishes the other, reports the failure in the table and
    makes no difference maps; called again, it keeps the finished level and runs the failed one."""
    from hazard import Scene

    path = hs.write_scene(tmp_path)
    scene = Scene.from_toml(path).replace(run_node_spacing=6.0, run_end_time=4.0)
    real = cv._run_level

    def failing(prepared, threads=None):
        if prepared.node_spacing > 7.0:
            return {"status": "failed", "error": "SolverError: non-finite state at t = 1.0 s", "wall_time_s": 0.1,
                    "cpu_time_s": 0.1}
        return real(prepared, threads)

    monkeypatch.setattr(cv, "_run_level", failing)
    out = tmp_path / "study"
    res = cv.run_convergence(scene, out, levels=2, processes=False, n_workers=1, progress=False)
    assert (res.ran, res.reused, res.failed) == (2, 0, 1)
    assert "level 2 (8.49 m) failed: SolverError: non-finite state at t = 1.0 s" in res.table()
    assert not any(name.endswith("_difference") for name in res.maps.data_vars)
    assert res.record["quantities"]["runout_m"]["error"] is None
    assert (out / "spacing-6.000m" / "hazard.nc").is_file() and not (out / "spacing-8.485m").exists()

    monkeypatch.setattr(cv, "_run_level", real)
    again = cv.run_convergence(scene, out, levels=2, processes=False, n_workers=1, progress=False)
    assert (again.ran, again.reused, again.failed) == (1, 1, 0)
    assert "max_flow_height_difference" in again.maps


def test_an_interrupted_study_says_the_finished_levels_are_kept():
    import argparse

    from hazard import cli
    from hazard.common.interrupts import RunInterrupted

    args = argparse.Namespace(command="run", convergence=True, out="study")
    line = cli._interrupted_line(args, RunInterrupted("SIGINT"))
    assert line == ("interrupted (SIGINT): the levels that had finished are kept in their folders; run the same "
                    "command again to resume the rest")
