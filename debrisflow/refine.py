"""Nodes that split at thin fronts and merge in compressed piles (docs/model.md §8.11).

A node's smoothing length follows its plan share, ``ℓ = κ sqrt(m / hv)`` (§8.4). Where a front thins, the share
grows along the flow while the spacing across it stays the lattice's, and one node ends up carrying a lattice
row's volume over a long stretch of thin flow: the exact solution of a dam break holds a fortieth of that volume
beyond 1 % of its initial height, so no node is there to carry it. Where a pile compresses, ℓ shrinks with the
spacing and the signal-speed step with it (§8.5).

:func:`split_rows` replaces a front node that has grown wider than the release's median ℓ by two daughters of
half its volume along its velocity; :func:`merge_rows` takes flowing nodes of a compressed pile in pairs. Each
keeps volume and momentum exactly; the daughters take free rows between the live block and the waiting inflow
rows (``build.build_run`` keeps them) and fresh IDs (``counters.counts[C_NEXT_ID]``).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import inline_kernel, kernel, parallel_kernel, prange
from .fields import COUNTS
from .sph import AX, AY, ALIVE, ELL, H, HV, ID, NCOL, PRES, RH, SPEED, VOL, VX, VY, X, X0, Y, Y0
from .terrain import place_node

C_SPLITS = COUNTS["C_SPLITS"].index
C_SPLITS_REFUSED = COUNTS["C_SPLITS_REFUSED"].index
C_NEXT_ID = COUNTS["C_NEXT_ID"].index


@inline_kernel
def _is_front(nodes, i, nbr, nown, split_ell, split_vol, split_h, ahead):
    """Whether live node ``i`` is a split candidate of :func:`split_rows`: wider than ``split_ell``, holding at
    least ``2 split_vol``, thinner than ``split_h``, moving, no neighbour of its set more than ``ahead ℓ`` ahead
    along its motion and one at least behind it (a node alone is no front: split, its halves would push each other
    apart)."""
    if (nodes[i, ALIVE] == 0.0 or nodes[i, ELL] <= split_ell or nodes[i, VOL] < 2.0 * split_vol
            or nodes[i, H] >= split_h):
        return False
    vx = nodes[i, VX]
    vy = nodes[i, VY]
    q = math.sqrt(vx * vx + vy * vy)
    if q == 0.0:
        return False  # a front that does not move does not stretch
    reach = ahead * nodes[i, ELL] * q
    behind = 0
    for k in range(nown[i]):
        j = nbr[i, k]
        if j != i and nodes[j, ALIVE] != 0.0:
            along = (nodes[j, X] - nodes[i, X]) * vx + (nodes[j, Y] - nodes[i, Y]) * vy
            if along > reach:
                return False
            if along < 0.0:
                behind += 1
    return behind > 0


@parallel_kernel
def _front_flags(nodes, listed, nbr, nown, split_ell, split_vol, split_h, ahead, front, moved):
    """:func:`_is_front` of every row below ``listed`` into ``front``, on all cores, and ``moved`` cleared."""
    for i in prange(listed):
        front[i] = _is_front(nodes, i, nbr, nown, split_ell, split_vol, split_h, ahead)
        moved[i] = False


@inline_kernel
def _neighbour_moved(i, nbr, nown, moved):
    for k in range(nown[i]):
        if moved[nbr[i, k]]:
            return True
    return False


@kernel
def split_rows(nodes, listed, n, free_end, par, nbr, nown, bed, sample, counters, front, moved):
    """Split the live nodes of ``nodes[:listed]`` (the rows the neighbour list ``nbr``, ``nown`` names) that are
    front nodes (none more than ``par.split_ahead ℓ`` ahead along the motion, one behind), wider than
    ``par.split_ell`` (m), thinner than ``par.split_h`` (m) and hold at least ``2 par.split_vol`` (m³), the
    daughters ``± par.split_eps ℓ`` apart (``par`` the ``records.Params``), writing each second daughter into row
    ``n, n+1, ...`` below ``free_end`` (the first row that is not free); ``bed`` the terrain (``records.Bed``),
    ``sample`` a scratch of 7. Runs on the plan, at the 1P level (no pore-pressure columns; ``build.build_run``). Counts the splits, and those refused for want of a
    free row, in ``counters`` (``records.Counters``, ``fields.COUNTS``); a daughter takes the ID
    ``counters.counts[C_NEXT_ID]``. Returns the new live count; ``n`` at once when nothing splits
    (``par.split_ell`` 0).

    The nodes are taken in row order, and a split moves its node, which may change the test of a later one; so
    the test runs first on all cores on the state before any split (``front``, ``moved``: flag scratches of
    ``listed`` rows), and a node is tested again, in order, only when a neighbour of it has split before it in
    this pass: the splits are those of the serial pass."""
    split_ell = par.split_ell
    if split_ell <= 0.0:
        return n
    split_vol = par.split_vol
    split_h = par.split_h
    ahead = par.split_ahead
    eps = par.split_eps
    _front_flags(nodes, listed, nbr, nown, split_ell, split_vol, split_h, ahead, front, moved)
    m = n
    for i in range(listed):
        if m > n and _neighbour_moved(i, nbr, nown, moved):
            if not _is_front(nodes, i, nbr, nown, split_ell, split_vol, split_h, ahead):
                continue
        elif not front[i]:
            continue
        vx = nodes[i, VX]
        vy = nodes[i, VY]
        q = math.sqrt(vx * vx + vy * vy)
        if m >= free_end:
            counters.counts[C_SPLITS_REFUSED] += 1
            continue
        ux = vx / q
        uy = vy / q
        d = eps * nodes[i, ELL]
        x = nodes[i, X]
        y = nodes[i, Y]
        for c in range(NCOL):
            nodes[m, c] = nodes[i, c]
        # both daughters on the terrain, or the node stays whole (place_node writes nothing off it; row m stays free)
        if not (place_node(nodes, m, x + d * ux, y + d * uy, bed, sample)
                and place_node(nodes, i, x - d * ux, y - d * uy, bed, sample)):
            continue
        moved[i] = True
        nodes[m, ID] = counters.counts[C_NEXT_ID]
        counters.counts[C_NEXT_ID] += 1
        counters.counts[C_SPLITS] += 1
        # the daughter's own record of where it began: the split point (a checkpoint counts it from there)
        nodes[m, X0] = x
        nodes[m, Y0] = y
        half = 0.5 * nodes[i, VOL]
        ell = nodes[i, ELL] / math.sqrt(2.0)  # the length of half the plan share
        for k in (i, m):
            nodes[k, VOL] = half
            nodes[k, ELL] = ell
        m += 1
    return m


#: The fields of a 1P node that a merged one takes as the volume-weighted mean of its pair's (the rest are
#: recomputed: position, terrain, smoothing length; summed: volume; or alike in a 1P run).
MEAN_FIELDS = (VX, VY, HV, H, PRES, SPEED, AX, AY)


#: A node merges only while it flows at a Froude number of at least this, ``|v| >= F sqrt(g h)``: a deposit at
#: rest or creeping stays as it is (moving nodes to a pair's centre would shift it; verification case
#: frictional_stop).
MERGE_FROUDE = 0.1


@kernel
def _flowing(nodes, i, g):
    return nodes[i, SPEED] >= MERGE_FROUDE * math.sqrt(g * max(nodes[i, H], 0.0)) and nodes[i, SPEED] > 0.0


@kernel
def merge_rows(nodes, n, nbr, nown, par, bed, sample, taken):
    """Merge pairs of compressed nodes of ``nodes[:n]`` (docs/model.md §8.11): a live node whose
    ``ℓ`` is below ``par.merge_ell`` (m) and that flows (:data:`MERGE_FROUDE`; ``par`` the ``records.Params``)
    takes in its nearest own-phase neighbour on the neighbour list ``nbr``, ``nown`` (the current evaluation's)
    that flows too, untouched in this pass, of the same basal law, with the pair's volume at most
    ``par.merge_vol`` (m³). The neighbour need not be narrow itself: a front's daughter that has run into a deep
    part of the flow is narrow for its small volume among nodes of the release's size, and would otherwise keep
    its short ``ℓ`` (and the run's step) to the end. The merged node has the pair's volume and momentum exactly,
    its centre of volume as position (terrain sampled there; a pair whose centre is off the terrain stays
    apart), the volume-weighted means of velocity, heights, pressures and accelerations, and the smoothing length
    of its volume, ``κ sqrt(m / hv)`` within ``[par.ell_min, par.ell_max]``. The other node leaves the run with no volume
    (``ALIVE = VOL = 0``; the next resort drops its row). On the plan, at the 1P level (``build.build_run``). ``taken`` a scratch of ``n`` flags.
    Returns the number of merges; 0 at once when nothing merges (``par.merge_ell`` 0)."""
    merge_ell = par.merge_ell
    if merge_ell <= 0.0:
        return 0
    max_vol = par.merge_vol
    kappa = par.kappa
    ell_min = par.ell_min
    ell_max = par.ell_max
    g = par.g
    for i in range(n):
        taken[i] = False
    merged = 0
    for i in range(n):
        if taken[i] or nodes[i, ALIVE] == 0.0 or nodes[i, ELL] >= merge_ell or not _flowing(nodes, i, g):
            continue
        best = -1
        best_r2 = 0.0
        for k in range(nown[i]):
            j = nbr[i, k]
            if j == i or taken[j] or nodes[j, ALIVE] == 0.0 or not _flowing(nodes, j, g):
                continue
            if nodes[j, RH] != nodes[i, RH] or nodes[i, VOL] + nodes[j, VOL] > max_vol:
                continue
            rx = nodes[j, X] - nodes[i, X]
            ry = nodes[j, Y] - nodes[i, Y]
            r2 = rx * rx + ry * ry
            if best < 0 or r2 < best_r2:
                best = j
                best_r2 = r2
        if best < 0:
            continue
        j = best
        mi = nodes[i, VOL]
        mj = nodes[j, VOL]
        m = mi + mj
        wi = mi / m
        wj = mj / m
        x = nodes[i, X] + wj * (nodes[j, X] - nodes[i, X])
        y = nodes[i, Y] + wj * (nodes[j, Y] - nodes[i, Y])
        if not place_node(nodes, i, x, y, bed, sample):
            continue  # the pair's centre is off the terrain: it stays apart
        for c in MEAN_FIELDS:
            nodes[i, c] = wi * nodes[i, c] + wj * nodes[j, c]
        nodes[i, VOL] = m
        hv = max(nodes[i, HV], 1e-9)
        nodes[i, ELL] = min(max(kappa * math.sqrt(m / hv), ell_min), ell_max)
        nodes[j, VOL] = 0.0
        nodes[j, ALIVE] = 0.0
        taken[i] = True
        taken[j] = True
        merged += 1
    return merged


def split_reserve(rows: int, numerics) -> int:
    """How many free rows a run keeps for the nodes that split at thin fronts (:func:`split_rows`):
    ``Numerics.split_reserve`` times its rows (release and inflow), none when nothing splits (Python side)."""
    if numerics.split_ratio <= 0.0 or numerics.split_generations == 0:
        return 0
    return int(math.ceil(numerics.split_reserve * rows))


def reserve_rows(rows: np.ndarray, entry: np.ndarray, first: int, reserve: int) -> tuple[np.ndarray, np.ndarray, int]:
    """``reserve`` free rows (ID -1: a daughter takes the next free ID, ``counters.counts[C_NEXT_ID]``) between the live
    block ``rows[:first]`` and the waiting inflow rows, and the entry times and first inflow row moved with them
    (Python side; the rows stay column-major)."""
    if not reserve:
        return rows, entry, first
    spare = np.zeros((reserve, rows.shape[1]))
    spare[:, ID] = -1.0
    rows = np.asfortranarray(np.concatenate([rows[:first], spare, rows[first:]]))
    entry = np.concatenate([entry[:first], np.zeros(reserve), entry[first:]])
    return rows, entry, first + reserve


def refine_limits(rows: np.ndarray, ell_ref: float, numerics, refine: bool = True
                  ) -> tuple[float, float, float, float, float]:
    """The limits of node splitting and merging (docs/model.md §8.11) from the release's rows and median
    smoothing length ``ell_ref`` (m), 0 for what does not happen (nothing without ``refine`` or rows): the
    smoothing length above which a node splits (m; ``split_ratio`` times ``ell_ref``), the least volume a daughter
    may have (m³; the median volume halved ``split_generations`` times), the height below which a node splits (m;
    ``split_height`` times the median), the smoothing length below which a node may merge (m; ``merge_ratio``
    times ``ell_ref``) and the largest volume a merged node may have (m³; ``merge_volume`` times the median
    volume). Python side; the kernels read them from ``records.Params``."""
    split = merge = (0.0, 0.0)
    split_h = 0.0
    if not refine or rows.shape[0] == 0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    vol = float(np.median(rows[:, VOL]))
    if numerics.split_ratio > 0.0 and numerics.split_generations > 0:
        split = (numerics.split_ratio * ell_ref, vol * 0.5 ** numerics.split_generations)
        split_h = numerics.split_height * float(np.median(rows[:, H]))
    if numerics.merge_ratio > 0.0:
        merge = (numerics.merge_ratio * ell_ref, numerics.merge_volume * vol)
    return split[0], split[1], split_h, merge[0], merge[1]


__all__ = ["split_rows", "merge_rows", "MEAN_FIELDS", "split_reserve", "reserve_rows", "refine_limits"]
