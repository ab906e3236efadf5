"""hazard.inputs.dtm: reading GeoTIFF DTMs, their checks, and the conversion to the core's Terrain convention."""

from __future__ import annotations

import numpy as np
import pytest
import rasterio
from rasterio.crs import CRS
from rasterio.transform import from_origin

import debrisflow
from hazard.inputs.dtm import read_dtm, terrain_from_dtm
from hazard.common.errors import HazardInputError

NY, NX = 20, 30
DX, DY = 5.0, 4.0
WEST, NORTH = 600_000.0, 5_200_000.0
A, B, C = 0.3, -0.2, 1500.0


def _write(path, z, crs="EPSG:32632", nodata=-9999.0, transform=None):
    """Write a single-band float32 north-up GeoTIFF (crs=None for none)."""
    transform = transform or from_origin(WEST, NORTH, DX, DY)
    profile = dict(driver="GTiff", height=z.shape[0], width=z.shape[1], count=1, dtype="float64",
                   transform=transform, nodata=nodata)
    if crs is not None:
        profile["crs"] = CRS.from_user_input(crs)
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(z, 1)
    return path


def _plane():
    """z = A x + B y + C at the cell centres of the north-up grid (row 0 north), with centre coordinates."""
    xc = WEST + DX * (np.arange(NX) + 0.5)
    yc = NORTH - DY * (np.arange(NY) + 0.5)
    X, Y = np.meshgrid(xc, yc)
    return A * (X - WEST) + B * (Y - NORTH) + C, xc, yc


def _elev(x, y):
    return A * (x - WEST) + B * (y - NORTH) + C


def test_plane_roundtrip_flip_origin_and_slope(tmp_path):
    z, xc, yc = _plane()
    terrain, info = terrain_from_dtm(read_dtm(_write(tmp_path / "plane.tif", z)))
    assert isinstance(terrain, debrisflow.Terrain)
    assert terrain.shape == (NY, NX) and info["shape"] == (NY, NX)
    assert (terrain.dx, terrain.dy) == (DX, DY) and info["resolution"] == (DX, DY)
    assert terrain.x0 == pytest.approx(xc[0]) and terrain.y0 == pytest.approx(yc[-1])  # south-west centre
    assert info["crs"] == "EPSG:32632" and info["nodata_cells"] == 0
    assert info["extent"] == pytest.approx((WEST, WEST + NX * DX, NORTH - NY * DY, NORTH))
    px = np.array([xc[3], xc[10], xc[25], xc[10] + 1.3])
    py = np.array([yc[2], yc[15], yc[8], yc[15] - 0.7])
    s = terrain.sample(px, py)
    np.testing.assert_allclose(s["elevation"], _elev(px, py), rtol=0, atol=1e-9)
    np.testing.assert_allclose(s["dzdx"], A, atol=1e-9)
    np.testing.assert_allclose(s["dzdy"], B, atol=1e-9)
    assert np.all(s["valid"] == 1.0)


def test_nodata_hole_is_masked(tmp_path):
    z, xc, yc = _plane()
    z[5:7, 10:13] = -9999.0  # rows 5-6 from the north
    terrain, info = terrain_from_dtm(read_dtm(_write(tmp_path / "hole.tif", z)))
    assert info["nodata_cells"] == 6
    mask = terrain.nodata_mask
    assert mask.sum() == 6
    assert mask[NY - 1 - 5, 10] and mask[NY - 1 - 6, 12] and not mask[NY - 1 - 7, 10]
    assert np.isfinite(terrain.elevation[~mask]).all()
    assert np.isfinite(terrain.surface_grids()).all()  # slopes next to the hole stay finite
    assert terrain.sample([xc[11]], [yc[5]])["valid"][0] == 0.0
    assert terrain.sample([xc[20]], [yc[15]])["elevation"][0] == pytest.approx(_elev(xc[20], yc[15]))


def _assert_error(path, *words):
    with pytest.raises(HazardInputError) as e:
        read_dtm(path)
    msg = str(e.value)
    assert str(path) in msg, msg
    for w in words:
        assert w in msg, msg
    assert isinstance(e.value, debrisflow.InputError)


def test_missing_file(tmp_path):
    _assert_error(tmp_path / "nope.tif", "cannot read")


def test_no_crs(tmp_path):
    _assert_error(_write(tmp_path / "nocrs.tif", _plane()[0], crs=None), "no CRS", "gdal_edit.py -a_srs")


def test_geographic_crs(tmp_path):
    z = _plane()[0]
    path = _write(tmp_path / "geo.tif", z, crs="EPSG:4326", transform=from_origin(11.0, 47.0, 1e-4, 1e-4))
    _assert_error(path, "geographic", "gdalwarp -t_srs")


def test_projected_crs_in_feet(tmp_path):
    assert CRS.from_epsg(2229).linear_units_factor[1] == pytest.approx(0.3048006096)
    path = _write(tmp_path / "feet.tif", _plane()[0], crs="EPSG:2229",
                  transform=from_origin(6_500_000.0, 1_900_000.0, 10.0, 10.0))
    _assert_error(path, "foot", "metres")


def test_rotated_transform(tmp_path):
    t = rasterio.Affine(DX, 0.5, WEST, 0.5, -DY, NORTH)
    _assert_error(_write(tmp_path / "rot.tif", _plane()[0], transform=t), "rotated")


def test_all_nodata(tmp_path):
    _assert_error(_write(tmp_path / "empty.tif", np.full((NY, NX), -9999.0)), "nodata")


def test_message_format():
    e = HazardInputError("a.tif", "CRS", "missing", "add one")
    assert str(e) == "a.tif: CRS: missing; add one" and isinstance(e, ValueError)
