"""The neighbour list (debrisflow.neighbours.neighbour_list) against a brute-force search: every pair within the
list's support is in it, nothing else is, the phases are split and the cell walk's order is kept; the branch-free
kernel of the vectorised pair loops against the cubic spline."""

import numpy as np
import pytest

from debrisflow import stepper
from debrisflow.neighbours import new_wide
from debrisflow.records import Domain, Lists, empty_cell_list, row_buffers
from debrisflow.sph import ALIVE, ELL, FLUID, NCOL, PHASE, SOLID, X, Y, dw_cubic, dw_pair, w_cubic, w_pair


def _rows(n, seed, *, two_phase, box=12.0):
    rng = np.random.default_rng(seed)
    rows = np.zeros((n, NCOL))
    rows[:, X] = rng.uniform(0.0, box, n)
    rows[:, Y] = rng.uniform(0.0, box, n)
    rows[:, ELL] = rng.uniform(0.4, 0.9, n)  # a spread of smoothing lengths, as at a thin front
    rows[:, ALIVE] = 1.0
    rows[rng.uniform(size=n) < 0.1, ALIVE] = 0.0  # removed nodes take no part
    rows[:, PHASE] = np.where(rng.uniform(size=n) < 0.5, SOLID, FLUID) if two_phase else SOLID
    return rows


def _lists(rows, *, periodic=False, box=12.0):
    n = rows.shape[0]
    dom = Domain(periodic, periodic, 0.0, 0.0, box, box, 2)
    rows_buffers = row_buffers(n)
    cell_of, order = rows_buffers[:2]
    cl = empty_cell_list(np.zeros((3, 16), np.int64), np.zeros(16), new_wide(n), rows_buffers)
    lists = Lists(np.empty((n, 0), np.int32), np.zeros(n, np.int32), np.zeros(n, np.int32))
    count, ncx, ncy, nbr, nown, noth = stepper.neighbour_rows(rows, n, dom, cl, lists)
    width = nbr.shape[1]
    own = [[int(j) for j in nbr[i, :nown[i]]] for i in range(n)]
    other = [[int(j) for j in nbr[i, width - 1 - np.arange(noth[i])]] for i in range(n)]  # from the row's end back
    return own, other, order[:count], cell_of, ncx, ncy


def _walk_key(ci, cj, rank, ncx, ncy, periodic):
    dx = cj % ncx - ci % ncx
    dy = cj // ncx - ci // ncx
    if periodic:  # one cell around, wrapped
        dx = (dx + 1) % ncx - 1
        dy = (dy + 1) % ncy - 1
    return dy, dx, rank


@pytest.mark.parametrize("two_phase,periodic", [(False, False), (True, False), (True, True)])
def test_list_holds_exactly_the_pairs_in_its_support_split_by_phase_in_cell_order(two_phase, periodic):
    box = 12.0
    rows = _rows(600, 3, two_phase=two_phase, box=box)
    own, other, order, cell_of, ncx, ncy = _lists(rows, periodic=periodic, box=box)
    rank = np.empty(rows.shape[0], np.int64)
    rank[order] = np.arange(order.size)
    alive = rows[:, ALIVE] != 0.0
    for i in range(rows.shape[0]):
        if not alive[i]:
            assert own[i] == [] and other[i] == []
            continue
        d = rows[:, [X, Y]] - rows[i, [X, Y]]
        if periodic:
            d -= box * np.floor(d / box + 0.5)
        r = np.hypot(d[:, 0], d[:, 1])
        cut = stepper.ELL_GROWTH * (rows[i, ELL] + rows[:, ELL])
        near = alive & (r < cut)
        same = rows[:, PHASE] == rows[i, PHASE]
        assert sorted(own[i]) == list(np.flatnonzero(near & same))
        assert sorted(other[i]) == list(np.flatnonzero(near & ~same))
        assert i in own[i]  # a node is its own neighbour (the height sums count it)
        # the cell walk's order: row of cells, then column, around the node's cell; within a cell, the sort's
        for lst in (own[i], other[i]):
            assert lst == sorted(lst, key=lambda j: _walk_key(cell_of[i], cell_of[j], rank[j], ncx, ncy, periodic))
    if two_phase:
        assert sum(map(len, other)) > 1000  # the other set was listed at all


def test_list_widens_when_a_node_has_more_neighbours_than_its_row():
    rows = _rows(400, 5, two_phase=False, box=4.0)  # crowded: ~100 neighbours a node
    own, _, _, _, _, _ = _lists(rows, box=4.0)
    assert max(map(len, own)) > 60


@pytest.mark.parametrize("dim", [1, 2])
def test_branch_free_kernel_matches_the_cubic_spline(dim):
    ell = 0.7
    for r in np.linspace(0.0, 2.5 * ell, 401):
        assert w_pair(r * r, ell, dim) == pytest.approx(w_cubic(r, ell, dim), rel=1e-12, abs=1e-15)
        assert dw_pair(r, ell, dim) == pytest.approx(dw_cubic(r, ell, dim), rel=1e-12, abs=1e-15)
    assert w_pair((2.0 * ell) ** 2, ell, dim) == 0.0


@pytest.mark.parametrize("two_phase", [False, True])
def test_wide_nodes_are_listed_both_ways_without_widening_the_walk(two_phase):
    """Nodes with ℓ over neighbours.WIDE times the mean (a thin front's, or one alone) find their pairs
    from their own side and hand them to the others: the list still holds exactly the pairs in support."""
    box = 30.0
    rows = _rows(900, 7, two_phase=two_phase, box=box)
    rng = np.random.default_rng(11)
    wide = rng.uniform(size=rows.shape[0]) < 0.03
    rows[wide, ELL] = rng.uniform(3.0, 8.0, wide.sum())  # up to ~12x the mean: ℓ grown at a thinning edge
    own, other, order, cell_of, ncx, ncy = _lists(rows, box=box)
    lmean = rows[rows[:, ALIVE] != 0.0, ELL].mean()
    assert (rows[wide & (rows[:, ALIVE] != 0.0), ELL] > 2.0 * lmean).sum() > 10
    alive = rows[:, ALIVE] != 0.0
    for i in range(rows.shape[0]):
        if not alive[i]:
            continue
        r = np.hypot(*(rows[:, [X, Y]] - rows[i, [X, Y]]).T)
        near = alive & (r < stepper.ELL_GROWTH * (rows[i, ELL] + rows[:, ELL]))
        same = rows[:, PHASE] == rows[i, PHASE]
        assert sorted(own[i]) == list(np.flatnonzero(near & same))
        assert sorted(other[i]) == list(np.flatnonzero(near & ~same))
    # a node with a small ℓ still walks 5 x 5 cells: the cells are sized by the mean, not the widest node
    assert ncx > box / (2 * stepper.ELL_GROWTH * 8.0) * 2
