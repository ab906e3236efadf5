"""The candidate screens of ``debrisflow ensemble``: a polygon layer, screens generated at stations along the
scene's path line, both, or the scene's own screens."""

from __future__ import annotations

import math

from ..common.errors import HazardInputError
from . import placements as _placements
from .scenarios import CLOGGING_COLUMN, CONDUCTIVITY_COLUMN, OPEN_FRACTION_COLUMN, THICKNESS_COLUMN, is_hazard_scene


def candidates_for(scene, screens: str | None = None, stations: str | None = None, *, length: float = 20.0,
                   width: float = 30.0, conductivity: float | None = None, offset: float | str = 0.0,
                   required: bool = True, thickness: float | None = None, open_fraction: float | None = None,
                   clogging_depth: float | None = None):
    """The candidate screens of the command line: a layer (``FILE`` or ``FILE:LAYER``), generated stations, both,
    or the scene's own (None if it has none and not ``required``).

    Generated screens drain as :func:`generated_drainage` says (``conductivity`` m/s, ``thickness`` m,
    ``open_fraction`` and ``clogging_depth`` m, by default the scene's own screens'). ``offset`` moves them across the path (m, positive left of its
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
        for column, value in generated_drainage(scene, conductivity, thickness, open_fraction,
                                                clogging_depth).items():
            gen[column] = value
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
    return attr, _shared_value(scene, attr)


def _shared_value(scene, attr: str) -> float | None:
    """The one value the scene's own screens share in column ``attr`` (None if they differ or lack it)."""
    own = own_screens(scene)
    values = set(own[attr].tolist()) if attr in own.columns else set()
    return float(values.pop()) if len(values) == 1 else None


def generated_drainage(scene, conductivity: float | None = None, thickness: float | None = None,
                       open_fraction: float | None = None, clogging_depth: float | None = None) -> dict:
    """The columns (name: value) that carry generated screens' drainage (docs/model.md §6): the hydraulic
    conductivity ``conductivity`` (m/s; default the one value the scene's own screens share) in the scene's
    ``permeability_attribute`` (or :data:`CONDUCTIVITY_COLUMN`); the filter thickness ``thickness`` (m) in the
    scene's ``filter_thickness_attribute`` (or :data:`THICKNESS_COLUMN`), by default the scene's own (a scene-wide
    ``filter_thickness`` applies as it is); the open fraction ``open_fraction`` and the clogging depth
    ``clogging_depth`` (m, docs/model.md §6.1) likewise (:data:`OPEN_FRACTION_COLUMN`, :data:`CLOGGING_COLUMN`), by
    default an ``open_fraction_attribute``'s or ``clogging_depth_attribute``'s shared value. A conductivity given
    where no thickness is would change nothing (the screens stay ideal), and an open fraction or a clogging depth
    given for ideal screens would fail every screen scenario: a :class:`HazardInputError`."""
    for option, v, low in (("--screen-conductivity", conductivity, 0.0), ("--screen-thickness", thickness, None)):
        if v is not None and not (math.isfinite(v) and (v >= 0.0 if low is not None else v > 0.0)):
            raise HazardInputError(option, option.lstrip("-").replace("-", " "),
                                   f"is {v}, must be finite and {'>= 0' if low is not None else '> 0'}",
                                   "give the screen's hydraulic conductivity in m/s (0 closes it)"
                                   if low is not None else "give the thickness of screen and filter cake in m")
    if open_fraction is not None and not (math.isfinite(open_fraction) and 0.0 < open_fraction <= 1.0):
        raise HazardInputError("--screen-open-fraction", "screen open fraction", f"is {open_fraction}, must lie in "
                               "(0, 1]", "give the screens' open-area fraction, e.g. 0.5 for half blocked")
    if clogging_depth is not None and not (clogging_depth > 0.0):
        raise HazardInputError("--screen-clogging-depth", "screen clogging depth", f"is {clogging_depth}, must be "
                               "> 0", "give the clogging law's depth L_c in m (docs/model.md §6.1), e.g. 0.1")
    sc = scene.screens if is_hazard_scene(scene) else None
    attr, value = own_conductivity(scene)
    if conductivity is not None:
        value = float(conductivity)
        attr = attr or CONDUCTIVITY_COLUMN
    out = {attr: value} if attr is not None and value is not None else {}
    d_attr = sc.filter_thickness_attribute if sc is not None else None
    if thickness is not None:
        out[d_attr or THICKNESS_COLUMN] = float(thickness)
    elif d_attr is not None and _shared_value(scene, d_attr) is not None:
        out[d_attr] = _shared_value(scene, d_attr)
    for given, attr_key, column in ((open_fraction, "open_fraction_attribute", OPEN_FRACTION_COLUMN),
                                    (clogging_depth, "clogging_depth_attribute", CLOGGING_COLUMN)):
        own_attr = getattr(sc, attr_key) if sc is not None else None
        if given is not None:
            out[own_attr or column] = float(given)
        elif own_attr is not None and _shared_value(scene, own_attr) is not None:
            out[own_attr] = _shared_value(scene, own_attr)
    has_thickness = thickness is not None or (sc is not None and (sc.filter_thickness is not None
                                                                  or d_attr is not None))
    if conductivity is not None and not has_thickness:
        raise HazardInputError("--screen-conductivity", "screen filter thickness", "a screen conductivity needs the "
                               "thickness of screen and filter cake it acts over (without one the screens drain "
                               "ideally and the conductivity changes nothing)",
                               "give --screen-thickness <m> (e.g. 0.05) or filter_thickness in the scene's [screens]")
    has_k = (attr is not None and value is not None) or (sc is not None and sc.conductivity is not None)
    for option, given in (("--screen-open-fraction", open_fraction), ("--screen-clogging-depth", clogging_depth)):
        if given is not None and not (has_k and has_thickness):
            # an ideal screen drains its whole base: every screen scenario would fail on it at run time
            raise HazardInputError(option, option.lstrip("-").replace("-", " "), "acts on screens of a finite "
                                   "conductance, and the generated screens are ideal (no conductivity and filter "
                                   "thickness: they drain their whole base)",
                                   "give --screen-conductivity <m/s> and --screen-thickness <m> (or [screens] "
                                   "conductivity and filter_thickness in the scene), or drop the option")
    return out


def own_screens(scene):
    """The scene's own screen polygons as a GeoDataFrame (None if it has none)."""
    sc = getattr(scene, "screens", None)
    if sc is None or not is_hazard_scene(scene):
        return sc
    import geopandas as gpd

    if isinstance(sc.path, gpd.GeoDataFrame):
        return sc.path
    return _placements.from_layer(sc.path, layer=sc.layer)


__all__ = ["candidates_for", "generated_drainage", "own_conductivity", "own_screens", "path_line_of"]
