"""Resistance areas (``[resistance]``): polygons whose obstacles — forest, buildings — add drag to the flow.

Each polygon carries a drag coefficient per area ``c_res`` (1/m; the section's ``coefficient``, or each polygon's
``coefficient_attribute``); the core applies ``τ_res = ½ ρ c_res |v| v min(h, h_eff)`` where a node's nearest DTM
cell lies in an area (:mod:`debrisflow.resistance`, docs/model.md §4.5). The polygons are burnt onto the DTM grid
by cell centre; where areas overlap, the larger coefficient holds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.errors import HazardInputError
from .vectors import POLYGONS, attribute_values, check_inside, feature_names, read_layer


@dataclass(frozen=True, eq=False)
class ResistanceArea:
    """One resistance polygon: its name, plan geometry (DTM CRS, m), coefficient ``c_res`` (1/m) and the DTM cells
    whose centres it holds."""

    name: str
    polygon: object
    coefficient: float
    cells: int

    def summary(self, effective_height: float | None) -> dict:
        return {"name": self.name, "area_m2": float(self.polygon.area), "cells": int(self.cells),
                "coefficient_per_m": float(self.coefficient), "effective_height_m": effective_height}


def prepare_resistance(section, grid, name: str) -> tuple[list[ResistanceArea], np.ndarray]:
    """The areas of a ``[resistance]`` section on ``grid`` (a :class:`hazard.inputs.grid.DtmGrid`), checked, and the
    coefficient grid ``c_res`` (1/m, terrain order, 0 outside the areas and over nodata). ``name`` is how messages
    call the layer."""
    gdf = read_layer(section.path, layer=section.layer, name=name, dtm_crs=grid.crs, kinds=POLYGONS,
                     what="resistance polygons", section="[resistance]")
    # over nodata they do nothing (no node goes there), so only the DTM's extent is required
    check_inside(gdf, grid, name=name, what="resistance polygon", data_required=False)
    names = feature_names(gdf, section.name_attribute, "resistance", required=section.name_attribute is not None,
                          source=name)
    if section.coefficient_attribute is not None:
        values = attribute_values(gdf, section.coefficient_attribute, name=name,
                                  what="resistance coefficient c_res", unit="1/m", allow_zero=True)
    else:
        values = np.full(len(gdf), float(section.coefficient))
    coefficient = np.zeros(grid.shape)
    areas: list[ResistanceArea] = []
    for k, (geom, c) in enumerate(zip(gdf.geometry.values, values, strict=True)):
        inside = grid.rasterize([(geom, 1)], dtype="uint8") > 0
        cells = int(inside.sum())
        if cells == 0:
            raise HazardInputError(name, f"feature {k} geometry", "resistance polygon holds no DTM cell centre",
                                   "draw it at least one cell wide, or remove it")
        coefficient = np.where(inside, np.maximum(coefficient, float(c)), coefficient)
        areas.append(ResistanceArea(name=names[k], polygon=geom, coefficient=float(c), cells=cells))
    if grid.terrain.nodata_mask is not None:
        coefficient = np.where(grid.terrain.nodata_mask, 0.0, coefficient)
    return areas, coefficient


__all__ = ["ResistanceArea", "prepare_resistance"]
