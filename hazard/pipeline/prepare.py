"""From a :class:`~hazard.scene.scene.Scene` to the core's inputs, with every check against the DTM.

Nothing is simulated or written here: a bad input fails before the run starts, with a
:class:`~hazard.common.errors.HazardInputError` naming the file, the field and the fix.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import debrisflow

from ..common.errors import HazardInputError
from ..common.names import source_name
from ..inputs.checkpoints import Checkpoint, orient_checkpoint
from ..inputs.grid import DtmGrid
from ..inputs.release import Release, seed_polygons, seed_raster
from ..inputs.screens import prepare_screens
from ..inputs.vectors import (
    LINES,
    attribute_values,
    check_inside,
    feature_names,
    lines_of,
    read_layer,
    section_polygons,
)
from ..scene.material import material_of, pore_pressure_of
from ..scene.scene import Scene


@dataclass(frozen=True, eq=False)
class PreparedScene:
    """The checked inputs of a run, on the DTM grid (arrays in terrain order)."""

    scene: Scene
    grid: DtmGrid
    release: Release | None  # None: an inflow-only scene
    release_polygons: list
    material: debrisflow.Material
    pore_pressure: debrisflow.PorePressure | None
    screen_labels: np.ndarray | None  # int, 0 = none, k = screen k
    screen_polygons: list
    screen_names: list
    screen_permeability: list
    screen_drainage: list  # debrisflow.ScreenDrainage per screen; empty: ideal screens
    erodible_depth: np.ndarray | None  # m
    checkpoints: list[Checkpoint]
    path_line: object  # shapely LineString or None
    node_spacing: float
    scene_hash: str  # Scene.hash() when the inputs were read
    estimate: object = None  # hazard.pipeline.resources.Estimate made before the nodes were seeded
    dams: list = ()  # hazard.inputs.dams.Dam, each with its crest and raised volume
    bed_raise: np.ndarray | None = None  # m the dams raise the bed (terrain order); grid.terrain is the raised bed
    resistance_areas: list = ()  # hazard.inputs.resistance.ResistanceArea, each with its coefficient
    resistance_coefficient: np.ndarray | None = None  # c_res (1/m, terrain order, 0 outside the areas)
    inflow_lines: list = ()  # hazard.inputs.inflow.InflowLine, each with its hydrograph and nodes
    inflow: object = None  # debrisflow.inflow.Inflow: every line's nodes, sorted by entry time

    @property
    def resistance_height(self) -> float | None:
        """The resistance areas' effective height h_eff (m; the scene's); None: the whole flow height."""
        return self.scene.resistance.effective_height if self.scene.resistance is not None else None


def _area_rheologies(scene: Scene, gdf, name: str, release: Release) -> Release:
    """Per release polygon basal-law parameters from ``[release] friction_angle_attribute`` /
    ``turbulence_attribute``: one core ``Rheology`` per distinct combination, and each node's index into them."""
    import dataclasses

    from ..scene.material import rheology_of

    rel = scene.release
    overrides = {}
    if rel.friction_angle_attribute is not None:
        overrides["friction_angle"] = attribute_values(gdf, rel.friction_angle_attribute, name=name,
                                                       what="release friction angle", unit="deg", upper=89.0)
    if rel.turbulence_attribute is not None:
        overrides["turbulence"] = attribute_values(gdf, rel.turbulence_attribute, name=name,
                                                   what="release Voellmy turbulence", unit="m/s2")
    if not overrides:
        return release
    table, per_polygon = [], []
    for k in range(len(gdf)):
        section = dataclasses.replace(scene.material, **{key: float(v[k]) for key, v in overrides.items()})
        try:
            law = rheology_of(section)
        except debrisflow.InputError as exc:
            raise HazardInputError(name, f"feature {k} basal law", str(exc),
                                   "fix that polygon's friction_angle / turbulence attribute") from None
        if law not in table:
            table.append(law)
        per_polygon.append(table.index(law))
    return release.with_rheologies(table, np.asarray(per_polygon)[release.polygon_of_node])


def prepare(scene: Scene, *, memory_limit: float | None = None) -> PreparedScene:
    """Read and check every input of ``scene`` against its DTM; estimate the run and seed the release nodes.

    memory_limit : bytes the run may need (None: the memory available now; ``math.inf``: no check); a scene whose
    estimate (:mod:`hazard.pipeline.resources`) exceeds it is refused before any node is seeded.
    """
    import shapely

    grid = DtmGrid.open(scene.dtm.path, source_name(scene.dtm.path, "dtm"))
    crs = grid.crs
    dams: list = []
    bed_raise = None
    if scene.dams is not None:
        from ..inputs.dams import prepare_dams

        # Before anything samples the terrain: the release is seeded, and checkpoints oriented, on the bed the
        # core will run on.
        dams, bed_raise = prepare_dams(scene.dams, grid, source_name(scene.dams.path, "dams"))
        grid = grid.with_raised_bed(bed_raise)
    run = scene.run
    spacing = run.node_spacing if run.node_spacing is not None else grid.cell_size

    rel = scene.release
    polygons: list = []
    inflow_lines: list = []
    inflow = None
    extra_nodes = 0
    if scene.inflow is not None:
        from ..inputs.inflow import prepare_inflow

        inflow_lines, inflow = prepare_inflow(scene.inflow, grid, spacing, source_name(scene.inflow.path, "inflow"),
                                              scene.source)
        extra_nodes = inflow.count
    release = None
    if rel is None:
        estimate = _estimate(scene, grid, 0.0, spacing, memory_limit, extra_nodes)
    elif rel.thickness_raster is not None:
        name = source_name(rel.thickness_raster, "release thickness_raster")
        thickness_grid = grid.match_raster(rel.thickness_raster, "release thickness", name)
        area = float(np.count_nonzero(np.nan_to_num(thickness_grid) > 0)) * grid.terrain.dx * grid.terrain.dy
        estimate = _estimate(scene, grid, area, spacing, memory_limit, extra_nodes)
        release = seed_raster(grid.terrain, thickness_grid, spacing=spacing, name=name)
    else:
        name, gdf = section_polygons(rel, "release", "release", grid, crs, data_required=True)
        estimate = _estimate(scene, grid, float(shapely.union_all(gdf.geometry.values).area), spacing,
                             memory_limit, extra_nodes)
        if rel.thickness_attribute is not None:
            thickness = attribute_values(gdf, rel.thickness_attribute, name=name, what="release thickness",
                                         unit="m")
        else:
            thickness = np.full(len(gdf), float(rel.thickness))
        polygons = list(gdf.geometry.values)
        release = seed_polygons(grid.terrain, polygons, thickness, spacing=spacing, name=name)
        if rel.pore_pressure_ratio_attribute is not None:
            ru = attribute_values(gdf, rel.pore_pressure_ratio_attribute, name=name, what="pore-pressure ratio Ru",
                                  unit="-", allow_zero=True, upper=1.5)
            release = release.with_initial_ratio(ru[release.polygon_of_node])
        release = _area_rheologies(scene, gdf, name, release)

    screens = prepare_screens(scene.screens, grid)

    erodible = None
    if scene.erosion is not None:
        er = scene.erosion
        if er.raster is not None:
            name = source_name(er.raster, "erosion raster")
            depth = grid.match_raster(er.raster, "erodible depth", name)
            depth = np.where(np.isfinite(depth), depth, 0.0)
            if np.any(depth < 0):
                raise HazardInputError(name, "values", f"erodible depth {depth.min():g} m is negative",
                                       "give depths >= 0 (m)")
        else:
            name, gdf = section_polygons(er, "erosion", "erosion", grid, crs, data_required=False)
            if er.depth_attribute is not None:
                values = attribute_values(gdf, er.depth_attribute, name=name, what="erodible depth", unit="m")
            else:
                values = np.full(len(gdf), float(er.depth))
            depth = grid.rasterize(list(zip(gdf.geometry.values, values, strict=True)))
        if grid.terrain.nodata_mask is not None:
            depth = np.where(grid.terrain.nodata_mask, 0.0, depth)
        if bed_raise is not None:
            depth = np.where(bed_raise > 0, 0.0, depth)  # a dam is built, not erodible debris
        erodible = depth

    resistance_areas: list = []
    resistance_coefficient = None
    if scene.resistance is not None:
        from ..inputs.resistance import prepare_resistance

        resistance_areas, resistance_coefficient = prepare_resistance(
            scene.resistance, grid, source_name(scene.resistance.path, "resistance"))

    path_line = None
    if scene.path is not None:
        name = source_name(scene.path.path, "path")
        gdf = read_layer(scene.path.path, layer=scene.path.layer, name=name, dtm_crs=crs, kinds=LINES,
                         what="path line", section="[path]")
        import shapely

        path_line = shapely.line_merge(gdf.geometry.values[0])
        if path_line.geom_type != "LineString":
            raise HazardInputError(name, "feature 0 geometry", "the path is not one connected line",
                                   "join its parts into one line from the release to the runout zone")
        if not shapely.intersects(path_line, grid.extent_box()):
            raise HazardInputError(name, "feature 0 geometry", "path line lies outside the DTM",
                                   "check its CRS and position")

    if inflow_lines and path_line is not None:
        from ..inputs.inflow import check_against_path

        inflow_lines = check_against_path(inflow_lines, path_line, source_name(scene.inflow.path, "inflow"))

    checkpoints: list[Checkpoint] = []
    if scene.checkpoints is not None:
        cp = scene.checkpoints
        name = source_name(cp.path, "checkpoints")
        gdf = read_layer(cp.path, layer=cp.layer, name=name, dtm_crs=crs, kinds=LINES, what="checkpoint lines",
                         section="[checkpoints]")
        check_inside(gdf, grid, name=name, what="checkpoint line", data_required=True)
        names = feature_names(gdf, cp.name_attribute, "checkpoint", required=cp.name_attribute is not None, source=name)
        for label, geom in zip(names, gdf.geometry.values, strict=True):
            parts = lines_of(geom)
            for j, part in enumerate(parts):
                checkpoints.append(orient_checkpoint(label if len(parts) == 1 else f"{label}_{j + 1}", part,
                                                     path_line, grid.terrain))

    return PreparedScene(scene=scene, grid=grid, release=release, release_polygons=polygons,
                         material=material_of(scene), pore_pressure=pore_pressure_of(scene),
                         **screens, erodible_depth=erodible, checkpoints=checkpoints,
                         path_line=path_line, node_spacing=float(spacing), scene_hash=scene.hash(),
                         estimate=estimate, dams=dams, bed_raise=bed_raise, resistance_areas=resistance_areas,
                         resistance_coefficient=resistance_coefficient, inflow_lines=inflow_lines, inflow=inflow)


def simulate_arguments(p: PreparedScene, observer=None) -> tuple[tuple, dict]:
    """Every argument of ``debrisflow.simulate`` for the prepared scene ``p``, the one place a scene's keys become
    the core's inputs: ``(terrain, nodes, material)`` and the keywords ``end_time`` and the run groups ``physics``
    (the level with the path length, pore pressure, the two-phase material, erosion, resistance areas, integer
    screen labels, per-area basal laws, inflow), ``numerics``, ``output`` (maps, the snapshot times, ``observer(t,
    state)`` every ``[run] observe_interval`` s) and ``stopping``. Dams reach the core as the terrain itself (the
    raised bed, ``p.grid.terrain``)."""
    import math

    scene = p.scene
    run = scene.run
    physics: dict = {"model": run.model, "pore_pressure": p.pore_pressure}
    if p.path_line is not None:
        physics["path_length"] = float(p.path_line.length)  # sets the propagation time of the auto choice
    if p.pore_pressure is not None:
        # Describing the two-phase material lets "auto" pick 2P when the phases can separate (docs/model.md §2).
        physics["two_phase"] = debrisflow.TwoPhase(min_porosity=scene.material.min_porosity,
                                                   residual_saturation=scene.material.residual_saturation)
    if p.erodible_depth is not None and scene.erosion.rate > 0:
        physics["erosion"] = debrisflow.Erosion(depth=p.erodible_depth, rate=scene.erosion.rate)
    if p.resistance_coefficient is not None:
        physics["resistance"] = debrisflow.Resistance(
            p.resistance_coefficient,
            effective_height=math.inf if p.resistance_height is None else p.resistance_height)
    if p.screen_labels is not None:
        physics["screens"] = p.screen_labels  # integer labels, kept integer by the core
        if p.screen_drainage:
            physics["screen_drainage"] = list(p.screen_drainage)
    if p.release is not None and p.release.rheologies is not None:
        physics["rheologies"] = p.release.rheologies
    if p.inflow is not None:
        physics["inflow"] = p.inflow
    output = debrisflow.Output(snapshot_times=tuple(float(t) for t in scene.output.snapshot_times), maps=True,
                               arrival_threshold=run.arrival_threshold, progress=False, observer=observer,
                               observe_interval=run.observe_interval)
    kwargs = {"end_time": run.end_time,
              "physics": debrisflow.Physics(**physics),
              "numerics": debrisflow.Numerics(cfl=run.cfl, min_smoothing_ratio=run.min_smoothing_ratio),
              "output": output,
              "stopping": debrisflow.Stopping(at_rest=run.stop_at_rest,
                                              kinetic_energy_fraction=run.kinetic_energy_fraction)}
    return (p.grid.terrain, p.release.nodes if p.release is not None else None, p.material), kwargs


def _estimate(scene: Scene, grid: DtmGrid, area: float, spacing: float, memory_limit, extra_nodes: int = 0):
    """The run's estimate (logged for the command line), refused when over ``memory_limit``; ``extra_nodes`` the
    inflow's nodes (all of them: the core holds their rows from the start)."""
    import logging

    from . import resources

    pp = scene.pore_pressure
    est = resources.estimate(release_area_m2=area, spacing=spacing, grid_cells=int(np.prod(grid.shape)),
                             model=scene.run.model, pore_pressure=pp is not None, two_phase_possible=pp is not None,
                             column_points=pp.points if pp is not None else 0, end_time=scene.run.end_time,
                             cfl=scene.run.cfl, erosion=scene.erosion is not None, extra_nodes=extra_nodes)
    resources.check_memory(est, memory_limit, source=scene.source)
    logging.getLogger("hazard").info(est.describe())
    return est





__all__ = ["PreparedScene", "prepare", "simulate_arguments"]
