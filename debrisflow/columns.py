"""The pore-pressure columns inside the loop (docs/model.md §5, §6): after each step's forces every solid
node's column (``porepressure``) is loaded by the height change the node saw over the step, drains where the
node is over a screen (its screen-boundary state, from the label grid), and returns the basal excess that loads
the next half kick's friction (``σ'b = ρ' g_n h - Δpb``). In the two-phase model the columns' coefficients
follow the solid's porosity and the fluid nodes over screens lose what the columns drain (dewatering).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel, parallel_kernel, prange
from .errors import InputError
from .porepressure import ColumnLoad, column_operators, initial_columns, step_columns
from .records import Columns
from .sph import ALIVE, DPB, DPM, FLUID, H, HV, PHASE, QB, SOLID, VOL, X, Y
from .terrain import nearest_cell
from .twophase import drain_fluid, update_columns

MIN_FLUID_VOLUME = 1e-9  # m³: a fluid node drained below this is removed whole


@kernel
def screen_label(x, y, screens, bed):
    """The screen under a plan point: the label (> 0) of the terrain-grid cell whose centre is nearest, 0 if none
    (docs/model.md §6, the node's screen-boundary state). ``screens`` is the int64 label grid of
    ``screen_labels`` on the terrain ``bed``."""
    i, j, inside = nearest_cell(x, y, bed.x0, bed.y0, bed.dx, bed.dy, screens.shape[1], screens.shape[0],
                                bed.periodic_x, bed.periodic_y)
    return int(screens[j, i]) if inside else 0


@parallel_kernel
def prepare_columns(nodes, n, dt, cols, cw, bed, tp, g):
    """Per node: column height now and its rate of change over the step, the saturated height, the porosity
    term, and the screen-boundary state (``cw.labels``, ``cw.drained``, the screen's conductance in ``scratch``
    row 7; docs/model.md §5, §6) into the column
    work ``cw`` (``records.ColumnWork``). Two-phase runs refresh the solid columns' coefficients from the porosity
    (``twophase.update_columns``); fluid rows get empty columns."""
    scratch = cw.scratch
    h_now = scratch[0]
    dhdt = scratch[1]
    hsat = scratch[2]
    dndt_term = scratch[3]
    h_old = cw.h_old
    labels = cw.labels
    drained = cw.drained
    conductance = scratch[7]
    table = cols.conductance
    screens = cols.screens
    two_phase = tp.on
    any_screen = cols.screen_volume.shape[0] > 1  # labels 1.. are screens; without any, every node reads 0
    if two_phase:
        update_columns(nodes, n, dt, tp, g, cw.por_old, cols.col, dndt_term, h_now, hsat)
    for i in prange(n):
        if not two_phase:
            h = nodes[i, H] if nodes[i, ALIVE] != 0.0 else 0.0
            h_now[i] = h
            hsat[i] = h
            dndt_term[i] = 0.0
        dhdt[i] = (h_now[i] - h_old[i]) / dt if dt > 0.0 else 0.0
        lab = screen_label(nodes[i, X], nodes[i, Y], screens, bed) if any_screen else 0
        labels[i] = lab
        # a screen of zero conductance is closed: the node's base stays impermeable, as with no screen
        conductance[i] = table[lab] if lab > 0 else 0.0
        drained[i] = lab > 0 and conductance[i] > 0.0


@parallel_kernel
def basal_from_columns(nodes, n, scratch, drained):
    """The columns' basal and mean excess (``scratch`` rows 4, 5) and, over a screen, their basal flux (row 6)
    into the live solid rows' ``DPB``, ``DPM``, ``QB``."""
    for i in prange(n):
        if nodes[i, ALIVE] == 0.0 or nodes[i, PHASE] != SOLID:
            continue
        nodes[i, DPB] = scratch[4, i]
        nodes[i, DPM] = scratch[5, i]
        nodes[i, QB] = scratch[6, i] if drained[i] else 0.0


@kernel
def pore_pressure_step(nodes, n, dt, cols, cw, bed, tp, g):
    """Advance every solid node's column over the step just taken; set its ``DPB``, ``DPM`` and, over a screen,
    the basal Darcy flux ``QB``. In two-phase runs the fluid nodes over screens lose what the columns there
    drain (``twophase.drain_fluid``, with the flux interpolated at them by the last evaluation).

    ``cols`` the columns (``records.Columns``; ``col`` rows: cv, k, ρ' per node), ``cw`` their work
    (``records.ColumnWork``; ``scratch`` rows: h, dh/dt, hsat, dn/dt term, Δpb, Δp̄, flux, screen conductance).
    Returns the fluid volume that drained through screens over the step (m³), also booked per screen label in
    ``cols.screen_volume``. In the one-phase model it is the volume the columns let out (the mixture keeps its
    volume: dewatering is the two-phase model's). 0 at once in a run without columns (``cols.on`` False)."""
    if not cols.on:
        return 0.0
    prepare_columns(nodes, n, dt, cols, cw, bed, tp, g)
    scratch = cw.scratch
    col = cols.col
    drained = cw.drained
    labels = cw.labels
    screen_volume = cols.screen_volume
    load = ColumnLoad(scratch[0], scratch[1], col[0], col[2], scratch[2], col[1], scratch[3], drained, scratch[7])
    step_columns(cols.dp, n, dt, g, cols.rho_w, load, (scratch[4], scratch[5], scratch[6]), cw.work,
                 (cols.basis, cols.eig, cols.scheme))
    basal_from_columns(nodes, n, scratch, drained)
    out = 0.0
    two_phase = tp.on
    if two_phase:
        out += drain_fluid(nodes, n, dt, labels, screen_volume, MIN_FLUID_VOLUME)
    else:
        # in row order, as the screens' books have always been summed
        for i in range(n):
            if drained[i] and nodes[i, ALIVE] != 0.0 and nodes[i, PHASE] == SOLID:
                dv = scratch[6, i] * dt * nodes[i, VOL] / nodes[i, HV]
                screen_volume[labels[i]] += dv
                out += dv
    clog_screens(screen_volume, cols.clogging, cols.conductance)
    return out


@kernel
def clog_screens(screen_volume, clogging, conductance):
    """The clogging law (docs/model.md §6.1): per screen label ``k`` whose clogging volume ``A L_c`` is finite, the
    conductance for the next step from the volume drained through it so far, ``C = C0 exp(-V / (A L_c))``
    (``clogging`` rows: the clean conductance ``C0`` (1/s), ``A L_c`` (m³; ``inf`` a screen that does not clog,
    left as it is). Explicit in time: the step's conductance is the one its start's volume gives."""
    for lab in range(1, screen_volume.shape[0]):
        if clogging[1, lab] < math.inf:
            conductance[lab] = clogging[0, lab] * math.exp(-screen_volume[lab] / clogging[1, lab])


def screen_labels(screens, shape: tuple[int, int]) -> tuple[np.ndarray, int]:
    """The ``screens`` mask as int64 labels on the terrain grid (0 no screen, k > 0 screen k) and the number of
    labels (the largest + 1). Without screens a (1, 1) grid of 0, so that the kernels see one array type either
    way. Booleans and integers are taken as they are; floats must hold whole numbers (Python side)."""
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


def screen_table(drainage, n_labels: int) -> list:
    """``Physics.screen_drainage`` as one :class:`~debrisflow.ScreenDrainage` per screen label 1.. (``None``: every
    screen ideal); raises :class:`InputError` for a list that does not match the labels (Python side)."""
    from .config import ScreenDrainage

    if drainage is None:
        drainage = ScreenDrainage()
    if isinstance(drainage, ScreenDrainage):
        return [drainage] * (n_labels - 1)
    table = list(drainage)
    if not all(isinstance(d, ScreenDrainage) for d in table):
        raise InputError("screen_drainage must be a ScreenDrainage or a list of them, one per screen label 1..")
    if len(table) != n_labels - 1:
        raise InputError(f"screen_drainage lists {len(table)} screens but the screens mask has labels 1..{n_labels - 1}; "
                         "give one ScreenDrainage per label (or a single one for all)")
    return table


def screen_conductances(drainage, n_labels: int) -> np.ndarray:
    """Per screen label the conductance ``C = f k_s / d_s`` (1/s) of ``drainage`` (``Physics.screen_drainage``:
    ``None``, one :class:`~debrisflow.ScreenDrainage` for every screen, or a sequence of them, one per label 1..;
    docs/model.md §6); ``inf`` an ideal screen, entry 0 (no screen) unused (Python side)."""
    out = np.full(n_labels, math.inf)
    out[0] = 0.0
    out[1:] = [d.conductance for d in screen_table(drainage, n_labels)]
    return out


def screen_areas(screens: np.ndarray, n_labels: int, dx: float, dy: float, dimension: int) -> np.ndarray:
    """Per screen label its plan area on the terrain grid (m²): its cells times ``dx dy``; in a flume
    (``dimension`` 1, volumes per unit width) its length along the flume per unit width (m), the most cells it has
    in one grid row times ``dx`` (Python side)."""
    if dimension == 1:
        per_row = np.stack([np.bincount(row, minlength=n_labels) for row in screens])
        return per_row.max(axis=0) * abs(dx)
    return np.bincount(screens.ravel(), minlength=n_labels) * abs(dx * dy)


def screen_clogging(drainage, n_labels: int, areas) -> np.ndarray:
    """Per screen label the clogging law's ``(2, n_labels)`` table (:func:`clog_screens`): row 0 the clean
    conductance ``C0 = f0 k_s / d_s`` (1/s), row 1 the clogging volume ``A L_c`` (m³), with ``areas`` the screens'
    plan areas ``A`` (:func:`screen_areas`); ``inf`` where a screen does not clog (Python side)."""
    out = np.empty((2, n_labels))
    out[0] = screen_conductances(drainage, n_labels)
    out[1] = math.inf
    table = screen_table(drainage, n_labels)
    for lab, d in enumerate(table, start=1):
        if d.clogs:
            if not areas[lab] > 0:
                raise InputError(f"screen {lab} clogs but covers no terrain cell: its area, and so its clogging "
                                 "volume A L_c, is zero")
            out[1, lab] = areas[lab] * d.clogging_depth
    return out


def no_columns(screens: np.ndarray, n_labels: int, rho_w: float) -> Columns:
    """The ``Columns`` record of a run without pore pressure (``on`` False; placeholder arrays the kernels never
    read, of the types a run with columns passes; Python side)."""
    basis, eig = column_operators(3)
    return Columns(False, np.zeros((1, 3)), np.zeros((3, 1)), screens, float(rho_w), 0, basis, eig,
                   np.zeros(n_labels), np.zeros(n_labels), np.full((2, n_labels), math.inf))


def pore_pressure_columns(rows, nodes, inflow, pore_pressure, material, rho_sub, g, first, per_node, two, screens,
                          clogging) -> Columns:
    """The pore-pressure columns of the rows (docs/model.md §5) at their initial ratios ``Ru`` (the nodes' own,
    else the inflow's, else ``pore_pressure.initial_ratio``) and their coefficients cv, k, ρ' (``records.Columns``,
    with the screens' label grid and their clogging table per label, :func:`screen_clogging`, whose clean
    conductances start the run's); sets the rows' ``DPB``, ``DPM`` (Python side)."""
    n_labels = clogging.shape[1]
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
    return Columns(True, dp, col, screens, float(rho_w), int(pore_pressure.scheme_code), basis, eig,
                   np.zeros(n_labels), np.array(clogging[0], dtype=np.float64), np.asarray(clogging, dtype=np.float64))
