"""The placement optimiser: the design keeps to its bounds and budget, the Pareto filter and the selection on
hand-made points, bad input exits 2, and the confirmed best is a real run at the scene's own node spacing."""

import json
import math

import numpy as np
import pytest

import hazard
import hazard_scenes as hs
from hazard import cli
from hazard.studies import ensemble, scenarios
from hazard.studies import optimise as opt
from hazard.common.errors import HazardInputError


def test_design_keeps_to_bounds_and_budget():
    b = opt.Bounds(stations=(100.0, 500.0), lengths=(10.0, 40.0), k_max=3, budget=70.0, cost_per_m=1.0)
    pts = opt.design(31, b, np.random.default_rng(1))
    counts = [sum(len(p["stations"]) == k for p in pts) for k in (1, 2, 3)]
    assert counts == [10, 10, 11]
    for p in pts:
        assert all(100.0 <= s <= 500.0 for s in p["stations"])
        assert all(10.0 <= v <= 40.0 for v in p["lengths"])
        assert b.cost(p["lengths"]) <= 70.0 + 1e-9
        assert p["stations"] == sorted(p["stations"])
    # a budget that binds: three screens of up to 40 m on 70 m are scaled down, not dropped
    triples = [p for p in pts if len(p["lengths"]) == 3]
    assert max(b.cost(p["lengths"]) for p in triples) > 60.0
    # single screens never bind (40 m < 70): their lengths span the range as a Latin hypercube does
    singles = sorted(p["lengths"][0] for p in pts if len(p["lengths"]) == 1)
    assert singles[0] < 13.0 and singles[-1] > 37.0
    # a cost per metre scales the budget
    b2 = opt.Bounds(stations=(100.0, 500.0), lengths=(10.0, 40.0), k_max=2, budget=100.0, cost_per_m=2.0)
    assert all(b2.cost(p["lengths"]) <= 100.0 + 1e-9 for p in opt.design(20, b2, np.random.default_rng(2)))


def test_pareto_and_selection_on_hand_made_points():
    # (objective, cost): 0 dominates 1; 2 and 3 are cheaper with more passing; 4 is equal to 3; 5 has no objective
    pts = [(10.0, 20.0), (12.0, 25.0), (50.0, 10.0), (30.0, 15.0), (30.0, 15.0), (math.nan, 5.0), (0.0, 40.0)]
    assert opt.pareto(pts) == [2, 3, 4, 0, 6]
    obj, cost = zip(*pts, strict=True)
    assert opt.select(obj, cost, 1) == [6]
    assert opt.select(obj, cost, 3) == [6, 0, 2]        # the best two, then the front's cheapest end
    assert opt.select(obj, cost, 3, best=1) == [6, 2, 0]  # the best, then the front spread by cost
    assert opt.select(obj, cost, 10) == [6, 0, 1, 3, 4, 2]  # five best, then the rest of the front; never NaN
    assert opt.select([math.nan], [1.0], 2) == []
    # equal objectives (every screen stops the coarse flow): the shortest runout first, the cheapest on the front
    assert opt.select([0.0, 0.0, 0.0], [30.0, 20.0, 40.0], 1, tiebreak=[1300.0, 1400.0, 1200.0]) == [2]
    assert opt.select([0.0, 0.0, 0.0], [30.0, 20.0, 40.0], 2, best=1, tiebreak=[1300.0, 1400.0, 1200.0]) == [2, 1]


def test_bounds_are_checked():
    with pytest.raises(HazardInputError, match="--budget") as e:
        opt.check_bounds(opt.Bounds((0.0, 100.0), (20.0, 40.0), k_max=2, budget=30.0))
    assert "give --budget >= 40" in str(e.value)
    with pytest.raises(HazardInputError, match="--stations"):
        opt.check_bounds(opt.Bounds((300.0, 100.0), (20.0, 40.0)))
    with pytest.raises(HazardInputError, match="beyond the path line's end"):
        opt.check_bounds(opt.Bounds((0.0, 900.0), (20.0, 40.0), budget=80.0), path_length=365.0)


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plane")
    return hs.write_scene(folder, hs.saturated_scene(screens=True))


def test_bad_input_exits_2(scene_file, tmp_path, capsys):
    out = str(tmp_path / "o")
    assert cli.main(["optimise", str(scene_file), "--stations", "170:120", "--budget", "40", "--out", out]) == 2
    err = capsys.readouterr().err
    assert "--stations" in err and "0 <= LO < HI" in err
    assert cli.main(["optimise", str(scene_file), "--stations", "120:170", "--lengths", "10:x", "--budget", "40",
                     "--out", out]) == 2
    assert "is not LO:HI" in capsys.readouterr().err
    assert cli.main(["optimise", str(scene_file), "--stations", "120:170", "--budget", "15", "--out", out]) == 2
    assert "give --budget >= 20" in capsys.readouterr().err
    # the path line is 365 m long: checked once the scene is prepared, before anything runs
    assert cli.main(["optimise", str(scene_file), "--stations", "120:400", "--budget", "40", "--out", out,
                     "--threads", "--workers", "1", "--quiet"]) == 2
    assert "beyond the path line's end (365.0 m)" in capsys.readouterr().err


@pytest.fixture(scope="module")
def client():
    import distributed

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0") as c, \
            distributed.Client(c, set_as_default=False) as cl:
        yield cl


def test_confirmed_best_is_a_real_fine_run(scene_file, client, tmp_path):
    scene = hazard.Scene.from_toml(scene_file)
    b = opt.Bounds(stations=(120.0, 170.0), lengths=(10.0, 30.0), k_max=1, budget=30.0)
    res = opt.optimise(scene, bounds=b, width=100.0, n_coarse=3, confirm=2, checkpoint="lower", client=client,
                       out_dir=tmp_path / "o", progress=False, seed=3)
    assert res.failed == 0
    assert res.spacing == {"fine": 3.0, "coarse": 6.0}
    assert len(res.confirmed) == 2 and res.best in res.confirmed and res.best in res.front
    best = res.placements[res.best]
    fine = [r for r in res.runs if r["stage"] == "fine" and r["placement"] == res.best]
    assert len(fine) == 1
    direct = hazard.run_scene(scene.replace(screens=ensemble.screens_change(scene, res.best_screens),
                                            snapshot_times=[]))
    lower = next(c for c in direct.summary["checkpoints"] if c["name"] == "lower")
    assert fine[0]["volume_passed"] == lower["volume_passed_m3"] == best["fine"]["objective"]
    assert fine[0]["scene_hash"] == direct.summary["scene_hash"]
    # the screens stop some flow at the checkpoint: the objective is not the no-screen run's
    assert best["fine"]["objective"] < res.baseline["volume_passed"]
    # the coarse run of the same placement is another run (6 m), and both are reported
    coarse = next(r for r in res.runs if r["stage"] == "coarse" and r["placement"] == res.best)
    assert coarse["scene_hash"] != fine[0]["scene_hash"]
    assert best["coarse"]["objective"] == coarse["volume_passed"]
    summary = json.loads((tmp_path / "o" / "optimise.json").read_text())
    assert summary["best"] == res.best and summary["node_spacing_m"] == {"fine": 3.0, "coarse": 6.0}
    assert len((tmp_path / "o" / "optimise.csv").read_text().splitlines()) == 1 + 1 + 3 + 2
    table = res.table()
    assert best["name"] in table and "fine-coarse" in table
    # the placements as polygons a planner opens in QGIS, with a label that reads
    import geopandas as gpd

    layer = gpd.read_file(tmp_path / "o" / "optimise.gpkg", layer="best")
    assert len(layer) == len(res.best_screens) == best["screens"]
    import shapely

    assert layer.crs == res.best_screens.crs
    assert shapely.equals_exact(layer.geometry.values, res.best_screens.geometry.values, tolerance=1e-6).all()
    assert list(layer["station_m"]) == best["stations"] and list(layer["length_m"]) == best["lengths"]
    assert layer["label"][0] == opt.label_of(best) and layer["label"][0].startswith("1 screen: ")
    assert layer["fine_volume_passed"][0] == best["fine"]["objective"]
    front = gpd.read_file(tmp_path / "o" / "optimise.gpkg", layer="front")
    assert set(front["placement"]) == {res.placements[i]["name"] for i in res.front}
    assert len(gpd.read_file(tmp_path / "o" / "optimise.gpkg", layer="confirmed")["placement"].unique()) == 2


def test_optimise_is_listed_without_importing_it_and_its_help_matches():
    import argparse
    import subprocess
    import sys

    parser = cli.build_parser({"optimise": opt})
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert {a.dest: a.help for a in sub._choices_actions}["optimise"] == cli.PLUGIN_HELP["optimise"] == opt.HELP
    code = ("import sys\nfrom hazard import cli\ntry:\n    cli.main(['--help'])\nexcept SystemExit:\n    pass\n"
            "print(sorted(m for m in ('numba', 'xarray', 'hazard.studies.optimise') if m in sys.modules), "
            "file=sys.stderr)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert p.returncode == 0 and "optimise " in p.stdout and p.stderr.strip().splitlines()[-1] == "[]", p.stderr


def test_members_spread_and_a_failed_run_is_reported_and_the_rest_kept(scene_file, client, tmp_path, monkeypatch):
    scene = hazard.Scene.from_toml(scene_file)
    real = scenarios.run_scenario

    def flaky(base, task, *args, **kwargs):
        rec = real(base, task, *args, **kwargs)
        if task["key"].startswith("coarse:0:") and task["member"] == 1:
            rec.update(status="failed", error="RuntimeError: injected")
        return rec

    monkeypatch.setattr(scenarios, "run_scenario", flaky)
    b = opt.Bounds(stations=(120.0, 170.0), lengths=(10.0, 30.0), k_max=1, budget=30.0)
    res = opt.optimise(scene, bounds=b, width=100.0, n_coarse=3, confirm=1, checkpoint="lower", client=client,
                       members=2, parameters={"friction_angle": ("uniform", 16.0, 20.0)}, progress=False, seed=5)
    assert res.failed == 1
    assert math.isnan(res.placements[0]["coarse"]["objective"]) and res.placements[0]["coarse"]["failed"] == 1
    assert 0 not in res.confirmed and len(res.confirmed) == 1
    i = res.confirmed[0]
    for stage in ("coarse", "fine"):
        runs = [r for r in res.runs if r["stage"] == stage and r["placement"] == i]
        vals = [r["volume_passed"] for r in runs]
        # both members at both stages, with the same sampled friction angles (common random numbers)
        assert sorted(r["member"] for r in runs) == [0, 1]
        assert res.placements[i][stage]["objective"] == pytest.approx(np.mean(vals))
        assert res.placements[i][stage]["spread"] == pytest.approx(max(vals) - min(vals))
    phis = {(r["stage"], r["member"]): r["parameters"]["friction_angle"] for r in res.runs if r["placement"] == i}
    assert phis[("coarse", 0)] == phis[("fine", 0)] != phis[("coarse", 1)] == phis[("fine", 1)]
    assert 16.0 <= phis[("coarse", 0)] <= 20.0
