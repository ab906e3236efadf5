"""The one-phase physics of a node (debrisflow.onephase, docs/model.md §3, §4): the node state from the summed
height, gravity on the bed projected by the surface metric, the basal law's normal load with the bed's curvature,
and the kick of a Coulomb node — each against its closed form."""

import math

import numpy as np
import pytest

from debrisflow import Rheology, Terrain
from debrisflow.onephase import ELL_GROWTH, HV_FLOOR, accelerate, kick, node_state
from debrisflow.records import Basal
from debrisflow.sph import (ALIVE, AX, AY, ELL, H, HV, NCOL, NPF, PRES, PRESSURE_FIELDS, SPEED, VOL, VX, VY, ZX,
                            ZXX, ZY)

G = 9.81


def _rows(n, zx=0.0, zy=0.0):
    rows = np.zeros((n, NCOL))
    rows[:, ALIVE] = 1.0
    rows[:, ZX] = zx
    rows[:, ZY] = zy
    return rows


def _basal(rheology, density=2000.0, loading=None):
    rh = np.array([rheology.kernel_args()], dtype=np.float64)
    return Basal(rh, density, density if loading is None else loading, False, math.inf, np.zeros((1, 1)))


def _bed():
    return Terrain(np.zeros((4, 4))).bed_record()


def test_node_state_sets_height_pressure_and_smoothing_length():
    """``h = hv cos θ``, ``P = ½ g cos²θ hv²`` (docs/model.md §8), ``ℓ = κ sqrt(m / hv)`` within ``[ℓmin, ℓmax]``
    and at most ``ELL_GROWTH`` times the last ℓ; a removed row is left as it was, a height of 0 floored."""
    zx, zy = -math.tan(math.radians(30.0)), 0.2
    rows = _rows(6, zx, zy)
    rows[:, VOL] = [4.0, 4.0, 4.0, 400.0, 4.0, 4.0]
    rows[:, ELL] = [2.5, 2.5, 0.1, 2.9, 2.5, 2.5]
    rows[5, ALIVE] = 0.0
    hv = np.array([1.0, 0.5, 1.0, 1.0, 0.0, 1.0])
    kappa, ell_min, ell_max = 1.2, 1.0, 3.0
    pf = np.zeros((6, NPF))
    before = rows[5].copy()
    node_state(rows, 6, hv, G, kappa, ell_min, ell_max, 2, pf)
    cos2 = 1.0 / (1.0 + zx * zx + zy * zy)
    live = slice(0, 4)
    assert np.allclose(rows[live, HV], hv[live], rtol=1e-15)
    assert np.allclose(rows[live, H], hv[live] * math.sqrt(cos2), rtol=1e-15)
    assert np.allclose(rows[live, PRES], 0.5 * G * cos2 * hv[live] ** 2, rtol=1e-15)
    assert rows[0, ELL] == pytest.approx(kappa * math.sqrt(4.0 / 1.0), rel=1e-15)  # 2.4, inside the bounds
    assert rows[1, ELL] == pytest.approx(ELL_GROWTH * 2.5, rel=1e-15)  # κ sqrt(8) = 3.39 grows by 1.05 at most
    assert rows[2, ELL] == pytest.approx(ell_min, rel=1e-15)  # 1.05 × 0.1 is below the floor
    assert rows[3, ELL] == pytest.approx(ell_max, rel=1e-15)  # κ sqrt(400) = 24, 1.05 × 2.9 = 3.045 > ℓmax
    assert rows[4, HV] == HV_FLOOR
    assert np.array_equal(rows[5], before)
    assert np.array_equal(pf[:, :len(PRESSURE_FIELDS)], rows[:, list(PRESSURE_FIELDS)])


@pytest.mark.parametrize("dip_deg,azimuth_deg", [(10.0, 0.0), (35.0, 120.0), (60.0, 250.0)])
def test_gravity_on_a_plane_accelerates_along_the_fall_line_at_g_sin_theta(dip_deg, azimuth_deg):
    """From rest on a plane of dip θ: the plan velocity after ``dt`` is ``g sin θ cos θ dt`` down the fall line,
    the bed-tangent speed ``|v| = |q̇| / cos θ = g sin θ dt`` (the Savage–Hutter slope term, module docstring)."""
    th, al = math.radians(dip_deg), math.radians(azimuth_deg)
    zx, zy = -math.tan(th) * math.cos(al), -math.tan(th) * math.sin(al)
    rows = _rows(1, zx, zy)
    dt = 0.013
    vx, vy, curv, gg = accelerate(rows, 0, dt, G, False)
    assert curv == 0.0 and gg == pytest.approx(1.0 / math.cos(th) ** 2, rel=1e-14)
    plan = G * math.sin(th) * math.cos(th) * dt
    assert vx == pytest.approx(plan * math.cos(al), rel=1e-13, abs=1e-16)
    assert vy == pytest.approx(plan * math.sin(al), rel=1e-13, abs=1e-16)
    speed = math.sqrt(vx * vx + vy * vy + (zx * vx + zy * vy) ** 2)
    assert speed == pytest.approx(G * math.sin(th) * dt, rel=1e-13)


def test_the_pressure_acceleration_is_projected_onto_the_bed():
    """On a flat bed the pressure acceleration adds as it is; on a plane its component along the gradient is
    scaled by ``cos²θ`` (``G⁻¹``) and the one along the contours passes unchanged."""
    rows = _rows(1)
    rows[0, AX], rows[0, AY] = 0.7, -0.4
    vx, vy, _, _ = accelerate(rows, 0, 0.1, G, False)
    assert (vx, vy) == pytest.approx((0.07, -0.04), rel=1e-15)
    th = math.radians(40.0)
    rows = _rows(1, zx=-math.tan(th))
    rows[0, AX], rows[0, AY] = 0.7, -0.4
    vx, vy, _, _ = accelerate(rows, 0, 0.1, 0.0, False)  # without gravity: the pressure term alone
    assert vx == pytest.approx(0.07 * math.cos(th) ** 2, rel=1e-14)
    assert vy == pytest.approx(-0.04, rel=1e-15)


@pytest.mark.parametrize("slope_deg,phi_deg", [(20.0, 25.0), (25.0, 25.0 + 1e-9), (40.0, 25.0), (30.0, 10.0)])
def test_coulomb_kick_stops_exactly_or_slides_at_g_sin_minus_tan_phi_cos(slope_deg, phi_deg):
    """A Coulomb node at rest on a plane of slope θ: below its friction angle it stays at rest exactly (the
    implicit basal law, docs/model.md §4.2); above, its speed along the bed after ``dt`` is
    ``g (sin θ - tan φ cos θ) dt`` (``σ'b = ρ g cos θ h``)."""
    th = math.radians(slope_deg)
    rows = _rows(1, zx=-math.tan(th))
    rows[0, H] = 1.5
    rows[0, HV] = 1.5 / math.cos(th)
    basal = _basal(Rheology(law="coulomb", friction_angle=phi_deg))
    dt = 0.02
    kick(rows, 1, dt, G, basal, _bed())
    expected = G * (math.sin(th) - math.tan(math.radians(phi_deg)) * math.cos(th)) * dt
    if expected <= 0.0:
        assert rows[0, VX] == 0.0 and rows[0, VY] == 0.0 and rows[0, SPEED] == 0.0
    else:
        assert rows[0, SPEED] == pytest.approx(expected, rel=1e-12)
        assert rows[0, VX] == pytest.approx(expected * math.cos(th), rel=1e-12) and rows[0, VY] == 0.0


def test_curvature_loads_the_base():
    """A node crossing the bottom of a valley (``∇z = 0``, ``∂²z/∂x² = c``) at speed ``v``: the bed's normal
    acceleration ``g + c v²`` loads a Coulomb base, which takes ``tan φ (g + c v²) dt`` off the speed; a node in
    a removed row is not touched; a loading density below the mixture's scales the friction by their ratio."""
    c, v, phi, dt = 0.02, 12.0, 20.0, 0.05
    rows = _rows(3)
    rows[:, H] = 2.0
    rows[:, VX] = v
    rows[:, ZXX] = c
    rows[2, ALIVE] = 0.0
    rows[2, SPEED] = -1.0
    kick(rows, 3, dt, G, _basal(Rheology(law="coulomb", friction_angle=phi)), _bed())
    mu = math.tan(math.radians(phi))
    assert rows[0, SPEED] == pytest.approx(v - mu * (G + c * v * v) * dt, rel=1e-13)
    assert rows[2, VX] == v and rows[2, SPEED] == -1.0
    rows = _rows(1)
    rows[0, H], rows[0, VX] = 2.0, v
    kick(rows, 1, dt, G, _basal(Rheology(law="coulomb", friction_angle=phi), density=2000.0, loading=1200.0), _bed())
    assert rows[0, SPEED] == pytest.approx(v - 0.6 * mu * G * dt, rel=1e-13)


def test_frictionless_kick_keeps_the_speed_on_a_flat_bed():
    rows = _rows(1)
    rows[0, H], rows[0, VX], rows[0, VY] = 1.0, 3.0, -4.0
    kick(rows, 1, 0.1, G, _basal(Rheology(law="frictionless")), _bed())
    assert (rows[0, VX], rows[0, VY], rows[0, SPEED]) == (3.0, -4.0, 5.0)
