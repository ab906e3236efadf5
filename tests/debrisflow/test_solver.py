"""Solver invariants: kernel moments, volume and momentum conservation, nodes leaving the terrain, determinism,
map outputs against their declaration table, and clear errors for bad input."""

import math

import numpy as np
import pytest

import debrisflow as df
from debrisflow import InputError
from debrisflow.maps import OUTPUTS
from debrisflow.sph import VOL, VX, VY, X, dw_cubic, w_cubic


def _square_release(terrain, h=1.0, spacing=1.0, bounds=(10.0, 20.0, 10.0, 20.0)):
    return df.NodeSet.from_thickness(terrain, lambda x, y: np.full_like(x, h), spacing=spacing, bounds=bounds)


@pytest.mark.parametrize("dim", [1, 2])
def test_kernel_has_unit_integral_and_matching_gradient(dim):
    ell = 0.7
    r = np.linspace(0.0, 2 * ell, 20001)
    w = np.array([w_cubic(x, ell, dim) for x in r])
    integral = 2 * np.trapezoid(w, r) if dim == 1 else np.trapezoid(2 * np.pi * r * w, r)
    assert integral == pytest.approx(1.0, rel=1e-6)
    dw = np.array([dw_cubic(x, ell, dim) for x in r])
    assert np.allclose(dw[1:-1], np.gradient(w, r)[1:-1], atol=1e-3 * np.abs(dw).max())


def test_volume_is_conserved_and_momentum_on_a_flat_bed():
    terrain = df.Terrain(np.zeros((40, 40)), dx=1.0, dy=1.0)
    nodes = _square_release(terrain, h=1.0)
    mat = df.Material(density=1000.0, rheology=df.Rheology(law="frictionless"))
    res = df.simulate(terrain, nodes, mat, end_time=2.0, output=df.Output(maps=False),
                      stopping=df.Stopping(at_rest=False))
    assert res.volume["final"] + res.volume["left_terrain"] == pytest.approx(nodes.total_volume, rel=1e-13)
    f = res.final
    momentum = np.abs([np.sum(f[:, VOL] * f[:, VX]), np.sum(f[:, VOL] * f[:, VY])])
    scale = np.sum(f[:, VOL] * np.hypot(f[:, VX], f[:, VY]))
    assert scale > 1.0  # it spread
    assert momentum.max() < 1e-10 * scale


def test_nodes_leaving_the_terrain_are_booked():
    terrain = df.Terrain.inclined_plane(slope_deg=35.0, length=60.0, width=30.0, spacing=1.0)
    nodes = _square_release(terrain, h=1.0, bounds=(30.0, 50.0, 5.0, 25.0))
    mat = df.Material(density=2000.0, rheology=df.Rheology(law="frictional", friction_angle=15.0))
    res = df.simulate(terrain, nodes, mat, end_time=30.0, output=df.Output(maps=False))
    assert res.volume["left_terrain"] > 0.5 * nodes.total_volume
    assert res.volume["nodes_left_terrain"] > 0
    assert res.volume["final"] + res.volume["left_terrain"] == pytest.approx(nodes.total_volume, rel=1e-13)


def test_nodata_cells_remove_nodes():
    z = np.zeros((30, 60))
    mask = np.zeros_like(z, dtype=bool)
    mask[:, 40:] = True  # a hole on the right
    terrain = df.Terrain(z, dx=1.0, dy=1.0, nodata_mask=mask)
    nodes = _square_release(terrain, h=2.0, bounds=(20.0, 36.0, 5.0, 25.0))
    mat = df.Material(density=1000.0, rheology=df.Rheology(law="frictionless"))
    res = df.simulate(terrain, nodes, mat, end_time=5.0, output=df.Output(maps=False),
                      stopping=df.Stopping(at_rest=False))
    assert res.volume["left_terrain"] > 0
    assert res.final[:, X].max() < 39.5 + 1e-9


def test_runs_are_deterministic():
    terrain = df.Terrain.inclined_plane(slope_deg=30.0, length=80.0, width=30.0, spacing=1.0)
    nodes = _square_release(terrain, bounds=(5.0, 15.0, 10.0, 20.0))
    mat = df.Material(density=2000.0, rheology=df.Rheology(law="voellmy", friction_angle=20.0, turbulence=400.0))
    a = df.simulate(terrain, nodes, mat, end_time=5.0)
    b = df.simulate(terrain, nodes, mat, end_time=5.0)
    assert a.steps == b.steps
    assert np.array_equal(a.final, b.final)
    assert np.array_equal(a.maps.max_flow_height.values, b.maps.max_flow_height.values)


def _sliding_layer_steps(speed, end_time=3.0):
    """Steps a uniform 1 m layer on a doubly periodic flat bed (2 m cells) takes over ``end_time``, moving as one
    at ``speed`` (m/s) along x; and its final speeds."""
    terrain = df.Terrain(np.zeros((10, 10)), dx=2.0, dy=2.0, periodic=(True, True))
    nodes = df.NodeSet.from_thickness(terrain, lambda x, y: np.ones_like(x), spacing=1.0)
    nodes = df.fit_volumes(terrain, nodes, df.Numerics())
    nodes = df.NodeSet(x=nodes.x, y=nodes.y, volume=nodes.volume, height=nodes.height,
                       vx=np.full(nodes.count, float(speed)))
    mat = df.Material(density=1000.0, rheology=df.Rheology(law="frictionless"))
    res = df.simulate(terrain, nodes, mat, end_time=end_time, output=df.Output(maps=False),
                      stopping=df.Stopping(at_rest=False))
    return res.steps, np.hypot(res.final[:, VX], res.final[:, VY])


def test_sliding_layer_steps_by_signal_speed_and_bed_crossing_not_bulk_speed():
    # A layer sliding as one has no approaching neighbours: its step is the one at rest (the old
    # C ℓ / (sqrt(g h) + |v|) took 2.3 times as many at 4 m/s) until a node would cross more than
    # cell_crossing = 0.5 of a 2 m cell per step: at 40 m/s, dt = 1 m / 40 m/s exactly.
    at_rest, _ = _sliding_layer_steps(0.0)
    sliding, speed = _sliding_layer_steps(4.0)
    assert 20 <= at_rest <= 40
    assert abs(sliding - at_rest) <= 1
    assert np.allclose(speed, 4.0, rtol=1e-9)
    fast, speed = _sliding_layer_steps(40.0)
    assert fast in (120, 121)  # 120 steps of 0.025 s, and a round-off sliver of time may take one more
    assert np.allclose(speed, 40.0, rtol=1e-9)


def test_maps_follow_their_declaration_table():
    terrain = df.Terrain.inclined_plane(slope_deg=30.0, length=80.0, width=30.0, spacing=1.0)
    nodes = _square_release(terrain, bounds=(5.0, 15.0, 10.0, 20.0))
    mat = df.Material(density=2000.0, rheology=df.Rheology(law="frictional", friction_angle=25.0))
    res = df.simulate(terrain, nodes, mat, end_time=60.0)
    maps = res.maps
    assert set(maps.data_vars) == set(OUTPUTS)
    for name, (_, units, long_name, _) in OUTPUTS.items():
        assert maps[name].dims == ("y", "x")
        assert maps[name].attrs["units"] == units
        assert maps[name].attrs["long_name"] == long_name
    assert maps.attrs["Conventions"] == "CF-1.8"
    # the deposit holds the flow's volume (kernel interpolation integrates to the node volumes)
    cos = math.cos(math.radians(30.0))
    deposit_volume = float(maps.deposit_height.sum()) / cos * terrain.dx * terrain.dy
    assert deposit_volume == pytest.approx(res.volume["final"], rel=0.02)
    assert float(maps.max_flow_height.max()) >= float(maps.deposit_height.max())
    arrived = np.isfinite(maps.arrival_time.values)
    assert arrived.any() and float(np.nanmin(maps.arrival_time)) == 0.0


def test_snapshots_keep_nodes_by_index():
    terrain = df.Terrain(np.zeros((30, 30)), dx=1.0, dy=1.0)
    nodes = _square_release(terrain, bounds=(10.0, 20.0, 10.0, 20.0))
    mat = df.Material(density=1000.0, rheology=df.Rheology(law="frictional", friction_angle=30.0))
    res = df.simulate(terrain, nodes, mat, end_time=3.0, output=df.Output(snapshot_times=(0.0, 1.0, 3.0)))
    snaps = res.snapshots
    assert list(snaps.time.values) == [0.0, 1.0, 3.0]
    assert snaps.sizes["node"] == nodes.count
    assert np.allclose(snaps["x"].sel(time=0.0).values, nodes.x)
    assert snaps["x"].attrs["units"] == "m"


@pytest.mark.parametrize("build,match", [
    (lambda: df.Terrain(np.array([[0.0, np.nan], [0.0, 0.0]])), "NaN"),
    (lambda: df.Terrain(np.zeros((3, 3)), dx=0.0), "dx"),
    (lambda: df.Terrain(np.zeros((3, 3)), dy=-1.0), "dy"),
    (lambda: df.NodeSet(x=[0.0], y=[0.0], volume=[1.0], height=[-1.0]), "height"),
    (lambda: df.NodeSet(x=[0.0], y=[0.0], volume=[1.0], height=[np.nan]), "NaN"),
    (lambda: df.Material(density=-5.0), "density"),
    (lambda: df.Numerics(cfl=0.9), "cfl"),
    (lambda: df.Numerics(cell_crossing=1.5), "cell_crossing"),
    (lambda: df.Numerics(cell_crossing=0.0), "cell_crossing"),
    (lambda: df.Output(arrival_threshold=0.0), "arrival_threshold"),
])
def test_bad_input_names_the_parameter(build, match):
    with pytest.raises(InputError, match=match):
        build()


def test_bad_run_arguments():
    terrain = df.Terrain(np.zeros((10, 10)))
    nodes = df.NodeSet(x=[5.0], y=[5.0], volume=[1.0], height=[1.0])
    with pytest.raises(InputError, match="end_time"):
        df.simulate(terrain, nodes, df.Material(), end_time=0.0)
    with pytest.raises(InputError, match="end_time"):
        df.simulate(terrain, nodes, df.Material(), end_time=float("nan"))
    outside = df.NodeSet(x=[50.0], y=[5.0], volume=[1.0], height=[1.0])
    with pytest.raises(InputError, match="off the terrain"):
        df.simulate(terrain, outside, df.Material(), end_time=1.0)
