"""hazard.pipeline.prepare: release from a thickness raster, erodible depth and screen labels on the grid,
orientation."""

from __future__ import annotations

import hazard_scenes as hs
import numpy as np
import pytest

from hazard import Scene
from hazard.pipeline.prepare import prepare


def _base(**changes):
    scene = Scene.build(dtm=hs.plane_dtm(), release=hs.release_gdf(), release_thickness=2.0, node_spacing=2.5)
    return scene.replace(**changes)


def test_thickness_raster_release(tmp_path):
    dtm = hs.plane_dtm()
    inside = (dtm.x > hs.X0 + 20) & (dtm.x < hs.X0 + 60) & (dtm.y > hs.Y0 + 60) & (dtm.y < hs.Y0 + 90)
    thickness = (dtm * 0 + 1.5).where(inside, 0.0)
    thickness.rio.to_raster(tmp_path / "h.tif")
    scene = Scene.build(dtm=dtm, release_thickness_raster=str(tmp_path / "h.tif"), node_spacing=2.0)
    p = prepare(scene)
    area = float(inside.sum()) * hs.CELL**2
    expected = area * 1.5 / np.cos(np.radians(hs.SLOPE_DEG))
    assert p.release.expected_volume_m3 == pytest.approx(expected, rel=1e-9)
    # the lattice samples the raster bilinearly: the edges smear by about a cell, the volume holds within 5 %
    assert p.release.nodes.total_volume == pytest.approx(expected, rel=0.05)


def test_erodible_depth_and_screen_labels_on_the_grid():
    erosion = hs.release_gdf()
    erosion["geometry"] = [hs.box(100.0, 150.0, 50.0, 100.0)]
    erosion["depth"] = [0.3]
    scene = _base(erosion=erosion, erosion_depth_attribute="depth", erosion_rate=0.01, porosity=0.4,
                  hydraulic_conductivity=1e-5, oedometer_modulus=1e6, screens=hs.screen_gdf())
    p = prepare(scene)
    depth = p.erodible_depth
    assert depth.shape == p.grid.shape
    assert float(depth.sum()) * hs.CELL**2 == pytest.approx(50.0 * 50.0 * 0.3, rel=1e-9)
    # terrain order: row 0 is the south, so the erodible patch (y 50..100 from the south edge) is rows 10..19
    rows = np.nonzero(depth.any(axis=1))[0]
    assert (rows.min(), rows.max()) == (10, 19)
    labels = p.screen_labels
    assert set(np.unique(labels)) == {0, 1}
    cols = np.nonzero((labels == 1).any(axis=0))[0]
    assert (cols.min(), cols.max()) == (32, 34)  # x 160..175 m, cells touched
    assert p.screen_names == ["s1"]


def test_default_node_spacing_is_the_cell_size():
    p = prepare(Scene.build(dtm=hs.plane_dtm(), release=hs.release_gdf(), release_thickness=2.0))
    assert p.node_spacing == hs.CELL
    assert p.release.nodes.total_volume == pytest.approx(1200.0 * 2.0 / np.cos(np.radians(hs.SLOPE_DEG)),
                                                         rel=0.01)


def test_pore_pressure_ratio_per_polygon():
    import geopandas as gpd

    two = gpd.GeoDataFrame({"thickness": [2.0, 1.0], "ru": [0.9, 0.2]},
                           geometry=[hs.box(20.0, 40.0, 60.0, 90.0), hs.box(40.0, 60.0, 60.0, 90.0)], crs=hs.CRS)
    scene = Scene.build(dtm=hs.plane_dtm(), release=two, release_thickness_attribute="thickness",
                        release_pore_pressure_ratio_attribute="ru", porosity=0.4, hydraulic_conductivity=1e-5,
                        oedometer_modulus=1e6, node_spacing=2.5)
    p = prepare(scene)
    nodes = p.release.nodes
    owner = p.release.polygon_of_node
    np.testing.assert_array_equal(nodes.initial_ratio, np.where(owner == 0, 0.9, 0.2))
    np.testing.assert_array_equal(nodes.height, np.where(owner == 0, 2.0, 1.0))
    cos = np.cos(np.radians(hs.SLOPE_DEG))
    assert nodes.total_volume == pytest.approx(600.0 * (2.0 + 1.0) / cos, rel=1e-9)


def test_esri_ascii_dtm_with_prj(tmp_path):
    dtm = hs.plane_dtm()
    dtm.rio.to_raster(tmp_path / "dtm.asc", driver="AAIGrid")
    assert (tmp_path / "dtm.prj").exists()
    p = prepare(Scene.build(dtm=str(tmp_path / "dtm.asc"), release=hs.release_gdf(), release_thickness=2.0))
    assert p.grid.crs == dtm.rio.crs
    np.testing.assert_allclose(p.grid.dtm.values, dtm.values, rtol=1e-6)
    assert p.grid.transform == dtm.rio.transform()


def test_dtm_with_ascending_y_gives_the_same_labels_and_maps():
    down = hs.plane_dtm()
    up = down.isel(y=slice(None, None, -1)).rio.write_transform()
    kwargs = {"release": hs.release_gdf(), "release_thickness": 2.0, "porosity": 0.4,
              "hydraulic_conductivity": 1e-5, "oedometer_modulus": 1e6, "screens": hs.screen_gdf(),
              "node_spacing": 2.5}
    a = prepare(Scene.build(dtm=down, **kwargs))
    b = prepare(Scene.build(dtm=up, **kwargs))
    np.testing.assert_array_equal(a.screen_labels, b.screen_labels)  # terrain order either way
    assert a.release.nodes.total_volume == pytest.approx(b.release.nodes.total_volume, rel=1e-12)
    da = b.grid.dataarray(b.screen_labels.astype(float), "labels", {"units": "1"})
    np.testing.assert_array_equal(da.y.values, up.y.values)
    assert float(da.sel(x=hs.X0 + 167.5, y=hs.Y0 + 77.5, method="nearest")) == 1.0
