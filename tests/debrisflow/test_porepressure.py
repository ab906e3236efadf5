"""Pore-pressure columns (docs/model.md §4–§6): Terzaghi consolidation, large steps, drained screens, loading, config."""

import math

import numpy as np
import pytest

from debrisflow import InputError
from debrisflow.porepressure import (BACKWARD_EULER, EXPONENTIAL, ColumnLoad, PorePressure, basal_darcy_flux,
                                     column_operators, column_work, explicit_limit, initial_columns, step_columns,
                                     zeta_nodes)
from debrisflow.references import terzaghi_basal_ratio, terzaghi_profile

G = 9.81
RHO_W = 1000.0
RHO_SUB = (1.0 - 0.4) * (2650.0 - RHO_W)  # ρ' for n = 0.4, ρs = 2650
H = 2.0       # column height (m)
CV = 1e-3     # m²/s; consolidation time H²/cv = 4000 s
NZ = 20
DPB0 = RHO_SUB * G * H  # basal excess at release for Ru = 1
DT_EX = float(explicit_limit(H, CV, NZ))  # 0.5 (H/19)² / cv ≈ 5.5 s


class Column:
    """One or more static columns and the arrays the kernel needs."""

    def __init__(self, nz=NZ, n=1, h=H, cv=CV, ru=1.0, drained=False, k=1e-6, scheme=EXPONENTIAL):
        self.nz, self.n, self.scheme = nz, n, scheme
        self.dp = np.zeros((n, nz))
        self.h = np.full(n, float(h))
        initial_columns(self.dp, self.h, RHO_SUB, G, np.full(n, float(ru)))
        self.dhdt = np.zeros(n)
        self.cv = np.full(n, float(cv))
        self.rho_sub = np.full(n, RHO_SUB)
        self.drained = np.full(n, bool(drained))
        self.conductance = np.full(n, math.inf)  # an ideal screen where drained
        self.hsat = self.h.copy()
        self.k = np.full(n, float(k))
        self.dndt = np.zeros(n)
        self.base, self.mean, self.flux = np.zeros(n), np.zeros(n), np.zeros(n)
        self.work = column_work(n, nz)
        self.basis, self.eig = column_operators(nz)
        self.t = 0.0

    def step(self, dt):
        load = ColumnLoad(self.h, self.dhdt, self.cv, self.rho_sub, self.hsat, self.k, self.dndt, self.drained,
                          self.conductance)
        step_columns(self.dp, self.n, dt, G, RHO_W, load, (self.base, self.mean, self.flux), self.work,
                     (self.basis, self.eig, self.scheme))
        self.t += dt

    def advance_to(self, t_end, dt):
        """Steps of ``dt``, the last one shortened to land on ``t_end``."""
        while self.t < t_end * (1 - 1e-12):
            self.step(min(dt, t_end - self.t))

    @property
    def tv(self):
        return self.cv[0] * self.t / self.h[0] ** 2


TV_TARGETS = [0.05, 0.1, 0.2, 0.5, 1.0]


def _basal_errors(scheme, mult, targets):
    col = Column(scheme=scheme)
    out = []
    for tv in targets:
        col.advance_to(tv * H**2 / CV, mult * DT_EX)
        out.append(col.base[0] / DPB0 - terzaghi_basal_ratio(col.tv))
    return np.array(out), col


# --- static column, small steps ------------------------------------------------------------------------------

@pytest.mark.parametrize("scheme", [EXPONENTIAL, BACKWARD_EULER])
def test_terzaghi_basal_ratio_at_the_explicit_limit(scheme):
    err, _ = _basal_errors(scheme, 1.0, TV_TARGETS)
    # measured: exponential 0.00088, 0.00062, 0.00045, 0.00030, 0.00014 (spatial error only);
    #           backward Euler 0.0018, 0.0012, 0.0009, 0.0008, 0.0004
    assert np.all(np.abs(err) < 0.01), err
    if scheme == EXPONENTIAL:
        assert np.all(np.abs(err) < 0.001), err


def test_terzaghi_profile_at_tv_0_2():
    col = Column()
    col.advance_to(0.2 * H**2 / CV, DT_EX)
    zeta = zeta_nodes(NZ)
    err = col.dp[0] / DPB0 - terzaghi_profile(zeta, 0.2)
    assert np.max(np.abs(err)) < 0.02
    assert np.max(np.abs(err)) < 1e-3  # measured 4.5e-4
    assert col.dp[0, -1] == 0.0
    # the depth average is the trapezoid rule over the column
    assert col.mean[0] == pytest.approx(np.trapezoid(col.dp[0], zeta), rel=1e-12)


# --- static column, steps far beyond the explicit limit ----------------------------------------------------------

def _assert_no_oscillation(profile):
    tol = 1e-12 * DPB0
    assert np.all(np.diff(profile) <= tol), "profile not monotone in zeta"
    assert profile.max() <= DPB0 + tol
    assert profile.min() >= -tol


@pytest.mark.parametrize("mult", [100.0, 1000.0])
def test_large_steps_exponential_are_exact_in_time(mult):
    dt = mult * DT_EX
    # (a) fixed steps of dt: every step end with Tv >= 0.2 up to Tv ~ 3
    col = Column()
    errs = []
    while col.tv < 3.0:
        col.step(dt)
        _assert_no_oscillation(col.dp[0])
        if col.tv >= 0.2:
            errs.append(col.base[0] / DPB0 - terzaghi_basal_ratio(col.tv))
    assert len(errs) >= 2
    assert np.max(np.abs(errs)) < 0.01, errs  # measured < 3e-4
    # (b) the targets, reached with steps of dt (the last one shortened; at 1000x a single step each)
    err, col = _basal_errors(EXPONENTIAL, mult, [0.2, 0.5, 1.0])
    assert np.all(np.abs(err) < 0.01), err
    _assert_no_oscillation(col.dp[0])


@pytest.mark.parametrize("mult,bound", [(100.0, 0.05), (1000.0, 0.17)])
def test_large_steps_backward_euler_stable_but_first_order(mult, bound):
    """Backward Euler never oscillates, but with a handful of steps per consolidation time its error is several
    percent (measured: 100x 4.7 % at Tv = 0.28 falling to 2.5 % at Tv = 1.1; 1000x 16 % after the first step at
    Tv = 1.39, 4 % at Tv = 2.77). It cannot meet 1 % there; that is why the exponential scheme is the default."""
    col = Column(scheme=BACKWARD_EULER)
    errs = []
    while col.tv < 3.0:
        col.step(mult * DT_EX)
        _assert_no_oscillation(col.dp[0])
        if col.tv >= 0.2:
            errs.append(col.base[0] / DPB0 - terzaghi_basal_ratio(col.tv))
    errs = np.array(errs)
    assert np.all(errs > 0.0)  # it always lags: the slow mode is under-damped
    assert errs.max() < bound, errs
    assert errs.max() > 0.01  # and it is not within 1 %: the reason for the default


# --- drained base (screen) -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("scheme", [EXPONENTIAL, BACKWARD_EULER])
def test_drained_base_removes_total_pressure(scheme):
    """Over a screen the steady state is pw = 0 everywhere: Δp = -ρw g h (1 - ζ). Run to Tv = cv t / H² = 1 with
    the full height H (not the double-drainage H/2, which would give Tv = 4)."""
    k = 1e-6
    col = Column(ru=0.8, drained=True, k=k, scheme=scheme)
    col.advance_to(1.0 * H**2 / CV, 10.0 * DT_EX)
    target = -RHO_W * G * H * (1.0 - zeta_nodes(NZ))
    err = np.max(np.abs(col.dp[0] - target)) / (RHO_W * G * H)
    assert err < 0.01  # measured: exponential 6e-5, backward Euler 1.1e-4 (steps of 10 dt_ex)
    assert col.base[0] == pytest.approx(-RHO_W * G * H, rel=1e-14)
    # at steady state the excess gradient is ρw g: free drainage at q = k (unit hydraulic gradient)
    assert col.flux[0] == pytest.approx(k, rel=0.01)


def test_basal_flux_sign_over_a_drained_base():
    assert basal_darcy_flux(+100.0, 1e-5, RHO_W, G) > 0.0
    for scheme in (EXPONENTIAL, BACKWARD_EULER):
        col = Column(ru=1.0, drained=True, k=1e-5, scheme=scheme)
        col.step(DT_EX)
        assert col.dp[0, 1] > col.dp[0, 0]  # positive excess above a base held at -ρw g h
        assert col.flux[0] > 0.0
        # an impermeable base passes nothing
        col2 = Column(ru=1.0, drained=False, scheme=scheme)
        col2.step(DT_EX)
        assert col2.flux[0] == 0.0


def test_step_averaged_flux_is_the_volume_that_left():
    """Exponential scheme: q dt over one big step equals the sum of q dt over many small ones."""
    k = 1e-6
    big = Column(ru=1.0, drained=True, k=k)
    big.step(0.1 * H**2 / CV)
    small = Column(ru=1.0, drained=True, k=k)
    volume = 0.0
    for _ in range(400):
        small.step(0.1 * H**2 / CV / 400)
        volume += small.flux[0] * 0.1 * H**2 / CV / 400
    assert big.flux[0] * 0.1 * H**2 / CV == pytest.approx(volume, rel=1e-9)
    np.testing.assert_allclose(big.dp, small.dp, atol=1e-9 * DPB0)


# --- undrained loading and sources --------------------------------------------------------------------------------

@pytest.mark.parametrize("scheme", [EXPONENTIAL, BACKWARD_EULER])
def test_undrained_loading_adds_rho_sub_g_dh(scheme):
    col = Column(cv=1e-16, ru=0.5, scheme=scheme)
    before = col.dp[0].copy()
    dhdt, dt, steps = 0.01, 0.1, 100
    col.dhdt[:] = dhdt
    for _ in range(steps):
        col.h += dhdt * dt
        col.hsat[:] = col.h
        col.step(dt)
    dh = dhdt * dt * steps
    expected = RHO_SUB * G * dh
    assert col.base[0] - before[0] == pytest.approx(expected, rel=1e-9)
    np.testing.assert_allclose(col.dp[0] - before, expected * (1.0 - zeta_nodes(NZ)), rtol=1e-9, atol=1e-9)


def test_porosity_term_is_subtracted_uniformly():
    col = Column(cv=1e-16, ru=0.0)
    col.dndt[:] = -50.0  # compaction: (Kv/α)/(1-n) dn/dt = -50 Pa/s raises Δp by 50 Pa/s
    col.step(2.0)
    np.testing.assert_allclose(col.dp[0, :-1], 100.0, rtol=1e-9)
    assert col.dp[0, -1] == 0.0


def test_many_nodes_in_parallel_match_one_by_one():
    n = 37
    col = Column(n=n, ru=0.7)
    rng = np.random.default_rng(3)
    col.h[:] = rng.uniform(0.5, 3.0, n)
    initial_columns(col.dp, col.h, RHO_SUB, G, np.full(n, 0.7))
    col.hsat[:] = col.h
    col.cv[:] = rng.uniform(1e-4, 1e-2, n)
    col.drained[:] = rng.random(n) < 0.5
    col.dhdt[:] = rng.uniform(-0.01, 0.01, n)
    col.h[3] = 0.0  # a dry node is emptied
    ref = [Column(h=col.h[i], cv=col.cv[i], ru=0.7, drained=col.drained[i]) for i in range(n)]
    for i, c in enumerate(ref):
        c.dp[0] = col.dp[i]
        c.dhdt[0] = col.dhdt[i]
        c.hsat[0] = col.hsat[i]
    for _ in range(5):
        col.step(50.0)
        for c in ref:
            c.step(50.0)
    for i, c in enumerate(ref):
        np.testing.assert_array_equal(col.dp[i], c.dp[0])
        assert col.flux[i] == c.flux[0]
    assert np.all(col.dp[3] == 0.0) and col.base[3] == 0.0


@pytest.mark.parametrize("nz", [3, 4, 11, 20])
def test_modal_operators_diagonalise_the_column_laplacian(nz):
    basis, eig = column_operators(nz)
    n_seg, dz = nz - 1, 1.0 / (nz - 1)
    lap = (np.diag(-2.0 * np.ones(n_seg)) + np.diag(np.ones(n_seg - 1), 1) + np.diag(np.ones(n_seg - 1), -1))
    neumann = lap.copy()
    neumann[0, 1] = 2.0  # ghost node
    neumann /= dz**2
    dirichlet = lap[1:, 1:] / dz**2
    for a, v, w, lam in ((neumann, basis[0, :n_seg, :n_seg], basis[1, :n_seg, :n_seg], eig[0, :n_seg]),
                         (dirichlet, basis[2, :n_seg - 1, :n_seg - 1], basis[3, :n_seg - 1, :n_seg - 1],
                          eig[1, :n_seg - 1])):
        np.testing.assert_allclose(w @ v, np.eye(len(lam)), atol=1e-12)
        np.testing.assert_allclose(a @ v, v * lam, atol=1e-10 * np.abs(lam).max())


# --- configuration -------------------------------------------------------------------------------------------------

def test_cv_from_stiffness_and_darcy_is_classical():
    e, nu, k = 5e6, 0.3, 1e-5
    pp = PorePressure(stiffness=e, poisson_ratio=nu, hydraulic_conductivity=k)
    kv = e / (3 * (1 - 2 * nu))
    assert pp.modulus == pytest.approx(kv, rel=1e-15)
    for n in (0.2, 0.4, 0.6):
        assert pp.cv(n, 2650.0, RHO_W) == pytest.approx(k * kv / (RHO_W * G), rel=1e-12)
        assert pp.permeability_k(n, 2650.0, RHO_W) == pytest.approx(k, rel=1e-12)
        assert pp.drag_coefficient(n, 2650.0, RHO_W) == pytest.approx(n**2 * RHO_W * G / k, rel=1e-12)
    cvs = pp.cv(np.array([0.3, 0.5]), 2650.0, RHO_W)
    np.testing.assert_allclose(cvs, k * kv / (RHO_W * G), rtol=1e-12)


def test_anderson_jackson_drag():
    vt, m, n, rho_s, kv = 0.05, 3.0, 0.35, 2650.0, 2e6
    pp = PorePressure(oedometer_modulus=kv, terminal_velocity=vt, exponent=m)
    cd = n * (1 - n) * (rho_s - RHO_W) * G / (vt * n**m)
    assert pp.drag_coefficient(n, rho_s, RHO_W) == pytest.approx(cd, rel=1e-12)
    assert pp.cv(n, rho_s, RHO_W) == pytest.approx(kv * n**2 / cd, rel=1e-12)
    assert pp.permeability_k(n, rho_s, RHO_W) == pytest.approx(n**2 * RHO_W * G / cd, rel=1e-12)
    with pytest.raises(InputError, match="solid_density > fluid_density"):
        pp.cv(n, 900.0, RHO_W)


def test_given_cv_wins_and_defaults():
    pp = PorePressure(consolidation_coefficient=2e-3, oedometer_modulus=1e6, hydraulic_conductivity=1e-4)
    assert pp.cv(0.4, 2650.0, RHO_W) == 2e-3
    assert pp.permeability_k(0.4, 2650.0, RHO_W) == 1e-4
    only_cv = PorePressure(consolidation_coefficient=2e-3)
    assert only_cv.points == 11 and only_cv.initial_ratio == 0.0 and only_cv.scheme == "exponential"
    with pytest.raises(InputError, match="permeability needs a drag law"):
        only_cv.permeability_k(0.4, 2650.0, RHO_W)
    # cv and a modulus give k by Darcy read backwards
    pp2 = PorePressure(consolidation_coefficient=2e-3, oedometer_modulus=1e6)
    assert pp2.permeability_k(0.4, 2650.0, RHO_W) == pytest.approx(2e-3 * RHO_W * G / 1e6, rel=1e-12)
    assert PorePressure(consolidation_coefficient=1.0, scheme="Backward_Euler").scheme_code == BACKWARD_EULER


OK = dict(consolidation_coefficient=1e-3)


@pytest.mark.parametrize("kwargs,match", [
    (dict(OK, points=2), "points must lie in"),
    (dict(OK, points=5.0), "points must be an integer"),
    (dict(OK, points=True), "points must be an integer"),
    (dict(OK, initial_ratio=-0.1), "initial_ratio"),
    (dict(OK, initial_ratio=2.0), r"initial_ratio \(Ru\) must lie in \[0, 1.5\]"),
    (dict(OK, initial_ratio=float("nan")), "initial_ratio.*NaN"),
    (dict(consolidation_coefficient=-1.0), "consolidation_coefficient.*> 0"),
    (dict(consolidation_coefficient=0.0), "consolidation_coefficient"),
    (dict(consolidation_coefficient=float("nan")), "consolidation_coefficient.*NaN"),
    (dict(), "needs consolidation_coefficient.*modulus.*drag law"),
    (dict(stiffness=1e6, poisson_ratio=0.3), "needs consolidation_coefficient.*drag law"),
    (dict(hydraulic_conductivity=1e-5), "needs consolidation_coefficient.*a modulus"),
    (dict(stiffness=1e6, hydraulic_conductivity=1e-5), "give poisson_ratio"),
    (dict(poisson_ratio=0.3, hydraulic_conductivity=1e-5), "give stiffness"),
    (dict(stiffness=1e6, poisson_ratio=0.5, hydraulic_conductivity=1e-5), r"poisson_ratio \(nu\) must lie in"),
    (dict(stiffness=1e6, poisson_ratio=-0.1, hydraulic_conductivity=1e-5), "poisson_ratio"),
    (dict(stiffness=-1e6, poisson_ratio=0.3, hydraulic_conductivity=1e-5), "stiffness"),
    (dict(stiffness=1e6, poisson_ratio=0.3, oedometer_modulus=1e6, hydraulic_conductivity=1e-5), "not both"),
    (dict(oedometer_modulus=1e6, hydraulic_conductivity=1e-5, terminal_velocity=0.1, exponent=3.0),
     "hydraulic_conductivity.*terminal_velocity.*not both"),
    (dict(oedometer_modulus=1e6, terminal_velocity=0.1), "give exponent"),
    (dict(oedometer_modulus=1e6, exponent=3.0), "give terminal_velocity"),
    (dict(oedometer_modulus=1e6, terminal_velocity=0.1, exponent=-1.0), "exponent"),
    (dict(oedometer_modulus=1e6, terminal_velocity=0.1, exponent=20.0), r"exponent .* must lie in \[0, 10"),
    (dict(oedometer_modulus=1e6, hydraulic_conductivity=float("nan")), "hydraulic_conductivity.*NaN"),
    (dict(oedometer_modulus=1e6, hydraulic_conductivity=0.0), "hydraulic_conductivity"),
    (dict(oedometer_modulus="soft", hydraulic_conductivity=1e-5), "oedometer_modulus.*must be a number"),
    (dict(OK, scheme="crank_nicolson"), "unknown pore-pressure scheme"),
])
def test_config_errors_name_the_parameter(kwargs, match):
    with pytest.raises(InputError, match=match):
        PorePressure(**kwargs)


@pytest.mark.parametrize("args,match", [
    ((0.0, 2650.0, RHO_W), "porosity"),
    ((1.0, 2650.0, RHO_W), "porosity"),
    ((np.array([0.3, float("nan")]), 2650.0, RHO_W), "porosity"),
    ((0.4, -1.0, RHO_W), "solid_density"),
    ((0.4, 2650.0, 0.0), "fluid_density"),
])
def test_state_errors(args, match):
    pp = PorePressure(oedometer_modulus=1e6, hydraulic_conductivity=1e-5)
    with pytest.raises(InputError, match=match):
        pp.cv(*args)


def test_explicit_limit_value():
    assert DT_EX == pytest.approx(0.5 * (H / 19) ** 2 / CV, rel=1e-15)
    assert math.isclose(DT_EX, 5.54016620498615, rel_tol=1e-12)
