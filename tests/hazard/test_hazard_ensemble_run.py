"""The ensemble on real hazard scenes (the synthetic plane of ``hazard_scenes`` with pore pressure): a scenario
equals a direct ``run_scene`` of the same scene bit for bit, and the command line works end to end."""

import argparse
import json

import numpy as np
import pytest

import hazard
import hazard_scenes as hs
from hazard.studies import ensemble, placements


@pytest.fixture(scope="module")
def client():
    import distributed

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0") as c, \
            distributed.Client(c, set_as_default=False) as cl:
        yield cl


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plane")
    return hs.write_scene(folder, hs.saturated_scene())


@pytest.fixture(scope="module")
def scene(scene_file):
    return hazard.Scene.from_toml(scene_file)


def _assert_same_maps(stored, direct):
    # the store keeps the maps as float32: bit for bit with the direct run's maps rounded the same way
    for name, var in direct.data_vars.items():
        assert stored[name].dtype == np.float32, name
        assert np.array_equal(stored[name].values, var.values.astype(np.float32), equal_nan=True), name


def test_one_scenario_ensemble_equals_run_scene_bit_for_bit(scene, client, tmp_path):
    res = ensemble.run_ensemble(scene, None, out_dir=tmp_path, client=client, progress=False, checkpoint="lower")
    assert res.failed == 0 and res.scenarios.sizes["scenario"] == 1
    direct = hazard.run_scene(scene)
    _assert_same_maps(res.load_maps("none#m000"), direct.maps)
    lower = next(c for c in direct.summary["checkpoints"] if c["name"] == "lower")
    assert res.scenarios["volume_passed"].item() == lower["volume_passed_m3"]
    assert res.scenarios["scene_hash"].item() == scene.replace(screens=None).hash()


def test_a_screen_scenario_equals_run_scene_of_that_scene(scene, client, tmp_path):
    # The ensemble re-derives only the screens from the prepared base; a full prepare must give the same run.
    line, crs = ensemble.path_line_of(scene)
    cands = placements.along_path(line, [150.0], length=20.0, width=100.0, crs=crs)
    res = ensemble.run_ensemble(scene, cands, out_dir=tmp_path, client=client, progress=False, baseline=False,
                                parameters={"friction_angle": ("uniform", 17.0, 19.0)}, members=1)
    assert res.failed == 0
    phi = float(res.scenarios["param_friction_angle"].item())
    direct = hazard.run_scene(scene.replace(screens=cands, friction_angle=phi))
    stored = res.load_maps("s150#m000")
    _assert_same_maps(stored, direct.maps)
    assert stored.attrs["scene_hash"] == direct.maps.attrs["scene_hash"] == res.scenarios["scene_hash"].item()
    index = json.loads((tmp_path / "index.json").read_text())
    assert index["scenarios"]["s150#m000"]["summary"]["scene_hash"] == direct.summary["scene_hash"]
    assert direct.summary["screens"][0]["name"] == "s150"


def test_cli_ranks_generated_stations_and_reports_bad_input(scene_file, tmp_path, capsys):
    parser = argparse.ArgumentParser(prog="debrisflow")
    ensemble.add_parser(parser.add_subparsers(dest="command"))
    out = tmp_path / "ens"
    args_list = ["ensemble", str(scene_file), "--stations", "150,190", "--screen-width", "100",
                 "--checkpoint", "lower", "--threads", "--workers", "2", "--out", str(out)]
    args = parser.parse_args(args_list)
    assert ensemble.main(args) == 0
    text = capsys.readouterr().out
    assert "best single screen" in text and "s150" in text and "3 scenarios" in text
    assert (out / "ranking.txt").exists() and (out / "index.json").exists()
    # Run again: everything is in the store already.
    assert ensemble.main(args) == 0
    assert "3 already done" in capsys.readouterr().out
    picked = parser.parse_args([*args_list, "--placements", "none,s190"])
    assert ensemble.main(picked) == 0
    assert "2 scenarios (0 run, 2 already done)" in capsys.readouterr().out
    bad = parser.parse_args(["ensemble", str(scene_file), "--stations", "9999", "--out", str(tmp_path / "b")])
    assert ensemble.main(bad) == 2
    assert "outside the path line" in capsys.readouterr().err
