"""Every file a run and an ensemble write, opened as a user opens it: ``xr.open_dataset(path)`` with no options,
``rioxarray.open_rasterio`` for the GeoTIFFs. The CRS, transform and coordinates are the DTM's, units are there,
maps are float32 and their values round-trip (the float32 rounding of the run's maps, bit for bit)."""

from __future__ import annotations

import hazard_scenes as hs
import netCDF4
import numpy as np
import pytest
import rasterio
import rioxarray
import xarray as xr

import hazard
from hazard import MAPS, Scene, run_scene
from hazard.studies import ensemble, placements
from hazard.inputs.grid import write_netcdf

SNAPSHOTS = {"flow_height": "m", "flow_speed": "m s-1"}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plane")
    text = hs.SCENE_TOML.replace('dir = "out"', 'dir = "out"\nsnapshot_times = [0.0, 5.0]')
    result = run_scene(Scene.from_toml(hs.write_scene(folder, text)), out_dir=folder / "out")
    with rasterio.open(folder / "dtm.tif") as src:
        dtm = {"crs": src.crs, "transform": src.transform}
    grid = rioxarray.open_rasterio(folder / "dtm.tif").squeeze(drop=True)
    dtm.update(x=grid.x.values, y=grid.y.values)
    return folder / "out", result, dtm


def _assert_georeferenced(ds, names, dtm):
    """``ds`` (opened without options) carries the DTM's CRS, transform and cell centres, on itself and on each
    of ``names``."""
    assert "spatial_ref" in ds.coords and "spatial_ref" not in ds.data_vars
    assert ds.spatial_ref.dtype == np.int32  # CF-1.8 has no 64-bit integers (rioxarray makes it int64)
    assert ds.rio.crs == dtm["crs"] and ds.rio.transform() == dtm["transform"]
    assert ds.x.dtype == ds.y.dtype == np.float64
    np.testing.assert_array_equal(ds.x.values, dtm["x"])
    np.testing.assert_array_equal(ds.y.values, dtm["y"])
    for name in names:
        assert ds[name].rio.crs == dtm["crs"], name
        assert ds[name].rio.transform() == dtm["transform"], name
        assert ds[name].attrs["grid_mapping"] == "spatial_ref", name
        assert ds[name].dtype == np.float32 and ds[name].encoding["zlib"], name


def test_hazard_nc_opens_with_the_dtm_crs_and_float32_maps(run):
    out, result, dtm = run
    with xr.open_dataset(out / "hazard.nc") as ds:
        assert ds.attrs["Conventions"] == "CF-1.8"
        assert set(ds.data_vars) == set(MAPS)
        _assert_georeferenced(ds, MAPS, dtm)
        for name, (units, long_name) in MAPS.items():
            assert ds[name].attrs["units"] == units and ds[name].attrs["long_name"] == long_name
            np.testing.assert_array_equal(ds[name].values, result.maps[name].values.astype(np.float32))
        assert ds.x.attrs["standard_name"] == "projection_x_coordinate" and ds.x.attrs["units"] == "m"
        # arrival time: NaN is "never reached", kept as the fill value, not a number
        arrival = ds.arrival_time.values
        assert np.isnan(ds.arrival_time.encoding["_FillValue"])
        assert np.isnan(arrival).any() and (np.isfinite(arrival) & (arrival > 0)).any()
        assert np.array_equal(np.isnan(arrival), np.isnan(result.maps.arrival_time.values))
    with netCDF4.Dataset(out / "hazard.nc") as nc:
        assert "_FillValue" not in nc["x"].ncattrs() and "_FillValue" not in nc["y"].ncattrs()
        assert nc["max_flow_height"].filters()["zlib"]


def test_hazard_nc_reads_georeferenced_through_gdal(run):
    out, _, dtm = run
    with rasterio.open(f"netcdf:{out / 'hazard.nc'}:max_flow_height") as src:
        assert src.crs == dtm["crs"] and src.transform == dtm["transform"] and src.dtypes == ("float32",)


def test_snapshots_and_checkpoints_open_with_the_crs(run):
    out, result, dtm = run
    with xr.open_dataset(out / "snapshots.nc") as ds:
        _assert_georeferenced(ds, SNAPSHOTS, dtm)
        assert list(ds.time.values) == [0.0, 5.0] and ds.time.attrs["units"] == "s"
        for name, units in SNAPSHOTS.items():
            assert ds[name].attrs["units"] == units
            np.testing.assert_array_equal(ds[name].values, result.snapshots[name].values.astype(np.float32))
    with xr.open_dataset(out / "checkpoints.nc") as ds:
        assert ds.rio.crs == dtm["crs"]  # the checkpoint lines' CRS (geometry_wkt)
        assert ds.discharge.dtype == np.float64 and ds.discharge.attrs["units"] == "m3 s-1"
        np.testing.assert_array_equal(ds.passed_volume.values, result.checkpoints.passed_volume.values)


def test_geotiffs_keep_crs_transform_and_nan_nodata(run):
    out, result, dtm = run
    for name in MAPS:
        da = rioxarray.open_rasterio(out / f"{name}.tif").squeeze(drop=True)
        assert da.rio.crs == dtm["crs"] and da.rio.transform() == dtm["transform"], name
        assert da.dtype == np.float32 and np.isnan(da.rio.nodata), name
        np.testing.assert_array_equal(da.values, result.maps[name].values.astype(np.float32))


def test_write_netcdf_names_the_grid_mapping_among_the_coordinates(tmp_path):
    """The cause: without ``spatial_ref`` in a map's ``coordinates`` attribute, xarray's default reading leaves it
    a data variable and rioxarray finds no CRS. Other coordinates of the map are listed too, and a dataset read
    that old way (spatial_ref a data variable) is written georeferenced again."""
    dtm = hs.plane_dtm()
    ds = xr.Dataset({"h": dtm, "t": dtm.isel(x=0)}).assign_coords(member=3, band_name=("y", ["b"] * dtm.y.size))
    ds = ds.rio.write_crs(hs.CRS).rio.write_transform(dtm.rio.transform())
    write_netcdf(ds, tmp_path / "a.nc")
    with netCDF4.Dataset(tmp_path / "a.nc") as nc:
        assert nc["h"].getncattr("coordinates") == "spatial_ref band_name member"
        assert nc["h"].getncattr("grid_mapping") == "spatial_ref"
        assert nc["t"].dtype == np.float64  # on y only: not a map, kept as it is
    with xr.open_dataset(tmp_path / "a.nc") as back:
        assert {"spatial_ref", "member", "band_name"} <= set(back.coords)
        assert back.h.rio.crs == hs.CRS and back.h.rio.transform() == dtm.rio.transform()
        old_style = back.reset_coords("spatial_ref")
        assert old_style.h.rio.crs is None  # what users got before
        write_netcdf(old_style, tmp_path / "b.nc")
    with xr.open_dataset(tmp_path / "b.nc") as again:
        assert again.h.rio.crs == hs.CRS
        np.testing.assert_array_equal(again.h.values, dtm.values.astype(np.float32))


@pytest.fixture(scope="module")
def ensemble_run(tmp_path_factory):
    """A real, tiny uncertain ensemble: baseline and one screen, two members each."""
    import distributed

    folder = tmp_path_factory.mktemp("ens")
    scene = hazard.Scene.from_toml(hs.write_scene(folder, hs.saturated_scene()))
    line, crs = ensemble.path_line_of(scene)
    cands = placements.along_path(line, [150.0], length=20.0, width=100.0, crs=crs)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0") as c, \
            distributed.Client(c, set_as_default=False) as client:
        res = ensemble.run_ensemble(scene, cands, out_dir=folder / "out", client=client, progress=False, members=2,
                                    parameters={"friction_angle": ("uniform", 17.0, 19.0)}, checkpoint="lower",
                                    thresholds={"max_flow_height": [0.5, 1.0]})
    assert res.failed == 0
    with rasterio.open(folder / "dtm.tif") as src:
        dtm = {"crs": src.crs, "transform": src.transform}
    grid = rioxarray.open_rasterio(folder / "dtm.tif").squeeze(drop=True)
    dtm.update(x=grid.x.values, y=grid.y.values)
    return folder / "out", res, dtm


def test_scenario_store_files_are_georeferenced_compressed_float32(ensemble_run):
    out, res, dtm = ensemble_run
    files = sorted((out / "scenarios").glob("*.nc"))
    assert len(files) == 4
    for f in files:
        with xr.open_dataset(f) as ds:
            assert set(ds.data_vars) == set(MAPS) and ds.attrs["Conventions"] == "CF-1.8"
            _assert_georeferenced(ds, MAPS, dtm)
            for name, (units, _) in MAPS.items():
                assert ds[name].attrs["units"] == units
            # uncompressed float64 (as before) would be 8 bytes a cell per map
            assert f.stat().st_size < 0.5 * 8 * len(MAPS) * ds.x.size * ds.y.size
            np.testing.assert_array_equal(ds.max_flow_height.values,
                                          res.load_maps(ds.attrs["scenario"]).max_flow_height.values)


def test_probability_ensemble_and_ranking_files_open_as_a_user_would(ensemble_run):
    out, res, dtm = ensemble_run
    with xr.open_dataset(out / "probability.nc") as ds:
        names = ["probability_max_flow_height"]
        assert list(ds.data_vars) == names and ds.attrs["Conventions"] == "CF-1.8"
        _assert_georeferenced(ds, names, dtm)
        p = ds.probability_max_flow_height
        assert p.attrs["units"] == "1" and ds.threshold_max_flow_height.attrs["units"] == "m"
        # the fraction of the baseline's members above 0.5 m, from the members' files as a user opens them
        keys = res.scenarios["scenario"].values[res.scenarios["screens"].values == "none"]
        heights = [res.load_maps(str(k)).max_flow_height.values for k in keys]
        expected = np.mean([np.nan_to_num(h, nan=-np.inf) > 0.5 for h in heights], axis=0)
        assert 0.0 < expected.mean() < 1.0
        np.testing.assert_array_equal(p.sel(screens="none", threshold_max_flow_height=0.5).values, expected)
    with xr.open_dataset(out / "ensemble.nc") as ds:
        assert ds.attrs["Conventions"] == "CF-1.8" and ds.sizes["scenario"] == 4
        assert ds.member.dtype == np.int32 and sorted(ds.member.values) == [0, 0, 1, 1]
        for name in ensemble.METRICS:
            assert ds[name].attrs["units"] == ensemble.METRICS[name][0]
        np.testing.assert_array_equal(ds.volume_passed.values, res.scenarios.volume_passed.values)
    with xr.open_dataset(out / "ranking.nc") as ds:
        assert ds.attrs["Conventions"] == "CF-1.8"
        assert list(ds.placement.values) == ["none", "s150"] and ds.margin.attrs["units"] == "m3"


def test_checkpoints_without_a_crs_open_without_one(tmp_path):
    import shapely

    from hazard.inputs.checkpoints import CrossingRecorder, orient_checkpoint

    rec = CrossingRecorder(checkpoints=[orient_checkpoint("c", shapely.LineString([(1.0, -1.0), (1.0, 1.0)]))])
    for t in (0.0, 1.0):
        rec.observe(t, {"id": np.arange(1), "x": np.array([2.0 * t]), "y": np.zeros(1), "speed": np.ones(1),
                        "volume": np.full(1, 3.0)})
    write_netcdf(rec.checkpoint_dataset(released_volume=3.0), tmp_path / "c.nc")
    with xr.open_dataset(tmp_path / "c.nc") as ds:
        assert ds.rio.crs is None and "crs" not in ds.attrs  # an empty "crs" attribute made rioxarray raise
        assert float(ds.volume_passed[0]) == 3.0
