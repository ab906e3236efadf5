"""Resistance areas (debrisflow.Resistance, [resistance], hazard.inputs.resistance): the drag against its closed form,
the implicit update that never reverses a node, bit-identical runs outside the areas, the scene section's bad inputs,
the outputs, and the Kot scene's shipped layer.

Closed form: a uniform layer sliding on a flat, frictionless, doubly periodic bed through a uniform area has
dv/dt = -k v², k = (c_res / 2) min(h, h_eff) / h, so v(t) = v0 / (1 + k v0 t).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import geopandas as gpd
import hazard_scenes as hs
import numpy as np
import pytest

import debrisflow as df
from debrisflow.rheology import implicit_speed
from debrisflow.sph import VOL, X
from hazard import HazardInputError, Scene, run_scene
from hazard.pipeline.prepare import prepare

KOT = Path(__file__).resolve().parents[2] / "hazard" / "data" / "kot"
G = 9.81
V0 = 10.0  # m/s
TIMES = (1.0, 2.0, 5.0, 10.0)  # s


# ------------------------------------------------------------------------------------------- closed form
def _sliding(c_res, *, height=1.0, effective_height=math.inf, max_dt=0.05, spacing=1.0):
    """A uniform layer of ``height`` m sliding at V0 on a flat frictionless periodic bed (20 m x 20 m) through a
    resistance area covering all of it; returns (result, mean speed at TIMES)."""
    terrain = df.Terrain(np.zeros((10, 10)), dx=2.0, dy=2.0, periodic=(True, True))
    nodes = df.NodeSet.from_thickness(terrain, lambda x, y: np.full_like(x, height), spacing=spacing)
    nodes = df.fit_volumes(terrain, nodes, df.Numerics())
    nodes = df.NodeSet(x=nodes.x, y=nodes.y, volume=nodes.volume, height=nodes.height,
                       vx=np.full(nodes.count, V0))
    res = df.simulate(terrain, nodes, df.Material(density=1000.0, rheology=df.Rheology(law="frictionless")),
                      end_time=max(TIMES), numerics=df.Numerics(max_dt=max_dt),
                      output=df.Output(maps=False, snapshot_times=TIMES), stopping=df.Stopping(at_rest=False),
                      physics=df.Physics(resistance=df.Resistance(np.full(terrain.shape, c_res),
                                                                  effective_height=effective_height)))
    speed = np.nanmean(res.snapshots["speed"].values, axis=1)
    return res, speed


def _exact(k):
    return V0 / (1.0 + k * V0 * np.asarray(TIMES))


def test_layer_slows_as_the_closed_form_says_first_order_in_the_step():
    c = 0.05  # 1/m: k = 0.025 1/m, the speed falls from 10 to 2.86 m/s over 10 s
    coarse, v_coarse = _sliding(c, max_dt=0.05)
    fine, v_fine = _sliding(c, max_dt=0.025)
    err_coarse = np.abs(v_coarse - _exact(c / 2)) / _exact(c / 2)
    err_fine = np.abs(v_fine - _exact(c / 2)) / _exact(c / 2)
    # measured: 1.1e-3, 1.7e-3, 2.2e-3, 2.2e-3 at dt = 0.05 s; half that at 0.025 s (the implicit update is
    # first order; the layer is uniform, so the node spacing does not enter)
    assert np.all(err_coarse < 2.5e-3) and np.all(err_coarse > 5e-4), err_coarse
    np.testing.assert_allclose(err_fine / err_coarse, 0.5, atol=0.02)
    assert coarse.attrs["resistance"] == {"cells": 100, "coefficient_max_per_m": c, "effective_height_m": math.inf}
    # all nodes alike: the layer stays uniform
    assert np.nanmax(fine.snapshots["speed"].values[-1]) - np.nanmin(fine.snapshots["speed"].values[-1]) < 1e-9


def test_effective_height_caps_the_column_the_drag_acts_on():
    # h_eff = 0.5 m on a 1 m layer halves k
    _, v = _sliding(0.05, effective_height=0.5)
    exact = _exact(0.05 / 2 * 0.5)
    assert np.all(np.abs(v - exact) / exact < 1.5e-3), v
    # and a cap above the flow changes nothing
    _, tall = _sliding(0.05, effective_height=5.0)
    _, whole = _sliding(0.05)
    np.testing.assert_array_equal(tall, whole)


@pytest.mark.parametrize("rheology, sigma", [
    (df.Rheology(law="frictionless"), 0.0),
    (df.Rheology(law="newtonian", viscosity=20.0), 0.0),
    (df.Rheology(law="voellmy", friction_angle=20.0, turbulence=400.0), 2e4),
    (df.Rheology(law="bingham", viscosity=20.0, yield_stress=200.0), 0.0),
], ids=lambda v: getattr(v, "law", None))
def test_implicit_drag_slows_never_reverses_and_solves_the_update(rheology, sigma):
    h, rho, dt, trial = 1.0, 2000.0, 0.1, 12.0
    law, rh = rheology.code, np.array([rheology.kernel_args()])
    without = implicit_speed(law, rh, 0, trial, dt, h, rho, sigma, G)
    assert implicit_speed(law, rh, 0, trial, dt, h, rho, sigma, G, 0.0) == without
    previous = without
    for drag in (1e-3, 1e-2, 1.0, 1e3, 1e9):
        s = implicit_speed(law, rh, 0, trial, dt, h, rho, sigma, G, drag)
        assert 0.0 < s < previous <= trial
        previous = s
    # the speed solves s = s* - dt tau_b(s)/(rho h) - dt drag s^2 (tau_b from the law's own update without drag)
    drag = 0.05
    s = implicit_speed(law, rh, 0, trial, dt, h, rho, sigma, G, drag)
    # the basal law alone, started from the trial speed less the drag, lands on the same s
    back = implicit_speed(law, rh, 0, trial - dt * drag * s * s, dt, h, rho, sigma, G)
    assert back == pytest.approx(s, rel=1e-10)


def test_resistance_input_checks():
    with pytest.raises(df.InputError, match="resistance coefficient must be finite and >= 0"):
        df.Resistance(np.full((3, 3), -0.1))
    with pytest.raises(df.InputError, match="effective_height must be > 0"):
        df.Resistance(np.zeros((3, 3)), effective_height=0.0)
    terrain = df.Terrain(np.zeros((4, 4)), dx=1.0, dy=1.0)
    nodes = df.NodeSet.from_thickness(terrain, lambda x, y: np.ones_like(x), spacing=1.0)
    with pytest.raises(df.InputError, match=r"resistance coefficient grid shape \(3, 3\) differs"):
        df.simulate(terrain, nodes, df.Material(rheology=df.Rheology(law="frictionless")), end_time=1.0,
                    physics=df.Physics(resistance=df.Resistance(np.zeros((3, 3)))))


# ------------------------------------------------------------------------------------------- in a scene
@pytest.fixture(scope="module")
def plane(tmp_path_factory):
    folder = tmp_path_factory.mktemp("resistance")
    return Scene.from_toml(hs.write_scene(folder)).replace(end_time=40.0)


@pytest.fixture(scope="module")
def free(plane):
    return run_scene(plane)


def _forest(xmin, xmax, ymin=5.0, ymax=145.0, **attributes) -> gpd.GeoDataFrame:
    return gpd.GeoDataFrame({k: [v] for k, v in attributes.items()}, geometry=[hs.box(xmin, xmax, ymin, ymax)],
                            crs=hs.CRS)


def test_outside_the_areas_nothing_changes(plane, free):
    # a forest on the flat's far end, 150 m beyond where the flow stops: bit-identical to no resistance
    far = run_scene(plane.replace(resistance={"path": _forest(360.0, 395.0), "coefficient": 0.5}))
    assert far.simulation.steps == free.simulation.steps
    np.testing.assert_array_equal(far.simulation.final, free.simulation.final)
    for name in free.maps.data_vars:
        np.testing.assert_array_equal(far.maps[name].values, free.maps[name].values)
    assert far.summary["resistance"][0]["cells"] == 7 * 28


def _band(result, name, xmin, xmax) -> np.ndarray:
    """Map ``name`` over the cells with xmin < x < xmax (m from the DTM's west edge)."""
    ds = result.maps
    x = ds.x.values - hs.X0
    return ds[name].values[:, (x > xmin) & (x < xmax)]


def test_forest_on_the_slope_slows_the_flow(plane, free):
    # 80 m of forest on the lower slope: the flow runs through it at ~4.7 m/s instead of ~7.3 m/s (measured) and
    # arrives at its lower edge ~5 s later; it still reaches the flat (the slope below re-accelerates it a little)
    forest = run_scene(plane.replace(resistance={"path": _forest(100.0, 180.0, name="wood"), "coefficient": 0.1,
                                                 "name_attribute": "name"}))
    assert np.nanmax(_band(free, "max_flow_speed", 160.0, 180.0)) > 7.0
    assert np.nanmax(_band(forest, "max_flow_speed", 160.0, 180.0)) < 0.7 * np.nanmax(
        _band(free, "max_flow_speed", 160.0, 180.0))
    assert np.nanmin(_band(forest, "arrival_time", 175.0, 180.0)) > np.nanmin(
        _band(free, "arrival_time", 175.0, 180.0)) + 3.0
    # to within the front's split offsets: the front nodes split at other times in the two runs (measured +1.2 m)
    assert np.max(forest.simulation.final[:, X]) <= np.max(free.simulation.final[:, X]) + 2.0
    assert forest.simulation.final[:, VOL].sum() == pytest.approx(free.simulation.final[:, VOL].sum(), rel=1e-12)
    (area,) = forest.summary["resistance"]
    assert area == {"name": "wood", "area_m2": pytest.approx(80.0 * 140.0), "cells": 16 * 28,
                    "coefficient_per_m": 0.1, "effective_height_m": None}


def test_scene_hash_without_resistance_is_unchanged(plane):
    with_it = plane.replace(resistance={"path": _forest(100.0, 180.0)})
    assert with_it.hash() != plane.hash()
    assert with_it.replace(resistance=None).hash() == plane.hash()
    assert with_it.replace(coefficient=0.05).hash() != with_it.hash()


_message = hs.prepare_error


def test_polygon_without_the_coefficient_attribute(plane):
    msg = _message(plane.replace(resistance={"path": _forest(100.0, 180.0, c=0.1), "coefficient_attribute": "cres"}))
    assert "<resistance GeoDataFrame>: attribute 'cres': missing from the layer" in msg
    assert "add a numeric field 'cres' (resistance coefficient c_res, 1/m) or name one of ['c']" in msg


def test_negative_coefficient(plane):
    with pytest.raises(HazardInputError) as e:
        plane.replace(resistance={"path": _forest(100.0, 180.0), "coefficient": -0.1})
    assert "[resistance] coefficient: must be >= 0, got -0.1" in str(e.value)
    msg = _message(plane.replace(resistance={"path": _forest(100.0, 180.0, c=-0.1), "coefficient_attribute": "c"}))
    assert "feature 0 attribute 'c': resistance coefficient c_res is -0.1, must be finite and >= 0" in msg


def test_polygons_outside_the_dtm(plane):
    far = _forest(100.0, 180.0)
    far["geometry"] = far.geometry.translate(0.0, 5_000.0)
    msg = _message(plane.replace(resistance={"path": far}))
    assert "feature 0 geometry: resistance polygon lies outside the DTM" in msg
    msg = _message(plane.replace(resistance={"path": _forest(100.0, 180.0, ymax=170.0)}))
    assert "resistance polygon extends outside the DTM" in msg and "clip it to the DTM or extend the DTM" in msg


def test_lines_instead_of_polygons(plane):
    lines = gpd.GeoDataFrame(geometry=[hs.line(150.0, 5.0, 150.0, 145.0)], crs=hs.CRS)
    msg = _message(plane.replace(resistance={"path": lines}))
    assert "feature 0 geometry: is a LineString; resistance polygons must be Polygon or MultiPolygon" in msg


def test_bad_resistance_exits_2_on_the_command_line(tmp_path):
    gpd.GeoDataFrame(geometry=[hs.line(150.0, 5.0, 150.0, 145.0)], crs=hs.CRS).to_file(tmp_path / "forest.gpkg",
                                                                                       layer="forest")
    p = hs.run_cli_with_section(tmp_path, '[resistance]\npath = "forest.gpkg"\nlayer = "forest"\n')
    assert p.returncode == 2, p.stderr
    assert "forest.gpkg: feature 0 geometry: is a LineString; resistance polygons must be" in p.stderr
    assert "Traceback" not in p.stderr and not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------------------------- Kot
KOT_RESISTANCE = {"path": str(KOT / "features.gpkg"), "layer": "resistance"}


@pytest.fixture(scope="module")
def kot(tmp_path_factory):
    return hs.run_kot(tmp_path_factory.mktemp("kot"), resistance=KOT_RESISTANCE)


def test_kot_layer_rasterised_with_the_default_coefficient(kot):
    result, _ = kot
    layer = gpd.read_file(KOT / "features.gpkg", layer="resistance")
    assert len(layer) == 2 and layer["id"].isna().all()  # the shipped layer: no attributes to read
    p = result.prepared
    assert [a.name for a in p.resistance_areas] == ["resistance_1", "resistance_2"]
    assert [a.coefficient for a in p.resistance_areas] == [0.02, 0.02]
    cell = p.grid.terrain.dx * p.grid.terrain.dy
    for a, poly in zip(p.resistance_areas, layer.geometry.values, strict=True):
        assert a.cells * cell == pytest.approx(poly.area, rel=0.02)
    assert set(np.unique(p.resistance_coefficient)) == {0.0, 0.02}
    assert result.simulation.attrs["resistance"]["cells"] == int(np.sum(p.resistance_coefficient > 0))


def test_kot_summary_measures_and_quicklook_list_the_areas(kot):
    from hazard.pipeline.quicklook import quicklook_figure

    result, out = kot
    summary = json.loads((out / "summary.json").read_text())
    areas = summary["resistance"]
    assert [a["name"] for a in areas] == ["resistance_1", "resistance_2"]
    assert [round(a["area_m2"]) for a in areas] == [71453, 56460]
    assert summary["scene_content"]["resistance"]["layer"] == "resistance"
    layer = gpd.read_file(out / "measures.gpkg", layer="resistance")
    assert layer["coefficient_per_m"].tolist() == [0.02, 0.02] and layer.crs.to_epsg() == 31287
    # the written layer reads back as the same resistance areas
    again = prepare(result.prepared.scene.replace(resistance={"path": str(out / "measures.gpkg"),
                                                              "layer": "resistance", "name_attribute": "name",
                                                              "coefficient_attribute": "coefficient_per_m"}))
    np.testing.assert_array_equal(again.resistance_coefficient, result.prepared.resistance_coefficient)
    fig = quicklook_figure(result)
    ax = fig.axes[0]
    assert "resistance area" in [t.get_text() for t in ax.get_legend().get_texts()]
    assert [t.get_text() for t in ax.texts if t.get_gid() == "resistance_name"] == ["resistance_1", "resistance_2"]


def test_two_phase_drag_slows_both_phases():
    # 2P+pwp on a 30° plane, resistance everywhere against none: both node sets end slower, none reversed
    from debrisflow.sph import FLUID, PHASE, SOLID, SPEED

    terrain = df.Terrain.inclined_plane(slope_deg=30.0, length=80.0, width=30.0, spacing=1.0)
    nodes = df.NodeSet.from_thickness(
        terrain, lambda x, y: np.where((x > 5) & (x < 15) & (y > 10) & (y < 20), 1.0, 0.0), spacing=1.0)
    material = df.Material(density=2000.0, porosity=0.4,
                           rheology=df.Rheology(law="voellmy", friction_angle=20.0, turbulence=400.0))
    pp = df.PorePressure(hydraulic_conductivity=1e-4, oedometer_modulus=5e7, initial_ratio=0.5)
    runs = [df.simulate(terrain, nodes, material, end_time=5.0,
                        physics=df.Physics(pore_pressure=pp, model="2P+pwp", resistance=r),
                        output=df.Output(maps=False))
            for r in (None, df.Resistance(np.full(terrain.shape, 0.2)))]
    for phase in (SOLID, FLUID):
        free, slowed = (r.final[r.final[:, PHASE] == phase] for r in runs)
        assert slowed[:, SPEED].mean() < 0.8 * free[:, SPEED].mean()
        assert slowed[:, X].max() < free[:, X].max()
