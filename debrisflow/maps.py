"""Hazard quantities on the terrain grid, inside the flow's footprint (docs/model.md §9).

Node ``J`` stands for the plan area ``A_J = mJ / hvJ`` (m², its volume over its own vertical thickness). At a
grid point ``c`` two kernel sums over the nodes, each with the node's own smoothing length ``ℓ_J``, give

- the fill fraction ``φ_c = Σ_J A_J W(|x_c - x_J|, ℓ_J)`` (-), the SPH estimate of the indicator of the plan area
  the nodes cover: 1 inside a layer, 1/2 on a straight free edge, 0 beyond reach;
- the vertical thickness ``Σ_J mJ W_cJ`` (m).

The point is inside the footprint when ``φ_c >= COVERED`` (1/2), and there the flow's vertical thickness is the
Shepard-normalised ``hv_c = Σ mJ WJ / φ_c`` — the nodes' own height, not a kernel tail tapering over ``2 ℓ``; so
a uniform layer maps at its height up to its edge, and a grid point outside every node's share of the plan is
outside the flow. Outside the footprint nothing is written: every layer (height, speed, pressure, arrival time,
deposit, basal pore pressure) keeps its empty value there (0; arrival time +inf, NaN in the dataset). The
bed-normal height is ``h_c = hv_c cos θ_c``, the speed (and the basal excess pore pressure) the volume-weighted
mean ``s_c = Σ mJ sJ WJ / Σ mJ WJ``, the impact pressure ``ρ s_c²``. Two-phase runs take the sums per phase: each
phase counts where its own ``φ >= 1/2``, and the heights of the phases that count add.

Volume: ``Σ_c hv_c ΔA`` equals ``Σ mJ`` over a layer's interior and along straight edges (the edge of
``φ >= 1/2`` is where the continuum the nodes stand for ends, half a node spacing past the outermost node); an
isolated node maps as a disc of radius 0.72 ℓ at its own height, about 3/4 of its volume. The earlier plain sum
``Σ mJ WJ`` held the volume exactly but reached ``2 ℓ`` past the outermost node.

Only grid points in or next to a cell that holds nodes are visited (no work on empty terrain). Each grid point
belongs to exactly one cell, so the cells are processed in parallel without write conflicts.

The running maxima are accumulated at the start of every step (the state at time t, on a fresh cell list);
``OUTPUTS`` below (from ``fields.MAP_LAYERS``) declares every map variable, its unit and meaning.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel, pair_function, parallel_kernel, prange
from .fields import MAP_LAYERS
from .neighbours import cell_at, coarse_geometry, far_from_cell, row_in_reach
from .sph import DPB, ELL, FLUID, HV, PHASE, SPEED, VOL, X, Y, w_cubic, w_pair, wrap

# Layers of the running-maxima array: ``fields.MAP_LAYERS`` (docs/fields.md), in the table's order.
MAX_HEIGHT, MAX_SPEED, MAX_PRESSURE, ARRIVAL, FINAL_HEIGHT, EROSION_DEPTH, MAX_DPB = MAP_LAYERS.indices()
NLAYER = len(MAP_LAYERS)

COVERED = 0.5
"""Fill fraction ``φ_c = Σ_J (mJ/hvJ) W_cJ`` (-) at and above which a grid point is inside the flow's footprint
(docs/model.md §9): the level where ``φ``, the SPH estimate of the indicator of the flow's plan area, crosses a
straight free edge, so a layer's mapped edge lies where the continuum its nodes stand for ends. A lower level
would map an isolated node's whole volume, but at the price of a footprint that reaches farther past the nodes
and changes more between node spacings."""

#: name -> (layer, units, long_name, scale from the solver's SI value to the stored unit), in the maps' order.
OUTPUTS = {f.key: (f.index, f.unit, f.meaning, f.scale) for f in MAP_LAYERS}


def new_accumulator(shape: tuple[int, int]) -> np.ndarray:
    """Zeroed running maxima (ny, nx, NLAYER), arrival time initialised to +inf (not reached)."""
    acc = np.zeros(shape + (NLAYER,))
    acc[..., MAX_DPB] = 0.0
    acc[..., ARRIVAL] = np.inf
    return acc


@parallel_kernel
def mark_active_cells(n, alive, ells, cl, dom):
    """Flag (in the cell list ``cl``'s third row, ``records.CellList``) the cells that hold a node, and those
    within ``k`` cells of one (their grid points may be in reach); around a wide node (``wide``,
    ``stepper.build_cell_list``) as many cells as its support spans.

    The square of ``k`` cells around the occupied ones is two passes of "any flag within k cells"
    (:func:`dilate`), first along x (into the cell list's second row, the sort's cursors, free by now), then along
    y, each row in parallel: the same set of cells the node-by-node marking gives, without a node's 25 writes."""
    start = cl.cells[0]
    along_x = cl.cells[1]
    active = cl.cells[2]
    ncx = cl.ncx
    ncy = cl.ncy
    for c in prange(ncx * ncy):
        active[c] = 1 if start[c + 1] > start[c] else 0
    dilate(active, along_x, ncx, ncy, cl.k, dom.periodic_x, True)
    dilate(along_x, active, ncx, ncy, cl.k, dom.periodic_y, False)
    if cl.wide[3][5] > 0:
        mark_wide(n, alive, ells, cl, dom)


@parallel_kernel
def dilate(src, dst, ncx, ncy, k, periodic, along_x):
    """``dst[c] = 1`` where a flag of ``src`` is set within ``k`` cells of cell ``c`` along x (``along_x``) or
    along y, the grid's rows (or columns) in parallel; a periodic direction wraps."""
    m = ncx if along_x else ncy
    lines = ncy if along_x else ncx
    # a cell's step along the line and from one line to the next
    step = 1 if along_x else ncx
    stride = ncx if along_x else 1
    for line in prange(lines):
        base = line * stride
        for p in range(m):
            hit = 0
            for o in range(-k, k + 1):
                q = p + o
                if periodic:
                    q = (q + m) % m
                elif q < 0 or q >= m:
                    continue
                hit |= 1 if src[base + q * step] != 0 else 0
            dst[base + p * step] = hit


@kernel
def mark_wide(n, alive, ells, cl, dom):
    """The cells a wide node's support spans past the ``k`` around its own (:func:`mark_active_cells`); serial,
    the wide nodes are few."""
    cell_of = cl.cell_of
    ncx = cl.ncx
    ncy = cl.ncy
    kc = cl.k
    wx = cl.wx
    wy = cl.wy
    periodic_x = dom.periodic_x
    periodic_y = dom.periodic_y
    active = cl.cells[2]
    flag = cl.wide[0]
    for i in range(n):
        if alive[i] == 0.0 or flag[i] == 0:
            continue
        c = cell_of[i]
        cx = c % ncx
        cy = c // ncx
        ki = max(kc, int(math.ceil(2.0 * ells[i] / min(wx, wy))))
        for oy in range(-ki, ki + 1):
            for ox in range(-ki, ki + 1):
                cc = cell_at(cx, cy, ox, oy, ncx, ncy, periodic_x, periodic_y)
                if cc >= 0:
                    active[cc] = 1


@kernel
def _add_node(nodes, j, xc, yc, dom, sums):
    """Node ``j``'s terms in the sums at the grid point ``(xc, yc)`` (:func:`accumulate`), per phase: ``sums`` is
    ``(Σ mW, Σ (m/hv) W, Σ m s W, Σ m Δpb W)`` of the solid (or only) phase then the same of the fluid; returns
    them updated."""
    hvj = nodes[j, HV]
    if hvj <= 0.0:
        return sums
    num0, fill0, ms0, mp0, num1, fill1, ms1, mp1 = sums
    rx = wrap(xc - nodes[j, X], dom.period_x, dom.periodic_x)
    ry = wrap(yc - nodes[j, Y], dom.period_y, dom.periodic_y) if dom.dim == 2 else 0.0
    lj = nodes[j, ELL]
    r2 = rx * rx + ry * ry
    if r2 >= 4.0 * lj * lj:
        return sums
    w = w_cubic(math.sqrt(r2), lj, dom.dim)
    mw = nodes[j, VOL] * w
    if nodes[j, PHASE] == FLUID:
        return num0, fill0, ms0, mp0, num1 + mw, fill1 + mw / hvj, ms1 + mw * nodes[j, SPEED], mp1 + mw * nodes[j, DPB]
    return num0 + mw, fill0 + mw / hvj, ms0 + mw * nodes[j, SPEED], mp0 + mw * nodes[j, DPB], num1, fill1, ms1, mp1


@parallel_kernel
def map_fields(nodes, order, count, flag, f):
    """The map pass's fields of the nodes in cell order (``order[:count]``) into ``f`` (the cell list's
    ``mapped`` buffer, ``(8, rows)``), rows ``x, y, ℓ, m, 1/hv, speed, Δpb, fluid``: ``m`` and ``1/hv`` are 0 for a
    wide node (``flag``; its terms come from the coarse grid) and for ``hv <= 0``, ``fluid`` is 1 on fluid rows,
    so the sums over a range of them need no branch. Returns ``f``."""
    for k in prange(count):
        j = order[k]
        hv = nodes[j, HV]
        ok = flag[j] == 0 and hv > 0.0
        f[0, k] = nodes[j, X]
        f[1, k] = nodes[j, Y]
        f[2, k] = nodes[j, ELL]
        f[3, k] = nodes[j, VOL] if ok else 0.0
        f[4, k] = 1.0 / hv if ok else 0.0
        f[5, k] = nodes[j, SPEED]
        f[6, k] = nodes[j, DPB]
        f[7, k] = 1.0 if nodes[j, PHASE] == FLUID else 0.0
    return f


@pair_function
def _map_range(f, k0, k1, xc, yc, dom, sums):
    """The terms of the cell-ordered nodes ``k0 <= k < k1`` (:func:`map_fields`) at the grid point ``(xc, yc)``
    added to ``sums`` (as :func:`_add_node`), without branches (the kernel is 0 beyond the support), so that the
    loop vectorises (compiled with the pair loops' fastmath subset: the sums may be reassociated)."""
    num0, fill0, ms0, mp0, num1, fill1, ms1, mp1 = sums
    period_x = dom.period_x
    period_y = dom.period_y
    periodic_x = dom.periodic_x
    periodic_y = dom.periodic_y
    dim = dom.dim
    for k in range(k0, k1):
        rx = wrap(xc - f[0, k], period_x, periodic_x)
        ry = wrap(yc - f[1, k], period_y, periodic_y) if dim == 2 else 0.0
        mw = f[3, k] * w_pair(rx * rx + ry * ry, f[2, k], dim)
        m1 = mw * f[7, k]
        m0 = mw - m1
        num0 += m0
        num1 += m1
        fill0 += m0 * f[4, k]
        fill1 += m1 * f[4, k]
        ms0 += m0 * f[5, k]
        ms1 += m1 * f[5, k]
        mp0 += m0 * f[6, k]
        mp1 += m1 * f[6, k]
    return num0, fill0, ms0, mp0, num1, fill1, ms1, mp1


@parallel_kernel
def accumulate(nodes, cl, dom, bed, density, t, arrival_threshold, final, acc):
    """Update the running maxima in ``acc`` with the state at time ``t`` (or, with ``final``, write the
    current height into the deposit layer) at the grid points inside the footprint (``φ >= COVERED``, module
    docstring); points outside are left as they are. ``grids`` are the terrain grids (slope for cos θ). The
    wide nodes (``wide``, ``stepper.build_cell_list``) are taken from their coarse grid, not from the ``kc``
    cells around a point: once per cell, those whose support reaches it. ``cl`` the cell list
    (``records.CellList``, its active flags set by :func:`mark_active_cells`), ``dom`` the plan, ``bed`` the
    terrain (``records.Domain``, ``records.Bed``)."""
    order = cl.order
    start = cl.cells[0]
    active = cl.cells[2]
    ncx = cl.ncx
    ncy = cl.ncy
    kc = cl.k
    ox = cl.ox
    oy = cl.oy
    wx = cl.wx
    wy = cl.wy
    reach = cl.reach
    wide = cl.wide
    periodic_x = dom.periodic_x
    periodic_y = dom.periodic_y
    grids = bed.grids
    gx0 = bed.x0
    gy0 = bed.y0
    gdx = bed.dx
    gdy = bed.dy
    flag = wide[0]
    worder = wide[1]
    wstart = wide[2]
    nwide = int(wide[3][5])
    wox, woy, ww, wncx, wncy = coarse_geometry(wide[3])
    # The wide nodes that reach a cell are listed per cell, in a buffer of that cell's own: a buffer per thread
    # would need numba's thread id, and numba cannot cache a kernel that asks for it. Without wide nodes (most
    # steps of most runs) no cell allocates.
    no_wide = np.empty(1, dtype=np.int64)
    # the nodes' fields in cell order, so that a row of cells is one consecutive run of them
    f = map_fields(nodes, order, cl.count, flag, cl.mapped)
    gny = acc.shape[0]
    gnx = acc.shape[1]
    filt = not (periodic_x or periodic_y)
    for c in prange(ncx * ncy):
        if active[c] == 0:
            continue
        cx = c % ncx
        cy = c // ncx
        xa = ox + cx * wx
        ya = oy + cy * wy
        i_lo = max(int(math.ceil((xa - gx0) / gdx)), 0)
        i_hi = min(int(math.ceil((xa + wx - gx0) / gdx)) - 1, gnx - 1)
        j_lo = max(int(math.ceil((ya - gy0) / gdy)), 0)
        j_hi = min(int(math.ceil((ya + wy - gy0) / gdy)) - 1, gny - 1)
        # the wide nodes whose support reaches this cell, from the coarse cells around it: the cell's grid points
        # then test only those
        near = np.empty(nwide, dtype=np.int64) if nwide > 0 else no_wide
        m = 0
        if nwide > 0:
            qx0 = max(int(math.floor((xa - wox) / ww)) - 1, 0)
            qx1 = min(int(math.floor((xa + wx - wox) / ww)) + 1, wncx - 1)
            qy0 = max(int(math.floor((ya - woy) / ww)) - 1, 0)
            qy1 = min(int(math.floor((ya + wy - woy) / ww)) + 1, wncy - 1)
            for qy in range(qy0, qy1 + 1):
                for qx in range(qx0, qx1 + 1):
                    c2 = qy * wncx + qx
                    for k in range(wstart[c2], wstart[c2 + 1]):
                        j = worder[k]
                        if not far_from_cell(nodes[j, X], nodes[j, Y], cx, cy, ox, oy, wx, wy, 2.0 * nodes[j, ELL]):
                            near[m] = j
                            m += 1
        for gj in range(j_lo, j_hi + 1):
            yc = gy0 + gj * gdy
            for gi in range(i_lo, i_hi + 1):
                xc = gx0 + gi * gdx
                # per phase (a one-phase run has only SOLID rows): Σ mJ WJ, Σ (mJ/hvJ) WJ and the weighted
                # speed and pore pressure
                sums = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
                for oyy in range(-kc, kc + 1):
                    if filt:
                        # a row of cells is one run of the cell-ordered nodes: its cells out of reach trimmed from
                        # both ends (a node reaches 2 ℓ; reach holds growth ℓ with growth >= 1), the rest summed as
                        # one range
                        jy = cy + oyy
                        if jy < 0 or jy >= ncy:
                            continue
                        lo, hi = row_in_reach(xc, yc, cx, jy, kc, ncx, ox, oy, wx, wy, reach, 0.0, 2.0)
                        row = jy * ncx
                        if lo <= hi:
                            sums = _map_range(f, start[row + lo], start[row + hi + 1], xc, yc, dom, sums)
                        continue
                    for oxx in range(-kc, kc + 1):
                        cc = cell_at(cx, cy, oxx, oyy, ncx, ncy, periodic_x, periodic_y)
                        if cc < 0 or start[cc] == start[cc + 1]:
                            continue
                        sums = _map_range(f, start[cc], start[cc + 1], xc, yc, dom, sums)
                for q in range(m):
                    sums = _add_node(nodes, near[q], xc, yc, dom, sums)
                num0, fill0, ms0, mp0, num1, fill1, ms1, mp1 = sums
                # inside the footprint of a phase its height is the Shepard-normalised one; outside, nothing
                hv = 0.0
                mv = 0.0
                ms = 0.0
                mp = 0.0
                if fill0 >= COVERED:
                    hv += num0 / fill0
                    mv += num0
                    ms += ms0
                    mp += mp0
                if fill1 >= COVERED:
                    hv += num1 / fill1
                    mv += num1
                    ms += ms1
                    mp += mp1
                if hv <= 0.0:
                    continue
                zx = grids[gj, gi, 1]
                zy = grids[gj, gi, 2]
                h = hv / math.sqrt(1.0 + zx * zx + zy * zy)
                if final:
                    acc[gj, gi, FINAL_HEIGHT] = h
                    continue
                s = ms / mv
                dpb = mp / mv
                if dpb > acc[gj, gi, MAX_DPB]:
                    acc[gj, gi, MAX_DPB] = dpb
                if h > acc[gj, gi, MAX_HEIGHT]:
                    acc[gj, gi, MAX_HEIGHT] = h
                if s > acc[gj, gi, MAX_SPEED]:
                    acc[gj, gi, MAX_SPEED] = s
                p = density * s * s
                if p > acc[gj, gi, MAX_PRESSURE]:
                    acc[gj, gi, MAX_PRESSURE] = p
                if h >= arrival_threshold and t < acc[gj, gi, ARRIVAL]:
                    acc[gj, gi, ARRIVAL] = t


def to_dataset(acc: np.ndarray, x: np.ndarray, y: np.ndarray, attrs: dict | None = None):
    """The accumulated maps as an ``xarray.Dataset`` on dims ``(y, x)``, every variable with units and
    long_name (CF), scaled to the units of ``OUTPUTS``; arrival time NaN where the flow never arrived."""
    import xarray as xr

    data_vars = {}
    for name, (layer, units, long_name, scale) in OUTPUTS.items():
        values = acc[..., layer] * scale
        if layer == ARRIVAL:
            values = np.where(np.isfinite(values), values, np.nan)
        data_vars[name] = (("y", "x"), values.astype(np.float64), {"units": units, "long_name": long_name})
    ds = xr.Dataset(
        data_vars,
        coords={
            "x": ("x", np.asarray(x, dtype=np.float64), {"units": "m", "long_name": "x coordinate (plan)",
                                                          "axis": "X"}),
            "y": ("y", np.asarray(y, dtype=np.float64), {"units": "m", "long_name": "y coordinate (plan)",
                                                          "axis": "Y"}),
        },
        attrs={"Conventions": "CF-1.8", **(attrs or {})},
    )
    return ds
