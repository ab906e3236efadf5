"""Basal laws: the implicit speed update against closed forms (docs/model.md §4), and the table that declares
them (``debrisflow.rheology.LAWS``)."""

import dataclasses
import math

import numpy as np
import pytest

from debrisflow import InputError, Rheology
from debrisflow import rheology as rl
from debrisflow.config import config_hash
from debrisflow.rheology import (
    BINGHAM,
    FRICTIONAL,
    NEWTONIAN,
    bingham_stress,
    implicit_speed,
)

G = 9.81


def speed(rheology, trial, dt, h, rho, sigma, drag=0.0):
    """``implicit_speed`` of one law, through the table the kernels get (``Rheology.kernel_args``)."""
    rh = np.array([rheology.kernel_args()], dtype=np.float64)
    return implicit_speed(rheology.code, rh, 0, trial, dt, h, rho, sigma, G, drag)


def test_newtonian_is_linear_drag():
    s = speed(Rheology(law="newtonian", viscosity=100.0), 2.0, 0.1, 0.5, 1000.0, 0.0)
    assert s == pytest.approx(2.0 / (1 + 3 * 100.0 * 0.1 / (1000.0 * 0.5**2)), rel=1e-14)


@pytest.mark.parametrize("speed,h", [(0.01, 0.2), (1.0, 0.5), (10.0, 2.0)])
def test_bingham_stress_is_the_larger_root(speed, h):
    ty, mu = 500.0, 50.0
    tau = bingham_stress(speed, h, mu, ty)
    assert tau >= ty
    residual = 2 * tau**3 - (3 * ty + 6 * mu * speed / h) * tau**2 + ty**3
    assert abs(residual) < 1e-9 * tau**3


def test_bingham_implicit_update_satisfies_its_equation():
    ty, mu, rho, h, dt, trial = 500.0, 50.0, 2000.0, 0.5, 0.01, 3.0
    s = speed(Rheology(law="bingham", viscosity=mu, yield_stress=ty), trial, dt, h, rho, 0.0)
    tau = bingham_stress(s, h, mu, ty)
    assert s == pytest.approx(trial - dt * tau / (rho * h), rel=1e-10)


def test_bingham_stops_below_yield():
    # resistance over the step tau_y dt / (rho h) = 500*0.01/(2000*0.1) = 0.025 m/s
    law = Rheology(law="bingham", viscosity=50.0, yield_stress=500.0)
    assert speed(law, 0.024, 0.01, 0.1, 2000.0, 0.0) == 0.0
    assert speed(law, 0.026, 0.01, 0.1, 2000.0, 0.0) > 0.0


def test_voellmy_quadratic_and_exact_stop():
    rho, h, dt, sigma = 2000.0, 1.0, 0.05, 2000.0 * G * 1.0
    tan_phi, inv_xi = math.tan(math.radians(20.0)), 1 / 500.0
    trial = 5.0
    law = Rheology(law="voellmy", friction_angle=20.0, turbulence=500.0)
    s = speed(law, trial, dt, h, rho, sigma)
    assert s == pytest.approx(trial - dt * (G * tan_phi + G * s**2 * inv_xi / h), rel=1e-12)
    slow = 0.9 * dt * G * tan_phi
    assert speed(law, slow, dt, h, rho, sigma) == 0.0


def test_liquefied_base_has_no_friction():
    # sigma' = 0 (full liquefaction): a Coulomb law gives no resistance
    s = speed(Rheology(law="coulomb", friction_angle=math.degrees(0.5)), 1.0, 0.1, 1.0, 2000.0, 0.0)
    assert s == 1.0


@pytest.mark.parametrize("kwargs,match", [
    (dict(law="plastic"), "unknown rheology"),
    (dict(law="frictional", friction_angle=0.0), "friction_angle"),
    (dict(law="frictional", friction_angle=95.0), "friction_angle"),
    (dict(law="frictional"), "friction_angle"),
    (dict(law="newtonian", viscosity=-1.0), "viscosity"),
    (dict(law="bingham", viscosity=10.0, yield_stress=-5.0), "yield_stress"),
    (dict(law="bingham", viscosity=float("nan"), yield_stress=5.0), "viscosity"),
    (dict(law="voellmy", friction_angle=20.0, turbulence=-3.0), "turbulence"),
    (dict(law="newtonian", viscosity=1.0, friction_angle=20.0), "does not take"),
])
def test_bad_rheology_names_the_parameter(kwargs, match):
    with pytest.raises(InputError, match=match):
        Rheology(**kwargs)


# ------------------------------------------------------------------------------------------------ the table
def test_codes_are_positions_and_names_are_unique():
    assert [law.code for law in rl.LAWS] == list(range(len(rl.LAWS)))
    assert (NEWTONIAN, BINGHAM, FRICTIONAL) == (rl.law_named("newtonian").code, rl.law_named("Bingham").code,
                                               rl.law_named("voellmy").code)
    names = [n for law in rl.LAWS for n in law.names]
    assert len(names) == len(set(names)) == len(rl.LAW_CODES)


def test_rheology_takes_exactly_the_tables_parameters():
    fields = [f.name for f in dataclasses.fields(Rheology)]
    assert fields == ["law"] + [p.name for p in rl.PARAMETERS]
    assert {p.name for law in rl.LAWS for p in law.parameters} == set(fields[1:])


def _valid(law):
    """A valid parameter set of ``law``: each parameter inside its range."""
    return {p.name: (min(p.low + 1.0, 0.5 * (p.low + p.high)) if p.name != "friction_angle" else 20.0)
            for p in law.parameters}


@pytest.mark.parametrize("law", rl.LAWS, ids=lambda law: law.name)
def test_every_law_is_dispatched_to_its_own_kernel(law):
    """The one dispatch (``implicit_speed``) reaches each law's kernel: same speed to the bit, with and without
    drag, from a row as wide as the table's."""
    rheology = Rheology(law=law.name, **_valid(law))
    row = rheology.kernel_args()
    assert len(row) == rl.ROW_WIDTH and row[0] == law.code
    rh = np.array([row, row], dtype=np.float64)
    for trial, drag in ((3.0, 0.0), (3.0, 0.05), (0.4, 0.0)):
        direct = law.speed(rh, 1, trial, 0.01, 0.5, 2000.0, 2000.0 * G * 0.5, G, drag)
        assert implicit_speed(law.code, rh, 1, trial, 0.01, 0.5, 2000.0, 2000.0 * G * 0.5, G, drag) == direct
        assert 0.0 <= direct <= trial
    assert math.isnan(implicit_speed(len(rl.LAWS), rh, 0, 1.0, 0.01, 0.5, 2000.0, 0.0, G, 0.0))


@pytest.mark.parametrize("law", rl.LAWS, ids=lambda law: law.name)
def test_every_parameter_is_checked_against_its_range(law):
    for p in law.parameters:
        below = p.low if p.low_open else p.low - 1.0
        with pytest.raises(InputError, match=p.name):
            Rheology(law=law.name, **{**_valid(law), p.name: below})
        if not p.optional:
            with pytest.raises(InputError, match=f"needs {p.name}"):
                Rheology(law=law.name, **{k: v for k, v in _valid(law).items() if k != p.name})
    others = [p for p in rl.PARAMETERS if p not in law.parameters]
    for p in others:
        with pytest.raises(InputError, match=f"does not take {p.name}"):
            Rheology(law=law.name, **_valid(law), **{p.name: 1.0})


def test_configuration_hash_keeps_the_keys_it_always_had():
    """Unset parameters of laws added later stay out of ``config_hash``: the hash of a Voellmy material is the
    one of the four parameters the rheology had from the start."""
    law = Rheology(law="voellmy", friction_angle=20.0, turbulence=500.0)
    assert config_hash(law) == "c47b577570ae"


def test_the_docs_table_lists_every_law_and_parameter():
    table = rl.law_table()
    for law in rl.LAWS:
        assert f"| `{law.name}`" in table
        for p in law.parameters:
            assert f"`{p.name}` {p.symbol} ({p.unit}" in table
