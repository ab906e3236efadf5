"""Screen drainage in a study's members, refused before anything runs (hazard.studies.drainage_members): an open
fraction or a clogging depth sampled (or given with --screen-open-fraction / --screen-clogging-depth) for screens
that drain ideally, a distribution that can draw outside the key's range, a candidate's bad attribute value, and
an attribute the scene names that the candidates lack: exit 2 naming the file, the field and the fix, and no
output folder is made."""

from __future__ import annotations

import hazard_scenes as hs
import pytest

from hazard import HazardInputError, Scene, cli
from hazard.studies.candidates import candidates_for
from hazard.studies.drainage_members import check_drainage_members, support

FINITE = dict(screens_conductivity=1e-8, screens_filter_thickness=0.01)


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    """The saturated plane; its screen ``s1`` is ideal (``permeability_attribute = "k"`` and no thickness)."""
    return hs.write_scene(tmp_path_factory.mktemp("plane"), hs.saturated_scene(screens=True))


@pytest.fixture(scope="module")
def scene(scene_file) -> Scene:
    return Scene.from_toml(scene_file)


def _exit_2(argv, capsys, out) -> str:
    assert cli.main(argv + ["--out", str(out), "--threads", "--workers", "1", "--quiet"]) == 2
    assert not out.exists()  # refused before the store (and any run)
    return capsys.readouterr().err


@pytest.mark.parametrize("command", [["ensemble"], ["optimise", "--stations", "120:170", "--budget", "30"]])
@pytest.mark.parametrize("param, what", [("open_fraction=uniform:0.2:1", "open fraction"),
                                         ("clogging_depth=lognormal:0.1:0.5", "clogging depth")])
def test_sampling_drainage_on_ideal_screens_exits_2_before_anything_runs(scene_file, tmp_path, capsys, command,
                                                                          param, what):
    err = _exit_2([command[0], str(scene_file), *command[1:], "--members", "2", "--param", param], capsys,
                  tmp_path / "o")
    name = param.split("=")[0]
    assert f"error: {scene_file}: [screens]: the members sample {name} (--param), the screens' {what}" in err, err
    assert "the screens drain ideally" in err and "every screen scenario would fail" in err
    assert "give [screens] conductivity (or permeability_attribute) and filter_thickness (or --screen-conductivity " \
           "and --screen-thickness), or drop the member" in err


@pytest.mark.parametrize("command", [["ensemble", "--stations", "150"],
                                     ["optimise", "--stations", "120:170", "--budget", "30"]])
@pytest.mark.parametrize("option", [["--screen-open-fraction", "0.5"], ["--screen-clogging-depth", "0.2"]])
def test_drainage_options_on_ideal_generated_screens_exit_2(scene_file, tmp_path, capsys, command, option):
    err = _exit_2([command[0], str(scene_file), *command[1:], *option], capsys, tmp_path / "o")
    assert f"error: {option[0]}: {option[0][2:].replace('-', ' ')}: acts on screens of a finite conductance, and " \
           "the generated screens are ideal" in err, err
    assert "give --screen-conductivity <m/s> and --screen-thickness <m>" in err and "or drop the option" in err


def test_the_same_members_on_screens_of_finite_conductance_pass(scene):
    own = scene.replace(**FINITE)
    check_drainage_members(own, candidates_for(own), {"open_fraction": ("uniform", 0.1, 1.0),
                                                      "clogging_depth": ("lognormal", 0.1, 0.5)}, members=4)
    check_drainage_members(own, candidates_for(own, stations="150", open_fraction=0.5, clogging_depth=0.2), None)


@pytest.mark.parametrize("name, dist, words", [
    ("open_fraction", ("uniform", 0.0, 1.0), ["--param: open_fraction: uniform:0:1 can draw 0,",
                                             "a screen's open fraction must be in (0, 1]",
                                             "e.g. open_fraction=uniform:0.1:1", "normal:MEAN:SD:LO:HI"]),
    ("open_fraction", ("uniform", 0.5, 1.5), ["uniform:0.5:1.5 can draw 1.5,"]),
    ("screens_open_fraction", ("normal", 0.5, 0.2), ["normal:0.5:0.2 can draw values without bound below"]),
    ("open_fraction", ("lognormal", 0.5, 0.3), ["lognormal:0.5:0.3 can draw values without bound above"]),
    ("clogging_depth", ("triangular", -0.1, 0.1, 0.5), ["triangular:-0.1:0.1:0.5 can draw -0.1 m,",
                                                        "a screen's clogging depth must be > 0"]),
    ("conductivity", ("normal", 1e-8, 1e-8), ["normal:1e-08:1e-08 can draw values without bound below",
                                               "hydraulic conductivity must be >= 0"]),
])
def test_a_distribution_that_can_draw_outside_the_range_is_refused(scene, name, dist, words):
    own = scene.replace(**FINITE)
    with pytest.raises(HazardInputError) as e:
        check_drainage_members(own, candidates_for(own), {name: dist}, members=2, source="--param")
    for w in words:
        assert w in str(e.value), str(e.value)


def test_support_of_each_distribution():
    assert support(("uniform", 0.1, 0.9)) == (0.1, 0.9)
    assert support(("triangular", 0.1, 0.2, 0.9)) == (0.1, 0.9)
    assert support(("normal", 0.5, 0.1, 0.2, 0.8)) == (0.2, 0.8)
    assert support(("normal", 0.5, 0.0)) == (0.5, 0.5)
    assert support(("normal", 0.5, 0.1)) == (float("-inf"), float("inf"))
    lo, hi = support(("lognormal", 0.1, 0.5))
    assert 0.0 < lo < 1e-300 and hi == float("inf")


def test_a_candidate_layer_with_a_bad_value_or_without_the_scenes_attribute_is_refused(scene):
    own = scene.replace(**FINITE)
    cands = hs.screen_gdf().assign(f=[1.5])
    cands.attrs["source"] = "cands.gpkg"
    with pytest.raises(HazardInputError) as e:
        check_drainage_members(own.replace(screens_open_fraction_attribute="f"), cands,
                               {"clogging_depth": ("uniform", 0.1, 0.2)}, members=2)
    msg = str(e.value)
    assert msg.startswith("cands.gpkg: feature 0 attribute 'f': with the cands.gpkg in place, member 0 "
                          "(clogging_depth = 0."), msg
    assert "screen open fraction is 1.5, must be finite and > 0 and <= 1.0" in msg
    # the scene reads each screen's conductivity from 'k', with a scene-wide thickness; candidates without a 'k'
    # would drain ideally beside that thickness, which the scene refuses: the missing column is named
    thick = scene.replace(screens_filter_thickness=0.01)
    bare = hs.screen_gdf().drop(columns="k")
    bare.attrs["source"] = "bare.gpkg"
    with pytest.raises(HazardInputError) as e:
        check_drainage_members(thick, bare, None)
    msg = str(e.value)
    assert msg.startswith("bare.gpkg: attribute 'k': the scene's [screens] permeability_attribute names it and the "
                          "bare.gpkg lack it, so that [screens] filter_thickness:"), msg
    assert "add a numeric field 'k' to the candidates, or give its value with --screen-conductivity" in msg
