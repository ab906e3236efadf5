"""The candidate screens of ``debrisflow ensemble``: a polygon layer, screens generated at stations along the
scene's path line, both, or the scene's own screens."""

from __future__ import annotations

from ..common.errors import HazardInputError
from . import placements as _placements
from .scenarios import is_hazard_scene


def candidates_for(scene, screens: str | None = None, stations: str | None = None, *, length: float = 20.0,
                   width: float = 30.0, conductivity: float | None = None, offset: float | str = 0.0,
                   required: bool = True):
    """The candidate screens of the command line: a layer (``FILE`` or ``FILE:LAYER``), generated stations, both,
    or the scene's own (None if it has none and not ``required``).

    Generated screens get the hydraulic conductivity ``conductivity`` (m/s) in the scene's screen permeability
    attribute; by default the one value the scene's own screens share, if they do (else none: they drain with
    the scene's pore-pressure permeability). ``offset`` moves them across the path (m, positive left of its
    direction; one value, or comma-separated one per station; :func:`hazard.studies.placements.flow_offsets` finds where
    a baseline run's flow crosses)."""
    import pandas as pd

    crs = None
    parts = []
    if screens:
        parts.append(_placements.from_layer(screens, crs=crs))
    if stations:
        try:
            st = [float(s) for s in stations.split(",") if s.strip()]
        except ValueError:
            raise HazardInputError("--stations", "stations", f"{stations!r} is not a comma-separated list of "
                                   "numbers", "e.g. --stations 400,450,500") from None
        line, crs = path_line_of(scene)
        if isinstance(offset, str) and offset.strip() == "":
            offs = 0.0
        elif isinstance(offset, str):
            try:
                offs = [float(v) for v in offset.split(",")]
            except ValueError:
                raise HazardInputError("--offset", "offset", f"{offset!r} is not a comma-separated list of numbers",
                                       "e.g. --offset 50 or --offset 55,50 (m, one per station)") from None
            offs = offs[0] if len(offs) == 1 else offs
        else:
            offs = offset
        gen = _placements.along_path(line, st, length=length, width=width, crs=crs, offset=offs,
                                     source="--stations")
        attr, value = own_conductivity(scene)
        if conductivity is not None:
            value = float(conductivity)
        if attr is not None and value is not None:
            gen[attr] = value
        parts.append(gen)
    if not parts:
        own = own_screens(scene)
        if own is None or len(own) == 0:
            if not required:
                return None
            raise HazardInputError(getattr(scene, "source", "scene"), "[screens]", "no candidate screens: the "
                                   "scene has none and neither --screens nor --stations was given",
                                   "give --screens or --stations (or --dams)")
        return _placements.named(own)
    if len(parts) == 1:
        return parts[0]
    import geopandas as gpd

    joined = gpd.GeoDataFrame(pd.concat([p.to_crs(parts[0].crs) for p in parts], ignore_index=True),
                              crs=parts[0].crs)
    return _placements.named(joined)


def path_line_of(scene):
    """The scene's path line (shapely LineString or None) and its CRS (the DTM's)."""
    line = getattr(scene, "path_line", None)
    if line is not None or not is_hazard_scene(scene):
        return line, None
    if scene.path is None:
        return None, None
    from ..pipeline.prepare import prepare

    p = prepare(scene.replace(screens=None))
    return p.path_line, p.grid.crs


def own_conductivity(scene) -> tuple[str | None, float | None]:
    """The scene's screen permeability attribute and the one value its screens share (or None)."""
    if not is_hazard_scene(scene) or scene.screens is None or scene.screens.permeability_attribute is None:
        return (None, None)
    attr = scene.screens.permeability_attribute
    own = own_screens(scene)
    values = set(own[attr].tolist()) if attr in own.columns else set()
    return attr, (float(values.pop()) if len(values) == 1 else None)


def own_screens(scene):
    """The scene's own screen polygons as a GeoDataFrame (None if it has none)."""
    sc = getattr(scene, "screens", None)
    if sc is None or not is_hazard_scene(scene):
        return sc
    import geopandas as gpd

    if isinstance(sc.path, gpd.GeoDataFrame):
        return sc.path
    return _placements.from_layer(sc.path, layer=sc.layer)


__all__ = ["candidates_for", "own_conductivity", "own_screens", "path_line_of"]
