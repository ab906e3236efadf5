"""Dams and walls in placement ensembles (issue 12 item 4): dam candidates combine with screens, the scenario hash
holds the dam, a resumed store keeps what finished, a dam scenario's cheap preparation (only the raised bed
recomputed on the base's DTM) equals a full one and its run equals ``run_scene``, bad dam candidates are exit 2, and
the shipped Kot dam ranks against the Kot screens.

The fake runner (tests/_ensemble_fakes.py) cuts the volume passed by each measure's ``strength``; the real runs use
the saturated plane of tests/hazard_scenes.py with a wall across the chute at x = 160 m (the release lies at
x 20-60 m, the checkpoints at 120 and 230 m).
"""

from __future__ import annotations

import argparse
import json
import os

import geopandas as gpd
import numpy as np
import pytest
import shapely
import xarray as xr
from shapely.geometry import box

import hazard
import hazard_scenes as hs
from _ensemble_fakes import FakeScene, fake_run
from hazard.studies import ensemble, placements, variants
from hazard.common.errors import HazardInputError
from hazard.pipeline.prepare import prepare


@pytest.fixture(scope="module")
def client():
    import distributed

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0") as c, \
            distributed.Client(c, set_as_default=False) as cl:
        yield cl


def _screens():
    return gpd.GeoDataFrame({"name": ["a", "b"], "strength": [100.0, 300.0]},
                            geometry=[box(0, 0, 10, 5), box(20, 0, 30, 5)], crs="EPSG:32632")


def _dams(height=4.0):
    line = shapely.LineString([(0, 10), (40, 10)])
    return gpd.GeoDataFrame({"name": ["D"], "strength": [450.0], "height": [height]}, geometry=[line],
                            crs="EPSG:32632")


def _logging_runner(log):
    def run(scene):
        names = [n for m in (scene.screens, scene.dams) if m is not None for n in m["name"]]
        with open(log, "a") as f:
            f.write(("+".join(names) or "none") + "\n")
        return fake_run(scene)
    return run


# --------------------------------------------------------------------------------------------- the engine
def test_scenarios__dams_and_screens_combine_within_both_limits():
    kinds = {"a": "screen", "b": "screen", "D": "dam"}
    got = [s.combination for s in ensemble.scenarios(list(kinds), max_screens=1, max_measures=2, kinds=kinds)]
    assert got == ["none", "a", "b", "D", "a+D", "b+D"]  # no screen pair: at most one screen
    got = [s.combination for s in ensemble.scenarios(list(kinds), max_measures=2, kinds=kinds)]
    assert got == ["none", "a", "b", "D", "a+b", "a+D", "b+D"]  # max_screens follows max_measures
    got = [s.combination for s in ensemble.scenarios(list(kinds), max_screens=2, kinds=kinds)]
    assert got == ["none", "a", "b", "D", "a+b", "a+D", "b+D"]  # and the other way round, as before dams
    assert ensemble.measure_limits(None, None) == (1, 1)
    with pytest.raises(HazardInputError, match="max_measures"):
        ensemble.measure_limits(1, -1)


def test_run_ensemble__a_dam_and_a_screen_combine_and_rank_alike(client, tmp_path):
    res = ensemble.run_ensemble(FakeScene(), _screens(), dams=_dams(), max_screens=1, max_measures=2,
                                out_dir=tmp_path, runner=fake_run, client=client, progress=False)
    ds = res.scenarios
    passed = dict(zip(ds["screens"].values, ds["volume_passed"].values, strict=True))
    # every measure in place cuts the fake's passed volume by its strength: the dam reached the scene with both
    assert passed == {"none": 1000.0, "a": 900.0, "b": 700.0, "D": 550.0, "a+D": 450.0, "b+D": 250.0}
    assert dict(zip(ds["screens"].values, ds["n_dams"].values.tolist(), strict=True)) == {
        "none": 0, "a": 0, "b": 0, "D": 1, "a+D": 1, "b+D": 1}
    assert list(ds["dams"].values) == ["", "", "", "D", "D", "D"]
    r = res.ranking
    # the dam ranks among the single measures, the pairs among themselves
    assert list(r["placement"].values) == ["none", "D", "b", "a", "b+D", "a+D"]
    assert list(r["rank"].values) == [0, 1, 2, 3, 1, 2]
    assert r["dam_length"].sel(placement="b+D").item() == pytest.approx(40.0)
    assert r["screen_area"].sel(placement="b+D").item() == pytest.approx(50.0)
    assert r["dam_crest_height"].sel(placement="D").item() == 4.0  # the candidate's height (a fake has no DTM)
    assert np.isnan(r["dam_crest_height"].sel(placement="b").item()) and r["dam_length"].sel(placement="b") == 0
    lines = res.table().splitlines()
    assert "measures" in lines[0] and "kind" in lines[0] and "dams m" in lines[0] and "crest m" in lines[0]
    assert lines[3] == "single measures (3), ranked among themselves:"
    assert lines[4].split()[:2] == ["1", "D"] and lines[4].split()[-4:] == ["dam", "0", "40", "4.0"]
    assert lines[8].split()[:2] == ["1", "b+D"] and lines[8].split()[-4:] == ["screen+dam", "50", "40", "4.0"]
    assert "best single measure: D (dam), volume_passed +450 m3 (+45.0 %) against the baseline" in lines
    index = json.loads((tmp_path / "index.json").read_text())
    assert index["scenarios"]["a+D#m000"]["dams"] == ["D"] and index["scenarios"]["a+D#m000"]["dam_length"] == 40.0


def test_scenario_hash__differs_with_the_dam_and_is_stable():
    s = _screens().iloc[:1]
    d = placements.dam_candidates(_dams())
    without = ensemble.scenario_hash("base", s, {"friction_angle": 30.0})
    assert without == ensemble.scenario_hash("base", s, {"friction_angle": 30.0}, None)  # as before dams
    with_dam = ensemble.scenario_hash("base", s, {"friction_angle": 30.0}, d)
    assert with_dam != without
    assert with_dam == ensemble.scenario_hash("base", s.copy(), {"friction_angle": 30.0},
                                              placements.dam_candidates(_dams()))
    assert with_dam != ensemble.scenario_hash("base", s, {"friction_angle": 30.0},
                                              placements.dam_candidates(_dams(height=5.0)))
    # the line's Z is its crest: another Z is another scenario
    z = [placements.dam_candidates(_dams().drop(columns="height").set_geometry(
        gpd.GeoSeries([shapely.LineString([(0, 10, zz), (40, 10, zz)])], crs="EPSG:32632"))) for zz in (100.0, 101.0)]
    assert ensemble.scenario_hash("base", None, {}, z[0]) != ensemble.scenario_hash("base", None, {}, z[1])


def test_run_ensemble__resume_keeps_finished_dam_scenarios(client, tmp_path):
    log = tmp_path / "calls.txt"
    out = tmp_path / "store"
    kw = dict(max_measures=2, out_dir=out, runner=_logging_runner(log), client=client, progress=False)
    first = ensemble.run_ensemble(FakeScene(), _screens(), dams=_dams(), **kw)
    assert sorted(log.read_text().split()) == sorted(["none", "a", "b", "D", "a+b", "a+D", "b+D"])
    index = json.loads((out / "index.json").read_text())
    os.remove(out / "scenarios" / index["scenarios"]["a+D#m000"]["file"])  # interrupted before it was written
    log.write_text("")
    again = ensemble.run_ensemble(FakeScene(), _screens(), dams=_dams(), **kw)
    assert log.read_text().split() == ["a+D"] and again.skipped == 6
    xr.testing.assert_identical(first.scenarios.drop_vars(["wall_time", "cpu_time"]),
                                again.scenarios.drop_vars(["wall_time", "cpu_time"]))
    # a higher dam is another scenario wherever the dam is; the screens alone are kept
    log.write_text("")
    higher = ensemble.run_ensemble(FakeScene(), _screens(), dams=_dams(height=6.0), **kw)
    assert sorted(log.read_text().split()) == ["D", "a+D", "b+D"] and higher.skipped == 4
    assert higher.ranking["dam_crest_height"].sel(placement="D").item() == 6.0


def test_run_ensemble__a_dam_named_like_a_screen_is_refused(tmp_path):
    clash = _dams().assign(name=["a"])
    with pytest.raises(HazardInputError, match="name of a candidate screen"):
        ensemble.run_ensemble(FakeScene(), _screens(), dams=clash, out_dir=tmp_path, runner=fake_run,
                              progress=False)


# ----------------------------------------------------------------------------------------- on real scenes
def _wall(height=4.0, x=160.0):
    return gpd.GeoDataFrame({"name": ["wall"], "height": [height]}, geometry=[hs.line(x, 5.0, x, 145.0)],
                            crs=hs.CRS)


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plane_dams")
    return hs.write_scene(folder, hs.saturated_scene())


@pytest.fixture(scope="module")
def scene(scene_file):
    return hazard.Scene.from_toml(scene_file)


def test_a_dam_variant_recomputes_only_the_raised_bed_and_equals_a_full_preparation(scene):
    forest = gpd.GeoDataFrame(geometry=[hs.box(100.0, 150.0, 20.0, 130.0)], crs=hs.CRS)  # stays in every scenario
    base = prepare(scene.replace(screens=None, resistance={"path": forest, "coefficient": 0.1}))
    dams = placements.dam_candidates(_wall())
    dam_scene = base.scene.replace(dams=ensemble.dams_change(base.scene, dams))
    assert variants._dams(base, dam_scene) is not None  # the cheap path: the wall is far from the release
    cheap, full = variants.prepare_variant(base, dam_scene), prepare(dam_scene)
    assert cheap.release is base.release  # not seeded again
    np.testing.assert_array_equal(cheap.grid.terrain.elevation, full.grid.terrain.elevation)
    np.testing.assert_array_equal(cheap.bed_raise, full.bed_raise)
    assert cheap.bed_raise.max() > 3.9  # the wall is there
    assert [d.summary() for d in cheap.dams] == [d.summary() for d in full.dams]
    for a, b in zip(cheap.checkpoints, full.checkpoints, strict=True):
        assert a.name == b.name and np.array_equal(a.vertices, b.vertices) and np.array_equal(a.downstream,
                                                                                            b.downstream)
    np.testing.assert_array_equal(cheap.resistance_coefficient, full.resistance_coefficient)
    assert cheap.resistance_coefficient.max() == 0.1
    assert cheap.scene_hash == full.scene_hash == dam_scene.hash()
    # a dam over the release changes the terrain its nodes were seeded on: prepared in full
    over = base.scene.replace(dams=ensemble.dams_change(base.scene, placements.dam_candidates(_wall(x=40.0))))
    assert variants._dams(base, over) is None


def test_a_screen_and_dam_scenario_equals_run_scene_of_that_scene(scene, client, tmp_path):
    line, crs = ensemble.path_line_of(scene)
    screens = placements.along_path(line, [100.0], length=20.0, width=100.0, crs=crs)
    res = ensemble.run_ensemble(scene, screens, dams=_wall(), combinations=["s100", "s100+wall"], baseline=False,
                                out_dir=tmp_path, client=client, progress=False, checkpoint="lower")
    assert res.failed == 0
    # the wall (x = 160 m) holds back flow the screen alone lets down the chute: less flow height beyond it
    beyond = {k: res.load_maps(f"{k}#m000").max_flow_height.where(lambda h: h.x - hs.X0 > 170.0).sum().item()
              for k in ("s100", "s100+wall")}
    assert beyond["s100+wall"] < 0.9 * beyond["s100"], beyond  # 88 against 107 m summed over the cells
    direct = hazard.run_scene(scene.replace(
        screens=screens, dams=ensemble.dams_change(scene, placements.dam_candidates(_wall()))))
    stored = res.load_maps("s100+wall#m000")
    for name, var in direct.maps.data_vars.items():
        assert np.array_equal(stored[name].values, var.values.astype(np.float32), equal_nan=True), name
    assert stored.attrs["scene_hash"] == direct.summary["scene_hash"]
    assert [d["name"] for d in direct.summary["dams"]] == ["wall"]
    crest = direct.summary["dams"][0]["crest_height_max_m"]
    both = res.ranking.sel(placement="s100+wall")
    assert both["dam_crest_height"].item() == pytest.approx(crest) and crest == pytest.approx(4.0, abs=1e-6)
    assert both["dam_length"].item() == pytest.approx(140.0)
    assert both["screen_area"].item() == pytest.approx(2000.0)


def _parser():
    parser = argparse.ArgumentParser(prog="debrisflow")
    ensemble.add_parser(parser.add_subparsers(dest="command"))
    return parser


def test_cli_bad_dam_candidates_exit_2(scene_file, tmp_path, capsys):
    layers = tmp_path / "cands.gpkg"
    _wall().to_file(layers, layer="dams")
    outside = gpd.GeoSeries([hs.line(600.0, 5.0, 600.0, 145.0)], crs=hs.CRS)  # x beyond the DTM's 400 m
    _wall().set_geometry(outside).to_file(layers, layer="outside")
    _wall().drop(columns="height").to_file(layers, layer="flat")  # 2-D, no height: no crest
    parser = _parser()

    def run(spec, *extra):
        args = parser.parse_args(["ensemble", str(scene_file), "--dams", spec, *extra,
                                  "--out", str(tmp_path / "out")])
        return ensemble.main(args), capsys.readouterr().err

    code, err = run(f"{layers}:outside")
    assert code == 2 and f"{layers}:outside: feature 0 geometry: dam line lies outside the DTM" in err
    code, err = run(f"{layers}:dam")
    assert code == 2 and "layer 'dam': no such layer in the file; did you mean 'dams'?" in err
    code, err = run(f"{layers}:flat")
    assert code == 2 and "dam wall height: the line has no Z (crest elevation) and no height; give --dam-height" in err
    code, err = run(f"{layers}:dams", "--dam-slope", "95")
    assert code == 2 and "dam wall slope: 95 degrees is not in (0, 90)" in err
    code, err = run(f"{layers}:dams", "--screens", f"{layers}:screens")
    assert code == 2 and "layer 'screens': no such layer in the file" in err
    assert not (tmp_path / "out" / "scenarios").exists() or not os.listdir(tmp_path / "out" / "scenarios")


def test_the_base_scenes_own_dams_stay_beside_the_candidates(scene):
    own = gpd.GeoDataFrame({"name": ["old"], "h": [2.0]}, geometry=[hs.line(300.0, 5.0, 300.0, 145.0)], crs=hs.CRS)
    with_own = scene.replace(screens=None, dams={"path": own, "height_attribute": "h", "name_attribute": "name"})
    base = ensemble.make_base(with_own)
    assert base.prepared.bed_raise is not None  # the variant starts from the DTM as read, not the raised bed
    mine = ensemble.own_dams(base.scene, base.prepared.grid.crs)
    assert list(mine["name"]) == ["old"] and list(mine["height"]) == [2.0]
    cands = placements.dam_candidates(_wall())
    assert ensemble.check_dam_candidates(base, cands, mine)["wall"] == pytest.approx(4.0, abs=1e-6)
    dam_scene = base.scene.replace(dams=ensemble.dams_change(base.scene, cands, mine))
    cheap, full = variants.prepare_variant(base.prepared, dam_scene), prepare(dam_scene)
    assert cheap.release is base.prepared.release
    assert [d.name for d in cheap.dams] == [d.name for d in full.dams] == ["old", "wall"]
    np.testing.assert_array_equal(cheap.grid.terrain.elevation, full.grid.terrain.elevation)
    np.testing.assert_array_equal(cheap.bed_raise, full.bed_raise)
    # candidates whose crest is their Z beside the scene's dams of a height: refused, with the fix
    z = cands.drop(columns="height").set_geometry(gpd.GeoSeries(
        [shapely.LineString([(x, y, 1500.0) for x, y in cands.geometry[0].coords])], crs=hs.CRS))
    with pytest.raises(HazardInputError, match="the scene's own \\[dams\\] take the crest from a height"):
        ensemble.check_dam_candidates(base, placements.dam_candidates(z), mine)
    with pytest.raises(HazardInputError, match="name of a dam of the scene's own"):
        ensemble.check_dam_candidates(base, cands.assign(name=["old"]), mine)


def test_a_runner_of_its_own_gets_the_scenes_dams_and_the_candidates(scene, client, tmp_path):
    from types import SimpleNamespace

    log = tmp_path / "dams.txt"

    def runner(s):  # notes which dams each scenario's scene has (the task may be pickled: a file, not a list)
        with open(log, "a") as f:
            f.write("+".join(s.dams.path["name"]) + "\n")
        return SimpleNamespace(maps=None, summary={})

    own = gpd.GeoDataFrame({"name": ["old"], "h": [2.0]}, geometry=[hs.line(300.0, 5.0, 300.0, 145.0)], crs=hs.CRS)
    with_own = scene.replace(dams={"path": own, "height_attribute": "h", "name_attribute": "name"})
    res = ensemble.run_ensemble(with_own, None, dams=_wall(), out_dir=tmp_path / "out", client=client,
                                runner=runner, progress=False)
    assert res.failed == 0 and list(res.scenarios["screens"].values) == ["none", "wall"]
    assert sorted(log.read_text().split()) == ["old", "old+wall"]


def test_the_kot_dam_ranks_against_the_kot_screens(tmp_path, capsys):
    """The shipped Kot scene, dam and screens in one ensemble, short and coarse (20 s at 8 m: the flow
    has not reached the lower track yet, so this checks the plumbing, not the dam's effect; README.md has the full
    run)."""
    from pathlib import Path

    kot = Path(__file__).resolve().parents[2] / "hazard" / "data" / "kot"
    scene = hazard.Scene.from_toml(kot / "scene.toml").replace(end_time=20.0, node_spacing=8.0, snapshot_times=[])
    res = ensemble.run_ensemble(scene, ensemble.own_screens(scene),
                                dams=placements.dam_candidates(kot / "features.gpkg:dam"), max_screens=1,
                                combinations=["none", "screen_1300m", "Dam", "screen_1300m+Dam"],
                                out_dir=tmp_path, n_workers=2, processes=False, progress=False)
    assert res.failed == 0
    r = res.ranking
    assert dict(zip(r["placement"].values, r["n_dams"].values.tolist(), strict=True)) == {
        "none": 0, "screen_1300m": 0, "Dam": 1, "screen_1300m+Dam": 1}
    dam = r.sel(placement="Dam")
    assert dam["dam_crest_height"].item() == pytest.approx(17.02, abs=0.01)  # README: 6.6-17.0 m above ground
    assert dam["dam_length"].item() == pytest.approx(378.5, abs=0.1) and dam["screen_area"].item() == 0.0
    table = res.table()
    assert "single measures (2), ranked among themselves:" in table and "screen+dam" in table
