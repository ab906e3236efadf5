"""The bed (debrisflow.terrain, docs/model.md §1, §8): elevation, slope and curvature sampled at plan points
against closed forms on planes and a paraboloid, the bed normal they give, and the points off the DTM flagged."""

import math

import numpy as np
import pytest

from debrisflow import InputError, Terrain
from debrisflow.terrain import locate, nearest_cell

# an oblique plane z = A + B x + C y on a 41 x 31 grid of 2.5 m cells whose first point is (100, 200)
A, B, C = 30.0, -0.35, 0.12
X0, Y0, DX, DY, NX, NY = 100.0, 200.0, 2.5, 2.0, 41, 31


def _grid(f, dx=DX, dy=DY, nx=NX, ny=NY, **kw):
    x = X0 + dx * np.arange(nx)
    y = Y0 + dy * np.arange(ny)
    gx, gy = np.meshgrid(x, y)
    return Terrain(f(gx, gy), x0=X0, y0=Y0, dx=dx, dy=dy, **kw)


def _points(terrain, n=500, seed=1):
    """Plan points all over the cell-centred extent, its edge cells included."""
    xmin, xmax, ymin, ymax = terrain.extent
    rng = np.random.default_rng(seed)
    return rng.uniform(xmin, xmax, n), rng.uniform(ymin, ymax, n)


def test_plane_elevation_slope_and_curvature_are_exact_at_any_point():
    terrain = _grid(lambda x, y: A + B * x + C * y)
    x, y = _points(terrain)
    s = terrain.sample(x, y)
    # inside the grid's points bilinear interpolation of a plane is the plane; in the half cells outside them the
    # sample is the edge value (the point is clamped onto the grid), so compare against the clamped position
    xc = np.clip(x, X0, X0 + (NX - 1) * DX)
    yc = np.clip(y, Y0, Y0 + (NY - 1) * DY)
    assert np.max(np.abs(s["elevation"] - (A + B * xc + C * yc))) < 1e-12 * 100
    assert np.max(np.abs(s["dzdx"] - B)) < 1e-13
    assert np.max(np.abs(s["dzdy"] - C)) < 1e-13
    for k in ("d2zdx2", "d2zdxdy", "d2zdy2"):
        assert np.max(np.abs(s[k])) < 1e-12
    assert np.all(s["valid"] == 1.0)


def test_elevation_is_bilinear_and_the_slope_of_a_paraboloid_exact():
    """On ``z = a x² / 2`` the grid's central differences are exact (second order, exact for quadratics), so the
    slope ``a x`` and the curvature ``a`` are exact at any point, while the bilinear elevation between grid points
    x_i and x_i + dx is high by the chord's sag ``a dx² f (1 - f) / 2`` (``f`` the fraction of the cell)."""
    a = 0.04
    terrain = _grid(lambda x, y: 0.5 * a * (x - X0) ** 2 + 0.0 * y)
    i = np.arange(3, NX - 3)
    f = np.linspace(0.05, 0.95, i.size)
    x = X0 + DX * (i + f)
    y = np.full_like(x, Y0 + 7.3 * DY)
    s = terrain.sample(x, y)
    exact = 0.5 * a * (x - X0) ** 2
    assert np.allclose(s["elevation"] - exact, 0.5 * a * DX**2 * f * (1.0 - f), rtol=1e-9, atol=1e-12)
    assert np.allclose(s["dzdx"], a * (x - X0), rtol=0.0, atol=1e-12)
    assert np.allclose(s["d2zdx2"], a, rtol=0.0, atol=1e-12)
    assert np.max(np.abs(s["d2zdxdy"])) < 1e-12 and np.max(np.abs(s["d2zdy2"])) < 1e-12


def test_bicubic_plane_is_exact_at_any_point_the_edge_half_cells_too():
    # the bicubic surface reproduces a plane, in the half cells past the edge grid points too (the edge cells'
    # patches continue there)
    terrain = _grid(lambda x, y: A + B * x + C * y)
    x, y = _points(terrain)
    s = terrain.sample(x, y, cubic=True)
    assert np.max(np.abs(s["elevation"] - (A + B * x + C * y))) < 1e-12 * 100
    assert np.max(np.abs(s["dzdx"] - B)) < 1e-13
    assert np.max(np.abs(s["dzdy"] - C)) < 1e-13
    for k in ("d2zdx2", "d2zdxdy", "d2zdy2"):
        assert np.max(np.abs(s[k])) < 1e-12
    assert np.all(s["valid"] == 1.0)


def test_bicubic_paraboloid_is_exact_at_any_point():
    """On ``z = a x² / 2`` the grid's central differences are exact (second order, exact for quadratics), and
    the cubic Hermite patch with exact end values and slopes of a quadratic is that quadratic: elevation, slope
    ``a x`` and curvature ``a`` exact at any point (the bilinear elevation is high by the chord's sag)."""
    a = 0.04
    terrain = _grid(lambda x, y: 0.5 * a * (x - X0) ** 2 + 0.0 * y)
    x, y = _points(terrain, seed=5)
    s = terrain.sample(x, y, cubic=True)
    assert np.allclose(s["elevation"], 0.5 * a * (x - X0) ** 2, rtol=0.0, atol=1e-11)
    assert np.allclose(s["dzdx"], a * (x - X0), rtol=0.0, atol=1e-12)
    assert np.allclose(s["d2zdx2"], a, rtol=0.0, atol=1e-12)
    assert np.max(np.abs(s["d2zdxdy"])) < 1e-12 and np.max(np.abs(s["d2zdy2"])) < 1e-12


def test_slope_and_curvature_are_the_derivatives_of_the_sampled_elevation():
    """One surface (``cubic``): on a rough random DTM the sampled slope is the derivative of the sampled elevation and the
    curvature that of the slope (central differences over 1e-4 m), and elevation and slope are continuous across
    the cell edges (C¹), so the gravity a node feels is the gradient of the elevation it has (docs/model.md §1)."""
    rng = np.random.default_rng(6)
    terrain = Terrain(rng.normal(0.0, 5.0, (NY, NX)), x0=X0, y0=Y0, dx=DX, dy=DY)
    x, y = _points(terrain, n=300, seed=7)
    e = 1e-4
    s = terrain.sample(x, y, cubic=True)
    sx0, sx1 = terrain.sample(x - e, y, cubic=True), terrain.sample(x + e, y, cubic=True)
    sy0, sy1 = terrain.sample(x, y - e, cubic=True), terrain.sample(x, y + e, cubic=True)
    assert np.allclose((sx1["elevation"] - sx0["elevation"]) / (2 * e), s["dzdx"], rtol=0.0, atol=1e-5)
    assert np.allclose((sy1["elevation"] - sy0["elevation"]) / (2 * e), s["dzdy"], rtol=0.0, atol=1e-5)
    assert np.allclose((sx1["dzdx"] - sx0["dzdx"]) / (2 * e), s["d2zdx2"], rtol=0.0, atol=1e-4)
    assert np.allclose((sy1["dzdx"] - sy0["dzdx"]) / (2 * e), s["d2zdxdy"], rtol=0.0, atol=1e-4)
    assert np.allclose((sy1["dzdy"] - sy0["dzdy"]) / (2 * e), s["d2zdy2"], rtol=0.0, atol=1e-4)
    # across the cell edges x = X0 + 7 DX and y = Y0 + 5 DY
    ys = Y0 + DY * rng.uniform(1.0, NY - 2.0, 50)
    xs = X0 + DX * rng.uniform(1.0, NX - 2.0, 50)
    for px, py in ((np.full(50, X0 + 7 * DX), ys), (xs, np.full(50, Y0 + 5 * DY))):
        lo = terrain.sample(px - 1e-9 * (py is ys), py - 1e-9 * (px is xs), cubic=True)
        hi = terrain.sample(px + 1e-9 * (py is ys), py + 1e-9 * (px is xs), cubic=True)
        for k in ("elevation", "dzdx", "dzdy"):
            assert np.allclose(lo[k], hi[k], rtol=0.0, atol=1e-6)


def test_the_crossing_reach_sees_a_kink_from_a_plane():
    """``terrain.crossing_reach``: on a plane a node may move as far as the other limits allow (``far``); near a
    concave kink of slope 0.5 on 1 m cells (its curvature about 0.5 / m over two cells) the reach shrinks to
    ``turn / K`` in the kink and grows with the distance from it, never past the kink from afar."""
    from debrisflow.terrain import crossing_reach

    x = np.arange(60.0)
    z = np.tile(np.where(x < 30.0, 0.5 * (30.0 - x), 0.0), (9, 1))
    terrain = Terrain(z, dx=1.0, dy=1.0)
    reach = crossing_reach(*terrain.kernel_args(), 0.1, 8.0)[4]
    plane = crossing_reach(*Terrain(np.tile(-0.5 * x, (9, 1))).kernel_args(), 0.1, 8.0)
    assert np.all(plane == 8.0)
    assert reach[:15].min() == 8.0 and reach[29] < 0.1 / 0.4  # 0.2 m at the kink
    for i in range(15, 29):  # a node at column i reaches no cell of the kink in one step
        assert i + reach[i] <= 31.0
def test_mixed_curvature_of_a_saddle():
    """``z = c x y``: ``∂²z/∂x∂y = c`` exactly, the pure second derivatives 0."""
    c = 0.003
    terrain = _grid(lambda x, y: c * (x - X0) * (y - Y0))
    x, y = _points(terrain, seed=2)
    s = terrain.sample(x, y)
    assert np.allclose(s["d2zdxdy"], c, rtol=1e-10, atol=0.0)
    assert np.max(np.abs(s["d2zdx2"])) < 1e-12 and np.max(np.abs(s["d2zdy2"])) < 1e-12


@pytest.mark.parametrize("dip_deg,azimuth_deg", [(0.0, 0.0), (25.0, 30.0), (50.0, 200.0)])
def test_the_sampled_gradient_gives_the_planes_normal(dip_deg, azimuth_deg):
    """A plane dipping ``δ`` towards azimuth ``α`` has the unit normal ``(sin δ cos α, sin δ sin α, cos δ)``; the
    kernels take the normal as ``(-∂z/∂x, -∂z/∂y, 1) / sqrt(1 + |∇z|²)`` (its z component the ``cos θ`` of
    ``h = hv cos θ``, debrisflow.onephase)."""
    d, al = math.radians(dip_deg), math.radians(azimuth_deg)
    t = math.tan(d)
    terrain = _grid(lambda x, y: -t * ((x - X0) * math.cos(al) + (y - Y0) * math.sin(al)))
    x, y = _points(terrain, n=50, seed=3)
    s = terrain.sample(x, y)
    norm = np.sqrt(1.0 + s["dzdx"] ** 2 + s["dzdy"] ** 2)
    normal = np.stack([-s["dzdx"], -s["dzdy"], np.ones_like(x)]) / norm
    expected = np.array([math.sin(d) * math.cos(al), math.sin(d) * math.sin(al), math.cos(d)])
    assert np.max(np.abs(normal - expected[:, None])) < 1e-13


def test_points_off_the_dtm_are_flagged_and_the_extent_is_cell_centred():
    terrain = _grid(lambda x, y: A + B * x + C * y)
    xmin, xmax, ymin, ymax = terrain.extent
    assert (xmin, xmax, ymin, ymax) == (X0 - 0.5 * DX, X0 + (NX - 0.5) * DX, Y0 - 0.5 * DY, Y0 + (NY - 0.5) * DY)
    xm, ym = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
    eps = 1e-9
    inside_x = [xmin + eps, xmax - eps, xm, xm]
    inside_y = [ym, ym, ymin + eps, ymax - eps]
    outside_x = [xmin - eps, xmax + eps, xm, xm, np.nan, np.inf]
    outside_y = [ym, ym, ymin - eps, ymax + eps, ym, ym]
    assert terrain.contains(inside_x, inside_y).all()
    assert not terrain.contains(outside_x, outside_y).any()
    assert np.all(terrain.sample(outside_x, outside_y)["valid"] == 0.0)


def test_a_nodata_cell_flags_every_point_that_leans_on_it():
    """A point is over data only if every grid point its bilinear weights use has data: a nodata grid point
    invalidates the four cells around it (the squares of side 2 dx, 2 dy centred on it), nothing else."""
    mask = np.zeros((NY, NX), dtype=bool)
    jm, im = 10, 20
    mask[jm, im] = True
    terrain = _grid(lambda x, y: A + B * x + C * y, nodata_mask=mask)
    rng = np.random.default_rng(4)
    gx, gy = rng.uniform(-2.5, 2.5, 2000), rng.uniform(-2.5, 2.5, 2000)  # grid units about the hole
    x, y = X0 + (im + gx) * DX, Y0 + (jm + gy) * DY
    leans = (np.abs(gx) < 1.0) & (np.abs(gy) < 1.0)
    valid = terrain.sample(x, y)["valid"]
    assert 200 < leans.sum() < 1800
    assert np.all(valid[leans] == 0.0) and np.all(valid[~leans] == 1.0)


def test_periodic_directions_wrap():
    """A periodic grid repeats with period ``nx dx``: a point and its image a few periods away sample alike, and
    ``background_slope`` adds its constant gradient."""
    n = 16
    k = 2.0 * math.pi / (n * DX)
    x = DX * np.arange(n)
    z = np.tile(np.sin(k * x), (8, 1))
    terrain = Terrain(z, dx=DX, dy=DY, periodic=(True, False), background_slope=(-0.5, 0.0))
    px, py = np.array([0.3, 7.9, 21.4]), np.array([3.0, 5.0, 7.0])
    a = terrain.sample(px, py)
    b = terrain.sample(px + 3 * n * DX, py)
    c = terrain.sample(px - 2 * n * DX, py)
    for key in a:
        assert np.allclose(a[key], b[key], rtol=0.0, atol=1e-12) and np.allclose(a[key], c[key], rtol=0.0, atol=1e-12)
    # the slope: the periodic central difference of the sine plus the background slope, at a grid point
    s = terrain.sample([2 * DX], [4.0])["dzdx"][0]
    assert s == pytest.approx((math.sin(3 * k * DX) - math.sin(k * DX)) / (2 * DX) - 0.5, abs=1e-14)
    # a periodic direction has no edge; the other one has
    assert terrain.contains([-1e3, 1e3], [4.0, 4.0]).all()
    assert not terrain.contains([4.0], [-DY])[0]


def test_locate_and_nearest_cell():
    i, j, fx, fy, inside = locate(X0 + 3.25 * DX, Y0 + 7.5 * DY, X0, Y0, DX, DY, NX, NY, False, False)
    assert (i, j, inside) == (3, 7, True) and fx == pytest.approx(0.25, abs=1e-14) and fy == pytest.approx(0.5)
    # the last grid point: the last cell at its far corner
    i, j, fx, fy, inside = locate(X0 + (NX - 1) * DX, Y0, X0, Y0, DX, DY, NX, NY, False, False)
    assert (i, j, fx, fy, inside) == (NX - 2, 0, 1.0, 0.0, True)
    assert nearest_cell(X0 + 3.49 * DX, Y0 + 7.51 * DY, X0, Y0, DX, DY, NX, NY, False, False) == (3, 8, True)
    assert nearest_cell(X0 - 0.6 * DX, Y0, X0, Y0, DX, DY, NX, NY, False, False)[2] is False


def test_bad_grids_are_refused():
    with pytest.raises(InputError, match="NaN"):
        Terrain(np.array([[0.0, np.nan], [0.0, 0.0]]))
    with pytest.raises(InputError, match="2 x 2"):
        Terrain(np.zeros((1, 5)))
    with pytest.raises(InputError, match="whole terrain"):
        Terrain(np.zeros((3, 3)), nodata_mask=np.ones((3, 3), dtype=bool))
