"""Screens (``[screens]``): permeable patches of the bed, drawn as polygons, as integer labels on the DTM grid
(0 = none, k = screen k) with their names and hydraulic conductivities (docs/model.md, "Screens")."""

from __future__ import annotations

import numpy as np

from ..common.errors import HazardInputError
from .vectors import attribute_values, feature_names, section_polygons


def prepare_screens(section, grid) -> dict:
    """The screens of a scene's ``[screens]`` ``section`` (None: no screens) on ``grid`` (a
    :class:`~hazard.inputs.grid.DtmGrid`), as the fields of :class:`~hazard.pipeline.prepare.PreparedScene`:
    ``screen_labels`` (int32 grid in terrain order, or None), ``screen_polygons``, ``screen_names``,
    ``screen_permeability`` (m/s, one per screen, or empty: the scene's single value)."""
    out = {"screen_labels": None, "screen_polygons": [], "screen_names": [], "screen_permeability": []}
    if section is None:
        return out
    name, gdf = section_polygons(section, "screens", "screen", grid, grid.crs, data_required=True)
    polygons = list(gdf.geometry.values)
    permeability = []
    if section.permeability_attribute is not None:
        permeability = [float(v) for v in attribute_values(gdf, section.permeability_attribute, name=name,
                                                            what="screen hydraulic conductivity", unit="m/s")]
    # all_touched: a screen a cell or two wide must not vanish between cell centres
    labels = grid.rasterize([(g, k + 1) for k, g in enumerate(polygons)], all_touched=True, dtype="int32")
    for k in range(len(polygons)):
        if not np.any(labels == k + 1):
            raise HazardInputError(name, f"feature {k} geometry", "screen covers no DTM cell",
                                   "draw it at least one cell wide")
    out.update(screen_labels=labels, screen_polygons=polygons, screen_names=feature_names(gdf, "name", "screen"),
               screen_permeability=permeability)
    return out


__all__ = ["prepare_screens"]
