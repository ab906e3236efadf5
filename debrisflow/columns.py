"""The pore-pressure columns inside the loop (docs/model.md §5, §6): after each step's forces every solid
node's column (``porepressure``) is loaded by the height change the node saw over the step, drains where the
node is over a screen (its screen-boundary state, from the label grid), and returns the basal excess that loads
the next half kick's friction (``σ'b = ρ' g_n h - Δpb``). In the two-phase model the columns' coefficients
follow the solid's porosity and the fluid nodes over screens lose what the columns drain (dewatering).
"""

from __future__ import annotations

from ._jit import kernel, parallel_kernel, prange
from .porepressure import ColumnLoad, step_columns
from .sph import ALIVE, DPB, DPM, H, HV, PHASE, QB, SOLID, VOL, X, Y
from .terrain import nearest_cell
from .twophase import TP_ON, drain_fluid, update_columns

MIN_FLUID_VOLUME = 1e-9  # m³: a fluid node drained below this is removed whole


@kernel
def screen_label(x, y, screens, bed):
    """The screen under a plan point: the label (> 0) of the terrain-grid cell whose centre is nearest, 0 if none
    (docs/model.md §6, the node's screen-boundary state). ``screens`` is the int64 label grid of
    ``simulation.screen_labels`` on the terrain ``bed``."""
    i, j, inside = nearest_cell(x, y, bed.x0, bed.y0, bed.dx, bed.dy, screens.shape[1], screens.shape[0],
                                bed.periodic_x, bed.periodic_y)
    return int(screens[j, i]) if inside else 0


@parallel_kernel
def prepare_columns(nodes, n, dt, cols, cw, bed, tp, g):
    """Per node: column height now and its rate of change over the step, the saturated height, the porosity
    term, and the screen-boundary state (``cw.labels``, ``cw.drained``; docs/model.md §5, §6) into the column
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
    screens = cols.screens
    two_phase = tp[TP_ON] != 0.0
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
        drained[i] = lab > 0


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
    (``records.ColumnWork``; ``scratch`` rows: h, dh/dt, hsat, dn/dt term, Δpb, Δp̄, flux).
    Returns the fluid volume that drained through screens over the step (m³), also booked per screen label in
    ``cols.screen_volume``. In the one-phase model it is the volume the columns let out (the mixture keeps its
    volume: dewatering is the two-phase model's)."""
    prepare_columns(nodes, n, dt, cols, cw, bed, tp, g)
    scratch = cw.scratch
    col = cols.col
    drained = cw.drained
    labels = cw.labels
    screen_volume = cols.screen_volume
    load = ColumnLoad(scratch[0], scratch[1], col[0], col[2], scratch[2], col[1], scratch[3], drained)
    step_columns(cols.dp, n, dt, g, cols.rho_w, load, (scratch[4], scratch[5], scratch[6]), cw.work,
                 (cols.basis, cols.eig, cols.scheme))
    basal_from_columns(nodes, n, scratch, drained)
    out = 0.0
    two_phase = tp[TP_ON] != 0.0
    if two_phase:
        out += drain_fluid(nodes, n, dt, labels, screen_volume, MIN_FLUID_VOLUME)
    else:
        # in row order, as the screens' books have always been summed
        for i in range(n):
            if drained[i] and nodes[i, ALIVE] != 0.0 and nodes[i, PHASE] == SOLID:
                dv = scratch[6, i] * dt * nodes[i, VOL] / nodes[i, HV]
                screen_volume[labels[i]] += dv
                out += dv
    return out
