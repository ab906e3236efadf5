"""Dams and walls (``[dams]``): lines whose crest raises the bed the flow runs on.

Method. A dam enters the run as terrain, not as a new force in the solver: the bed the core sees is the DTM
raised under and beside each dam line to (``debrisflow.dam_raise``, the formula the core's
``Terrain.with_wall`` shares)

    bed = max(ground, crest(s) - max(d - w/2, 0) tan β)

with ``d`` the plan distance (m) of a cell centre from the line, ``s`` the distance along the line (m) of the line's
point nearest to it, ``crest(s)`` the crest elevation there (m), ``w`` the crest width (m) and ``β`` the flanks'
slope. The crest is either the lines' own Z (a 3-D line carries the crest elevation at its vertices, as
AvaFrame's dam lines do; linear between them) or the ground along the line plus a height (``height`` or
``height_attribute``, m above the ground; the ground sampled on the core's bed surface along the line). Beyond a line's ends the
distance is to the end point, so a dam ends in a half cone.

Why a raised bed: the flow then meets a dam as it meets any rise of the terrain. It is stopped where it lacks the
energy to climb the flank, ponds behind it, is turned along it where it meets it at an angle, and overtops where
the pond or the flow reaches the crest — all from the motion on a curved bed and the pressure gradient the core
already has (docs/model.md §3.3, §8.3), at every model level, with the mass balance untouched and nothing for the
core to learn. A reflecting wall (nodes bounced off the line) would be sharper, but needs the line inside the
solver's step and a rule for overtopping of its own.

What the grid resolves. The bed is the DTM's grid: the core takes its slopes by central differences over two cells
and the bed between the grid points as the bicubic surface through them, so a dam is felt over at least three cells across, whatever its
drawn slope: a crest one cell wide and ``H`` high shows a flank slope of ``H / (2Δ)`` (Δ the cell size; 0.3 for a
3 m wall on a 5 m grid, though drawn at 60°). What it keeps is the rise the flow must climb: the crest cells are
raised to the full crest, and the crest is widened to at least the cell's diagonal ``Δ √2`` (every cell the line
crosses has its centre within ``Δ/√2`` of it), so the raised crest cells join without a gap between cell centres
for the flow to pass through. The flow's own heights are smoothed over two smoothing lengths (about 2.4 node
spacings, docs/model.md §8.4), so a pond behind a dam narrower than that is smeared too. A dam is retention and
deflection at the scale of the grid and the node spacing; a wall thinner than a cell is drawn as one a cell and a
half wide. The maps (``max_flow_height`` ...) stay flow heights on the DTM's grid: the raised bed is not flow, and
the DTM written and drawn is the one read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import debrisflow

from ..common.errors import HazardInputError
from .vectors import LINES, attribute_values, check_inside, feature_names, lines_of, read_layer

#: A crest this far (m) below the ground at a vertex is not a crest elevation (a 2-D line stored with Z = 0, a Z in
#: another datum); less is taken as a dam that ends at ground level.
CREST_BELOW_GROUND_TOLERANCE = 1.0


@dataclass(frozen=True, eq=False)
class Dam:
    """One dam line and the bed it raises.

    line : plan ``LineString`` in the DTM's CRS (m). ``crest_s``, ``crest_z``: the crest elevation (m) at distances
    along the line (m), linear between. ``slope_deg`` the flanks' slope; ``crest_width`` the crest width used (m,
    widened to the cell diagonal); ``crest_from`` ``"Z"`` (the line's own Z) or ``"height"`` (ground plus a height).
    ``crest_height`` (min, max) of the crest above the ground along the line (m); ``cells`` the DTM cells raised,
    ``volume`` the raised bed's volume (m³, this dam's own, on the DTM's cells).
    """

    name: str
    line: object
    crest_s: np.ndarray
    crest_z: np.ndarray
    slope_deg: float
    crest_width: float
    crest_from: str
    crest_height: tuple[float, float]
    cells: int
    volume: float

    def crest(self, s) -> np.ndarray:
        """Crest elevation (m) at distances ``s`` along the line (m)."""
        return np.interp(s, self.crest_s, self.crest_z)

    def crest_line(self):
        """The line as a 3-D ``LineString`` with the crest elevation as Z at its vertices (a ``[dams]`` layer
        reads it back as the same crest)."""
        import shapely

        xy = shapely.get_coordinates(self.line)
        s = shapely.line_locate_point(self.line, shapely.points(xy))
        return shapely.LineString(np.column_stack([xy, self.crest(s)]))

    def summary(self) -> dict:
        return {"name": self.name, "length_m": float(self.line.length),
                "crest_height_min_m": float(self.crest_height[0]), "crest_height_max_m": float(self.crest_height[1]),
                "crest_from": self.crest_from, "slope_deg": float(self.slope_deg),
                "crest_width_m": float(self.crest_width), "cells": int(self.cells), "volume_m3": float(self.volume)}


def prepare_dams(section, grid, name: str) -> tuple[list[Dam], np.ndarray]:
    """The dams of a ``[dams]`` section on ``grid`` (a :class:`hazard.inputs.grid.DtmGrid`), checked, and the height (m)
    by which they raise the bed, terrain order (0 off the dams and over nodata). ``name`` is how messages call the
    layer."""
    import shapely

    gdf = read_layer(section.path, layer=section.layer, name=name, dtm_crs=grid.crs, kinds=LINES,
                     what="dam lines", keep_z=True, section="[dams]")
    plan = gdf.set_geometry(shapely.force_2d(gdf.geometry.values))
    check_inside(plan, grid, name=name, what="dam line", data_required=True)
    names = feature_names(gdf, section.name_attribute, "dam", required=section.name_attribute is not None,
                          source=name)
    n = len(gdf)
    if section.height_attribute is not None:
        heights = attribute_values(gdf, section.height_attribute, name=name, what="dam crest height above ground",
                                   unit="m")
    elif section.height is not None:
        heights = np.full(n, float(section.height))
    else:
        heights = None
    if section.slope_attribute is not None:
        slopes = attribute_values(gdf, section.slope_attribute, name=name, what="dam flank slope", unit="degrees",
                                  upper=90.0, upper_open=True)
    else:
        slopes = np.full(n, float(section.slope))

    terrain = grid.terrain
    cell = max(terrain.dx, terrain.dy)
    width = max(float(section.crest_width), math.sqrt(terrain.dx ** 2 + terrain.dy ** 2))
    dams: list[Dam] = []
    raised = np.zeros(terrain.shape)
    for k, geom in enumerate(gdf.geometry.values):
        parts = lines_of(geom)
        for j, part in enumerate(parts):
            label = names[k] if len(parts) == 1 else f"{names[k]}_{j + 1}"
            line = shapely.force_2d(part)
            s, z = _crest_profile(part, line, None if heights is None else float(heights[k]), terrain, name, k)
            dam, own = _raise(label, line, s, z, float(slopes[k]), width, terrain, cell,
                              "height" if heights is not None else "Z")
            dams.append(dam)
            np.maximum(raised, own, out=raised)
    return dams, raised


def _crest_profile(part, line, height, terrain, name: str, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Distances along the line (m) and the crest elevation there (m): the ground plus ``height``, or the line's
    own Z. Raises when neither is given or the Z cannot be a crest elevation."""
    import shapely

    if height is not None:
        s, ground = _ground_along(line, terrain)
        return s, ground + height
    coords = shapely.get_coordinates(part, include_z=True)
    if not part.has_z or not np.all(np.isfinite(coords[:, 2])):
        raise HazardInputError(name, f"feature {k} geometry", "the dam line has no Z (crest elevation) and [dams] "
                               "gives no height", "give [dams] height = <m above ground> or height_attribute = "
                               "\"<field>\", or draw the line in 3-D with the crest elevation (m) as Z")
    s = shapely.line_locate_point(line, shapely.points(coords[:, :2]))
    ground = terrain.sample(coords[:, 0], coords[:, 1])["elevation"]
    below = ground - coords[:, 2]
    worst = int(np.argmax(below))
    if below[worst] > CREST_BELOW_GROUND_TOLERANCE:
        raise HazardInputError(name, f"feature {k} geometry", f"the line's Z {coords[worst, 2]:g} m at vertex {worst} "
                               f"lies {below[worst]:.1f} m below the ground ({ground[worst]:.1f} m), so it is not a "
                               "crest elevation", "give Z as the crest elevation in the DTM's height system, or give "
                               "[dams] height / height_attribute (m above ground) instead")
    order = np.argsort(s, kind="stable")
    return s[order], coords[order, 2]


def _raise(label, line, s, z, slope_deg, width, terrain, cell, crest_from) -> tuple[Dam, np.ndarray]:
    """One dam's raise of the bed (m, terrain order) and its :class:`Dam`."""
    import shapely

    tan = math.tan(math.radians(slope_deg))
    ground = terrain.elevation
    x0, y0, x1, y1 = line.bounds
    # The flank reaches H / tan(slope) on level ground, farther where the ground falls away from the dam: start
    # there and widen the window until the raise ends inside it (or the window is the whole grid).
    near = ground[_window(terrain, x0 - cell, x1 + cell, y0 - cell, y1 + cell)]
    low = float(np.nanmin(near)) if np.isfinite(near).any() else float(np.min(z))
    reach = 0.5 * width + max(float(np.max(z)) - low, 0.0) / tan + cell
    while True:
        window = _window(terrain, x0 - reach, x1 + reach, y0 - reach, y1 + reach)
        gx, gy = np.meshgrid(terrain.x[window[1]], terrain.y[window[0]])
        pts = shapely.points(gx.ravel(), gy.ravel())
        d = shapely.distance(line, pts).reshape(gx.shape)
        along = shapely.line_locate_point(line, pts).reshape(gx.shape)
        lift = debrisflow.dam_raise(ground[window], d, along, s, z, crest_width=width, slope_deg=slope_deg)
        if gx.shape == terrain.shape or not _touches_edge(lift, window, terrain.shape):
            break
        reach *= 2.0
    own = np.zeros(terrain.shape)
    own[window] = lift
    at, ground_along = _ground_along(line, terrain)
    height = np.interp(at, s, z) - ground_along
    dam = Dam(name=label, line=line, crest_s=np.asarray(s, dtype=float), crest_z=np.asarray(z, dtype=float),
              slope_deg=slope_deg, crest_width=width, crest_from=crest_from,
              crest_height=(float(np.min(height)), float(np.max(height))), cells=int(np.count_nonzero(lift > 0)),
              volume=float(lift.sum() * terrain.dx * terrain.dy))
    return dam, own


def _ground_along(line, terrain) -> tuple[np.ndarray, np.ndarray]:
    """Distances (m) every half cell along ``line`` and the DTM's elevation there (m, on the core's bed surface)."""
    import shapely

    step = 0.5 * min(terrain.dx, terrain.dy)
    s = np.linspace(0.0, line.length, max(int(np.ceil(line.length / step)), 1) + 1)
    xy = shapely.get_coordinates(shapely.line_interpolate_point(line, s))
    return s, terrain.sample(xy[:, 0], xy[:, 1])["elevation"]


def _touches_edge(lift: np.ndarray, window, shape) -> bool:
    """True when the raise reaches a side of ``window`` that is not the grid's own edge."""
    rows, cols = window
    sides = ((rows.start > 0, lift[0, :]), (rows.stop < shape[0], lift[-1, :]), (cols.start > 0, lift[:, 0]),
             (cols.stop < shape[1], lift[:, -1]))
    return any(inner and np.any(edge > 0) for inner, edge in sides)


def _window(terrain, xmin, xmax, ymin, ymax) -> tuple[slice, slice]:
    """Row and column slices of the grid points inside a plan box (m)."""
    x, y = terrain.x, terrain.y
    cols = np.flatnonzero((x >= xmin) & (x <= xmax))
    rows = np.flatnonzero((y >= ymin) & (y <= ymax))
    if cols.size == 0 or rows.size == 0:
        return slice(0, 0), slice(0, 0)
    return slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1)


__all__ = ["Dam", "prepare_dams"]
