"""The QGIS plugin in a real, headless QGIS: every algorithm run through ``processing.run`` on the shipped Kot
scene at a coarse spacing, by QGIS's own Python (``/usr/bin/python3``, tests/qgis_driver.py) with the plugin
installed by ``debrisflow qgis-install`` into a scratch profile, running this tree's ``debrisflow`` as a separate
process. Checked: the outputs, every layer of the group valid with its style, Cancel (SIGINT: exit 130, nothing
written), and a bad layer's exit-2 message as the algorithm's error, word for word.

Skipped only when QGIS's Python bindings are absent and ``CI`` is unset; in CI a missing QGIS fails them
(``.ci/run`` installs it). The studies (ensemble, optimise, fit, convergence) are marked ``slow``: in the default
run, deselected by ``-m 'not slow'``."""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

import hazard_scenes as hs
import qgis_harness as qh

ROOT = Path(__file__).resolve().parents[2]
KOT = qh.KOT
#: The coarse Kot scene: 12 m nodes, 60 s (a few seconds a run).
SPACING, END = 12.0, 60.0


@pytest.fixture(scope="module")
def qgis(tmp_path_factory):
    """A scratch profile with the plugin installed, a command running this tree's ``debrisflow``, and the coarse
    Kot scene: ``(plugins folder, command, scene folder)``."""
    if not qh.qgis_present():
        message = f"QGIS's Python bindings are not importable by {qh.QGIS_PYTHON} (apt-get install python3-qgis qgis-providers)"
        if os.environ.get("CI"):
            pytest.fail(message + "; in CI the QGIS tests must run")
        pytest.skip(message)
    tmp = tmp_path_factory.mktemp("qgis")
    plugins, command = qh.setup(tmp)
    kot = tmp / "kot"
    shutil.copytree(KOT, kot)
    text = (kot / "scene.toml").read_text()
    text = re.sub(r"(?m)^end_time = .*$", f"end_time = {END}", text)
    text = re.sub(r"(?m)^node_spacing = .*$", f"node_spacing = {SPACING}", text)
    text = re.sub(r"(?m)^snapshot_times = .*$", "", text)
    (kot / "scene.toml").write_text(text)
    return plugins, command, kot


def drive(qgis, tmp_path, algorithm=None, parameters=None, **extra) -> dict:
    return qh.drive(qgis[0], qgis[1], tmp_path, algorithm, parameters, **extra)


def test_a_command_that_is_not_there_is_named_with_the_fix(qgis, tmp_path):
    result = qh.drive(qgis[0], tmp_path / "no-such-env" / "debrisflow", tmp_path, "debrisflow:run",
                      {"SCENE": str(qgis[2] / "scene.toml"), "OUTPUT": str(tmp_path / "out")})
    assert result["error"].startswith(f"cannot run {tmp_path / 'no-such-env' / 'debrisflow'} (No such file")
    assert "Processing > Options > Providers > debrisflow" in result["error"]
    assert not (tmp_path / "out").exists()


def _by_name(result) -> dict:
    return {lyr["name"]: lyr for lyr in result["layers"]}


def _check_group(result, folder: Path):
    """Every layer valid, in one group named for the folder, in the DTM's CRS, with its style's renderer."""
    layers = result["layers"]
    assert layers and all(lyr["valid"] for lyr in layers), [lyr["name"] for lyr in layers if not lyr["valid"]]
    assert {lyr["group"] for lyr in layers} == {folder.name}
    assert {lyr["crs"] for lyr in layers} == {"EPSG:31287"}
    for lyr in layers:
        stem = Path(lyr["source"].split("|")[0]).stem
        if lyr["source"].endswith(".tif") and stem in ("intensity_class", "hazard_level"):
            assert lyr["renderer"] == "paletted", lyr
        elif lyr["name"] == "DTM hillshade":
            assert lyr["renderer"] == "hillshade"
        elif lyr["source"].endswith(".tif"):
            assert lyr["renderer"] == "singlebandpseudocolor", lyr
            # the ramp QGIS shows is the one written beside the GeoTIFF
            import xml.etree.ElementTree as ET

            items = ET.parse(folder / f"{stem}.qml").getroot().findall(".//colorrampshader/item")
            assert [[float(i.get("value")), i.get("color"), i.get("label")] for i in items] == [
                [pytest.approx(v), c, t] for v, c, t in lyr["ramp"]]
        elif stem == "zones":
            assert lyr["renderer"] == "categorizedSymbol"
        else:
            assert lyr["renderer"] == "singleSymbol", lyr
    return _by_name(result)


@pytest.fixture(scope="module")
def scene_run(qgis, tmp_path_factory):
    """``debrisflow:run`` on the coarse Kot scene file."""
    tmp = tmp_path_factory.mktemp("qgis-run")
    out = tmp / "kot-run"
    result = drive(qgis, tmp, "debrisflow:run", {"SCENE": str(qgis[2] / "scene.toml"), "OUTPUT": str(out)})
    return result, out


def test_the_provider_has_an_algorithm_for_every_command(qgis, tmp_path):
    """QGIS starts the installed plugin (classFactory, initGui), which registers the provider; unloading the
    plugin removes it."""
    result = drive(qgis, tmp_path, unload=True)
    assert result["started"] and not result["provider_after_unload"]
    assert result["algorithms"] == sorted(f"debrisflow:{n}" for n in (
        "run", "run_layers", "zones", "ensemble", "optimise", "fit", "convergence"))


def test_run_a_scene_file_and_open_its_styled_group(scene_run):
    from hazard.pipeline.mapstyle import CHECKPOINT, SCREEN
    from matplotlib.colors import to_hex

    result, out = scene_run
    assert "error" not in result, result.get("error")
    assert result["results"]["OUTPUT_FOLDER"] == str(out)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["nodes"]["spacing_m"] == SPACING and summary["run"]["simulated_time_s"] <= END + 1e-6
    # progress came from the command's progress line, up to the end
    assert result["progress"][1] == 100.0 and result["progress"][2] >= 3
    layers = _check_group(result, out)
    tifs = {p.stem for p in out.glob("*.tif")}
    assert tifs <= set(layers) and "DTM hillshade" in layers
    assert layers["measures: checkpoints"]["colour"] == to_hex(CHECKPOINT["color"])
    assert layers["measures: screens"]["colour"] == to_hex(SCREEN["fc"])
    shown = {n for n, lyr in layers.items() if lyr["shown"]}
    assert shown == {"max_flow_height", "measures: checkpoints", "measures: screens", "DTM hillshade"}
    assert layers["max_flow_height"]["ramp"][-1][2].endswith(" m")
    assert layers["max_flow_speed"]["ramp"][-1][2].endswith(" m/s")
    assert layers["max_impact_pressure"]["ramp"][-1][2].endswith(" kPa")
    assert layers["arrival_time"]["ramp"][-1][2].endswith(" s")


def _layers_parameters(out, **changes) -> dict:
    return qh.kot_layers_parameters(out, SPACING, END, **changes)


def test_run_from_layers_gives_the_scene_files_run_and_writes_its_scene(qgis, scene_run, tmp_path):
    """The Kot layers and keys picked in QGIS run the same model as the Kot scene file: the same maps. The scene
    file written beside the outputs reruns it from the command line."""
    import xarray as xr

    from hazard import Scene
    from hazard.qgis import scenefile

    out = tmp_path / "from-layers"
    result = drive(qgis, tmp_path, "debrisflow:run_layers", _layers_parameters(out))
    assert "error" not in result, result.get("error")
    scene_file = Path(result["results"]["SCENE"])
    assert scene_file == out / "scene.toml" and scenefile.is_plugin_scene(scene_file.read_text())
    scene = Scene.from_toml(scene_file)
    assert scene.run.node_spacing == SPACING and scene.material.law == "voellmy"
    layers = _check_group(result, out)
    assert not [n for n in layers if n.startswith("scene-layers")]  # the inputs are the user's layers already
    with xr.open_dataset(out / "hazard.nc") as a, xr.open_dataset(scene_run[1] / "hazard.nc") as b:
        for name in ("max_flow_height", "max_flow_speed", "deposit_height"):
            np.testing.assert_allclose(a[name].values, b[name].values, rtol=1e-6, atol=1e-9, err_msg=name)
    # and run again from the command line: the folder is the run's own, its scene file the plugin's
    rerun = hs.run_cli("run", str(scene_file), "--out", str(out), "--overwrite", "--quiet")
    assert rerun.returncode == 0, rerun.stderr


def test_zones_of_a_run_open_in_the_tables_colours(qgis, scene_run, tmp_path):
    from hazard.scene.intensity import default_table

    _, run_dir = scene_run
    result = drive(qgis, tmp_path, "debrisflow:zones", {"RUN": str(run_dir), "RETURN_PERIOD": 100})
    assert "error" not in result, result.get("error")
    layers = _check_group(result, run_dir)
    t = default_table()
    assert layers["hazard_level"]["classes"] == [[k, c.colour, c.name] for k, c in enumerate(t.levels, start=1)]
    assert layers["intensity_class"]["classes"] == [[k, c.colour, c.name]
                                                    for k, c in enumerate(t.classes, start=1)]
    assert layers["hazard_level"]["shown"] and not layers["intensity_class"]["shown"]
    zones = layers["zones: hazard"]
    assert [c[1:] for c in zones["classes"]] == [[lv.colour, lv.name] for lv in t.levels]


def test_cancel_interrupts_the_command_and_leaves_nothing(qgis, tmp_path):
    """Cancel sends SIGINT once the run is under way (at its first progress line, a tenth of the end time): the
    command stops (exit 130) and writes nothing; the algorithm reports the command's interrupted line."""
    out = tmp_path / "cancelled"
    params = {"SCENE": str(qgis[2] / "scene.toml"), "OUTPUT": str(out), "END_TIME": 600, "NODE_SPACING": 8}
    result = drive(qgis, tmp_path, "debrisflow:run", params, cancel_after=10)
    assert result["error"].startswith("interrupted (SIGINT): the run stopped and nothing was written"), result
    assert result["progress"][1] < 100
    assert not out.exists() or not any(out.iterdir())
    assert result["layers"] == []


def _release_gpkg(path, *, crs, shift=(0.0, 0.0)) -> str:
    import geopandas as gpd
    import shapely

    release = gpd.read_file(KOT / "features.gpkg", layer="release")
    geoms = [shapely.affinity.translate(g, *shift) for g in release.geometry]
    gpd.GeoDataFrame({"thickness": release["thickness"]}, geometry=geoms, crs=crs).to_file(path, layer="release")
    return f"{path}|layername=release"


@pytest.mark.parametrize("bad", ["no CRS", "outside the DTM"])
def test_a_bad_layer_gives_the_commands_message_word_for_word(qgis, tmp_path, bad):
    """A release layer without a CRS, or one outside the DTM: the algorithm's error is the message the command
    prints for the scene file it wrote (exit 2), word for word."""
    from hazard.qgis.command import error_message

    release = _release_gpkg(tmp_path / "release.gpkg", crs=None if bad == "no CRS" else "EPSG:31287",
                            shift=(0.0, 0.0) if bad == "no CRS" else (50_000.0, 0.0))
    out = tmp_path / "bad"
    params = _layers_parameters(out, RELEASE=release, SCREENS=None, SCREEN_K_FIELD=None, RU=0.0, SECTIONS=None)
    result = drive(qgis, tmp_path, "debrisflow:run_layers", params)
    cli = hs.run_cli("run", str(out / "scene.toml"), "--out", str(tmp_path / "cli"), "--quiet")
    assert cli.returncode == 2
    assert result["error"] == error_message(cli.stderr)
    assert ("CRS" in result["error"]) if bad == "no CRS" else ("DTM" in result["error"])
    assert not (out / "summary.json").exists()


# ------------------------------------------------------------------------------------------------ studies
@pytest.mark.slow
def test_ensemble_ranks_a_station(qgis, tmp_path):
    out = tmp_path / "ensemble"
    result = drive(qgis, tmp_path, "debrisflow:ensemble", {
        "SCENE": str(qgis[2] / "scene.toml"), "STATIONS": "1100", "SCREEN_LENGTH": 20, "SCREEN_WIDTH": 90,
        "MAX_SCREENS": 1, "MEMBERS": 1, "EXTRA": "--workers 2 --threads", "OUTPUT": str(out), "LOAD": False})
    assert "error" not in result, result.get("error")
    assert (out / "index.json").is_file() and result["progress"][1] == 100.0


@pytest.mark.slow
def test_optimise_a_small_budget(qgis, tmp_path):
    out = tmp_path / "optimise"
    result = drive(qgis, tmp_path, "debrisflow:optimise", {
        "SCENE": str(qgis[2] / "scene.toml"), "STATIONS": "950:1400", "LENGTHS": "10:30", "MAX_SCREENS": 1,
        "BUDGET": 30, "SCREEN_WIDTH": 90, "COARSE_RUNS": 2, "CONFIRM": 1, "EXTRA": "--workers 2 --threads",
        "OUTPUT": str(out)})
    assert "error" not in result, result.get("error")
    assert (out / "optimise.gpkg").is_file()
    from hazard.pipeline.mapstyle import SCREEN
    from matplotlib.colors import to_hex

    layers = _by_name(result)
    assert layers and all(lyr["valid"] for lyr in layers.values())
    # the placements open as screens, the best one drawn
    placements = {n: lyr for n, lyr in layers.items() if n.startswith("optimise: ")}
    assert "optimise: best" in placements and placements["optimise: best"]["shown"]
    assert {lyr["colour"] for lyr in placements.values()} == {to_hex(SCREEN["fc"])}


@pytest.mark.slow
def test_fit_to_an_observed_footprint(qgis, scene_run, tmp_path):
    """The run's own footprint as the observed event (its intensity polygons, written by the zones test or here)."""
    import geopandas as gpd
    import shapely

    _, run_dir = scene_run
    observed = tmp_path / "observed.gpkg"
    footprint = gpd.read_file(run_dir / "zones.gpkg", layer="intensity") if (run_dir / "zones.gpkg").is_file() \
        else None
    if footprint is None:
        import rasterio
        import rasterio.features

        with rasterio.open(run_dir / "max_flow_height.tif") as src:
            mask = np.nan_to_num(src.read(1)) >= 0.05
            parts = [shapely.geometry.shape(g) for g, _ in
                     rasterio.features.shapes(mask.astype(np.uint8), mask=mask, transform=src.transform)]
        footprint = gpd.GeoDataFrame(geometry=[shapely.union_all(parts)], crs="EPSG:31287")
    gpd.GeoDataFrame(geometry=[shapely.union_all(list(footprint.geometry))], crs="EPSG:31287").to_file(observed)
    out = tmp_path / "fit"
    result = drive(qgis, tmp_path, "debrisflow:fit", {
        "SCENE": str(qgis[2] / "scene.toml"), "OBSERVED": str(observed), "PARAMS": "friction_angle=26:34",
        "RUNS": 2, "EXTRA": "--rounds 1 --workers 2 --threads", "OUTPUT": str(out), "LOAD": False})
    assert "error" not in result, result.get("error")
    assert (out / "fit.txt").is_file()


@pytest.mark.slow
def test_convergence_at_two_spacings(qgis, tmp_path):
    out = tmp_path / "convergence"
    result = drive(qgis, tmp_path, "debrisflow:convergence", {
        "SCENE": str(qgis[2] / "scene.toml"), "LEVELS": 0, "NODE_SPACING": 16, "END_TIME": 30,
        "EXTRA": "--workers 2 --threads", "OUTPUT": str(out)})
    assert "error" not in result, result.get("error")
    assert (out / "convergence.json").is_file()
    # each level a subgroup of the study's group, the finest drawn
    layers = result["layers"]
    assert layers and all(lyr["valid"] for lyr in layers)
    assert {lyr["group"] for lyr in layers} == {"spacing-16.000m", "spacing-22.627m"}
    shown = {lyr["group"] for lyr in layers if lyr["shown"]}
    assert shown == {"spacing-16.000m"}
