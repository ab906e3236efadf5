"""The wet-bed and lateral verification cases (their exact solutions in debrisflow/verification_lateral.py, the
cases in debrisflow/verification.py): the exact solutions against independent evaluations, and Stoker's wet-bed dam break, a known failure at the defaults (not in ``verify``'s default
run; ``debrisflow verify --cases stoker`` runs it). The three cases of ``verification.CASES`` are run at every
resolution with the others (tests/debrisflow/test_verification.py)."""

import math

import numpy as np
import pytest
from verification_runs import level

from debrisflow import cli
from debrisflow import verification as v
from debrisflow import verification_lateral as lat


@pytest.mark.xfail(strict=True, reason="at the default artificial viscosity (0.1) the shock at h1/h0 = 0.1 runs "
                   "13.7 % ahead of Stoker's at dx = 0.2 m (14.1 % at 0.05 m), against the 3 % target; the plateau "
                   "3.7 % high: too little shock dissipation (docs/model.md §8.3; at 0.3: 0.47 %)")
def test_stoker_at_cheapest_resolution():
    rows, measures = level("stoker", 0)
    assert len(rows) == len(measures) == 6
    for row, m in zip(rows, measures, strict=True):
        assert math.isfinite(m.error), row.metric
        assert row.passed, f"stoker {row.resolution}: {row.metric} = {m.error:.4g}, {row.tolerance}"


def test_lateral_cases_are_registered_and_stoker_only_when_named():
    assert {"bend_superelevation", "adverse_runup", "near_friction_front"} <= set(v.CASES)
    assert set(v.KNOWN_FAILURES) == {"stoker"} and not set(v.KNOWN_FAILURES) & set(v.CASES)
    assert v.case_entry("stoker") == ("1P", v.case_stoker, 3)
    with pytest.raises(KeyError, match="unknown verification case"):
        v.case_entry("stokes")


def test_verify_runs_stoker_when_named_and_reports_it_failed(monkeypatch, tmp_path, capsys):
    """``debrisflow verify --cases stoker`` reaches the known failure and prints its rows against the 3 % target
    (the run shared with the test above)."""
    runs = {0: level("stoker", 0)}  # before the patch: level() itself calls run_case
    monkeypatch.setattr(v, "run_case", lambda name, lv, coarser=None: runs[lv])
    code = cli.main(["verify", "--quick", "--cases", "stoker", "--csv", str(tmp_path / "stoker.csv")])
    out = capsys.readouterr().out
    assert code == 1
    shock = [line for line in out.splitlines() if line.startswith("stoker") and "h1/h0=0.1: |shock" in line]
    assert len(shock) == 2 and all("FAIL" in line and "<= 0.03" in line for line in shock)  # progress + table
    assert (tmp_path / "stoker.csv").read_text().count("\nstoker,") == 6


def test_stoker_state_satisfies_the_jump_conditions():
    g, h0, h1 = 9.81, 1.0, 0.1
    h2, u2, s = lat.stoker_state(h0, h1)
    assert h1 < h2 < h0
    assert u2 + 2 * math.sqrt(g * h2) == pytest.approx(2 * math.sqrt(g * h0), rel=1e-12)  # Riemann invariant
    assert s * (h2 - h1) == pytest.approx(h2 * u2, rel=1e-12)  # mass across the shock
    assert s * h2 * u2 == pytest.approx(h2 * u2**2 + 0.5 * g * (h2**2 - h1**2), rel=1e-12)  # momentum
    # Stoker's table (e.g. Delestre et al. 2013, SWASHES): h1/h0 = 0.1 -> h2/h0 = 0.3962
    assert h2 == pytest.approx(0.3962, abs=1e-4)
    x = np.array([-10.0, 0.0, 0.5 * s * 3.0, 1.01 * s * 3.0])
    assert np.allclose(lat.stoker_height(x, 3.0, h0=h0, h1=h1)[[0, 2, 3]], [h0, h2, h1])


def test_point_mass_runup_against_integration():
    """The closed form against a fourth-order Runge–Kutta integration of the same equations of motion along the
    path (the arc's ODE in φ, the planes' energy line)."""
    p = lat.RUNUP
    g, R = 9.81, p["arc_radius"]
    mu = math.tan(math.radians(p["friction_deg"]))
    t1, t2 = math.radians(p["down_deg"]), math.radians(p["up_deg"])
    for curvature in (True, False):
        c = 2 * mu if curvature else 0.0

        def f(phi, w, c=c):
            return -2 * g * R * (math.sin(phi) + mu * math.cos(phi)) - c * w
        w = 2 * g * p["start"] * (math.sin(t1) - mu * math.cos(t1))
        phi, n = -t1, 4000
        d = (t1 + t2) / n
        for _ in range(n):
            k1 = f(phi, w)
            k2 = f(phi + d / 2, w + d / 2 * k1)
            k3 = f(phi + d / 2, w + d / 2 * k2)
            k4 = f(phi + d, w + d * k3)
            w += d * (k1 + 2 * k2 + 2 * k3 + k4) / 6
            phi += d
        top = R * (1 - math.cos(t2)) + w / (2 * g * (math.sin(t2) + mu * math.cos(t2))) * math.sin(t2)
        assert lat.point_mass_runup(**p, curvature=curvature) == pytest.approx(top, rel=1e-9)


def test_bend_height_solves_the_radial_balance():
    p = lat.BEND
    r = np.linspace(25.0, 40.0, 3001)
    h = lat.bend_height(r, **p)
    zr = (r - p["radius"]) / p["bank"]
    dh = (h[2:] - h[:-2]) / (r[2:] - r[:-2])  # central differences, second order
    exact = np.sqrt(1 + zr**2) * (p["omega"] ** 2 * r / 9.81 - zr)
    assert np.allclose(dh, exact[1:-1], atol=1e-7)
    R, B = p["radius"], p["width"]
    rise = np.diff(lat.bend_surface(np.array([R - B / 2, R + B / 2]), **p))[0]
    assert rise == pytest.approx(p["omega"] ** 2 * R * B / 9.81, rel=0.005)  # v² B / (g R) on gentle banks


def test_stoker_shock_with_more_shock_dissipation():
    """The diagnosis of the failure above: with the artificial viscosity at 0.3 (docs/model.md §8.3) the same run
    puts the shock within 1 % (0.47 % measured) and the plateau within 1.5 % (1.2 %) of Stoker's."""
    from debrisflow.config import Numerics

    res, x, h = v.stoker_run(v.LADDERS["stoker"][1][0], 0.1, numerics=Numerics(dimension=1, artificial_viscosity=0.3))
    shock, plateau = lat.stoker_errors(x, h, res.time, h0=1.0, h1=0.1)
    assert abs(shock) <= 0.01
    assert abs(plateau) <= 0.015
