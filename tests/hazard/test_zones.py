"""Intensity classes and hazard zones (hazard.scene.intensity, hazard.studies.zones): the class tables on hand-built
maps, the matrix, the class rasters' colour table, the polygons' areas, the flag variables, and bad tables (exit 2)."""

from __future__ import annotations

import json
from pathlib import Path

import geopandas as gpd
import hazard_scenes as hs
import numpy as np
import pytest
import rasterio
import rioxarray  # noqa: F401
import xarray as xr

from hazard import HazardInputError
from hazard.scene import intensity as zi

CELL = 5.0
NAN = np.nan


def hand_maps(h, v, p=None, crs="EPSG:32632"):
    """A maps Dataset on a north-up grid of 5 m cells from arrays of max height (m), speed (m/s), pressure (kPa)."""
    h = np.asarray(h, dtype=float)
    v = np.asarray(v, dtype=float)
    p = 2.0 * v ** 2 if p is None else np.asarray(p, dtype=float)
    ny, nx = h.shape
    x = 600_000.0 + CELL * (np.arange(nx) + 0.5)
    y = 5_200_000.0 - CELL * (np.arange(ny) + 0.5)
    ds = xr.Dataset({"max_flow_height": (("y", "x"), h, {"units": "m"}),
                     "max_flow_speed": (("y", "x"), v, {"units": "m s-1"}),
                     "max_impact_pressure": (("y", "x"), p, {"units": "kPa"}),
                     "deposit_height": (("y", "x"), 0.5 * h, {"units": "m"})},
                    coords={"x": x, "y": y}, attrs={"arrival_threshold_m": 0.05})
    from affine import Affine

    # the transform given, not derived from the coordinates: one-row maps have no y spacing to derive
    return ds.rio.write_crs(crs).rio.write_transform(Affine(CELL, 0.0, x[0] - CELL / 2, 0.0, -CELL,
                                                            y[0] + CELL / 2))


# h, v of each cell and the Swiss class it must get: 0 none, 1 medium, 2 high, 255 nodata
SWISS_CASES = [
    (0.0, 0.0, 0), (0.04, 5.0, 0),          # never reached (below the 5 cm arrival threshold)
    (0.05, 0.0, 1), (0.5, 3.0, 1),          # reached: medium, whatever the speed
    (1.0, 3.0, 1), (3.0, 1.0, 1),           # exactly 1 m / 1 m/s is not "> 1": medium
    (1.01, 1.01, 2), (2.5, 10.0, 2),        # both above: high
    (3.0, 0.5, 1), (0.9, 12.0, 1),          # one above only: medium (the rule is h > 1 m AND v > 1 m/s)
    (NAN, NAN, 255),                        # DTM nodata
]


def test_swiss_table_classifies_hand_built_cells_exactly():
    h = np.array([[c[0] for c in SWISS_CASES]])
    v = np.array([[c[1] for c in SWISS_CASES]])
    codes = zi.classify(hand_maps(h, v), zi.default_table(), min_height=0.05)
    assert codes.dtype == np.uint8
    assert codes[0].tolist() == [c[2] for c in SWISS_CASES]
    t = zi.default_table()
    assert [c.name for c in t.classes] == ["medium", "high"]
    assert dict(t.classes[1].thresholds) == {"height": 1.0, "speed": 1.0} and t.classes[1].combine == "all"
    assert t.return_periods == (30.0, 100.0, 300.0)


USER_TABLE = """\
name = "test table"
min_height = 0.1

[[intensity]]
name = "low"
colour = "#ffff00"

[[intensity]]
name = "medium"
colour = "#0000ff"
height = 0.5
height_speed = 0.5

[[intensity]]
name = "high"
colour = "#ff0000"
height = 2.0
pressure = 100.0
"""


def test_user_table_any_rule_on_height_product_and_pressure(tmp_path):
    path = tmp_path / "table.toml"
    path.write_text(USER_TABLE)
    table = zi.ClassTable.from_toml(path)
    assert not table.has_matrix and table.min_height == 0.1
    #            none  low   medium (h)  medium (h v = 0.6)  high (h)  high (p)  low (h v = 0.5 is not > 0.5)
    h = np.array([[0.09, 0.2, 0.6, 0.3, 2.1, 0.3, 0.25]])
    v = np.array([[9.0, 0.1, 0.0, 2.0, 0.0, 1.0, 2.0]])
    p = np.array([[500.0, 0.0, 0.0, 0.0, 0.0, 100.5, 0.0]])
    codes = zi.classify(hand_maps(h, v, p), table)
    assert codes[0].tolist() == [0, 1, 2, 2, 3, 3, 1]
    areas = zi.class_areas(codes, [c.name for c in table.classes], CELL * CELL)
    assert areas == {"low": 50.0, "medium": 50.0, "high": 50.0}


def test_hazard_matrix_by_return_period():
    t = zi.default_table()
    codes = np.array([[0, 1, 2, 255]], dtype=np.uint8)
    # levels: 0 none, 1 residual, 2 low, 3 medium, 4 high
    expect = {10: [0, 4, 4, 255], 30: [0, 4, 4, 255], 31: [0, 3, 4, 255], 100: [0, 3, 4, 255],
              300: [0, 3, 4, 255], 301: [0, 1, 1, 255], 1000: [0, 1, 1, 255]}
    for period, levels in expect.items():
        assert zi.hazard_levels(codes, period, t)[0].tolist() == levels, period
    # of several scenarios each cell keeps its highest level: medium intensity at 30 a is red
    rare = np.array([[2, 2, 1, 0]], dtype=np.uint8)
    frequent = np.array([[0, 1, 0, 1]], dtype=np.uint8)
    assert zi.hazard_levels([rare, frequent], [300, 30], t)[0].tolist() == [4, 4, 3, 4]


def test_class_raster_colour_table_and_names_read_back(tmp_path):
    t = zi.default_table()
    maps = hand_maps([[0.0, 0.5, 2.0], [NAN, 1.5, 0.2]], [[0.0, 2.0, 2.0], [NAN, 3.0, 0.1]])
    z = zi.zones_of(maps, t, return_period=100)
    files = zi.zone_files(z, maps, tmp_path)
    assert files == ["intensity_class.tif", "intensity_class.tif.aux.xml", "intensity_class.qml", "hazard_level.tif",
                     "hazard_level.tif.aux.xml", "hazard_level.qml", "zones.gpkg"]
    with rasterio.open(tmp_path / "intensity_class.tif") as r:
        assert r.dtypes[0] == "uint8" and r.nodata == zi.NODATA
        assert r.read(1).tolist() == [[0, 1, 2], [255, 2, 1]]
        cmap = r.colormap(1)
        assert cmap[1] == (0x3d, 0x7d, 0xd8, 255) and cmap[2] == (0xd7, 0x30, 0x1f, 255)
        assert cmap[0][:3] == (255, 255, 255)  # not reached: white (a GeoTIFF palette keeps no alpha)
        # metadata that only the .aux.xml holds: GDAL read the side file with the category names in it
        assert r.tags(1) == {"class_0": "none", "class_1": "medium", "class_2": "high"}
        assert r.crs.to_epsg() == 32632 and r.transform == maps.rio.transform()
    xml = (tmp_path / "intensity_class.tif.aux.xml").read_text()
    cats = [c.split("</Category>")[0] for c in xml.split("<Category>")[1:]]
    assert cats[:3] == ["none", "medium", "high"] and cats[255] == "nodata" and len(cats) == 256
    with rasterio.open(tmp_path / "hazard_level.tif") as r:
        assert r.read(1).tolist() == [[0, 3, 4], [255, 4, 3]]
        assert r.colormap(1)[4] == (0xd7, 0x19, 0x1c, 255)
    assert z.summary["intensity_area_m2"] == {"medium": 50.0, "high": 50.0}
    assert z.summary["hazard_area_m2"] == {"residual": 0.0, "low": 0.0, "medium": 50.0, "high": 50.0}
    assert z.summary["probability_classes"] == ["medium"]


def test_polygons_areas_equal_the_class_cells():
    rng = np.random.default_rng(3)
    codes = rng.integers(0, 4, size=(30, 40)).astype(np.uint8)  # holes, islands, cells touching at corners
    codes[0, 0] = zi.NODATA
    maps = hand_maps(np.zeros(codes.shape), np.zeros(codes.shape))
    names = ["a", "b", "c"]
    gdf = zi.class_polygons(codes, names, maps.rio.transform(), maps.rio.crs)
    assert gdf["name" if "name" in gdf else "class"].tolist() == names
    for k, row in zip(gdf["code"], gdf.itertuples(), strict=True):
        cells = int((codes == k).sum())
        assert row.cells == cells
        assert row.geometry.area == pytest.approx(cells * CELL * CELL, rel=1e-12)
        assert row.geometry.is_valid and row.geometry.geom_type == "MultiPolygon"
    # the classes tile the reached cells without overlapping
    assert gdf.union_all().area == pytest.approx(int(((codes > 0) & (codes < 255)).sum()) * CELL * CELL)


def test_flag_variables_in_netcdf(tmp_path):
    from hazard.inputs.grid import write_netcdf

    maps = hand_maps([[0.0, 0.5, 2.0]], [[0.0, 2.0, 2.0]])
    maps["max_flow_height"].attrs["grid_mapping"] = "spatial_ref"
    z = zi.zones_of(maps, return_period=300)
    write_netcdf(zi.add_flag_variables(maps, z), tmp_path / "hazard.nc")
    with xr.open_dataset(tmp_path / "hazard.nc") as ds:
        v = ds["intensity_class"]
        assert v.dtype == np.uint8 and v.values.tolist() == [[0, 1, 2]]
        assert v.attrs["flag_values"].tolist() == [0, 1, 2, 255]
        assert v.attrs["flag_meanings"] == "none medium high nodata"
        assert ds["hazard_level"].attrs["flag_meanings"] == "none residual low medium high nodata"
        assert ds["hazard_level"].values.tolist() == [[0, 3, 4]]
        assert ds["intensity_class"].rio.crs.to_epsg() == 32632


@pytest.mark.parametrize("edit, field, words", [
    (lambda t: t.replace("height = 2.0", "height = 0.3"), "[[intensity]] high height",
     "non-monotone thresholds: 0.3 below 0.5 of the lower class 'medium'"),
    (lambda t: t.replace("pressure = 100.0", "presure = 100.0"), "[[intensity]] 3 presure",
     "unknown variable or key; did you mean 'pressure'?"),
    (lambda t: t.replace('colour = "#ff0000"', 'colour = "red"'), "[[intensity]] high colour",
     "must be a colour #rrggbb"),
    (lambda t: t.replace("height_speed = 0.5", "height_speed = -1"), "[[intensity]] medium height_speed",
     "must be a number >= 0 (m²/s)"),
])
def test_bad_tables_name_the_file_field_and_fix(tmp_path, edit, field, words):
    path = tmp_path / "bad.toml"
    path.write_text(edit(USER_TABLE))
    with pytest.raises(HazardInputError) as e:
        zi.ClassTable.from_toml(path)
    assert str(path) in str(e.value) and field in str(e.value) and words in str(e.value)


def test_bad_matrix_rows():
    import tomllib

    data = tomllib.loads(zi.DEFAULT_TABLE_TOML)
    data["matrix"] = {"medium": ["high", "medium", "medium"], "hgh": ["high"] * 4}
    with pytest.raises(HazardInputError) as e:
        zi.ClassTable.from_mapping(data, origin="t.toml")
    text = str(e.value)
    assert "[matrix] hgh: is not an intensity class; did you mean 'high'?" in text
    assert "[matrix] medium: must list 4 level name(s)" in text
    data["matrix"] = {"medium": ["high", "high", "high", "residual"], "high": ["high", "medium", "high", "low"]}
    with pytest.raises(HazardInputError) as e:
        zi.ClassTable.from_mapping(data, origin="t.toml")
    assert "gives a lower level than the weaker class 'medium'" in str(e.value)
    assert "rises from probability class 'medium' to the rarer 'low'" in str(e.value)


def _fake_run(folder: Path, maps) -> Path:
    """A run's output folder as `debrisflow run` leaves it (marker, hazard.nc, summary.json), from hand maps."""
    from hazard.inputs.grid import write_netcdf
    from hazard.pipeline.outdir import write_marker

    folder.mkdir(parents=True)
    for name in maps.data_vars:
        maps[name].attrs["grid_mapping"] = "spatial_ref"
    write_netcdf(maps, folder / "hazard.nc")
    (folder / "summary.json").write_text(json.dumps({"files": ["hazard.nc", "summary.json"]}))
    write_marker(folder, "run", ["hazard.nc", "summary.json"])
    return folder


def test_cli_zones_on_a_run_folder_and_bad_table_exit_2(tmp_path, capsys):
    from hazard import cli

    maps = hand_maps([[0.0, 0.5, 2.0, 2.0]], [[0.0, 2.0, 2.0, 0.5]])
    run = _fake_run(tmp_path / "run", maps)
    p = hs.run_cli("zones", str(run), "--return-period", "100")  # as a user types it
    assert p.returncode == 0, p.stderr
    assert "medium                 50 m²" in p.stdout and "high                   25 m²" in p.stdout
    summary = json.loads((run / "summary.json").read_text())
    assert summary["zones"]["intensity_area_m2"] == {"medium": 50.0, "high": 25.0}
    assert {"intensity_class.tif", "hazard_level.tif", "zones.gpkg"} <= set(summary["files"])
    marker = json.loads((run / ".debrisflow-output.json").read_text())
    assert {"hazard.nc", "intensity_class.tif", "zones.gpkg", "hazard_level.tif.aux.xml"} <= set(marker["files"])
    layer = gpd.read_file(run / "zones.gpkg", layer="hazard")
    assert layer["hazard"].tolist() == ["medium", "high"] and layer["area_m2"].tolist() == [50.0, 25.0]
    # the rest in this process (the same main, without a second interpreter's start-up)
    # again without a return period: the hazard files of the first call go, the intensity stays
    assert cli.main(["zones", str(run)]) == 0
    assert not (run / "hazard_level.tif").exists() and (run / "intensity_class.tif").exists()
    assert "hazard_level.tif" not in json.loads((run / ".debrisflow-output.json").read_text())["files"]
    bad = tmp_path / "bad.toml"
    bad.write_text(USER_TABLE.replace("height = 2.0", "height = 0.3"))
    capsys.readouterr()
    assert cli.main(["zones", str(run), "--table", str(bad)]) == 2
    assert f"error: {bad}: [[intensity]] high height: non-monotone thresholds" in capsys.readouterr().err
    assert cli.main(["zones", str(tmp_path)]) == 2
    assert "is not the output folder of a debrisflow run or ensemble" in capsys.readouterr().err
    assert cli.main(["zones", str(run), "--return-period", "0"]) == 2
    assert "error: command line: --return-period: must be > 0 years, got 0" in capsys.readouterr().err


def test_several_runs_with_return_periods_into_one_map(tmp_path):
    from hazard.studies.zones import write_combined_zones

    frequent = _fake_run(tmp_path / "r30", hand_maps([[0.5, 0.0, 0.0]], [[0.5, 0.0, 0.0]]))
    rare = _fake_run(tmp_path / "r300", hand_maps([[2.0, 2.0, 0.5]], [[2.0, 2.0, 0.5]]))
    z = write_combined_zones([frequent, rare], [30, 300], tmp_path / "map")
    # cell 1: medium at 30 a (red) and high at 300 a (red); cell 2: high at 300 a (red); cell 3: medium at 300 a
    assert z.hazard[0].tolist() == [4, 4, 3]
    assert json.loads((tmp_path / "map" / "zones.json").read_text())["hazard_area_m2"]["high"] == 50.0
    assert json.loads((frequent / "summary.json").read_text())["zones"]["probability_classes"] == ["high"]


def test_ensemble_store_probabilities_per_placement(tmp_path):
    from hazard.studies.ensemble import INDEX_VERSION
    from hazard.studies.scenarios import file_name
    from hazard.inputs.grid import write_netcdf
    from hazard.pipeline.outdir import write_marker
    from hazard.studies.zones import write_ensemble_zones

    store = tmp_path / "ens"
    (store / "scenarios").mkdir(parents=True)
    members = {"none#m000": ([2.0, 2.0, 0.5], [2.0, 0.5, 0.5]), "none#m001": ([2.0, 0.5, 0.0], [2.0, 2.0, 0.0]),
               "none#m002": ([0.5, 0.5, 0.0], [0.5, 0.5, 0.0]), "s1#m000": ([0.5, 0.0, 0.0], [0.5, 0.0, 0.0])}
    index = {"version": INDEX_VERSION, "scenarios": {}}
    for key, (h, v) in members.items():
        maps = hand_maps([h], [v])
        for name in maps.data_vars:
            maps[name].attrs["grid_mapping"] = "spatial_ref"
        write_netcdf(maps, store / "scenarios" / file_name(key))
        index["scenarios"][key] = {"status": "ok", "file": file_name(key)}
    (store / "index.json").write_text(json.dumps(index))
    write_marker(store, "ensemble", ["index.json", "scenarios"])
    summary = write_ensemble_zones(store, confidence=0.5)
    with xr.open_dataset(store / "zones.nc") as ds:
        p = ds["probability_intensity"].sel(placement="none").values
        assert p[0] == pytest.approx(np.array([[1.0, 1.0, 1 / 3]]))  # reaches medium (h >= 5 cm)
        assert p[1] == pytest.approx(np.array([[2 / 3, 0.0, 0.0]]))  # reaches high: h > 1 and v > 1 in one member
        assert ds["intensity_class"].sel(placement="none").values.tolist() == [[2, 1, 0]]
        assert ds["intensity_class"].sel(placement="s1").values.tolist() == [[1, 0, 0]]
    assert summary["placements"]["none"] == {"members": 3, "intensity_area_m2": {"medium": 25.0, "high": 25.0}}
    assert gpd.read_file(store / "zones.gpkg", layer="intensity_none")["area_m2"].tolist() == [25.0, 25.0]
    with rasterio.open(store / "zones" / "none_intensity_class.tif") as r:
        assert r.read(1).tolist() == [[2, 1, 0]]


def test_scene_zones_section_checks_its_table(tmp_path):
    from hazard import Scene

    scene = hs.write_scene(tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_text(USER_TABLE.replace("pressure = 100.0", "presure = 100.0"))
    scene.write_text(scene.read_text() + '\n[zones]\ntable = "bad.toml"\n')
    with pytest.raises(HazardInputError) as e:
        Scene.from_toml(scene)
    assert f"{bad}: [[intensity]] 3 presure: unknown variable or key" in str(e.value)
    bad.write_text(USER_TABLE)
    scene.write_text(scene.read_text() + "return_period = 100\n")
    with pytest.raises(HazardInputError) as e:
        Scene.from_toml(scene)
    assert "[zones] return_period: the class table" in str(e.value) and "has no hazard matrix" in str(e.value)


def test_run_with_a_zones_section_writes_the_zones(tmp_path):
    from hazard import Scene, run_scene
    from hazard.pipeline.quicklook import quicklook_figure

    text = hs.SCENE_TOML.replace("end_time = 25.0", "end_time = 8.0") + "\n[zones]\nreturn_period = 30\n"
    result = run_scene(Scene.from_toml(hs.write_scene(tmp_path, text)), out_dir=tmp_path / "out")
    out = tmp_path / "out"
    z = result.summary["zones"]
    with rasterio.open(out / "intensity_class.tif") as r:
        codes = r.read(1)
    assert z["intensity_area_m2"]["high"] == (codes == 2).sum() * CELL * CELL > 0
    assert z["intensity_area_m2"]["medium"] == (codes == 1).sum() * CELL * CELL > 0
    h = result.maps.max_flow_height.values
    assert ((codes > 0) == (h >= 0.05)).all()
    assert z["hazard_area_m2"]["high"] == z["intensity_area_m2"]["high"] + z["intensity_area_m2"]["medium"]
    with xr.open_dataset(out / "hazard.nc") as ds:
        assert ds["hazard_level"].attrs["flag_meanings"].split()[-2] == "high"
    fig = quicklook_figure(result)
    titles = [ax.get_title() for ax in fig.axes]
    assert any(t.startswith("intensity class") for t in titles)
    assert any(t.startswith("hazard level, return period 30 a") for t in titles)


def test_zones_help_matches_the_listed_one():
    import argparse

    from hazard import cli
    from hazard.studies import zones

    parser = cli.build_parser({"zones": zones})
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert {a.dest: a.help for a in sub._choices_actions}["zones"] == cli.PLUGIN_HELP["zones"] == zones.HELP


def test_zones_page_shows_the_built_in_table():
    readme = (Path(__file__).resolve().parents[2] / "docs" / "zones.md").read_text()
    assert zi.DEFAULT_TABLE_TOML.strip() in readme
