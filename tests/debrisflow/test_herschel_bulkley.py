"""The Herschel–Bulkley basal law (docs/model.md §4.1.1): its closed-form steady uniform speed against the velocity
profile integrated over the depth, its inverse, its implicit update, and Bingham as its n = 1 case."""

import math

import numpy as np
import pytest

from debrisflow import InputError, Rheology
from debrisflow import rheology as rl
from debrisflow.rheology import (
    BINGHAM,
    HERSCHEL_BULKLEY,
    NEWTONIAN,
    bingham_stress,
    herschel_bulkley_stress,
    herschel_bulkley_velocity,
    implicit_speed,
)

G = 9.81


def profile_mean(tau_b, h, ty, k, n, points=20001):
    """The depth average of the steady uniform profile, by quadrature: ``τ(z) = τb (1 - z/h)``, the shear rate
    ``((τ - τy)/K)^(1/n)`` where ``τ > τy`` and 0 in the plug, integrated up for ``u(z)`` and averaged over the
    depth (trapezoids on a fine grid; Simpson's rule would hide nothing here)."""
    z = np.linspace(0.0, h, points)
    tau = tau_b * (1.0 - z / h)
    rate = np.where(tau > ty, (np.maximum(tau - ty, 0.0) / k) ** (1.0 / n), 0.0)
    u = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(z))])
    return float(np.trapezoid(u, z) / h)


@pytest.mark.parametrize("ty,k,n", [(200.0, 200.0, 0.5), (50.0, 30.0, 1.0), (0.0, 10.0, 0.3), (500.0, 80.0, 1.6),
                                    (100.0, 5.0, 3.0)])
def test_closed_form_is_the_integrated_profile(ty, k, n):
    rho, theta, h = 2000.0, math.radians(12.0), 0.4
    tau_b = rho * G * math.sin(theta) * h
    assert herschel_bulkley_velocity(tau_b, h, ty, k, n) == pytest.approx(profile_mean(tau_b, h, ty, k, n),
                                                                          rel=1e-6)


def test_closed_form_by_hand():
    """τb = 1022 Pa (h = 0.3 m of ρ = 2000 on 10°), τy = 200 Pa, K = 200 Pa s^0.5, n = 0.5 (m = 2):
    U = h x³ (3 τb + τy) / (12 K² τb²) with x = τb - τy."""
    h, ty, k = 0.3, 200.0, 200.0
    tau_b = 2000.0 * G * math.sin(math.radians(10.0)) * h
    x = tau_b - ty
    assert herschel_bulkley_velocity(tau_b, h, ty, k, 0.5) == pytest.approx(
        h * x**3 * (3 * tau_b + ty) / (12 * k**2 * tau_b**2), rel=1e-14)
    assert abs(herschel_bulkley_velocity(tau_b, h, ty, k, 0.5) - 1.08571) < 1e-5
    assert herschel_bulkley_velocity(ty, h, ty, k, 0.5) == 0.0  # the plug reaches the bed: at rest
    assert herschel_bulkley_velocity(0.9 * ty, h, ty, k, 0.5) == 0.0


@pytest.mark.parametrize("ty", [0.0, 10.0, 500.0])
def test_n_one_is_bingham_to_round_off(ty):
    mu, h, rho = 50.0, 0.5, 2000.0
    for tau in (1.05 * ty + 1.0, 1.3 * ty + 5.0, 10.0 * ty + 100.0):
        bingham = h / (6 * mu) * (2 * tau - 3 * ty + ty**3 / tau**2)
        assert herschel_bulkley_velocity(tau, h, ty, mu, 1.0) == pytest.approx(bingham, rel=1e-12, abs=1e-300)
    for speed in (1e-4, 0.3, 5.0):
        reference = bingham_stress(speed, h, mu, ty) if ty > 0 else 3 * mu * speed / h
        assert herschel_bulkley_stress(speed, h, ty, mu, 1.0) == pytest.approx(reference, rel=1e-12)
    hb = Rheology(law="herschel_bulkley", yield_stress=ty, consistency=mu, flow_index=1.0)
    other = (Rheology(law="bingham", yield_stress=ty, viscosity=mu) if ty > 0
             else Rheology(law="newtonian", viscosity=mu))
    rh = np.array([hb.kernel_args(), other.kernel_args()])
    for trial in (0.02, 0.3, 3.0, 30.0):
        for dt in (1e-3, 0.05):
            for drag in (0.0, 0.02):
                a = implicit_speed(HERSCHEL_BULKLEY, rh, 0, trial, dt, h, rho, 0.0, G, drag)
                b = implicit_speed(BINGHAM if ty > 0 else NEWTONIAN, rh, 1, trial, dt, h, rho, 0.0, G, drag)
                assert a == pytest.approx(b, rel=1e-12, abs=1e-15), (trial, dt, drag)


@pytest.mark.parametrize("n", [0.3, 0.5, 1.0, 2.0])
def test_stress_inverts_the_speed(n):
    h, ty, k = 0.3, 200.0, 200.0
    for speed in (1e-6, 0.01, 1.0, 20.0):
        tau = herschel_bulkley_stress(speed, h, ty, k, n)
        assert tau > ty
        assert herschel_bulkley_velocity(tau, h, ty, k, n) == pytest.approx(speed, rel=1e-10)
    assert herschel_bulkley_stress(0.0, h, ty, k, n) == ty


@pytest.mark.parametrize("n", [0.2, 0.5, 1.0, 2.5])
@pytest.mark.parametrize("drag", [0.0, 0.05])
def test_implicit_update_satisfies_its_equation(n, drag):
    """``s = s* - dt τb(s)/(ρ h) - dt drag s²`` with ``τb(s)`` the law's stress at the new speed."""
    h, rho, ty, k = 0.3, 2000.0, 200.0, 200.0
    law = Rheology(law="herschel_bulkley", yield_stress=ty, consistency=k, flow_index=n)
    rh = np.array([law.kernel_args()])
    for trial, dt in ((3.0, 0.01), (0.5, 0.002), (40.0, 0.05), (0.2, 1e-4)):
        s = implicit_speed(HERSCHEL_BULKLEY, rh, 0, trial, dt, h, rho, 0.0, G, drag)
        assert 0.0 < s < trial
        tau = herschel_bulkley_stress(s, h, ty, k, n)
        assert s == pytest.approx(trial - dt * tau / (rho * h) - dt * drag * s * s, rel=1e-9)


def test_a_plug_stops_exactly():
    """Below the resistance of the yield stress over the step, ``τy dt / (ρ h)`` = 200 × 0.01 / (2000 × 0.1) =
    0.01 m/s, the node stops; just above it, it moves."""
    law = Rheology(law="herschel_bulkley", yield_stress=200.0, consistency=50.0, flow_index=0.5)
    rh = np.array([law.kernel_args()])
    assert implicit_speed(HERSCHEL_BULKLEY, rh, 0, 0.0099, 0.01, 0.1, 2000.0, 0.0, G, 0.0) == 0.0
    assert implicit_speed(HERSCHEL_BULKLEY, rh, 0, 0.0101, 0.01, 0.1, 2000.0, 0.0, G, 0.0) > 0.0


def test_steady_state_of_the_update_is_the_closed_form():
    """Iterating the update with gravity's drive ``g sin θ dt`` each step reaches the speed at which
    ``τb = ρ g h sin θ``: the closed form."""
    h, rho, theta, ty, k, n = 0.3, 2000.0, math.radians(10.0), 200.0, 200.0, 0.5
    law = Rheology(law="herschel_bulkley", yield_stress=ty, consistency=k, flow_index=n)
    rh = np.array([law.kernel_args()])
    s, dt = 0.0, 0.01
    for _ in range(4000):
        s = implicit_speed(HERSCHEL_BULKLEY, rh, 0, s + dt * G * math.sin(theta), dt, h, rho, 0.0, G, 0.0)
    exact = herschel_bulkley_velocity(rho * G * math.sin(theta) * h, h, ty, k, n)
    assert s == pytest.approx(exact, rel=1e-9)


@pytest.mark.parametrize("kwargs,match", [
    (dict(yield_stress=100.0, consistency=10.0), "needs flow_index"),
    (dict(yield_stress=100.0, flow_index=0.5), "needs consistency"),
    (dict(consistency=10.0, flow_index=0.5), "needs yield_stress"),
    (dict(yield_stress=100.0, consistency=10.0, flow_index=0.0), "flow_index"),
    (dict(yield_stress=100.0, consistency=0.0, flow_index=0.5), "consistency"),
    (dict(yield_stress=-1.0, consistency=10.0, flow_index=0.5), "yield_stress"),
    (dict(yield_stress=100.0, consistency=10.0, flow_index=0.5, viscosity=3.0), "does not take viscosity"),
])
def test_bad_parameters_are_named(kwargs, match):
    with pytest.raises(InputError, match=match):
        Rheology(law="herschel_bulkley", **kwargs)


def test_declared_once_in_the_table():
    law = rl.law_named("herschel_bulkley")
    assert law.code == HERSCHEL_BULKLEY and rl.LAWS[HERSCHEL_BULKLEY] is law
    assert [p.name for p in law.parameters] == ["yield_stress", "consistency", "flow_index"]
    assert rl.ROW_WIDTH == 4
    assert Rheology(law="herschel_bulkley", yield_stress=1.0, consistency=2.0, flow_index=0.5).kernel_args() == \
        (HERSCHEL_BULKLEY, 1.0, 2.0, 0.5)


def test_a_scene_takes_the_law_and_its_keys():
    """The scene's ``[material]`` keys derive from the core's table: the law and its three parameters, with their
    units, and the range checks of the core."""
    from hazard.scene.material import rheology_of
    from hazard.scene.sections import LAWS, MaterialSection

    assert "herschel_bulkley" in LAWS
    keys = MaterialSection.__dataclass_fields__
    assert keys["consistency"].metadata["unit"] == "Pa sⁿ" and keys["flow_index"].metadata["unit"] == "-"
    section = MaterialSection(law="herschel_bulkley", yield_stress=150.0, consistency=40.0, flow_index=0.4)
    assert rheology_of(section) == Rheology(law="herschel_bulkley", yield_stress=150.0, consistency=40.0,
                                            flow_index=0.4)
    with pytest.raises(InputError, match="needs consistency"):
        rheology_of(MaterialSection(law="herschel_bulkley", yield_stress=150.0, flow_index=0.4))
