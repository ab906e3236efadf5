"""hazard — the GIS layer around the ``debrisflow`` core: DTM rasters and polygons in, georeferenced hazard maps
out. It imports ``debrisflow``; the core never imports it.

Here now: ``dtm`` (a GDAL raster in, checked — CRS present, projected, in metres, unrotated — and turned into
the core's ``Terrain`` with its nodata mask), ``errors`` (``HazardInputError``: file, field, fix).

Planned layout: ``scene`` (scene files and the Python scene API), ``io`` (rasters and vector layers through
rioxarray/geopandas), ``screens`` (screen masks and per-screen budgets), ``checkpoints`` (passed volume across
lines), ``outputs`` (NetCDF/GeoTIFF/summary writers), ``ensemble`` (Dask screen-placement ensembles).
"""
