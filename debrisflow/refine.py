"""Nodes that split at thin fronts and merge in compressed piles (docs/model.md §8.11).

A node's smoothing length follows its plan share, ``ℓ = κ sqrt(m / hv)`` (§8.4). Where a front thins, the share
grows along the flow while the spacing across it stays the lattice's, and one node ends up carrying a lattice
row's volume over a long stretch of thin flow: the exact solution of a dam break holds a fortieth of that volume
beyond 1 % of its initial height, so no node is there to carry it. Where a pile compresses, ℓ shrinks with the
spacing and the signal-speed step with it (§8.5).

:func:`split_rows` replaces a front node that has grown wider than the release's median ℓ by two daughters of
half its volume along its velocity; :func:`merge_rows` takes flowing nodes of a compressed pile in pairs. Each
keeps volume and momentum exactly; the daughters take free rows between the live block and the waiting inflow
rows (``simulation._build`` keeps them) and fresh IDs (``counters[C_NEXT_ID]``).
"""

from __future__ import annotations

import math

from ._jit import kernel
from .fields import COUNTERS
from .sph import (AX, AY, ALIVE, DPB, DPM, ELL, H, HS, HV, HW, ID, NCOL, PRES, QB, RH, SAT, SPEED, VOL, VX, VY,
                  X, X0, Y, Y0, Z, ZX, ZXX, ZXY, ZY, ZYY, POR)
from .terrain import sample_point

C_SPLITS = COUNTERS["C_SPLITS"].index
C_SPLITS_REFUSED = COUNTERS["C_SPLITS_REFUSED"].index
C_NEXT_ID = COUNTERS["C_NEXT_ID"].index


@kernel
def _on_terrain(bed, x, y, sample):
    sample_point(bed.grids, bed.x0, bed.y0, bed.dx, bed.dy, bed.periodic_x, bed.periodic_y, x, y, sample)
    return sample[6] >= 0.5


@kernel
def _place(nodes, i, x, y, bed, sample):
    """Node ``i`` to plan ``(x, y)`` with the terrain sampled there; False (and nothing written) off the terrain."""
    if not _on_terrain(bed, x, y, sample):
        return False
    nodes[i, X] = x
    nodes[i, Y] = y
    nodes[i, Z] = sample[0]
    nodes[i, ZX] = sample[1]
    nodes[i, ZY] = sample[2]
    nodes[i, ZXX] = sample[3]
    nodes[i, ZXY] = sample[4]
    nodes[i, ZYY] = sample[5]
    return True


@kernel
def split_rows(nodes, listed, n, free_end, par, dim, nbr, nown, bed, cols, sample, counters):
    """Split the live nodes of ``nodes[:listed]`` (the rows the neighbour list ``nbr``, ``nown`` names) that are
    front nodes (none more than ``par.split_ahead ℓ`` ahead along the motion, one behind), wider than
    ``par.split_ell`` (m), thinner than ``par.split_h`` (m) and hold at least ``2 par.split_vol`` (m³), the
    daughters ``± par.split_eps ℓ`` apart (``par`` the ``records.Params``; ``dim`` the plan's dimension), writing
    each second daughter into row ``n, n+1, ...`` below ``free_end`` (the first row
    that is not free); ``bed`` the terrain (``records.Bed``), ``cols`` the pore-pressure columns (each daughter
    keeps the parent's profile), ``sample`` a scratch of 7. Counts the splits, and those refused for want of a
    free row, in ``counters`` (``fields.COUNTERS``); a daughter takes the ID ``counters[C_NEXT_ID]``. Returns
    the new live count."""
    split_ell = par.split_ell
    split_vol = par.split_vol
    split_h = par.split_h
    ahead = par.split_ahead
    eps = par.split_eps
    m = n
    pwp = cols.on
    dp = cols.dp
    col = cols.col
    for i in range(listed):
        if (nodes[i, ALIVE] == 0.0 or nodes[i, ELL] <= split_ell or nodes[i, VOL] < 2.0 * split_vol
                or nodes[i, H] >= split_h):
            continue
        vx = nodes[i, VX]
        vy = nodes[i, VY]
        q = math.sqrt(vx * vx + vy * vy)
        if q == 0.0:
            continue  # a front that does not move does not stretch
        # a front node: no neighbour of its own set stands ahead of it by more than ahead ℓ along its motion, and
        # one at least stands behind it (a node alone is no front: split, its halves would push each other apart)
        reach = ahead * nodes[i, ELL] * q
        front = True
        behind = 0
        for k in range(nown[i]):
            j = nbr[i, k]
            if j != i and nodes[j, ALIVE] != 0.0:
                along = (nodes[j, X] - nodes[i, X]) * vx + (nodes[j, Y] - nodes[i, Y]) * vy
                if along > reach:
                    front = False
                    break
                if along < 0.0:
                    behind += 1
        if not front or behind == 0:
            continue
        if m >= free_end:
            counters[C_SPLITS_REFUSED] += 1.0
            continue
        ux = vx / q
        uy = vy / q
        if dim == 1:
            ux = 1.0 if vx > 0.0 else -1.0  # a flume's nodes stay on its line
            uy = 0.0
        d = eps * nodes[i, ELL]
        xa = nodes[i, X] + d * ux
        ya = nodes[i, Y] + d * uy
        xb = nodes[i, X] - d * ux
        yb = nodes[i, Y] - d * uy
        if not (_on_terrain(bed, xa, ya, sample) and _on_terrain(bed, xb, yb, sample)):
            continue  # a daughter would stand off the terrain: keep the node whole
        for c in range(NCOL):
            nodes[m, c] = nodes[i, c]
        nodes[m, ID] = counters[C_NEXT_ID]
        counters[C_NEXT_ID] += 1.0
        counters[C_SPLITS] += 1.0
        if pwp:
            for z in range(dp.shape[1]):
                dp[m, z] = dp[i, z]
            for r in range(col.shape[0]):
                col[r, m] = col[r, i]
        # the daughter's own record of where it began: the split point (a checkpoint counts it from there)
        nodes[m, X0] = nodes[i, X]
        nodes[m, Y0] = nodes[i, Y]
        half = 0.5 * nodes[i, VOL]
        ell = nodes[i, ELL] / (math.sqrt(2.0) if dim == 2 else 2.0)  # the length of half the plan share
        for k in (i, m):
            nodes[k, VOL] = half
            nodes[k, ELL] = ell
        _place(nodes, m, xa, ya, bed, sample)
        _place(nodes, i, xb, yb, bed, sample)
        m += 1
    return m


#: The fields a merged node takes as the volume-weighted mean of its pair's (the rest are recomputed: position,
#: terrain, smoothing length; or summed: volume).
MEAN_FIELDS = (VX, VY, HV, H, PRES, DPB, SPEED, AX, AY, HS, HW, POR, SAT, DPM, QB)


#: A node merges only while it flows at a Froude number of at least this, ``|v| >= F sqrt(g h)``: a deposit at
#: rest or creeping stays as it is (moving nodes to a pair's centre would shift it; verification case
#: frictional_stop).
MERGE_FROUDE = 0.1


@kernel
def _flowing(nodes, i, g):
    return nodes[i, SPEED] >= MERGE_FROUDE * math.sqrt(g * max(nodes[i, H], 0.0)) and nodes[i, SPEED] > 0.0


@kernel
def merge_rows(nodes, n, nbr, nown, par, dim, bed, sample, taken):
    """Merge pairs of compressed nodes of ``nodes[:n]`` (docs/model.md §8.11): a live node whose
    ``ℓ`` is below ``par.merge_ell`` (m) and that flows (:data:`MERGE_FROUDE`; ``par`` the ``records.Params``)
    takes in its nearest own-phase neighbour on the neighbour list ``nbr``, ``nown`` (the current evaluation's)
    that is compressed and flows too, untouched in this pass, of the same basal law, with the pair's volume at
    most ``par.merge_vol`` (m³). The merged node has the pair's volume and momentum exactly,
    its centre of volume as position (terrain sampled there; a pair whose centre is off the terrain stays
    apart), the volume-weighted means of velocity, heights, pressures and accelerations, and the smoothing length
    of its volume, ``κ sqrt(m / hv)`` within ``[par.ell_min, par.ell_max]``. The other node leaves the run with no volume
    (``ALIVE = VOL = 0``; the next resort drops its row). One-phase runs without pore-pressure columns only (a
    column's profile belongs to its node's height; ``simulation._build``). ``taken`` a scratch of ``n`` flags.
    Returns the number of merges."""
    merge_ell = par.merge_ell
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
            if j == i or taken[j] or nodes[j, ALIVE] == 0.0 or nodes[j, ELL] >= merge_ell or not _flowing(nodes, j, g):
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
        # written from node I so that a pair on one line (a flume) stays on it exactly
        x = nodes[i, X] + wj * (nodes[j, X] - nodes[i, X])
        y = nodes[i, Y] + wj * (nodes[j, Y] - nodes[i, Y])
        if not _place(nodes, i, x, y, bed, sample):
            continue  # the pair's centre is off the terrain: it stays apart
        for c in MEAN_FIELDS:
            nodes[i, c] = wi * nodes[i, c] + wj * nodes[j, c]
        nodes[i, VOL] = m
        hv = max(nodes[i, HV], 1e-9)
        share = m / hv
        ell = kappa * (math.sqrt(share) if dim == 2 else share)
        nodes[i, ELL] = min(max(ell, ell_min), ell_max)
        nodes[j, VOL] = 0.0
        nodes[j, ALIVE] = 0.0
        taken[i] = True
        taken[j] = True
        merged += 1
    return merged


__all__ = ["split_rows", "merge_rows", "MEAN_FIELDS"]
