"""What a new user met (the front page's promises against the program): each defect reproduced, then held."""

from __future__ import annotations

import hazard_scenes as hs
import numpy as np
import pytest


# ------------------------------------------------------------------------------------------------ 1
def test_edge_cells_lie_next_to_the_nodata_as_the_maps_hold_it(tmp_path):
    """A nodata block in the DTM's northern rows: the cells next to it, in the maps' order (the DTM's rows as
    read), are the edge; the same block mirrored north-south (the core's terrain order) is not."""
    import rioxarray  # noqa: F401
    import xarray as xr

    from hazard.pipeline.prepare import prepare
    from hazard.pipeline.run import edge_cells
    from hazard import Scene

    dtm = hs.plane_dtm()
    z = dtm.values.copy()
    z[3:6, 50:60] = -9999.0  # rows 3-5 from the north edge, x 250-300 m: on the flat, off the centre line
    dtm.copy(data=z).rio.write_nodata(-9999.0).rio.to_raster(tmp_path / "dtm.tif")
    hs.write_layers(tmp_path)
    (tmp_path / "scene.toml").write_text(hs.SCENE_TOML)
    p = prepare(Scene.from_toml(tmp_path / "scene.toml"))
    with xr.open_dataarray(tmp_path / "dtm.tif") as da:
        values = da.squeeze().values
        nodata = np.isnan(values) | (values == -9999.0)
    edge = edge_cells(p)
    assert edge.shape == nodata.shape and nodata.sum() == 30
    assert edge[2, 50:60].all() and edge[6, 50:60].all() and edge[3:6, 49].all() and edge[3:6, 60].all()
    assert not edge[nodata].any()
    mirrored = nodata[::-1]
    assert not edge[mirrored.nonzero()[0].min() - 1, 50:60].any()  # the mirror's neighbours are no edge
    border = np.zeros_like(edge)
    border[0, :] = border[-1, :] = border[:, 0] = border[:, -1] = True
    assert edge[~border].sum() == 2 * 10 + 2 * 3  # the block's four sides, nothing else inside


# ------------------------------------------------------------------------------------------------ 2, 3
def _scene(tmp_path, text):
    hs.write_dtm(tmp_path / "dtm.tif")
    hs.write_layers(tmp_path)
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return path


NO_CHECKPOINTS = hs.saturated_scene().replace('[checkpoints]\npath = "layers.gpkg"\nlayer = "checkpoints"\n'
                                               'name_attribute = "name"\n', "")
NO_PORE_PRESSURE = hs.SCENE_TOML  # dry: a screen would have no pore pressure to drain


@pytest.fixture
def nothing_runs(monkeypatch):
    """No cluster may start: the refusal comes before any scenario."""
    from hazard.studies import ensemble

    def refuse(*args, **kwargs):
        raise AssertionError("a cluster was started: a scenario would have run")

    monkeypatch.setattr(ensemble, "connect", refuse)


@pytest.mark.parametrize("command", [
    ["optimise", "--stations", "120:180", "--lengths", "10:20", "--budget", "40", "--coarse-runs", "2"],
    ["ensemble", "--stations", "150,170", "--screen-length", "15"],
])
@pytest.mark.parametrize("text, words", [
    (NO_CHECKPOINTS, ["[checkpoints]", "the objective volume_passed is measured at a checkpoint line"]),
    (NO_PORE_PRESSURE, ["[screens]", "`debrisflow run` refuses the scene", "[pore_pressure]"]),
])
def test_optimise_and_ensemble_refuse_a_scene_they_cannot_run(tmp_path, capsys, nothing_runs, command, text,
                                                              words):
    from hazard import cli

    scene = _scene(tmp_path, text)
    out = tmp_path / "out"
    code = cli.main([command[0], str(scene), *command[1:], "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert all(w in err for w in words), err
    assert "Traceback" not in err and not out.exists()


def test_ensemble_in_python_refuses_an_objective_the_scene_cannot_answer(tmp_path, nothing_runs):
    from hazard.studies import ensemble
    from hazard.common.errors import HazardInputError
    from hazard import Scene

    scene = Scene.from_toml(_scene(tmp_path, NO_CHECKPOINTS))
    with pytest.raises(HazardInputError, match=r"\[checkpoints\]"):
        ensemble.run_ensemble(scene, hs.screen_gdf(), out_dir=tmp_path / "e")
    for objective in ("runout", "pressure_area"):  # these need no checkpoint line
        ensemble.check_study_scene(scene, objective)


# ------------------------------------------------------------------------------------------------ 4
def test_a_scene_takes_a_geodataframe_in_place_of_its_layer_file(tmp_path):
    """``scene.replace(screens=res.best_screens)`` on a scene whose [screens] named a file and a layer: the
    GeoDataFrame replaces both (the layer name belonged to the file)."""
    from hazard.pipeline.prepare import prepare
    from hazard import Scene

    scene = Scene.from_toml(_scene(tmp_path, hs.saturated_scene(screens=True)))
    assert scene.screens.layer == "screens"
    gdf = hs.screen_gdf().assign(name=["best"])
    changed = scene.replace(screens=gdf)
    assert changed.screens.layer is None and changed.screens.permeability_attribute == "k"
    p = prepare(changed)
    assert list(p.screen_names) == ["best"] and p.screen_labels.max() == 1
    assert scene.replace(checkpoints=hs.checkpoint_gdf()).checkpoints.layer is None
    assert scene.replace(screens=str(tmp_path / "layers.gpkg")).screens.layer == "screens"  # a file keeps it


# ------------------------------------------------------------------------------------------------ 8
def _help(command, capsys):
    from hazard import cli

    with pytest.raises(SystemExit) as e:
        cli.main([command, "--help"])
    assert e.value.code == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("command", ["ensemble", "optimise", "fit", "run"])
def test_help_gives_examples_defaults_and_every_exit_code(command, capsys):
    import argparse

    from hazard import cli

    text = _help(command, capsys)
    assert "examples:" in text and "130 interrupted" in text and "2 bad input" in text
    parser = cli.build_parser(cli._plugins([command]))
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices.get(command)
    for action in sub._actions:
        if action.option_strings and action.default not in (None, False, argparse.SUPPRESS, []) \
                and action.help != argparse.SUPPRESS:
            assert "default" in sub.formatter_class("x")._get_help_string(action), action.option_strings


def test_ensemble_has_quiet(monkeypatch, tmp_path, capsys):
    from hazard import cli
    from hazard.studies import ensemble

    seen = {}

    def fake(scene, cands, **kw):
        seen.update(kw)
        raise ensemble.HazardInputError("x", "y", "stop here", "nothing")

    monkeypatch.setattr(ensemble, "run_ensemble", fake)
    scene = _scene(tmp_path, hs.saturated_scene(screens=True))
    assert cli.main(["ensemble", str(scene), "--quiet", "--out", str(tmp_path / "e")]) == 2
    assert seen["progress"] is False


def test_fit_prints_values_to_the_precision_of_their_box():
    from types import SimpleNamespace

    from hazard.studies import backanalysis as ba

    rec = {"run": 0, "round": 0, "status": "ok", "parameters": {"friction_angle": 27.21334, "pore_pressure_ratio":
           0.81234}, "score": 0.0735, "area_term": 0.061, "runout_m": 1398.1}
    res = SimpleNamespace(bounds={"friction_angle": (20.0, 36.0), "pore_pressure_ratio": (0.6, 1.0)},
                          observed=SimpleNamespace(depths=None), records=[rec], best_run=0,
                          best=rec["parameters"], best_score=0.0735, tolerance=0.066,
                          uncertainty={"friction_angle": (25.3604, 30.0651), "pore_pressure_ratio": (0.7512, 0.9)})
    text = ba.format_table(res)
    assert "best friction_angle = 27.2, range 25.4 .. 30.1" in text
    assert "best pore_pressure_ratio = 0.812, range 0.751 .. 0.900" in text
    assert " 27.2 " in text.splitlines()[2] + " " and "27.213" not in text


# ------------------------------------------------------------------------------------------------ 10
def _error(argv, capsys):
    from hazard import cli

    code = cli.main(argv)
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err, err
    return err


def test_messages_name_what_the_user_gave(tmp_path, capsys, nothing_runs):
    scene = _scene(tmp_path, hs.saturated_scene(screens=True))
    err = _error(["ensemble", str(scene), "--stations", "150,170", "--offset", "1,2,3", "--out",
                  str(tmp_path / "e")], capsys)
    assert "command line: --offset: 3 finite offsets for 2 stations" in err and "--stations" not in err
    err = _error(["ensemble", str(scene), "--param", "friction_angle=gauss:30:2", "--out", str(tmp_path / "e")],
                 capsys)
    assert "unknown distribution 'gauss'" in err and "friction_angle=normal:30:2" in err
    assert "('gauss'" not in err
    dot = tmp_path / "dot.toml"
    dot.write_text(scene.read_text().replace('dir = "out"', 'dir = "."'))
    err = _error(["run", str(dot)], capsys)
    assert f"{dot}: [output] dir: is a folder that holds files" in err and "--out:" not in err
    err = _error(["run", str(scene), "--node-spacing", "0.005", "--out", str(tmp_path / "o")], capsys)
    assert "command line: --node-spacing: about" in err and "[run] node_spacing" not in err
    layer = tmp_path / "layer.toml"
    layer.write_text(scene.read_text().replace('layer = "checkpoints"', 'layer = "checkpoint"'))
    err = _error(["run", str(layer), "--out", str(tmp_path / "o")], capsys)
    assert "[checkpoints] layer 'checkpoint': no such layer" in err and "did you mean 'checkpoints'?" in err


def test_a_bad_colour_is_one_problem_not_a_cascade(tmp_path):
    from hazard.common.errors import HazardInputError
    from hazard.scene.intensity import DEFAULT_TABLE_TOML, load_table

    table = tmp_path / "table.toml"
    table.write_text(DEFAULT_TABLE_TOML.replace('colour = "#3d7dd8"', 'colour = "blue"', 1))
    with pytest.raises(HazardInputError) as e:
        load_table(table)
    assert "must be a colour #rrggbb, got 'blue'" in str(e.value)
    assert "[matrix]" not in str(e.value) and len(getattr(e.value, "errors", [e.value])) == 1


# ------------------------------------------------------------------------------------------------ 9
def test_progress_into_a_log_is_lines_not_carriage_returns(capsys, monkeypatch):
    """stderr captured (not a terminal, as a log file): a line per tenth of the end time, no ``\\r``; the last
    says stepping is done, and a line says what follows."""
    from hazard.pipeline import run

    clock = iter(float(k) for k in range(10_000))
    monkeypatch.setattr(run.time, "perf_counter", lambda: next(clock))
    bar = run.ProgressBar(150.0)
    for k in range(301):
        bar.update(0.5 * k, 1097)
    bar.update(150.0, 1097, force=True, final=True)
    bar.close("stepping done; the maps, the summary and the outputs follow ...")
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert "\r" not in err
    assert 10 <= len(lines) <= 13, lines
    assert "stepping done" in lines[-2] and "left" not in lines[-2] and "outputs follow" in lines[-1]


def test_progress_on_a_terminal_redraws_one_line():
    import io

    from hazard.pipeline import run

    class Tty(io.StringIO):
        def isatty(self):
            return True

    out = Tty()
    bar = run.ProgressBar(10.0, stream=out)
    bar.update(5.0, 10, force=True)
    bar.update(10.0, 10, force=True, final=True)
    bar.close()
    assert out.getvalue().count("\r") == 2 and out.getvalue().endswith("\n")


# ------------------------------------------------------------------------------------------------ 11
def test_the_zones_notebook_draws_maps_not_pictures():
    """Every panel of notebooks/hazard_zones.ipynb that draws a hillshade is finished as a map (scale bar, north
    arrow, CRS, axis labels: hazard.pipeline.mapstyle.finish_map) with its x ticks thinned; its text quotes no area."""
    import json
    import re
    from pathlib import Path

    nb = json.loads((Path(__file__).resolve().parents[2] / "notebooks" / "hazard_zones.ipynb").read_text())
    maps = [("".join(c["source"])) for c in nb["cells"] if c["cell_type"] == "code"
            and "draw_hillshade" in "".join(c["source"])]
    assert len(maps) == 2
    for src in maps:
        assert "ms.finish_map(ax, dtm.rio.crs" in src and "locator_params(axis=\"x\"" in src
    text = "".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "markdown")
    assert not re.search(r"\d[\d,]{3,} m²", text), "a figure typed into the notebook's text goes stale"


# ------------------------------------------------------------------------------------------------ 5
def test_zones_redraw_the_quicklook_and_leave_class_0_transparent(tmp_path, capsys):
    """``debrisflow zones --return-period T`` on a run's folder draws the classes and levels into its quicklook,
    and each class raster has a QGIS style that draws the classes only (class 0, not reached, transparent)."""
    import xml.etree.ElementTree as ET

    from matplotlib.image import imread

    from hazard import cli

    scene = _scene(tmp_path, hs.SCENE_TOML)
    out = tmp_path / "run"
    assert cli.main(["run", str(scene), "--out", str(out), "--quiet"]) == 0
    before = imread(out / "quicklook.png").shape
    assert cli.main(["zones", str(out), "--return-period", "100"]) == 0
    printed = capsys.readouterr().out
    after = imread(out / "quicklook.png").shape
    assert after[1] > 2 * before[1] * 0.9, (before, after)  # the map and two panels: intensity, hazard level
    assert "quicklook.png redrawn with the zones" in printed
    for name, n in (("intensity_class", 2), ("hazard_level", 4)):
        style = ET.parse(out / f"{name}.qml").getroot()
        entries = style.findall(".//paletteEntry")
        assert [e.get("value") for e in entries] == [str(k) for k in range(1, n + 1)]  # no 0, no 255
        assert all(e.get("color", "").startswith("#") for e in entries)
    marker = (out / ".debrisflow-output.json").read_text()
    assert "intensity_class.qml" in marker and "quicklook.png" in marker


# ------------------------------------------------------------------------------------------------ the demo from any install
def test_copy_scene_gives_a_scene_that_runs_where_it_lands(tmp_path, capsys):
    from hazard import cli
    from hazard.scene.demo import data_dir
    from hazard import Scene

    target = tmp_path / "my-kot"
    assert cli.main(["demo", "--copy-scene", str(target)]) == 0
    assert "copied the Kot scene into" in capsys.readouterr().out
    assert {f.name for f in data_dir().iterdir() if f.is_file()} == {f.name for f in target.iterdir()}
    copied = Scene.from_toml(target / "scene.toml")
    assert copied.hash() == Scene.from_toml(data_dir() / "scene.toml").hash()  # the same bytes, found there
    assert str(copied.dtm.path).startswith(str(target))
    assert cli.main(["demo", "--copy-scene", str(target)]) == 2  # never over a folder of files
    assert "is not an empty folder" in capsys.readouterr().err


# ------------------------------------------------------------------------------------------------ 6
@pytest.mark.parametrize("spacings", [(1.7, 2.5, 3.0, 4.4, 6.1)])
def test_released_volume_is_the_polygons_whatever_the_node_spacing(tmp_path, spacings):
    """A polygon of plan area A and bed-normal thickness h on a plane of slope θ releases A h / cos θ (the
    synthetic plane: 40 m × 30 m, 2 m, 25°), to round-off at every node spacing."""
    import math

    from hazard.pipeline.prepare import prepare
    from hazard import Scene

    scene = Scene.from_toml(_scene(tmp_path, hs.SCENE_TOML))
    exact = 40.0 * 30.0 * hs.THICKNESS / math.cos(math.radians(hs.SLOPE_DEG))
    for s in spacings:
        release = prepare(scene.replace(node_spacing=s)).release
        assert release.nodes.volume.sum() == pytest.approx(exact, rel=1e-12), s
        assert release.expected_volume_m3 == pytest.approx(exact, rel=1e-12), s


def test_kot_releases_the_same_volume_at_4_and_10_m():
    from hazard.scene.demo import scene_path
    from hazard.pipeline.prepare import prepare
    from hazard import Scene

    scene = Scene.from_toml(scene_path())
    v4, v10 = (float(prepare(scene.replace(node_spacing=s)).release.nodes.volume.sum()) for s in (4.0, 10.0))
    assert v4 == pytest.approx(v10, rel=1e-12) and 21_500 < v4 < 21_700


def test_log_lines_go_to_the_stdout_of_the_moment(monkeypatch):
    """``cli.main`` run twice in one process with stdout redirected in between (a notebook, a test): the GIS
    layer's log lines follow, no '--- Logging error ---' on a closed stream."""
    import io
    import logging
    import sys

    from hazard import cli

    handler = cli._CurrentStdout()
    first, second = io.StringIO(), io.StringIO()
    record = logging.LogRecord("hazard", logging.INFO, __file__, 1, "reprojecting", None, None)
    monkeypatch.setattr(sys, "stdout", first)
    handler.emit(record)
    first.close()
    monkeypatch.setattr(sys, "stdout", second)
    handler.emit(record)
    assert "reprojecting" in second.getvalue()
