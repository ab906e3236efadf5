"""Back-analysis (hazard.studies.backanalysis, docs/model.md §9.2): the score on hand-built footprints, the search's
design, the recovery of a synthetic observed run's friction angle within the fit's own uncertainty, and bad input."""

import json

import geopandas as gpd
import numpy as np
import pytest
import shapely
import xarray as xr

import hazard
import hazard_scenes as hs
from hazard.studies import backanalysis as ba
from hazard import cli

TRUTH = 22.0  # degrees: the synthetic event's friction angle (the scene's own is 18)


def _maps(h, deposit=None):
    ny, nx = h.shape
    coords = {"y": 100.0 - 10.0 * np.arange(ny), "x": 10.0 * np.arange(nx)}
    return xr.Dataset({"max_flow_height": (("y", "x"), h),
                       "deposit_height": (("y", "x"), h if deposit is None else deposit)}, coords=coords)


def _observed(mask, **kw):
    return ba.Observed(mask=mask, cell_size=10.0, **kw)


def test_score_on_hand_built_footprints_is_exact():
    obs = np.zeros((4, 5), bool)
    obs[1:3, 0:4] = True  # 8 cells
    h = np.zeros((4, 5))
    h[1:3, 2:5] = 0.5  # 6 cells, 4 of them observed: J = 4 / 10
    h[0, 0] = 0.04  # below the threshold: not in the footprint
    h[3, 4] = np.nan  # nodata: not in the footprint
    s = ba.score(_maps(h), {}, _observed(obs))
    assert s["jaccard"] == pytest.approx(0.4, abs=1e-15)
    assert s["score"] == s["area_term"] == pytest.approx(0.6, abs=1e-15)
    assert s["footprint_m2"] == 600.0
    # a deposit polygon is compared with deposit_height: none of it is left, so nothing overlaps
    dep = ba.score(_maps(h, np.zeros_like(h)), {}, _observed(obs, kind="deposit"))
    assert dep["jaccard"] == 0.0 and dep["score"] == 1.0
    assert ba.jaccard(obs, obs) == 1.0 and ba.jaccard(obs & False, obs & False) == 1.0


def test_runout_and_depth_terms_follow_their_definition():
    obs = np.zeros((4, 5), bool)
    obs[1:3, 2:5] = True
    h = np.zeros((4, 5))
    h[1:3, 2:5] = 0.5  # the same cells: J = 1
    d = h.copy()
    d[1, 2] = 1.0
    o = _observed(obs, runout=300.0, travel=200.0, runout_weight=2.0, rows=np.array([1, 2]),
                  cols=np.array([2, 3]), depths=np.array([2.0, 0.5]), depth_weight=0.5)
    s = ba.score(_maps(h, d), {"runout": {"runout_m": 250.0, "release_top_m": 100.0}}, o)
    assert s["area_term"] == 0.0
    assert s["runout_term"] == pytest.approx(2.0 * 50.0 / 200.0)
    rmse = np.sqrt(((1.0 - 2.0) ** 2 + 0.0) / 2)
    assert s["depth_rmse_m"] == pytest.approx(rmse)
    assert s["depth_term"] == pytest.approx(0.5 * rmse / np.sqrt((4.0 + 0.25) / 2))
    assert s["score"] == pytest.approx(s["runout_term"] + s["depth_term"])


def test_resolution_is_the_cost_of_half_a_cell_around_the_outline():
    mask = np.zeros((7, 7), bool)
    mask[2:5, 2:5] = True  # 9 cells; grown by one cell across each edge: 21
    assert ba.dilate(mask).sum() == 21
    assert ba.resolution(_observed(mask)) == pytest.approx((1 - 9 / 21) / 2)
    assert ba.resolution(_observed(mask, runout=500.0, travel=400.0)) == pytest.approx((1 - 9 / 21) / 2 + 5 / 400)


def test_design_latin_hypercube_budget_and_refined_box():
    rng = np.random.default_rng(3)
    pts = ba.latin_hypercube(8, np.array([10.0, 0.0]), np.array([30.0, 1.0]), rng)
    for j, (a, b) in enumerate(((10.0, 30.0), (0.0, 1.0))):
        strata = np.floor((pts[:, j] - a) / (b - a) * 8).astype(int)
        assert sorted(strata) == list(range(8))  # one point in each eighth of each range
    assert ba.budget(16, 2) == [8, 4, 4] and ba.budget(7, 2) == [4, 2, 1] and ba.budget(5, 0) == [5]
    lo, hi = ba.refined_box(np.array([29.0]), np.array([10.0]), np.array([30.0]), np.array([20.0]), 0.5)
    assert (lo[0], hi[0]) == (20.0, 30.0)  # 10 wide, moved inside the bounds


@pytest.fixture(scope="module")
def plane(tmp_path_factory):
    from hazard.pipeline.prepare import prepare
    from hazard.studies.variants import run_variant

    folder = tmp_path_factory.mktemp("plane")
    scene_file = hs.write_scene(folder)
    scene = hazard.Scene.from_toml(scene_file)
    prepared = prepare(scene)
    event = run_variant(prepared, scene.replace(friction_angle=TRUTH))
    layer = ba.footprint_layer(event.maps)
    layer.to_file(folder / "event.gpkg", layer="affected")
    gpd.GeoDataFrame({"depth": [1.0]}, geometry=[shapely.Point(hs.X0 + 100, hs.Y0 + 75)],
                     crs=hs.CRS).to_file(folder / "event.gpkg", layer="points")
    return scene_file, scene, prepared, event


@pytest.fixture(scope="module")
def client():
    import distributed

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0") as c, \
            distributed.Client(c, set_as_default=False) as cl:
        yield cl


def test_recovers_a_synthetic_events_friction_angle_within_its_uncertainty(plane, client, tmp_path):
    scene_file, scene, prepared, event = plane
    obs = ba.observed_from_layer(str(scene_file.parent / "event.gpkg") + ":affected", prepared.grid,
                                 runout=event.summary["runout"]["runout_m"])
    assert ba.score(event.maps, event.summary, obs)["score"] == 0.0  # the event's own footprint, cell for cell
    res = ba.fit(scene, obs, {"friction_angle": (14.0, 30.0)}, runs=12, client=client, prepared=prepared,
                 out_dir=tmp_path / "fit", progress=False)
    assert res.failed == 0 and len(res.records) == 12
    lo, hi = res.uncertainty["friction_angle"]
    assert lo <= TRUTH <= hi
    assert hi - lo < 4.0  # a quarter of the box: the footprint does tell the angle
    assert abs(res.best["friction_angle"] - TRUTH) < 1.5
    assert res.best_score <= res.runs["score"].min() and res.best_score < res.tolerance
    assert list(res.runs["round"].values).count(0) == 6  # half the budget in the first design
    written = json.loads((tmp_path / "fit" / "fit.json").read_text(), parse_constant=pytest.fail)  # strict JSON
    assert written["best"]["parameters"] == res.best and len(written["runs"]) == 12
    assert written["uncertainty"]["friction_angle"] == [lo, hi]
    assert written["runs"][0]["depth_rmse_m"] is None  # no depths observed
    with xr.open_dataset(tmp_path / "fit" / "fit.nc") as ds:
        assert ds.sizes["run"] == 12 and int(ds["observed"].sum()) == int(obs.mask.sum())
        assert np.allclose(ds["param_friction_angle"].values, [r["parameters"]["friction_angle"]
                                                               for r in res.records])
    assert "best friction_angle" in (tmp_path / "fit" / "fit.txt").read_text()


def test_cli_fits_from_a_layer_with_depth_points(plane, tmp_path, capsys):
    scene_file = plane[0]
    event = str(scene_file.parent / "event.gpkg")
    code = cli.main(["fit", str(scene_file), "--observed", event + ":affected", "--depths", event + ":points",
                     "--param", "friction_angle=16:28", "--runs", "4", "--rounds", "1", "--threads",
                     "--workers", "2", "--out", str(tmp_path / "f"), "--quiet"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "best friction_angle" in out and "depth rmse m" in out and "4 runs, 0 failed" in out
    assert "note: 4 of 4 runs: still moving at the end time (see fit.json)" in out  # 25 s: the plane's flow moves
    assert json.loads((tmp_path / "f" / "fit.json").read_text())["observed"]["depth_points"] == 1


def _error(argv, capsys) -> str:
    assert cli.main(argv) == 2
    return capsys.readouterr().err


def test_bad_input_exits_2_naming_the_field_and_the_fix(plane, tmp_path, capsys):
    scene_file = plane[0]
    event = str(scene_file.parent / "event.gpkg")
    base = ["fit", str(scene_file), "--observed", event + ":affected", "--out", str(tmp_path / "f")]
    err = _error(base + ["--param", "friction_angel=16:28"], capsys)
    assert "--param friction_angel: no such scene key; did you mean 'friction_angle'?" in err
    err = _error(base + ["--param", "friction_angle=28:16"], capsys)
    assert "--param friction_angle: bounds 28:16 are not finite with LO < HI; give friction_angle=LO:HI" in err
    assert "is not KEY=LO:HI" in _error(base + ["--param", "friction_angle=16"], capsys)
    assert "no parameter to fit" in _error(base, capsys)
    outside = gpd.GeoDataFrame(geometry=[shapely.box(0, 0, 10, 10)], crs=hs.CRS)
    outside.to_file(tmp_path / "bad.gpkg", layer="outside")
    hs.release_gdf().set_geometry([shapely.Point(hs.X0 + 50, hs.Y0 + 50)]).to_file(tmp_path / "bad.gpkg",
                                                                                  layer="points")
    good = ["--param", "friction_angle=16:28"]
    err = _error(["fit", str(scene_file), "--observed", f"{tmp_path}/bad.gpkg:outside", *good], capsys)
    assert "bad.gpkg:outside: feature 0 geometry: observed area polygons lies outside the DTM" in err
    err = _error(["fit", str(scene_file), "--observed", f"{tmp_path}/bad.gpkg:points", *good], capsys)
    assert "feature 0 geometry: is a Point; observed area polygons must be Polygon or MultiPolygon" in err
    assert not (tmp_path / "f").exists()  # nothing ran, nothing was written


def test_fit_is_listed_without_importing_it_and_its_help_matches():
    import argparse
    import subprocess
    import sys

    parser = cli.build_parser({"fit": ba})
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert {a.dest: a.help for a in sub._choices_actions}["fit"] == cli.PLUGIN_HELP["fit"] == ba.HELP
    code = ("import sys\nfrom hazard import cli\ntry:\n    cli.main(['--help'])\nexcept SystemExit:\n    pass\n"
            "print(sorted(m for m in ('numba', 'xarray', 'hazard.studies.backanalysis') if m in sys.modules), "
            "file=sys.stderr)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert p.returncode == 0 and "fit " in p.stdout and p.stderr.strip().splitlines()[-1] == "[]", p.stderr
