"""Cell-list neighbour search (docs/model.md §8).

Nodes are binned into square cells at least one kernel support (``2 ℓmax``) wide over the bounding box of the
live nodes, by a counting sort: ``order[start[c]:start[c + 1]]`` are the nodes of cell ``c``. The cells are sized by the
*mean* support, and a node looks ``k`` cells around its own, where ``k`` covers the supports up to ``WIDE`` times
the mean; a cell is skipped when even its nearest point lies beyond the node's reach (its own support plus the
largest support in that cell, kept in ``reach``). Nodes with a longer ℓ — a thinning front's, or one alone on the
plan, whose ℓ grows towards ``Numerics.smoothing_growth`` times the release's — are *wide*: they walk the cells as
far as their own support needs, meet each other on a coarse grid of their own, and hand each pair they find to the
other node's row (:func:`add_wide_pairs`). So the few nodes with a wide support do not make every node scan a wide
neighbourhood (with the widest setting ``k`` a Kot run took ten times as long). Periodic directions keep cells one
largest support wide, ``k = 1`` and no wide nodes. The list is rebuilt every step (it costs one pass over the
nodes); every few steps the node rows themselves are permuted into cell order (``permute_rows``) so that the
neighbours of a node sit close in memory.

A periodic direction spans the whole period with a whole number of cells (at least three, so that the 3 x 3 block
never holds a cell twice), and cell indices wrap.

The SPH passes do not walk the cells themselves: once per evaluation :func:`neighbour_list` walks them and keeps,
per node, the nodes within ``G (ℓI + ℓJ)`` (``G`` the smoothing length's largest growth in one evaluation, so the
list still holds every pair after the evaluation grows ``ℓ``), split by phase: row ``i`` of ``nbr`` holds the
node's own set in ``nbr[i, :nown[i]]`` and the other set from the row's end backwards,
``nbr[i, width - 1 - b]`` for ``b < noth[i]``. Both keep the cell walk's order, so a pass summing over the list
adds the same terms in the same order as a pass over the cells would; each pass keeps its own exact support test.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel, parallel_kernel, prange
from .records import Lists


@kernel
def cell_grid(xs, ys, alive, n, support, margin, periodic_x, periodic_y, px0, py0, period_x, period_y):
    """Geometry of the cell grid: ``(ox, oy, wx, wy, ncx, ncy)`` — origin, cell widths, counts — over the
    bounding box :func:`live_box` gives.

    Non-periodic directions cover the live nodes' bounding box plus ``margin`` empty cells on each side (grid
    points just beyond the outermost nodes are in reach); periodic ones cover the period exactly.
    """
    xmin, xmax, ymin, ymax = live_box(xs, ys, alive, n)
    return grid_over(xmin, xmax, ymin, ymax, support, margin, periodic_x, periodic_y, px0, py0, period_x,
                     period_y)


@parallel_kernel
def live_box(xs, ys, alive, n):
    """The bounding box ``(xmin, xmax, ymin, ymax)`` of the nodes with ``alive[i]`` non-zero (all zero when there
    is none). Minima and maxima are exact in any order, so the parallel reduction gives the serial loop's box."""
    xmin = np.inf
    xmax = -np.inf
    ymin = np.inf
    ymax = -np.inf
    for i in prange(n):
        if alive[i]:
            xmin = min(xmin, xs[i])
            xmax = max(xmax, xs[i])
            ymin = min(ymin, ys[i])
            ymax = max(ymax, ys[i])
    if xmin > xmax:  # no live node
        return 0.0, 0.0, 0.0, 0.0
    return xmin, xmax, ymin, ymax


@kernel
def grid_over(xmin, xmax, ymin, ymax, support, margin, periodic_x, periodic_y, px0, py0, period_x, period_y):
    """:func:`cell_grid` for a given box."""
    if periodic_x:
        ncx = max(int(np.floor(period_x / support)), 3)
        ox = px0
        wx = period_x / ncx
    else:
        ncx = int(np.floor((xmax - xmin) / support)) + 1 + 2 * margin
        ox = xmin - margin * support
        wx = support
    if periodic_y:
        ncy = max(int(np.floor(period_y / support)), 3)
        oy = py0
        wy = period_y / ncy
    else:
        ncy = int(np.floor((ymax - ymin) / support)) + 1 + 2 * margin
        oy = ymin - margin * support
        wy = support
    return ox, oy, wx, wy, ncx, ncy


@kernel
def cell_index(x, y, ox, oy, wx, wy, ncx, ncy):
    cx = int(np.floor((x - ox) / wx))
    cy = int(np.floor((y - oy) / wy))
    # Round-off at the top edge of a non-periodic box, or a coordinate a hair past a wrapped period.
    cx = min(max(cx, 0), ncx - 1)
    cy = min(max(cy, 0), ncy - 1)
    return cx, cy


@kernel
def build_cells(xs, ys, alive, n, ox, oy, wx, wy, ncx, ncy, cell_of, start, cursor, order):
    """Counting sort of the live nodes into cells. ``start`` and ``cursor`` need ``ncx*ncy + 1`` entries,
    ``order`` ``n``. Returns the number of live nodes placed (``order[:count]``)."""
    ncell = ncx * ncy
    for c in range(ncell + 1):
        start[c] = 0
    count_cells(xs, ys, alive, 0, n, ox, oy, wx, wy, ncx, ncy, cell_of, start)
    for c in range(ncell):
        start[c + 1] += start[c]
    for c in range(ncell):
        cursor[c] = start[c]
    fill_cells(cell_of, 0, n, cursor, order)
    return start[ncell]


@kernel
def count_cells(xs, ys, alive, lo, hi, ox, oy, wx, wy, ncx, ncy, cell_of, counts):
    """The cells of the rows ``lo <= i < hi`` into ``cell_of`` (-1 for a removed node), counted into
    ``counts[c + 1]``."""
    for i in range(lo, hi):
        if alive[i]:
            cx, cy = cell_index(xs[i], ys[i], ox, oy, wx, wy, ncx, ncy)
            c = cy * ncx + cx
            cell_of[i] = c
            counts[c + 1] += 1
        else:
            cell_of[i] = -1


@kernel
def fill_cells(cell_of, lo, hi, cursor, order):
    """The rows ``lo <= i < hi`` into their cells' next slots of ``order`` (``cursor[c]``, advanced)."""
    for i in range(lo, hi):
        c = cell_of[i]
        if c >= 0:
            order[cursor[c]] = i
            cursor[c] += 1


@parallel_kernel
def bin_cells(xs, ys, alive, n, ox, oy, wx, wy, ncx, ncy, cell_of, cells, order):
    """:func:`build_cells` on both cores: the rows are binned in two halves at once, each counting its nodes per
    cell, and each half then writes its nodes to their cells' slots, the first half's before the second's, so
    every cell lists its nodes in row order exactly as the serial sort does (the neighbour list, and so every sum
    over it, keeps its order). ``cells`` (``records.CellList.cells``, at least ``ncx*ncy + 1`` columns): row 0
    receives the starts; rows 1 and 2 are the halves' counts and slot cursors (row 2, the map pass's active
    flags, is free until ``maps.mark_active_cells`` sets it). Returns the number of live nodes placed."""
    ncell = ncx * ncy
    start = cells[0]
    second = cells[1]
    first = cells[2]
    for c in prange(ncell + 1):
        start[c] = 0
        second[c] = 0
    half = (n + 1) // 2
    for part in prange(2):
        lo, hi = (0, half) if part == 0 else (half, n)
        count_cells(xs, ys, alive, lo, hi, ox, oy, wx, wy, ncx, ncy, cell_of, start if part == 0 else second)
    run = 0
    for c in range(ncell):
        a = start[c + 1]  # read before the next cell's start overwrites it
        b = second[c + 1]
        start[c] = run
        first[c] = run
        second[c] = run + a
        run += a + b
    start[ncell] = run
    for part in prange(2):
        lo, hi = (0, half) if part == 0 else (half, n)
        fill_cells(cell_of, lo, hi, first if part == 0 else second, order)
    return run


@parallel_kernel
def cell_reach(order, start, ells, ncell, growth, reach):
    """``reach[c]``: the largest ``growth * ℓ`` of the nodes in cell ``c`` (``order[start[c]:start[c + 1]]``;
    0 for an empty cell)."""
    for c in prange(ncell):
        r = 0.0
        for k in range(start[c], start[c + 1]):
            v = growth * ells[order[k]]
            if v > r:
                r = v
        reach[c] = r


@kernel
def cell_at(cx, cy, ox, oy, ncx, ncy, periodic_x, periodic_y):
    """Index of the cell offset by (ox, oy) from cell (cx, cy), wrapped in periodic directions; -1 when it
    falls outside the grid."""
    jx = cx + ox
    jy = cy + oy
    if periodic_x:
        jx = (jx + ncx) % ncx
    elif jx < 0 or jx >= ncx:
        return -1
    if periodic_y:
        jy = (jy + ncy) % ncy
    elif jy < 0 or jy >= ncy:
        return -1
    return jy * ncx + jx


@kernel
def far_from_cell(x, y, cx, cy, ox, oy, wx, wy, dist):
    """True if the point (x, y) is at least ``dist`` from every point of cell (cx, cy)."""
    x0 = ox + cx * wx
    y0 = oy + cy * wy
    ddx = x0 - x if x < x0 else (x - x0 - wx if x > x0 + wx else 0.0)
    ddy = y0 - y if y < y0 else (y - y0 - wy if y > y0 + wy else 0.0)
    return ddx * ddx + ddy * ddy >= dist * dist


@kernel
def row_in_reach(x, y, cx, jy, k, ncx, ox, oy, wx, wy, reach, own, scale):
    """The cells ``lo..hi`` of row ``jy`` within ``k`` columns of ``cx``, with those out of reach of the point
    ``(x, y)`` trimmed from both ends: a cell is out of reach when its nearest point is at least ``own + scale
    reach[cell]`` away (m). On a bounded grid the cells of a row are one run of the cell order, so the range is
    scanned as one (an inner cell out of reach only adds terms that fail the support test). ``hi < lo`` when no
    cell is in reach."""
    lo = max(cx - k, 0)
    hi = min(cx + k, ncx - 1)
    row = jy * ncx
    while lo <= hi and far_from_cell(x, y, lo, jy, ox, oy, wx, wy, own + scale * reach[row + lo]):
        lo += 1
    while hi >= lo and far_from_cell(x, y, hi, jy, ox, oy, wx, wy, own + scale * reach[row + hi]):
        hi -= 1
    return lo, hi


@kernel
def wrap(d, period, periodic):
    """Minimum-image separation along a periodic direction."""
    if periodic:
        return d - period * math.floor(d / period + 0.5)
    return d


WIDE = 2.0
"""A node whose smoothing length exceeds ``WIDE`` times the mean over the live nodes is *wide*: the cells are
sized for the others, and a wide node's pairs are found from its own side (``fill_pairs``, ``add_wide_pairs``).
Thin fronts and nodes alone on the plan are wide; with 2 the others walk 5 x 5 cells."""

# The list's support is ``G (ℓI + ℓJ)`` stretched by this much, so that round-off in a pass's own test
# ``r² < (ℓI' + ℓJ')²`` (ℓ' ≤ G ℓ after the evaluation's growth) can never reach a pair the list left out.
LIST_SLACK = 1.0 + 1e-9


@kernel
def new_wide(n):
    """Work arrays of the wide set for up to ``n`` rows, made once per run and filled by each cell list
    (``stepper.build_cell_list``): ``(flag, worder, wstart, geometry, wcell, wcursor, extra)`` — a 0/1 flag per
    node, the wide nodes in coarse-cell order, the coarse cells' starts, the coarse grid's ``(ox, oy, width, ncx,
    ncy, count, ℓ_max, WIDE ℓ_mean)``, and scratch for the sort and for :func:`add_wide_pairs`."""
    return (np.zeros(n, dtype=np.int64), np.empty(n, dtype=np.int64), np.zeros(2, dtype=np.int64), np.zeros(8),
            np.empty(n, dtype=np.int64), np.empty(2, dtype=np.int64), np.empty(n, dtype=np.int64))


@kernel
def coarse_geometry(wgeo):
    """The wide nodes' coarse grid from its geometry row: ``(ox, oy, width, ncx, ncy)``."""
    return wgeo[0], wgeo[1], wgeo[2], int(wgeo[3]), int(wgeo[4])


@kernel
def coarse_cell(x, y, ox, oy, width, ncx, ncy):
    """The coarse cell ``(cx, cy)`` holding the point (x, y), clamped to the grid."""
    return (min(max(int(math.floor((x - ox) / width)), 0), ncx - 1),
            min(max(int(math.floor((y - oy) / width)), 0), ncy - 1))


@kernel
def _listed(nbr, i, j, a, b, width, same):
    """Node ``j`` into row ``i``: its own phase (``same``) at the front, the other from the back, while the row
    has room; returns the row's new counts ``(a, b)`` (they keep counting past its width)."""
    if a + b < width:
        if same:
            nbr[i, a] = j
        else:
            nbr[i, width - 1 - b] = j
    if same:
        return a + 1, b
    return a, b + 1


@parallel_kernel
def cell_ordered(xs, ys, ells, phase, wide_flag, order, count, out):
    """The walk's per-candidate fields in cell order (``order[:count]``) into ``out = (x, y, ℓ, phase, wide
    flag)`` (the cell list's ``walk`` buffers, a row per node row), so that the candidates of a row of cells are
    read from consecutive memory rather than through the cell order (measured, on row-major rows: the walk 0.82x
    with the copies and the branch-free store, 1P at 10⁵ nodes). Returns ``out``."""
    sx = out[0]
    sy = out[1]
    sl = out[2]
    sp = out[3]
    sw = out[4]
    for k in prange(count):
        j = order[k]
        sx[k] = xs[j]
        sy[k] = ys[j]
        sl[k] = ells[j]
        sp[k] = phase[j]
        sw[k] = wide_flag[j]
    return out


@kernel
def _scan(nbr, i, xi, yi, li, pi_, k0, k1, fields, order, a, b, growth, dom):
    """The candidates ``k0 <= k < k1`` (cell order; ``fields`` from :func:`cell_ordered`) of node ``i`` at
    ``(xi, yi)``, ``ℓ = li``, phase ``pi_``, into its row of ``nbr``; returns the new counts ``(a, b)``."""
    sx = fields[0]
    sy = fields[1]
    sl = fields[2]
    sp = fields[3]
    sw = fields[4]
    width = nbr.shape[1]
    for k in range(k0, k1):
        if sw[k] != 0:
            continue
        rx = wrap(xi - sx[k], dom.period_x, dom.periodic_x)
        ry = wrap(yi - sy[k], dom.period_y, dom.periodic_y)
        cut = growth * LIST_SLACK * (li + sl[k])
        # branch-free: the candidate goes into the next free slot of its part whether or not it is in reach, and
        # the count moves on only if it is; about a third of the candidates pass, and mispredicting that test cost
        # more than the store
        same = sp[k] == pi_
        if a + b < width:
            nbr[i, a if same else width - 1 - b] = order[k]
        inside = rx * rx + ry * ry < cut * cut
        a += 1 if (inside and same) else 0
        b += 1 if (inside and not same) else 0
    return a, b


@parallel_kernel
def fill_pairs(xs, ys, ells, phase, alive, n, cl, growth, dom, lists, fields):
    """The one walk over the cells: per live node ``i`` the nodes ``j`` (itself included) with
    ``r_IJ < G (ℓI + ℓJ)``, ``G = growth``, in cell-walk order, own phase from the front of ``nbr[i]``, the other
    phase from its back (module docstring). ``nown[i] + noth[i]`` may exceed the row's width: then only the
    counts are right and the caller widens ``nbr`` and walks again.

    Every node walks the cells for the nodes that are not wide (``wide``, ``stepper.build_cell_list``): ``kc``
    cells around its own, or as many as a wide node's own support needs with the widest of those (``ℓ <=
    WIDE ℓ_mean``); the wide nodes there are skipped. A wide node then takes the other wide ones from their coarse
    grid (3 x 3 of its cells, each two of the widest supports wide); the others get their wide neighbours from
    :func:`add_wide_pairs`. ``cl`` the cell list (``records.CellList``), ``dom`` the plan (``records.Domain``),
    ``lists`` the list to fill (``records.Lists``), ``fields`` the candidates' fields in cell order
    (:func:`cell_ordered`).

    On a bounded grid a row of cells is one run of the cell-ordered candidates: the row's cells out of reach are
    trimmed from both its ends and the rest scanned as one range (an inner cell out of reach only adds
    candidates that fail the test; the list keeps the cell-walk order)."""
    order = cl.order
    start = cl.cells[0]
    cell_of = cl.cell_of
    ncx = cl.ncx
    ncy = cl.ncy
    kc = cl.k
    ox = cl.ox
    oy = cl.oy
    wx = cl.wx
    wy = cl.wy
    reach = cl.reach
    periodic_x = dom.periodic_x
    periodic_y = dom.periodic_y
    nbr = lists.nbr
    nown = lists.nown
    noth = lists.noth
    wide = cl.wide
    wide_flag = wide[0]
    worder = wide[1]
    wstart = wide[2]
    split = wide[3][7]
    wox, woy, ww, wncx, wncy = coarse_geometry(wide[3])
    width = nbr.shape[1]
    filt = not (periodic_x or periodic_y)
    for i in prange(n):
        a = 0
        b = 0
        if alive[i] != 0.0:
            xi = xs[i]
            yi = ys[i]
            li = ells[i]
            pi_ = phase[i]
            c = cell_of[i]
            cx = c % ncx
            cy = c // ncx
            own = growth * li
            wide_i = wide_flag[i] != 0
            ki = kc
            if wide_i:
                ki = max(kc, int(math.ceil(growth * LIST_SLACK * (li + split) / min(wx, wy))))
            if filt:
                for dy_ in range(-ki, ki + 1):
                    jy = cy + dy_
                    if jy < 0 or jy >= ncy:
                        continue
                    lo, hi = row_in_reach(xi, yi, cx, jy, ki, ncx, ox, oy, wx, wy, reach, own, 1.0)
                    row = jy * ncx
                    if lo <= hi:
                        a, b = _scan(nbr, i, xi, yi, li, pi_, start[row + lo], start[row + hi + 1], fields, order,
                                     a, b, growth, dom)
            else:
                for dy_ in range(-ki, ki + 1):
                    for dx_ in range(-ki, ki + 1):
                        cc = cell_at(cx, cy, dx_, dy_, ncx, ncy, periodic_x, periodic_y)
                        if cc < 0 or start[cc] == start[cc + 1]:
                            continue
                        a, b = _scan(nbr, i, xi, yi, li, pi_, start[cc], start[cc + 1], fields, order, a, b,
                                     growth, dom)
            if wide_i:
                wcx, wcy = coarse_cell(xi, yi, wox, woy, ww, wncx, wncy)
                for qy in range(max(wcy - 1, 0), min(wcy + 2, wncy)):
                    for qx in range(max(wcx - 1, 0), min(wcx + 2, wncx)):
                        c2 = qy * wncx + qx
                        for k in range(wstart[c2], wstart[c2 + 1]):
                            j = worder[k]
                            rx = xi - xs[j]
                            ry = yi - ys[j]
                            cut = growth * LIST_SLACK * (li + ells[j])
                            if rx * rx + ry * ry >= cut * cut:
                                continue
                            a, b = _listed(nbr, i, j, a, b, width, phase[j] == pi_)
        nown[i] = a
        noth[i] = b


@kernel
def add_wide_pairs(phase, n, nbr, nown, noth, wide_flag, extra, write):
    """Give every node that a wide node ``j`` lists (:func:`fill_pairs`) ``j`` in its own row, in the order of
    ``j``: own phase appended to the front part, other phase to the back part. With ``write`` false only counts
    the additions into ``extra`` (the caller then sizes the rows); serial, the wide nodes are few."""
    width = nbr.shape[1]
    for i in range(n):
        extra[i] = 0
    for j in range(n):
        if wide_flag[j] == 0:
            continue
        for q in range(nown[j] + noth[j]):
            i = nbr[j, q] if q < nown[j] else nbr[j, width - 1 - (q - nown[j])]
            if wide_flag[i] != 0:
                continue  # a wide node found the other itself
            if not write:
                extra[i] += 1
            elif phase[i] == phase[j]:
                nbr[i, nown[i]] = j
                nown[i] += 1
            else:
                nbr[i, width - 1 - noth[i]] = j
                noth[i] += 1


@kernel
def neighbour_list(xs, ys, ells, phase, alive, n, cl, growth, dom, lists):
    """Fill the neighbour list ``lists`` (``records.Lists``) of the cell list ``cl`` (:func:`fill_pairs`, then
    :func:`add_wide_pairs` when nodes are wide); returns the list, its rows widened (and walked again) when a
    node has more neighbours than its row holds. Sized by the walk's own counts, with an eighth to spare, so a
    chunk reallocates it rarely."""
    wide = cl.wide
    wide_flag = wide[0]
    nwide = int(wide[3][5])
    nbr = lists.nbr
    nown = lists.nown
    noth = lists.noth
    fields = cell_ordered(xs, ys, ells, phase, wide_flag, cl.order, cl.count, cl.walk)
    fill_pairs(xs, ys, ells, phase, alive, n, cl, growth, dom, lists, fields)
    need = 0
    for i in range(n):
        m = nown[i] + noth[i]
        if m > need:
            need = m
    if need > nbr.shape[1] or nbr.shape[0] < n:
        # as many rows as given (at least n): a run with inflow sizes them for the nodes still to enter, and the
        # first walk writes rows up to n before it can widen them
        nbr = np.empty((max(n, nbr.shape[0]), need + need // 8 + 4), dtype=np.int32)
        lists = Lists(nbr, nown, noth)
        fill_pairs(xs, ys, ells, phase, alive, n, cl, growth, dom, lists, fields)
    if nwide > 0:
        extra = wide[6]
        add_wide_pairs(phase, n, nbr, nown, noth, wide_flag, extra, False)
        need = 0
        for i in range(n):
            m = nown[i] + noth[i] + extra[i]
            if m > need:
                need = m
        if need > nbr.shape[1]:
            nbr = np.empty((n, need + need // 8 + 4), dtype=np.int32)
            lists = Lists(nbr, nown, noth)
            fill_pairs(xs, ys, ells, phase, alive, n, cl, growth, dom, lists, fields)
        add_wide_pairs(phase, n, nbr, nown, noth, wide_flag, extra, True)
    return lists


@parallel_kernel
def permute_rows(a, order, count, scratch):
    """Reorder the rows of ``a`` so that row ``k`` becomes old row ``order[k]`` for ``k < count``
    (``scratch`` at least as large as ``a``'s first ``count`` rows)."""
    m = a.shape[1]
    for k in prange(count):
        src = order[k]
        for q in range(m):
            scratch[k, q] = a[src, q]
    for k in prange(count):
        for q in range(m):
            a[k, q] = scratch[k, q]
