"""The DTM's grid and the core's: one object that maps arrays, rasters and shapes between them.

The core's :class:`debrisflow.Terrain` wants x and y ascending; a GeoTIFF is usually north-up (row 0 the
northern edge, y descending). :class:`DtmGrid` keeps both: arrays in *terrain order* (what the core takes and
gives) and in *DTM order* (what is written, with the DTM's coordinates, transform and CRS, so outputs lie on the
DTM's cells exactly). :func:`write_netcdf` writes such objects so that a plain ``xr.open_dataset`` reads them back
georeferenced.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

import debrisflow

from ..common.errors import HazardInputError
from .dtm import check_dtm, read_dtm, terrain_from_dtm


@dataclass(frozen=True, eq=False)
class DtmGrid:
    """A checked DTM (``dtm``, dims ``y``, ``x``, NaN over nodata) with its core terrain and orientation."""

    dtm: xr.DataArray
    terrain: debrisflow.Terrain
    info: dict
    name: str
    flip_x: bool
    flip_y: bool

    @classmethod
    def open(cls, source, name: str | None = None) -> DtmGrid:
        """Read (a path) or check (a DataArray) a DTM; ``name`` is how messages call it."""
        if isinstance(source, xr.DataArray):
            name = name or "<dtm DataArray>"
            da = check_dtm(source, name)
            nodata = da.rio.nodata
            da = da.astype(np.float64)
            if nodata is not None and np.isfinite(nodata):
                da = da.where(da != nodata)
        else:
            name = name or str(source)
            da = read_dtm(source)
        da = da.squeeze(drop=True).transpose(da.rio.y_dim, da.rio.x_dim)
        terrain, info = terrain_from_dtm(da)
        x = da[da.rio.x_dim].values
        y = da[da.rio.y_dim].values
        return cls(dtm=da, terrain=terrain, info=info, name=name,
                   flip_x=bool(x.size > 1 and x[1] < x[0]), flip_y=bool(y.size > 1 and y[1] < y[0]))

    def with_raised_bed(self, by: np.ndarray) -> DtmGrid:
        """This grid with the core's bed raised by ``by`` (m, terrain order, >= 0; the dams of
        :mod:`hazard.inputs.dams`): ``terrain`` is the raised bed the core runs on, ``dtm`` stays the DTM as read (the
        maps' grid, the hillshade drawn)."""
        import dataclasses

        t = self.terrain
        z = np.where(np.isfinite(t.elevation), t.elevation + np.asarray(by, dtype=np.float64), t.elevation)
        terrain = debrisflow.Terrain(z, x0=t.x0, y0=t.y0, dx=t.dx, dy=t.dy, nodata_mask=t.nodata_mask,
                                     periodic=t.periodic, background_slope=t.background_slope)
        return dataclasses.replace(self, terrain=terrain)

    # ------------------------------------------------------------------ orientation
    @property
    def shape(self) -> tuple[int, int]:
        return self.terrain.shape

    @property
    def crs(self):
        return self.dtm.rio.crs

    @property
    def transform(self):
        return self.dtm.rio.transform(recalc=False)

    @property
    def cell_size(self) -> float:
        """The larger of the two cell sizes (m)."""
        return max(self.terrain.dx, self.terrain.dy)

    def _flip(self, a: np.ndarray) -> np.ndarray:
        a = np.asarray(a)
        if self.flip_y:
            a = a[::-1, ...]
        if self.flip_x:
            a = a[:, ::-1, ...]
        return np.ascontiguousarray(a)

    def to_terrain(self, a: np.ndarray) -> np.ndarray:
        """A (ny, nx, ...) array in DTM order, in terrain order."""
        return self._flip(a)

    def to_dtm(self, a: np.ndarray) -> np.ndarray:
        """A (ny, nx, ...) array in terrain order, in DTM order."""
        return self._flip(a)

    def dataarray(self, values_terrain_order: np.ndarray, name: str, attrs: dict) -> xr.DataArray:
        """A map on the DTM's grid (its coordinates, transform and CRS)."""
        da = xr.DataArray(self.to_dtm(values_terrain_order), dims=("y", "x"),
                          coords={"y": self.dtm[self.dtm.rio.y_dim].values, "x": self.dtm[self.dtm.rio.x_dim].values},
                          name=name, attrs=dict(attrs))
        return self.georeference(da)

    def georeference(self, obj):
        """Write the DTM's CRS and transform onto an object with dims ``y``, ``x`` (DataArray or Dataset)."""
        obj = obj.rio.write_crs(self.crs)
        obj = obj.rio.write_transform(self.transform)
        for dim, long_name, axis in (("x", "x coordinate of projection", "X"),
                                     ("y", "y coordinate of projection", "Y")):
            obj[dim].attrs.update({"units": "m", "long_name": long_name, "axis": axis,
                                   "standard_name": f"projection_{dim}_coordinate"})
        return obj

    # ------------------------------------------------------------------ shapes and rasters
    def rasterize(self, shapes_and_values, *, fill=0, all_touched: bool = False, dtype="float64") -> np.ndarray:
        """Burn ``(geometry, value)`` pairs onto the grid (later shapes win); terrain order."""
        from rasterio.features import rasterize

        pairs = [(g, v) for g, v in shapes_and_values]
        if not pairs:
            return np.full(self.shape, fill, dtype=dtype)
        burnt = rasterize(pairs, out_shape=self.dtm.shape, transform=self.transform, fill=fill,
                          all_touched=all_touched, dtype=dtype)
        return self.to_terrain(burnt)

    def match_raster(self, source, what: str, name: str) -> np.ndarray:
        """A raster (path or DataArray) resampled onto the DTM grid if needed (bilinear); terrain order, NaN for
        nodata. ``what`` names the key in messages."""
        import rioxarray

        try:
            if isinstance(source, xr.DataArray):
                da = source
            else:
                da = rioxarray.open_rasterio(source, masked=True)
            if "band" in da.dims:
                da = da.isel(band=0, drop=True)
            da = da.astype(np.float64)
        except Exception as exc:
            raise HazardInputError(name, "file", f"cannot read as a raster ({exc})",
                                   f"give an existing GDAL-readable raster for {what}") from None
        if da.rio.crs is None:
            raise HazardInputError(name, "CRS", f"the {what} raster has no CRS",
                                   "assign one, e.g. gdal_edit.py -a_srs EPSG:XXXX")
        same = (da.rio.crs == self.crs and da.shape == self.dtm.shape
                and np.allclose(tuple(da.rio.transform())[:6], tuple(self.transform)[:6]))
        if not same:
            from rasterio.enums import Resampling

            da = da.rio.reproject_match(self.dtm, resampling=Resampling.bilinear)
            da = da.where(np.isfinite(da))
        return self.to_terrain(np.asarray(da.values, dtype=np.float64))

    def data_mask(self) -> np.ndarray:
        """True over cells with data; terrain order."""
        return np.isfinite(self.terrain.elevation) & (
            ~self.terrain.nodata_mask if self.terrain.nodata_mask is not None else True)

    def extent_box(self):
        import shapely

        xmin, xmax, ymin, ymax = self.terrain.extent
        return shapely.box(xmin, ymin, xmax, ymax)


#: Deflate level of every NetCDF the project writes (4: most of the gain of 9 at a fraction of the time).
COMPLEVEL = 4


def write_netcdf(ds: xr.Dataset, path) -> None:
    """Write ``ds`` to ``path`` as compressed NetCDF-4 that ``xr.open_dataset(path)`` reads back with its CRS.

    Maps (floating-point variables on ``y`` and ``x``: heights in m, speeds in m/s, pressures in kPa, times in s,
    probabilities) are stored as float32, NaN as ``_FillValue`` (no data; for ``arrival_time`` never reached),
    and deflated (they are mostly zeros away from the flow): float32 keeps 7 significant digits, far finer than
    the model's own error. Other variables (checkpoint series, ensemble metrics) and coordinates keep their type
    (``x``, ``y`` float64: the cell centres exactly), but 64-bit integers are stored as 32-bit (CF-1.8 has none);
    dimension coordinates get no ``_FillValue`` (CF: a coordinate has no missing values).

    Why the ``coordinates`` attribute: rioxarray ties a map to its CRS by the map's ``grid_mapping`` attribute,
    which names the scalar coordinate ``spatial_ref`` holding the WKT and the GeoTransform. xarray writes that
    attribute but leaves ``spatial_ref`` out of the map's ``coordinates`` attribute (CF counts a grid-mapping
    variable as related data, not as a coordinate), and reading back it makes a coordinate only of what
    ``coordinates`` names unless given ``decode_coords="all"``: ``spatial_ref`` came back as a data variable,
    which neither ``ds.rio.crs`` nor ``ds[name].rio.crs`` looks at. Each map here names it in both attributes, so
    the default reading keeps it a coordinate (and ``decode_coords="all"`` still works).
    """
    import rioxarray  # noqa: F401 (registers .rio; a worker process may not have imported it yet)

    grid_mapping = ds.rio.grid_mapping  # the maps' grid_mapping, else rioxarray's default name "spatial_ref"
    if grid_mapping in ds.variables:
        ds = ds.set_coords(grid_mapping)  # a data variable when read from a file without decode_coords="all"
    else:
        grid_mapping = None
    out = ds.copy(deep=False)  # new Variable objects: the encodings and attributes set below stay on the copy
    encoding = {}
    for name, var in out.variables.items():
        var.encoding = {}  # drop what a file it was read from held (chunks, source, an old dtype)
        floating = np.issubdtype(var.dtype, np.floating)
        integer = np.issubdtype(var.dtype, np.integer)
        enc = encoding[name] = {}
        if integer and var.dtype.itemsize > 4 and (var.size == 0 or _fits_int32(var.values)):
            enc["dtype"] = "int32"  # counts, indices, ranks, rioxarray's 0 of spatial_ref: CF-1.8 has no int64
        if name in out.dims:
            if floating:
                enc["_FillValue"] = None
            continue
        if name == grid_mapping:
            var.attrs = {"long_name": "coordinate reference system", **var.attrs}
            continue
        if name in out.coords or not {"y", "x"} <= set(var.dims) or not (floating or integer):
            continue  # small tables (checkpoints, metrics) as they are: deflate only adds HDF5 chunk overhead
        enc.update(zlib=True, complevel=COMPLEVEL)
        if floating:
            enc.update(dtype="float32", _FillValue=np.nan)
        if grid_mapping is not None:
            var.attrs = {k: v for k, v in var.attrs.items() if k not in ("grid_mapping", "coordinates")}
            var.attrs["grid_mapping"] = grid_mapping
            # the variable's own coordinates (as xarray would list them) plus the grid mapping
            own = sorted(str(c) for c in out.coords
                         if c not in out.dims and c != grid_mapping and set(out[c].dims) <= set(var.dims))
            var.encoding["coordinates"] = " ".join([grid_mapping] + own)
    out.to_netcdf(path, encoding=encoding)


def _fits_int32(values) -> bool:
    info = np.iinfo(np.int32)
    return bool(info.min <= np.min(values) and np.max(values) <= info.max)


__all__ = ["COMPLEVEL", "DtmGrid", "write_netcdf"]
