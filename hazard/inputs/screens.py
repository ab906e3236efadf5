"""Screens (``[screens]``): permeable patches of the bed, drawn as polygons, as integer labels on the DTM grid
(0 = none, k = screen k) with their names, hydraulic conductivities and how each drains (docs/model.md §6)."""

from __future__ import annotations

import numpy as np

from ..common.errors import HazardInputError
from .vectors import attribute_values, feature_names, section_polygons


def prepare_screens(section, grid) -> dict:
    """The screens of a scene's ``[screens]`` ``section`` (None: no screens) on ``grid`` (a
    :class:`~hazard.inputs.grid.DtmGrid`), as the fields of :class:`~hazard.pipeline.prepare.PreparedScene`:
    ``screen_labels`` (int32 grid in terrain order, or None), ``screen_polygons``, ``screen_names``,
    ``screen_permeability`` (m/s, one per screen, or empty: the scene's single value), ``screen_drainage`` (one
    :class:`debrisflow.ScreenDrainage` per screen, or empty: ideal screens)."""
    out = {"screen_labels": None, "screen_polygons": [], "screen_names": [], "screen_permeability": [],
           "screen_drainage": []}
    if section is None:
        return out
    name, gdf = section_polygons(section, "screens", "screen", grid, grid.crs, data_required=True)
    polygons = list(gdf.geometry.values)
    permeability = []
    if section.permeability_attribute is not None:
        permeability = [float(v) for v in attribute_values(gdf, section.permeability_attribute, name=name,
                                                            what="screen hydraulic conductivity", unit="m/s",
                                                            allow_zero=True)]  # 0: a closed screen
    # all_touched: a screen a cell or two wide must not vanish between cell centres
    labels = grid.rasterize([(g, k + 1) for k, g in enumerate(polygons)], all_touched=True, dtype="int32")
    for k in range(len(polygons)):
        if not np.any(labels == k + 1):
            raise HazardInputError(name, f"feature {k} geometry", "screen covers no DTM cell",
                                   "draw it at least one cell wide")
    out.update(screen_labels=labels, screen_polygons=polygons, screen_names=feature_names(gdf, "name", "screen"),
               screen_permeability=permeability, screen_drainage=screen_drainage(section, gdf, name))
    return out


def screen_drainage(section, gdf, name) -> list:
    """One :class:`debrisflow.ScreenDrainage` per polygon of ``gdf`` from the ``[screens]`` keys (docs/model.md §6),
    or ``[]`` when no filter thickness is given (ideal screens; a conductivity alone is only recorded). The keys'
    combinations were checked with the scene (``hazard.scene.checks.screen_drainage_problems``); here the
    attributes' values: k_s >= 0, d_s > 0, 0 < f <= 1, L_c > 0 (docs/model.md §6.1)."""
    import debrisflow

    if section.filter_thickness is None and section.filter_thickness_attribute is None:
        return []
    n = len(gdf)

    def per_polygon(value, attribute, what, unit, **bounds):
        if attribute is not None:
            return [float(v) for v in attribute_values(gdf, attribute, name=name, what=what, unit=unit, **bounds)]
        return [value] * n

    k = per_polygon(section.conductivity, section.permeability_attribute, "screen hydraulic conductivity", "m/s",
                    allow_zero=True)
    d = per_polygon(section.filter_thickness, section.filter_thickness_attribute, "screen filter thickness", "m")
    f = per_polygon(1.0 if section.open_fraction is None else section.open_fraction, section.open_fraction_attribute,
                    "screen open fraction", "-", upper=1.0)
    lc = per_polygon(section.clogging_depth, section.clogging_depth_attribute, "screen clogging depth", "m")
    return [debrisflow.ScreenDrainage(open_fraction=fi, conductivity=ki, thickness=di, clogging_depth=ci)
            for ki, di, fi, ci in zip(k, d, f, lc, strict=True)]


__all__ = ["prepare_screens"]
