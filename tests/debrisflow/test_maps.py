"""The map pass (debrisflow.maps, docs/model.md §9) on hand-placed nodes: a lone node maps as the disc where its
fill fraction reaches 1/2, at its own height, holding the share of its volume the closed form gives; the running
maxima are the maxima over the passes, the arrival time the first pass that reached the threshold, and the deposit
layer is written only by the final pass."""

import math

import numpy as np
import pytest

from debrisflow import Terrain, stepper
from debrisflow.maps import ARRIVAL, COVERED, FINAL_HEIGHT, MAX_HEIGHT, MAX_PRESSURE, MAX_SPEED, new_accumulator
from debrisflow.maps import to_dataset
from debrisflow.neighbours import new_wide
from debrisflow.records import Basal, Domain, Maps, empty_cell_list, row_buffers
from debrisflow.sph import ALIVE, ELL, HV, NCOL, SIGMA2D, SPEED, VOL, X, Y, w_cubic

DENSITY = 2000.0


def _terrain(slope_deg=0.0, size=40.0, d=0.05):
    return Terrain.inclined_plane(slope_deg=slope_deg, length=size, width=size, spacing=d)


def _pass(terrain, rows, t, acc, final=False, threshold=0.1):
    bed = terrain.bed_record(cell=terrain.dx)
    xmin, _, ymin, _ = terrain.extent
    dom = Domain(False, False, xmin, ymin, 0.0, 0.0, 2)
    basal = Basal(np.zeros((1, 8)), DENSITY, DENSITY, False, math.inf, np.zeros((1, 1)))
    n = rows.shape[0]
    cl = empty_cell_list(np.zeros((3, 16), np.int64), np.zeros(16), new_wide(n), row_buffers(n))
    stepper.final_maps(rows, n, dom, bed, basal, Maps(True, acc, threshold), t, final, cl)
    return acc


def _node(x, y, vol, ell, hv=None, speed=0.0):
    row = np.zeros(NCOL)
    row[X], row[Y], row[VOL], row[ELL], row[SPEED], row[ALIVE] = x, y, vol, ell, speed, 1.0
    row[HV] = vol * SIGMA2D / ell**2 if hv is None else hv  # the summed height of a node alone: m W(0)
    return row


def _disc_fraction():
    """The share of a lone node's volume its map holds: with ``hv = m W(0)`` the fill fraction is
    ``w(q) / w(0)``, so the footprint is the disc ``q < q*``, ``w(q*) = COVERED``, at height ``hv``; its volume
    ``hv π q*² ℓ² = m σ π q*²`` with ``σ = 10/(7π)``, i.e. ``(10/7) q*²`` of ``m``."""
    lo, hi = 0.0, 1.0
    for _ in range(200):  # bisection on 1 - 1.5 q² + 0.75 q³ = COVERED (decreasing on [0, 1])
        q = 0.5 * (lo + hi)
        lo, hi = (q, hi) if 1.0 - 1.5 * q * q + 0.75 * q**3 > COVERED else (lo, q)
    return 10.0 / 7.0 * q * q, q


@pytest.mark.parametrize("slope_deg", [0.0, 30.0])
def test_a_lone_node_maps_as_a_disc_at_its_own_height(slope_deg):
    terrain = _terrain(slope_deg)
    vol, ell = 3.0, 2.0
    rows = np.array([_node(20.013, 19.987, vol, ell)])
    acc = _pass(terrain, rows, 0.0, new_accumulator(terrain.shape))
    h = acc[..., MAX_HEIGHT]
    cos = math.cos(math.radians(slope_deg))
    hv = rows[0, HV]
    # inside the footprint the Shepard height is the node's own, times cos θ for the bed-normal height
    assert np.allclose(h[h > 0.0], hv * cos, rtol=1e-12)
    # the footprint is exactly the grid points where (m/hv) W >= 1/2 ...
    gx, gy = np.meshgrid(terrain.x, terrain.y)
    r = np.hypot(gx - rows[0, X], gy - rows[0, Y])
    fill = (vol / hv) * np.vectorize(w_cubic, otypes=[float])(r, ell, 2)
    assert np.array_equal(h > 0.0, fill >= COVERED)
    # ... the disc of radius q* ℓ = 0.72 ℓ, holding (10/7) q*² = 0.745 of the volume (to the grid's count of the
    # disc's points: 7e-5 here, a cell being 1/10,000 of the disc)
    share, q = _disc_fraction()
    assert q == pytest.approx(0.72235, abs=1e-5)
    mapped = np.sum(h / cos) * terrain.dx * terrain.dy
    assert mapped / vol == pytest.approx(share, rel=1e-3)


def test_running_maxima_are_the_maxima_over_the_passes():
    terrain = _terrain(d=0.25)
    # footprints (m/hv) W >= 1/2: discs of 1.9 m and 1.5 m radius, 2 m apart
    a = np.array([_node(18.0, 20.0, 4.0, 2.0, hv=0.3, speed=3.0)])
    b = np.array([_node(20.0, 20.0, 4.0, 2.0, hv=0.4, speed=1.0)])
    alone_a = _pass(terrain, a, 0.0, new_accumulator(terrain.shape))
    alone_b = _pass(terrain, b, 1.0, new_accumulator(terrain.shape))
    both = _pass(terrain, b, 1.0, _pass(terrain, a, 0.0, new_accumulator(terrain.shape)), threshold=0.1)
    for layer in (MAX_HEIGHT, MAX_SPEED, MAX_PRESSURE):
        assert np.array_equal(both[..., layer], np.maximum(alone_a[..., layer], alone_b[..., layer]))
    ha, hb = alone_a[..., MAX_HEIGHT], alone_b[..., MAX_HEIGHT]
    assert (ha > 0).any() and (hb > 0).any() and ((ha > 0) & (hb > 0)).any() and ((hb > 0) & (ha == 0)).any()
    # the impact pressure is ρ s² at the speed mapped there
    assert np.allclose(alone_a[..., MAX_PRESSURE][ha > 0], DENSITY * 3.0**2, rtol=1e-12)
    # arrival: the first pass that reached the threshold; +inf where none did
    arrival = both[..., ARRIVAL]
    assert np.all(arrival[ha >= 0.1] == 0.0)
    assert np.all(arrival[(hb >= 0.1) & (ha < 0.1)] == 1.0)
    assert np.all(np.isinf(arrival[(ha < 0.1) & (hb < 0.1)]))
    # the running passes leave the deposit layer empty; the final pass writes it and leaves the maxima alone
    assert not both[..., FINAL_HEIGHT].any()
    before = both.copy()
    _pass(terrain, b, 2.0, both, final=True)
    assert np.array_equal(both[..., FINAL_HEIGHT], hb)
    for layer in (MAX_HEIGHT, MAX_SPEED, MAX_PRESSURE, ARRIVAL):
        assert np.array_equal(both[..., layer], before[..., layer])


def test_the_dataset_carries_units_and_leaves_unreached_arrival_empty():
    terrain = _terrain(d=0.5)
    acc = _pass(terrain, np.array([_node(20.0, 20.0, 4.0, 2.0, hv=0.6, speed=3.0)]), 5.0,
                new_accumulator(terrain.shape))
    ds = to_dataset(acc, terrain.x, terrain.y)
    reached = acc[..., MAX_HEIGHT] > 0.0
    assert ds.max_impact_pressure.attrs["units"] == "kPa"
    assert np.allclose(ds.max_impact_pressure.values[reached], 1e-3 * DENSITY * 9.0, rtol=1e-12)
    assert np.all(np.isnan(ds.arrival_time.values[~reached]))
    assert np.all(ds.arrival_time.values[reached] == 5.0)
