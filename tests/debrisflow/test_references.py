"""Tests for debrisflow.references (analytical reference solutions)."""

import math

import numpy as np
import pytest

from debrisflow import references as ref


def trapezoid(y, x):
    y = np.asarray(y, dtype=float)
    x = np.asarray(x, dtype=float)
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


# ---------------------------------------------------------------------------
# Ritter
# ---------------------------------------------------------------------------

H0 = 1.0
G = 9.81
C0 = math.sqrt(G * H0)


def test_ritter_regions():
    t = 2.0
    assert ref.ritter_height(-C0 * t - 1e-9, t, h0=H0) == pytest.approx(H0)
    assert ref.ritter_height(-10.0, t, h0=H0) == H0
    assert ref.ritter_height(2 * C0 * t + 1e-9, t, h0=H0) == 0.0
    # at the dam site the depth is 4/9 h0 and the velocity 2/3 c0
    assert ref.ritter_height(0.0, t, h0=H0) == pytest.approx(4.0 / 9.0 * H0)
    assert ref.ritter_velocity(0.0, t, h0=H0) == pytest.approx(2.0 / 3.0 * C0)
    # continuous at both fan edges
    assert ref.ritter_height(-C0 * t + 1e-9, t, h0=H0) == pytest.approx(H0)
    assert ref.ritter_height(2 * C0 * t - 1e-9, t, h0=H0) == pytest.approx(
        0.0, abs=1e-12)
    assert ref.ritter_velocity(2 * C0 * t - 1e-9, t, h0=H0) == pytest.approx(
        2 * C0)
    assert ref.ritter_velocity(-C0 * t - 1.0, t, h0=H0) == 0.0
    assert ref.ritter_velocity(2 * C0 * t + 1.0, t, h0=H0) == 0.0


def test_ritter_t0_step():
    x = np.array([-1.0, -1e-12, 0.0, 1e-12, 1.0])
    np.testing.assert_array_equal(ref.ritter_height(x, 0.0, h0=H0),
                                  [H0, H0, H0, 0.0, 0.0])
    np.testing.assert_array_equal(ref.ritter_velocity(x, 0.0, h0=H0), 0.0)


def test_ritter_array_shape_and_scalar():
    x = np.linspace(-5, 5, 11).reshape(11, 1)
    assert ref.ritter_height(x, 1.0, h0=H0).shape == (11, 1)
    assert isinstance(ref.ritter_height(0.3, 1.0, h0=H0), float)


def test_ritter_mass_conservation():
    L = 50.0
    t = 3.0           # c0 t ~ 9.4 m < L: rarefaction has not reached x = -L
    x = np.linspace(-L, 2 * C0 * t + 5.0, 400_001)
    mass = trapezoid(ref.ritter_height(x, t, h0=H0), x)
    assert mass == pytest.approx(H0 * L, rel=1e-6)


@pytest.mark.parametrize("t", [0.5, 1.0, 3.0])
def test_ritter_threshold_front_formula(t):
    expected = (2 * C0 - math.sqrt(0.09 * G * H0)) * t
    assert ref.ritter_threshold_front(t, h0=H0) == pytest.approx(expected)
    assert ref.ritter_threshold_front(t, h0=H0, fraction=0.01) == \
        pytest.approx(1.7 * C0 * t)


@pytest.mark.parametrize("fraction", [0.01, 0.05, 0.3])
def test_ritter_threshold_front_matches_height(fraction):
    t = 2.0
    x = np.linspace(-C0 * t, 2 * C0 * t, 2_000_001)
    h = ref.ritter_height(x, t, h0=H0)
    x_num = x[h >= fraction * H0].max()
    x_front = ref.ritter_threshold_front(t, h0=H0, fraction=fraction)
    dx = x[1] - x[0]
    assert abs(x_num - x_front) <= 2 * dx
    # just behind/ahead of the front the depth is above/below the threshold
    assert ref.ritter_height(x_front - 1e-6, t, h0=H0) > fraction * H0
    assert ref.ritter_height(x_front + 1e-6, t, h0=H0) < fraction * H0


# ---------------------------------------------------------------------------
# Savage-Hutter
# ---------------------------------------------------------------------------

SH = dict(zeta_deg=35.0, delta_deg=25.0, Lx=80.0, Ly=80.0, H=4.0, g=9.81)


# Regression pins: g(t), f(t) as references.savage_hutter_shape computed them when it was written (fixed-step RK4 at
# 1e-4 in nondimensional time after the series); no published table of this case's values is at hand. What makes
# them trustworthy is test_savage_hutter_shape_agrees_with_an_independent_integration below.
@pytest.mark.parametrize("t, g_ref, f_ref", [
    (5.0, 1.119985, 1.039540),
    (10.0, 1.430870, 1.136939),
])
def test_savage_hutter_shape_regression_pins(t, g_ref, f_ref):
    gs, fs = ref.savage_hutter_shape(t, **SH)
    assert gs == pytest.approx(g_ref, rel=5e-5)
    assert fs == pytest.approx(f_ref, rel=5e-5)


def _shape_by_midpoint(t, *, zeta_deg, delta_deg, Lx, Ly, H, g, step=2e-5):
    """g(t), f(t) of Hutter et al. (1993), integrated here from rest (g = f = 1, no velocity) by the explicit
    midpoint rule, written from the paper's system: ``g'' = 2 B / (g^2 f)``, ``f'' = 2 D / (g f^2) - K f' / tau``
    with ``K = C / (A - C)`` (the cross-slope friction term, singular at tau = 0 where f' ~ 2 D E tau)."""
    zeta, delta = math.radians(zeta_deg), math.radians(delta_deg)
    A, C = math.sin(zeta), math.cos(zeta) * math.tan(delta)
    B = H / Lx * math.cos(zeta)
    D = (H / Ly) ** 2 * (Lx / H) * math.cos(zeta)
    K = C / (A - C)
    end = t * math.sqrt(g / Lx)

    def rhs(tau, s):
        gs, dg, fs, df = s
        return (dg, 2 * B / (gs * gs * fs), df, 2 * D / (gs * fs * fs) - K * df / tau)

    tau, E = step, (A - C) / A
    s = (1 + B * tau * tau, 2 * B * tau, 1 + D * E * tau * tau, 2 * D * E * tau)  # one step of the series
    n = int(round((end - tau) / step))
    h = (end - tau) / n
    for _ in range(n):
        k1 = rhs(tau, s)
        mid = tuple(x + 0.5 * h * k for x, k in zip(s, k1, strict=True))
        k2 = rhs(tau + 0.5 * h, mid)
        s = tuple(x + h * k for x, k in zip(s, k2, strict=True))
        tau += h
    return s[0], s[2]


@pytest.mark.parametrize("t", [5.0, 10.0])
def test_savage_hutter_shape_agrees_with_an_independent_integration(t):
    gs, fs = ref.savage_hutter_shape(t, **SH)
    g_mid, f_mid = _shape_by_midpoint(t, **SH)
    assert gs == pytest.approx(g_mid, rel=2e-5)
    assert fs == pytest.approx(f_mid, rel=2e-5)


def test_savage_hutter_shape_initial_and_series():
    assert ref.savage_hutter_shape(0.0, **SH) == (1.0, 1.0)
    zeta, delta = math.radians(35.0), math.radians(25.0)
    A, C = math.sin(zeta), math.cos(zeta) * math.tan(delta)
    B = 4.0 / 80.0 * math.cos(zeta)
    D = (4.0 / 80.0) ** 2 * (80.0 / 4.0) * math.cos(zeta)
    tau = 0.05
    t = tau * math.sqrt(80.0 / 9.81)
    gs, fs = ref.savage_hutter_shape(t, **SH)
    assert gs == pytest.approx(1 + B * tau**2, rel=1e-12)
    assert fs == pytest.approx(1 + D * (A - C) / A * tau**2, rel=1e-12)


def test_savage_hutter_shape_array_matches_scalar():
    ts = np.array([10.0, 0.0, 5.0, 0.2, 7.5])
    gs, fs = ref.savage_hutter_shape(ts, **SH)
    assert gs.shape == ts.shape
    for t, gi, fi in zip(ts, gs, fs, strict=True):
        g1, f1 = ref.savage_hutter_shape(float(t), **SH)
        assert gi == pytest.approx(g1, rel=1e-9)
        assert fi == pytest.approx(f1, rel=1e-9)


def test_savage_hutter_centre():
    zeta, delta = math.radians(35.0), math.radians(25.0)
    a = math.sin(zeta) - math.cos(zeta) * math.tan(delta)
    assert ref.savage_hutter_centre(4.0, **SH) == pytest.approx(
        0.5 * a * 9.81 * 16.0)
    assert ref.savage_hutter_centre(
        4.0, zeta_deg=35.0, delta_deg=25.0) == pytest.approx(
        0.5 * a * 9.81 * 16.0)


def test_savage_hutter_height_t0_and_peak():
    h = ref.savage_hutter_height(np.array([0.0, 40.0, 80.0, 90.0]),
                                 np.array([0.0, 0.0, 0.0, 0.0]), 0.0, **SH)
    np.testing.assert_allclose(h, [4.0, 3.0, 0.0, 0.0], atol=1e-12)
    t = 10.0
    gs, fs = ref.savage_hutter_shape(t, **SH)
    xc = ref.savage_hutter_centre(t, **SH)
    assert ref.savage_hutter_height(xc, 0.0, t, **SH) == pytest.approx(
        4.0 / (gs * fs))


@pytest.mark.parametrize("t", [0.0, 5.0, 10.0])
def test_savage_hutter_volume_conserved(t):
    gs, fs = ref.savage_hutter_shape(t, **SH)
    xc = ref.savage_hutter_centre(t, **SH)
    x = np.linspace(xc - 80 * gs, xc + 80 * gs, 1201)
    y = np.linspace(-80 * fs, 80 * fs, 1201)
    h = ref.savage_hutter_height(x[:, None], y[None, :], t, **SH)
    vol = trapezoid([trapezoid(row, y) for row in h], x)
    assert vol == pytest.approx(0.5 * math.pi * 4.0 * 80.0 * 80.0, rel=1e-4)


def test_savage_hutter_rejects_delta_ge_zeta():
    with pytest.raises(ValueError):
        ref.savage_hutter_shape(1.0, zeta_deg=20.0, delta_deg=25.0,
                                Lx=80.0, Ly=80.0, H=4.0)


# ---------------------------------------------------------------------------
# Bingham deposit
# ---------------------------------------------------------------------------

TAU = 500.0
RHO = 2000.0


def test_bingham_height_formula():
    xf = 10.0
    k = TAU / (RHO * 9.81)
    x = np.array([-5.0, 0.0, 9.0, 10.0, 12.0])
    expected = np.sqrt(2 * k * np.maximum(xf - x, 0.0))
    np.testing.assert_allclose(
        ref.bingham_deposit_height(x, front=xf, yield_stress=TAU,
                                   density=RHO), expected)
    assert ref.bingham_deposit_height(12.0, front=xf, yield_stress=TAU,
                                      density=RHO) == 0.0


@pytest.mark.parametrize("symmetric", [True, False])
@pytest.mark.parametrize("volume", [0.5, 5.0, 40.0])
def test_bingham_front_volume_consistency(symmetric, volume):
    xf = ref.bingham_deposit_front(volume, yield_stress=TAU, density=RHO,
                                   symmetric=symmetric)
    lo = -xf if symmetric else 0.0
    # cluster nodes towards the square-root singularity at the front(s)
    s = np.linspace(0.0, 1.0, 200_001)
    xs = xf * (1.0 - (1.0 - s) ** 2)           # 0 .. xf, dense near xf
    h = ref.bingham_deposit_height(xs, front=xf, yield_stress=TAU,
                                   density=RHO)
    half = trapezoid(h, xs)
    vol_num = 2 * half if lo < 0 else half
    assert vol_num == pytest.approx(volume, rel=1e-7)
    # also on a plain uniform grid over the full deposit, using |x|
    x = np.linspace(lo, xf, 400_001)
    h = ref.bingham_deposit_height(np.abs(x), front=xf, yield_stress=TAU,
                                   density=RHO)
    assert trapezoid(h, x) == pytest.approx(volume, rel=1e-6)


def test_bingham_front_closed_form():
    k = TAU / (RHO * 9.81)
    V = 3.0
    assert ref.bingham_deposit_front(
        V, yield_stress=TAU, density=RHO, symmetric=False) == pytest.approx(
        (1.5 * V / math.sqrt(2 * k)) ** (2 / 3))
    # symmetric deposit: each half holds V/2
    assert ref.bingham_deposit_front(
        V, yield_stress=TAU, density=RHO) == pytest.approx(
        ref.bingham_deposit_front(V / 2, yield_stress=TAU, density=RHO,
                                  symmetric=False))


def test_bingham_critical_thickness():
    hc = ref.bingham_critical_thickness(yield_stress=TAU, density=RHO,
                                        slope_deg=30.0)
    assert hc == pytest.approx(TAU / (RHO * 9.81 * 0.5))
    assert ref.bingham_critical_thickness(yield_stress=TAU, density=RHO,
                                          slope_deg=0.0) == math.inf


# ---------------------------------------------------------------------------
# Terzaghi
# ---------------------------------------------------------------------------

# Regression pins: the series (200 terms) to 4 decimals for a linear initial excess (this column's, not the uniform
# one that textbooks tabulate); test_terzaghi_basal_ratio_agrees_with_a_finite_difference_column checks the series
# against an independent solution of the diffusion equation.
@pytest.mark.parametrize("Tv, expected", [
    (0.05, 0.7477), (0.1, 0.6432), (0.2, 0.4959), (0.5, 0.2360), (1.0, 0.0687),
])
def test_terzaghi_basal_ratio_regression_pins(Tv, expected):
    assert round(ref.terzaghi_basal_ratio(Tv), 4) == expected


def test_terzaghi_basal_ratio_agrees_with_a_finite_difference_column():
    """Crank-Nicolson on ``du/dTv = d2u/dzeta2`` (200 intervals, dTv = 1e-4), zeta = 0 the impermeable base
    (mirror node), zeta = 1 the drained top (u = 0), from ``u = 1 - zeta``: the base against the series."""
    n, dt = 200, 1e-4
    dz = 1.0 / n
    z = np.linspace(0.0, 1.0, n + 1)[:-1]  # the unknowns: every node but the drained top
    lap = (np.diag(np.full(n, -2.0)) + np.diag(np.ones(n - 1), 1) + np.diag(np.ones(n - 1), -1)) / dz**2
    lap[0, 1] = 2.0 / dz**2  # zero gradient at the base
    eye = np.eye(n)
    step = np.linalg.solve(eye - 0.5 * dt * lap, eye + 0.5 * dt * lap)
    u = 1.0 - z
    t, got = 0.0, {}
    for target in (0.05, 0.1, 0.2, 0.5, 1.0):
        while t < target - 1e-12:
            u = step @ u
            t += dt
        got[target] = u[0]
    for tv, base in got.items():
        assert base == pytest.approx(ref.terzaghi_basal_ratio(tv), abs=2e-4), tv


def test_terzaghi_basal_ratio_array_and_zero():
    Tv = np.array([0.0, 0.05, 0.1, 0.2, 0.5, 1.0])
    r = ref.terzaghi_basal_ratio(Tv)
    assert r.shape == Tv.shape
    assert r[0] == 1.0
    np.testing.assert_allclose(
        r[1:], [0.7477, 0.6432, 0.4959, 0.2360, 0.0687], atol=5e-5)
    assert np.all(np.diff(r) < 0)
    assert ref.terzaghi_basal_ratio(0.0) == 1.0


def test_terzaghi_small_time_asymptote():
    # early times: dp_base ~ 1 - 2 sqrt(Tv/pi) (slope mismatch at the base)
    Tv = 1e-3
    r = ref.terzaghi_basal_ratio(Tv, terms=2000)
    assert r == pytest.approx(1 - 2 * math.sqrt(Tv / math.pi), abs=1e-6)


@pytest.mark.parametrize("Tv", [0.01, 0.05, 0.2, 1.0, 3.0])
def test_terzaghi_profile_boundaries(Tv):
    assert ref.terzaghi_profile(0.0, Tv) == pytest.approx(
        ref.terzaghi_basal_ratio(Tv), rel=1e-12)
    assert ref.terzaghi_profile(1.0, Tv) == pytest.approx(0.0, abs=1e-12)


def test_terzaghi_profile_initial_condition():
    zeta = np.linspace(0.0, 1.0, 21)
    np.testing.assert_array_equal(ref.terzaghi_profile(zeta, 0.0), 1 - zeta)
    # series itself approaches 1 - zeta as Tv -> 0 (away from the base,
    # where a sqrt(Tv) boundary layer forms)
    for Tv, tol in [(1e-4, 2e-3), (1e-6, 2e-4)]:
        p = ref.terzaghi_profile(zeta, Tv, terms=20_000)
        np.testing.assert_allclose(p[2:], (1 - zeta)[2:], atol=tol)
        assert abs(p[0] - 1.0) < 2.5 * math.sqrt(Tv)


def test_terzaghi_profile_satisfies_pde():
    # d(dp)/dTv = d2(dp)/dzeta2 checked by finite differences
    z = np.linspace(0.1, 0.9, 9)
    Tv, dT, dz = 0.1, 1e-5, 1e-3
    dpdt = (ref.terzaghi_profile(z, Tv + dT)
            - ref.terzaghi_profile(z, Tv - dT)) / (2 * dT)
    d2p = (ref.terzaghi_profile(z + dz, Tv) - 2 * ref.terzaghi_profile(z, Tv)
           + ref.terzaghi_profile(z - dz, Tv)) / dz**2
    np.testing.assert_allclose(dpdt, d2p, atol=1e-5)


def test_terzaghi_profile_broadcast():
    zeta = np.linspace(0, 1, 5)[:, None]
    Tv = np.array([0.0, 0.1, 0.5])[None, :]
    p = ref.terzaghi_profile(zeta, Tv)
    assert p.shape == (5, 3)
    np.testing.assert_allclose(p[0], ref.terzaghi_basal_ratio(Tv[0]))
