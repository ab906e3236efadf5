"""SPH interpolation on the plan (debrisflow.sph, docs/model.md §8): the cubic spline integrates to one, the
height sums reproduce a uniform layer, the pressure pass is the formula of its docstring pair by pair, its forces
are equal and opposite (momentum and angular momentum kept to round-off), and it reproduces the gradient of a
linear height field in the interior of a lattice."""

import math

import numpy as np
import pytest

from debrisflow import stepper
from debrisflow.neighbours import new_wide
from debrisflow.records import Domain, Lists, empty_cell_list, row_buffers
from debrisflow.sph import (ALIVE, AX, AY, ELL, H, HEIGHT_FIELDS, HV, NCOL, NPF, PRES, PRESSURE_FIELDS, VOL, VX, VY,
                            X, Y, gather_fields, pressure_acceleration, sum_heights, w_cubic)

G = 9.81
W = np.vectorize(w_cubic, otypes=[float])


@pytest.mark.parametrize("dim", [1, 2])
def test_kernel_integrates_to_one_on_a_fine_grid(dim):
    """``∫ W(|x - x'|, ℓ) dx' = 1`` by the midpoint rule on a grid ℓ/20 fine, centred off the grid points (its
    error is ~1e-8 here; a normalisation off by a few per cent, or a piece of the spline wrong, fails by far)."""
    ell = 1.3
    d = ell / 20.0
    k = np.arange(-45, 46)
    if dim == 1:
        r = np.abs(k * d - 0.37 * d)
        total = W(r, ell, 1).sum() * d
    else:
        gx, gy = np.meshgrid(k * d - 0.37 * d, k * d + 0.21 * d)
        total = W(np.hypot(gx, gy), ell, 2).sum() * d * d
    assert total == pytest.approx(1.0, abs=1e-6)
    # the support ends at 2ℓ
    assert w_cubic(2.0 * ell, ell, dim) == 0.0 and w_cubic(1.999 * ell, ell, dim) > 0.0


def _lists(rows, dom):
    n = rows.shape[0]
    cl = empty_cell_list(np.zeros((3, 16), np.int64), np.zeros(16), new_wide(n), row_buffers(n))
    lists = Lists(np.empty((n, 0), np.int32), np.zeros(n, np.int32), np.zeros(n, np.int32))
    _, _, _, nbr, nown, _ = stepper.neighbour_rows(rows, n, dom, cl, lists)
    return nbr, nown


def _lattice(nx, ny, d, ell, height, periodic):
    gx, gy = np.meshgrid(d * np.arange(nx), d * np.arange(ny))
    rows = np.zeros((nx * ny, NCOL))
    rows[:, X], rows[:, Y] = gx.ravel(), gy.ravel()
    rows[:, ELL] = ell
    rows[:, ALIVE] = 1.0
    rows[:, VOL] = height(rows[:, X]) * d * d
    dom = Domain(periodic, periodic, -0.5 * d, -0.5 * d, nx * d, ny * d, 2)
    return np.ascontiguousarray(rows), dom


def test_height_sums_reproduce_a_uniform_layer():
    """A periodic square lattice of spacing ``Δ`` whose nodes hold ``h Δ²``: ``Σ mJ WIJ = h`` (mode 0), the
    number density ``Σ WIJ = 1/Δ²`` (mode 1), the normalised sum ``h`` (mode 2) — to the lattice sum's error,
    2.7e-5 at ``ℓ = 3 Δ``."""
    d, ell, h = 0.8, 2.4, 1.7
    rows, dom = _lattice(30, 30, d, ell, lambda x: np.full_like(x, h), True)
    n = rows.shape[0]
    nbr, nown = _lists(rows, dom)
    pf = np.empty((n, NPF))
    gather_fields(rows, n, HEIGHT_FIELDS, pf)
    hv, nu, hn = np.empty(n), np.empty(n), np.empty(n)
    sum_heights(rows, pf, n, nbr, nown, dom, 0, nu, hv)
    sum_heights(rows, pf, n, nbr, nown, dom, 1, hv, nu)
    sum_heights(rows, pf, n, nbr, nown, dom, 2, nu, hn)
    assert np.allclose(hv, h, rtol=1e-4, atol=0.0)
    assert np.allclose(nu * d * d, 1.0, rtol=1e-4, atol=0.0)
    assert np.allclose(hn, h, rtol=1e-4, atol=0.0)
    # every node of a periodic lattice sees the same sums
    assert np.ptp(hv) < 1e-12 * h


def _random_flow(n=400, seed=7, box=14.0):
    rng = np.random.default_rng(seed)
    rows = np.zeros((n, NCOL))
    rows[:, X] = rng.uniform(0.0, box, n)
    rows[:, Y] = rng.uniform(0.0, box, n)
    rows[:, ELL] = rng.uniform(0.6, 1.1, n)
    rows[:, VOL] = rng.uniform(0.5, 1.5, n)
    rows[:, HV] = rng.uniform(0.5, 2.0, n)
    rows[:, H] = rows[:, HV] * rng.uniform(0.8, 1.0, n)
    rows[:, PRES] = 0.5 * G * rows[:, HV] ** 2 * rng.uniform(0.8, 1.0, n)
    rows[:, VX] = rng.normal(0.0, 2.0, n)
    rows[:, VY] = rng.normal(0.0, 2.0, n)
    rows[:, ALIVE] = 1.0
    return np.ascontiguousarray(rows), Domain(False, False, 0.0, 0.0, box, box, 2)


def _pressure_pass(rows, dom, alpha):
    n = rows.shape[0]
    nbr, nown = _lists(rows, dom)
    pf = np.empty((n, NPF))
    gather_fields(rows, n, PRESSURE_FIELDS, pf)
    approach = np.empty(n)
    pressure_acceleration(rows, pf, n, nbr, nown, dom, G, alpha, False, 2650.0, 1000.0, np.ones(n), approach)
    return approach


def test_pressure_pass_is_its_formula_pair_by_pair():
    """``a_I = -Σ_J mJ (P_I/hv_I² + P_J/hv_J² + Π_IJ) ∇I W(r, ℓ_IJ)``, Monaghan's viscosity on approaching pairs,
    summed by brute force over every pair in numpy: the kernel's neighbour-list sum agrees to rounding (its loops
    may sum in another order), and its approach speeds are the brute-force maxima."""
    rows, dom = _random_flow()
    alpha = 0.1
    approach = _pressure_pass(rows, dom, alpha)
    x, y, ell, m, hv, h = (rows[:, k] for k in (X, Y, ELL, VOL, HV, H))
    rx = x[:, None] - x[None, :]
    ry = y[:, None] - y[None, :]
    r = np.hypot(rx, ry)
    lij = 0.5 * (ell[:, None] + ell[None, :])
    q = r / lij
    inside = (r > 0.0) & (q < 2.0)
    dw = np.where(q < 1.0, -3.0 * q + 2.25 * q * q, -0.75 * (2.0 - q) ** 2) * 10.0 / (7.0 * math.pi) / lij**3
    vr = (rows[:, VX][:, None] - rows[:, VX][None, :]) * rx + (rows[:, VY][:, None] - rows[:, VY][None, :]) * ry
    closing = np.minimum(vr, 0.0)
    mu = lij * closing / (r * r + 0.01 * lij * lij)
    c = np.sqrt(G * h)
    visc = -alpha * 0.5 * (c[:, None] + c[None, :]) * mu / (0.5 * (hv[:, None] + hv[None, :]))
    p = rows[:, PRES] / hv**2
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(inside, m[None, :] * (p[:, None] + p[None, :] + visc) * dw / r, 0.0)
        fastest = np.where(inside, np.maximum(-closing / r, 0.0) * ell[:, None] / lij, 0.0).max(axis=1)
    ax, ay = -(f * rx).sum(axis=1), -(f * ry).sum(axis=1)
    scale = np.abs(ax).max()
    assert scale > 1.0 and (visc[inside] > 0.0).any()
    assert np.abs(rows[:, AX] - ax).max() < 1e-12 * scale
    assert np.abs(rows[:, AY] - ay).max() < 1e-12 * scale
    assert np.allclose(approach, fastest, rtol=1e-14, atol=0.0)


@pytest.mark.parametrize("alpha", [0.0, 0.1])
def test_pressure_forces_are_equal_and_opposite(alpha):
    """``Σ mI aI = 0`` and, the pair forces lying along ``r_IJ``, ``Σ mI (xI × aI) = 0``: to round-off, against
    the sum of the forces' magnitudes."""
    rows, dom = _random_flow(seed=11)
    _pressure_pass(rows, dom, alpha)
    m, ax, ay = rows[:, VOL], rows[:, AX], rows[:, AY]
    x, y = rows[:, X] - rows[:, X].mean(), rows[:, Y] - rows[:, Y].mean()
    scale = np.sum(m * np.hypot(ax, ay))
    assert scale > 1e3
    assert abs(np.sum(m * ax)) < 1e-13 * scale and abs(np.sum(m * ay)) < 1e-13 * scale
    assert abs(np.sum(m * (x * ay - y * ax))) < 1e-13 * scale * np.hypot(x, y).max()


def test_pressure_gradient_of_a_linear_height_is_reproduced_in_the_interior():
    """A square lattice (``Δ = 1.5 m``, ``ℓ = 2 Δ``) holding the layer ``hv = h0 + s x`` on a flat bed
    (``P = ½ g hv²``): the symmetric form is ``-g Σ mJ ∇I WIJ``, which reproduces ``-g ∂hv/∂x = -g s`` at the nodes
    two supports from the edges, to the lattice's first-moment error (9e-4 at ``ℓ = 2 Δ``); ``a_y`` vanishes there
    by symmetry."""
    d, ell, h0, s = 1.5, 3.0, 2.0, 0.05
    rows, dom = _lattice(30, 30, d, ell, lambda x: h0 + s * x, False)
    rows[:, HV] = h0 + s * rows[:, X]
    rows[:, H] = rows[:, HV]
    rows[:, PRES] = 0.5 * G * rows[:, HV] ** 2
    _pressure_pass(rows, dom, 0.0)
    lo, hi = 4.0 * ell, 29 * d - 4.0 * ell
    interior = (rows[:, X] > lo) & (rows[:, X] < hi) & (rows[:, Y] > lo) & (rows[:, Y] < hi)
    assert interior.sum() >= 64
    assert np.allclose(rows[interior, AX], -G * s, rtol=2e-3, atol=0.0)
    assert np.abs(rows[interior, AY]).max() < 1e-12 * G * s * ell
