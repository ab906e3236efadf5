"""The maps' footprint is the flow's (debrisflow/maps.py, docs/model.md §9): a grid point is inside the flow when
its fill fraction ``Σ (mJ/hvJ) WJ`` is at least 1/2, and there the height is the nodes' own (Shepard-normalised)
height. The tests: the footprint of a block at rest ends within one node spacing of its outermost nodes (the plain
kernel sum reached about 2 ℓ ≈ 1.9 spacings), the deposit map holds the nodes' volume within a stated
tolerance, a uniform layer maps at its node height, and every layer shares the height layer's footprint."""

import math

import numpy as np
import pytest

import debrisflow as df
from debrisflow.sph import HV, H, VOL, X, Y

H0 = 2.0
GRID = 0.5  # m, the map grid: fine against the node spacings below, so the edge is resolved


def _block_at_rest(slope_deg, spacing, lattice="hexagonal"):
    """A 40 m × 30 m block, 2 m thick, on a plane; the maps of its initial state (one step of 1 ms)."""
    terrain = df.Terrain.inclined_plane(slope_deg=slope_deg, length=120.0, width=80.0, spacing=GRID)
    nodes = df.NodeSet.from_thickness(
        terrain, lambda x, y: np.where((np.abs(x - 60.0) <= 20.0) & (np.abs(y - 40.0) <= 15.0), H0, 0.0),
        spacing=spacing, lattice=lattice)
    material = df.Material(density=2000.0, rheology=df.Rheology(law="coulomb", friction_angle=40.0))
    res = df.simulate(terrain, nodes, material, end_time=1e-3, output=df.Output(maps=True))
    return terrain, res


def _distance_to_nearest_node(gx, gy, rows):
    d2 = (gx[:, None] - rows[None, :, X]) ** 2 + (gy[:, None] - rows[None, :, Y]) ** 2
    return np.sqrt(d2.min(axis=1))


def _map_volume(terrain, height):
    """Σ h_c / cos θ_c × cell area (m³): the vertical volume the bed-normal height map holds."""
    g = terrain.surface_grids()
    return float(np.sum(height * np.sqrt(1.0 + g[..., 1] ** 2 + g[..., 2] ** 2)) * terrain.dx * terrain.dy)


@pytest.mark.parametrize("slope_deg", [0.0, 20.0])
@pytest.mark.parametrize("spacing,lattice", [(4.0, "hexagonal"), (2.0, "hexagonal"), (4.0, "square")])
def test_block_footprint_ends_within_one_node_spacing_of_its_nodes(slope_deg, spacing, lattice):
    terrain, res = _block_at_rest(slope_deg, spacing, lattice)
    rows = res.final
    h = res.maps["max_flow_height"].values
    gx, gy = np.meshgrid(res.maps.x.values, res.maps.y.values)
    covered = h > 0.01 * H0
    reach = _distance_to_nearest_node(gx[covered], gy[covered], rows).max()
    # measured 0.81-0.97 spacings; the plain kernel sum reached 1.9-2.0
    assert reach <= 1.0 * spacing
    # ... and the footprint does not stop at the nodes: the block's half spacing past them is flow
    x_edge = gx[covered].max()
    assert x_edge - rows[:, X].max() >= 0.25 * spacing
    # no holes: every grid point among the nodes is inside, at a height between those of the nodes around it
    among = (np.abs(gx - 60.0) < 18.0) & (np.abs(gy - 40.0) < 13.0)
    near = (np.abs(rows[:, X] - 60.0) < 18.0 + 2 * spacing) & (np.abs(rows[:, Y] - 40.0) < 13.0 + 2 * spacing)
    assert np.all(h[among] >= 0.999 * rows[near, H].min())
    assert np.all(h[among] <= 1.001 * rows[near, H].max())


@pytest.mark.parametrize("spacing,low", [(4.0, 0.93), (2.0, 0.96)])
def test_deposit_map_holds_the_nodes_volume(spacing, low):
    """The Shepard height inside the footprint maps the interior exactly; along the edges the solver's own node
    heights are lower than the layer's (the normalised height sum at a free edge), so the map holds a little
    less than the nodes: measured 0.943 of Σ m at 4 m spacing, 0.976 at 2 m (the plain sum: 1.000)."""
    terrain, res = _block_at_rest(20.0, spacing)
    ratio = _map_volume(terrain, res.maps["deposit_height"].values) / res.final[:, VOL].sum()
    assert low <= ratio <= 1.0 + 1e-6


def test_uniform_layer_maps_at_its_node_height():
    """A periodic layer on a 20° plane: every node has the same height, and so has every grid point."""
    theta = math.radians(20.0)
    n = 32
    terrain = df.Terrain(np.zeros((n, n)), dx=1.0, dy=1.0, periodic=(True, True),
                         background_slope=(-math.tan(theta), 0.0))
    nodes = df.NodeSet.from_thickness(terrain, lambda x, y: np.full_like(x, 0.7), spacing=1.5)
    material = df.Material(density=2000.0, rheology=df.Rheology(law="coulomb", friction_angle=40.0))
    res = df.simulate(terrain, nodes, material, end_time=1e-3, output=df.Output(maps=True))
    rows = res.final
    assert np.ptp(rows[:, HV]) < 1e-9 * rows[0, HV]  # the layer is uniform at the nodes
    h = res.maps["max_flow_height"].values
    assert np.allclose(h, rows[0, H], rtol=1e-9)
    assert np.allclose(res.maps["deposit_height"].values, rows[0, H], rtol=1e-9)


def test_every_layer_shares_the_height_footprint():
    """A block sliding for 2 s down a 30° plane: speed, pressure, basal pore pressure and deposit are zero, and
    the arrival time NaN, wherever the maximum height is zero; the arrival time is set exactly where the maximum
    height reached the arrival threshold."""
    terrain = df.Terrain.inclined_plane(slope_deg=30.0, length=100.0, width=40.0, spacing=GRID)
    nodes = df.NodeSet.from_thickness(
        terrain, lambda x, y: np.where((np.abs(x - 20.0) <= 6.0) & (np.abs(y - 20.0) <= 6.0), 1.5, 0.0),
        spacing=1.5)
    material = df.Material(density=2000.0, rheology=df.Rheology(law="coulomb", friction_angle=20.0))
    threshold = 0.05
    res = df.simulate(terrain, nodes, material, end_time=2.0,
                      output=df.Output(maps=True, arrival_threshold=threshold),
                      stopping=df.Stopping(at_rest=False))
    m = res.maps
    h = m["max_flow_height"].values
    outside = h == 0.0
    assert outside.sum() > 0 and (~outside).sum() > 0
    for name in ("max_flow_speed", "max_impact_pressure", "max_basal_excess_pore_pressure", "deposit_height"):
        assert np.all(m[name].values[outside] == 0.0), name
    assert np.all(np.isnan(m["arrival_time"].values[outside]))
    assert np.array_equal(np.isfinite(m["arrival_time"].values), h >= threshold)
    assert np.all(m["max_flow_speed"].values[h > 0.1] > 0.0)  # it moved, and the speed map says so
    # the deposit lies inside the maximum height's footprint, at no more than the maximum
    assert np.all(m["deposit_height"].values <= h + 1e-12)


def test_sliding_block_front_and_volume():
    """A 20 m × 20 m block, 2 m thick, slumping for 8 s down a 30° plane (Coulomb 20°) at 2 m spacing. Its front
    thins to ~0.1 m, its nodes' smoothing lengths follow their spacing (5x the release's), and the footprint
    ends 0.68 of the front node's own plan share (the side sqrt(m/hv), 8.5 m there) past the farthest node any
    step saw. The deposit map holds 0.94 of the nodes' volume (measured): thin, spread nodes each map as a disc
    holding about 3/4 of their volume (docs/model.md §9). With ℓ capped at twice the release's, the front lagged
    and the map held +0.2 %."""
    spacing = 2.0
    terrain = df.Terrain.inclined_plane(slope_deg=30.0, length=200.0, width=80.0, spacing=GRID)
    nodes = df.NodeSet.from_thickness(
        terrain, lambda x, y: np.where((np.abs(x - 30.0) <= 10.0) & (np.abs(y - 40.0) <= 10.0), H0, 0.0),
        spacing=spacing)
    material = df.Material(density=2000.0, rheology=df.Rheology(law="coulomb", friction_angle=20.0))
    farthest = [0.0]

    def observer(t, state):
        farthest[0] = max(farthest[0], float(state["x"].max()))

    # the front only advances (a slope of 30° against a friction of 20°), so observing every 0.02 s finds the
    # farthest node to within a step's travel
    res = df.simulate(terrain, nodes, material, end_time=8.0,
                      output=df.Output(maps=True, observer=observer, observe_interval=0.02),
                      stopping=df.Stopping(at_rest=False))
    h = res.maps["max_flow_height"].values
    front = res.maps.x.values[(h > 0.01 * H0).any(axis=0)].max()
    assert farthest[0] > 120.0  # it ran 90 m
    tip = res.final[res.final[:, X].argmax()]
    share = math.sqrt(tip[VOL] / tip[HV])
    assert share > 0.5 * spacing  # the front has spread and split (debrisflow.refine): its tip nodes are small
    assert 0.0 < front - farthest[0] <= 0.75 * share
    ratio = _map_volume(terrain, res.maps["deposit_height"].values) / res.final[:, VOL].sum()
    assert 0.92 <= ratio <= 1.0


def test_wide_nodes_map_as_the_brute_force_sums_say():
    """Nodes alone on the plan grow ℓ up to the cap (``Numerics.max_smoothing_growth``, 10 on the plan) and become
    *wide* (``neighbours.WIDE``); the map pass takes them from a coarse grid of their own. The deposit map of the
    end state equals the rule of docs/model.md §9 summed by brute force over every node."""
    from debrisflow.sph import ELL

    terrain = df.Terrain.inclined_plane(slope_deg=0.0, length=160.0, width=120.0, spacing=1.0)
    block = df.NodeSet.from_thickness(
        terrain, lambda x, y: np.where((np.abs(x - 50.0) <= 10.0) & (np.abs(y - 60.0) <= 10.0), 1.0, 0.0),
        spacing=2.0)
    lone_x = np.array([110.0, 125.0, 140.0, 95.0])
    lone_y = np.array([30.0, 90.0, 60.0, 100.0])
    m = float(np.median(block.volume))
    nodes = df.NodeSet(x=np.r_[block.x, lone_x], y=np.r_[block.y, lone_y], volume=np.r_[block.volume, [m] * 4],
                       height=np.r_[block.height, [1.0] * 4])
    material = df.Material(density=2000.0, rheology=df.Rheology(law="coulomb", friction_angle=40.0))
    res = df.simulate(terrain, nodes, material, end_time=20.0, output=df.Output(maps=True),
                      stopping=df.Stopping(at_rest=False))
    rows = res.final
    ell = rows[:, ELL]
    assert ell.max() > 4.0 * ell.mean()  # the lone nodes are wide
    gx, gy = np.meshgrid(res.maps.x.values, res.maps.y.values)
    px, py = gx.ravel(), gy.ravel()
    num = np.zeros(px.size)
    fill = np.zeros(px.size)
    for j in range(rows.shape[0]):
        r = np.hypot(px - rows[j, X], py - rows[j, Y])
        w = _w2d(r, ell[j])
        num += rows[j, VOL] * w
        fill += rows[j, VOL] / rows[j, HV] * w
    inside = fill >= 0.5
    expect = np.where(inside, num / np.where(inside, fill, 1.0), 0.0).reshape(gx.shape)
    got = np.nan_to_num(res.maps["deposit_height"].values)
    assert np.allclose(got, expect, rtol=1e-9, atol=1e-12)
    # each lone node maps as a disc at its own (now thin) height, far wider than the block's spacing
    for x, y in zip(lone_x, lone_y, strict=True):
        near = np.hypot(gx - x, gy - y) < 3.0
        assert np.all(got[near] > 0.0) and got[near].max() < 0.05


def _w2d(r, ell):
    q = r / ell
    s = 10.0 / (7.0 * math.pi * ell * ell)
    return s * np.where(q < 1.0, 1.0 - 1.5 * q**2 + 0.75 * q**3, np.where(q < 2.0, 0.25 * (2.0 - q) ** 3, 0.0))
