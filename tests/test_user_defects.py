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
