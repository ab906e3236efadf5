"""Seeding the release: SPH nodes over the release polygons or thickness raster (docs/model.md §8).

Nodes sit on the core's hexagonal lattice (``debrisflow.NodeSet.from_thickness``) at the scene's node spacing.
Thicknesses are bed-normal (m), as in the core, so a node's volume is ``h / cos θ`` times its plan area.

Over polygons, the polygon's volume ``h_p ∫ dA / cos θ`` (:func:`polygon_volume`: over the DTM's cells, each cell's plan
area inside the polygon at its own slope) is shared among its nodes in proportion to ``h / cos θ`` at each, so
the released volume is the polygon's to round-off whatever the node spacing and the lattice's fit to the
outline (a lattice alone misses or adds up to half a spacing along the whole perimeter, several per cent on a
small polygon). Overlapping polygons:
the later one wins where they overlap.

Over a thickness raster the node volumes are the lattice's, ``h / cos θ`` times the lattice cell.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

import debrisflow

from ..common.errors import HazardInputError


@dataclass(frozen=True)
class Release:
    """The seeded nodes and what they stand for: ``polygon_of_node`` (index of the polygon, -1 for a raster),
    ``area_m2`` (plan area of the release), ``expected_volume_m3`` (polygon areas × thickness / cos θ, or the
    raster's integral), ``thickness_m`` per polygon."""

    nodes: debrisflow.NodeSet
    polygon_of_node: np.ndarray
    area_m2: float
    expected_volume_m3: float
    thickness_m: list

    rheologies: list | None = None  # the core's Rheology per index of ``nodes.rheology_index``

    def with_initial_ratio(self, ratio: np.ndarray) -> Release:
        """The same release with a per-node initial pore-pressure ratio Ru (the core's ``NodeSet.initial_ratio``)."""
        n = self.nodes
        nodes = debrisflow.NodeSet(x=n.x, y=n.y, volume=n.volume, height=n.height, initial_ratio=ratio,
                                   rheology_index=n.rheology_index, spacing=n.spacing)
        return dataclasses.replace(self, nodes=nodes)

    def with_rheologies(self, rheologies: list, index: np.ndarray) -> Release:
        """The same release with a basal law per node: node ``i`` uses ``rheologies[index[i]]`` (release areas of
        their own material; the core's ``Physics(rheologies=...)``)."""
        n = self.nodes
        nodes = debrisflow.NodeSet(x=n.x, y=n.y, volume=n.volume, height=n.height, initial_ratio=n.initial_ratio,
                                   rheology_index=index, spacing=n.spacing)
        return dataclasses.replace(self, nodes=nodes, rheologies=list(rheologies))

    def summary(self) -> dict:
        return {"nodes": int(self.nodes.count), "volume_m3": float(self.nodes.total_volume),
                "expected_volume_m3": float(self.expected_volume_m3), "area_m2": float(self.area_m2),
                "polygons": len(self.thickness_m), "thickness_m": [float(t) for t in self.thickness_m]}


def seed_polygons(terrain: debrisflow.Terrain, polygons: list, thickness: np.ndarray, *, spacing: float,
                  name: str) -> Release:
    """Nodes over ``polygons`` (shapely, DTM CRS) with bed-normal ``thickness`` per polygon (m)."""
    import shapely

    effective = []
    for k, poly in enumerate(polygons):
        later = [p for p in polygons[k + 1:] if shapely.intersects(p, poly)]
        effective.append(poly.difference(shapely.union_all(later)) if later else poly)
    xmin, ymin, xmax, ymax = shapely.total_bounds(np.array(effective, dtype=object))
    pad = spacing
    bounds = (xmin - pad, xmax + pad, ymin - pad, ymax + pad)

    def owner(x, y):
        which = np.full(np.size(x), -1, dtype=np.int64)
        for k, poly in enumerate(effective):
            which[shapely.contains_xy(poly, x, y)] = k
        return which

    def h_of(x, y):
        which = owner(x, y)
        return np.where(which >= 0, thickness[np.maximum(which, 0)], 0.0)

    try:
        nodes = debrisflow.NodeSet.from_thickness(terrain, h_of, spacing=spacing, bounds=bounds)
    except debrisflow.InputError as exc:
        raise HazardInputError(name, "geometry", f"no node could be seeded ({exc})",
                               "check that the release lies on the DTM, or refine [run] node_spacing") from None
    which = owner(nodes.x, nodes.y)
    volume = nodes.volume.copy()
    expected = 0.0
    for k, poly in enumerate(effective):
        inside = which == k
        n_k = int(inside.sum())
        if n_k == 0:
            raise HazardInputError(name, f"feature {k} geometry", f"polygon of {poly.area:.1f} m² holds no node "
                                   f"at a node spacing of {spacing:g} m", "refine [run] node_spacing or enlarge it")
        # The lattice gives h/cosθ × cell at each node; the polygon holds V_k = h_k ∫ dA / cos θ over the DTM's
        # cells (area inside the polygon, cos θ of the cell), which no node spacing changes: the nodes share V_k
        # in proportion to their lattice volumes, so the local 1/cos θ is kept and the total is exact.
        v_k = polygon_volume(terrain, poly, float(thickness[k]))
        volume[inside] *= v_k / float(volume[inside].sum())
        expected += v_k
    nodes = debrisflow.NodeSet(x=nodes.x, y=nodes.y, volume=volume, height=nodes.height, spacing=nodes.spacing)
    return Release(nodes=nodes, polygon_of_node=which, area_m2=float(sum(p.area for p in effective)),
                   expected_volume_m3=expected, thickness_m=list(np.asarray(thickness, dtype=float)))


def seed_raster(terrain: debrisflow.Terrain, thickness_grid: np.ndarray, *, spacing: float, name: str) -> Release:
    """Nodes where the bed-normal thickness raster (terrain order, m) is > 0."""
    grid = np.where(np.isfinite(thickness_grid), thickness_grid, 0.0)
    if np.any(grid < 0):
        raise HazardInputError(name, "values", f"thickness {grid.min():g} m is negative",
                               "give thicknesses >= 0 (0 outside the release)")
    if not np.any(grid > 0):
        raise HazardInputError(name, "values", "no cell has a thickness > 0 on the DTM",
                               "check the raster's values and its position on the DTM")
    if terrain.nodata_mask is not None and np.any((grid > 0) & terrain.nodata_mask):
        raise HazardInputError(name, "values", "release thickness over nodata cells of the DTM",
                               "set the thickness to 0 there or fill the DTM")
    try:
        nodes = debrisflow.NodeSet.from_thickness(terrain, grid, spacing=spacing)
    except debrisflow.InputError as exc:
        raise HazardInputError(name, "values", f"no node could be seeded ({exc})",
                               "refine [run] node_spacing") from None
    s = terrain.surface_grids()
    cos = 1.0 / np.sqrt(1.0 + s[..., 1] ** 2 + s[..., 2] ** 2)
    expected = float(np.sum(grid / cos) * terrain.dx * terrain.dy)
    area = float(np.sum(grid > 0) * terrain.dx * terrain.dy)
    return Release(nodes=nodes, polygon_of_node=np.full(nodes.count, -1), area_m2=area,
                   expected_volume_m3=expected, thickness_m=[float(grid.max())])


def polygon_volume(terrain: debrisflow.Terrain, poly, thickness: float) -> float:
    """The volume (m³) a polygon releases at bed-normal ``thickness`` (m): ``h ∫ dA / cos θ``, summed over the
    DTM's cells as the plan area of each cell inside the polygon times ``1 / cos θ`` of the cell (θ the bed's
    slope there, from the terrain's surface gradients). It depends on the DTM and the polygon only, not on the
    node spacing."""
    import shapely

    ny, nx = terrain.shape
    xmin, ymin, xmax, ymax = poly.bounds
    i0 = max(int(np.floor((xmin - terrain.x0) / terrain.dx + 0.5)) - 1, 0)
    i1 = min(int(np.ceil((xmax - terrain.x0) / terrain.dx + 0.5)) + 1, nx)
    j0 = max(int(np.floor((ymin - terrain.y0) / terrain.dy + 0.5)) - 1, 0)
    j1 = min(int(np.ceil((ymax - terrain.y0) / terrain.dy + 0.5)) + 1, ny)
    x = terrain.x0 + terrain.dx * np.arange(i0, i1)
    y = terrain.y0 + terrain.dy * np.arange(j0, j1)
    X, Y = np.meshgrid(x, y)
    boxes = shapely.box(X - terrain.dx / 2, Y - terrain.dy / 2, X + terrain.dx / 2, Y + terrain.dy / 2)
    inside = shapely.area(shapely.intersection(boxes, poly))
    s = terrain.surface_grids()[j0:j1, i0:i1]
    secant = np.sqrt(1.0 + s[..., 1] ** 2 + s[..., 2] ** 2)
    return float(thickness * np.sum(inside * secant))


__all__ = ["Release", "polygon_volume", "seed_polygons", "seed_raster"]
