"""Bad input: each gives a HazardInputError naming the file, the field and the fix, before anything is written
(issue 4, §8). The command line turns it into exit code 2 (tests/hazard/test_hazard_cli.py)."""

from __future__ import annotations

import geopandas as gpd
import hazard_scenes as hs
import numpy as np
import pytest
import shapely

import debrisflow
from hazard import HazardInputError, Scene, run_scene
from hazard.pipeline.prepare import prepare


def _scene(tmp_path, **changes) -> Scene:
    return Scene.from_toml(hs.write_scene(tmp_path)).replace(**changes)


def _fails(scene_or_callable, *words, out=None):
    """Assert a HazardInputError whose message holds every word; no output folder left behind."""
    with pytest.raises(HazardInputError) as e:
        if callable(scene_or_callable):
            scene_or_callable()
        else:
            run_scene(scene_or_callable, out_dir=out)
    msg = str(e.value)
    for w in words:
        assert w in msg, msg
    assert isinstance(e.value, debrisflow.InputError)
    assert e.value.fix and e.value.field
    if out is not None:
        assert not out.exists()
        assert not list(out.parent.glob(f".{out.name}.tmp-*"))
    return e.value


def test_dtm_in_geographic_crs(tmp_path):
    da = hs.plane_dtm()
    geo = da.assign_coords(x=np.linspace(11.0, 11.1, da.x.size), y=np.linspace(47.1, 47.0, da.y.size))
    geo = geo.rio.write_crs("EPSG:4326").rio.write_transform()
    geo.rio.to_raster(tmp_path / "geo.tif")
    scene = _scene(tmp_path, dtm=str(tmp_path / "geo.tif"))
    _fails(scene, "geo.tif", "CRS", "geographic", "gdalwarp", out=tmp_path / "out")


def test_dtm_without_crs(tmp_path):
    import rasterio

    da = hs.plane_dtm()
    with rasterio.open(tmp_path / "nocrs.tif", "w", driver="GTiff", height=da.shape[0], width=da.shape[1],
                       count=1, dtype="float64", transform=da.rio.transform()) as dst:
        dst.write(da.values, 1)
    _fails(_scene(tmp_path, dtm=str(tmp_path / "nocrs.tif")), "nocrs.tif", "no CRS", "-a_srs",
           out=tmp_path / "out")


def test_in_memory_dtm_without_crs(tmp_path):
    da = hs.plane_dtm().drop_vars("spatial_ref")
    da.attrs.clear()
    _fails(lambda: prepare(Scene.build(dtm=da, release=hs.release_gdf(), release_thickness=1.0)),
           "<dtm DataArray>", "no CRS")


def test_vector_without_crs(tmp_path):
    gdf = hs.release_gdf().set_crs(None, allow_override=True)
    gdf.to_file(tmp_path / "nocrs.geojson")
    scene = _scene(tmp_path, release=str(tmp_path / "nocrs.geojson"), release_layer=None)
    # GeoJSON without CRS is read as WGS84 by GDAL; a GeoDataFrame shows the check itself
    _fails(lambda: prepare(scene.replace(release=gdf)), "<release GeoDataFrame>", "no CRS", "set_crs")


def test_release_outside_the_dtm(tmp_path):
    far = hs.release_gdf()
    far["geometry"] = far.geometry.translate(10_000.0, 0.0)
    _fails(_scene(tmp_path, release=far, release_layer=None), "release polygon lies outside the DTM",
           "feature 0 geometry", out=tmp_path / "out")
    half = hs.release_gdf()
    half["geometry"] = half.geometry.translate(-40.0, 0.0)
    _fails(_scene(tmp_path, release=half, release_layer=None), "extends outside the DTM")


def test_release_over_nodata(tmp_path):
    da = hs.plane_dtm()
    values = da.values.copy()
    values[:, 6:9] = -9999.0  # x 30..45 m: under the release
    da = da.copy(data=values).rio.write_nodata(-9999.0)
    da.rio.to_raster(tmp_path / "holes.tif")
    _fails(_scene(tmp_path, dtm=str(tmp_path / "holes.tif")), "layers.gpkg", "release polygon lies over",
           "nodata", out=tmp_path / "out")


def test_empty_and_invalid_polygons(tmp_path):
    empty = gpd.GeoDataFrame({"thickness": [1.0]}, geometry=[shapely.Polygon()], crs=hs.CRS)
    _fails(_scene(tmp_path, release=empty, release_layer=None), "empty geometry", "feature 0")
    bowtie = shapely.Polygon([(hs.X0 + 20, hs.Y0 + 60), (hs.X0 + 60, hs.Y0 + 90), (hs.X0 + 60, hs.Y0 + 60),
                              (hs.X0 + 20, hs.Y0 + 90)])
    invalid = gpd.GeoDataFrame({"thickness": [1.0]}, geometry=[bowtie], crs=hs.CRS)
    _fails(_scene(tmp_path, release=invalid, release_layer=None), "invalid geometry", "Self-intersection",
           "Fix geometries")


def test_thickness_not_positive_or_missing(tmp_path):
    _fails(lambda: _scene(tmp_path, release_thickness_attribute=None, release_thickness=0.0),
           "[release] thickness", "must be > 0")
    _fails(lambda: _scene(tmp_path, release_thickness_attribute=None), "[release] thickness", "missing")
    bad = hs.release_gdf(thickness=-1.0)
    _fails(_scene(tmp_path, release=bad, release_layer=None), "attribute 'thickness'", "must be finite and > 0")
    nan = hs.release_gdf(thickness=np.nan)
    _fails(_scene(tmp_path, release=nan, release_layer=None), "attribute 'thickness'", "nan")
    _fails(_scene(tmp_path, release_thickness_attribute="depth"), "attribute 'depth'", "missing from the layer")


def test_screen_outside_the_dtm(tmp_path):
    far = hs.screen_gdf()
    far["geometry"] = far.geometry.translate(0.0, 5_000.0)
    scene = _scene(tmp_path, porosity=0.4, hydraulic_conductivity=1e-4, oedometer_modulus=1e6, screens=far)
    _fails(scene, "<screens GeoDataFrame>", "screen polygon lies outside the DTM", out=tmp_path / "out")


def test_checkpoint_line_outside_the_dtm(tmp_path):
    lines = hs.checkpoint_gdf()
    lines["geometry"] = lines.geometry.translate(0.0, 100.0)  # pokes out of the northern edge
    _fails(_scene(tmp_path, checkpoints=lines, checkpoints_layer=None), "checkpoint line extends outside",
           out=tmp_path / "out")


def test_unknown_scene_keys(tmp_path):
    path = hs.write_scene(tmp_path)
    path.write_text(path.read_text().replace("[run]", "[run]\nend_tme = 3.0"))
    _fails(lambda: Scene.from_toml(path), "scene.toml", "[run] end_tme", "unknown key", "end_time")
    path.write_text(hs.SCENE_TOML + "\n[screen]\npath = 'x'\n")
    _fails(lambda: Scene.from_toml(path), "screen", "unknown section")


@pytest.mark.parametrize("key, value, words", [
    ("friction_angle", float("nan"), ("[material] friction_angle", "NaN")),
    ("density", -2000.0, ("[material] density", "must be > 0")),
    ("end_time", 0.0, ("[run] end_time", "must be > 0")),
    ("node_spacing", -1.0, ("[run] node_spacing",)),
    ("turbulence", float("inf"), ("[material] turbulence", "infinite")),
    ("pore_pressure_ratio", -0.5, ("[release] pore_pressure_ratio", ">= 0")),
])
def test_negative_or_nan_parameters(tmp_path, key, value, words):
    _fails(lambda: _scene(tmp_path, **{key: value}), "scene.toml", *words)


def test_nan_in_the_scene_file(tmp_path):
    path = hs.write_scene(tmp_path)
    path.write_text(path.read_text().replace("friction_angle = 18.0", "friction_angle = nan"))
    _fails(lambda: Scene.from_toml(path), "[material] friction_angle", "NaN")


def test_unreadable_files(tmp_path):
    (tmp_path / "garbage.tif").write_bytes(b"not a raster")
    hs.write_scene(tmp_path)
    _fails(_scene(tmp_path, dtm=str(tmp_path / "garbage.tif")), "garbage.tif", "cannot read as a raster",
           out=tmp_path / "out")
    (tmp_path / "garbage.gpkg").write_bytes(b"not a geopackage")
    _fails(_scene(tmp_path, release=str(tmp_path / "garbage.gpkg")), "garbage.gpkg", "cannot read as a vector")
    _fails(_scene(tmp_path, release_layer="nope"), "layer 'nope'", "no such layer in the file",
           "give one of its layers: 'release', 'checkpoints'")
    _fails(lambda: _scene(tmp_path, dtm=str(tmp_path / "missing.tif")), "[dtm] path", "does not exist")
    _fails(lambda: Scene.from_toml(tmp_path / "missing.toml"), "missing.toml", "cannot read the scene file")
    (tmp_path / "broken.toml").write_text("[dtm\npath = 1")
    _fails(lambda: Scene.from_toml(tmp_path / "broken.toml"), "broken.toml", "not valid TOML")


def test_material_keys_the_law_does_not_take(tmp_path):
    _fails(lambda: _scene(tmp_path, viscosity=10.0), "[material]", "does not take viscosity")


def test_pore_pressure_needs_its_section_and_porosity(tmp_path):
    _fails(lambda: _scene(tmp_path, pore_pressure_ratio=0.5), "[release] pore_pressure_ratio", "[pore_pressure]")
    _fails(lambda: _scene(tmp_path, hydraulic_conductivity=1e-4, oedometer_modulus=1e6), "[material] porosity")
    _fails(lambda: _scene(tmp_path, screens=hs.screen_gdf()), "[screens]", "[pore_pressure]")


def test_reprojected_vectors_keep_the_volume(tmp_path, caplog):
    release = hs.release_gdf().to_crs("EPSG:4326")
    scene = _scene(tmp_path, release=release, release_layer=None)
    with caplog.at_level("INFO", logger="hazard"):
        p = prepare(scene)
    assert any("reprojecting release polygons from EPSG:4326" in r.getMessage() for r in caplog.records)
    cos = np.cos(np.radians(hs.SLOPE_DEG))
    expected = 40.0 * 30.0 * hs.THICKNESS / cos
    assert p.release.nodes.total_volume == pytest.approx(expected, rel=0.01)


def test_level_the_inputs_cannot_support(tmp_path):
    _fails(_scene(tmp_path, run_model="2P"), "scene.toml", "scene", out=tmp_path / "out")


def test_wrong_layer_name_lists_the_file_layers(tmp_path):
    path = hs.write_scene(tmp_path)
    path.write_text(path.read_text().replace('layer = "checkpoints"', 'layer = "checkpoint"'))
    e = _fails(Scene.from_toml(path), "layers.gpkg", "layer 'checkpoint'", "no such layer in the file",
               out=tmp_path / "out")
    assert e.fix == ("did you mean 'checkpoints'? give one of its layers: 'release', 'checkpoints', 'path', "
                     "'screens'")
    assert "ogrinfo" not in str(e)


def test_dimensionless_attribute_has_no_stray_unit(tmp_path):
    gdf = hs.release_gdf()
    gdf["ru"] = [2.0]
    scene = _scene(tmp_path, release={"path": gdf, "layer": None}, porosity=0.4, hydraulic_conductivity=1e-4,
                   oedometer_modulus=1e6, pore_pressure_ratio_attribute="ru")
    e = _fails(lambda: prepare(scene), "attribute 'ru'", "must be finite and >= 0 and <= 1.5")
    assert str(e).endswith("give pore-pressure ratio Ru") and "(-)" not in str(e) and " in -" not in str(e)
