"""The ablation study's own pieces (tools/ablation_study.py) on synthetic maps and terrain whose answers are
known: the footprint broken down along the path, the finer bed, the variants' patches."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import shapely
import xarray as xr

from debrisflow import Terrain

_SPEC = importlib.util.spec_from_file_location(
    "ablation_study", Path(__file__).resolve().parents[2] / "tools" / "ablation_study.py")
ab = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(ab)


def _wedge(spacing=2.0):
    """Max height 0.05 m for x < 200 m and 0.5 m beyond, over |y| < 10 m (x in [0, 400] m), on cell centres."""
    x = np.arange(spacing / 2, 400.0, spacing)
    y = np.arange(-50.0 + spacing / 2, 50.0, spacing)
    h = np.where(x < 200.0, 0.05, 0.5)[None, :] * (np.abs(y) < 10.0)[:, None]
    return xr.Dataset({"max_flow_height": (("y", "x"), h)}, coords={"y": y, "x": x})


def test_binned_areas_counts_each_threshold_per_bin_of_path():
    path = shapely.LineString([(0.0, 0.0), (400.0, 0.0)])
    rows = ab.binned_areas({"m": _wedge()}, path)
    by_bin = {r["along_path_from_m"]: r for r in rows}
    assert sorted(by_bin) == [0.0, 200.0]
    # 200 m x 20 m of each: the thin half only above 0.01 m, the thick half above 0.01 and 0.1 m, neither above 1 m
    assert by_bin[0.0]["area_above_0.01m_m2"] == pytest.approx(4000.0)
    assert by_bin[0.0]["area_above_0.1m_m2"] == 0.0
    assert by_bin[200.0]["area_above_0.1m_m2"] == pytest.approx(4000.0)
    assert by_bin[200.0]["area_above_1m_m2"] == 0.0


def test_finer_bed_keeps_a_plane_and_its_extent():
    x0, y0, dx = 100.0, 200.0, 5.0
    xs = x0 + dx * np.arange(20)
    ys = y0 + dx * np.arange(12)
    z = 0.3 * xs[None, :] - 0.1 * ys[:, None]
    fine = ab.finer_bed(Terrain(z, x0=x0, y0=y0, dx=dx, dy=dx), 2.5)
    assert fine.dx == fine.dy == 2.5
    assert (fine.x0, fine.y0) == (x0 - 1.25, y0 - 1.25)
    assert fine.elevation.shape == (24, 40)
    ok = ~fine.nodata_mask
    # bilinear interpolation of a plane is the plane; only the outermost half cell (beyond the centres) is nodata
    fx = fine.x0 + 2.5 * np.arange(40)
    fy = fine.y0 + 2.5 * np.arange(24)
    exact = 0.3 * fx[None, :] - 0.1 * fy[:, None]
    assert np.allclose(fine.elevation[ok], exact[ok])
    assert not ok[0].any() and not ok[:, 0].any() and ok[1:-1, 1:-1].all()


def test_every_variant_names_real_numerics_fields_and_known_patches():
    import dataclasses

    from debrisflow import Numerics

    known = set(ab.COMPILED_PATCHES) | {"bed", "compact_curvature"}
    for name, (what, fields, _) in ab.VARIANTS.items():
        dataclasses.replace(Numerics(), **fields)  # a misspelt field raises
        assert all(kind in known for kind, _ in ab.patches_of(name)), name
        assert what
    assert next(iter(ab.VARIANTS)) == "defaults" and ab.VARIANTS["defaults"][1:] == ({}, None)
