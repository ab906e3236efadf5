"""The finite-volume reference solver (debrisflow.fvref) against exact solutions, at coarse resolutions.

Each test runs in a few seconds once the kernels are compiled. The bounds sit above the errors measured at these
resolutions (given beside them) and the finer resolution must be closer: a scheme that lost its order or its
balance fails them."""

import math

import numpy as np
import pytest

from debrisflow import Rheology, Terrain
from debrisflow.fvref import FVSettings, cases, solve
from debrisflow.fvref.cases import stoker_state

G = 9.81


def _error(rows, metric):
    (row,) = [r for r in rows if r["metric"].startswith(metric)]
    return row["error"]


def test_stoker_state_satisfies_the_jump_and_the_rarefaction():
    for ratio in (0.5, 0.1, 0.01, 0.001):
        hl, hr = 1.0, ratio
        hm, um, S = stoker_state(hl, hr)
        # Rankine-Hugoniot across the shock (mass and momentum fluxes in its frame) ...
        assert hm * (um - S) == pytest.approx(-hr * S, rel=1e-10)
        assert hm * um * (um - S) + 0.5 * G * hm ** 2 == pytest.approx(0.5 * G * hr ** 2, rel=1e-9, abs=1e-12)
        # ... and the left-going rarefaction's Riemann invariant
        assert um + 2.0 * math.sqrt(G * hm) == pytest.approx(2.0 * math.sqrt(G * hl), rel=1e-12)
    # Stoker's classical case hr/hl = 0.1: hm = 0.3961 hl
    assert stoker_state(1.0, 0.1)[0] == pytest.approx(0.3961, abs=1e-4)


def test_ritter_dry_dam_break_converges():
    coarse = _error(cases.case_ritter(0.5), "L1")
    fine = _error(cases.case_ritter(0.25), "L1")
    assert coarse < 0.012  # measured 0.0076
    assert fine < 0.6 * coarse  # measured 0.0016


@pytest.mark.parametrize("ratio", [0.1, 0.01])
def test_stoker_wet_bed_shock_within_two_percent_and_converging(ratio):
    coarse = cases.case_stoker(0.5, ratio)
    fine = cases.case_stoker(0.25, ratio)
    assert abs(_error(fine, "shock")) < 0.02  # measured -0.5 % (0.1), -0.9 % (0.01)
    assert abs(_error(coarse, "shock")) < 0.02
    assert _error(fine, "L1") < 0.6 * _error(coarse, "L1")  # measured 0.0028 / 0.0091, 0.0023 / 0.0093


def test_mangeney_granular_dam_break_on_a_slope():
    coarse = cases.case_mangeney(0.5)
    fine = cases.case_mangeney(0.25)
    assert _error(coarse, "L1") < 0.025  # measured 0.018
    assert _error(fine, "L1") < 0.7 * _error(coarse, "L1")  # measured 0.010
    # the thin tip (h = 1 % h0) lags, as a wet/dry front does in a finite-volume scheme, and closes with dx
    assert -0.15 < _error(fine, "front") < 0.0  # measured -11.5 %
    assert _error(fine, "front") > _error(coarse, "front")  # -15.8 % at 0.5 m


def test_lake_at_rest_in_a_rough_carved_basin_stays_at_round_off():
    rows = cases.case_lake_synthetic(4.0)
    gentle = _error(rows, "max speed (m/s), gentle")
    assert gentle < 1e-12  # measured 5e-15 m/s over 20 s


def _block(slope_deg=10.0):
    ter = Terrain.inclined_plane(slope_deg=slope_deg, length=100.0, width=40.0, spacing=1.0)
    X, Y = np.meshgrid(ter.x, ter.y)
    return ter, np.where((np.abs(X - 30.0) < 8.0) & (np.abs(Y - 20.0) < 6.0), 1.0, 0.0)


def test_coulomb_block_below_the_friction_angle_stays_exactly_put():
    ter, h = _block(10.0)
    ds = solve(ter, h, Rheology(law="coulomb", friction_angle=21.8), end_time=20.0, stop_at_rest=False)
    assert float(ds["max_flow_speed"].max()) == 0.0
    np.testing.assert_array_equal(ds["deposit_height"].values, ds["max_flow_height"].values)
    assert ds.attrs["volume_balance_error_m3"] == pytest.approx(0.0, abs=1e-9)


def test_a_thrown_coulomb_block_stops_and_then_stays():
    ter, h = _block(10.0)
    rheology = Rheology(law="coulomb", friction_angle=21.8)
    v0 = np.where(h > 0.0, 5.0, 0.0)
    ds = solve(ter, h, rheology, end_time=30.0, velocity=(v0, 0.0 * v0), stop_at_rest=True)
    assert ds.attrs["status"] == "at_rest"
    # a rigid block stops after s0² / (2 g (mu cos - sin)) along the bed; this one also spreads under its own
    # pressure: its back stops first and its front runs on, so its centre of mass goes further
    th = math.radians(10.0)
    travel = 5.0 ** 2 / (2.0 * G * (0.4 * math.cos(th) - math.sin(th))) * math.cos(th)
    X = np.meshgrid(ter.x, ter.y)[0]
    moved = float((np.sum(X * ds["deposit_height"].values) - np.sum(X * h)) / np.sum(h))
    assert travel < moved < 1.25 * travel  # measured 6.53 m against 5.70 m
    after = solve(ter, ds["deposit_height"].values, rheology, end_time=20.0, stop_at_rest=False)
    assert float(after["max_flow_speed"].max()) == 0.0
    assert abs(ds.attrs["volume_balance_error_m3"]) < 1e-9 * ds.attrs["volume_released_m3"]


def test_bad_input_is_a_clear_error():
    from debrisflow.errors import InputError

    ter, h = _block()
    with pytest.raises(InputError, match="thickness"):
        solve(ter, -h, Rheology(law="frictionless"), end_time=1.0)
    with pytest.raises(InputError, match="cfl"):
        solve(ter, h, Rheology(law="frictionless"), end_time=1.0, settings=FVSettings(cfl=0.9))


@pytest.mark.slow
def test_lake_at_rest_on_the_kot_dtm():
    from hazard.studies import reference_study as rs

    dtm = rs.DATA / "kot" / "dtm.tif"
    if not dtm.is_file():
        pytest.skip(f"needs the Kot DTM of the development data ({dtm}; not shipped)")
    rows = cases.lake_at_rest_dtm(dtm, 5.0)
    # round-off: 1.1e-12 m/s measured over the run, against sqrt(g h) of about 10 m/s
    assert _error(rows, "max speed (m/s), gentle") < 5e-12


def test_turning_onto_a_new_slope_keeps_the_along_bed_speed_and_is_the_curvature_force():
    from debrisflow.fvref.kernels import turn

    rng = np.random.default_rng(7)
    for _ in range(200):
        u, v = rng.normal(0.0, 20.0, 2)
        zk = rng.normal(0.0, 1.5, 2)
        zi = rng.normal(0.0, 1.5, 2)
        tx, ty = turn(u, v, zk[0], zk[1], zi[0], zi[1])
        before = u * u + v * v + (zk[0] * u + zk[1] * v) ** 2
        after = (u + tx) ** 2 + (v + ty) ** 2 + (zi[0] * (u + tx) + zi[1] * (v + ty)) ** 2
        assert after == pytest.approx(before, rel=1e-12)
    assert turn(3.0, -4.0, 0.5, 0.2, 0.5, 0.2) == (0.0, 0.0)
    # over a small step the turn is the curvature force of docs/model.md §3.3, -cos²θ κ ∇Z dt
    u, v = 12.0, -5.0
    z = np.array([0.6, -0.3])
    H = np.array([[0.08, -0.02], [-0.02, 0.05]])
    for dt in (1e-3, 1e-4):
        zi = z + H @ np.array([u, v]) * dt
        kap = np.array([u, v]) @ H @ np.array([u, v])
        exact = -kap * zi / (1.0 + zi @ zi) * dt
        got = np.array(turn(u, v, z[0], z[1], zi[0], zi[1]))
        # first order: the relative error falls with dt (measured 0.60 dt)
        assert np.abs(got - exact).max() < 1.0 * dt * np.abs(exact).max()


@pytest.mark.study  # about four minutes on Kot at 5 m
def test_reference_on_kot_at_5_m_comes_to_rest_and_keeps_its_volume():
    from hazard.studies import reference_study as rs

    try:
        data = rs.load_site("kot")
    except rs.StudyDataMissing as exc:
        pytest.skip(str(exc))
    ds, h0 = rs.run_reference("kot", 5.0, data=data, say=lambda *a: None)
    released = ds.attrs["volume_released_m3"]
    # 1 m bed-normal over the 15,188 m² release, on a mean 44.5° (1/cos θ = 1.42) at 5 m
    assert 1.3 < released / 15_188.0 < 1.5  # measured 21,539 m³
    assert abs(ds.attrs["volume_balance_error_m3"]) < 1e-9 * released
    # at rest but for a creep of films on cells steeper than the friction angle: they never stop, and the run
    # ends at the study's 600 s (measured 0.2 % of the volume in cells with any velocity left)
    speed = np.hypot(ds["final_velocity_x"].values, ds["final_velocity_y"].values)
    deposit = ds["deposit_height"].values
    moving = float(deposit[speed > 0.0].sum() / deposit.sum())
    assert ds.attrs["status"] == "at_rest" or moving < 0.01
    jj, ii = np.nonzero(h0)
    m = rs.measures(ds["max_flow_height"], ds["max_flow_speed"], (ds["x"].values[ii], ds["y"].values[jj]),
                    data[2], data[0])
    # the SPH's Kot runout angle at its defaults is 29.5 ± 0.5° (hazard.studies.kot_convergence); the reference's
    # must be of that kind on this path: a defect of its friction or gravity moves it by degrees
    assert 27.0 < m["runout_angle_deg"] < 32.0
