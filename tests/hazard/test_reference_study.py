"""The reference study's map measures (hazard.studies.reference_study) on synthetic maps whose answers are known."""

import numpy as np
import pytest
import shapely
import xarray as xr

from hazard.studies import reference_study as rs


def _band(half_width, spacing=2.0):
    """A 0.5 m high band of ``half_width`` (m) about the line y = 0, x in [0, 200] m, on cell centres."""
    x = np.arange(spacing / 2, 200.0, spacing)
    y = np.arange(-100.0 + spacing / 2, 100.0, spacing)
    h = np.where(np.abs(y)[:, None] < half_width, 0.5, 0.0) * np.ones(x.size)
    return xr.DataArray(h, coords={"y": y, "x": x}, dims=("y", "x"))


def test_footprint_difference_counts_where_one_band_is_wider():
    path = shapely.LineString([(0.0, 0.0), (200.0, 0.0)])
    wide, narrow = _band(40.0), _band(20.0, spacing=4.0)
    d = rs.footprint_difference(wide, narrow, path)
    # the wide band's strips 20-40 m either side, 200 m long, less the 1.6 m the bilinear reference's edge adds
    # on each side (measured 7,376 m²)
    assert d["area_sph_only_m2"] == pytest.approx(2 * 20.0 * 200.0, rel=0.1)
    assert d["area_reference_only_m2"] == 0.0
    assert 28.0 < d["median_distance_from_path_sph_only_m"] < 32.0
    assert d["median_distance_from_path_reference_only_m"] is None
    same = rs.footprint_difference(wide, wide, path)
    assert same["area_sph_only_m2"] == same["area_reference_only_m2"] == 0.0
    assert rs.jaccard(wide, narrow) == pytest.approx(0.54, abs=0.02)  # 21.6 m of 40 m, measured 0.539
