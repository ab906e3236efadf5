"""Candidate measures: screen polygons from a layer or generated along a scene's path line, and dam lines.

A candidate is one measure an ensemble may put in place: a drainage screen (a permeable bed patch, docs/model.md §6) or
a dam (a line whose crest raises the bed, :mod:`hazard.inputs.dams`; a deflection wall is a dam line along or at an
angle to the flow). Candidates are a ``GeoDataFrame`` with a unique ``name`` column (str), polygon geometries for
screens and line geometries for dams; any other columns (a screen's own ``hydraulic_conductivity``, a dam's ``height``
or ``slope``) travel with the geometry into the scene. :func:`dam_candidates` gives dams their crest height (or none:
the line's Z) and flank slope in the columns ``height`` (m) and ``slope`` (degrees).

Generated placements sit at *stations*: distances (m) along the path line from its first vertex. Each is a
rectangle centred on the path at its station, ``length`` (m) along the local path direction and ``width`` (m)
across it. The rectangle is straight (the path's direction over the screen's length, end to end), which is what
a built screen is; on a bend tighter than the screen length it no longer follows the path.

Geometries are not validated here: an ensemble checks each scenario's polygons when it runs it, so one bad
candidate fails only the scenarios that use it (:func:`check_polygons`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence

import numpy as np

from ..common.errors import HazardInputError


def _frame(path_line, s: float, length: float):
    """Centre on the path at station ``s`` and the unit tangent (chord over ``s ± length/2``) and left normal."""
    total = float(path_line.length)
    centre = path_line.interpolate(s)
    a = path_line.interpolate(max(s - length / 2.0, 0.0))
    b = path_line.interpolate(min(s + length / 2.0, total))
    t = np.array([b.x - a.x, b.y - a.y])
    t /= np.hypot(*t)
    return np.array([centre.x, centre.y]), t, np.array([-t[1], t[0]])


def flow_offsets(path_line, stations: Sequence[float], height, *, search: float = 100.0, step: float = 2.0,
                 length: float = 20.0) -> list[float]:
    """Offsets (m, positive to the left of the path's direction) of the flow's centre across the path at each
    station: the mean offset within ``± search`` m weighted by ``height`` (e.g. a baseline run's
    ``max_flow_height``, an ``xarray.DataArray`` with ``x``, ``y`` coordinates, sampled at the nearest cell).
    Where the path line is not on the channel the flow is, and screens belong where the flow goes. 0 where no
    flow crosses the section.
    """
    import xarray as xr

    offs = np.arange(-search, search + step / 2.0, step)
    out = []
    for s in stations:
        c, _, n = _frame(path_line, float(s), length)
        px = xr.DataArray(c[0] + offs * n[0], dims="p")
        py = xr.DataArray(c[1] + offs * n[1], dims="p")
        h = height.sel(x=px, y=py, method="nearest").values
        inside = ((px.values >= float(height.x.min())) & (px.values <= float(height.x.max()))
                  & (py.values >= float(height.y.min())) & (py.values <= float(height.y.max())))
        w = np.where(inside & np.isfinite(h), np.maximum(h, 0.0), 0.0)
        out.append(float(np.sum(w * offs) / np.sum(w)) if np.sum(w) > 0 else 0.0)
    return out


def along_path(path_line, stations: Sequence[float], *, length: float = 20.0, width: float = 30.0, crs=None,
               offset: float | Sequence[float] = 0.0, prefix: str = "s", source: str = "path line"):
    """Rectangular screens at ``stations`` (m along ``path_line`` from its first vertex).

    ``length`` (m, along the path) and ``width`` (m, across it) set the rectangle; its long axis follows the
    chord of the path between ``station ± length/2`` (clipped to the line's ends). ``offset`` (m, one value or
    one per station) moves the centre across the path, positive to the left of its direction (e.g. onto the
    flow, :func:`flow_offsets`). Names are ``f"{prefix}{station:g}"`` (e.g. ``s120``), with columns
    ``station``, ``offset``, ``length``, ``width`` (m). ``crs`` is the layer's CRS (the scene's). Raises
    :class:`HazardInputError` (``source`` names the origin) for a missing or degenerate path, a station outside
    ``[0, path length]``, or a length or width that is not positive.
    """
    import geopandas as gpd
    from shapely.geometry import LineString, Polygon

    if path_line is None:
        raise HazardInputError(source, "path_line", "the scene has no path line to place screens along",
                               "add a path line to the scene or give the candidates as a polygon layer (--screens)")
    if not isinstance(path_line, LineString) or path_line.is_empty or path_line.length <= 0.0:
        raise HazardInputError(source, "path_line", "is not a non-empty LineString",
                               "give the path as one polyline (LineString) in the DTM's CRS")
    for name, value in (("length", length), ("width", width)):
        if not np.isfinite(value) or value <= 0.0:
            raise HazardInputError(source, f"screen {name}", f"must be a positive number of metres, got {value!r}",
                                   f"give a screen {name} > 0 m")
    stations = [float(s) for s in stations]
    if not stations:
        raise HazardInputError(source, "stations", "no stations given", "give at least one station (m along path)")
    total = float(path_line.length)
    offsets = [float(offset)] * len(stations) if np.isscalar(offset) else [float(o) for o in offset]
    if len(offsets) != len(stations) or not all(np.isfinite(offsets)):
        raise HazardInputError("command line" if source == "--stations" else source,
                               "--offset" if source == "--stations" else "offset",
                               f"{len(offsets)} finite offsets for {len(stations)} stations",
                               "give one offset (m) or one per station")
    rows = []
    for s, off in zip(stations, offsets, strict=True):
        if not np.isfinite(s) or s < 0.0 or s > total:
            raise HazardInputError(source, "stations", f"station {s:g} m is outside the path line (0 to {total:.1f} m)",
                                   "give stations between 0 and the path length (m from its first vertex)")
        c, t, n = _frame(path_line, s, length)
        c = c + off * n
        hl, hw = length / 2.0, width / 2.0
        corners = [c - hl * t - hw * n, c + hl * t - hw * n, c + hl * t + hw * n, c - hl * t + hw * n]
        rows.append({"name": f"{prefix}{s:g}", "station": s, "offset": off, "length": float(length),
                     "width": float(width),
                     "geometry": Polygon([tuple(p) for p in corners])})
    names = [r["name"] for r in rows]
    if len(set(names)) != len(names):
        raise HazardInputError(source, "stations", "two stations give the same name", "give each station once")
    return gpd.GeoDataFrame(rows, geometry="geometry", crs=crs)


def split_layer_spec(spec: str | os.PathLike) -> tuple[str, str | None]:
    """``"FILE"`` or ``"FILE:LAYER"`` (the command line's way to name a layer of a multi-layer file) as
    ``(file, layer or None)``. A path that exists as given is a file, even with a ``:`` in it."""
    spec = os.fspath(spec)
    if os.path.exists(spec) or ":" not in spec:
        return spec, None
    path, _, layer = spec.rpartition(":")
    if not path or not layer or not os.path.exists(path):
        return spec, None  # read_file's error names the whole spec
    return path, layer


def from_layer(path: str | os.PathLike, *, crs=None, layer: str | None = None, what: str = "screen polygon",
               prefix: str = "C", columns: tuple = ("name",)):
    """Read candidates (screen polygons; ``what`` names them in messages) from a vector file (GPKG, SHP, GeoJSON).

    ``path`` may be ``"FILE:LAYER"`` (:func:`split_layer_spec`) instead of giving ``layer``. Names come from a
    ``name`` column (the first of ``columns``) if there is one (made unique), else ``id``, else ``C1, C2, ...``
    (``prefix``).
    With ``crs`` (the scene's) the layer is reprojected to it. Raises :class:`HazardInputError` for an
    unreadable file, a layer the file does not have, an empty layer or a layer without a CRS.
    """
    import geopandas as gpd

    from ..inputs.vectors import layer_names

    path = os.fspath(path)
    if layer is None:
        path, layer = split_layer_spec(path)
    source = f"{path}:{layer}" if layer else path
    if layer:
        layers = layer_names(path)
        if layers is not None and layer not in layers:
            from ..common.names import did_you_mean

            raise HazardInputError(path, f"layer {layer!r}", "no such layer in the file",
                                   f"{did_you_mean(layer, layers)}give one of its layers: "
                                   f"{', '.join(repr(n) for n in layers) or '(none)'} (FILE:LAYER)")
    try:
        gdf = gpd.read_file(path, layer=layer) if layer else gpd.read_file(path)
    except Exception as exc:  # fiona/pyogrio errors, OSError
        raise HazardInputError(source, "file", f"cannot read as a vector layer ({exc})",
                               "give an existing GPKG, SHP or GeoJSON file (FILE or FILE:LAYER)") from None
    if len(gdf) == 0:
        raise HazardInputError(source, "features", "the layer holds no features", f"give at least one {what}")
    if gdf.crs is None:
        raise HazardInputError(source, "CRS", "the layer has no CRS",
                               "assign the DTM's CRS to the layer (e.g. in QGIS)")
    return named(gdf, crs=crs, source=source, prefix=prefix, columns=columns)


#: Columns a dam candidate's name is read from, in order (the shipped Kot dam layer has ``Name``).
DAM_NAMES = ("name", "Name")


def dam_candidates(source, *, crs=None, height: float | None = None, slope: float | None = None):
    """Candidate dams (or walls) from a line layer (``source`` a path, ``"FILE:LAYER"`` or a GeoDataFrame).

    Each gets ``height`` (m, the crest above the ground; NaN: the line's own Z is the crest elevation) and
    ``slope`` (degrees, the flanks): the arguments when given, else the layer's own ``height`` / ``slope``
    columns, else NaN / 60° (the ``[dams]`` default). Names from ``name`` or ``Name`` (:data:`DAM_NAMES`), else
    ``id``, else ``D1, D2, ...``. The geometries keep their Z. Raises :class:`HazardInputError` for a layer that is
    not lines, a height or slope that is not a number in range, or a candidate whose crest is given neither way.
    """
    import geopandas as gpd
    import shapely

    if isinstance(source, gpd.GeoDataFrame):
        gdf, name = named(source, crs=crs, source="dam candidates", prefix="D", columns=DAM_NAMES), "dam candidates"
    else:
        gdf = from_layer(source, crs=crs, what="dam line", prefix="D", columns=DAM_NAMES)
        path, layer = split_layer_spec(source)
        name = f"{path}:{layer}" if layer else path
    for i, (label, g) in enumerate(zip(gdf["name"], gdf.geometry.values, strict=True)):
        if g is None or g.is_empty or g.geom_type not in ("LineString", "MultiLineString"):
            kind = "an empty geometry" if g is None or g.is_empty else f"a {g.geom_type}"
            raise HazardInputError(name, f"feature {i} ({label}) geometry", f"is {kind}, not a line",
                                   "give dams and walls as lines along their crest")
    n = len(gdf)

    def column(key, given, default, lo, hi, unit):
        if given is not None:
            values = np.full(n, float(given))
        elif key in gdf.columns:
            values = np.array([np.nan if v is None else float(v) for v in gdf[key]], dtype=float)
        else:
            values = np.full(n, default)
        for label, v in zip(gdf["name"], values, strict=True):
            if (not np.isnan(default) or not np.isnan(v)) and not (np.isfinite(v) and lo < v < hi):
                raise HazardInputError(name, f"dam {label} {key}", f"{float(v):g} {unit} is not in ({lo:g}, {hi:g})",
                                       f"give a {key} in {unit} between {lo:g} and {hi:g}")
        return values

    heights = column("height", height, np.nan, 0.0, math.inf, "m")
    slopes = column("slope", slope, 60.0, 0.0, 90.0, "degrees")
    has_z = np.asarray(shapely.has_z(gdf.geometry.values), dtype=bool)
    for label, h, z in zip(gdf["name"], heights, has_z, strict=True):
        if not np.isfinite(h) and not z:
            raise HazardInputError(name, f"dam {label} height", "the line has no Z (crest elevation) and no height",
                                   "give --dam-height M (crest above the ground), a 'height' column, or draw the "
                                   "line in 3-D with the crest elevation as Z")
    if np.isfinite(heights).any() and not np.isfinite(heights).all():
        raise HazardInputError(name, "height", "some candidate dams have a crest height and others not (the "
                               "line's Z)", "give every candidate a height (m above the ground), or none")
    gdf["height"] = heights
    gdf["slope"] = slopes
    return gdf


def named(gdf, *, crs=None, source: str = "candidates", prefix: str = "C", columns: tuple = ("name",)):
    """A copy of ``gdf`` with a unique string ``name`` column (from the first of ``columns`` it has, else ``id``,
    else ``{prefix}1, ...``), reprojected to ``crs`` if given."""
    gdf = gdf.copy()
    column = next((c for c in columns if c in gdf.columns), None)
    if column is not None:
        names = [str(v) if v is not None and str(v) not in ("nan", "") else f"{prefix}{i + 1}"
                 for i, v in enumerate(gdf[column])]
    elif "id" in gdf.columns:
        # a missing id (NaN, as the shipped Kot dam has) is no name
        names = [f"{prefix}{i + 1}" if v is None or v != v else f"{prefix}{v}" for i, v in enumerate(gdf["id"])]
    else:
        names = [f"{prefix}{i + 1}" for i in range(len(gdf))]
    seen: dict[str, int] = {}
    unique = []
    for n in names:
        seen[n] = seen.get(n, 0) + 1
        unique.append(n if seen[n] == 1 else f"{n}_{seen[n]}")
    if any(("+" in n) for n in unique):
        raise HazardInputError(source, "name", "a candidate name contains '+' (it joins names in a combination)",
                               "rename the candidate")
    gdf["name"] = unique
    if crs is not None and gdf.crs is not None and not gdf.crs.equals(crs):
        gdf = gdf.to_crs(crs)
    return gdf.reset_index(drop=True)


def check_polygons(gdf, source: str = "candidates") -> None:
    """Raise :class:`HazardInputError` unless every geometry of ``gdf`` is a valid, non-empty polygon with area."""
    for name, geom in zip(gdf["name"], gdf.geometry, strict=True):
        if geom is None or geom.is_empty:
            raise HazardInputError(source, f"screen {name}", "geometry is empty", "draw the screen polygon")
        if geom.geom_type not in ("Polygon", "MultiPolygon"):
            raise HazardInputError(source, f"screen {name}", f"is a {geom.geom_type}, not a polygon",
                                   "give screens as polygons (the permeable bed patch)")
        if not geom.is_valid:
            from shapely.validation import explain_validity

            raise HazardInputError(source, f"screen {name}", f"invalid polygon ({explain_validity(geom)})",
                                   "fix the geometry (e.g. QGIS 'Fix geometries' or shapely.make_valid)")
        if geom.area <= 0.0:
            raise HazardInputError(source, f"screen {name}", "polygon has no area", "draw a polygon with an area")


__all__ = ["along_path", "dam_candidates", "flow_offsets", "from_layer", "named", "check_polygons", "split_layer_spec"]
