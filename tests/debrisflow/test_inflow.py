"""Inflow hydrographs (debrisflow.inflow, [inflow], hazard.inputs.inflow): the rows carry ∫ Q dt to round-off, enter
over the hydrograph's span at the critical-flow state of their discharge, feed a chute whose flow reaches the bottom
in 1P and 2P (with Ru and the solid fraction), and the scene section's bad inputs exit 2 naming the field and the
fix."""

from __future__ import annotations

import json
import math

import hazard_scenes as hs
import numpy as np
import pytest

import debrisflow as df
from debrisflow.inflow import Hydrograph, Inflow
from hazard import Scene, run_scene

G = 9.81
SLOPE = 30.0


def _chute(length=260.0, width=40.0, dx=2.0, flat_from=200.0):
    """A 30° chute falling in +x onto a flat from ``flat_from`` m."""
    x = np.arange(0.0, length, dx)
    y = np.arange(0.0, width, dx)
    z = 300.0 - math.tan(math.radians(SLOPE)) * np.minimum(x, flat_from)
    return df.Terrain(np.tile(z, (y.size, 1)), dx=dx, dy=dx)


# --------------------------------------------------------------------------------------------- volumes and rows
@pytest.mark.parametrize("shape", ["triangular", "rectangular"])
def test_design_event_rows_carry_the_volume_to_round_off(shape):
    terrain = _chute()
    h = Hydrograph.design_event(1234.5, 37.0, shape=shape, start=3.0)
    duration = 2 * 1234.5 / 37.0 if shape == "triangular" else 1234.5 / 37.0
    assert h.volume == pytest.approx(1234.5, rel=1e-14)
    assert h.time[-1] == pytest.approx(3.0 + duration, rel=1e-14)
    inflow = Inflow.from_hydrograph(terrain, h, (20.0, 10.0), (20.0, 30.0), 2.0)
    assert abs(inflow.total_volume / 1234.5 - 1.0) < 1e-12
    assert inflow.planned == pytest.approx(1234.5, rel=1e-14)
    # ten nodes a row (20 m at 2 m), entering within the event's span, in order
    assert inflow.count % 10 == 0
    assert 3.0 < inflow.time[0] < inflow.time[-1] < 3.0 + duration
    assert np.all(np.diff(inflow.time) >= 0)
    # downslope (+x), no cross-slope component
    assert np.all(inflow.vx > 0) and np.allclose(inflow.vy, 0.0, atol=1e-12)


def test_csv_like_series_rows_carry_its_integral_and_enter_at_critical_flow():
    terrain = _chute()
    t = np.array([0.0, 10.0, 25.0, 40.0, 90.0])
    q = np.array([0.0, 30.0, 12.0, 12.0, 0.0])
    h = Hydrograph(t, q)
    exact = float(np.trapezoid(q, t))
    inflow = Inflow.from_hydrograph(terrain, h, (30.0, 5.0), (30.0, 35.0), 2.0)
    assert abs(inflow.total_volume / exact - 1.0) < 1e-12
    assert 0.0 < inflow.time[0] and inflow.time[-1] < 90.0
    # every row: bed-normal height and bed speed of critical flow, u^2 = g cos(theta) h
    cos = math.cos(math.radians(SLOPE))
    u = np.hypot(inflow.vx, inflow.vy) / cos
    np.testing.assert_allclose(u * u, G * cos * inflow.height, rtol=1e-9)
    # a row's plan spacing: it covers one node spacing over its interval, so the entry times of consecutive rows
    # at the peak differ by about s / plan speed
    rows_t = np.unique(inflow.time)
    k = int(np.argmin(np.abs(rows_t - 10.0)))
    plan = np.hypot(inflow.vx, inflow.vy)[inflow.time == rows_t[k]][0]
    assert rows_t[k + 1] - rows_t[k] == pytest.approx(2.0 / plan, rel=0.1)


@pytest.mark.parametrize("times, flows, words", [
    ([0.0, 10.0, 5.0], [0.0, 3.0, 0.0], "not increasing"),
    ([0.0, 10.0, 20.0], [0.0, -1.0, 0.0], "negative"),
    ([0.0, 10.0], [0.0, 0.0], "0 throughout"),
])
def test_bad_series_are_refused(times, flows, words):
    with pytest.raises(df.InputError, match=words):
        Hydrograph(np.array(times), np.array(flows))


def test_rise_time_must_fit_the_triangle():
    with pytest.raises(df.InputError, match="does not fit the triangle"):
        Hydrograph.design_event(1000.0, 50.0, rise_time=40.0)  # lasts 2 V / Qp = 40 s


def test_line_along_the_fall_line_or_off_the_terrain_is_refused():
    terrain = _chute()
    h = Hydrograph.design_event(500.0, 20.0)
    with pytest.raises(df.InputError, match="runs along the slope"):
        Inflow.from_hydrograph(terrain, h, (20.0, 20.0), (60.0, 20.0), 2.0)
    with pytest.raises(df.InputError, match="leaves the terrain"):
        Inflow.from_hydrograph(terrain, h, (20.0, 20.0), (20.0, 90.0), 2.0)


# --------------------------------------------------------------------------------------------- runs
def _material(porosity=None):
    return df.Material(density=2000.0, porosity=porosity,
                       rheology=df.Rheology(law="voellmy", friction_angle=12.0, turbulence=800.0))


def test_a_hydrograph_feeds_a_chute_whose_flow_reaches_the_bottom_1p():
    terrain = _chute()
    h = Hydrograph.design_event(600.0, 40.0)  # 30 s
    inflow = Inflow.from_hydrograph(terrain, h, (20.0, 10.0), (20.0, 30.0), 2.0)
    r = df.simulate(terrain, None, _material(), end_time=40.0, physics=df.Physics(inflow=inflow),
                    output=df.Output(maps=True, snapshot_times=(5.0, 40.0)))
    v = r.volume
    assert v["inflow_nodes_entered"] == inflow.count and v["inflow_waiting"] == 0.0
    assert abs(v["inflow"] / 600.0 - 1.0) < 1e-12 and v["released"] == v["inflow"]
    assert v["final"] + v["left_terrain"] == pytest.approx(v["released"], rel=1e-12)
    # past the foot of the chute (x = 200 m) within 40 s
    assert r.final_nodes()["x"].max() > 200.0
    # at 5 s only the rows that had entered are in the snapshot; the others are NaN
    entered = int(np.sum(inflow.time <= 5.0))
    assert int(np.isfinite(r.snapshots["x"].values[0]).sum()) == entered
    assert np.isfinite(r.snapshots["x"].values[1]).sum() == inflow.count
    # the arrival map starts at the line only after the first row entered
    arrival = r.maps["arrival_time"].values
    assert np.nanmin(arrival) >= inflow.time[0] - 1e-9


def test_block_release_and_two_inflows_combine_in_2p_with_pore_pressure():
    terrain = _chute()
    nodes = df.NodeSet.from_thickness(terrain, lambda x, y: np.where((x > 40) & (x < 50) & (y > 12) & (y < 28),
                                                                      1.0, 0.0), spacing=2.0)
    early = Inflow.from_hydrograph(terrain, Hydrograph.design_event(200.0, 20.0), (20.0, 4.0), (20.0, 18.0), 2.0,
                                   initial_ratio=0.5)
    late = Inflow.from_hydrograph(terrain, Hydrograph.design_event(150.0, 15.0, start=5.0), (20.0, 22.0),
                                  (20.0, 36.0), 2.0, solid_fraction=0.5)
    both = Inflow.combine([early, late])
    assert both.count == early.count + late.count and np.all(np.diff(both.time) >= 0)
    pp = df.PorePressure(initial_ratio=0.0, hydraulic_conductivity=1e-4, stiffness=1e6, poisson_ratio=0.3)
    r = df.simulate(terrain, nodes, _material(porosity=0.4), end_time=30.0,
                    physics=df.Physics(inflow=both, model="2P+pwp", pore_pressure=pp,
                                       two_phase=df.TwoPhase(min_porosity=0.3)),
                    output=df.Output(maps=False))
    v = r.volume
    assert r.attrs["model"] == "2P+pwp"
    assert abs(v["inflow"] / 350.0 - 1.0) < 1e-12
    assert v["released"] == pytest.approx(nodes.total_volume + 350.0, rel=1e-12)
    assert v["final"] + v["left_terrain"] + v["drained"] == pytest.approx(v["released"], rel=1e-9)
    assert v["left_terrain"] == 0.0 and v["drained"] == 0.0  # no screens: the solid stays as it entered
    # solid: the block and the early line at 1 - porosity, the late line at its own fraction 0.5
    assert v["final_solid"] == pytest.approx(0.6 * (nodes.total_volume + 200.0) + 0.5 * 150.0, rel=1e-12)
    fin = r.final_nodes()
    assert fin["x"].max() > 100.0
    # ids: the block's solid and fluid rows first, the inflow's after them, each once
    assert np.unique(fin["id"]).size == fin["id"].size == 2 * (nodes.count + both.count)


# --------------------------------------------------------------------------------------------- the scene section
def _inflow_scene(tmp_path, section: str, release: bool = False):
    hs.write_dtm(tmp_path / "dtm.tif")
    hs.write_layers(tmp_path)
    gpd = pytest.importorskip("geopandas")
    gpd.GeoDataFrame({"name": ["gully"]}, geometry=[hs.line(30.0, 55.0, 30.0, 95.0)], crs=hs.CRS).to_file(
        tmp_path / "inflow.gpkg", layer="inflow")
    text = hs.SCENE_TOML
    if not release:
        text = text.replace('[release]\npath = "layers.gpkg"\nlayer = "release"\nthickness_attribute = "thickness"\n',
                            "")
    text = text.replace("[material]", section + "\n[material]")
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return path


def test_scene_runs_an_inflow_only_design_event_and_books_it(tmp_path):
    path = _inflow_scene(tmp_path, '[inflow]\npath = "inflow.gpkg"\nvolume = 3000.0\npeak_discharge = 100.0\n')
    scene = Scene.from_toml(path).replace(end_time=70.0, node_spacing=5.0)
    result = run_scene(scene)
    out = result.write(tmp_path / "out")
    s = json.loads((out / "summary.json").read_text())
    v = s["volumes_m3"]
    assert abs(v["inflow"] / 3000.0 - 1.0) < 1e-12 and v["inflow_waiting"] == 0.0
    assert v["released"] == v["inflow"] and s["release"] is None
    assert s["inflow"][0]["name"] == "gully" and s["inflow"][0]["width_m"] == pytest.approx(40.0)
    assert s["runout"]["runout_m"] > 150.0  # down the 25° plane to the flat beyond x = 200 m
    # the entry direction is the path line's (+x), checked against it
    assert s["inflow"][0]["entry_direction"] == pytest.approx([1.0, 0.0], abs=1e-9)
    assert s["inflow"][0]["angle_to_path_deg"] == pytest.approx(0.0, abs=1e-6)
    import geopandas as gpd

    layer = gpd.read_file(out / "measures.gpkg", layer="inflow")
    assert list(layer["name"]) == ["gully"] and layer["volume_m3"][0] == pytest.approx(3000.0)


@pytest.mark.parametrize("section, field, words", [
    ('discharge = [[0, 0], [20, -5], [60, 0]]\n', "[inflow] discharge", "negative"),
    ('discharge = [[0, 0], [20, 5], [10, 0]]\n', "[inflow] discharge", "not increasing"),
    ('hydrograph = "q.csv"\n', "time column", "not increasing"),
    ('volume = 1000.0\npeak_discharge = 50.0\nrise_time = 60.0\n', "[inflow] rise_time", "does not fit"),
])
def test_bad_inflow_inputs_exit_2_naming_the_field(tmp_path, section, field, words):
    (tmp_path / "q.csv").write_text("time_s,discharge_m3s\n0,0\n30,20\n20,0\n")
    path = _inflow_scene(tmp_path, '[inflow]\npath = "inflow.gpkg"\n' + section)
    p = hs.run_cli("run", str(path), "--out", str(tmp_path / "out"))
    assert p.returncode == 2, p.stderr
    assert field in p.stderr and words in p.stderr, p.stderr
    assert not (tmp_path / "out").exists()


def test_inflow_line_outside_the_dtm_exits_2(tmp_path):
    path = _inflow_scene(tmp_path, '[inflow]\npath = "far.gpkg"\nvolume = 1000.0\npeak_discharge = 50.0\n')
    import geopandas as gpd

    gpd.GeoDataFrame(geometry=[hs.line(30.0, 500.0, 30.0, 540.0)], crs=hs.CRS).to_file(tmp_path / "far.gpkg")
    p = hs.run_cli("run", str(path), "--out", str(tmp_path / "out"))
    assert p.returncode == 2 and "outside the DTM" in p.stderr and "far.gpkg" in p.stderr, p.stderr


def test_inflow_running_back_up_the_path_is_refused(tmp_path):
    import geopandas as gpd

    from hazard import HazardInputError
    from hazard.pipeline.prepare import prepare

    path = _inflow_scene(tmp_path, '[inflow]\npath = "inflow.gpkg"\nvolume = 1000.0\npeak_discharge = 50.0\n')
    # the path drawn from the flat up the plane: the inflow, down the gradient, runs against it
    gpd.GeoDataFrame(geometry=[hs.line(395.0, 75.0, 10.0, 75.0)], crs=hs.CRS).to_file(tmp_path / "up.gpkg")
    with pytest.raises(HazardInputError, match="run back up the path"):
        prepare(Scene.from_toml(path).replace(path={"path": str(tmp_path / "up.gpkg"), "layer": None}))


def test_inflow_scene_keys_need_one_hydrograph(tmp_path):
    path = _inflow_scene(tmp_path, '[inflow]\npath = "inflow.gpkg"\nvolume = 1000.0\n')
    p = hs.run_cli("run", str(path), "--out", str(tmp_path / "out"))
    assert p.returncode == 2 and "[inflow] peak_discharge" in p.stderr, p.stderr


def test_a_point_with_a_width_enters_across_the_fall_line(tmp_path):
    import geopandas as gpd
    import shapely

    from hazard.pipeline.prepare import prepare

    path = _inflow_scene(tmp_path, '[inflow]\npath = "pt.gpkg"\nwidth = 30.0\ndischarge = [[0, 0], [20, 40], '
                         '[50, 0]]\n')
    gpd.GeoDataFrame(geometry=[shapely.Point(hs.X0 + 30.0, hs.Y0 + 75.0)], crs=hs.CRS).to_file(tmp_path / "pt.gpkg")
    p = prepare(Scene.from_toml(path).replace(node_spacing=5.0))
    (line,) = p.inflow_lines
    (x0, y0), (x1, y1) = line.line.coords
    # the plane falls in +x: the line runs along y, 30 m, centred on the point; the nodes move in +x
    assert line.width == pytest.approx(30.0) and x0 == pytest.approx(x1) and abs(y1 - y0) == pytest.approx(30.0)
    assert np.all(p.inflow.vx > 0) and np.allclose(p.inflow.vy, 0.0, atol=1e-9)
    assert abs(p.inflow.total_volume / 1000.0 - 1.0) < 1e-12  # ∫ Q dt = 40 * 50 / 2
    assert p.estimate.nodes == p.inflow.count


def test_a_checkpoint_just_below_the_line_counts_every_entered_node(tmp_path):
    import geopandas as gpd

    path = _inflow_scene(tmp_path, '[inflow]\npath = "inflow.gpkg"\nvolume = 3000.0\npeak_discharge = 100.0\n')
    near = gpd.GeoDataFrame({"name": ["near"]}, geometry=[hs.line(33.0, 10.0, 33.0, 140.0)], crs=hs.CRS)
    # observations 5 s apart: a node enters and crosses the checkpoint 3 m below before it is first observed
    scene = Scene.from_toml(path).replace(end_time=70.0, node_spacing=5.0, observe_interval=5.0,
                                          checkpoints={"path": near, "layer": None})
    s = run_scene(scene).summary
    (cp,) = s["checkpoints"]
    assert cp["volume_passed_m3"] == pytest.approx(3000.0, rel=1e-9)


def test_a_block_release_and_an_inflow_combine_in_a_scene(tmp_path):
    path = _inflow_scene(tmp_path, '[inflow]\npath = "inflow.gpkg"\ndischarge = [[2, 0], [10, 100], [30, 0]]\n',
                         release=True)
    scene = Scene.from_toml(path).replace(end_time=40.0, node_spacing=5.0)
    result = run_scene(scene)
    v, s = result.summary["volumes_m3"], result.summary
    block = s["release"]["volume_m3"]
    assert abs(v["inflow"] / 1400.0 - 1.0) < 1e-12  # 100 m3/s over 28 s, triangle
    assert v["released"] == pytest.approx(block + 1400.0, rel=1e-12) and abs(v["balance_error"]) < 1e-9 * v["released"]
    assert s["nodes"]["count"] == result.prepared.release.nodes.count + result.prepared.inflow.count
