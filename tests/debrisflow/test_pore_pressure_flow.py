"""The 1P+pwp model (docs/model.md §2, §5, §6): pore pressure carried by the flow reduces basal friction, consolidation
takes it back, screens drain it."""

import numpy as np
import pytest

import debrisflow as df
from debrisflow import InputError
from debrisflow import verification as v
from debrisflow.sph import X


@pytest.fixture(scope="module")
def scene():
    terrain = v._chute_terrain(2.0, 30.0, 120.0, 300.0, 60.0)
    nodes = df.NodeSet.from_thickness(terrain, lambda x, y: np.where(np.abs(y) < 10.0, 2.0, 0.0), spacing=2.0,
                                      bounds=(20.0, 40.0, -10.0, 10.0))
    material = df.Material(density=2000.0, porosity=0.4, rheology=df.Rheology(law="frictional",
                                                                              friction_angle=35.0))
    return terrain, nodes, material


def _run(scene, ru, cv, screens=None, output=None):
    terrain, nodes, material = scene
    pp = df.PorePressure(initial_ratio=ru, consolidation_coefficient=cv, hydraulic_conductivity=1e-4)
    return df.simulate(terrain, nodes, material, end_time=200.0, physics=df.Physics(pore_pressure=pp, screens=screens),
                       output=output)


def test_pore_pressure_lengthens_runout_and_consolidation_shortens_it(scene):
    dry = _run(scene, 0.0, 1e-2)
    liquefied = _run(scene, 1.0, 1e-2)
    fast = _run(scene, 1.0, 1.0)
    assert liquefied.attrs["model"] == "1P+pwp"
    front = {name: r.final[:, X].max() for name, r in (("dry", dry), ("liq", liquefied), ("fast", fast))}
    # φ = 35° > 30°: without excess pore pressure the block barely leaves the slope
    assert front["liq"] > front["fast"] > front["dry"]
    assert front["liq"] > 1.5 * front["dry"]
    assert all(r.status == "all nodes at rest" for r in (dry, liquefied, fast))
    # the release starts at Ru = 1: Δpb = ρ' g h = (2000 - 1000) 9.81 * 2 m cos 30° ≈ 17 kPa
    peak = float(liquefied.maps.max_basal_excess_pore_pressure.max())
    assert 15.0 < peak < 20.0
    assert liquefied.maps.max_basal_excess_pore_pressure.attrs["units"] == "kPa"


def test_screen_drains_the_base_and_shortens_runout(scene):
    terrain = scene[0]
    free = _run(scene, 1.0, 1e-2)
    screens = np.zeros(terrain.shape, dtype=bool)
    screens[:, (terrain.x > 130.0) & (terrain.x < 150.0)] = True
    screened = _run(scene, 1.0, 1e-2, screens=screens,
                    output=df.Output(snapshot_times=tuple(float(t) for t in range(2, 20))))
    assert screened.final[:, X].max() < free.final[:, X].max() - 20.0
    assert screened.volume["drained"] > 0.0
    snaps = screened.snapshots
    x = snaps["x"].values
    dpb = snaps["basal_excess_pore_pressure"].values
    over = (x > 131.0) & (x < 149.0)  # well inside the screen's cells
    assert over.sum() > 50
    # a node over a screen has a drained base: total basal pore pressure 0, so negative excess (docs/model.md §6)
    assert np.all(dpb[over] < 0.0)
    assert np.nanmax(dpb[(x > 40.0) & (x < 120.0)]) > 0.0  # upstream of it the excess is still positive


def test_pore_pressure_needs_porosity_and_screens_need_pore_pressure(scene):
    terrain, nodes, _ = scene
    pp = df.PorePressure(initial_ratio=1.0, consolidation_coefficient=1e-2, hydraulic_conductivity=1e-4)
    with pytest.raises(InputError, match="porosity"):
        df.simulate(terrain, nodes, df.Material(density=2000.0), end_time=1.0, physics=df.Physics(pore_pressure=pp))
    with pytest.raises(InputError, match="pore_pressure"):
        df.simulate(terrain, nodes, df.Material(density=2000.0), end_time=1.0,
                    physics=df.Physics(screens=np.zeros(terrain.shape, dtype=bool)))
    with pytest.raises(InputError, match="porosity"):
        df.Material(density=2000.0, porosity=1.2)
