"""The build of a run (validate → **build state** → chunk driver → result): the node rows and the records the
kernels take (``debrisflow.records``), each feature asked for its own.

:func:`build_run` lays out the rows (the block release, then the inflow's waiting rows; the two phases side by side;
free rows for the daughters of splits), chooses the model level (``levels.choose_level``) and asks each feature for
its kernel record: the pore-pressure columns and screens (``columns``), the two-phase parameters (``twophase``),
the erodible bed (``erosion``), the resistance areas (``resistance``), the inflow's entry times (``inflow``), the
node refinement's limits (``refine``). Everything that does not fit raises :class:`~debrisflow.InputError` here,
before anything runs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import stepper
from .config import Material, Numerics, Output, Physics, Stopping
from .errors import InputError
from .maps import NLAYER, new_accumulator
from .neighbours import new_wide
from .nodes import NodeSet
from .records import (Basal, Bed, Columns, Counters, Domain, Entrainment, Feed, Lists, Maps, Params, empty_cell_list,
                      row_buffers)
from .rheology import Rheology
from .sph import ALIVE, ELL, FLUID, H, HV, ID, NCOL, PHASE, POR, RH, SAT, SOLID, SPEED, VOL, VX, VY, X, X0, Y, Y0, Z, \
    ZX, ZXX, ZXY, ZY, ZYY
from .terrain import Terrain, crossing_reach


def periods(terrain: Terrain) -> tuple[float, float]:
    """The terrain's plan size along x and y (m): the periods of a periodic terrain."""
    ny, nx = terrain.shape
    return nx * terrain.dx, ny * terrain.dy


def domain_of(terrain: Terrain, numerics: Numerics) -> Domain:
    """The plan the kernels move nodes on (``records.Domain``): the terrain's periodic directions, its lower
    extent and size, and the run's dimension."""
    px, py = periods(terrain)
    ext = terrain.extent
    return Domain(bool(terrain.periodic[0]), bool(terrain.periodic[1]), float(ext[0]), float(ext[2]), float(px),
                  float(py), int(numerics.dimension))


def prepare_rows(terrain: Terrain, nodes: NodeSet, numerics: Numerics) -> tuple[np.ndarray, float, float]:
    """Node rows for the kernels, and the smoothing-length bounds ``(ell_min, ell_max)``.

    Heights start as the release prescribes (vertical thickness ``h / cos θ``); smoothing lengths from
    ``ℓ = κ sqrt(m / hv)`` (``κ ⋅ m / hv`` in a flume), bounded by ``min_smoothing_ratio`` and ``smoothing_growth``
    times the release's median ℓ (docs/model.md §8.4).
    """
    n = nodes.count
    rows = np.zeros((n, NCOL))
    s = terrain.sample(nodes.x, nodes.y, cubic=numerics.bed_surface == "bicubic")
    if np.any(s["valid"] < 0.5):
        k = int(np.argmax(s["valid"] < 0.5))
        raise InputError(
            f"{int(np.sum(s['valid'] < 0.5))} node(s) start off the terrain or over nodata "
            f"(first at x={nodes.x[k]:.3f}, y={nodes.y[k]:.3f}); move the release inside the DTM"
        )
    rows[:, X] = nodes.x
    rows[:, Y] = nodes.y
    rows[:, X0] = nodes.x
    rows[:, Y0] = nodes.y
    rows[:, VX] = nodes.vx
    rows[:, VY] = nodes.vy
    rows[:, VOL] = nodes.volume
    rows[:, Z] = s["elevation"]
    rows[:, ZX] = s["dzdx"]
    rows[:, ZY] = s["dzdy"]
    rows[:, ZXX] = s["d2zdx2"]
    rows[:, ZXY] = s["d2zdxdy"]
    rows[:, ZYY] = s["d2zdy2"]
    gg = 1.0 + s["dzdx"] ** 2 + s["dzdy"] ** 2
    rows[:, HV] = nodes.height * np.sqrt(gg)
    rows[:, H] = nodes.height
    rows[:, SPEED] = np.sqrt(nodes.vx**2 + nodes.vy**2 + (s["dzdx"] * nodes.vx + s["dzdy"] * nodes.vy) ** 2)
    rows[:, ALIVE] = 1.0
    rows[:, ID] = np.arange(n)
    area = rows[:, VOL] / rows[:, HV]  # plan area per node (m²; per unit width in a flume, m)
    ell = numerics.smoothing * (np.sqrt(area) if numerics.dimension == 2 else area)
    ell_ref = float(np.median(ell))
    ell_max = numerics.smoothing_growth * ell_ref
    ell_min = numerics.min_smoothing_ratio * ell_ref
    px, py = periods(terrain)
    for periodic, period, axis in ((terrain.periodic[0], px, "x"), (terrain.periodic[1], py, "y")):
        if periodic:
            limit = period / 6.0
            if ell_ref > limit:
                raise InputError(
                    f"the periodic {axis} period ({period:.4g} m) is narrower than six smoothing lengths "
                    f"({6 * ell_ref:.4g} m); widen the terrain or refine the node spacing"
                )
            ell_max = min(ell_max, limit)
    rows[:, ELL] = np.clip(ell, ell_min, ell_max)
    return rows, ell_min, ell_max


@dataclass
class Run:
    """A run's state as :func:`build_run` builds it (build state) and the chunk driver (``driver.drive``)
    advances it: the node rows (the live block ``rows[:n]``, then the inflow rows waiting), the records the kernels
    take (``debrisflow.records``), the cell list's buffers, and what the result needs of the inputs."""

    terrain: Terrain
    material: Material
    physics: Physics
    numerics: Numerics
    output: Output
    stopping: Stopping
    end_time: float
    choice: object
    table: list
    rows: np.ndarray
    n: int
    first: int
    released: float
    n_labels: int
    ell_ref: float  # the release's median smoothing length (m; prepare_rows)
    dom: Domain
    bed: Bed
    par: Params
    basal: Basal
    maps: Maps
    cols: Columns
    tp: object
    ero: Entrainment
    feed: Feed
    counters: Counters
    erosion_bed: tuple | None  # (bed elevation, validity) of an eroding run: the grids are refilled from them
    buffers: list = field(default_factory=list)  # cells, reach, wide, row_buffers
    lists: Lists | None = None  # the neighbour list's rows, kept from chunk to chunk (sized by the first walk)

    @property
    def level(self) -> str:
        return self.choice.level

    @property
    def pwp(self) -> bool:
        return self.cols.on

    @property
    def two(self) -> bool:
        return self.level.startswith("2P")

    def cell_list(self):
        return empty_cell_list(*self.buffers)


def loading_density(material: Material, pore_pressure, level: str) -> tuple[float, float | None]:
    """The density that loads the base (kg/m³; docs/model.md §4) and the submerged density ``ρ' = ρ - ρw`` of a
    level with pore fluid (``None`` without): ``ρ'`` with pore pressure or two phases, ``ρ - ρw`` for a saturated
    mixture run drained (a ``pore_pressure`` and a porosity given, no ``basal_density``), else the material's."""
    rho_w = material.fluid_density
    if level.endswith("+pwp") or level.startswith("2P"):
        if material.density <= rho_w:
            raise InputError(f"density {material.density} kg/m3 must exceed fluid_density {rho_w} kg/m3 for a "
                             "saturated mixture carrying pore pressure")
        rho_sub = material.density - rho_w  # (1-n)(ρs - ρw) for a saturated mixture of density ρ
        return rho_sub, rho_sub
    if (pore_pressure is not None and material.porosity is not None and material.basal_density is None
            and material.density > rho_w):
        return material.density - rho_w, None  # a saturated mixture, drained (docs/model.md §4)
    return material.loading_density, None


def build_run(terrain: Terrain, nodes: NodeSet | None, material: Material, end_time: float, physics: Physics,
              numerics: Numerics, output: Output, stopping: Stopping, path_length: float | None) -> Run:
    """The node rows, the model level and every feature's kernel record of a run (build state); raises
    :class:`InputError` for what does not fit."""
    from .columns import no_columns, pore_pressure_columns, screen_areas, screen_clogging, screen_labels
    from .erosion import entrainment
    from .inflow import feed_rows, split_inflow, solid_fraction, with_inflow
    from .levels import choose_level
    from .refine import refine_limits, reserve_rows, split_reserve
    from .resistance import resistance_areas
    from .twophase import no_two_phase, two_phase_params

    g = numerics.gravity
    pore_pressure, inflow = physics.pore_pressure, physics.inflow
    screen_grid, n_labels = screen_labels(physics.screens, terrain.shape)
    n_block = nodes.count if nodes is not None else 0
    rows, ell_min, ell_max = prepare_rows(terrain, with_inflow(nodes, inflow), numerics)
    spacing = node_spacing(nodes, rows, numerics.dimension)
    choice = choose_level(physics.model, material, pore_pressure, physics.two_phase, physics.screens, rows[:, H],
                          spacing, end_time=end_time, cfl=numerics.cfl, g=g, path_length=path_length)
    level = choice.level
    pwp = level.endswith("+pwp")
    two = level.startswith("2P")
    released = float(rows[:n_block, VOL].sum())  # the block; the inflow adds what enters
    if (pwp or two) and pore_pressure is None:
        raise InputError(f"model {level} needs pore_pressure=PorePressure(...) (columns, drag law, stiffness)")
    if (pwp or two) and material.porosity is None:
        raise InputError(f"model {level} needs Material(porosity=...) (fluid volume fraction, 0..1)")
    if physics.screen_drainage is not None and physics.screens is None:
        raise InputError("screen_drainage describes screens, and there is no screens mask: give screens=... too")
    if physics.screens is not None and not pwp:
        raise InputError("screens act through the pore pressure: give pore_pressure=PorePressure(...) and a "
                         "model with pore pressure (1P+pwp or 2P+pwp)")
    n0 = material.porosity
    loading, rho_sub = loading_density(material, pore_pressure, level)
    tp = two_phase_params(material, pore_pressure, physics.two_phase, g) if two else no_two_phase()
    if two:
        rows = np.concatenate([split_phases(rows[:n_block], n0), split_inflow(rows[n_block:], inflow, n0, 2 * n_block)])
    per_node = 2 if two else 1  # rows per release or inflow node
    first = per_node * n_block  # the first inflow row; the rows from it on wait for their entry times
    entry = np.zeros(rows.shape[0])
    if inflow is not None:
        entry[first:] = np.repeat(inflow.time, per_node)
    rows[:, POR] = n0 if n0 is not None else 0.0
    if two and inflow is not None:
        rows[first:, POR] = 1.0 - np.repeat(solid_fraction(inflow, n0), per_node)
    rows[:, SAT] = 1.0
    # Column-major: the node table is one contiguous array per field (structure of arrays), indexed as ever
    # ``rows[i, FIELD]``. A per-node pass then streams only the fields it uses, where whole 264-byte rows came
    # through the cache for a few of their columns (measured at 10⁵ nodes, 2 threads: the kicks 0.4x, the cell
    # list 0.35x, the drift 0.7x; a step 0.8x one-phase, 0.75x two-phase); and a GPU would read it coalesced.
    rows = np.asfortranarray(rows)
    if pwp:
        cols = pore_pressure_columns(rows, nodes, inflow, pore_pressure, material, rho_sub, g, first, per_node, two,
                                     screen_grid, screen_clogging(physics.screen_drainage, n_labels, screen_areas(
                                         screen_grid, n_labels, terrain.dx, terrain.dy, numerics.dimension)))
    else:
        cols = no_columns(screen_grid, n_labels, material.fluid_density)
    grids, gx0, gy0, gdx, gdy, pxf, pyf, gsx, gsy = terrain.kernel_args()
    cell = gdx if numerics.dimension == 1 else min(gdx, gdy)  # a flume's nodes move along x only
    ero, grids, erosion_bed = entrainment(physics.erosion, terrain, grids)
    table, rh = rheology_table(rows, nodes, inflow, material, physics.rheologies, n_block, first, two)
    # Refinement on the plan at the 1P level (docs/model.md §8.11): a flume's ℓ follows its node spacing along the
    # flow already; a pore-pressure column belongs to its node's height; the two node sets of 2P would split and
    # merge apart; periodic cases are uniform. Free rows for the daughters of splits (refine.split_rows) lie
    # between the live block and the waiting inflow rows.
    n_live = first
    refine = numerics.dimension == 2 and level == "1P" and not any(terrain.periodic)
    reserve = split_reserve(rows.shape[0], numerics) if refine else 0  # the release's and the inflow's rows
    rows, entry, first = reserve_rows(rows, entry, first, reserve)
    ell_ref = ell_min / numerics.min_smoothing_ratio  # the release's median ℓ (prepare_rows)
    split_ell, split_vol, split_h, merge_ell, merge_vol = refine_limits(rows[:n_live], ell_ref, numerics, refine)
    acc = new_accumulator(terrain.shape) if output.maps else np.zeros((1, 1, NLAYER))
    par = Params(float(g), float(numerics.cfl), float(numerics.cell_crossing), float(numerics.smoothing),
                 float(ell_min), float(ell_max), bool(numerics.normalise_heights), int(numerics.resort_interval),
                 float(numerics.max_dt), float(numerics.artificial_viscosity), bool(stopping.at_rest),
                 float(stopping.kinetic_energy_fraction), float(split_ell), float(split_vol), float(split_h),
                 float(numerics.split_ahead), float(numerics.split_offset), float(merge_ell), float(merge_vol))
    n_total = rows.shape[0]
    run = Run(terrain=terrain, material=material, physics=physics, numerics=numerics, output=output,
              stopping=stopping, end_time=end_time, choice=choice, table=table, rows=rows, n=n_live, first=first,
              released=released, n_labels=n_labels, ell_ref=ell_ref, dom=domain_of(terrain, numerics),
              bed=Bed(grids, float(gx0), float(gy0), float(gdx), float(gdy), bool(pxf), bool(pyf), float(gsx),
                      float(gsy), numerics.bed_surface == "bicubic", float(cell),
                      bed_reach(grids, terrain, numerics, cell, ell_max)),
              par=par, basal=Basal(rh, float(material.density), float(loading),
                                   *resistance_areas(physics.resistance, terrain.shape)),
              maps=Maps(bool(output.maps), acc, float(output.arrival_threshold)), cols=cols, tp=tp, ero=ero,
              feed=feed_rows(entry, first), counters=start_counters(rows), erosion_bed=erosion_bed)
    run.buffers = [np.zeros((3, 1024), dtype=np.int64), np.zeros(1024), new_wide(n_total), row_buffers(n_total)]
    run.lists = Lists(np.empty((n_total, 0), dtype=np.int32), np.empty(n_total, dtype=np.int32),
                      np.empty(n_total, dtype=np.int32))
    return run


def node_spacing(nodes: NodeSet | None, rows: np.ndarray, dimension: int) -> float:
    """The node spacing of a run (m) for its level choice's time-step scale (``levels.characteristic_times``): the
    node set's own (``NodeSet.spacing``, its lattice's), else — nodes placed by hand, an inflow alone — the median
    side of the plan area a row stands for, ``sqrt(m / hv)`` (``m / hv`` in a flume)."""
    if nodes is not None and nodes.spacing is not None:
        return float(nodes.spacing)
    area = rows[:, VOL] / rows[:, HV]
    return float(np.median(np.sqrt(area))) if dimension == 2 else float(np.median(area))


def start_counters(rows: np.ndarray) -> Counters:
    """A run's ``counters`` at the start (``records.Counters``; ``fields.TOTALS``, ``fields.COUNTS``): zeros, and
    the first free node ID."""
    counters = Counters(np.zeros(stepper.NTOTAL), np.zeros(stepper.NCOUNT, dtype=np.int64))
    counters.counts[stepper.C_NEXT_ID] = int(rows[:, ID].max()) + 1 if rows.shape[0] else 0
    return counters


def rheology_table(rows, nodes, inflow, material, rheologies, n_block, first, two):
    """The basal laws (``Rheology`` list and its kernel table ``rh``); sets each row's ``RH``."""
    table = [material.rheology] if rheologies is None else list(rheologies)
    if not table or not all(isinstance(r, Rheology) for r in table):
        raise InputError("rheologies must be a non-empty list of debrisflow.Rheology")
    rh = np.array([r.kernel_args() for r in table], dtype=np.float64)
    block_index = nodes.rheology_index if nodes is not None else None
    inflow_index = inflow.rheology_index if inflow is not None else None
    for label, index in (("node", block_index), ("inflow", inflow_index)):
        if index is not None and int(index.max()) >= len(table):
            raise InputError(f"{label} rheology_index goes up to {int(index.max())} but rheologies has "
                             f"{len(table)} entries; give one Rheology per index")
    if block_index is not None:
        rows[:n_block, RH] = block_index
        if two:
            rows[n_block:first, RH] = block_index
    if inflow_index is not None:
        rows[first:, RH] = np.repeat(inflow_index, 2 if two else 1)
    if block_index is None and inflow_index is None and rheologies is not None and len(table) > 1:
        raise InputError("rheologies has several entries but the nodes carry no rheology_index")
    return table, rh


def split_phases(rows: np.ndarray, porosity: float) -> np.ndarray:
    """Two-phase rows from mixture rows: a solid node and a fluid node at each mixture node's place, with the
    volumes ``(1-n) m`` and ``n m`` and the phase heights ``(1-n) hv`` and ``n hv`` (docs/model.md §1); the fluid
    rows follow the solid ones and take the ids ``N..2N-1``."""
    n = rows.shape[0]
    out = np.concatenate([rows, rows])
    out[:n, PHASE] = SOLID
    out[n:, PHASE] = FLUID
    out[:n, VOL] *= 1.0 - porosity
    out[n:, VOL] *= porosity
    out[:n, HV] *= 1.0 - porosity
    out[n:, HV] *= porosity
    out[n:, ID] += n
    return out


__all__ = ["Run", "build_run", "domain_of", "periods", "prepare_rows", "split_phases", "loading_density",
           "rheology_table", "start_counters", "node_spacing"]


def bed_reach(grids, terrain, numerics, cell: float, ell_max: float) -> np.ndarray:
    """The bed-turning limit's reach map of the bed ``grids`` (m, ``terrain.crossing_reach``; docs/model.md §8.5):
    how far a node in each cell may move in a step for the slope to turn by at most ``numerics.bed_turn``,
    computed out to the farthest the bed-crossing limit allows, ``cell_crossing max(cell, ℓ_max)``; infinite
    everywhere on the bilinear bed (``Numerics.bed_surface``), which has no such limit."""
    if numerics.bed_surface != "bicubic":
        return np.full(grids.shape[:2], np.inf)
    return crossing_reach(grids, terrain.x0, terrain.y0, terrain.dx, terrain.dy, terrain.periodic[0],
                          terrain.periodic[1], *terrain.background_slope, numerics.bed_turn,
                          numerics.cell_crossing * max(cell, ell_max))
