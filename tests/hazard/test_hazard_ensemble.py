"""The screen-placement ensemble engine on a fast fake runner: scenarios, failures, resume, determinism, ranking,
probability maps, placements along a path."""

import json
import os

import geopandas as gpd
import numpy as np
import pytest
import xarray as xr
from shapely.geometry import LineString, Polygon, box

from _ensemble_fakes import FakeScene, fake_run
from hazard.studies import ensemble, placements, probability, sampling
from hazard.common.errors import HazardInputError


@pytest.fixture(scope="module")
def client():
    import distributed

    # Threads in this process: a cluster starts in well under a second and the fake runner is pure numpy.
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0") as c, \
            distributed.Client(c, set_as_default=False) as cl:
        yield cl


def _candidates(**extra):
    names = ["a", "b", "c"] + list(extra)
    strength = [100.0, 300.0, 50.0] + [v[0] for v in extra.values()]
    geoms = [box(0, 0, 10, 5), box(20, 0, 30, 5), box(40, 0, 50, 5)] + [v[1] for v in extra.values()]
    return gpd.GeoDataFrame({"name": names, "strength": strength}, geometry=geoms, crs="EPSG:32632")


def _counting_runner(log):
    def run(scene):
        names = "none" if scene.screens is None else "+".join(scene.screens["name"])
        with open(log, "a") as f:
            f.write(f"{names} {scene.friction_angle!r}\n")
        return fake_run(scene)
    return run


def test_scenarios__baseline_then_combinations_times_members():
    sc = ensemble.scenarios(["a", "b", "c", "d"], max_screens=2)
    assert [s.combination for s in sc][:5] == ["none", "a", "b", "c", "d"]
    assert len(sc) == 1 + 4 + 6
    assert sc[5].combination == "a+b"
    sc = ensemble.scenarios(["a", "b"], max_screens=2, members=3, parameters={"friction_angle": ("uniform", 25, 35)})
    assert len(sc) == 4 * 3 and len({s.key for s in sc}) == 12
    # Common random numbers: every placement sees the same member samples.
    by_member = {}
    for s in sc:
        by_member.setdefault(s.member, set()).add(s.parameters["friction_angle"])
    assert all(len(v) == 1 for v in by_member.values())
    picked = ensemble.scenarios(["a", "b", "c"], combinations=["none", "c+a", ["b"]])
    assert [s.combination for s in picked] == ["none", "a+c", "b"]
    with pytest.raises(HazardInputError, match="unknown candidate"):
        ensemble.scenarios(["a"], combinations=[["z"]])
    with pytest.raises(HazardInputError, match="no uncertain parameters"):
        ensemble.scenarios(["a"], members=4)


def test_sample_member__depends_on_seed_and_member_only():
    p = {"friction_angle": ("normal", 30.0, 2.0, 20.0, 40.0), "pore_pressure_ratio": ("uniform", 0.5, 1.0)}
    a = sampling.sample_member(p, 3, seed=7)
    b = sampling.sample_member(dict(reversed(list(p.items()))), 3, seed=7)
    assert a == b
    assert a != sampling.sample_member(p, 4, seed=7)
    assert a != sampling.sample_member(p, 3, seed=8)
    assert 20.0 <= a["friction_angle"] <= 40.0 and 0.5 <= a["pore_pressure_ratio"] <= 1.0
    assert sampling.parse_distribution("friction_angle=normal:30:2") == ("friction_angle", ("normal", 30.0, 2.0))
    with pytest.raises(HazardInputError, match="uniform"):
        sampling.check_distributions({"x": ("uniform", 2.0, 1.0)})


def test_run_ensemble__failure_recorded_and_the_rest_finish(client, tmp_path):
    bowtie = Polygon([(0, 0), (10, 10), (10, 0), (0, 10)])
    cands = _candidates(boom=(0.0, box(60, 0, 70, 5)), bad=(0.0, bowtie))
    res = ensemble.run_ensemble(FakeScene(), cands, max_screens=1, out_dir=tmp_path, runner=fake_run,
                                client=client, progress=False)
    ds = res.scenarios
    status = dict(zip(ds["screens"].values, ds["status"].values, strict=True))
    assert status == {"none": "ok", "a": "ok", "b": "ok", "c": "ok", "boom": "failed", "bad": "failed"}
    assert res.failed == 2
    err = dict(zip(ds["screens"].values, ds["error"].values, strict=True))
    assert "SolverError" in err["boom"] and "fake failure" in err["boom"]
    assert "HazardInputError" in err["bad"] and "invalid polygon" in err["bad"]
    assert np.isnan(ds["volume_passed"].values[ds["status"].values == "failed"]).all()
    ranking = res.ranking
    assert ranking["rank"].sel(placement="boom") == -1
    assert ensemble.best(ranking, 1) == "b"
    index = json.loads((tmp_path / "index.json").read_text())
    assert index["scenarios"]["boom#m000"]["status"] == "failed"
    assert (tmp_path / "ensemble.nc").exists() and (tmp_path / "ranking.txt").exists()


def test_run_ensemble__resume_skips_done_scenarios(client, tmp_path):
    log = tmp_path / "calls.txt"
    runner = _counting_runner(log)
    out = tmp_path / "out"
    first = ensemble.run_ensemble(FakeScene(), _candidates(), max_screens=2, out_dir=out, runner=runner,
                                  client=client, progress=False)
    assert len(log.read_text().splitlines()) == 7 and first.ran == 7
    # An interrupted run: one scenario's file never got written, another never made it into the index.
    index = json.loads((out / "index.json").read_text())
    os.remove(out / "scenarios" / index["scenarios"]["a+b#m000"]["file"])
    del index["scenarios"]["c#m000"]
    (out / "index.json").write_text(json.dumps(index))
    log.write_text("")
    again = ensemble.run_ensemble(FakeScene(), _candidates(), max_screens=2, out_dir=out, runner=runner,
                                  client=client, progress=False)
    assert sorted(log.read_text().split("\n")[:-1]) == ["a+b 30.0", "c 30.0"]
    assert again.ran == 2 and again.skipped == 5
    times = ["wall_time", "cpu_time"]
    xr.testing.assert_identical(first.scenarios.drop_vars(times), again.scenarios.drop_vars(times))
    # A changed base scene changes every scenario hash: nothing is reused.
    log.write_text("")
    ensemble.run_ensemble(FakeScene(friction_angle=31.0), _candidates(), max_screens=2, out_dir=out,
                          runner=runner, client=client, progress=False)
    assert len(log.read_text().splitlines()) == 7


def test_run_ensemble__deterministic_whatever_the_worker_or_order(client, tmp_path):
    kw = dict(max_screens=1, members=3, parameters={"friction_angle": ("normal", 30.0, 3.0)}, seed=5,
              runner=fake_run, progress=False)
    a = ensemble.run_ensemble(FakeScene(), _candidates(), out_dir=tmp_path / "a", client=client, **kw)
    # Another order (candidates reversed) and another cluster (one worker).
    b = ensemble.run_ensemble(FakeScene(), _candidates().iloc[::-1], out_dir=tmp_path / "b", n_workers=1,
                              processes=False, **kw)
    sa = a.scenarios.drop_vars(["wall_time", "cpu_time"]).sortby("scenario")
    sb = b.scenarios.drop_vars(["wall_time", "cpu_time"]).sortby("scenario")
    xr.testing.assert_identical(sa, sb)
    for key in sa["scenario"].values:
        xr.testing.assert_identical(a.load_maps(str(key)), b.load_maps(str(key)))


def test_run_ensemble__one_scenario_equals_a_direct_run(client, tmp_path):
    scene = FakeScene(friction_angle=27.0)
    res = ensemble.run_ensemble(scene, None, out_dir=tmp_path, runner=fake_run, client=client, progress=False)
    assert res.scenarios.sizes["scenario"] == 1
    direct = fake_run(scene.replace(screens=None))
    stored = res.load_maps("none#m000")
    for name, var in direct.maps.data_vars.items():
        assert stored[name].dtype == np.float32  # the store keeps maps as float32 (hazard.inputs.grid.write_netcdf)
        assert np.array_equal(stored[name].values, var.values.astype(np.float32))  # bit for bit after that
    assert res.scenarios["volume_passed"].item() == direct.summary["checkpoints"]["cp"]["volume_passed_m3"]


def test_rank__orders_by_objective_with_margin_over_baseline():
    recs = []
    for combo, v, speed in [("none", 1000.0, 9.0), ("a", 800.0, 5.0), ("b", 600.0, 7.0), ("a+b", 500.0, 4.0),
                            ("b+c", 550.0, 3.0)]:
        for m, dv in enumerate((-10.0, 10.0)):
            recs.append({"key": f"{combo}#m{m:03d}", "combination": combo, "member": m, "parameters": {},
                         "status": "ok", "volume_passed": v + dv, "passed_ratio": (v + dv) / 1000.0,
                         "checkpoint_peak_speed": speed})
    ds = ensemble.scenario_dataset(recs)
    r = ensemble.rank(ds, "volume_passed")
    assert list(r["placement"].values) == ["none", "b", "a", "a+b", "b+c"]
    assert list(r["rank"].values) == [0, 1, 2, 1, 2]
    assert r["margin"].sel(placement="b").item() == pytest.approx(400.0)
    assert r["relative_margin"].sel(placement="a+b").item() == pytest.approx(0.5)
    assert ensemble.best(r, 2) == "a+b"
    by_speed = ensemble.rank(ds, "checkpoint_peak_speed")
    assert ensemble.best(by_speed, 1) == "a" and ensemble.best(by_speed, 2) == "b+c"
    table = ensemble.format_table(r)
    assert "best single screen: b" in table and "best pair: a+b" in table and "+400 m3 (+40.0 %)" in table


def test_exceedance__fraction_of_members_above_threshold():
    vals = np.array([[[0.0, 1.0], [2.0, np.nan]], [[0.5, 1.5], [0.1, 3.0]], [[0.6, 0.4], [2.5, 3.0]],
                     [[0.0, 2.0], [0.0, 0.0]]])
    stack = xr.DataArray(vals, dims=("member", "y", "x"), coords={"y": [0.0, 1.0], "x": [0.0, 1.0]},
                         name="max_flow_height", attrs={"units": "m"})
    p = probability.exceedance(stack, [0.5, 2.0])
    np.testing.assert_array_equal(p.sel(threshold=0.5).values, [[0.25, 0.75], [0.5, 0.5]])
    np.testing.assert_array_equal(p.sel(threshold=2.0).values, [[0.0, 0.0], [0.25, 0.5]])
    assert p.attrs["units"] == "1" and p["threshold"].attrs["units"] == "m"


def test_run_ensemble__probability_maps_match_the_members(client, tmp_path):
    kw = dict(members=4, parameters={"friction_angle": ("uniform", 10.0, 50.0)}, seed=1)
    res = ensemble.run_ensemble(FakeScene(), _candidates(), max_screens=1, out_dir=tmp_path, runner=fake_run,
                                client=client, progress=False, thresholds={"max_flow_height": [1.0, 2.5]}, **kw)
    prob = res.probability["probability_max_flow_height"]
    assert prob.dims == ("screens", "threshold_max_flow_height", "y", "x")
    samples = [sampling.sample_member(kw["parameters"], m, 1) for m in range(4)]
    cand = _candidates()
    hs = np.stack([fake_run(FakeScene(screens=cand[cand["name"] == "b"].reset_index(drop=True),
                                      friction_angle=s["friction_angle"])).maps["max_flow_height"].values
                   for s in samples]).astype(np.float32)  # the members' maps as the store keeps them
    np.testing.assert_array_equal(prob.sel(screens="b", threshold_max_flow_height=2.5).values,
                                  (hs > 2.5).mean(axis=0))
    assert (tmp_path / "probability.nc").exists()
    assert set(res.maps) >= {"none", "b"}


def test_along_path__rectangles_at_stations_oriented_along_the_path():
    path = LineString([(0, 0), (100, 0), (100, 100)])  # east, then north
    gdf = placements.along_path(path, [50.0, 150.0], length=20.0, width=8.0, crs="EPSG:32632")
    assert list(gdf["name"]) == ["s50", "s150"]
    a, b = gdf.geometry
    assert a.area == pytest.approx(160.0) and b.area == pytest.approx(160.0)
    assert (a.centroid.x, a.centroid.y) == pytest.approx((50.0, 0.0))
    assert (b.centroid.x, b.centroid.y) == pytest.approx((100.0, 50.0))
    minx, miny, maxx, maxy = a.bounds
    assert (maxx - minx, maxy - miny) == pytest.approx((20.0, 8.0))  # long along the path (x) here
    minx, miny, maxx, maxy = b.bounds
    assert (maxx - minx, maxy - miny) == pytest.approx((8.0, 20.0))  # and along y on the second leg
    placements.check_polygons(gdf)
    left = placements.along_path(path, [50.0], length=20.0, width=8.0, offset=5.0)
    assert (left.geometry[0].centroid.x, left.geometry[0].centroid.y) == pytest.approx((50.0, 5.0))  # left of east
    # A flow running 6 m left of the line (north of it on the first leg) is found there.
    x = np.arange(0.0, 120.0, 1.0)
    y = np.arange(-30.0, 30.0, 1.0)
    h = xr.DataArray(np.exp(-((y[:, None] - 6.0) / 3.0) ** 2) * np.ones(x.size), dims=("y", "x"),
                     coords={"y": y, "x": x})
    assert placements.flow_offsets(path, [40.0], h, search=25.0, step=0.5)[0] == pytest.approx(6.0, abs=0.5)
    with pytest.raises(HazardInputError, match="outside the path line"):
        placements.along_path(path, [250.0])
    with pytest.raises(HazardInputError, match="width"):
        placements.along_path(path, [10.0], width=0.0)
    with pytest.raises(HazardInputError, match="no path line"):
        placements.along_path(None, [10.0])


def test_from_layer__reads_names_and_rejects_a_layer_without_crs(tmp_path):
    gdf = gpd.GeoDataFrame({"name": ["up", "up", None]}, geometry=[box(0, 0, 1, 1)] * 3, crs="EPSG:32632")
    gdf.to_file(tmp_path / "c.gpkg")
    with pytest.raises(HazardInputError, match="cannot read"):
        placements.from_layer(tmp_path / "missing.gpkg")
    got = placements.from_layer(tmp_path / "c.gpkg")
    assert list(got["name"]) == ["up", "up_2", "C3"]
    gdf.set_crs(None, allow_override=True).to_file(tmp_path / "n.shp")  # a shapefile without its .prj
    with pytest.raises(HazardInputError, match="no CRS"):
        placements.from_layer(tmp_path / "n.shp")


def test_bench__prints_rows_for_each_configuration():
    from hazard.studies import ensemble_bench

    lines = []
    rows = ensemble_bench.run_bench(FakeScene(), n=2, runner=fake_run, configs=((1, False, 1), (2, False, 1)),
                                    null_scenarios=4, null_processes=False, progress=lines.append)
    assert [r["workers"] for r in rows] == [1, 2, 2] and len(lines) == 3
    assert all(r["failed"] == 0 and r["wall_s"] > 0 for r in rows)  # timings printed, never asserted
    assert "speed-up" in lines[1] and "overhead" in lines[2]


def test_rank__ties_go_to_the_shorter_runout():
    recs = [{"key": f"{c}#m000", "combination": c, "member": 0, "parameters": {}, "status": "ok",
             "volume_passed": v, "runout": r}
            for c, v, r in [("none", 100.0, 900.0), ("a+b", 0.0, 700.0), ("a+c", 0.0, 650.0), ("b+c", 5.0, 600.0)]]
    r = ensemble.rank(ensemble.scenario_dataset(recs))
    assert list(r["placement"].values) == ["none", "a+c", "a+b", "b+c"]


def test_format_table__groups_are_labelled_and_the_tie_break_is_a_column():
    """Ranks restart in each n_screens group under that group's heading; a tie on the objective is decided by the
    runout, which the table shows (issue 11, point 10)."""
    recs = []
    for combo, v, runout in [("none", 1000.0, 1585.0), ("a", 800.0, 1500.0), ("b", 600.0, 1450.0),
                             ("a+b", 0.0, 1400.0), ("b+c", 0.0, 1319.0), ("a+c", 0.0, 1350.0)]:
        recs.append({"key": f"{combo}#m000", "combination": combo, "member": 0, "parameters": {}, "status": "ok",
                     "volume_passed": v, "passed_ratio": v / 1000.0, "checkpoint_peak_speed": 1.0,
                     "runout": runout})
    r = ensemble.rank(ensemble.scenario_dataset(recs), "volume_passed")
    lines = ensemble.format_table(r).splitlines()
    assert "runout m" in lines[0]
    body = [line.split() for line in lines[2:]]
    assert body[0][:2] == ["base", "none"] and body[0][5] == "1585.0"
    assert lines[3] == "single screens (2), ranked among themselves:"
    assert [b[:2] for b in body[2:4]] == [["1", "b"], ["2", "a"]]
    assert lines[6] == "pairs (3), ranked among themselves:"
    assert [(b[0], b[1], b[5]) for b in body[5:8]] == [("1", "b+c", "1319.0"), ("2", "a+c", "1350.0"),
                                                       ("3", "a+b", "1400.0")]
    assert lines[10] == ("ties on volume_passed go to the shorter runout, then the smaller area above the pressure "
                         "threshold")
    assert lines[-1].startswith("best pair: b+c, volume_passed +1,000 m3")


@pytest.fixture()
def process_client(monkeypatch, tmp_path):
    """Two worker processes under nannies (as a real cluster has), one retry for a task whose worker died."""
    import dask
    import distributed

    monkeypatch.setenv("DEBRISFLOW_TEST_KILL_FLAG", str(tmp_path / "killed-once"))
    # as hazard.common.cluster.connect makes its own clusters: one task on a worker at a time, so a worker's death is
    # charged to its own scenario only
    with dask.config.set({"distributed.scheduler.allowed-failures": 1,
                          "distributed.scheduler.worker-saturation": 1.0}), \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                     silence_logs=50) as c, \
            distributed.Client(c, set_as_default=False) as cl:
        yield cl


def test_run_ensemble__a_killed_worker_costs_only_its_scenario(process_client, tmp_path):
    cands = _candidates(kill=(0.0, box(60, 0, 70, 5)), killonce=(0.0, box(80, 0, 90, 5)))
    out = tmp_path / "store"
    res = ensemble.run_ensemble(FakeScene(), cands, max_screens=1, out_dir=out, runner=fake_run,
                                client=process_client, progress=False)
    ds = res.scenarios
    status = dict(zip(ds["screens"].values, ds["status"].values, strict=True))
    # kill -9 on every attempt: recorded as failed with the reason; killed once: retried on a new worker, ok
    assert status == {"none": "ok", "a": "ok", "b": "ok", "c": "ok", "kill": "failed", "killonce": "ok"}
    err = dict(zip(ds["screens"].values, ds["error"].values, strict=True))
    assert "KilledWorker" in err["kill"]
    assert (tmp_path / "killed-once").exists()
    # the others lost nothing: their metrics are those of the fake runner's formula
    passed = dict(zip(ds["screens"].values, ds["volume_passed"].values, strict=True))
    assert passed == {"none": 1000.0, "a": 900.0, "b": 700.0, "c": 950.0, "kill": passed["kill"],
                      "killonce": 1000.0}
    assert np.isnan(passed["kill"])
    index = json.loads((out / "index.json").read_text())
    assert index["scenarios"]["kill#m000"]["status"] == "failed"
    assert sum(r["status"] == "ok" for r in index["scenarios"].values()) == 5


def test_run_ensemble__refuses_a_folder_of_user_files(client, tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(HazardInputError, match="did not write"):
        ensemble.run_ensemble(FakeScene(), _candidates(), out_dir=tmp_path, runner=fake_run, client=client,
                              progress=False)
    assert os.listdir(tmp_path) == ["notes.txt"]
    res = ensemble.run_ensemble(FakeScene(), _candidates(), out_dir=tmp_path, runner=fake_run, client=client,
                                progress=False, overwrite=True)
    assert res.failed == 0 and (tmp_path / "notes.txt").read_text() == "mine"
    assert (tmp_path / "index.json").exists()


def test_notes_digest__groups_the_scenarios_notes_by_kind():
    moving = "still moving at the end time: the fastest node ran at {} m/s at 150 s, so deposit_height ..."
    records = [{"key": f"k{i}", "combination": "none" if i == 0 else f"s{i}", "member": 0, "parameters": {},
                "status": "ok", "summary": {"notes": notes}}
               for i, notes in enumerate([
                   [moving.format(8.93)],
                   [moving.format(2.10), "flow left the DTM: 12 m³ (0.1 % of released, 3 nodes); the maps ..."],
                   [], [], []])]
    ds = ensemble.scenario_dataset(records)
    assert ds["notes"].values[2] == ""
    lines = ensemble.notes_digest(ds, shown=1)
    assert lines == ["2 of 5 scenarios: still moving at the end time (k0 and 1 more; see index.json)",
                     "1 of 5 scenarios: flow left the DTM (k1; see index.json)"]
