"""The QGIS styles a run writes with its outputs, read back without QGIS: each map GeoTIFF's ``.qml`` spans the
quicklook's scale in its colour map and unit with "not reached" transparent; the class rasters' and zones'
styles carry the class table's colours; every layer of ``measures.gpkg`` and ``zones.gpkg`` has a default style
in the file's ``layer_styles``, drawn as the quicklook draws it. (tests/hazard/test_qgis_plugin.py opens them in
a real QGIS.)"""

from __future__ import annotations

import sqlite3
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

KOT = Path(__file__).resolve().parents[2] / "hazard" / "data" / "kot"
#: The maps' units (hazard.pipeline.outputs.MAPS, CF spelling) as a legend writes them.
LEGEND_UNIT = {"m": "m", "m s-1": "m/s", "kPa": "kPa", "s": "s"}


@pytest.fixture(scope="module")
def kot_run(tmp_path_factory):
    """The Kot scene with its dam and resistance areas, short and coarse (20 s at 8 m), with its zones."""
    from hazard import Scene, run_scene
    from hazard.studies.zones import write_run_zones

    scene = Scene.from_toml(KOT / "scene_measures.toml").replace(end_time=20.0, node_spacing=8.0,
                                                                 snapshot_times=[])
    result = run_scene(scene)
    out = result.write(tmp_path_factory.mktemp("styles") / "out")
    write_run_zones(out, return_period=100)
    return result, out


def _qml(path) -> ET.Element:
    return ET.parse(path).getroot()


def _colour(c) -> str:
    from matplotlib.colors import to_hex

    return to_hex(c)


def test_each_map_opens_in_the_quicklooks_colours_and_its_unit(kot_run):
    import rasterio
    from matplotlib import colormaps

    from hazard.pipeline.outputs import MAPS
    from hazard.pipeline.qgisstyle import MAP_STYLES

    result, out = kot_run
    threshold = result.prepared.scene.run.arrival_threshold
    with rasterio.open(out / "max_flow_height.tif") as src:
        h = src.read(1).astype(np.float64)
    footprint = np.nan_to_num(h) >= threshold
    assert footprint.sum() > 100
    for name in result.maps.data_vars:
        assert (out / f"{name}.tif").is_file() and (out / f"{name}.qml").is_file(), name
        cmap, unit, rule = MAP_STYLES[name]
        assert unit == LEGEND_UNIT[MAPS[name][0]], name  # the style's unit is the map's
        root = _qml(out / f"{name}.qml")
        renderer = root.find("pipe/rasterrenderer")
        assert renderer.get("type") == "singlebandpseudocolor"
        items = renderer.findall(".//colorrampshader/item")
        with rasterio.open(out / f"{name}.tif") as src:
            v = src.read(1).astype(np.float64)
        inside = v[footprint & np.isfinite(v)]
        top = np.max(inside) if name == "arrival_time" else np.percentile(inside, 99.0)
        values = [float(i.get("value")) for i in items]
        assert values[0] == 0.0 and values[-1] == pytest.approx(max(top, 1e-3), rel=1e-6), name
        assert np.all(np.diff(values) > 0)
        # the colours are the colour map's at each stop, the labels in the unit
        fractions = np.linspace(0, 1, len(items))
        assert [i.get("color") for i in items] == [_colour(colormaps[cmap](f)) for f in fractions], name
        assert all(i.get("label").endswith(f" {unit}") for i in items), name
        assert renderer.find(".//rampLegendSettings").get("suffix") == f" {unit}"
        entries = renderer.findall("rasterTransparency/singleValuePixelList/pixelListEntry")
        if rule == "nan":
            assert entries == [] and name == "arrival_time"
            continue
        (entry,) = entries
        assert entry.get("percentTransparent") == "100"
        clear_up_to = float(entry.get("max"))
        if rule == "threshold":
            # transparent strictly below the threshold, drawn from it: the quicklook's h >= threshold
            assert clear_up_to < np.float32(threshold) and np.nextafter(np.float32(clear_up_to), np.float32(1)) \
                >= np.float32(threshold)
            drawn = np.isfinite(v) & (v > clear_up_to)
            assert np.array_equal(drawn, footprint) if name == "max_flow_height" else True
        else:
            assert clear_up_to == 0.0
    # the height's ramp ends where the quicklook's colour bar does
    from hazard.pipeline.mapstyle import clipped_scale

    scale = clipped_scale(np.where(footprint, h, np.nan), percentile=99.0)
    items = _qml(out / "max_flow_height.qml").findall(".//colorrampshader/item")
    assert float(items[-1].get("value")) == pytest.approx(scale.vmax) and scale.cmap == MAP_STYLES[
        "max_flow_height"][0]


def test_class_rasters_show_the_tables_colours_and_leave_not_reached_clear(kot_run):
    from hazard.scene.intensity import default_table

    _, out = kot_run
    t = default_table()
    for name, items in (("intensity_class", t.classes), ("hazard_level", t.levels)):
        entries = _qml(out / f"{name}.qml").findall(".//paletteEntry")
        assert [(e.get("value"), e.get("color"), e.get("label")) for e in entries] == [
            (str(k), c.colour, c.name) for k, c in enumerate(items, start=1)]


def _styles(gpkg) -> dict[str, str]:
    con = sqlite3.connect(gpkg)
    try:
        rows = con.execute("SELECT f_table_name, styleQML FROM layer_styles WHERE useAsDefault").fetchall()
        registered = con.execute("SELECT data_type FROM gpkg_contents WHERE table_name = 'layer_styles'").fetchone()
        layers = [r[0] for r in con.execute("SELECT table_name FROM gpkg_geometry_columns")]
    finally:
        con.close()
    assert registered == ("attributes",)
    styles = dict(rows)
    assert len(styles) == len(rows) and sorted(styles) == sorted(layers)  # one default per layer, every layer
    return styles


def _symbol_props(qml: str) -> list[dict[str, str]]:
    root = ET.fromstring(qml)
    return [{p.get("k"): p.get("v") for p in layer.findall("prop")} for layer in root.iter("layer")]


def test_measures_open_as_the_quicklook_draws_them(kot_run):
    from matplotlib.colors import to_rgba

    from hazard.pipeline import mapstyle as ms

    def rgba(c, alpha=None) -> str:
        return ",".join(str(round(255 * x)) for x in to_rgba(c, alpha))

    _, out = kot_run
    styles = _styles(out / "measures.gpkg")
    assert sorted(styles) == ["checkpoints", "dams", "resistance", "screens"]
    (cp,) = _symbol_props(styles["checkpoints"])
    assert cp["line_color"] == rgba(ms.CHECKPOINT["color"])
    assert float(cp["line_width"]) == pytest.approx(ms.CHECKPOINT["lw"] * 25.4 / 72, abs=1e-3)
    (dam,) = _symbol_props(styles["dams"])
    assert dam["line_color"] == rgba(ms.DAM["color"]) and float(dam["line_width"]) > float(cp["line_width"])
    (screen,) = _symbol_props(styles["screens"])
    assert screen["color"] == rgba(ms.SCREEN["fc"], ms.SCREEN["alpha"])
    assert screen["outline_color"] == rgba(ms.SCREEN["ec"])
    hatch, outline = _symbol_props(styles["resistance"])
    assert outline["style"] == "no" and outline["outline_color"] == rgba(ms.RESISTANCE["ec"])
    assert hatch["style"] != "solid"
    for layer, qml in styles.items():
        root = ET.fromstring(qml)
        assert root.get("labelsEnabled") == "1", layer
        assert root.find(".//text-style").get("fieldName") == "name", layer


def test_zones_polygons_open_in_the_tables_colours(kot_run):
    import geopandas as gpd

    from hazard.scene.intensity import default_table

    _, out = kot_run
    t = default_table()
    styles = _styles(out / "zones.gpkg")
    assert sorted(styles) == ["hazard", "intensity"]
    for layer, items in (("intensity", t.classes), ("hazard", t.levels)):
        root = ET.fromstring(styles[layer])
        renderer = root.find("renderer-v2")
        assert renderer.get("type") == "categorizedSymbol" and renderer.get("attr") == "code"
        cats = renderer.findall("categories/category")
        assert [(c.get("value"), c.get("label")) for c in cats] == [(str(k), c.name)
                                                                   for k, c in enumerate(items, start=1)]
        by_name = {s.get("name"): s for s in renderer.findall("symbols/symbol")}
        for cat, item in zip(cats, items, strict=True):
            fill = {p.get("k"): p.get("v") for p in by_name[cat.get("symbol")].iter("prop")}
            r, g, b = (int(x) for x in fill["color"].split(",")[:3])
            assert f"#{r:02x}{g:02x}{b:02x}" == item.colour
        # the layer still reads as it did: the style table is not a layer's data
        gdf = gpd.read_file(out / "zones.gpkg", layer=layer)
        assert set(gdf["code"]) <= set(range(1, len(items) + 1)) and len(gdf) > 0


def test_styles_are_outputs_the_folder_owns(kot_run):
    """The ``.qml`` files are listed in the folder's marker as the run's own: a later run replaces them."""
    import json

    _, out = kot_run
    marker = json.loads((out / ".debrisflow-output.json").read_text())
    assert {f"{n}.qml" for n in kot_run[0].maps.data_vars} <= set(marker["files"])


def test_write_layer_styles_replaces_the_default_and_skips_missing_layers(tmp_path):
    import geopandas as gpd
    import shapely

    from hazard.common.qml import write_layer_styles

    path = tmp_path / "x.gpkg"
    gpd.GeoDataFrame({"name": ["a"]}, geometry=[shapely.LineString([(0, 0), (1, 1)])], crs="EPSG:31287").to_file(
        path, layer="checkpoints")
    assert write_layer_styles(path, {"checkpoints": "<qgis/>", "dams": "<qgis/>"}) == ["checkpoints"]
    assert write_layer_styles(path, {"checkpoints": "<qgis a='2'/>"}) == ["checkpoints"]
    assert _styles(path) == {"checkpoints": "<qgis a='2'/>"}
