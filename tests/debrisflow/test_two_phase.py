"""Two-phase model, model levels, screens by label, observer, erosion (docs/model.md §2, §3, §6, §7)."""

import math

import numpy as np
import pytest

from debrisflow import (InputError, Material, NodeSet, Output, Physics, PorePressure, Rheology, Stopping, Terrain,
                        TwoPhase, simulate)
from debrisflow import verification as v
from debrisflow.erosion import Erosion
from debrisflow.levels import choose_level
from debrisflow.simulation import split_phases
from debrisflow.sph import (DPB, FLUID, H, HS, HV, HW, ID, NCOL, OVX, OVY, PHASE, POR, SOLID, VOL, VX, X)
from debrisflow.twophase import drag_coefficient, pack_params, relax_drag

N0 = 0.42
RHO_S, RHO_W = 2400.0, 1000.0
MIX = Material(density=(1 - N0) * RHO_S + N0 * RHO_W, porosity=N0,
               rheology=Rheology(law="frictional", friction_angle=30.0))


def _tp(vt=1e-3):
    return pack_params(two_phase=True, solid_density=RHO_S, fluid_density=RHO_W, min_porosity=0.4,
                       residual_saturation=0.0, drag_law="anderson_jackson", hydraulic_conductivity=None,
                       terminal_velocity=vt, exponent=2.0, bulk_modulus=1e6, porosity_gradient=False)


def _pair(vs, vw, hs=0.58, hw=0.42):
    """A solid and a fluid row at one point with the relative velocity interpolated as the kernel would."""
    rows = np.zeros((2, NCOL))
    rows[0, PHASE], rows[1, PHASE] = SOLID, FLUID
    rows[:, HS], rows[:, HW], rows[:, POR] = hs, hw, hw / (hs + hw)
    rows[0, VX], rows[1, VX] = vs, vw
    rows[:, OVX] = vs - vw
    rows[:, OVY] = 0.0
    return rows


@pytest.mark.parametrize("vt, dt", [(1.0, 1e-3), (1e-3, 1e-2), (1e-5, 0.05)])
def test_drag_keeps_mixture_momentum_and_relaxes_relative_velocity_exactly(vt, dt):
    tp = _tp(vt)
    rows = _pair(2.0, -1.0)
    ms, mw = RHO_S * 0.58, RHO_W * 0.42
    vs, _ = relax_drag(rows, 0, 2.0, 0.0, dt, tp, 9.81)
    vw, _ = relax_drag(rows, 1, -1.0, 0.0, dt, tp, 9.81)
    cd = drag_coefficient(N0, tp, 9.81)
    beta = 1.0 * cd * (1 / ms + 1 / mw)
    assert ms * vs + mw * vw == pytest.approx(ms * 2.0 + mw * -1.0, rel=1e-12)
    assert vs - vw == pytest.approx(3.0 * math.exp(-beta * dt), rel=1e-9, abs=1e-12)
    if vt <= 1e-3:  # stiff: locked within one step, no overshoot
        assert abs(vs - vw) < 1e-12 and min(2.0, -1.0) <= vs <= 2.0


def test_split_phases_volumes_and_ids():
    rows = np.zeros((3, NCOL))
    rows[:, VOL] = [1.0, 2.0, 3.0]
    rows[:, HV] = 2.0
    rows[:, ID] = np.arange(3)
    out = split_phases(rows, N0)
    assert out.shape == (6, NCOL)
    np.testing.assert_allclose(out[:3, VOL] + out[3:, VOL], rows[:, VOL])
    np.testing.assert_allclose(out[3:, VOL] / rows[:, VOL], N0)
    assert list(out[:, ID]) == [0, 1, 2, 3, 4, 5]
    assert list(out[:, PHASE]) == [SOLID] * 3 + [FLUID] * 3


def test_auto_level_follows_the_characteristic_times():
    h, spacing = np.full(10, 10.0), 0.5

    def pick(**pp):
        return choose_level("auto", MIX, PorePressure(initial_ratio=1.0, exponent=2.0, poisson_ratio=0.3, **pp),
                            TwoPhase(min_porosity=0.4), None, h, spacing, end_time=10.0, cfl=0.3, g=9.81)

    locked = pick(terminal_velocity=1e-7, stiffness=1e6)
    drained = pick(terminal_velocity=1.0, stiffness=1e9)
    debris = pick(terminal_velocity=1.0, stiffness=1e6)
    assert (locked.level, drained.level, debris.level) == ("1P+pwp", "2P", "2P+pwp")
    assert locked.relaxation_time < 0.01 * locked.time_step_scale
    assert drained.consolidation_time < 0.01 * drained.propagation_time
    assert debris.consolidation_time > 0.01 * debris.propagation_time and debris.relaxation_time > 0
    d = debris.to_dict()
    assert d["level"] == "2P+pwp" and d["tc_s"] > 0 and "tr =" in d["reason"]
    # no pore-fluid description: one-phase
    assert choose_level("auto", MIX, None, None, None, h, spacing, end_time=10.0, cfl=0.3, g=9.81).level == "1P"


def test_auto_run_records_its_level_and_matches_the_full_model():
    full, r_full = v.seed_chapter4_run(terminal_velocity=1e-7, dx=1.0, model="2P+pwp")
    auto, r_auto = v.seed_chapter4_run(terminal_velocity=1e-7, dx=1.0, model="auto")
    assert auto.attrs["model"] == "1P+pwp" and full.attrs["model"] == "2P+pwp"
    assert auto.attrs["model_choice"]["tr_s"] < auto.attrs["model_choice"]["dt_s"]
    assert abs(r_auto - r_full) <= 0.02 * r_full


def test_two_screens_book_their_drained_volume_and_mass_balances():
    terrain = v._flume(700.0, -300.0, 0.25)
    nodes = v._line_nodes(-10.0, 10.0, 1.0, 10.0, terrain.dy)
    screens = np.zeros(terrain.shape, dtype=np.int64)
    x = terrain.x
    screens[:, (x >= 20) & (x < 25)] = 1
    screens[:, (x >= 30) & (x < 40)] = 2
    from debrisflow import Numerics

    physics = Physics(pore_pressure=PorePressure(initial_ratio=1.0, terminal_velocity=1.0, exponent=2.0,
                                                 stiffness=1e6, poisson_ratio=0.3),
                      two_phase=TwoPhase(min_porosity=0.4), screens=screens, model="2P+pwp")
    res = simulate(terrain, nodes, MIX, end_time=10.0, physics=physics, numerics=Numerics(dimension=1),
                   output=Output(maps=False), stopping=Stopping(at_rest=False))
    vol = res.volume
    by = vol["drained_by_screen"]
    assert set(by) == {1, 2} and by[1] > 0 and by[2] > 0
    assert by[1] + by[2] == pytest.approx(vol["drained"], rel=1e-12)
    assert vol["released"] == pytest.approx(vol["final"] + vol["left_terrain"] + vol["drained"], rel=1e-12)
    # the solid never passes through a screen
    solid0 = vol["released"] * (1 - N0)
    assert vol["final_solid"] + vol["left_terrain"] == pytest.approx(solid0, rel=1e-12)
    assert float(res.final[:, POR].min()) >= 0.4 - 1e-12


def test_observer_sees_the_state_at_intervals_and_at_the_end():
    seen = []
    terrain = Terrain.inclined_plane(slope_deg=20.0, length=100.0, width=40.0, spacing=2.0, y0=-20.0)
    nodes = NodeSet.from_thickness(terrain, lambda x, y: np.ones_like(x), spacing=2.0, bounds=(10, 20, -5, 5))
    res = simulate(terrain, nodes, Material(), end_time=2.0,
                   output=Output(maps=False, observer=lambda t, s: seen.append((t, s)), observe_interval=0.5),
                   stopping=Stopping(at_rest=False))
    times = [t for t, _ in seen]
    assert times[0] == 0.0 and times[-1] == pytest.approx(res.time)
    np.testing.assert_allclose(times[1:-1], [0.5, 1.0, 1.5, 2.0][: len(times) - 2])
    state = seen[-1][1]
    assert set(state) >= {"id", "phase", "x", "y", "vx", "vy", "speed", "height", "volume"}
    np.testing.assert_allclose(np.sort(state["x"]), np.sort(res.final[:, X]))


def test_per_node_initial_ratio():
    terrain = Terrain.inclined_plane(slope_deg=0.0, length=40.0, width=40.0, spacing=2.0)
    base = NodeSet.from_thickness(terrain, lambda x, y: np.ones_like(x), spacing=2.0, bounds=(10, 20, 10, 20))
    ru = np.where(base.x < 15, 0.0, 1.0)
    nodes = NodeSet(x=base.x, y=base.y, volume=base.volume, height=base.height, initial_ratio=ru)
    res = simulate(terrain, nodes, MIX, end_time=1e-3,
                   physics=Physics(pore_pressure=PorePressure(initial_ratio=0.5, consolidation_coefficient=1e-6,
                                                              hydraulic_conductivity=1e-6)),
                   output=Output(maps=False, snapshot_times=(0.0,)), stopping=Stopping(max_steps=1))
    dpb = res.snapshots.basal_excess_pore_pressure.isel(time=0).values[:base.count]  # the release's own IDs
    rho_sub = MIX.density - 1000.0
    np.testing.assert_allclose(dpb, ru * rho_sub * 9.81 * base.height, rtol=1e-12)
    with pytest.raises(InputError, match="initial_ratio"):
        NodeSet(x=base.x, y=base.y, volume=base.volume, height=base.height, initial_ratio=ru + 2.0)


def test_erosion_grows_a_node_as_exp_es_s():
    terrain = Terrain.inclined_plane(slope_deg=20.0, length=400.0, width=40.0, spacing=2.0, y0=-20.0)
    nodes = NodeSet(x=np.array([20.0]), y=np.array([0.0]), volume=np.array([1.0]), height=np.array([0.1]))
    es = 0.01
    track = []
    res = simulate(terrain, nodes, Material(density=2000.0, rheology=Rheology(law="frictionless")), end_time=5.0,
                   physics=Physics(erosion=Erosion(depth=np.full(terrain.shape, 1e6), rate=es)),
                   output=Output(maps=True, observer=lambda t, s: track.append(s["x"][0]), observe_interval=0.05),
                   stopping=Stopping(at_rest=False))
    path = float(np.sum(np.abs(np.diff(track)))) / math.cos(math.radians(20.0))
    assert res.final[0, VOL] == pytest.approx(math.exp(es * path), rel=0.02)
    assert res.volume["entrained"] == pytest.approx(res.final[0, VOL] - 1.0, rel=1e-12)
    cell = terrain.dx * terrain.dy
    assert float(res.maps.erosion_depth.sum()) * cell == pytest.approx(res.volume["entrained"], rel=1e-9)
    assert res.maps.erosion_depth.attrs["units"] == "m"


def test_erosion_is_limited_by_the_erodible_depth():
    terrain = Terrain.inclined_plane(slope_deg=25.0, length=200.0, width=40.0, spacing=2.0, y0=-20.0)
    nodes = NodeSet.from_thickness(terrain, lambda x, y: np.ones_like(x), spacing=1.0, bounds=(10, 20, -5, 5))
    depth = np.where(terrain.x[None, :] > 40.0, 0.05, 0.0) * np.ones(terrain.shape)
    res = simulate(terrain, nodes, Material(rheology=Rheology(law="frictional", friction_angle=15.0)),
                   end_time=6.0, physics=Physics(erosion=Erosion(depth=depth, rate=0.05)),
                   stopping=Stopping(at_rest=False))
    ero = res.maps.erosion_depth.values
    assert ero.max() <= 0.05 + 1e-12 and ero[:, terrain.x <= 39.0].max() == 0.0
    vol = res.volume
    assert vol["entrained"] > 0
    assert vol["final"] + vol["left_terrain"] == pytest.approx(vol["released"] + vol["entrained"], rel=1e-12)
    assert terrain.surface_grids()[..., 0].max() == pytest.approx(terrain.elevation.max())  # terrain untouched


@pytest.mark.parametrize("kwargs, match", [
    (dict(model="3P"), "unknown model"),
    (dict(model="2P"), "needs pore_pressure"),
    (dict(model="2P", pore_pressure=PorePressure(consolidation_coefficient=1e-3)), "drag law"),
    (dict(model="2P", two_phase=TwoPhase(min_porosity=0.5),
          pore_pressure=PorePressure(terminal_velocity=1.0, exponent=2.0, stiffness=1e6, poisson_ratio=0.3)),
     "min_porosity"),
    (dict(erosion=Erosion(depth=np.zeros((3, 3)), rate=0.01)), "erosion depth grid shape"),
    (dict(screens=-np.ones((21, 21)), pore_pressure=PorePressure(consolidation_coefficient=1e-3)), "labels"),
])
def test_bad_two_phase_inputs_name_the_parameter(kwargs, match):
    terrain = Terrain.inclined_plane(slope_deg=10.0, length=40.0, width=40.0, spacing=2.0)
    nodes = NodeSet.from_thickness(terrain, lambda x, y: np.ones_like(x), spacing=2.0, bounds=(10, 20, 10, 20))
    with pytest.raises(InputError, match=match):
        simulate(terrain, nodes, MIX, end_time=1.0, physics=Physics(**kwargs))


def test_two_phase_parameters_are_checked():
    with pytest.raises(InputError, match="min_porosity"):
        TwoPhase(min_porosity=1.2)
    with pytest.raises(InputError, match="residual_saturation"):
        TwoPhase(residual_saturation=-0.1)
    with pytest.raises(InputError, match="Es"):
        Erosion(depth=np.zeros((2, 2)), rate=-1.0)
    with pytest.raises(InputError, match=">= 0"):
        Erosion(depth=-np.ones((2, 2)), rate=0.1)


def test_over_a_screen_total_basal_pore_pressure_vanishes_and_fluid_runs_ahead():
    res, _ = v.seed_chapter4_run(terminal_velocity=1.0, screen_length=10.0, dx=1.0)
    f = res.final
    on = (f[:, PHASE] == SOLID) & (f[:, X] >= 20.0) & (f[:, X] < 30.0) & (f[:, H] > 1e-3)
    assert on.any()
    from debrisflow.sph import SAT

    total = 1000.0 * 9.81 * f[on, SAT] * f[on, H] + f[on, DPB]
    np.testing.assert_allclose(total, 0.0, atol=1e-6)
    assert np.all(f[on, DPB] < 0)
    assert res.volume["drained"] > 0


def test_release_areas_with_their_own_basal_law():
    """Two blocks side by side on a 30° plane, one on φ = 10°, one on φ = 40° (it cannot move): per-node rheology."""
    terrain = Terrain.inclined_plane(slope_deg=30.0, length=200.0, width=60.0, spacing=2.0, y0=-30.0)
    base = NodeSet.from_thickness(terrain, lambda x, y: np.ones_like(x), spacing=1.0, bounds=(10, 20, -25, 25))
    index = np.where(base.y < 0, 0, 1)
    nodes = NodeSet(x=base.x, y=base.y, volume=base.volume, height=base.height, rheology_index=index)
    laws = [Rheology(law="frictional", friction_angle=10.0), Rheology(law="frictional", friction_angle=40.0)]
    res = simulate(terrain, nodes, Material(), end_time=3.0, physics=Physics(rheologies=laws),
                   output=Output(maps=False), stopping=Stopping(at_rest=False))
    f = res.final
    f = f[f[:, ID] < base.count]  # the release's own nodes (a daughter of a split has a new ID)
    ids = f[:, ID].astype(int)
    moved = f[:, X] - base.x[ids]
    slow = index[ids] == 1
    assert moved[~slow].mean() > 10.0  # (g sin30 - g cos30 tan10) t²/2 ≈ 15 m
    # held by φ = 40° (only its free edges slump a little under their own pressure gradient)
    assert np.median(moved[slow]) == 0.0 and moved[slow].mean() < 0.2
    assert res.attrs["rheologies"][1]["friction_angle"] == 40.0
    with pytest.raises(InputError, match="rheology_index goes up to 1"):
        simulate(terrain, nodes, Material(), end_time=1.0, physics=Physics(rheologies=laws[:1]))
    with pytest.raises(InputError, match="rheology_index"):
        NodeSet(x=base.x, y=base.y, volume=base.volume, height=base.height, rheology_index=-index)
