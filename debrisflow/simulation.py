"""The Python API of a run: :func:`simulate` takes typed inputs and returns a :class:`SimulationResult`.

A run goes validate (:func:`simulate`) → build state (``build.build_run``: the rows and every feature's kernel
record) → chunk driver (``driver.drive``: the compiled loop ``stepper.advance`` in chunks) → result (the final maps,
the volume books and the attributes, here).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from . import stepper
from .build import Run, build_run, domain_of, periods, prepare_rows, split_phases
from .columns import screen_table
from .config import Material, Numerics, Output, Physics, Stopping, TwoPhase, config_hash, to_dict
from .driver import Loop, drive, node_state_dict
from .errors import InputError, check_finite_positive
from .fields import SNAPSHOT_FIELDS
from .maps import EROSION_DEPTH, to_dataset
from .neighbours import new_wide
from .nodes import NodeSet
from .records import Lists, empty_cell_list, row_buffers
from .sph import ALIVE, FLUID, HV, ID, NCOL, PHASE, SOLID, VOL
from .terrain import Terrain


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
    px, py = periods(terrain)
    stepper.interpolate_points(rows, rows.shape[0], x, y, terrain.periodic[0], terrain.periodic[1], px, py, dim,
                               out)
    s = terrain.sample(x, y)
    cos = 1.0 / np.sqrt(1.0 + s["dzdx"] ** 2 + s["dzdy"] ** 2)
    return {"hv": out[:, 0], "height": out[:, 0] * cos, "speed": out[:, 1]}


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
    px, py = periods(terrain)
    for _ in range(iterations):
        hv = _summed(rows, terrain, numerics, px, py)
        vol = vol * target / np.maximum(hv, 1e-12)
        rows[:, VOL] = vol
        rows[:, HV] = target
    return NodeSet(x=nodes.x, y=nodes.y, volume=vol, height=nodes.height, vx=nodes.vx, vy=nodes.vy,
                   spacing=nodes.spacing)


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
    run = build_run(terrain, nodes, material, end_time, physics, numerics or Numerics(), output, stopping,
                    path_length)
    loop = drive(run, stopping.max_steps, output.observer, observe_interval, t_wall)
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


def _result(run: Run, loop: Loop, t_wall) -> SimulationResult:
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
    entered = float(counters.totals[stepper.C_INFLOW_VOLUME])
    volume = {
        "released": run.released + entered,
        "final": float(final[:, VOL].sum()),
        "left_terrain": float(counters.totals[stepper.C_VOLUME_LEFT]),
        "nodes_left_terrain": int(counters.counts[stepper.C_NODES_LEFT]),
    }
    inflow = run.physics.inflow
    if inflow is not None:
        waiting = run.first + int(counters.counts[stepper.C_INFLOW_NODES])
        volume["inflow"] = entered
        volume["inflow_planned"] = float(inflow.planned)
        volume["inflow_waiting"] = float(rows[waiting:, VOL].sum())
        volume["inflow_nodes_entered"] = int(counters.counts[stepper.C_INFLOW_NODES])
    if run.ero.on:
        volume["entrained"] = float(counters.totals[stepper.C_ENTRAINED])
    if run.two:
        volume["final_solid"] = float(final[final[:, PHASE] == SOLID, VOL].sum())
        volume["final_fluid"] = float(final[final[:, PHASE] == FLUID, VOL].sum())
    if run.pwp:
        volume["drained"] = float(counters.totals[stepper.C_DRAINED])
        volume["drained_by_screen"] = {k: float(run.cols.screen_volume[k]) for k in range(1, run.n_labels)}
        clogging = run.cols.clogging
        if np.any(np.isfinite(clogging[1])):
            # the clogging law's open fraction at the end, f = f0 C / C0 (docs/model.md §6.1)
            volume["open_fraction_by_screen"] = {
                k: float(d.open_fraction * run.cols.conductance[k] / clogging[0, k]) if d.clogs else d.open_fraction
                for k, d in enumerate(screen_table(run.physics.screen_drainage, run.n_labels), start=1)}
    level = run.level
    attrs = {
        "model": level,
        "model_choice": run.choice.to_dict(),
        "status": stepper.STATUS_NAMES[loop.status],
        "config_hash": config_hash(run.material, run.numerics, run.output, run.stopping,
                                   run.physics.pore_pressure, run.physics.two_phase, level, run.table),
        "material": to_dict(run.material),
        "rheologies": [to_dict(r) for r in run.table],
        "numerics": to_dict(run.numerics),
        "end_time_requested": run.end_time,
        "splits": int(counters.counts[stepper.C_SPLITS]),
        "splits_refused": int(counters.counts[stepper.C_SPLITS_REFUSED]),
        "merges": int(counters.counts[stepper.C_MERGES]),
    }
    if run.physics.resistance is not None:
        attrs["resistance"] = run.physics.resistance.to_dict()
    if run.physics.screen_drainage is not None:
        drainage = run.physics.screen_drainage
        attrs["screen_drainage"] = ([d.to_dict() for d in drainage] if isinstance(drainage, (list, tuple))
                                    else drainage.to_dict())
    maps = None
    if run.maps.on:
        maps = to_dataset(run.maps.acc, run.terrain.x, run.terrain.y, attrs={
            "source": "debrisflow depth-integrated SPH", "model": level, "model_choice": run.choice.reason,
            "simulated_time_s": t, "config_hash": attrs["config_hash"],
            "height_convention": "bed-normal flow height (thickness measured normal to the bed)",
            "arrival_threshold_m": run.output.arrival_threshold,
        })
    snapshots = _snapshot_dataset(loop.snaps, int(counters.counts[stepper.C_NEXT_ID])) if loop.snaps else None
    return SimulationResult(maps=maps, snapshots=snapshots, final=final, time=t, steps=loop.step,
                            status=stepper.STATUS_NAMES[loop.status], volume=volume,
                            wall_time=time.perf_counter() - t_wall, stepping_time=loop.stepping, attrs=attrs,
                            terrain=run.terrain, dimension=run.numerics.dimension)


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
