"""hazard.run_scene on a small synthetic scene: volumes, maps on the DTM grid, files, checkpoints."""

from __future__ import annotations

import json

import hazard_scenes as hs
import numpy as np
import pytest
import rasterio
import rioxarray
import xarray as xr

from debrisflow.sph import VOL, X
from hazard import MAPS, Scene, run_scene
from hazard.inputs.checkpoints import Checkpoint, CrossingRecorder, crossings
from hazard.common.errors import HazardInputError


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plane")
    scene = Scene.from_toml(hs.write_scene(folder))
    result = run_scene(scene, out_dir=folder / "out")
    return folder, scene, result


def test_release_volume_is_polygon_area_times_thickness(run):
    _, _, result = run
    expected = 40.0 * 30.0 * hs.THICKNESS / np.cos(np.radians(hs.SLOPE_DEG))  # bed-normal thickness
    s = result.summary
    assert s["volumes_m3"]["released"] == pytest.approx(expected, rel=0.01)
    assert s["release"]["area_m2"] == pytest.approx(1200.0, rel=1e-9)
    assert s["nodes"]["count"] == result.prepared.release.nodes.count > 100
    v = s["volumes_m3"]
    assert v["final"] + v["left_terrain"] == pytest.approx(v["released"], rel=1e-9)


def test_maps_match_the_table_and_the_dtm_grid(run):
    folder, _, result = run
    ds = result.maps
    assert set(ds.data_vars) == set(MAPS)
    for name, (units, long_name) in MAPS.items():
        assert ds[name].attrs["units"] == units and ds[name].attrs["long_name"] == long_name
        assert ds[name].dims == ("y", "x")
    dtm = rioxarray.open_rasterio(folder / "dtm.tif").squeeze(drop=True)
    np.testing.assert_array_equal(ds.x.values, dtm.x.values)
    np.testing.assert_array_equal(ds.y.values, dtm.y.values)
    assert ds.rio.crs == dtm.rio.crs and ds.rio.transform() == dtm.rio.transform()
    assert ds.attrs["Conventions"] == "CF-1.8"
    h = ds.max_flow_height.values
    assert 1.0 < np.nanmax(h) < 2.5
    # the flow went down the slope: the heights' centroid lies below the release
    cx = float((ds.x * ds.max_flow_height).sum() / ds.max_flow_height.sum())
    assert cx > hs.X0 + 60.0
    assert float(np.nanmax(ds.max_impact_pressure)) == pytest.approx(
        2000.0 * float(np.nanmax(ds.max_flow_speed)) ** 2 / 1000.0, rel=0.05)


def test_files_round_trip_through_rasterio_and_netcdf(run):
    folder, _, result = run
    out = folder / "out"
    with rasterio.open(folder / "dtm.tif") as src:
        transform, crs, shape = src.transform, src.crs, src.shape
    for name in MAPS:
        with rasterio.open(out / f"{name}.tif") as tif:
            assert tif.transform == transform and tif.crs == crs and tif.shape == shape
            np.testing.assert_allclose(tif.read(1), result.maps[name].values.astype(np.float32), equal_nan=True)
    with xr.open_dataset(out / "hazard.nc") as ds:
        assert ds.rio.crs == crs and ds.rio.transform() == transform
        np.testing.assert_allclose(ds.max_flow_height.values, result.maps.max_flow_height.values, equal_nan=True)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scene_hash"] == result.summary["scene_hash"] and len(summary["scene_hash"]) == 64
    assert {"released", "entrained", "drained", "left_terrain", "final"} <= set(summary["volumes_m3"])
    assert summary["model"]["level"] == "1P" and summary["model"]["reason"]
    assert summary["run"]["steps"] > 0 and summary["run"]["wall_time_s"] > 0
    assert "numpy" in summary["versions"]
    assert summary["scene_content"]["material"]["friction_angle"] == 18.0
    assert (out / "quicklook.png").stat().st_size > 10_000
    import geopandas as gpd

    measures = gpd.read_file(out / "measures.gpkg", layer="checkpoints")
    assert list(measures.name) == ["upper", "lower"] and measures.crs == crs
    assert measures.volume_passed_m3[0] == pytest.approx(result.summary["checkpoints"][0]["volume_passed_m3"])
    assert not list(folder.glob(".out.tmp-*"))


def test_checkpoint_volume_matches_the_nodes_below_it(run):
    _, _, result = run
    cp = result.checkpoints
    assert list(cp.checkpoint.values) == ["upper", "lower"]
    import shapely

    line = shapely.from_wkt(str(cp.geometry_wkt.values[0]))
    assert line.equals_exact(hs.checkpoint_gdf().geometry.values[0], 1e-3) and cp.attrs["crs"] == hs.CRS
    final = result.simulation.final
    below = float(final[final[:, X] > hs.X0 + 120.0, VOL].sum())
    passed = float(cp.volume_passed.sel(checkpoint="upper"))
    assert passed > 0.3 * result.summary["volumes_m3"]["released"]
    # a daughter of a split is counted from its split point and a merged pair as the node that stays, so a split
    # or merge near the line moves a little volume across it (docs/model.md §8.11; measured 0.28 %)
    assert passed == pytest.approx(below, rel=5e-3)
    q = cp.discharge.sel(checkpoint="upper").values
    dt = np.diff(cp.time.values, prepend=0.0)
    assert float(np.sum(q * dt)) == pytest.approx(passed, rel=1e-9)
    peak = float(cp.peak_speed.sel(checkpoint="upper"))
    assert 0.0 < peak <= float(np.nanmax(result.maps.max_flow_speed)) * 1.5
    s = {c["name"]: c for c in result.summary["checkpoints"]}
    assert s["upper"]["ratio_to_released"] == pytest.approx(passed / result.summary["volumes_m3"]["released"])
    runout = result.summary["runout"]
    assert 100.0 < runout["runout_m"] <= runout["path_length_m"]


def test_crossings_are_signed_along_the_path():
    cp = Checkpoint(name="c", vertices=np.array([[0.0, -1.0], [0.0, 0.0], [0.0, 1.0]]),
                    downstream=np.array([1.0, 1.0]))  # set below
    import shapely

    from hazard.inputs.checkpoints import orient_checkpoint

    cp = orient_checkpoint("c", shapely.LineString(cp.vertices), shapely.LineString([(-5, 0.2), (5, 0.2)]))
    a = np.array([[-1.0, 0.5], [1.0, 0.5], [-1.0, 0.0], [-1.0, 3.0], [-1.0, -0.5]])
    b = np.array([[1.0, 0.5], [-1.0, 0.5], [1.0, 0.0], [1.0, 3.0], [-0.5, -0.5]])
    np.testing.assert_array_equal(crossings(a, b, cp), [1.0, -1.0, 1.0, 0.0, 0.0])  # through a vertex: once


def test_recorder_integrates_a_steady_stream():
    import shapely

    from hazard.inputs.checkpoints import orient_checkpoint

    cp = orient_checkpoint("c", shapely.LineString([(10.0, -5.0), (10.0, 5.0)]),
                           shapely.LineString([(0.0, 0.0), (20.0, 0.0)]))
    rec = CrossingRecorder(checkpoints=[cp])
    x0 = np.arange(0.0, 10.0, 0.5)  # 20 nodes, 2 m³ each, moving at 1 m/s
    for t in np.arange(0.0, 12.01, 0.25):
        rec.observe(t, {"id": np.arange(x0.size), "x": x0 + t, "y": np.zeros(x0.size),
                        "speed": np.ones(x0.size), "volume": np.full(x0.size, 2.0)})
    ds = rec.checkpoint_dataset(released_volume=40.0)
    assert float(ds.volume_passed[0]) == pytest.approx(40.0)
    assert float(ds.ratio_to_released[0]) == pytest.approx(1.0)
    q = ds.discharge[0].values
    t = ds.time.values
    steady = (t > 1.0) & (t <= 9.0)
    assert np.mean(q[steady]) == pytest.approx(2.0 / 0.5 * 1.0, rel=0.01)  # 2 m³ per 0.5 m at 1 m/s
    assert float(ds.peak_speed[0]) == 1.0


def test_write_keeps_files_it_did_not_write(run, tmp_path):
    from hazard.common.errors import HazardInputError

    _, _, result = run
    out = tmp_path / "o"
    out.mkdir()
    (out / "notes.txt").write_text("old")
    with pytest.raises(HazardInputError, match="did not write"):
        result.write(out, quicklook=False, geotiff=False)
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    result.write(out, quicklook=False, geotiff=False, overwrite=True)
    assert (out / "notes.txt").read_text() == "old" and (out / "hazard.nc").exists()
    # its own outputs are replaced, a file of an earlier write that is no longer written goes, the user's stays
    result.write(out, quicklook=False, geotiff=True, overwrite=True)
    assert (out / "max_flow_height.tif").exists()
    result.write(out, quicklook=False, geotiff=False, overwrite=True)
    assert not (out / "max_flow_height.tif").exists() and (out / "notes.txt").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


def test_in_memory_scene_with_snapshots(tmp_path):
    scene = Scene.build(dtm=hs.plane_dtm(), release=hs.release_gdf(), release_thickness=1.5, friction_angle=20.0,
                        turbulence=500.0, end_time=6.0, node_spacing=3.0, snapshot_times=[0.0, 5.0],
                        output_quicklook=False)
    result = run_scene(scene, out_dir=tmp_path / "mem")
    snaps = result.snapshots
    assert snaps.flow_height.dims == ("time", "y", "x") and list(snaps.time.values) == [0.0, 5.0]
    cos = np.cos(np.radians(hs.SLOPE_DEG))
    released = result.summary["volumes_m3"]["released"]
    assert released == pytest.approx(1200.0 * 1.5 / cos, rel=0.01)
    for k in range(2):
        on_grid = float(snaps.flow_height.isel(time=k).sum()) / cos * hs.CELL**2
        assert on_grid == pytest.approx(released, rel=0.03)
    with xr.open_dataset(tmp_path / "mem" / "snapshots.nc") as ds:
        assert ds.rio.crs == result.maps.rio.crs
    assert not (tmp_path / "mem" / "quicklook.png").exists()
    assert result.summary["scene"] == "<scene>" and "checkpoints" not in result.summary


def test_erosion_enters_the_mass_balance_and_the_map():
    bed = hs.release_gdf()
    bed["geometry"] = [hs.box(60.0, 200.0, 40.0, 110.0)]
    scene = Scene.build(dtm=hs.plane_dtm(), release=hs.release_gdf(), release_thickness=2.0, friction_angle=18.0,
                        turbulence=500.0, end_time=25.0, node_spacing=3.0, erosion=bed, erosion_depth=0.2,
                        erosion_rate=0.01, output_quicklook=False)
    result = run_scene(scene)
    v = result.summary["volumes_m3"]
    assert v["entrained"] > 0.2 * v["released"]
    assert v["final"] + v["left_terrain"] == pytest.approx(v["released"] + v["entrained"], rel=1e-9)
    depth = result.maps.erosion_depth
    assert float(depth.max()) == pytest.approx(0.2)  # the erodible depth caps it
    assert float(depth.sum()) * hs.CELL**2 == pytest.approx(v["entrained"], rel=1e-6)
    assert float(depth.where(depth.x < hs.X0 + 55.0).max()) == 0.0  # nothing outside the erodible bed
    # 25 s on this plane is not enough to come to rest, and the summary says so (and nothing else)
    assert len(result.summary["notes"]) == 1 and "still moving" in result.summary["notes"][0]


def test_release_areas_with_their_own_friction_angle():
    """Two release polygons side by side, φ = 10° and φ = 45° from a polygon attribute: the second (steeper than
    the 25° slope) stays put while the first runs out, and the run passes one basal law per area to the core."""
    import geopandas as gpd

    rel = gpd.GeoDataFrame({"phi": [10.0, 45.0]},
                           geometry=[hs.box(20.0, 50.0, 20.0, 60.0), hs.box(20.0, 50.0, 90.0, 130.0)], crs=hs.CRS)
    scene = Scene.build(dtm=hs.plane_dtm(), release=rel, release_thickness=1.0, law="frictional",
                        friction_angle=20.0, release_friction_angle_attribute="phi", end_time=6.0, node_spacing=3.0,
                        output_quicklook=False)
    result = run_scene(scene)
    h = result.maps.max_flow_height

    def front(ylo, yhi):  # farthest x (from X0) where the area's flow exceeded 5 cm
        band = h.where((h.y > hs.Y0 + ylo) & (h.y < hs.Y0 + yhi)).fillna(0.0).max("y")
        return float(band.x.where(band > 0.05).max()) - hs.X0

    assert front(0.0, 75.0) > 90.0  # φ = 10° on 25°: runs out
    assert front(75.0, 150.0) < 60.0  # φ = 45°: held, only its edge slumps (released up to x = 50 m)
    with pytest.raises(HazardInputError, match="phi2"):
        run_scene(scene.replace(release_friction_angle_attribute="phi2"))


def test_result_table_formats_counts_and_spacing():
    """The printed table: thousands separators and the node spacing to the centimetre (issue 11: it printed
    ``6243 at 4.99768 m``)."""
    from hazard.pipeline.outputs import format_table

    summary = {
        "model": {"level": "1P", "reason": "no pore pressure"},
        "nodes": {"count": 6243, "spacing_m": 4.99768},
        "run": {"steps": 12345, "simulated_time_s": 150.0, "status": "reached end time", "wall_time_s": 61.23},
        "volumes_m3": {"released": 21571.99, "entrained": 1254.8, "drained": 2.9, "left_terrain": 0.0,
                       "final": 22826.8},
        "peaks": {"max_flow_height_m": 13.21, "max_flow_speed_m_s": 33.5, "max_impact_pressure_kPa": 2239.4,
                  "affected_area_m2": 82300.0},
        "runout": {"runout_m": 1357.25, "path_length_m": 2175.95},
        "checkpoints": [{"name": "c", "volume_passed_m3": 16080.7, "ratio_to_released": 0.746,
                         "peak_speed_m_s": 11.46}],
        "screens": [{"name": "s", "crossed_volume_m3": 18439.6, "drained_volume_m3": None}],
    }
    rows = dict(line.strip().split("  ", 1) for line in format_table(summary).splitlines())
    rows = {k.strip(): v.strip() for k, v in rows.items()}
    assert rows["nodes"] == "6,243 nodes at 5.00 m"
    assert rows["steps / simulated"] == "12,345 / 150.0 s (reached end time)"
    assert rows["released"] == "21,572 m³" and rows["affected area"] == "82,300 m²"
    assert rows["max impact pressure"] == "2,239 kPa"
    assert rows["runout along path"] == "1,357 m of 2,176 m"
    assert rows["checkpoint c"] == "16,081 m³ passed (75 % of released), peak 11.5 m/s"
    assert rows["screen s"] == "18,440 m³ crossed, drained n/a"


def test_a_run_ended_by_the_energy_criterion_says_how_much_still_moved():
    # the same plane as above: a loose energy threshold ends it while its front still slides
    scene = Scene.build(dtm=hs.plane_dtm(), release=hs.release_gdf(), release_thickness=2.0, friction_angle=18.0,
                        turbulence=500.0, end_time=200.0, node_spacing=3.0, kinetic_energy_fraction=0.2,
                        output_quicklook=False)
    result = run_scene(scene)
    run, v = result.summary["run"], result.summary["volumes_m3"]
    assert run["status"] == "kinetic energy below threshold" and run["simulated_time_s"] < 200.0
    final = result.simulation.final_nodes()
    speed = np.hypot(final["vx"], final["vy"])
    assert run["max_speed_at_end_m_s"] == pytest.approx(float(speed.max())) and speed.max() > 0.01
    moving = float(final["volume"][speed > 0.01].sum())
    assert run["moving_volume_at_end_m3"] == pytest.approx(moving) and 0.0 < moving <= v["final"] * (1 + 1e-12)
    (note,) = result.summary["notes"]
    assert note.startswith("practically at rest: the kinetic energy fell below 0.2 of its peak at ")
    assert f"({100 * moving / v['final']:.1f} % of the final volume)" in note and f"{speed.max():.2f} m/s" in note
    assert "comment" not in result.maps.deposit_height.attrs
