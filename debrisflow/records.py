"""The records the kernels pass each other: the run's state and settings, grouped by what they describe.

Each is a ``typing.NamedTuple`` of arrays and scalars, which numba compiles as a struct (under ``cache``,
``parallel`` and ``nogil`` alike), so a kernel takes a few records instead of dozens of loose values, and adding a
field means editing its record and the code that reads it — not every signature on the way down. Records are
immutable; a kernel that reallocates one of their arrays (a cell list outgrowing its buffers, a neighbour list
widened for a crowded node) returns a new record, which its caller keeps.

The node rows themselves stay one ``(n, NCOL)`` float64 array (``fields.NODE_COLUMNS``, docs/fields.md), laid
out column-major — one contiguous array per field, indexed ``nodes[i, FIELD]`` — by ``build.build_run``: the
records hold what travels beside them. :func:`simulate <debrisflow.simulation.simulate>` builds the run's records once
(validate → build state → chunk driver → result); ``stepper.advance`` and everything below it take them.
Kernels return records only to other kernels: what goes back to Python is plain tuples (boxing a record runs
its Python constructor, where a pending signal handler may raise — measured: a segfault on Ctrl-C).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Domain(NamedTuple):
    """The plan the nodes move on: periodic directions and their periods, and the dimension.

    periodic_x, periodic_y : whether x / y wrap. x0, y0 : the periodic box's origin (m; the terrain's lower
    extent). period_x, period_y : its size (m; read only along a periodic direction). dim : 1 (a flume along x)
    or 2."""

    periodic_x: bool
    periodic_y: bool
    x0: float
    y0: float
    period_x: float
    period_y: float
    dim: int


class Bed(NamedTuple):
    """The terrain's grids as the kernels sample them (``terrain.sample_point``).

    grids : ``(ny, nx, 7)`` elevation, slopes, curvatures and validity (``Terrain.surface_grids``). x0, y0 :
    the first grid point (m). dx, dy : the spacing (m). periodic_x, periodic_y : whether the grid wraps.
    slope_x, slope_y : the background gradient added to the surface's own (``Terrain.background_slope``, -).
    cubic : the bed as the bicubic surface, its curvature applied as the turn of the velocity over a drift
    (``Numerics.bed_surface`` "bicubic"), or the slopes and curvatures interpolated bilinearly ("bilinear"). cell : the DTM cell the bed-crossing limit of the time step counts in (m; ``stepper.stable_step``). reach :
    ``(ny, nx)`` the farthest a node in each cell may move in one step for the bed's slope to turn by at most
    ``Numerics.bed_turn`` (m; ``terrain.crossing_reach``)."""

    grids: np.ndarray
    x0: float
    y0: float
    dx: float
    dy: float
    periodic_x: bool
    periodic_y: bool
    slope_x: float
    slope_y: float
    cubic: bool
    cell: float
    reach: np.ndarray


class Params(NamedTuple):
    """The numerical settings of a run (``config.Numerics``, ``config.Stopping``), as the loop reads them.

    g : gravity (m/s²). cfl : the signal-speed Courant number. crossing : the fraction of a cell a node may
    cross per step. kappa : ℓ / node spacing. ell_min, ell_max : bounds of the smoothing length (m).
    normalise : heights by the normalised summation. resort_interval : steps between re-sorts of the rows.
    max_dt : the longest step (s). alpha : artificial viscosity. stop_at_rest : end the run when no node moves.
    ke_fraction : end it when the kinetic energy falls below this fraction of its peak (0: never). split_ell,
    split_vol, split_h, split_ahead, split_eps : a live front node (no neighbour more than ``split_ahead ℓ``
    ahead of it) wider than ``split_ell`` (m; 0: never), thinner than ``split_h`` (m), holding at least
    ``2 split_vol`` (m³) splits in two, its daughters
    ``± split_eps ℓ`` apart along its velocity (``refine.split_rows``). merge_ell, merge_vol : flowing nodes
    narrower than ``merge_ell`` (m; 0: never) merge in pairs of at most ``merge_vol`` (m³; ``refine.merge_rows``)."""

    g: float
    cfl: float
    crossing: float
    kappa: float
    ell_min: float
    ell_max: float
    normalise: bool
    resort_interval: int
    max_dt: float
    alpha: float
    stop_at_rest: bool
    ke_fraction: float
    split_ell: float
    split_vol: float
    split_h: float
    split_ahead: float
    split_eps: float
    merge_ell: float
    merge_vol: float


class Basal(NamedTuple):
    """What resists the flow at its base (docs/model.md §4, §4.5).

    rh : the rheology table, one row per basal law: the law's code, then its parameters (``rheology.LAWS``;
    ``rheology.ROW_WIDTH`` wide; a node's ``RH`` column picks its row; ``rheology.Rheology.kernel_args``).
    density : the mixture density (kg/m³). loading_density : the density that loads the base (kg/m³). The
    resistance areas (``resistance.resistance_areas``, ``onephase.resistance_drag``): resistance_on : whether the
    run has any. resistance_height : the height the obstacles reach, ``h_eff`` (m; inf: the whole column).
    resistance_coefficient : the drag coefficient per area ``c_res`` on the terrain grid (1/m; a (1, 1) grid of 0
    when off). They are fields of this record, not a record of their own: numba's parallel loops cannot take a
    record with an array nested in another."""

    rh: np.ndarray
    density: float
    loading_density: float
    resistance_on: bool
    resistance_height: float
    resistance_coefficient: np.ndarray


class TwoPhaseParams(NamedTuple):
    """The two-phase model's parameters (docs/model.md §3–§6; ``twophase.pack_params``), SI units.

    on : a two-phase run (2P, 2P+pwp); the rest is not read when off. rho_s, rho_w : solid and pore-fluid
    densities ρs, ρw (kg/m³). n_min : the tightest packing (-). sr : the residual saturation Sr of the unsaturated
    upper layer (-). drag : the drag law's code (``twophase.DARCY`` 0, ``twophase.ANDERSON_JACKSON`` 1). k : the
    hydraulic conductivity of Darcy drag (m/s). vt, m : the terminal velocity (m/s) and exponent (-) of
    Anderson–Jackson drag. kv : the skeleton's bulk (oedometer) modulus Kv (Pa). pgrad : the porosity-gradient
    terms in the pressure force. dndt : the porosity-rate term in the columns."""

    on: bool
    rho_s: float
    rho_w: float
    n_min: float
    sr: float
    drag: int
    k: float
    vt: float
    m: float
    kv: float
    pgrad: bool
    dndt: bool


class Maps(NamedTuple):
    """The running hazard maps (``maps.accumulate``).

    on : whether the run keeps them. acc : the ``(ny, nx, NLAYER)`` accumulator (``maps.new_accumulator``).
    arrival_threshold : the height (m) at and above which a grid point counts as reached (arrival time)."""

    on: bool
    acc: np.ndarray
    arrival_threshold: float


class Columns(NamedTuple):
    """The pore-pressure columns (docs/model.md §5, §6; ``porepressure``).

    on : whether the run carries them. dp : ``(rows, nz)`` excess pore pressure (Pa). col : ``(3, rows)`` per
    node cv (m²/s), k (m/s), ρ' (kg/m³). screens : the int64 screen-label grid on the terrain. rho_w : fluid
    density (kg/m³). scheme : the time scheme's code. basis, eig : the column operators
    (``porepressure.column_operators``). screen_volume : the volume drained per screen label (m³), updated.
    conductance : per screen label its conductance ``f k_s / d_s`` (1/s; ``inf`` an ideal, drained screen, 0 a
    closed one; docs/model.md §6), updated by the clogging law. clogging : ``(2, labels)``, per label the clean
    conductance (1/s) and the clogging volume ``A L_c`` (m³, ``inf`` a screen that does not clog;
    ``columns.clog_screens``, docs/model.md §6.1)."""

    on: bool
    dp: np.ndarray
    col: np.ndarray
    screens: np.ndarray
    rho_w: float
    scheme: int
    basis: np.ndarray
    eig: np.ndarray
    screen_volume: np.ndarray
    conductance: np.ndarray
    clogging: np.ndarray


class Entrainment(NamedTuple):
    """The erodible bed (docs/model.md §7; ``erosion.erode``).

    on : whether the bed erodes. erodible : the erodible depth (m, terrain grid). eroded : the depth eroded so
    far (m, terrain grid), updated. rate : Hungr's entrainment rate Es (1/m)."""

    on: bool
    erodible: np.ndarray
    eroded: np.ndarray
    rate: float


class Feed(NamedTuple):
    """The inflow rows (docs/model.md §4.6; ``inflow.enter_rows``).

    entry : the entry time per row (s). first : the first inflow row (the rows from it on wait for their
    times)."""

    entry: np.ndarray
    first: int


class Counters(NamedTuple):
    """What a run counts and sums as it goes (``stepper.advance`` updates them, Python reads them between chunks).

    totals : float64 volumes and energies, indexed by ``fields.TOTALS`` (``C_VOLUME_LEFT``, ``C_KE``, ...). counts :
    int64 node counts, indexed by ``fields.COUNTS`` (``C_MOVING``, ``C_INFLOW_NODES``, ``C_NEXT_ID``, ...)."""

    totals: np.ndarray
    counts: np.ndarray


class Clock(NamedTuple):
    """Where a chunk of the loop starts and when it ends, and the loop's state carried from the chunk before, so
    that a chunk boundary does not change the sequence of steps (``stepper.advance``).

    t : the time it starts at (s). t_stop : the time it ends at, at the latest (s). step : the steps the run
    took so far. max_steps : the most this chunk may take. dt : the next step (s), as the last evaluation gave
    it; negative at the start of a run (the chunk evaluates the forces first). fresh : the neighbour list names
    the current rows (no resort since the last evaluation). pending : a two-phase resort waits for the next half
    kick. listed : the rows the neighbour list names."""

    t: float
    t_stop: float
    step: int
    max_steps: int
    dt: float
    fresh: bool
    pending: bool
    listed: int


class CellList(NamedTuple):
    """A cell list of the live nodes (``neighbours``; built by ``stepper.build_cell_list``).

    count : the live nodes placed. ox, oy : the grid's origin (m). wx, wy : the cells' widths (m). ncx, ncy :
    their counts. k : the cells a node looks around its own. cells : ``(3, ≥ ncx ncy + 1)`` int64 rows start,
    cursor, active flags. reach : per cell the largest ``G ℓ`` in it (m). cell_of : per node its cell (-1 for a
    removed one). order : the live nodes in cell order (``order[:count]``). wide : the wide nodes' work arrays
    (``neighbours.new_wide``). walk : the neighbour walk's copies of the candidates' fields in cell order, ``(x,
    y, ℓ, phase, wide flag)`` (``neighbours.cell_ordered``). mapped : the map pass's copy of its fields in cell
    order, ``(8, rows)`` (``maps.map_fields``). cells, reach and wide's coarse starts are reallocated when the
    flow outgrows them; cell_of, order, walk and mapped hold a row per node row, made once per run."""

    count: int
    ox: float
    oy: float
    wx: float
    wy: float
    ncx: int
    ncy: int
    k: int
    cells: np.ndarray
    reach: np.ndarray
    cell_of: np.ndarray
    order: np.ndarray
    wide: tuple
    walk: tuple
    mapped: np.ndarray


class Lists(NamedTuple):
    """The neighbour list of an evaluation (``neighbours.neighbour_list``).

    nbr : int32 rows, one per node: its own phase's neighbours from the front, the other phase's from the back.
    nown, noth : their counts per node (int32)."""

    nbr: np.ndarray
    nown: np.ndarray
    noth: np.ndarray


class Scratch(NamedTuple):
    """Per-node work arrays of a force evaluation (``stepper.evaluate``) and of the two-phase kick.

    hv_new : the summed vertical heights (m). approach : the approach speeds (m/s). nu : the number densities
    (1/m²). other : the other set's fields, ``(rows, 4)`` (two-phase; ``sph.sum_other_phase``). bend : the
    curvature terms of the two-phase kick, ``(rows, 2)``. pf : the neighbours' fields the pair passes read,
    ``(rows, sph.NPF)`` (``sph.gather_fields``)."""

    hv_new: np.ndarray
    approach: np.ndarray
    nu: np.ndarray
    other: np.ndarray
    bend: np.ndarray
    pf: np.ndarray


class ColumnWork(NamedTuple):
    """Work arrays of the pore-pressure step (``columns.pore_pressure_step``).

    work : the columns' scratch ``(rows, 2, nz)``. scratch : per-node rows ``(8, rows)``: h, dh/dt, hsat,
    dn/dt term, Δpb, Δp̄, flux, the conductance of the screen under the node (1/s). labels : the screen label under each node (int64). drained : whether it drains.
    h_old, por_old : the heights (m) and porosities at the step's start."""

    work: np.ndarray
    scratch: np.ndarray
    labels: np.ndarray
    drained: np.ndarray
    h_old: np.ndarray
    por_old: np.ndarray


def row_buffers(rows: int) -> tuple:
    """A cell list's per-row buffers for ``rows`` node rows: ``(cell_of, order, walk, mapped)`` (Python side)."""
    walk = (np.empty(rows), np.empty(rows), np.empty(rows), np.empty(rows), np.empty(rows, dtype=np.int64))
    return np.empty(rows, dtype=np.int64), np.empty(rows, dtype=np.int64), walk, np.empty((8, rows))


def empty_cell_list(cells: np.ndarray, reach: np.ndarray, wide: tuple, rows: tuple) -> CellList:
    """A cell list with no node placed yet, on the given buffers (Python side; ``rows`` from
    :func:`row_buffers`)."""
    cell_of, order, walk, mapped = rows
    return CellList(0, 0.0, 0.0, 1.0, 1.0, 1, 1, 1, cells, reach, cell_of, order, wide, walk, mapped)


__all__ = ["Domain", "Bed", "Params", "Basal", "TwoPhaseParams", "Maps", "Columns", "Entrainment",
           "Feed", "Counters", "Clock", "CellList",
           "Lists", "Scratch", "ColumnWork", "row_buffers", "empty_cell_list"]
