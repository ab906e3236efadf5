"""What a new user met (the front page's promises against the program): each defect reproduced, then held."""

from __future__ import annotations

import numpy as np
import pytest

import hazard_scenes as hs


# ------------------------------------------------------------------------------------------------ 1
def test_edge_cells_lie_next_to_the_nodata_as_the_maps_hold_it(tmp_path):
    """A nodata block in the DTM's northern rows: the cells next to it, in the maps' order (the DTM's rows as
    read), are the edge; the same block mirrored north-south (the core's terrain order) is not."""
    import rioxarray  # noqa: F401
    import xarray as xr

    from hazard.prepare import prepare
    from hazard.run import edge_cells
    from hazard.scene import Scene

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
    from hazard import ensemble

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
    from hazard import ensemble
    from hazard.errors import HazardInputError
    from hazard.scene import Scene

    scene = Scene.from_toml(_scene(tmp_path, NO_CHECKPOINTS))
    with pytest.raises(HazardInputError, match=r"\[checkpoints\]"):
        ensemble.run_ensemble(scene, hs.screen_gdf(), out_dir=tmp_path / "e")
    for objective in ("runout", "pressure_area"):  # these need no checkpoint line
        ensemble.check_study_scene(scene, objective)


# ------------------------------------------------------------------------------------------------ 4
def test_a_scene_takes_a_geodataframe_in_place_of_its_layer_file(tmp_path):
    """``scene.replace(screens=res.best_screens)`` on a scene whose [screens] named a file and a layer: the
    GeoDataFrame replaces both (the layer name belonged to the file)."""
    from hazard.prepare import prepare
    from hazard.scene import Scene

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
    from hazard import cli, ensemble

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

    from hazard import backanalysis as ba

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
