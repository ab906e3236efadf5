"""The time-step loop (debrisflow.stepper, docs/model.md §8): the stable step against its Courant and
bed-crossing limits, the drift and its removal of nodes off the terrain, the step's tallies, and whole steps of a
lone node — at rest on a flat bed it stays at rest, frictionless on a plane it slides at ``g sin θ`` exactly
(kick-drift-kick integrates a constant acceleration without error)."""

import math

import numpy as np
import pytest

import debrisflow as df
from debrisflow import stepper
from debrisflow.records import Counters, Domain
from debrisflow.sph import ALIVE, ELL, H, NCOL, SPEED, VOL, VX, VY, X, Y, Z, ZX, ZY

G = 9.81


def _rows(n):
    rows = np.zeros((n, NCOL))
    rows[:, ALIVE] = 1.0
    return rows


def _bed(cell, reach=None):
    """A flat bed of ``cell`` (m) cells round the origin: bilinear, or bicubic with the bed-turning reach ``reach``
    (m) everywhere."""
    terrain = df.Terrain(np.zeros((4, 4)), x0=-1.5 * cell, y0=-1.5 * cell, dx=cell, dy=cell)
    if reach is None:
        return terrain.bed_record(cell=cell)
    return terrain.bed_record(cell=cell, reach=np.full((4, 4), reach), cubic=True)


def test_stable_step_is_the_smallest_signal_speed_limit():
    """``dt = min(max_dt, min_i C ℓ_i / (sqrt(g h_i) + a_i))`` over the live nodes; a removed node sets nothing."""
    rows = _rows(4)
    rows[:, ELL] = [2.0, 1.5, 3.0, 0.01]
    rows[:, H] = [1.0, 4.0, 0.25, 1.0]
    rows[3, ALIVE] = 0.0  # the shortest limit of all, but removed
    approach = np.array([0.0, 2.5, 1.0, 0.0])
    cfl = 0.4
    limits = cfl * rows[:3, ELL] / (np.sqrt(G * rows[:3, H]) + approach[:3])
    dt = stepper.stable_step(rows, 4, G, cfl, 0.5, _bed(1.0), approach, 10.0)
    assert dt == limits.min()
    assert stepper.stable_step(rows, 4, G, cfl, 0.5, _bed(1.0), approach, 0.01) == 0.01  # max_dt caps it
    # the signal speed, not the bulk speed: a layer sliding as one (a = 0) keeps the step of one at rest
    rows[:, VX] = 3.0
    assert stepper.stable_step(rows, 4, G, cfl, 0.5, _bed(1e3), approach, 10.0) == dt
    # a node with neighbours closing in at 40 m/s sets a step 40 m/s shorter in its denominator
    approach[0] = 40.0
    assert stepper.stable_step(rows, 4, G, cfl, 0.5, _bed(1e3), approach, 10.0) == pytest.approx(
        cfl * 2.0 / (math.sqrt(G) + 40.0), rel=1e-15)


def test_stable_step_keeps_a_fast_node_within_its_share_of_a_cell():
    """A node moves at most ``crossing × max(cell, ℓ)`` per step: ``dt = crossing max(cell, ℓ) / |q̇|``."""
    rows = _rows(1)
    rows[0, ELL], rows[0, H], rows[0, VX], rows[0, VY] = 2.0, 1.0, 30.0, 40.0
    approach = np.zeros(1)
    dt = stepper.stable_step(rows, 1, G, 0.4, 0.5, _bed(5.0), approach, 10.0)
    assert dt == pytest.approx(0.5 * 5.0 / 50.0, rel=1e-15)
    # on a DTM finer than the node, the node's ℓ is the length it may cross a share of
    dt = stepper.stable_step(rows, 1, G, 0.4, 0.5, _bed(0.5), approach, 10.0)
    assert dt == pytest.approx(0.5 * 2.0 / 50.0, rel=1e-15)
    # slow: the signal-speed limit holds
    rows[0, VX], rows[0, VY] = 0.3, 0.4
    assert stepper.stable_step(rows, 1, G, 0.4, 0.5, _bed(5.0), approach, 10.0) == 0.4 * 2.0 / math.sqrt(G)


def test_stable_step_keeps_a_node_within_the_reach_of_its_cell():
    """On the bicubic bed, where it turns, the bed-turning reach of the node's cell (``terrain.crossing_reach``) is
    the farthest it moves: ``dt = min(crossing max(cell, ℓ), reach) / |q̇|``; the bilinear bed has no such limit."""
    rows = _rows(1)
    rows[0, ELL], rows[0, H], rows[0, VX], rows[0, VY] = 2.0, 1.0, 30.0, 40.0
    approach = np.zeros(1)
    assert stepper.stable_step(rows, 1, G, 0.4, 0.5, _bed(5.0, 0.3), approach, 10.0) == pytest.approx(
        0.3 / 50.0, rel=1e-15)
    assert stepper.stable_step(rows, 1, G, 0.4, 0.5, _bed(5.0, 7.0), approach, 10.0) == pytest.approx(
        0.5 * 5.0 / 50.0, rel=1e-15)
    bilinear = _bed(5.0)._replace(reach=np.full((4, 4), 0.3))
    assert stepper.stable_step(rows, 1, G, 0.4, 0.5, bilinear, approach, 10.0) == pytest.approx(
        0.5 * 5.0 / 50.0, rel=1e-15)


def _plane(slope_deg, length=60.0, width=20.0, spacing=1.0):
    terrain = df.Terrain.inclined_plane(slope_deg=slope_deg, length=length, width=width, spacing=spacing)
    return terrain, terrain.bed_record(cell=terrain.dx)


def test_drift_moves_samples_the_bed_and_books_the_nodes_that_leave():
    th = math.radians(20.0)
    terrain, bed = _plane(20.0)
    dom = Domain(False, False, -0.5, -0.5, 0.0, 0.0, 2)
    rows = _rows(3)
    rows[:, X] = [10.0, 59.0, 30.0]
    rows[:, Y] = [5.0, 10.0, 10.0]
    rows[:, VX] = [4.0, 4.0, 1.0]
    rows[:, VY] = [-1.0, 0.0, 0.0]
    rows[:, VOL] = [1.0, 2.5, 3.0]
    rows[2, ALIVE] = 0.0
    sample, lost, bad = np.empty((3, 7)), np.empty(3), np.empty(3, dtype=np.int64)
    stepper.drift(rows, 3, 0.5, bed, dom, sample, lost, bad)
    assert (rows[0, X], rows[0, Y]) == (12.0, 4.5)
    assert rows[0, Z] == pytest.approx(-12.0 * math.tan(th), rel=1e-14)
    assert rows[0, ZX] == pytest.approx(-math.tan(th), rel=1e-13) and abs(rows[0, ZY]) < 1e-13
    assert rows[0, ALIVE] == 1.0 and lost[0] == 0.0
    # x = 61 lies past the extent's edge at 60.5: removed, its volume booked
    assert rows[1, ALIVE] == 0.0 and lost[1] == 2.5
    # a removed node does not move
    assert rows[2, X] == 30.0 and lost[2] == 0.0
    assert not bad.any()
    rows[0, VX] = np.inf
    stepper.drift(rows, 1, 0.5, bed, dom, sample, lost, bad)
    assert bad[0] == 1


def test_drift_wraps_periodic_directions():
    terrain = df.Terrain(np.zeros((10, 10)), periodic=(True, True))
    bed = terrain.bed_record(cell=terrain.dx)
    dom = Domain(True, True, -0.5, -0.5, 10.0, 10.0, 2)
    rows = _rows(1)
    rows[0, X], rows[0, Y], rows[0, VX], rows[0, VY] = 9.0, 0.0, 3.0, -2.0
    stepper.drift(rows, 1, 1.0, bed, dom, np.empty((1, 7)), np.empty(1), np.empty(1, dtype=np.int64))
    assert rows[0, X] == pytest.approx(2.0, abs=1e-14) and rows[0, Y] == pytest.approx(8.0, abs=1e-14)
    assert rows[0, ALIVE] == 1.0


def test_tally_sums_the_kinetic_energy_and_counts_the_moving_nodes():
    rows = _rows(4)
    rows[:, VOL] = [1.0, 2.0, 3.0, 4.0]
    rows[:, SPEED] = [0.0, 2.0, 1.0, 5.0]
    rows[3, ALIVE] = 0.0
    counters = Counters(np.zeros(stepper.NTOTAL), np.zeros(stepper.NCOUNT, dtype=np.int64))
    counters.totals[stepper.C_KE] = 7.0
    moving, bad = stepper.tally(rows, 4, counters, np.empty(4))
    assert (moving, bad) == (2, 0)
    assert counters.totals[stepper.C_KE] == 0.5 * (2.0 * 4.0 + 3.0 * 1.0)
    assert counters.totals[stepper.C_PREV_KE] == 7.0
    assert counters.totals[stepper.C_PEAK_KE] == 5.5
    rows[0, SPEED] = np.nan
    assert stepper.tally(rows, 4, counters, np.empty(4))[1] == 1


def _lone_node(x, y):
    return df.NodeSet(x=[x], y=[y], volume=[4.0], height=[1.0])


def test_a_lone_node_at_rest_on_a_flat_bed_stays_at_rest():
    terrain = df.Terrain(np.zeros((41, 41)), dx=1.0, dy=1.0)
    material = df.Material(density=2000.0, rheology=df.Rheology(law="frictionless"))
    res = df.simulate(terrain, _lone_node(20.3, 19.6), material, end_time=2.0, numerics=df.Numerics(max_dt=0.1),
                      output=df.Output(maps=False), stopping=df.Stopping(at_rest=False))
    assert res.steps == 20 and res.time == 2.0
    f = res.final
    assert (f[0, X], f[0, Y], f[0, VX], f[0, VY], f[0, SPEED]) == (20.3, 19.6, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("slope_deg", [15.0, 35.0])
def test_a_lone_frictionless_node_slides_down_a_plane_at_g_sin_theta(slope_deg):
    """Over every step: the speed along the bed ``g sin θ t``, the plan position ``x0 + ½ g sin θ cos θ t²``; both
    exact for velocity Verlet under a constant acceleration, so they hold to round-off whatever the steps."""
    th = math.radians(slope_deg)
    terrain, _ = _plane(slope_deg, length=200.0, width=40.0, spacing=2.0)
    material = df.Material(density=2000.0, rheology=df.Rheology(law="frictionless"))
    g = df.Numerics().gravity
    res = df.simulate(terrain, _lone_node(20.0, 20.0), material, end_time=3.0, numerics=df.Numerics(max_dt=0.05),
                      output=df.Output(maps=False), stopping=df.Stopping(at_rest=False))
    t = res.time
    assert t == 3.0 and res.steps >= 60
    f = res.final[0]
    assert f[SPEED] == pytest.approx(g * math.sin(th) * t, rel=1e-12)
    assert f[VX] == pytest.approx(g * math.sin(th) * math.cos(th) * t, rel=1e-12)
    assert f[X] == pytest.approx(20.0 + 0.5 * g * math.sin(th) * math.cos(th) * t * t, rel=1e-12)
    assert f[Y] == 20.0 and f[VY] == 0.0


def test_follow_bed_turns_the_velocity_onto_the_new_plane_and_keeps_the_speed():
    """From a flat bed at 10 m/s along x onto a plane of slope ``Zx = -0.5``: the velocity ``(10, 0, 0)`` loses its
    component along the new normal ``(0.5, 0, 1) / sqrt(1.25)``, ``(8, 0, -4)``, and is scaled back to 10 m/s, so
    the plan velocity is ``sqrt(80)`` along x and the speed along the new bed, ``|q̇| sqrt(1 + Zx²)``, is 10 m/s
    (the bed's reaction does no work; docs/model.md §3.3)."""
    rows = _rows(2)
    rows[:, VX] = [10.0, 3.0]
    rows[:, VY] = [0.0, -4.0]
    rows[:, ZX] = [0.0, 0.2]
    rows[:, ZY] = [0.0, -0.1]
    stepper.follow_bed(rows, 0, -0.5, 0.0)
    assert rows[0, VX] == pytest.approx(math.sqrt(80.0), rel=1e-14) and rows[0, VY] == 0.0
    # any turn: the speed along the bed is kept and the velocity is tangent to the new plane
    w0 = 0.2 * 3.0 - 0.1 * -4.0
    before = math.sqrt(3.0 ** 2 + 4.0 ** 2 + w0 ** 2)
    stepper.follow_bed(rows, 1, -0.7, 0.4)
    vx, vy = rows[1, VX], rows[1, VY]
    assert math.sqrt(vx * vx + vy * vy + (-0.7 * vx + 0.4 * vy) ** 2) == pytest.approx(before, rel=1e-14)
