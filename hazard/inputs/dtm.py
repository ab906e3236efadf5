"""Digital terrain models: read a GDAL raster and convert it to the core's :class:`debrisflow.Terrain`.

``read_dtm`` checks the georeferencing (a projected CRS in metres, an axis-aligned transform, some valid data)
and ``terrain_from_dtm`` turns the raster (usually north-up, row 0 the northern edge) into the core's grid
convention: x and y ascending, grid points at cell centres, spacings positive (m).
"""

from __future__ import annotations

import os

import numpy as np
import xarray as xr

import debrisflow

from ..common.errors import HazardInputError

_METRE_NAMES = {"metre", "meter", "metres", "meters", "m"}


def read_dtm(path: str | os.PathLike) -> xr.DataArray:
    """Read band 1 of a GDAL raster as elevation (m) with NaN where there is no data.

    The result keeps the CRS and transform (``da.rio.crs``, ``da.rio.transform()``) and has cell-centre
    coordinates ``x``, ``y`` (m). Raises :class:`HazardInputError` naming ``path`` when the file cannot be read,
    has no CRS, a geographic CRS, a CRS not in metres, a rotated/sheared transform, a bad cell size or no data.
    """
    import rioxarray

    path = os.fspath(path)
    try:
        da = rioxarray.open_rasterio(path, masked=True)
        if isinstance(da, list) or not isinstance(da, xr.DataArray):
            raise ValueError("file holds several subdatasets")
        if "band" in da.dims:
            da = da.isel(band=0, drop=True)
        da = da.load()
    except HazardInputError:
        raise
    except Exception as exc:  # rasterio/GDAL errors, OSError, ...
        raise HazardInputError(path, "file", f"cannot read as a raster ({exc})",
                               "give an existing GDAL-readable raster, e.g. a GeoTIFF") from None
    _check_crs(path, da.rio.crs)
    _check_transform(path, da.rio.transform(recalc=False))
    if not np.isfinite(da.values).any():
        raise HazardInputError(path, "band 1", "every cell is nodata",
                               "check the nodata value (gdalinfo) or give a DTM that covers the area")
    return da


def check_dtm(da: xr.DataArray, name: str = "<dtm DataArray>") -> xr.DataArray:
    """The checks of :func:`read_dtm` for a DTM built in memory (an ``xarray.DataArray`` with dims ``y``, ``x``
    and a CRS written through rioxarray); ``name`` is how messages call it. Returns the 2-D DataArray."""
    import rioxarray  # noqa: F401

    if "band" in da.dims:
        da = da.isel(band=0, drop=True)
    if da.ndim != 2:
        raise HazardInputError(name, "dims", f"a DTM has two dims (y, x), got {da.dims}",
                               "select one band or time, e.g. da.isel(band=0)")
    try:
        transform = da.rio.transform(recalc=False)
    except Exception as exc:  # rioxarray cannot find the spatial dims
        raise HazardInputError(name, "dims", f"no spatial dims ({exc})",
                               "name the dims y and x, or call da.rio.set_spatial_dims") from None
    _check_crs(name, da.rio.crs)
    _check_transform(name, transform)
    if not np.isfinite(np.asarray(da.values, dtype=np.float64)).any():
        raise HazardInputError(name, "values", "every cell is NaN", "give a DTM that covers the area")
    return da


def _check_crs(path: str, crs) -> None:
    """Require a projected CRS whose linear unit is the metre."""
    if crs is None:
        raise HazardInputError(path, "CRS", "DTM has no CRS",
                               "assign one, e.g. gdal_edit.py -a_srs EPSG:XXXX")
    if crs.is_geographic or not crs.is_projected:
        raise HazardInputError(path, "CRS", f"CRS {crs.to_string()} is geographic (degrees), not projected",
                               "reproject to a projected CRS in metres, e.g. gdalwarp -t_srs EPSG:32632")
    name, factor = crs.linear_units_factor
    if abs(float(factor) - 1.0) > 1e-9 or str(name).lower() not in _METRE_NAMES:
        raise HazardInputError(path, "CRS", f"CRS {crs.to_string()} has linear unit {name!r}, not metre",
                               "reproject to a projected CRS in metres, e.g. gdalwarp -t_srs EPSG:32632")


def _check_transform(path: str, t) -> None:
    """Require an axis-aligned transform with non-zero, finite cell sizes."""
    if t.b != 0.0 or t.d != 0.0:
        raise HazardInputError(path, "transform", f"grid is rotated or sheared (transform {tuple(t)[:6]})",
                               "resample to a north-up grid, e.g. gdalwarp -t_srs <same CRS> in.tif out.tif")
    if not (np.isfinite(t.a) and np.isfinite(t.e)) or t.a == 0.0 or t.e == 0.0:
        raise HazardInputError(path, "transform", f"cell size ({t.a}, {t.e}) is zero or not finite",
                               "fix the georeferencing, e.g. gdal_edit.py -a_ullr or -tr")


def terrain_from_dtm(da: xr.DataArray) -> tuple[debrisflow.Terrain, dict]:
    """Convert a DTM from :func:`read_dtm` to a :class:`debrisflow.Terrain` and a summary dict.

    Rows/columns are flipped as needed so x and y ascend; ``x0, y0`` is the first cell centre after flipping (m);
    ``dx, dy`` are the absolute cell sizes (m). NaN cells become ``nodata_mask`` (the core keeps them
    out of the run). ``info`` holds ``crs`` (EPSG string or WKT), ``shape`` (ny, nx),
    ``resolution`` (dx, dy) in m, ``nodata_cells`` and ``extent`` (xmin, xmax, ymin, ymax) in m.
    """
    da = da.squeeze(drop=True)
    y_dim, x_dim = da.rio.y_dim, da.rio.x_dim
    da = da.transpose(y_dim, x_dim)
    x = np.asarray(da[x_dim].values, dtype=np.float64)
    y = np.asarray(da[y_dim].values, dtype=np.float64)
    z = np.asarray(da.values, dtype=np.float64)
    if x.size > 1 and x[1] < x[0]:
        x, z = x[::-1], z[:, ::-1]
    if y.size > 1 and y[1] < y[0]:
        y, z = y[::-1], z[::-1, :]
    dx, dy = (abs(float(r)) for r in da.rio.resolution())
    mask = ~np.isfinite(z)
    # NaN stays in the masked cells: the core fills them only for its slope stencils and removes nodes there.
    terrain = debrisflow.Terrain(z, x0=float(x[0]), y0=float(y[0]), dx=dx, dy=dy,
                                 nodata_mask=mask if mask.any() else None)
    crs = da.rio.crs
    epsg = crs.to_epsg() if crs is not None else None
    info = {
        "crs": f"EPSG:{epsg}" if epsg else (crs.to_wkt() if crs is not None else None),
        "shape": terrain.shape,
        "resolution": (dx, dy),
        "nodata_cells": int(mask.sum()),
        "extent": terrain.extent,
    }
    return terrain, info
