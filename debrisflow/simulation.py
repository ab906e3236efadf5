"""The Python API of a run: :func:`simulate` takes typed inputs and returns a :class:`SimulationResult`.

The compiled loop (``stepper.advance``) runs many steps per call; Python only regains control between chunks to
keep snapshots, print progress and check the state, so there is no Python work per step.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from . import stepper
from ._jit import threads_for
from .config import Material, Numerics, Output, Physics, Stopping, TwoPhase, config_hash, to_dict
from .errors import InputError, SolverError, check_finite_positive
from .fields import NODE_KEYS, SNAPSHOT_FIELDS
from .maps import EROSION_DEPTH, NLAYER, new_accumulator, to_dataset
from .neighbours import new_wide
from .nodes import NodeSet
from .records import (Basal, Bed, Clock, Columns, Domain, Entrainment, Feed, Lists, Maps, Params, empty_cell_list,
                      row_buffers)
from .rheology import Rheology
from .sph import (ALIVE, DPB, DPM, ELL, FLUID, H, HV, ID, NCOL, PHASE, POR, RH, SAT, SOLID, SPEED, VOL, VX, VY, X,
                  X0, Y, Y0, Z, ZX, ZXX, ZXY, ZY, ZYY)
from .terrain import Terrain

CHUNK_STEPS = 200


@dataclass
class SimulationResult:
    """What a run returns.

    maps : ``xarray.Dataset`` of the hazard maps on the terrain grid (``None`` if maps were off).
    snapshots : ``xarray.Dataset`` of node states at the requested times (dims ``time``, ``node``; NaN for nodes
        that had left); its variables, units and meanings are the columns of ``debrisflow.fields.SNAPSHOT_FIELDS``
        (docs/fields.md). :meth:`rasterise_snapshot` interpolates one onto plan points.
    final : the node rows at the end (the kernels' row layout, live nodes only); :meth:`final_nodes` gives them
        by name.
    time, steps, status : end time (s), steps taken, why the run ended.
    volume : released, on the terrain at the end, and left the terrain (m³).
    wall_time : seconds, the whole call; stepping_time : seconds inside the compiled time-step loop.
    attrs : the configuration and its hash.
    """

    maps: object
    snapshots: object
    final: np.ndarray
    time: float
    steps: int
    status: str
    volume: dict
    wall_time: float
    stepping_time: float = 0.0
    attrs: dict = field(default_factory=dict)
    terrain: Terrain | None = None
    dimension: int = 2

    @property
    def node_count(self) -> int:
        return int(self.final.shape[0])

    def field_at(self, x, y) -> dict[str, np.ndarray]:
        """Bed-normal height (m) and speed (m/s) of the final state at plan points, by SPH interpolation."""
        return interpolate(self.final, x, y, self.terrain, self.dimension)

    def final_nodes(self) -> dict[str, np.ndarray]:
        """The live nodes at the end by name, as the observer sees them (:func:`node_state_dict`): 1-D copies keyed
        as ``debrisflow.fields.NODE_KEYS`` declares them, with their units and meanings (docs/fields.md)."""
        return node_state_dict(self.final)

    def rasterise_snapshot(self, k: int, x, y) -> dict[str, np.ndarray]:
        """The ``k``-th snapshot interpolated at plan points ``x``, ``y`` (m; arrays of one shape, e.g. a meshgrid
        of the terrain's ``x`` and ``y``) by the same SPH interpolation as :meth:`field_at`: ``hv`` and ``height``
        (vertical and bed-normal thickness, m) and ``speed`` (volume-weighted, m/s; 0 where no node reaches),
        each shaped as ``x``."""
        snaps = self.snapshots
        if snaps is None or not 0 <= k < snaps.sizes["time"]:
            count = 0 if snaps is None else snaps.sizes["time"]
            raise InputError(f"snapshot {k} does not exist: the run kept {count} (Output.snapshot_times)")
        live = np.isfinite(snaps["x"].values[k])
        rows = np.zeros((int(live.sum()), NCOL))
        for name in ("x", "y", "volume", "smoothing_length", "speed"):
            rows[:, SNAPSHOT_FIELDS[name].index] = snaps[name].values[k][live]
        rows[:, ALIVE] = 1.0
        shape = np.shape(x)
        out = interpolate(rows, x, y, self.terrain, self.dimension)
        return {name: a.reshape(shape) for name, a in out.items()}


def interpolate(rows: np.ndarray, x, y, terrain: Terrain, dim: int = 2) -> dict[str, np.ndarray]:
    """SPH interpolation of node rows at plan points: vertical thickness ``hv`` (m), bed-normal ``h`` (m) and
    volume-weighted speed (m/s)."""
    x = np.ascontiguousarray(x, dtype=np.float64).ravel()
    y = np.ascontiguousarray(y, dtype=np.float64).ravel()
    out = np.empty((x.size, 2))
    px, py = _periods(terrain)
    stepper.interpolate_points(rows, rows.shape[0], x, y, terrain.periodic[0], terrain.periodic[1], px, py, dim,
                               out)
    s = terrain.sample(x, y)
    cos = 1.0 / np.sqrt(1.0 + s["dzdx"] ** 2 + s["dzdy"] ** 2)
    return {"hv": out[:, 0], "height": out[:, 0] * cos, "speed": out[:, 1]}


def _periods(terrain: Terrain) -> tuple[float, float]:
    ny, nx = terrain.shape
    return nx * terrain.dx, ny * terrain.dy


def domain_of(terrain: Terrain, numerics: Numerics) -> Domain:
    """The plan the kernels move nodes on (``records.Domain``): the terrain's periodic directions, its lower
    extent and size, and the run's dimension."""
    px, py = _periods(terrain)
    ext = terrain.extent
    return Domain(bool(terrain.periodic[0]), bool(terrain.periodic[1]), float(ext[0]), float(ext[2]), float(px),
                  float(py), int(numerics.dimension))


def prepare_rows(terrain: Terrain, nodes: NodeSet, numerics: Numerics) -> tuple[np.ndarray, float, float]:
    """Node rows for the kernels, and the smoothing-length bounds ``(ell_min, ell_max)``.

    Heights start as the release prescribes (vertical thickness ``h / cos θ``); smoothing lengths from
    ``ℓ = κ sqrt(m / hv)``.
    """
    n = nodes.count
    rows = np.zeros((n, NCOL))
    s = terrain.sample(nodes.x, nodes.y)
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
    spacing = rows[:, VOL] / rows[:, HV]
    ell = numerics.smoothing * (np.sqrt(spacing) if numerics.dimension == 2 else spacing)
    ell_ref = float(np.median(ell))
    ell_max = numerics.smoothing_growth * ell_ref
    ell_min = numerics.min_smoothing_ratio * ell_ref
    px, py = _periods(terrain)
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


def fit_volumes(terrain: Terrain, nodes: NodeSet, numerics: Numerics | None = None, *,
                iterations: int = 8) -> NodeSet:
    """Adjust node volumes so that the SPH heights by summation reproduce the prescribed heights.

    Seeding puts ``m = h/cos θ · spacing²`` on a lattice, but the kernel sum smooths that field (edges fall,
    curvature flattens), so a release would start out of balance. Iterating ``m ← m h_prescribed / h_summed``
    (a few passes) removes that start-up error; it is what makes a lake at rest start at rest.
    """
    numerics = numerics or Numerics()
    rows, _, _ = prepare_rows(terrain, nodes, numerics)
    target = rows[:, HV].copy()
    vol = rows[:, VOL].copy()
    px, py = _periods(terrain)
    for _ in range(iterations):
        hv = _summed(rows, terrain, numerics, px, py)
        vol = vol * target / np.maximum(hv, 1e-12)
        rows[:, VOL] = vol
        rows[:, HV] = target
    return NodeSet(x=nodes.x, y=nodes.y, volume=vol, height=nodes.height, vx=nodes.vx, vy=nodes.vy)


def _summed(rows, terrain, numerics, px, py):
    from .sph import HEIGHT_FIELDS, NPF, gather_fields
    from .sph import sum_heights as _sum

    n = rows.shape[0]
    dom = domain_of(terrain, numerics)
    cl = empty_cell_list(np.zeros((3, 1024), dtype=np.int64), np.zeros(1024), new_wide(n), row_buffers(n))
    lists = Lists(np.empty((n, 0), dtype=np.int32), np.zeros(n, dtype=np.int32), np.empty(n, dtype=np.int32))
    *_, nbr, nown, _ = stepper.neighbour_rows(rows, n, dom, cl, lists)
    out = np.empty(n)
    pf = np.empty((n, NPF))
    gather_fields(rows, n, HEIGHT_FIELDS, pf)
    args = (rows, pf, n, nbr, nown, dom)
    if numerics.normalise_heights:
        density = np.empty(n)
        _sum(*args, 1, out, density)
        _sum(*args, 2, density, out)
    else:
        _sum(*args, 0, out, out)
    return out


def simulate(terrain: Terrain, nodes: NodeSet | None, material: Material, *, end_time: float,
             physics: Physics | None = None, numerics: Numerics | None = None, output: Output | None = None,
             stopping: Stopping | None = None) -> SimulationResult:
    """Run the flow (docs/model.md §2–§6) from ``nodes`` on ``terrain`` until ``end_time`` (s) or a stopping
    criterion (:class:`Stopping`: at rest, the kinetic energy decayed, ``max_steps``, status "step limit").

    ``physics`` (a :class:`Physics`) says what is modelled besides the material; ``physics.model`` picks the level
    (docs/model.md §2): ``"1P"``, ``"1P+pwp"``, ``"2P"``, ``"2P+pwp"``, ``"auto"`` (the cheapest level that gives
    the full model's answer, :mod:`~debrisflow.levels`; ``physics.path_length`` (m), if known, sets the
    propagation time) or ``None`` (``1P+pwp`` when ``physics.pore_pressure`` is given, else ``1P``).
    ``result.attrs["model"]`` is the level run, ``result.attrs["model_choice"]`` the numbers behind it.

    - ``1P``: the mixture, basal friction from ``material.loading_density``.
    - ``1P+pwp``: every node carries a column of excess pore pressure (docs/model.md §5, ``pore_pressure``) whose basal
      value enters the friction, ``σ'b = ρ' g h - Δpb`` with ``ρ' = ρ - ρw`` (the material must give
      ``porosity``). Over screens the columns drain; the mixture keeps its volume and the fluid the columns let
      out is reported as ``volume["drained"]``.
    - ``2P``, ``2P+pwp``: solid and fluid node sets (docs/model.md §3; ``two_phase`` a :class:`TwoPhase`, the drag law
      and stiffness from ``pore_pressure``; ρs from the mixture density and porosity). Over screens fluid leaves
      the flow (dewatering, docs/model.md §6) and ``volume["drained"]`` is what left.

    The features of :class:`Physics`: ``screens`` (a mask on the terrain grid, boolean or integer labels; 0 none,
    k > 0 screen k) — ``volume["drained_by_screen"]`` books the drained volume per label. ``rheologies`` (a list
    of :class:`Rheology`) gives release areas their own basal laws: node ``i`` uses
    ``rheologies[nodes.rheology_index[i]]`` (default: every node ``material.rheology``); the material's density
    and porosity are shared. ``erosion`` (an :class:`~debrisflow.erosion.Erosion`) entrains bed material by
    Hungr's law (docs/model.md §7): ``volume["entrained"]`` and the ``erosion_depth`` map; the bed the flow sees
    is lowered as it erodes. ``resistance`` (a :class:`~debrisflow.resistance.Resistance`) adds the obstacle drag
    of resistance areas (docs/model.md §4.5), ``τ_res = ½ ρ c_res |v| v min(h, h_eff)``, to the implicit basal
    update; ``attrs["resistance"]`` records it. Outside its areas a run is bit-identical to one without.
    ``inflow`` (an :class:`~debrisflow.inflow.Inflow`, several combined by ``Inflow.combine``) feeds nodes in
    across entry lines while the run goes on (docs/model.md §4.6); ``nodes`` may then be ``None`` (no block
    release). ``volume["released"]`` is the block's volume plus what entered, ``volume["inflow"]`` what entered,
    ``volume["inflow_planned"]`` what the hydrographs carry (``∫ Q dt``), ``volume["inflow_waiting"]`` what had not
    entered when the run ended. The run does not end at rest while inflow waits.

    ``output`` (an :class:`Output`) says what is kept: maps, snapshots, and ``output.observer(t, state)``, called
    at ``t = 0``, every ``output.observe_interval`` s of simulated time and at the end with the live nodes
    (:func:`node_state_dict`) — copies, between compiled chunks, never inside the time-step loop.

    Raises :class:`InputError` for invalid inputs before anything runs, :class:`SolverError` if the state turns
    non-finite (with the simulated time and the node position).
    """
    t_wall = time.perf_counter()
    physics = physics if physics is not None else Physics()
    output = output if output is not None else Output()
    stopping = stopping if stopping is not None else Stopping()
    end_time, observe_interval, path_length = _check_inputs(terrain, nodes, material, physics, numerics, output,
                                                            stopping, end_time)
    run = _build(terrain, nodes, material, end_time, physics, numerics or Numerics(), output, stopping,
                 path_length)
    loop = _drive(run, stopping.max_steps, output.observer, observe_interval, t_wall)
    return _result(run, loop, t_wall)


def _check_inputs(terrain, nodes, material, physics, numerics, output, stopping, end_time):
    """The argument types and the run's times (validate); returns ``(end_time, observe_interval, path_length)``."""
    from .inflow import Inflow
    from .porepressure import PorePressure

    if not isinstance(terrain, Terrain):
        raise InputError(f"terrain must be a debrisflow.Terrain, got {type(terrain).__name__}")
    for name, value, kind in (("physics", physics, Physics), ("numerics", numerics, Numerics),
                              ("output", output, Output), ("stopping", stopping, Stopping)):
        if value is not None and not isinstance(value, kind):
            raise InputError(f"{name} must be a debrisflow.{kind.__name__}, got {type(value).__name__}")
    inflow = physics.inflow
    if inflow is not None and not isinstance(inflow, Inflow):
        raise InputError(f"inflow must be a debrisflow.inflow.Inflow, got {type(inflow).__name__}")
    if not isinstance(nodes, NodeSet) and not (nodes is None and inflow is not None):
        raise InputError(f"nodes must be a debrisflow.NodeSet (or None with an inflow), got {type(nodes).__name__}")
    if not isinstance(material, Material):
        raise InputError(f"material must be a debrisflow.Material, got {type(material).__name__}")
    pore_pressure, two_phase = physics.pore_pressure, physics.two_phase
    if pore_pressure is not None and not isinstance(pore_pressure, PorePressure):
        raise InputError(f"pore_pressure must be a debrisflow.PorePressure, got {type(pore_pressure).__name__}")
    if two_phase is not None and not isinstance(two_phase, TwoPhase):
        raise InputError(f"two_phase must be a debrisflow.TwoPhase, got {type(two_phase).__name__}")
    end_time = check_finite_positive("end_time (s)", end_time)
    observer, observe_interval = output.observer, output.observe_interval
    if observer is not None:
        if not callable(observer):
            raise InputError("observer must be callable as observer(t, state)")
        observe_interval = check_finite_positive("observe_interval (s)", observe_interval or end_time)
    path_length = physics.path_length
    if path_length is not None:
        path_length = check_finite_positive("path_length (m)", path_length)
    return end_time, observe_interval, path_length


@dataclass
class _Run:
    """A run's state as :func:`simulate` builds it (build state) and its chunk driver advances it: the node rows
    (the live block ``rows[:n]``, then the inflow rows waiting), the records the kernels take
    (``debrisflow.records``), the cell list's buffers, and what the result needs of the inputs."""

    terrain: Terrain
    material: Material
    numerics: Numerics
    output: Output
    stopping: Stopping
    pore_pressure: object
    two_phase: object
    resistance: object
    inflow: object
    end_time: float
    choice: object
    table: list
    rows: np.ndarray
    n: int
    first: int
    released: float
    n_labels: int
    dom: Domain
    bed: Bed
    par: Params
    basal: Basal
    maps: Maps
    cols: Columns
    tp: np.ndarray
    ero: Entrainment
    feed: Feed
    counters: np.ndarray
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


def _build(terrain, nodes, material, end_time, physics, numerics, output, stopping, path_length) -> _Run:
    """The node rows, the model level, the pore-pressure columns, the two-phase parameters, the erodible bed,
    the basal laws and the records of a run (build state); raises :class:`InputError` for what does not fit."""
    from .levels import choose_level

    model, pore_pressure, two_phase, screens = physics.model, physics.pore_pressure, physics.two_phase, physics.screens
    erosion, rheologies, resistance, inflow = physics.erosion, physics.rheologies, physics.resistance, physics.inflow

    g = numerics.gravity
    screen_grid, n_labels = screen_labels(screens, terrain.shape)
    n_block = nodes.count if nodes is not None else 0
    rows, ell_min, ell_max = prepare_rows(terrain, _with_inflow(nodes, inflow), numerics)
    spacing = float(np.median(np.sqrt(rows[:, VOL] / rows[:, HV]))) if numerics.dimension == 2 else \
        float(np.median(rows[:, VOL] / rows[:, HV]))
    choice = choose_level(model, material, pore_pressure, two_phase, screens, rows[:, H], spacing,
                          end_time=end_time, cfl=numerics.cfl, g=g, path_length=path_length)
    level = choice.level
    pwp = level.endswith("+pwp")
    two = level.startswith("2P")
    released = float(rows[:n_block, VOL].sum())  # the block; the inflow adds what enters
    rho_w = material.fluid_density
    loading_density = material.loading_density
    if (pwp or two) and pore_pressure is None:
        raise InputError(f"model {level} needs pore_pressure=PorePressure(...) (columns, drag law, stiffness)")
    if (pwp or two) and material.porosity is None:
        raise InputError(f"model {level} needs Material(porosity=...) (fluid volume fraction, 0..1)")
    if screens is not None and not pwp:
        raise InputError("screens act through the pore pressure: give pore_pressure=PorePressure(...) and a "
                         "model with pore pressure (1P+pwp or 2P+pwp)")
    n0 = material.porosity
    rho_sub = None
    if pwp or two:
        if material.density <= rho_w:
            raise InputError(f"density {material.density} kg/m3 must exceed fluid_density {rho_w} kg/m3 for a "
                             "saturated mixture carrying pore pressure")
        rho_sub = material.density - rho_w  # (1-n)(ρs - ρw) for a saturated mixture of density ρ
        loading_density = rho_sub
    elif (pore_pressure is not None and n0 is not None and material.basal_density is None
          and material.density > rho_w):
        loading_density = material.density - rho_w  # a saturated mixture, drained (docs/model.md §4)
    tp_params = _two_phase_params(material, pore_pressure, two_phase, g) if two else _no_two_phase()
    if two:
        rows = np.concatenate([split_phases(rows[:n_block], n0),
                               _split_inflow(rows[n_block:], inflow, n0, 2 * n_block)])
    per_node = 2 if two else 1  # rows per release or inflow node
    first = per_node * n_block  # the first inflow row; the rows from it on wait for their entry times
    entry = np.zeros(rows.shape[0])
    if inflow is not None:
        entry[first:] = np.repeat(inflow.time, per_node)
    rows[:, POR] = n0 if n0 is not None else 0.0
    if two and inflow is not None:
        rows[first:, POR] = 1.0 - np.repeat(_solid_fraction(inflow, n0), per_node)
    rows[:, SAT] = 1.0
    # Column-major: the node table is one contiguous array per field (structure of arrays), indexed as ever
    # ``rows[i, FIELD]``. A per-node pass then streams only the fields it uses, where whole 264-byte rows came
    # through the cache for a few of their columns (measured at 10⁵ nodes, 2 threads: the kicks 0.4x, the cell
    # list 0.35x, the drift 0.7x; a step 0.8x one-phase, 0.75x two-phase); and a GPU would read it coalesced.
    rows = np.asfortranarray(rows)
    n_total = rows.shape[0]
    dp, col, basis, eig, scheme = _columns(rows, nodes, inflow, pore_pressure, material, rho_sub, g, first,
                                           per_node, two) if pwp else _no_columns()
    grids, gx0, gy0, gdx, gdy, pxf, pyf = terrain.kernel_args()
    cell = gdx if numerics.dimension == 1 else min(gdx, gdy)  # a flume's nodes move along x only
    erosion_bed = None
    if erosion is not None:
        from .erosion import Erosion

        if not isinstance(erosion, Erosion):
            raise InputError(f"erosion must be a debrisflow.Erosion, got {type(erosion).__name__}")
        if erosion.depth.shape != terrain.shape:
            raise InputError(f"erosion depth grid shape {erosion.depth.shape} differs from the terrain's "
                             f"{terrain.shape}")
        grids = grids.copy()  # the bed lowers in this run only; the Terrain keeps its own
        erosion_bed = (grids[..., 0].copy(), grids[..., 6].copy())
        ero = Entrainment(True, erosion.depth, np.zeros(terrain.shape), float(erosion.rate))
    else:
        ero = Entrainment(False, np.zeros((1, 1)), np.zeros((1, 1)), 0.0)
    table, rh = _rheology_table(rows, nodes, inflow, material, rheologies, n_block, first, per_node, two)
    # Refinement on the plan at the 1P level (docs/model.md §8.11): a flume's ℓ follows its node spacing along the
    # flow already; a pore-pressure column belongs to its node's height; the two node sets of 2P would split and
    # merge apart; periodic cases are uniform. Free rows for the daughters of splits (refine.split_rows) lie
    # between the live block and the waiting inflow rows.
    n_live = first
    refine = numerics.dimension == 2 and level == "1P" and not any(terrain.periodic)
    reserve = split_reserve(rows.shape[0], numerics) if refine else 0  # the release's and the inflow's rows
    if reserve:
        spare = np.zeros((reserve, rows.shape[1]))
        spare[:, ID] = -1.0  # a daughter takes the next free ID (counters C_NEXT_ID)
        rows = np.asfortranarray(np.concatenate([rows[:first], spare, rows[first:]]))
        entry = np.concatenate([entry[:first], np.zeros(reserve), entry[first:]])
        first += reserve
        n_total = rows.shape[0]
    split_ell, split_vol, split_h, merge_ell, merge_vol = refine_limits(rows[:n_live], ell_min, numerics, refine)
    acc = new_accumulator(terrain.shape) if output.maps else np.zeros((1, 1, NLAYER))
    par = Params(float(g), float(numerics.cfl), float(numerics.cell_crossing), float(numerics.smoothing),
                 float(ell_min), float(ell_max), bool(numerics.normalise_heights), int(numerics.resort_interval),
                 float(numerics.max_dt), float(numerics.artificial_viscosity), bool(stopping.at_rest),
                 float(stopping.kinetic_energy_fraction), float(split_ell), float(split_vol), float(split_h),
                 float(numerics.split_ahead), float(numerics.split_offset), float(merge_ell), float(merge_vol))
    run = _Run(terrain=terrain, material=material, numerics=numerics, output=output, stopping=stopping,
               pore_pressure=pore_pressure, two_phase=two_phase, resistance=resistance, inflow=inflow,
               end_time=end_time, choice=choice, table=table, rows=rows, n=n_live, first=first, released=released,
               n_labels=n_labels, dom=domain_of(terrain, numerics),
               bed=Bed(grids, float(gx0), float(gy0), float(gdx), float(gdy), bool(pxf), bool(pyf), float(cell)),
               par=par, basal=Basal(rh, float(material.density), float(loading_density),
                                    _resistance_args(resistance, terrain.shape)),
               maps=Maps(bool(output.maps), acc, float(output.arrival_threshold)),
               cols=Columns(bool(pwp), dp, col, screen_grid, float(rho_w), int(scheme), basis, eig,
                            np.zeros(n_labels)),
               tp=tp_params, ero=ero, feed=Feed(entry, int(first)), counters=_counters(rows),
               erosion_bed=erosion_bed)
    run.buffers = [np.zeros((3, 1024), dtype=np.int64), np.zeros(1024), new_wide(n_total), row_buffers(n_total)]
    run.lists = Lists(np.empty((n_total, 0), dtype=np.int32), np.empty(n_total, dtype=np.int32),
                      np.empty(n_total, dtype=np.int32))
    return run


def _counters(rows: np.ndarray) -> np.ndarray:
    """A run's ``counters`` at the start (``fields.COUNTERS``): zeros, and the first free node ID."""
    counters = np.zeros(stepper.NCOUNTER)
    counters[stepper.C_NEXT_ID] = float(rows[:, ID].max() + 1.0) if rows.shape[0] else 0.0
    return counters


def split_reserve(rows: int, numerics: Numerics) -> int:
    """How many free rows a run keeps for the nodes that split at thin fronts (``refine.split_rows``):
    ``Numerics.split_reserve`` times its rows (release and inflow), none when nothing splits."""
    if numerics.split_ratio <= 0.0 or numerics.split_generations == 0:
        return 0
    return int(math.ceil(numerics.split_reserve * rows))


def refine_limits(rows: np.ndarray, ell_min: float, numerics: Numerics, refine: bool = True
                  ) -> tuple[float, float, float, float, float]:
    """The limits of node splitting and merging (``refine``, docs/model.md §8.11) from the release's rows, 0 for
    what does not happen (nothing without ``refine`` or rows): the smoothing length above which a node splits (m;
    ``split_ratio`` times the release's median ℓ), the least volume a daughter may have (m³; the median volume
    halved ``split_generations`` times), the height below which a node splits (m; ``split_height`` times the
    median), the smoothing length below which a node may merge (m; ``merge_ratio`` times the median ℓ) and the
    largest volume a merged node may have (m³; ``merge_volume`` times the median volume)."""
    split = merge = (0.0, 0.0)
    split_h = 0.0
    if not refine or rows.shape[0] == 0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    ell_ref = ell_min / numerics.min_smoothing_ratio  # the release's median ℓ (prepare_rows)
    vol = float(np.median(rows[:, VOL]))
    if numerics.split_ratio > 0.0 and numerics.split_generations > 0:
        split = (numerics.split_ratio * ell_ref, vol * 0.5 ** numerics.split_generations)
        split_h = numerics.split_height * float(np.median(rows[:, H]))
    if numerics.merge_ratio > 0.0:
        merge = (numerics.merge_ratio * ell_ref, numerics.merge_volume * vol)
    return split[0], split[1], split_h, merge[0], merge[1]


def _no_two_phase() -> np.ndarray:
    from .twophase import NTP

    return np.zeros(NTP)


def _two_phase_params(material, pore_pressure, two_phase, g) -> np.ndarray:
    """The two-phase parameter vector (``twophase.pack_params``) of the material and the drag law."""
    from .twophase import pack_params

    n0 = material.porosity
    rho_s = material.solid_density
    rho_w = material.fluid_density
    if pore_pressure.drag_law is None:
        raise InputError("the two-phase model needs a drag law: PorePressure(hydraulic_conductivity=...) or "
                         "PorePressure(terminal_velocity=..., exponent=...)")
    tpc = two_phase or TwoPhase()
    if tpc.min_porosity >= n0:
        raise InputError(f"TwoPhase.min_porosity {tpc.min_porosity} must be below the porosity {n0}")
    cd0 = float(pore_pressure.drag_coefficient(n0, rho_s, rho_w, g))
    kv = pore_pressure.modulus
    if kv is None or pore_pressure.consolidation_coefficient is not None:
        # cv given: the modulus that gives it with this drag law (cv = Kv n² / Cd)
        kv = float(pore_pressure.cv(n0, rho_s, rho_w, g)) * cd0 / (n0 * n0)
    return pack_params(two_phase=True, solid_density=rho_s, fluid_density=rho_w,
                       min_porosity=tpc.min_porosity, residual_saturation=tpc.residual_saturation,
                       drag_law=pore_pressure.drag_law, hydraulic_conductivity=pore_pressure.hydraulic_conductivity,
                       terminal_velocity=pore_pressure.terminal_velocity, exponent=pore_pressure.exponent,
                       bulk_modulus=kv, porosity_gradient=tpc.porosity_gradient, porosity_rate=tpc.porosity_rate)


def _no_columns():
    from .porepressure import column_operators

    basis, eig = column_operators(3)
    return np.zeros((1, 3)), np.zeros((3, 1)), basis, eig, 0


def _columns(rows, nodes, inflow, pore_pressure, material, rho_sub, g, first, per_node, two):
    """The pore-pressure columns of the rows (docs/model.md §5) at their initial ratios, and their coefficients:
    ``(dp, col, basis, eig, scheme)``; sets the rows' ``DPB``, ``DPM``."""
    from .porepressure import column_operators, initial_columns

    n0 = material.porosity
    rho_s = material.solid_density
    rho_w = material.fluid_density
    n_total = rows.shape[0]
    n_block = nodes.count if nodes is not None else 0
    nz = pore_pressure.points
    dp = np.zeros((n_total, nz))
    ru_rows = np.zeros(n_total)
    if n_block:
        ru_rows[:n_block] = (nodes.initial_ratio if nodes.initial_ratio is not None
                             else np.full(n_block, pore_pressure.initial_ratio))
    if inflow is not None:
        ru_in = (np.full(inflow.count, pore_pressure.initial_ratio) if inflow.initial_ratio is None else
                 np.where(np.isnan(inflow.initial_ratio), pore_pressure.initial_ratio, inflow.initial_ratio))
        ru_rows[first:] = np.repeat(ru_in, per_node)
    h_col = rows[:, H].copy()
    if two:
        h_col[rows[:, PHASE] == FLUID] = 0.0
    initial_columns(dp, h_col, rho_sub, g, ru_rows)
    rows[:, DPB] = dp[:, 0]
    rows[:, DPM] = 0.5 * dp[:, 0]
    col = np.empty((3, n_total))
    col[0] = float(pore_pressure.cv(n0, rho_s, rho_w, g))
    col[1] = float(pore_pressure.permeability_k(n0, rho_s, rho_w, g))
    col[2] = rho_sub
    basis, eig = column_operators(nz)
    return dp, col, basis, eig, pore_pressure.scheme_code


def _rheology_table(rows, nodes, inflow, material, rheologies, n_block, first, per_node, two):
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
        rows[first:, RH] = np.repeat(inflow_index, per_node)
    if block_index is None and inflow_index is None and rheologies is not None and len(table) > 1:
        raise InputError("rheologies has several entries but the nodes carry no rheology_index")
    return table, rh


@dataclass
class _Loop:
    """What the chunk driver ends with: time (s), steps, status code, snapshots, stepping time (s)."""

    t: float
    step: int
    status: int
    snaps: list
    stepping: float


def _drive(run: _Run, max_steps, observer, observe_interval, t_wall) -> _Loop:
    """The chunk driver: compiled chunks of at most ``CHUNK_STEPS`` steps, each up to the next snapshot or
    observation time; between them the snapshots, the observer, the progress line and the eroded bed (Python,
    never inside the time-step loop)."""
    rows, counters, output, end_time = run.rows, run.counters, run.output, run.end_time
    dp = run.cols.dp
    pwp = run.pwp
    t = 0.0
    step = 0
    n = run.n
    status = stepper.REACHED_TIME
    targets = [s for s in output.snapshot_times if s <= end_time]
    snaps: list[tuple] = []
    if targets and targets[0] == 0.0:
        snaps.append((0.0, rows[:n].copy(), dp[:n].copy() if pwp else None))
        targets = targets[1:]
    next_obs = np.inf
    if observer is not None:
        observer(0.0, node_state_dict(rows[:n]))
        next_obs = observe_interval
    entrained_seen = 0.0
    last_print = 0.0
    stepping = 0.0
    while True:
        t_stop = min(targets[0] if targets else end_time, next_obs, end_time)
        t_chunk = time.perf_counter()
        clock = Clock(float(t), float(t_stop), int(step), int(min(CHUNK_STEPS, max_steps - step)))
        with threads_for(n):
            t, step, n, code, cells, reach, wide, nbr = stepper.advance(
                rows, n, clock, run.dom, run.bed, run.par, run.basal, run.maps, run.cols, run.tp, run.ero, run.feed,
                counters, run.cell_list(), run.lists)
        run.buffers[0], run.buffers[1], run.buffers[2] = cells, reach, wide
        run.lists = Lists(nbr, run.lists.nown, run.lists.noth)
        stepping += time.perf_counter() - t_chunk
        if run.ero.on and code != stepper.NOT_FINITE and counters[stepper.C_ENTRAINED] > entrained_seen:
            # the bed the flow sees, lowered by what it eroded (slopes refreshed once per chunk)
            bed, valid = run.erosion_bed
            run.terrain.fill_grids(bed - run.ero.eroded, valid, run.bed.grids)
            entrained_seen = counters[stepper.C_ENTRAINED]
        if code == stepper.NOT_FINITE:
            live = rows[:n]
            bad = ~np.all(np.isfinite(live[:, :4]), axis=1)
            where = live[np.argmax(bad)] if bad.any() else live[0]
            raise SolverError(
                f"non-finite state at t = {t:.4g} s, step {step}, near x = {where[X]:.4g}, y = {where[Y]:.4g} m "
                f"(model {run.level}); reduce cfl or check the material parameters"
            )
        if output.progress and (time.perf_counter() - last_print > 1.0 or code != stepper.STEP_LIMIT):
            last_print = time.perf_counter()
            print(f"\r  t = {t:8.2f} / {end_time:.2f} s   steps {step:7d}   nodes {int(rows[:n, ALIVE].sum()):7d}"
                  f"   wall {last_print - t_wall:6.1f} s", end="", file=sys.stderr, flush=True)
        if code == stepper.STEP_LIMIT:
            if step >= max_steps:
                status = code
                break
            continue
        if code == stepper.REACHED_TIME and t < end_time:
            if t >= next_obs:
                observer(t, node_state_dict(rows[:n]))
                next_obs = t + observe_interval
            if targets and t >= targets[0]:
                snaps.append((t, rows[:n].copy(), dp[:n].copy() if pwp else None))
                targets = targets[1:]
            continue
        status = code
        break
    if output.progress:
        print(file=sys.stderr)
    # Times asked for past an early stop see the final (resting) state.
    while targets:
        snaps.append((targets.pop(0), rows[:n].copy(), dp[:n].copy() if pwp else None))
    if observer is not None:
        observer(t, node_state_dict(rows[:n]))
    run.n = n
    return _Loop(t=t, step=step, status=status, snaps=snaps, stepping=stepping)


def _result(run: _Run, loop: _Loop, t_wall) -> SimulationResult:
    """The final maps (maxima, then the deposit), the volume books and the attributes of a run (result)."""
    rows, n, counters, t = run.rows, run.n, run.counters, loop.t
    final = rows[:n][rows[:n, ALIVE] != 0.0].copy()
    if run.maps.on:
        cells, reach = stepper.final_maps(final, final.shape[0], run.dom, run.bed, run.basal, run.maps, float(t),
                                          False, run.cell_list())
        run.buffers[0], run.buffers[1] = cells, reach
        stepper.final_maps(final, final.shape[0], run.dom, run.bed, run.basal, run.maps, float(t), True,
                           run.cell_list())
    if run.maps.on and run.ero.on:
        run.maps.acc[..., EROSION_DEPTH] = run.ero.eroded
    entered = float(counters[stepper.C_INFLOW_VOLUME])
    volume = {
        "released": run.released + entered,
        "final": float(final[:, VOL].sum()),
        "left_terrain": float(counters[stepper.C_VOLUME_LEFT]),
        "nodes_left_terrain": int(counters[stepper.C_NODES_LEFT]),
    }
    inflow = run.inflow
    if inflow is not None:
        waiting = run.first + int(counters[stepper.C_INFLOW_NODES])
        volume["inflow"] = entered
        volume["inflow_planned"] = float(inflow.planned)
        volume["inflow_waiting"] = float(rows[waiting:, VOL].sum())
        volume["inflow_nodes_entered"] = int(counters[stepper.C_INFLOW_NODES])
    if run.ero.on:
        volume["entrained"] = float(counters[stepper.C_ENTRAINED])
    if run.two:
        volume["final_solid"] = float(final[final[:, PHASE] == SOLID, VOL].sum())
        volume["final_fluid"] = float(final[final[:, PHASE] == FLUID, VOL].sum())
    if run.pwp:
        volume["drained"] = float(counters[stepper.C_DRAINED])
        volume["drained_by_screen"] = {k: float(run.cols.screen_volume[k]) for k in range(1, run.n_labels)}
    level = run.level
    attrs = {
        "model": level,
        "model_choice": run.choice.to_dict(),
        "status": stepper.STATUS_NAMES[loop.status],
        "config_hash": config_hash(run.material, run.numerics, run.output, run.stopping, run.pore_pressure,
                                   run.two_phase, level, run.table),
        "material": to_dict(run.material),
        "rheologies": [to_dict(r) for r in run.table],
        "numerics": to_dict(run.numerics),
        "end_time_requested": run.end_time,
        "splits": int(counters[stepper.C_SPLITS]),
        "splits_refused": int(counters[stepper.C_SPLITS_REFUSED]),
        "merges": int(counters[stepper.C_MERGES]),
    }
    if run.resistance is not None:
        attrs["resistance"] = run.resistance.to_dict()
    maps = None
    if run.maps.on:
        maps = to_dataset(run.maps.acc, run.terrain.x, run.terrain.y, attrs={
            "source": "debrisflow depth-integrated SPH", "model": level, "model_choice": run.choice.reason,
            "simulated_time_s": t, "config_hash": attrs["config_hash"],
            "height_convention": "bed-normal flow height (thickness measured normal to the bed)",
            "arrival_threshold_m": run.output.arrival_threshold,
        })
    snapshots = _snapshot_dataset(loop.snaps, int(counters[stepper.C_NEXT_ID])) if loop.snaps else None
    return SimulationResult(maps=maps, snapshots=snapshots, final=final, time=t, steps=loop.step,
                            status=stepper.STATUS_NAMES[loop.status], volume=volume,
                            wall_time=time.perf_counter() - t_wall, stepping_time=loop.stepping, attrs=attrs,
                            terrain=run.terrain, dimension=run.numerics.dimension)


def _resistance_args(resistance, shape: tuple[int, int]) -> tuple:
    """``(on, h_eff, coefficient grid)`` for the kernels (``onephase.resistance_drag``); off: a (1, 1) grid of 0,
    so the kernels see one tuple type either way."""
    if resistance is None:
        return (False, np.inf, np.zeros((1, 1)))
    from .resistance import Resistance

    if not isinstance(resistance, Resistance):
        raise InputError(f"resistance must be a debrisflow.Resistance, got {type(resistance).__name__}")
    if resistance.coefficient.shape != shape:
        raise InputError(f"resistance coefficient grid shape {resistance.coefficient.shape} differs from the "
                         f"terrain's {shape}")
    return (True, float(resistance.effective_height), resistance.coefficient)


def screen_labels(screens, shape: tuple[int, int]) -> tuple[np.ndarray, int]:
    """The ``screens`` mask as int64 labels on the terrain grid (0 no screen, k > 0 screen k) and the number of
    labels (the largest + 1). Without screens a (1, 1) grid of 0, so that the kernels see one array type either
    way. Booleans and integers are taken as they are; floats must hold whole numbers."""
    if screens is None:
        return np.zeros((1, 1), dtype=np.int64), 1
    grid = np.asarray(screens)
    if grid.shape != shape:
        raise InputError(f"screens mask shape {grid.shape} differs from the terrain's {shape}")
    if grid.dtype.kind in "biu":
        labels = grid.astype(np.int64)
        whole = not np.any(labels < 0)
    else:
        values = grid.astype(np.float64)
        whole = bool(np.all(np.isfinite(values)) and not np.any(values < 0) and np.all(values == np.round(values)))
        labels = values.astype(np.int64) if whole else None
    if not whole:
        raise InputError("screens must be a boolean mask or non-negative integer labels (0 = no screen)")
    return labels, int(labels.max()) + 1


def rows_total(n_mix: int, two: bool) -> int:
    return 2 * n_mix if two else n_mix


def _with_inflow(nodes: NodeSet | None, inflow) -> NodeSet:
    """One node set of the block release's nodes and then the inflow's (at their entry points), for the rows."""
    if inflow is None:
        return nodes
    parts = ([nodes] if nodes is not None else []) + [inflow]
    return NodeSet(x=np.concatenate([p.x for p in parts]), y=np.concatenate([p.y for p in parts]),
                   volume=np.concatenate([p.volume for p in parts]), height=np.concatenate([p.height for p in parts]),
                   vx=np.concatenate([p.vx for p in parts]), vy=np.concatenate([p.vy for p in parts]))


def _solid_fraction(inflow, porosity: float) -> np.ndarray:
    """Each inflow node's solid fraction: its own, or one minus the material's porosity (NaN or unset)."""
    default = 1.0 - porosity
    if inflow.solid_fraction is None:
        return np.full(inflow.count, default)
    return np.where(np.isnan(inflow.solid_fraction), default, inflow.solid_fraction)


def _split_inflow(rows: np.ndarray, inflow, porosity: float, first_id: int) -> np.ndarray:
    """Two-phase rows of the inflow's mixture rows: each node's solid row then its fluid row, side by side (both
    enter at the node's entry time), with the volumes and heights of the node's solid fraction; ids from
    ``first_id`` on."""
    if rows.shape[0] == 0:
        return rows
    sf = _solid_fraction(inflow, porosity)
    out = np.repeat(rows, 2, axis=0)
    out[0::2, PHASE] = SOLID
    out[1::2, PHASE] = FLUID
    for c in (VOL, HV):
        out[0::2, c] *= sf
        out[1::2, c] *= 1.0 - sf
    out[:, ID] = first_id + np.arange(out.shape[0])
    return out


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


def node_state_dict(rows: np.ndarray) -> dict[str, np.ndarray]:
    """The live nodes of ``rows`` as a dict of 1-D arrays (copies, in the columns' logical dtypes), keyed as
    ``debrisflow.fields.NODE_KEYS`` declares: id, phase (0 solid/mixture, 1 fluid), x, y (m), vx, vy, speed (m/s),
    height (bed-normal, m), volume (m³), porosity (-), basal_excess_pore_pressure (Pa)."""
    live = rows[rows[:, ALIVE] != 0.0]
    return {key: live[:, f.index].astype(f.dtype) for key, f in NODE_KEYS.items()}


def column_operators_dummy():
    """Placeholder column operators for runs without pore pressure (never used by the kernels)."""
    from .porepressure import column_operators

    return column_operators(3)


def _snapshot_dataset(snaps, n_total):
    """Node states at the snapshot times (dims ``time``, ``node``; NaN where a node had left), and with pore
    pressure the columns ``excess_pore_pressure`` (dims ``time``, ``node``, ``zeta``; ζ = x3/h, 0 at the base)."""
    import xarray as xr

    times = np.array([s[0] for s in snaps])
    fields = SNAPSHOT_FIELDS  # float64 even for integer columns (phase): NaN marks a node that had left
    data = {k: np.full((times.size, n_total), np.nan) for k in fields}
    columns = snaps[0][2] is not None
    nz = snaps[0][2].shape[1] if columns else 0
    dp = np.full((times.size, n_total, nz), np.nan) if columns else None
    for k, (_, r, d) in enumerate(snaps):
        alive = r[:, ALIVE] != 0.0
        live = r[alive]
        ids = live[:, ID].astype(np.int64)
        for name, f in fields.items():
            data[name][k, ids] = live[:, f.index]
        if columns:
            dp[k, ids] = d[alive]
    ds = xr.Dataset(
        {name: (("time", "node"), data[name], {"units": f.unit, "long_name": f.meaning}) for name, f in fields.items()},
        coords={"time": ("time", times, {"units": "s", "long_name": "simulated time"}),
                "node": ("node", np.arange(n_total))},
    )
    if columns:
        ds["excess_pore_pressure"] = (("time", "node", "zeta"), dp,
                                      {"units": "Pa", "long_name": "excess pore pressure along the column"})
        ds = ds.assign_coords(zeta=("zeta", np.linspace(0.0, 1.0, nz),
                                    {"units": "1", "long_name": "relative height above the bed, x3 / h"}))
    return ds


__all__ = ["simulate", "SimulationResult", "fit_volumes", "interpolate", "prepare_rows", "split_phases",
           "node_state_dict"]
