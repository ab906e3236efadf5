"""A screen's own drainage (docs/model.md §6): the semi-permeable (Robin) base of the columns over a screen, its
modes, its series solution, its limits, and ``ScreenDrainage`` through a run."""

import math

import numpy as np
import pytest

from debrisflow import InputError, Physics, ScreenDrainage
from debrisflow import porepressure as pp
from debrisflow import references as ref
from debrisflow import verification as v
from debrisflow import verification_screens as vs
from debrisflow.robin import robin_mode, robin_root


@pytest.mark.parametrize("nz", [3, 4, 11, 41])
@pytest.mark.parametrize("bi_dz", [1e-9, 0.3, 1.0, 7.0, 1e6, 1e13])
def test_robin_modes_are_the_eigenvectors_of_the_column_laplacian(nz, bi_dz):
    """The ghost-node Robin matrix (row 0: 2 u1 - (2 + 2 Δζ Bi) u0), its N eigenvalues from the interlaced roots."""
    n_seg = nz - 1
    lap = np.diag(-2.0 * np.ones(n_seg)) + np.diag(np.ones(n_seg - 1), 1) + np.diag(np.ones(n_seg - 1), -1)
    lap[0, 1] = 2.0
    lap[0, 0] = -2.0 - 2.0 * bi_dz
    # symmetric in the weighted product (w0 = 1/2): its eigenvalues from the symmetrised matrix
    s = np.diag(np.sqrt([0.5] + [1.0] * (n_seg - 1)))
    exact = np.sort(-0.5 * np.linalg.eigvalsh(s @ lap @ np.linalg.inv(s)))
    roots = np.array([robin_root(k, n_seg, bi_dz) for k in range(n_seg)])
    assert np.all(np.diff(roots) > 0)
    np.testing.assert_allclose(roots, exact, rtol=1e-9, atol=1e-12)
    for k in range(n_seg):
        vec = np.zeros(nz)
        norm = robin_mode(roots[k], vec)
        assert vec[-1] == 0.0 and np.max(np.abs(vec)) == 1.0
        assert norm == pytest.approx(0.5 * vec[0] ** 2 + np.sum(vec[1:n_seg] ** 2))
        # the interior rows to round-off (row 0 carries Δζ Bi times the round-off of v0)
        resid = lap[1:] @ vec[:n_seg] + 2.0 * roots[k] * vec[1:n_seg]
        assert np.max(np.abs(resid)) < 1e-10 * max(1.0, roots[k])


@pytest.mark.parametrize("n_seg", [2, 10, 20])
@pytest.mark.parametrize("bi_dz", [1e-12, 0.03, 2.0, 1e9])
def test_robin_roots_are_the_exact_roots_to_round_off(n_seg, bi_dz):
    """Each root against the polynomial's root in rational arithmetic (bisected on the exact sign to 1e-21)."""
    from fractions import Fraction

    b = Fraction(bi_dz)

    def poly(x):
        c = 1 - x
        u0, u1 = Fraction(1), 2 * c
        for _ in range(2, n_seg):
            u0, u1 = u1, 2 * c * u1 - u0
        return u0 - (c + b) * u1

    for k in range(n_seg):
        x = robin_root(k, n_seg, bi_dz)
        lo, hi = Fraction(x) * (1 - Fraction(1, 10**9)), Fraction(x) * (1 + Fraction(1, 10**9))
        s_lo = poly(lo) > 0
        assert (poly(hi) > 0) != s_lo, "the root is not within 1e-9 of x"
        for _ in range(40):
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if (poly(mid) > 0) == s_lo else (lo, mid)
        assert abs(float((Fraction(x) - lo) / lo)) < 2e-15


@pytest.mark.parametrize("points", [11, 41])
def test_column_over_a_semi_permeable_screen_follows_the_series(points):
    err, volume, _ = vs.series_errors(points)
    # measured 0.0046 (11 points), 0.00029 (41); volume 4.3e-4, 8.7e-5: second order in the profile
    assert err < (0.006 if points == 11 else 4e-4)
    assert volume < (6e-4 if points == 11 else 1.2e-4)


def test_backward_euler_over_a_screen_converges_to_the_series_volume():
    p0, outlet = vs.RHO_SUB * vs.G * vs.HEIGHT, -vs.RHO_W * vs.G * vs.HEIGHT
    exact = ref.semipermeable_drained_volume(1.0, biot=vs.BIOT, initial=p0, outlet=outlet, height=vs.HEIGHT,
                                             cv=vs.CV, conductivity=vs.K, unit_weight=vs.RHO_W * vs.G)
    errors = []
    for points in (11, 21):
        profiles, volume, _ = vs.column_run(points, biot=vs.BIOT, scheme=pp.BACKWARD_EULER, step=1.0)
        errors.append(abs(volume / exact - 1.0))
        zeta = pp.zeta_nodes(points)
        assert np.max(np.abs(profiles[-1] - ref.semipermeable_consolidation(
            zeta, 1.0, biot=vs.BIOT, initial=p0, outlet=outlet))) < 2e-3 * p0
    assert errors[1] < errors[0] < 0.01


def test_series_limits_are_terzaghi_and_the_drained_base():
    zeta = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(ref.semipermeable_consolidation(zeta, 0.2, biot=0.0, initial=1.0, outlet=-3.0),
                               ref.terzaghi_profile(zeta, 0.2), atol=1e-12)
    np.testing.assert_allclose(ref.semipermeable_consolidation(zeta, 0.2, biot=1e-9, initial=1.0, outlet=-3.0),
                               ref.terzaghi_profile(zeta, 0.2), atol=1e-8)
    assert ref.semipermeable_consolidation(0.0, 0.2, biot=1e12, initial=1.0, outlet=-3.0) == pytest.approx(-3.0)


@pytest.mark.parametrize("scheme", [pp.EXPONENTIAL, pp.BACKWARD_EULER])
def test_huge_and_tiny_conductance_are_the_drained_and_the_closed_base(scheme):
    p0 = vs.RHO_SUB * vs.G * vs.HEIGHT
    for biot, drained in ((1e14, True), (1e-14, False)):
        limit, v_limit, _ = vs.column_run(21, biot=None, drained=drained, scheme=scheme)
        got, v_got, _ = vs.column_run(21, biot=biot, scheme=scheme)
        for a, b in zip(got, limit, strict=True):
            assert np.max(np.abs(a - b)) < 1e-12 * p0
        assert abs(v_got - v_limit) < 1e-12 * max(v_limit, 1e-3)


def test_screen_drainage_checks_its_values():
    assert ScreenDrainage().conductance == math.inf
    assert ScreenDrainage(open_fraction=0.25, conductivity=1e-3, thickness=0.05).conductance == pytest.approx(5e-3)
    for kwargs, match in ((dict(open_fraction=0.0, conductivity=1.0, thickness=1.0), "open_fraction"),
                          (dict(open_fraction=1.5, conductivity=1.0, thickness=1.0), "open_fraction"),
                          (dict(conductivity=-1e-3, thickness=1.0), "conductivity"),
                          (dict(conductivity=1e-3), "thickness"),
                          (dict(conductivity=1e-3, thickness=0.0), "thickness"),
                          (dict(open_fraction=0.5), "open_fraction below 1")):
        with pytest.raises(InputError, match=match):
            ScreenDrainage(**kwargs)


def _short_run(**kwargs):
    return v.seed_chapter4_run(dx=1.0, end_time=4.0, points=21, screen_length=5.0, **kwargs)[0]


def test_a_closed_screen_is_no_screen_and_a_finite_one_drains_between():
    none = v.seed_chapter4_run(dx=1.0, end_time=4.0, points=21)[0]
    closed = _short_run(screen_drainage=ScreenDrainage(conductivity=0.0, thickness=0.01))
    np.testing.assert_array_equal(closed.final, none.final)
    assert closed.volume["drained"] == 0.0
    ideal = _short_run()
    # k of the column ≈ 0.09 m/s here: C = 1 /s over h ≈ 5 m gives Bi ≈ 50
    finite = _short_run(screen_drainage=ScreenDrainage(conductivity=0.01, thickness=0.01))
    tight = _short_run(screen_drainage=ScreenDrainage(open_fraction=0.1, conductivity=0.01, thickness=0.01))
    drained = [r.volume["drained"] for r in (ideal, finite, tight)]
    assert drained[0] > drained[1] > drained[2] > 0.0, drained
    assert finite.attrs["screen_drainage"] == {"open_fraction": 1.0, "conductivity": 0.01, "thickness": 0.01}


def test_screen_drainage_per_label_must_match_the_labels():
    from debrisflow.columns import screen_conductances

    table = screen_conductances([ScreenDrainage(), ScreenDrainage(conductivity=2e-3, thickness=0.1)], 3)
    assert table[0] == 0.0 and table[1] == math.inf and table[2] == pytest.approx(0.02)
    with pytest.raises(InputError, match="one ScreenDrainage per label"):
        screen_conductances([ScreenDrainage()], 3)
    with pytest.raises(InputError, match="ScreenDrainage"):
        screen_conductances([1e-3, 2e-3], 3)
    import debrisflow as df

    terrain = df.Terrain.inclined_plane(slope_deg=30.0, length=20.0, width=10.0, spacing=1.0)
    nodes = df.NodeSet.from_thickness(terrain, lambda x, y: np.full_like(x, 1.0), spacing=1.0,
                                      bounds=(2.0, 6.0, 2.0, 6.0))
    physics = Physics(pore_pressure=pp.PorePressure(consolidation_coefficient=1e-3, oedometer_modulus=1e6),
                      screen_drainage=ScreenDrainage())
    with pytest.raises(InputError, match="no screens mask"):
        df.simulate(terrain, nodes, df.Material(density=2000.0, porosity=0.4), end_time=0.1, physics=physics)
