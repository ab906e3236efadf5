"""Vector layers (release, screens, dams, erosion, checkpoint and path lines): read, check, bring into the DTM's CRS.

Every problem is a :class:`HazardInputError` naming the file (or ``<section GeoDataFrame>``), the field (layer,
CRS, feature and attribute) and the fix. Layers in another CRS than the DTM are reprojected, with a log line.
"""

from __future__ import annotations

import logging
import os

import numpy as np

from ..common.errors import HazardInputError
from ..common.names import did_you_mean, source_name

log = logging.getLogger("hazard")

POLYGONS = ("Polygon", "MultiPolygon")
LINES = ("LineString", "MultiLineString")


def read_layer(source, *, layer: str | None, name: str, dtm_crs, kinds: tuple[str, ...], what: str,
               keep_z: bool = False, section: str | None = None):
    """A checked GeoDataFrame in the DTM's CRS, 2-D geometries (with ``keep_z`` their Z as read, e.g. a dam
    line's crest elevation), index 0..n-1.

    ``source`` a path or a GeoDataFrame; ``name`` how messages call it; ``kinds`` the allowed geometry types;
    ``what`` the layer's role ("release polygons") for messages; ``section`` the scene section that names the
    layer (``"[screens]"``), which a wrong layer name's message names too.
    """
    import geopandas as gpd
    import shapely

    if isinstance(source, gpd.GeoDataFrame):
        gdf = source.copy()
        if layer is not None:
            raise HazardInputError(name, "layer", "a layer name only applies to files",
                                   "remove the layer key or give a file")
    else:
        path = os.fspath(source)
        try:
            gdf = gpd.read_file(path, layer=layer) if layer is not None else gpd.read_file(path)
        except Exception as exc:  # pyogrio/GDAL errors
            layers = layer_names(path) if layer is not None else None
            if layers is not None and layer not in layers:
                raise HazardInputError(name, f"{section + ' ' if section else ''}layer {layer!r}",
                                       f"no such layer in the file (the layer of {what})",
                                       f"{did_you_mean(layer, layers)}give one of its layers: "
                                       f"{', '.join(repr(n) for n in layers) or '(none)'}") from None
            field = f"layer {layer!r}" if layer is not None else "file"
            fix = (f"give a layer of {what}" if layer is not None
                   else f"give an existing GPKG, SHP or GeoJSON file with {what}")
            raise HazardInputError(name, field, f"cannot read as a vector layer ({exc})", fix) from None
    if len(gdf) == 0:
        raise HazardInputError(name, _layer_field(layer), f"holds no features; {what} expected",
                               f"draw the {what} in this layer")
    if gdf.crs is None:
        raise HazardInputError(name, "CRS", "vector data has no CRS",
                               "assign one (QGIS: Layer ▸ Set CRS; geopandas: gdf.set_crs('EPSG:XXXX'))")
    gdf = gdf.reset_index(drop=True)
    geoms = gdf.geometry.values
    for i, g in enumerate(geoms):
        feature = f"feature {i} geometry"
        if g is None or g.is_empty:
            raise HazardInputError(name, feature, "empty geometry", f"delete the feature or draw its {what}")
        if g.geom_type not in kinds:
            raise HazardInputError(name, feature, f"is a {g.geom_type}; {what} must be {' or '.join(kinds)}",
                                   f"give a layer of {what}")
        if not g.is_valid:
            raise HazardInputError(name, feature, f"invalid geometry ({shapely.is_valid_reason(g)})",
                                   "repair it (QGIS: Fix geometries; shapely.make_valid)")
    if gdf.crs != dtm_crs:
        log.info("%s: reprojecting %s from %s to the DTM's %s", name, what, gdf.crs.to_string(),
                 dtm_crs.to_string())
        gdf = gdf.to_crs(dtm_crs)
    if not keep_z:
        gdf = gdf.set_geometry(shapely.force_2d(gdf.geometry.values))
    return gdf


def layer_names(path) -> list[str] | None:
    """The names of a vector file's layers, or None when the file cannot be opened."""
    try:
        try:
            import pyogrio
        except ImportError:  # geopandas before 1.0 may read through fiona alone
            import fiona

            return [str(n) for n in fiona.listlayers(os.fspath(path))]
        return [str(n) for n in pyogrio.list_layers(os.fspath(path))[:, 0]]
    except Exception:  # not a vector file GDAL can open: the caller reports the read error itself
        return None


def _layer_field(layer):
    return f"layer {layer!r}" if layer is not None else "layer"


def attribute_values(gdf, attribute: str, *, name: str, what: str, unit: str, allow_zero: bool = False,
                     upper: float | None = None, upper_open: bool = False) -> np.ndarray:
    """A numeric per-feature attribute, each value finite and > 0 (>= 0 with ``allow_zero``), <= ``upper``
    (< ``upper`` with ``upper_open``)."""
    in_unit = f" ({what}, {unit})" if unit not in ("-", "1") else f" ({what})"
    if attribute not in gdf.columns:
        raise HazardInputError(name, f"attribute {attribute!r}", "missing from the layer",
                               f"add a numeric field {attribute!r}{in_unit} or name one of "
                               f"{[c for c in gdf.columns if c != gdf.geometry.name]}")
    try:
        values = np.asarray(gdf[attribute].to_numpy(dtype=np.float64, na_value=np.nan))
    except (TypeError, ValueError):
        raise HazardInputError(name, f"attribute {attribute!r}", "is not numeric",
                               f"store {what} as numbers" + (f" ({unit})" if unit not in ("-", "1") else "")) from None
    for i, v in enumerate(values):
        low = v < 0 if allow_zero else v <= 0
        high = upper is not None and (v >= upper if upper_open else v > upper)
        if not np.isfinite(v) or low or high:
            bound = f"finite and {'>=' if allow_zero else '>'} 0" + (
                f" and {'<' if upper_open else '<='} {upper}" if upper is not None else "")
            raise HazardInputError(name, f"feature {i} attribute {attribute!r}",
                                   f"{what} is {v}, must be {bound}",
                                   f"give {what}" + (f" in {unit}" if unit not in ("-", "1") else ""))
    return values


def check_inside(gdf, grid, *, name: str, what: str, data_required: bool) -> None:
    """Every feature inside the DTM's extent and, with ``data_required``, over cells with data only."""
    import shapely

    box = grid.extent_box()
    dtm_bounds = tuple(round(v, 1) for v in box.bounds)
    for i, g in enumerate(gdf.geometry.values):
        if not shapely.intersects(g, box):
            raise HazardInputError(name, f"feature {i} geometry",
                                   f"{what} lies outside the DTM (bounds {tuple(round(v, 1) for v in g.bounds)}, "
                                   f"DTM {dtm_bounds})", "check the layer's CRS and position, or extend the DTM")
        if not shapely.within(g, box):
            raise HazardInputError(name, f"feature {i} geometry", f"{what} extends outside the DTM (bounds "
                                   f"{tuple(round(v, 1) for v in g.bounds)}, DTM {dtm_bounds})",
                                   "clip it to the DTM or extend the DTM")
        if data_required and grid.terrain.nodata_mask is not None:
            if g.geom_type in POLYGONS:
                cover = grid.rasterize([(g, 1)], all_touched=True, dtype="uint8") > 0
                holes = int(np.sum(cover & grid.terrain.nodata_mask))
            else:
                pts = _points_along(g, 0.5 * min(grid.terrain.dx, grid.terrain.dy))
                holes = int(np.sum(~grid.terrain.contains(pts[:, 0], pts[:, 1])))
            if holes:
                raise HazardInputError(name, f"feature {i} geometry", f"{what} lies over {holes} nodata cell(s) "
                                       "of the DTM", "move it onto cells with elevation, or fill the DTM's holes")


def _points_along(line, step: float) -> np.ndarray:
    import shapely

    n = max(int(np.ceil(line.length / step)), 1)
    pts = shapely.line_interpolate_point(line, np.linspace(0.0, line.length, n + 1))
    return shapely.get_coordinates(pts)


def lines_of(geom) -> list:
    """The LineStrings of a (Multi)LineString."""
    return list(geom.geoms) if geom.geom_type == "MultiLineString" else [geom]


def feature_names(gdf, attribute, prefix: str, *, required: bool = False, source: str = "") -> list[str]:
    """Names of a layer's features: the ``attribute`` values if present and unique, else ``prefix_<k>``."""
    if attribute is not None and attribute in gdf.columns:
        values = [str(v) for v in gdf[attribute].tolist()]
        if len(set(values)) == len(values) and all(v and v != "None" for v in values):
            return values
        if required:
            raise HazardInputError(source, f"attribute {attribute!r}", "names are missing or repeated",
                                   "give every line a distinct name")
    elif required:
        raise HazardInputError(source, f"attribute {attribute!r}", "missing from the layer",
                               f"add it, or name one of {[c for c in gdf.columns if c != gdf.geometry.name]}")
    return [f"{prefix}_{k + 1}" for k in range(len(gdf))]


def section_polygons(section, label: str, what: str, grid, crs, *, data_required: bool):
    """The polygon layer of a scene section (its ``path``, ``layer``), read in the DTM's CRS and checked to lie on
    the DTM of ``grid`` (a :class:`~hazard.inputs.grid.DtmGrid`; over data where ``data_required``); returns
    ``(name for messages, GeoDataFrame)``."""
    name = source_name(section.path, label)
    gdf = read_layer(section.path, layer=section.layer, name=name, dtm_crs=crs, kinds=POLYGONS,
                     what=f"{what} polygons", section=f"[{label}]")
    check_inside(gdf, grid, name=name, what=f"{what} polygon", data_required=data_required)
    return name, gdf


__all__ = ["LINES", "POLYGONS", "attribute_values", "check_inside", "feature_names", "lines_of", "read_layer",
           "section_polygons"]
