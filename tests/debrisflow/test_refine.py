"""Node splitting at thin fronts and merging in compressed piles (debrisflow.refine, docs/model.md §8.11): each
operation keeps volume and momentum exactly, and a run that splits and merges keeps its volume books."""

import math

import numpy as np
import pytest

from debrisflow import Material, NodeSet, Numerics, Output, Rheology, Stopping, Terrain, simulate
from debrisflow.errors import InputError
from debrisflow.records import Counters, Params
from debrisflow.refine import C_NEXT_ID, C_SPLITS, C_SPLITS_REFUSED, merge_rows, split_rows
from debrisflow.sph import ALIVE, AX, ELL, H, HV, ID, NCOL, SPEED, VOL, VX, VY, X, Y
from debrisflow.stepper import NCOUNT, NTOTAL


def _bed(terrain):
    return terrain.bed_record()


def _rows(points, *, ell, vol, v=(3.0, 0.0), cap=8):
    rows = np.zeros((cap, NCOL))
    for k, (x, y) in enumerate(points):
        rows[k, X], rows[k, Y] = x, y
        rows[k, VX], rows[k, VY] = v
        rows[k, SPEED] = math.hypot(*v)
        rows[k, VOL] = vol
        rows[k, HV] = rows[k, H] = 0.1
        rows[k, ELL] = ell
        rows[k, ALIVE] = 1.0
        rows[k, ID] = k
    return rows


def _list(rows, n):
    """Every live pair as the neighbour list would hold it (all nodes within reach of each other here)."""
    nbr = np.zeros((rows.shape[0], n), dtype=np.int32)
    nown = np.zeros(rows.shape[0], dtype=np.int32)
    for i in range(n):
        others = [j for j in range(n) if j != i]
        nbr[i, :len(others)] = others
        nown[i] = len(others)
    return nbr, nown


PLANE = Terrain.inclined_plane(slope_deg=20.0, length=60.0, width=20.0, spacing=0.5, x0=0.0, y0=-10.0)


def _par(**kw):
    base = dict(g=9.81, cfl=0.3, crossing=0.5, kappa=1.2, ell_min=0.1, ell_max=100.0, normalise=True,
                resort_interval=10, max_dt=1.0, alpha=0.1, stop_at_rest=False, ke_fraction=0.0, split_ell=1.0,
                split_vol=1e-3, split_h=1.0, split_ahead=0.5, split_eps=0.25, merge_ell=1.0, merge_vol=10.0)
    return Params(**(base | kw))


def _split(rows, n, free_end):
    counters = Counters(np.zeros(NTOTAL), np.zeros(NCOUNT, dtype=np.int64))
    counters.counts[C_NEXT_ID] = 100
    nbr, nown = _list(rows, n)
    m = split_rows(rows, n, n, free_end, _par(), nbr, nown, _bed(PLANE), np.empty(7), counters,
                   np.zeros(n, dtype=np.bool_), np.zeros(n, dtype=np.bool_))
    return m, counters


def test_a_wide_front_node_splits_in_two_along_its_motion_with_volume_and_momentum_kept():
    v = (3.0, 4.0)
    # the front node and one behind it (0.6, 0.8 is the direction of motion), narrower, that does not split
    rows = _rows([(20.0, 0.0), (19.4, -0.8)], ell=2.0, vol=0.8, v=v)
    rows[1, ELL] = 0.5
    before = rows[0].copy()
    m, counters = _split(rows, 2, 8)
    assert m == 3 and counters.counts[C_SPLITS] == 1 and counters.counts[C_NEXT_ID] == 101
    a, b = rows[0], rows[2]
    assert a[VOL] + b[VOL] == before[VOL]
    for c in (VX, VY):
        assert a[VOL] * a[c] + b[VOL] * b[c] == pytest.approx(before[VOL] * before[c], rel=1e-15)
    # the centre of volume stays, the daughters stand ± ε ℓ apart along the velocity
    assert 0.5 * (a[X] + b[X]) == pytest.approx(before[X], abs=1e-12)
    assert 0.5 * (a[Y] + b[Y]) == pytest.approx(before[Y], abs=1e-12)
    d = np.array([b[X] - a[X], b[Y] - a[Y]])
    assert np.linalg.norm(d) == pytest.approx(2 * 0.25 * 2.0, rel=1e-12)
    assert d[0] * v[1] - d[1] * v[0] == pytest.approx(0.0, abs=1e-12)
    assert a[ELL] == b[ELL] == pytest.approx(2.0 / math.sqrt(2.0))
    assert b[ID] == 100 and a[ID] == before[ID]


@pytest.mark.parametrize("case", ["neighbour ahead", "alone", "at rest", "narrow", "small", "thick"])
def test_a_node_that_is_not_a_stretched_thin_front_stays_whole(case):
    """The node at x = 20 m; a narrow one 0.8 m behind it, and (first case) a narrow one 2 m ahead."""
    points = {"neighbour ahead": [(20.0, 0.0), (19.2, 0.0), (22.0, 0.2)], "alone": [(20.0, 0.0)]}.get(
        case, [(20.0, 0.0), (19.2, 0.0)])
    rows = _rows(points, ell=0.9 if case == "narrow" else 2.0, vol=1e-3 if case == "small" else 0.8,
                 v=(0.0, 0.0) if case == "at rest" else (3.0, 0.0))
    rows[1:len(points), ELL] = 0.5
    if case == "thick":
        rows[0, H] = 1.5  # at least the release's median height (1 m here)
    n = len(points)
    m, counters = _split(rows, n, 8)
    assert m == n and counters.counts[C_SPLITS] == 0
    assert rows[0, VOL] == (1e-3 if case == "small" else 0.8) and rows[0, X] == 20.0


def test_a_split_without_a_free_row_is_refused_and_counted():
    rows = _rows([(20.0, 0.0), (19.2, 0.0)], ell=2.0, vol=0.8)
    rows[1, ELL] = 0.5
    m, counters = _split(rows, 2, 2)
    assert m == 2 and counters.counts[C_SPLITS] == 0 and counters.counts[C_SPLITS_REFUSED] == 1
    assert rows[0, VOL] == 0.8


def _merge(rows, n, *, max_vol=10.0):
    nbr, nown = _list(rows, n)
    return merge_rows(rows, n, nbr, nown, _par(merge_vol=max_vol), _bed(PLANE), np.empty(7),
                      np.zeros(rows.shape[0], dtype=np.bool_))


def test_two_compressed_nodes_merge_into_one_with_volume_and_momentum_kept():
    rows = _rows([(20.0, 0.0), (20.3, 0.1)], ell=0.5, vol=0.2)
    rows[1, VOL] = 0.6
    rows[1, VX], rows[1, VY] = 1.0, -2.0
    rows[0, AX], rows[1, AX] = 0.5, -1.5
    before = rows[:2].copy()
    assert _merge(rows, 2) == 1
    keep, gone = rows[0], rows[1]
    assert gone[ALIVE] == 0.0 and gone[VOL] == 0.0
    assert keep[VOL] == before[0, VOL] + before[1, VOL]
    for c in (VX, VY, AX):
        assert keep[VOL] * keep[c] == pytest.approx(float(np.sum(before[:, VOL] * before[:, c])), rel=1e-14)
    assert keep[X] == pytest.approx(float(np.sum(before[:, VOL] * before[:, X]) / 0.8), rel=1e-14)
    assert keep[ELL] == pytest.approx(1.2 * math.sqrt(0.8 / 0.1))


@pytest.mark.parametrize("case", ["wide", "at rest", "too large"])
def test_nodes_that_are_not_compressed_or_move_not_stay_apart(case):
    rows = _rows([(20.0, 0.0), (20.3, 0.1)], ell=1.5 if case == "wide" else 0.5, vol=0.2)
    if case == "at rest":
        rows[1, SPEED] = 0.0
    assert _merge(rows, 2, max_vol=0.3 if case == "too large" else 10.0) == 0
    assert rows[0, VOL] == rows[1, VOL] == 0.2 and rows[1, ALIVE] == 1.0


def test_a_narrow_node_takes_in_a_wide_flowing_neighbour():
    """A small daughter among nodes of the release's size is narrow for its volume, not for crowding: it merges
    with its nearest flowing neighbour whatever that one's width (a front's daughter in a deep pile would
    otherwise keep its short smoothing length, and the run's step, to the end)."""
    rows = _rows([(20.0, 0.0), (20.3, 0.1), (21.5, 0.0)], ell=0.5, vol=0.2)
    rows[1, ELL] = 1.5
    rows[2, ELL] = 1.5
    assert _merge(rows, 3) == 1
    assert rows[1, ALIVE] == 0.0 and rows[2, ALIVE] == 1.0  # the nearest one of the two
    assert rows[0, VOL] == pytest.approx(0.4, rel=1e-15)


def test_a_run_that_splits_and_merges_keeps_its_volume_books():
    """A heap released on a 30° slope that runs out onto a flat (Coulomb 25°): its front stretches and splits, its
    deposit compresses and merges; released = final + left the terrain to round-off, node IDs stay unique, and
    the snapshots hold every node that ever lived."""
    x = np.arange(0.0, 120.0, 1.0)
    z = np.where(x < 60.0, (60.0 - x) * math.tan(math.radians(30.0)), 0.0)
    terrain = Terrain(np.tile(z, (40, 1)), x0=0.0, y0=-20.0, dx=1.0, dy=1.0)
    nodes = NodeSet.from_thickness(terrain, lambda x, y: np.where((x - 20.0) ** 2 + y ** 2 < 36.0, 2.0, 0.0),
                                   spacing=1.0)
    material = Material(density=2000.0, rheology=Rheology(law="frictional", friction_angle=25.0))
    # split down to 1/256 of the median (the default stops at a quarter): the deep cascade's small daughters run
    # into the deposit and merge there, so both operations are booked in one run
    res = simulate(terrain, nodes, material, end_time=40.0, output=Output(maps=True, snapshot_times=(5.0, 20.0)),
                   stopping=Stopping(at_rest=True), numerics=Numerics(split_generations=8))
    assert res.attrs["splits"] > 0 and res.attrs["merges"] > 0
    vol = res.volume
    assert vol["final"] + vol["left_terrain"] == pytest.approx(vol["released"], rel=1e-12)
    ids = res.final[:, ID]
    assert np.unique(ids).size == ids.size
    snaps = res.snapshots
    assert snaps.sizes["node"] >= ids.max() + 1
    live = np.isfinite(snaps["x"].values)
    for k in range(snaps.sizes["time"]):
        assert float(np.nansum(snaps["volume"].values[k][live[k]])) == pytest.approx(vol["released"], rel=1e-12)
    assert np.isfinite(res.maps["max_flow_height"].values).any()


def test_refinement_is_off_in_a_flume_and_when_asked():
    terrain = Terrain.inclined_plane(slope_deg=30.0, length=60.0, width=20.0, spacing=1.0, x0=0.0, y0=-10.0)
    nodes = NodeSet.from_thickness(terrain, lambda x, y: np.where((x - 10.0) ** 2 + y ** 2 < 16.0, 1.0, 0.0),
                                   spacing=1.0)
    material = Material(density=2000.0, rheology=Rheology(law="frictional", friction_angle=20.0))
    off = simulate(terrain, nodes, material, end_time=3.0, numerics=Numerics(split_ratio=0.0, merge_ratio=0.0),
                   output=Output(maps=False), stopping=Stopping(at_rest=False))
    assert off.attrs["splits"] == 0 and off.attrs["merges"] == 0
    assert off.final.shape[0] == nodes.count


@pytest.mark.parametrize("kw, word", [({"split_ratio": 0.5}, "split_ratio"), ({"merge_ratio": 1.0}, "merge_ratio"),
                                      ({"split_offset": 2.0}, "split_offset"),
                                      ({"split_generations": 2.5}, "split_generations"),
                                      ({"merge_volume": -1.0}, "merge_volume")])
def test_bad_refinement_settings_are_named(kw, word):
    with pytest.raises(InputError, match=word):
        Numerics(**kw)
