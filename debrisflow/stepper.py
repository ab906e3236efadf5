"""The time-step loop (docs/model.md §3, §4, §8), compiled whole.

The rooms: this module is the integrator (the loop, the force evaluation, the drift, the step's length and its
stopping criteria); the physics it integrates is in ``onephase`` (motion on the bed, the basal law, the
resistance areas), ``twophase`` (the two node sets, their drag and the two-phase kick) and ``columns`` (the
pore-pressure columns carried by the nodes); the state travels as the records of ``records``.

The pieces of a step:

1. cell list of the live nodes and from it the neighbour list every pass of the evaluation (and the two-phase
   kicks) sums over (``neighbours``), and the running maxima of the maps at ``t`` (``maps``);
2. heights by summation, bed-normal heights, pressures;
3. pressure accelerations, and in the same neighbour pass each node's signal speed; from it the time step
   (:func:`stable_step`);
4. trial velocity from every force but the basal one, then the basal law implicitly on the speed along the bed
   (``rheology.implicit_speed``: nodes stop exactly), with the drag of resistance areas in the same update
   (``resistance``, docs/model.md §4.5);
5. terrain at the new positions; a node off the terrain or over nodata is removed and its volume booked as
   ``volume_left``; smoothing lengths follow the node spacing, ``ℓ = κ sqrt(m / hv)``, within bounds.

Time integration is kick-drift-kick (velocity Verlet): half a step of velocity update (4), a full step of
positions at that velocity (5), forces at the new positions (1–3), the second half-step of velocity (4). It is
second order and costs one force evaluation per step; the basal law acts implicitly in each half kick, so a node
whose resistance exceeds what a half step can give it stays at rest, exactly.

With pore pressure (``1P+pwp``) each node's column (``porepressure``) is advanced after the forces of the step,
with the height change the node saw over it and its screen-boundary state, and the basal excess it returns
loads the next half kick's friction (``σ'b = ρ' g_n h - Δpb``).

Every few steps the rows (and columns) are permuted into cell order and the removed nodes dropped (:func:`resort`;
in a two-phase run after the next step's first half kick, which still sums over the neighbour list of the old
rows, so that no list is rebuilt for it).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import inline_kernel, kernel, parallel_kernel, prange
from .columns import pore_pressure_step
from .erosion import erode
from .fields import COUNTS, STATUS, TOTALS
from .inflow import enter_rows
from .maps import accumulate, mark_active_cells
from .neighbours import WIDE, bin_cells, build_cells, cell_grid, cell_reach, neighbour_list, new_wide, permute_rows
from .onephase import ELL_GROWTH, HV_FLOOR, kick, node_state
from .refine import merge_rows, split_rows
from .records import CellList, ColumnWork, Scratch
from .sph import (ALIVE, ELL, H, HEIGHT_FIELDS, NCOL, NPF, PHASE, POR, SOLID, SPEED, VOL, VX, VY,
                  X, Y, Z, ZX, ZXX, ZXY, ZY, ZYY, gather_fields, pressure_acceleration, sum_heights, sum_other_phase,
                  w_cubic)
from .terrain import locate, sample_point
from .twophase import kick_two_phase, phase_state

# Status codes returned by ``advance``, and the ``counters`` record shared between Python and the loop
# (``records.Counters``: float totals and integer counts): the tables ``fields.STATUS``, ``fields.TOTALS`` and
# ``fields.COUNTS`` (docs/fields.md), in their order.
REACHED_TIME, AT_REST, ENERGY_DECAYED, ALL_LEFT, STEP_LIMIT, NOT_FINITE = STATUS.indices()
STATUS_NAMES = tuple(f.text for f in STATUS.in_index_order())
C_VOLUME_LEFT, C_PEAK_KE, C_KE, C_PREV_KE, C_DRAINED, C_ENTRAINED, C_INFLOW_VOLUME = TOTALS.indices()
C_MOVING, C_NODES_LEFT, C_INFLOW_NODES, C_SPLITS, C_SPLITS_REFUSED, C_MERGES, C_NEXT_ID = COUNTS.indices()
NTOTAL = len(TOTALS)
NCOUNT = len(COUNTS)



@parallel_kernel
def stable_step(nodes, n, g, cfl, crossing, bed, approach, max_dt):
    """The stable step (s): ``max_dt`` or the smallest over the live nodes of

    - the signal-speed limit ``C ℓ / (sqrt(g h) + a)``, ``a`` the fastest approach speed of a neighbour
      (``approach``, from ``sph.pressure_acceleration``; Monaghan's signal velocity). The bulk speed is no limit
      for a Lagrangian node: a layer sliding as one has ``a = 0`` whatever its speed;
    - the bed-crossing limit: a node moves at most ``crossing`` (a fraction) of a DTM cell (``bed.cell``, m)
      across the plan per step, so the bed slopes and curvatures it samples stay resolved — or of its smoothing
      length where that is longer: on a DTM finer than the nodes the flow resolves the bed only to ``ℓ`` anyway,
      and stepping at the DTM's cells would cost steps for detail the heights and pressures smooth over;
    - on the bicubic bed (``bed.cubic``), the bed-turning limit: a node moves at most ``bed.reach`` of the cell
      it is in (m;
      ``terrain.crossing_reach``), the distance over which the bed's slope may change by a set amount on every
      path out of that cell, so that no step crosses a kink or a spike's flank in one stride, or lands in one
      from afar (the kick there would use a curvature the step never resolved).

    The basal laws and the drag set no limit: they are applied implicitly or exactly (``rheology``,
    ``twophase.relax_drag``), as is the pore-pressure diffusion (``porepressure``). A minimum is exact in any
    order: the parallel reduction gives the serial loop's step."""
    step = max_dt
    reach = bed.reach
    ny = reach.shape[0]
    nx = reach.shape[1]
    cell = bed.cell
    cubic = bed.cubic
    for i in prange(n):
        if nodes[i, ALIVE] == 0.0:
            continue
        dt = cfl * nodes[i, ELL] / (math.sqrt(g * nodes[i, H]) + approach[i])
        vx = nodes[i, VX]
        vy = nodes[i, VY]
        q = math.sqrt(vx * vx + vy * vy)
        far = crossing * max(cell, nodes[i, ELL])
        if cubic:  # the bilinear bed has no bed-turning limit
            ci, cj, _, _, _ = locate(nodes[i, X], nodes[i, Y], bed.x0, bed.y0, bed.dx, bed.dy, nx, ny,
                                     bed.periodic_x, bed.periodic_y)
            far = min(far, reach[cj, ci])
        if q * dt > far:
            dt = far / q
        step = min(step, dt)
    return step


@inline_kernel
def follow_bed(nodes, i, zx, zy):
    """Turn node ``i``'s velocity along the bed onto the tangent plane of the bed it drifted to (slopes ``zx, zy``),
    keeping its speed: the bed's reaction, normal to the bed, does no work (docs/model.md §3.3, §8.5). The velocity
    ``V = (vx, vy, ∇Z0·v)`` on the old plane loses its component along the new normal and is scaled back to
    ``|V|``; the plan velocity becomes that vector's plan part. This is the centripetal term ``-∇Z κ`` of the
    motion on a curved bed, integrated over the drift as the turn of the bed actually crossed, so that a step
    through a kink or over a spike's flank conserves ``s²/2 + g Z`` up to the gravity's quadrature, where the
    pointwise ``κ = q̇ᵀ ∇∇Z q̇`` at the step's ends made it gain or lose at random."""
    vx = nodes[i, VX]
    vy = nodes[i, VY]
    w = nodes[i, ZX] * vx + nodes[i, ZY] * vy
    s2 = vx * vx + vy * vy + w * w
    if s2 == 0.0:
        return
    gg = 1.0 + zx * zx + zy * zy
    vn = (w - zx * vx - zy * vy) / gg  # (V · n) / |n| with n = (-zx, -zy, 1)
    px = vx + vn * zx
    py = vy + vn * zy
    pz = w - vn
    p2 = px * px + py * py + pz * pz
    if p2 <= 0.0:
        return
    f = math.sqrt(s2 / p2)
    nodes[i, VX] = f * px
    nodes[i, VY] = f * py


@parallel_kernel
def drift(nodes, n, dt, bed, dom, sample, lost, bad):
    """Positions over ``dt`` at the half-step velocity; terrain at the new positions (``bed``, ``records.Bed``;
    periodic directions wrapped on ``dom``, ``records.Domain``); removal of the nodes that left the terrain
    (their volume into ``lost``)."""
    grids = bed.grids
    gx0 = bed.x0
    gy0 = bed.y0
    gdx = bed.dx
    gdy = bed.dy
    periodic_x = dom.periodic_x
    periodic_y = dom.periodic_y
    slope_x = bed.slope_x
    slope_y = bed.slope_y
    cubic = bed.cubic
    px0 = dom.x0
    py0 = dom.y0
    period_x = dom.period_x
    period_y = dom.period_y
    for i in prange(n):
        lost[i] = 0.0
        bad[i] = 0
        if nodes[i, ALIVE] == 0.0:
            continue
        x = nodes[i, X] + dt * nodes[i, VX]
        y = nodes[i, Y] + dt * nodes[i, VY]
        if periodic_x:
            x = x - period_x * math.floor((x - px0) / period_x)
        if periodic_y:
            y = y - period_y * math.floor((y - py0) / period_y)
        if not (math.isfinite(x) and math.isfinite(y)):
            bad[i] = 1
            continue
        nodes[i, X] = x
        nodes[i, Y] = y
        sample_point(grids, gx0, gy0, gdx, gdy, periodic_x, periodic_y, slope_x, slope_y, cubic, x, y, sample[i])
        if cubic:
            follow_bed(nodes, i, sample[i, 1], sample[i, 2])
        nodes[i, Z] = sample[i, 0]
        nodes[i, ZX] = sample[i, 1]
        nodes[i, ZY] = sample[i, 2]
        nodes[i, ZXX] = sample[i, 3]
        nodes[i, ZXY] = sample[i, 4]
        nodes[i, ZYY] = sample[i, 5]
        if sample[i, 6] < 0.5:
            nodes[i, ALIVE] = 0.0
            lost[i] = nodes[i, VOL]


@parallel_kernel
def live_lengths(nodes, n, ells, flag):
    """One parallel pass for the cell list: ``(live nodes, largest ℓ)``; ``ells[i]`` the ℓ of a live node, 0 for
    a removed one (so a serial sum over it adds the live ℓ in row order, bit for bit), ``flag`` cleared."""
    live = 0
    lmax = 0.0
    for i in prange(n):
        flag[i] = 0
        if nodes[i, ALIVE] != 0.0:
            live += 1
            ells[i] = nodes[i, ELL]
            lmax = max(lmax, nodes[i, ELL])
        else:
            ells[i] = 0.0
    return live, lmax


@parallel_kernel
def flag_wide(nodes, n, split, flag):
    """Flag the live nodes with ``ℓ > split`` as wide (``flag[i] = 1``); returns how many."""
    nwide = 0
    for i in prange(n):
        if nodes[i, ALIVE] != 0.0 and nodes[i, ELL] > split:
            flag[i] = 1
            nwide += 1
    return nwide


@kernel
def build_cell_list(nodes, n, dom, cl):
    """The cell list of the live nodes, on the buffers of ``cl`` (``records.CellList``); returns it.

    Cells are ``2 G ℓ_mean`` wide (``G = ELL_GROWTH``) and a node looks ``k`` cells around its own, enough for
    every node with ``ℓ <= WIDE ℓ_mean``. Nodes with a longer ℓ (a thin front's, or one alone on the plan) are
    *wide* (``neighbours.WIDE``): they walk as far as their own support needs and give their pairs to the others
    (``neighbours.add_wide_pairs``), so the few of them never make every node scan a wide neighbourhood, and the
    map pass finds them on a coarse grid of their own. ``cl.wide`` holds the wide set's work arrays
    (``neighbours.new_wide``, made once per run), filled here: a 0/1 flag per node, the wide nodes sorted into
    coarse cells ``2 G ℓ_max`` wide (``worder[wstart[c]:wstart[c+1]]``) and ``geometry = (ox, oy, width, ncx,
    ncy, count, ℓ_max, WIDE ℓ_mean)``; its coarse starts are reallocated when they are outgrown. Periodic
    and 1-D runs (``dom``, ``records.Domain``) use cells ``2 G ℓ_max`` wide, ``k = 1`` and no wide nodes (a
    flume's nodes are few, and a wide neighbourhood in y would only cost empty cells). ``cells`` rows: start,
    cursor, active flags; ``cells`` and ``reach`` are reallocated when the flow outgrows them."""
    periodic_x = dom.periodic_x
    periodic_y = dom.periodic_y
    cells = cl.cells
    reach = cl.reach
    cell_of = cl.cell_of
    order = cl.order
    flag, worder, wstart, geometry, wcell, wcursor, extra = cl.wide
    ells = cl.walk[2]  # the walk's ℓ copy, free until neighbours.cell_ordered fills it
    live, lmax = live_lengths(nodes, n, ells, flag)
    geometry[:] = 0.0
    if live == 0:
        return CellList(0, 0.0, 0.0, 1.0, 1.0, 1, 1, 1, cells, reach, cell_of, order, cl.wide, cl.walk, cl.mapped)
    lsum = 0.0
    for i in range(n):  # in row order, as ever: the mean sets the cells, and the cells the order of every sum
        lsum += ells[i]
    lmean = lsum / live
    nwide = 0
    split = 0.0
    if periodic_x or periodic_y or dom.dim == 1:
        width = 2.0 * ELL_GROWTH * lmax
        k = 1
    else:
        width = 2.0 * ELL_GROWTH * lmean
        split = WIDE * lmean
        if lmax > split:
            nwide = flag_wide(nodes, n, split, flag)
            k = int(math.ceil(WIDE - 1e-12))
        else:
            k = int(math.ceil(lmax / lmean - 1e-12))
        if k < 1:
            k = 1
    # the grid reaches as far past the outermost nodes as the widest support (grid points there may be in it)
    margin = k if nwide == 0 else max(k, int(math.ceil(2.0 * ELL_GROWTH * lmax / width)))
    ox, oy, wx, wy, ncx, ncy = cell_grid(nodes[:, X], nodes[:, Y], nodes[:, ALIVE], n, width, margin,
                                         periodic_x, periodic_y, dom.x0, dom.y0, dom.period_x, dom.period_y)
    ncell = ncx * ncy
    if cells.shape[1] < ncell + 1:
        cells = np.empty((3, 2 * ncell + 1), dtype=np.int64)
        reach = np.empty(2 * ncell + 1)
    count = bin_cells(nodes[:, X], nodes[:, Y], nodes[:, ALIVE], n, ox, oy, wx, wy, ncx, ncy, cell_of, cells, order)
    cell_reach(order, cells[0], nodes[:, ELL], ncell, ELL_GROWTH, reach)
    if nwide > 0:
        coarse = 2.0 * ELL_GROWTH * lmax * (1.0 + 1e-6)  # a pair's support, 1.05 (ℓI + ℓJ) with its slack
        wox, woy, wwx, wwy, wncx, wncy = cell_grid(nodes[:, X], nodes[:, Y], flag, n, coarse, 1, False, False,
                                                   0.0, 0.0, 0.0, 0.0)
        if wstart.shape[0] < wncx * wncy + 1:
            wstart = np.empty(2 * wncx * wncy + 1, dtype=np.int64)
            wcursor = np.empty(2 * wncx * wncy + 1, dtype=np.int64)
        build_cells(nodes[:, X], nodes[:, Y], flag, n, wox, woy, wwx, wwy, wncx, wncy, wcell, wstart, wcursor,
                    worder)
        geometry[0] = wox
        geometry[1] = woy
        geometry[2] = wwx
        geometry[3] = wncx
        geometry[4] = wncy
        geometry[5] = nwide
        geometry[6] = lmax
        geometry[7] = split
    return CellList(count, ox, oy, wx, wy, ncx, ncy, k, cells, reach, cell_of, order,
                    (flag, worder, wstart, geometry, wcell, wcursor, extra), cl.walk, cl.mapped)


@kernel
def build_lists(nodes, n, dom, cl, lists):
    """Cell list (:func:`build_cell_list`) and the neighbour list on it (``neighbours.neighbour_list``, support
    ``ELL_GROWTH (ℓI + ℓJ)``: it holds every pair after this evaluation grows ``ℓ``). Returns both
    (``records.CellList``, ``records.Lists``)."""
    cl = build_cell_list(nodes, n, dom, cl)
    if cl.count == 0:
        lists.nown[:n] = 0
        lists.noth[:n] = 0
    else:
        lists = neighbour_list(nodes[:, X], nodes[:, Y], nodes[:, ELL], nodes[:, PHASE], nodes[:, ALIVE], n, cl,
                               ELL_GROWTH, dom, lists)
    return cl, lists


@kernel
def evaluate(nodes, n, dom, bed, par, cl, lists, work, tp):
    """Cell list, neighbour list, heights, pressures and pressure accelerations at the current positions.

    Two-phase runs (``tp.on``, ``records.TwoPhaseParams``) sum each set for its own phase height and interpolate the
    other set
    (``twophase.phase_state``). ``work`` (``records.Scratch``): ``nu`` receives each node's own-set number
    density, ``approach`` the nodes' approach speeds. Returns ``(dt, cl, lists)``: the stable step
    (:func:`stable_step`, at most ``par.max_dt``; ``bed.cell`` and ``bed.reach`` its bed limits), the cell list
    (``count`` the live nodes) and the neighbour list, its rows widened when the flow needed it
    (``neighbours.neighbour_list``)."""
    cl, lists = build_lists(nodes, n, dom, cl, lists)
    dt = par.max_dt
    if cl.count == 0:
        return dt, cl, lists
    nbr = lists.nbr
    nown = lists.nown
    noth = lists.noth
    hv_new = work.hv_new
    nu = work.nu
    normalise = par.normalise
    two_phase = tp.on
    pf = work.pf
    gather_fields(nodes, n, HEIGHT_FIELDS, pf)
    if normalise or two_phase:
        sum_heights(nodes, pf, n, nbr, nown, dom, 1, hv_new, nu)
    if two_phase:
        # own-phase heights and the other set's fields in one pass
        sum_other_phase(nodes, pf, n, nbr, nown, noth, dom, 0, normalise, nu, work.other, hv_new)
    elif normalise:
        sum_heights(nodes, pf, n, nbr, nown, dom, 2, nu, hv_new)
    else:
        sum_heights(nodes, pf, n, nbr, nown, dom, 0, nu, hv_new)
    # the node state writes the pressure pass's compact copy of the rows as it goes
    if two_phase:
        phase_state(nodes, n, hv_new, work.other, par.g, par.kappa, par.ell_min, par.ell_max, dom.dim, ELL_GROWTH,
                    HV_FLOOR, tp, pf)
    else:
        node_state(nodes, n, hv_new, par.g, par.kappa, par.ell_min, par.ell_max, dom.dim, pf)
    # node_state may have grown some ℓ (by at most ELL_GROWTH, which the list's support already allows for).
    pressure_acceleration(nodes, pf, n, nbr, nown, dom, par.g, par.alpha, two_phase and tp.pgrad,
                          tp.rho_s, tp.rho_w, nu, work.approach)
    dt = stable_step(nodes, n, par.g, par.cfl, par.crossing, bed, work.approach, par.max_dt)
    return dt, cl, lists


@kernel
def half_kick(nodes, n, dt, g, basal, two_phase, tp, lists, dom, bed, work):
    """The velocity update of either model over ``dt`` (:func:`kick` or :func:`kick_two_phase`); ``basal`` the
    basal laws and resistance areas (``records.Basal``) on the terrain ``bed``."""
    if two_phase:
        kick_two_phase(nodes, n, dt, g, basal, tp, lists, dom, bed, work)
    else:
        kick(nodes, n, dt, g, basal, bed)


@kernel
def update_maps(nodes, n, t, cl, dom, bed, basal, maps):
    """The running maxima of the maps (``maps.accumulate``) at time ``t`` on the current cell list; nothing in a
    run without maps (``maps.on`` False)."""
    if not maps.on:
        return
    mark_active_cells(n, nodes[:, ALIVE], nodes[:, ELL], cl, dom)
    accumulate(nodes, cl, dom, bed, basal.density, t, maps.arrival_threshold, False, maps.acc)


@parallel_kernel
def tally(nodes, n, counters, ke_node):
    """After a step: the kinetic energy (``½ Σ m s²``, m⁵/s² — per unit density), its peak and last value, and the
    moving nodes into ``counters``; returns ``(moving nodes, non-finite speeds)``. The nodes' energies go into
    ``ke_node`` in parallel and are summed in row order (the serial sum, bit for bit; 0 for a removed node)."""
    n_moving = 0
    n_bad = 0
    for i in prange(n):
        ke_node[i] = 0.0
        if nodes[i, ALIVE] != 0.0:
            s = nodes[i, SPEED]
            if not math.isfinite(s):
                n_bad += 1
            if s > 0.0:
                n_moving += 1
            ke_node[i] = 0.5 * nodes[i, VOL] * s * s
    ke = 0.0
    for i in range(n):
        ke += ke_node[i]
    counters.totals[C_PREV_KE] = counters.totals[C_KE]
    counters.totals[C_KE] = ke
    counters.counts[C_MOVING] = n_moving
    if ke > counters.totals[C_PEAK_KE]:
        counters.totals[C_PEAK_KE] = ke
    return n_moving, n_bad


@parallel_kernel
def column_start(nodes, n, cols, cw):
    """The heights (solid nodes; 0 for fluid ones) and porosities at the start of a step, into ``cw.h_old`` and
    ``cw.por_old`` (``records.ColumnWork``): the columns' loading change is taken against them. Nothing in a run
    without columns (``cols.on`` False)."""
    if not cols.on:
        return
    h_old = cw.h_old
    por_old = cw.por_old
    for i in prange(n):
        h_old[i] = nodes[i, H] if nodes[i, PHASE] == SOLID else 0.0
        por_old[i] = nodes[i, POR]


@kernel
def advance(nodes, n, clock, dom, bed, par, basal, maps, cols, tp, ero, feed, counters, cl, lists):
    """Advance the live nodes ``nodes[:n]`` from ``clock.t`` until ``clock.t_stop``, a stopping criterion, or
    ``clock.max_steps`` steps, by kick-drift-kick (velocity Verlet: second order, one force evaluation per step).
    Two-phase runs (``tp.on``, ``records.TwoPhaseParams``) hold both node sets in ``nodes`` and kick with
    ``kick_two_phase``.
    The records (``debrisflow.records``): ``dom`` the plan, ``bed`` the terrain, ``par`` the numerics and
    stopping criteria, ``basal`` the basal laws and resistance areas, ``maps`` the running maps, ``cols`` the
    pore-pressure columns, ``ero`` the erodible bed, ``feed`` the inflow rows, ``cl`` the cell list's buffers,
    ``lists`` the neighbour list's (``records.Lists``; the last chunk's, so that this one's first walk finds its
    rows wide enough).
    Inflow (docs/model.md §4.6): the rows from ``feed.first + counters.counts[C_INFLOW_NODES]`` to the end of ``nodes``
    wait, sorted by their entry times ``feed.entry`` (s, indexed by row); each enters the live block when ``t``
    reaches its time (``inflow.enter_rows``: after the drift, before the forces), so ``n`` grows. While rows wait,
    the run does not end at rest, on decayed energy or with no live node.
    A chunk goes on from where the last one ended (``clock.dt``, ``fresh``, ``pending``, ``listed`` and
    ``cl.count`` as the last chunk returned them; the work arrays hold nothing a step reads before writing it), so
    the chunk length changes no result; only a run's first chunk (``clock.dt < 0``) evaluates the forces before
    its first step.
    Returns ``(t, step, n, status, cells, reach, wide, nbr, dt, count, fresh, pending, listed)``: the cell list's
    and the neighbour list's buffers (``cl``'s and ``lists``', or larger ones) and the loop's state for the next
    chunk (``count`` the live nodes of the last cell list; a ``pending`` resort left for the next chunk's first
    half kick, or for :func:`settle` when the run ends on its time or step limit). Only plain tuples go back to
    Python: boxing a
    record runs its Python constructor, and a signal handler raising there (Ctrl-C during a chunk) crashed the
    process."""
    t = clock.t
    t_stop = clock.t_stop
    step = clock.step
    max_steps = clock.max_steps
    first = feed.first
    entry = feed.entry
    pwp = cols.on
    g = par.g
    cap = nodes.shape[0]  # the live rows and the inflow rows still to enter
    sample = np.empty((cap, 7))
    lost = np.empty(cap)
    ke_node = np.empty(cap)
    bad = np.empty(cap, dtype=np.int64)
    scratch = np.empty((NCOL, cap)).T  # laid out as the rows are (build.build_run): the resort copies by field
    nz = cols.dp.shape[1]
    cw = ColumnWork(np.empty((cap, 2, nz)) if pwp else np.empty((1, 2, nz)),
                    np.zeros((8, cap)) if pwp else np.zeros((8, 1)),
                    np.zeros(cap if pwp else 1, dtype=np.int64), np.zeros(cap if pwp else 1, dtype=np.bool_),
                    np.empty(cap), np.empty(cap))
    dp_scratch = np.empty((cap, nz)) if pwp else np.empty((1, nz))
    col_scratch_rows = np.empty((cap, 3)) if pwp else np.empty((1, 3))
    two_phase = tp.on
    work = Scratch(np.empty(cap), np.empty(cap), np.empty(cap),
                   np.zeros((cap, 4)) if two_phase else np.zeros((1, 4)),
                   np.zeros((cap, 2)) if two_phase else np.zeros((1, 2)), np.empty((cap, NPF)))
    entering = np.empty(7)
    merge_flags = np.zeros(cap, dtype=np.bool_)  # also the split pass's moved flags (the two never overlap)
    split_flags = np.zeros(cap, dtype=np.bool_)
    status = STEP_LIMIT
    taken = 0
    # The loop's state carries over from the last chunk (``clock``, ``cl.count``): a chunk's start neither
    # repeats the last evaluation (that would grow ℓ once more and sum over rows a resort reordered) nor does a
    # chunk's end force a pending resort, so the steps are those of one long chunk, bit for bit.
    dt = clock.dt
    pending = clock.pending  # a two-phase resort waiting for the next half kick
    fresh = clock.fresh  # the neighbour list names the current rows (no resort since the last evaluation)
    listed = clock.listed  # the rows the neighbour list names (inflow rows entering later have none yet)
    if dt < 0.0:
        # the run's start: the forces at the initial state
        n = enter_rows(nodes, n, t, feed, counters, bed, cols, entering)
        dt, cl, lists = evaluate(nodes, n, dom, bed, par, cl, lists, work, tp)
        fresh = True
        listed = n
        if cl.count == 0:
            nxt = first + counters.counts[C_INFLOW_NODES]
            if nxt >= cap:
                return t, step, n, ALL_LEFT, cl.cells, cl.reach, cl.wide, lists.nbr, -1.0, 0, True, False, n
            if entry[nxt] >= t_stop:
                return (t_stop, step, n, REACHED_TIME, cl.cells, cl.reach, cl.wide, lists.nbr, -1.0, 0, True,
                        False, n)
            # nothing on the terrain yet: on to the next entry time
            t = entry[nxt]
            n = enter_rows(nodes, n, t, feed, counters, bed, cols, entering)
            dt, cl, lists = evaluate(nodes, n, dom, bed, par, cl, lists, work, tp)
            listed = n
        if step == 0:
            update_maps(nodes, n, t, cl, dom, bed, basal, maps)
    while taken < max_steps:
        if t >= t_stop:
            status = REACHED_TIME
            break
        last = False
        if t + dt >= t_stop:
            dt = t_stop - t
            last = True
        live = cl.count
        half_kick(nodes, n, 0.5 * dt, g, basal, two_phase, tp, lists, dom, bed, work)
        if pending:
            n = resort(nodes, cl, cols, scratch, dp_scratch, col_scratch_rows)
            pending = False
            fresh = False
        drift(nodes, n, dt, bed, dom, sample, lost, bad)
        n_bad = 0
        vol_lost = 0.0
        n_left = 0
        for i in range(n):
            n_bad += bad[i]
            if lost[i] > 0.0:
                vol_lost += lost[i]
                n_left += 1
        if n_bad > 0:
            status = NOT_FINITE
            break
        # each feature's step returns at once when the run does not have it
        counters.totals[C_ENTRAINED] += erode(nodes, n, dt, ero, bed)  # over the drift, at the half-step speed
        t_new = t_stop if last else t + dt
        n_before = n
        n = enter_rows(nodes, n, t_new, feed, counters, bed, cols, entering)
        waiting = first + counters.counts[C_INFLOW_NODES] < cap
        if fresh:
            # the neighbour list names the rows of the last evaluation: not after a resort
            n = split_rows(nodes, listed, n, first + counters.counts[C_INFLOW_NODES], par, lists.nbr, lists.nown,
                           bed, entering, counters, split_flags, merge_flags)
        live += n - n_before
        column_start(nodes, n, cols, cw)
        dt_next, cl, lists = evaluate(nodes, n, dom, bed, par, cl, lists, work, tp)
        fresh = True
        listed = n
        counters.totals[C_DRAINED] += pore_pressure_step(nodes, n, dt, cols, cw, bed, tp, g)
        half_kick(nodes, n, 0.5 * dt, g, basal, two_phase, tp, lists, dom, bed, work)
        t = t_new
        dt = dt_next
        if cl.count == 0 and waiting:
            dt = min(par.max_dt, max(entry[first + counters.counts[C_INFLOW_NODES]] - t, 0.0))
        step += 1
        taken += 1
        counters.totals[C_VOLUME_LEFT] += vol_lost
        counters.counts[C_NODES_LEFT] += n_left
        n_moving, n_bad = tally(nodes, n, counters, ke_node)
        if n_bad > 0:
            status = NOT_FINITE
            break
        if not waiting and (cl.count == 0 or n_left == live):
            status = ALL_LEFT
            break
        update_maps(nodes, n, t, cl, dom, bed, basal, maps)
        if step % par.resort_interval == 0:
            if two_phase:
                # the next half kick interpolates across the sets on the neighbour list, which names rows: resort
                # after it (positions do not move in a kick, so the cell order is as current then)
                pending = True
            else:
                # the rows and the neighbour list are this step's evaluation's until the resort
                counters.counts[C_MERGES] += merge_rows(nodes, n, lists.nbr, lists.nown, par, bed, entering,
                                                        merge_flags)
                n = resort(nodes, cl, cols, scratch, dp_scratch, col_scratch_rows)
                fresh = False
        if n_moving == 0 and par.stop_at_rest and not waiting:
            status = AT_REST
            break
        ke = counters.totals[C_KE]
        peak = counters.totals[C_PEAK_KE]
        if (par.ke_fraction > 0.0 and not waiting and peak > 0.0 and ke < counters.totals[C_PREV_KE]
                and ke < par.ke_fraction * peak):
            status = ENERGY_DECAYED
            break
    if pending and status != REACHED_TIME and status != STEP_LIMIT:
        # the run ends here (else the next chunk resorts after its first half kick, or the driver's settle)
        n = resort(nodes, cl, cols, scratch, dp_scratch, col_scratch_rows)
        pending = False
    return t, step, n, status, cl.cells, cl.reach, cl.wide, lists.nbr, dt, cl.count, fresh, pending, listed


@kernel
def resort(nodes, cl, cols, scratch, dp_scratch, col_scratch_rows):
    """The live nodes (and their columns, ``cols.on``) into the cell order of the last cell list ``cl``, removed
    ones dropped; returns the new row count. The rows carry the evaluated heights and accelerations with them, so
    nothing needs recomputing; the neighbour list still names the old rows until the next evaluation."""
    count = cl.count
    if cols.on:
        permute_rows(cols.dp, cl.order, count, dp_scratch)
        permute_rows(cols.col.T, cl.order, count, col_scratch_rows)
    permute_rows(nodes, cl.order, count, scratch)
    return count


@kernel
def settle(nodes, cl, cols):
    """The resort a two-phase run left pending when it ended on its time or step limit (:func:`resort`; ``cl``
    the last cell list's count and order); returns the new row count."""
    cap = nodes.shape[0]
    nz = cols.dp.shape[1]
    scratch = np.empty((NCOL, cap)).T
    dp_scratch = np.empty((cap, nz)) if cols.on else np.empty((1, nz))
    col_scratch_rows = np.empty((cap, 3)) if cols.on else np.empty((1, 3))
    return resort(nodes, cl, cols, scratch, dp_scratch, col_scratch_rows)


@kernel
def final_maps(nodes, n, dom, bed, basal, maps, t, final, cl):
    """One map pass over the current state (``final``: write the deposit layer; else update the maxima), on the
    buffers of ``cl``; returns them ``(cells, reach)`` (plain values for Python, see :func:`advance`)."""
    walk = (np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n, dtype=np.int64))
    cl = CellList(0, 0.0, 0.0, 1.0, 1.0, 1, 1, 1, cl.cells, cl.reach, np.empty(n, dtype=np.int64),
                  np.empty(n, dtype=np.int64), new_wide(n), walk, np.empty((8, n)))
    cl = build_cell_list(nodes, n, dom, cl)
    if cl.count == 0:
        return cl.cells, cl.reach
    mark_active_cells(n, nodes[:, ALIVE], nodes[:, ELL], cl, dom)
    accumulate(nodes, cl, dom, bed, basal.density, t, maps.arrival_threshold, final, maps.acc)
    return cl.cells, cl.reach


@kernel
def neighbour_rows(nodes, n, dom, cl, lists):
    """The neighbour list of ``nodes[:n]`` for Python callers (``simulation.fit_volumes``, tests): ``(count, ncx,
    ncy, nbr, nown, noth)`` in plain values, the cell order in ``cl.order``, the cells in ``cl.cell_of``."""
    cl, lists = build_lists(nodes, n, dom, cl, lists)
    return cl.count, cl.ncx, cl.ncy, lists.nbr, lists.nown, lists.noth


@kernel
def interpolate_points(nodes, n, xs, ys, periodic_x, periodic_y, period_x, period_y, dim, out):
    """SPH interpolation at arbitrary plan points (brute force over nodes; for verification and profiles):
    ``out[k] = (hv, speed)`` with ``hv = Σ mJ W(|x - xJ|, ℓJ)``."""
    for k in range(xs.shape[0]):
        hv = 0.0
        ms = 0.0
        for j in range(n):
            if nodes[j, ALIVE] == 0.0:
                continue
            rx = xs[k] - nodes[j, X]
            ry = ys[k] - nodes[j, Y] if dim == 2 else 0.0
            if periodic_x:
                rx -= period_x * math.floor(rx / period_x + 0.5)
            if periodic_y:
                ry -= period_y * math.floor(ry / period_y + 0.5)
            lj = nodes[j, ELL]
            r2 = rx * rx + ry * ry
            if r2 >= 4.0 * lj * lj:
                continue
            from_sph = nodes[j, VOL] * w_cubic(math.sqrt(r2), lj, dim)
            hv += from_sph
            ms += from_sph * nodes[j, SPEED]
        out[k, 0] = hv
        out[k, 1] = ms / hv if hv > 0.0 else 0.0
