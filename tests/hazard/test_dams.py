"""Dams and walls ([dams], hazard.inputs.dams): the raised bed as the method says, retention behind a high wall,
overtopping of a low one, deflection by a wall at 45° to the chute, the bad inputs, and the Kot scene's own dam.

The plane scene of tests/hazard_scenes.py: a 25° plane falling in +x to x = 200 m, then a flat; 2,648 m³ released
at x 20–60 m; Voellmy φ = 18°, ξ = 500 m/s². Without a dam the flow runs down the whole plane at about 7.6 m/s
and stops at x ≈ 209 m, just onto the flat.
"""

from __future__ import annotations

import json
import math
from itertools import pairwise
from pathlib import Path

import geopandas as gpd
import hazard_scenes as hs
import numpy as np
import pytest
import shapely

from debrisflow.sph import VOL, X
from hazard import HazardInputError, Scene, run_scene
from hazard.pipeline.prepare import prepare

WALL_X = 160.0  # m from the DTM's west edge: on the lower slope, 40 m above the break
KOT = Path(__file__).resolve().parents[2] / "hazard" / "data" / "kot"


def _wall(x0, y0, x1, y1, **attributes) -> gpd.GeoDataFrame:
    return gpd.GeoDataFrame({k: [v] for k, v in attributes.items()}, geometry=[hs.line(x0, y0, x1, y1)],
                            crs=hs.CRS)


def _across(x=WALL_X):
    """A wall across the whole chute (5 m short of either side of the DTM)."""
    return _wall(x, 5.0, x, 145.0, name="wall")


@pytest.fixture(scope="module")
def plane(tmp_path_factory):
    folder = tmp_path_factory.mktemp("dams")
    return Scene.from_toml(hs.write_scene(folder)).replace(end_time=60.0)


@pytest.fixture(scope="module")
def free(plane):
    return run_scene(plane)


def _passed(result, x=WALL_X) -> float:
    """Fraction of the final volume whose nodes lie downstream of x (m from the DTM's west edge)."""
    f = result.simulation.final
    return float(f[f[:, X] - hs.X0 > x, VOL].sum() / f[:, VOL].sum())


def _map_beyond(result, x) -> float:
    """Largest max_flow_height (m) over cells downstream of x."""
    ds = result.maps
    return float(np.nanmax(ds.max_flow_height.values[:, ds.x.values - hs.X0 > x]))


# ------------------------------------------------------------------------------------------ the raised bed
def _expected_raise(grid, height, ground_slope_deg, flank_deg=60.0):
    """The raise (m, terrain order) the method's formula gives for the wall of :func:`_across` of ``height`` m on
    the plane of ``ground_slope_deg``: crest = ground at the line + height, flat over the cell diagonal, then
    ``flank_deg``."""
    half = 0.5 * math.hypot(hs.CELL, hs.CELL)
    gx, gy = np.meshgrid(grid.terrain.x - hs.X0, grid.terrain.y - hs.Y0)
    d = np.hypot(gx - WALL_X, np.maximum(np.maximum(5.0 - gy, gy - 145.0), 0.0))
    ground = grid.to_terrain(grid.dtm.values)
    crest = 1500.0 - math.tan(math.radians(ground_slope_deg)) * WALL_X + height
    return np.maximum(crest - np.maximum(d - half, 0.0) * math.tan(math.radians(flank_deg)) - ground, 0.0)


def test_bed_is_raised_as_the_method_says(plane):
    p = prepare(plane.replace(dams={"path": _across(), "height": 4.0, "name_attribute": "name"}))
    grid = p.grid
    ground = hs.plane_dtm().values[::-1]  # terrain order: y ascending
    np.testing.assert_array_equal(grid.to_terrain(grid.dtm.values), ground)  # the DTM itself is left as read
    np.testing.assert_allclose(grid.terrain.elevation - ground, p.bed_raise, atol=1e-9)
    expected = _expected_raise(grid, 4.0, hs.SLOPE_DEG)
    np.testing.assert_allclose(p.bed_raise, expected, atol=1e-9)
    dam = p.dams[0]
    assert dam.name == "wall" and dam.crest_from == "height"
    assert dam.crest_height == pytest.approx((4.0, 4.0), abs=1e-9)
    assert dam.volume == pytest.approx(expected.sum() * hs.CELL ** 2, rel=1e-12)
    assert dam.cells == int(np.count_nonzero(expected > 0))
    assert dam.crest_width == pytest.approx(math.hypot(hs.CELL, hs.CELL))


def test_flank_reaches_far_where_the_ground_falls_away(tmp_path):
    """On a 55° plane a 60° flank downstream meets the ground (4 m + 3.5 m tan 55°) / (tan 60° - tan 55°) = 30 m
    beyond the crest's edge (3.5 m from the line): far outside the first window (13 m), which the method widens
    until the raise ends inside it."""
    path = tmp_path / "steep.tif"
    hs.write_dtm(path, hs.plane_dtm(slope_deg=55.0))
    scene = Scene.build(dtm=str(path), release=hs.release_gdf(), release_thickness=1.0,
                        dams={"path": _across(), "height": 4.0})
    p = prepare(scene)
    expected = _expected_raise(p.grid, 4.0, 55.0)
    np.testing.assert_allclose(p.bed_raise, expected, atol=1e-9)
    reach = (np.flatnonzero(expected.max(axis=0) > 0) + 0.5) * hs.CELL - WALL_X
    assert reach.max() > 30.0  # the cell 32.5 m downstream of the line still raised


@pytest.mark.parametrize("wall", [(WALL_X, 5.0, WALL_X, 145.0, 4.0, 60.0), (60.0, 20.0, 150.0, 110.0, 6.0, 35.0)])
def test_the_core_raises_a_straight_wall_as_the_hazard_layer_does(plane, wall):
    """``debrisflow.Terrain.with_wall`` (the verification cases' walls) and ``[dams]`` share ``dam_raise``: on the
    plane, across the chute and at 45° to it, the two beds agree to round-off."""
    import debrisflow

    x0, y0, x1, y1, height, slope = wall
    gdf = _wall(x0, y0, x1, y1).assign(slope=slope)
    p = prepare(plane.replace(dams={"path": gdf, "height": height, "slope_attribute": "slope"}))
    t = p.grid.terrain
    ground = debrisflow.Terrain(t.elevation - p.bed_raise, x0=t.x0, y0=t.y0, dx=t.dx, dy=t.dy)
    walled = ground.with_wall((hs.X0 + x0, hs.Y0 + y0), (hs.X0 + x1, hs.Y0 + y1), height, slope_deg=slope)
    assert p.bed_raise.max() > height  # a real wall, raised over many cells
    assert np.count_nonzero(p.bed_raise) > 60
    np.testing.assert_allclose(walled.elevation, t.elevation, rtol=0.0, atol=1e-9)


def test_the_core_wall_refuses_bad_geometry():
    import debrisflow

    ground = debrisflow.Terrain(np.zeros((4, 4)))
    for kwargs, text in (({"height": 0.0}, "wall height (m above ground)"), ({"height": 1.0, "slope_deg": 90.0},
                                                                                "slope_deg must lie in (0, 90)")):
        height = kwargs.pop("height")
        with pytest.raises(debrisflow.InputError) as e:
            ground.with_wall((0.0, 0.0), (3.0, 3.0), height, **kwargs)
        assert text in str(e.value)
    with pytest.raises(debrisflow.InputError) as e:
        ground.with_wall((1.0, 1.0), (1.0, 1.0), 2.0)
    assert "wall start and end must differ" in str(e.value)


def test_dams_enter_the_scene_hash_and_an_ensemble_variant(plane):
    from hazard.studies.variants import prepare_variant

    dammed = plane.replace(dams={"path": _across(), "height": 4.0})
    assert dammed.hash() != plane.hash()
    assert dammed.replace(dams=None).hash() == plane.hash()
    variant = prepare_variant(prepare(plane), dammed)  # the base has no dam: the variant is prepared anew
    assert len(variant.dams) == 1 and variant.bed_raise.max() > 4.0


def test_a_dam_is_not_erodible(plane):
    bed = gpd.GeoDataFrame(geometry=[hs.box(100.0, 200.0, 0.0, 150.0)], crs=hs.CRS)
    p = prepare(plane.replace(erosion={"path": bed, "depth": 0.5, "rate": 0.01},
                              dams={"path": _across(), "height": 4.0}))
    assert np.all(p.erodible_depth[p.bed_raise > 0] == 0.0)
    assert np.all(p.erodible_depth[(p.bed_raise == 0) & (p.erodible_depth > 0)] == 0.5)
    assert np.count_nonzero(p.erodible_depth) > 400


# ------------------------------------------------------------------------------ retention and overtopping
def test_reference_flow_runs_past_the_wall_line(free):
    assert _passed(free) > 0.99
    assert _map_beyond(free, WALL_X) > 1.0


def test_high_wall_retains_all_of_the_flow(plane):
    """8 m across the chute: the flow (0.9 m, 7.6 m/s, a kinetic head of 2.9 m) ponds behind it; the pond against
    the 25° slope holds the 2,648 m³ below the crest."""
    result = run_scene(plane.replace(dams={"path": _across(), "height": 8.0}))
    assert result.summary["run"]["status"] == "all nodes at rest"
    f = result.simulation.final
    assert np.max(f[:, X] - hs.X0) < WALL_X - 2.0  # every node upstream of the line at rest
    assert _passed(result) == 0.0
    # heights interpolated from the nodes reach at most a few cm over the line (the kernel's reach), nothing beyond
    # the crest
    assert _map_beyond(result, WALL_X) < 0.05
    assert _map_beyond(result, WALL_X + 0.5 * result.prepared.dams[0].crest_width) < 0.01
    v = result.summary["volumes_m3"]
    assert v["left_terrain"] == 0.0 and v["final"] == pytest.approx(v["released"], rel=1e-12)


def test_low_wall_is_overtopped(plane, free):
    low = run_scene(plane.replace(dams={"path": _across(), "height": 0.3}))
    assert _passed(low) > 0.99
    front = np.max(low.simulation.final[:, X])
    assert front == pytest.approx(np.max(free.simulation.final[:, X]), abs=3.0)  # barely slowed


def test_overtopping_falls_with_the_wall_height(plane):
    """README's table: the volume beyond the wall at the end, by wall height (measured: 96, 81, 55, 29, 10, 2 % for
    1, 2, 3, 4, 5, 6 m; the last 2 % are the split front's small nodes thrown over the 6 m wall)."""
    heights = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    passed = [_passed(run_scene(plane.replace(dams={"path": _across(), "height": h}))) for h in heights]
    assert all(a >= b for a, b in pairwise(passed)), passed
    assert passed[0] > 0.95 and 0.3 < passed[2] < 0.85 and passed[-1] < 0.03, passed


# -------------------------------------------------------------------------------------------- deflection
DEFLECT_END = 20.0
T_HAT = np.array([1.0, 1.0]) / math.sqrt(2.0)  # along the wall, downslope
N_HAT = np.array([1.0, -1.0]) / math.sqrt(2.0)  # across it, towards its far side


def _momentum(result):
    """Times (s) and the flow's momentum per unit density (m³ m/s) along and across the wall, the centre of mass's y
    (m from the DTM's south edge) and the volume fraction on the wall's far side within its span."""
    s = result.simulation.snapshots
    vol = np.nan_to_num(s.volume.values)
    p = np.stack([(vol * np.nan_to_num(s.velocity_x.values)).sum(1), (vol * np.nan_to_num(s.velocity_y.values)).sum(1)],
                 axis=-1)
    x = np.nan_to_num(s.x.values) - hs.X0 - 60.0
    y = np.nan_to_num(s.y.values) - hs.Y0 - 20.0
    far = (x * N_HAT[0] + y * N_HAT[1] > 1.0) & (x * T_HAT[0] + y * T_HAT[1] < 90.0 * math.sqrt(2.0))
    mass = vol.sum(1)
    return (s.time.values, p @ T_HAT, p @ N_HAT, (vol * (y + 20.0)).sum(1) / mass, (vol * far).sum(1) / mass)


def test_wall_at_45_degrees_deflects_the_flow(plane):
    """A 6 m wall from (60, 20) to (150, 110) m, at 45° across the chute: the flow is turned along it. Its momentum
    across the wall is destroyed, its momentum along the wall kept: against the same flow without the wall it is
    100–110 % from first contact (6 s) to 20 s, so no loss along the wall shows beyond the differences of basal
    friction between a turned, thickened flow and a free, spreading one."""
    times = list(np.arange(0.0, DEFLECT_END + 0.5, 1.0))
    base = plane.replace(end_time=DEFLECT_END, snapshot_times=times, stop_at_rest=False)
    wall = _wall(60.0, 20.0, 150.0, 110.0, name="deflector")
    t, pt0, pn0, y0, _ = _momentum(run_scene(base))
    t1, pt, pn, y, far = _momentum(run_scene(base.replace(dams={"path": wall, "height": 6.0})))
    np.testing.assert_array_equal(t, t1)
    assert np.max(far) < 0.005  # nothing overtops
    assert np.all(np.abs(y0 - y0[0]) < 1.0)  # the free flow goes straight down the plane
    assert y[-1] - y0[-1] > 12.0  # the turned flow's centre of mass moves sideways along the wall
    contact = (t >= 6.0) & (t <= DEFLECT_END)
    kept = pt[contact] / pt0[contact]
    assert np.all(kept > 0.98) and np.all(kept < 1.15), kept
    assert pn[-1] / pn0[-1] < 0.3  # across the wall: most of it is gone


# -------------------------------------------------------------------------------------------- bad inputs
_message = hs.prepare_error


def test_dam_line_outside_or_partly_outside_the_dtm(plane):
    far = _across()
    far["geometry"] = far.geometry.translate(0.0, 5_000.0)
    msg = _message(plane.replace(dams={"path": far, "height": 4.0}))
    assert "<dams GeoDataFrame>: feature 0 geometry: dam line lies outside the DTM" in msg
    assert "check the layer's CRS and position" in msg
    poking = _wall(WALL_X, 5.0, WALL_X, 170.0)
    msg = _message(plane.replace(dams={"path": poking, "height": 4.0}))
    assert "dam line extends outside the DTM" in msg and "clip it to the DTM or extend the DTM" in msg


def test_height_attribute_missing_or_not_positive(plane):
    walls = gpd.GeoDataFrame({"h": [4.0, -2.0]}, geometry=[hs.line(150, 5, 150, 70), hs.line(150, 80, 150, 145)],
                             crs=hs.CRS)
    msg = _message(plane.replace(dams={"path": walls, "height_attribute": "h"}))
    assert "feature 1 attribute 'h': dam crest height above ground is -2.0, must be finite and > 0" in msg
    assert "give dam crest height above ground in m" in msg
    msg = _message(plane.replace(dams={"path": walls, "height_attribute": "crest"}))
    assert "attribute 'crest': missing from the layer" in msg and "add a numeric field 'crest'" in msg


def test_slope_outside_0_to_90_degrees(plane):
    for bad in (90.0, 0.0):
        walls = _across().assign(slope=bad)
        msg = _message(plane.replace(dams={"path": walls, "height": 4.0, "slope_attribute": "slope"}))
        assert "feature 0 attribute 'slope': dam flank slope is" in msg and "must be finite and > 0 and < 90.0" in msg
    with pytest.raises(HazardInputError) as e:
        plane.replace(dams={"path": _across(), "height": 4.0, "slope": 95.0})
    assert "[dams] slope: must lie in (0, 90) degrees, got 95.0" in str(e.value)


def test_polygons_instead_of_lines(plane):
    polygons = gpd.GeoDataFrame(geometry=[hs.box(150.0, 160.0, 5.0, 145.0)], crs=hs.CRS)
    msg = _message(plane.replace(dams={"path": polygons, "height": 4.0}))
    assert "feature 0 geometry: is a Polygon; dam lines must be LineString or MultiLineString" in msg


def test_neither_z_nor_height(plane):
    msg = _message(plane.replace(dams={"path": _across()}))
    assert "feature 0 geometry: the dam line has no Z (crest elevation) and [dams] gives no height" in msg
    assert "give [dams] height = <m above ground> or height_attribute" in msg
    flat = gpd.GeoDataFrame(geometry=[shapely.force_3d(hs.line(WALL_X, 5.0, WALL_X, 145.0), 0.0)], crs=hs.CRS)
    msg = _message(plane.replace(dams={"path": flat}))
    assert "the line's Z 0 m at vertex 0 lies 1425.4 m below the ground" in msg and "not a crest elevation" in msg
    with pytest.raises(HazardInputError) as e:
        plane.replace(dams={"path": _across(), "height": 4.0, "height_attribute": "h"})
    assert "[dams] height: height and height_attribute: both given" in str(e.value)


def test_bad_dam_exits_2_on_the_command_line(tmp_path):
    gpd.GeoDataFrame(geometry=[hs.box(150.0, 160.0, 5.0, 145.0)], crs=hs.CRS).to_file(tmp_path / "dams.gpkg",
                                                                                      layer="dams")
    p = hs.run_cli_with_section(tmp_path, '[dams]\npath = "dams.gpkg"\nlayer = "dams"\nheight = 4.0\n')
    assert p.returncode == 2, p.stderr
    assert "dams.gpkg: feature 0 geometry: is a Polygon; dam lines must be" in p.stderr
    assert "Traceback" not in p.stderr and not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------------------------- Kot
KOT_DAM = {"path": str(KOT / "features.gpkg"), "layer": "dam", "name_attribute": "Name",
           "slope_attribute": "slope"}


@pytest.fixture(scope="module")
def kot(tmp_path_factory):
    return hs.run_kot(tmp_path_factory.mktemp("kot"), dams=KOT_DAM)


def test_kot_dam_raises_the_bed_to_its_crest(kot):
    result, _ = kot
    p = result.prepared
    layer = gpd.read_file(KOT / "features.gpkg", layer="dam")
    assert layer.geometry.values[0].has_z and layer["slope"].tolist() == [60.0]  # the shipped layer, as documented
    xyz = shapely.get_coordinates(layer.geometry.values[0], include_z=True)
    line = shapely.LineString(xyz[:, :2])
    dam = p.dams[0]
    assert dam.name == "Dam" and dam.crest_from == "Z" and dam.slope_deg == 60.0
    # every cell centre within the crest's half width lies on the crest, the crest linear between the vertices' Z
    terrain = p.grid.terrain
    gx, gy = np.meshgrid(terrain.x, terrain.y)
    pts = shapely.points(gx.ravel(), gy.ravel())
    on = shapely.distance(line, pts) <= 0.5 * dam.crest_width
    vertex_s = shapely.line_locate_point(line, shapely.points(xyz[:, :2]))
    crest = np.interp(shapely.line_locate_point(line, pts[on]), vertex_s, xyz[:, 2])
    assert on.sum() > 100
    np.testing.assert_allclose(terrain.elevation.ravel()[on], crest, atol=1e-9)
    ground = p.grid.to_terrain(p.grid.dtm.values).ravel()[on]
    assert 5.0 < np.min(crest - ground) and np.max(crest - ground) < 18.0  # the layer's 7–17 m high dam
    assert np.all(p.bed_raise >= 0.0) and p.bed_raise.max() == pytest.approx(np.max(crest - ground), abs=1.0)


def test_kot_summary_and_measures_list_the_dam(kot):
    result, out = kot
    summary = json.loads((out / "summary.json").read_text())
    (dam,) = summary["dams"]
    assert dam["name"] == "Dam" and dam["length_m"] == pytest.approx(378.5, abs=0.1)
    assert 6.0 < dam["crest_height_min_m"] < 7.5 and 16.0 < dam["crest_height_max_m"] < 18.0
    terrain = result.prepared.grid.terrain
    assert dam["volume_m3"] == pytest.approx(result.prepared.bed_raise.sum() * terrain.dx * terrain.dy, rel=1e-12)
    assert summary["scene_content"]["dams"]["layer"] == "dam"
    layer = gpd.read_file(out / "measures.gpkg", layer="dams")
    assert layer["name"].tolist() == ["Dam"] and layer.crs.to_epsg() == 31287
    # written with the crest as Z: read back as a [dams] layer it gives the same crest
    shipped = shapely.get_coordinates(gpd.read_file(KOT / "features.gpkg", layer="dam").geometry.values[0],
                                      include_z=True)
    np.testing.assert_allclose(shapely.get_coordinates(layer.geometry.values[0], include_z=True), shipped,
                               atol=1e-6)
    v = summary["volumes_m3"]
    assert abs(v["balance_error"]) < 1e-6 * v["released"]


def test_quicklook_draws_the_dam(kot):
    from hazard.pipeline.quicklook import quicklook_figure

    result, out = kot
    fig = quicklook_figure(result)
    ax = fig.axes[0]
    assert "dam / wall" in [t.get_text() for t in ax.get_legend().get_texts()]
    lines = [ln for ln in ax.get_lines() if ln.get_gid() == "dam"]
    assert len(lines) == 1 and len(lines[0].get_xdata()) == 6
    assert [t.get_text() for t in ax.texts if t.get_gid() == "dam_name"] == ["Dam"]
    assert (out / "quicklook.png").stat().st_size > 10_000


def test_kot_scene_with_measures_is_the_demo_with_its_dam_and_resistance():
    """hazard/data/kot/scene_measures.toml (README, "The Kot scene with dam and resistance"): the demo's scene with both
    sections on, loaded, not run; taken off again (and the demo's title back) it is the demo scene to the hash."""
    import pyogrio

    demo = Scene.from_toml(KOT / "scene.toml")
    measures = Scene.from_toml(KOT / "scene_measures.toml")
    assert demo.dams is None and demo.resistance is None  # the demo itself leaves them out
    dams, resistance = measures.dams, measures.resistance
    assert Path(dams.path) == KOT / "features.gpkg" and dams.layer == "dam"
    assert dams.name_attribute == "Name" and dams.slope_attribute == "slope" and dams.height is None
    assert Path(resistance.path) == KOT / "features.gpkg" and resistance.layer == "resistance"
    assert resistance.coefficient == 0.02 and resistance.effective_height is None
    assert {"dam", "resistance"} <= {name for name, _ in pyogrio.list_layers(KOT / "features.gpkg")}
    assert measures.replace(dams=None, resistance=None, title=demo.title).hash() == demo.hash()
