"""``[screens]`` drainage keys (docs/model.md §6): per-polygon or scene-wide conductivity, filter thickness and open
fraction reach the core and change the result; bad values are exit-2 errors naming the file, the field and the fix;
a scene without a thickness runs as it always did; ``--screen-conductivity`` reaches the core."""

from __future__ import annotations

import hazard_scenes as hs
import numpy as np
import pytest

import debrisflow
from hazard import HazardInputError, Scene, run_scene
from hazard.pipeline.prepare import prepare
from hazard.studies.candidates import generated_drainage
from hazard.studies.scenarios import THICKNESS_COLUMN, screens_change


@pytest.fixture
def scene(tmp_path) -> Scene:
    """The saturated plane with its screen ``s1`` (attribute ``k`` = 1e-3 m/s; the column's k is 1e-6 m/s)."""
    return Scene.from_toml(hs.write_scene(tmp_path, hs.saturated_scene(screens=True)))


def _screens(scene, **columns):
    return scene.replace(screens=hs.screen_gdf().assign(**columns))


def _error(scene) -> HazardInputError:
    with pytest.raises(HazardInputError) as e:
        prepare(scene)
    assert isinstance(e.value, debrisflow.InputError) and e.value.field and e.value.fix
    return e.value


def test_without_a_thickness_the_screens_stay_ideal_and_with_one_they_carry_their_drainage(scene):
    assert prepare(scene).screen_drainage == []  # permeability_attribute alone: recorded, ideal (as before)
    p = prepare(_screens(scene, f=[0.4], d=[0.02]).replace(screens_filter_thickness_attribute="d",
                                                           screens_open_fraction_attribute="f"))
    (d,) = p.screen_drainage
    assert (d.conductivity, d.thickness, d.open_fraction) == (1e-3, 0.02, 0.4)
    assert d.conductance == pytest.approx(0.4 * 1e-3 / 0.02)
    wide = prepare(scene.replace(screens_conductivity=2e-4, screens_filter_thickness=0.1,
                                 screens_open_fraction=0.5))
    assert wide.scene.screens.permeability_attribute is None  # one value replaces the attribute
    assert wide.screen_drainage[0].conductance == pytest.approx(0.5 * 2e-4 / 0.1)


@pytest.mark.parametrize("columns, keys, words", [
    (dict(f=[1.5]), dict(screens_open_fraction_attribute="f", screens_filter_thickness=0.02),
     ["<screens GeoDataFrame>", "feature 0 attribute 'f'", "screen open fraction is 1.5", "<= 1.0",
      "give screen open fraction"]),
    (dict(f=[0.0]), dict(screens_open_fraction_attribute="f", screens_filter_thickness=0.02),
     ["feature 0 attribute 'f'", "screen open fraction is 0.0", "> 0"]),
    (dict(k=[-1e-3]), dict(screens_filter_thickness=0.02),
     ["feature 0 attribute 'k'", "screen hydraulic conductivity is -0.001", ">= 0", "m/s"]),
    (dict(), dict(screens_filter_thickness_attribute="dd"),
     ["layers.gpkg", "attribute 'dd'", "missing from the layer",
      "add a numeric field 'dd' (screen filter thickness, m)"]),
    (dict(d=[0.0]), dict(screens_filter_thickness_attribute="d"),
     ["feature 0 attribute 'd'", "screen filter thickness is 0.0"]),
    (dict(), dict(screens_open_fraction_attribute="ff", screens_filter_thickness=0.02),
     ["layers.gpkg", "attribute 'ff'", "missing from the layer", "add a numeric field 'ff' (screen open fraction)"]),
    (dict(), dict(screens_permeability_attribute="kk", screens_filter_thickness=0.02),
     ["layers.gpkg", "attribute 'kk'", "missing from the layer",
      "add a numeric field 'kk' (screen hydraulic conductivity, m/s)"]),
    (dict(lc=[-0.5]), dict(screens_clogging_depth_attribute="lc", screens_filter_thickness=0.02),
     ["feature 0 attribute 'lc'", "screen clogging depth is -0.5", "> 0", "give screen clogging depth in m"]),
])
def test_bad_drainage_attributes_name_the_file_the_field_and_the_fix(scene, columns, keys, words):
    bad = (_screens(scene, **columns) if columns else scene).replace(**keys)
    msg = str(_error(bad))
    for w in words:
        assert w in msg, msg


@pytest.mark.parametrize("keys, words", [
    (dict(screens_open_fraction=1.5, screens_filter_thickness=0.02), ["[screens] open_fraction", "(0, 1]"]),
    (dict(screens_conductivity=-1.0, screens_filter_thickness=0.02), ["[screens] conductivity", ">= 0"]),
    (dict(screens_filter_thickness=0.0), ["[screens] filter_thickness", "> 0"]),
    (dict(screens_permeability_attribute=None, screens_conductivity=1e-3),
     ["[screens] conductivity", "needs the thickness", "filter_thickness"]),
    (dict(screens_permeability_attribute=None, screens_filter_thickness=0.02),
     ["[screens] filter_thickness", "without a conductivity"]),
    (dict(screens_open_fraction=0.5), ["[screens] open_fraction", "needs the screens' conductivity"]),
    (dict(screens_open_fraction=0.0, screens_filter_thickness=0.02), ["[screens] open_fraction", "(0, 1], got 0.0"]),
    (dict(screens_clogging_depth=-0.5, screens_filter_thickness=0.02),
     ["[screens] clogging_depth", "must be > 0, got -0.5"]),
    (dict(screens_clogging_depth=0.5), ["[screens] clogging_depth", "needs the screens' conductivity",
                                        "add conductivity (or permeability_attribute) and filter_thickness"]),
])
def test_bad_drainage_keys_are_caught_with_the_scene(scene, tmp_path, keys, words):
    import tomllib

    path = tmp_path / "bad.toml"
    text = (tmp_path / "scene.toml").read_text()
    extra = "".join(f"{k.removeprefix('screens_')} = {v!r}\n".replace("'", '"') for k, v in keys.items()
                    if v is not None)
    text = text.replace('permeability_attribute = "k"\n', ("" if "screens_permeability_attribute" in keys
                                                            else 'permeability_attribute = "k"\n') + extra)
    tomllib.loads(text)
    path.write_text(text)
    with pytest.raises(HazardInputError) as e:
        Scene.from_toml(path)
    msg = str(e.value)
    assert str(path) in msg
    for w in words:
        assert w in msg, msg


def _drained(result) -> float:
    return result.summary["screens"][0]["drained_volume_m3"]


def test_the_screen_conductivity_changes_the_volume_it_drains(scene):
    """At the plane's settings (column k = 1e-6 m/s, h ≈ 2-4 m): k_s / d_s = 1e-6 /s gives Bi ≈ 2-4, a screen as
    resistant as its column; 0 closes it. Measured 0.0138 m³ (ideal), 9.5e-4 (k_s/d_s = 1e-6 /s), 2.5e-4 (and
    f = 0.25), 0 (closed) over 12 s."""
    short = dict(run_end_time=12.0)
    ideal = run_scene(scene.replace(**short))
    finite = run_scene(scene.replace(screens_conductivity=1e-8, screens_filter_thickness=0.01, **short))
    tighter = run_scene(scene.replace(screens_conductivity=1e-8, screens_filter_thickness=0.01,
                                      screens_open_fraction=0.25, **short))
    closed = run_scene(scene.replace(screens_conductivity=0.0, screens_filter_thickness=0.01, **short))
    volumes = [_drained(r) for r in (ideal, finite, tighter, closed)]
    assert volumes[0] > volumes[1] > volumes[2] > volumes[3] == 0.0, volumes
    assert finite.summary["screens"][0]["conductance_per_s"] == pytest.approx(1e-6)
    assert "conductance_per_s" not in ideal.summary["screens"][0]
    # the closed screen is no screen: the same flow to the bit
    none = run_scene(scene.replace(screens=None, **short))
    np.testing.assert_array_equal(closed.maps["max_flow_height"].values, none.maps["max_flow_height"].values)


def test_screen_conductivity_of_generated_screens_reaches_the_core(scene):
    assert generated_drainage(scene) == {"k": 1e-3}  # the scene's own value, its own attribute (as before)
    with pytest.raises(HazardInputError, match="--screen-thickness"):
        generated_drainage(scene, 5e-4)
    for bad, option in (((-1.0, 0.1), "--screen-conductivity"), ((1e-3, 0.0), "--screen-thickness")):
        with pytest.raises(HazardInputError, match=option):
            generated_drainage(scene, *bad)
    columns = generated_drainage(scene, 5e-4, 0.05)
    assert columns == {"k": 5e-4, THICKNESS_COLUMN: 0.05}
    gdf = hs.screen_gdf().assign(**columns)
    p = prepare(scene.replace(screens=screens_change(scene, gdf)))
    (d,) = p.screen_drainage
    assert (d.conductivity, d.thickness, d.open_fraction) == (5e-4, 0.05, 1.0)
    # a scene that gives the thickness itself: the conductivity alone is enough
    own = scene.replace(screens_filter_thickness=0.2)
    assert generated_drainage(own, 5e-4) == {"k": 5e-4}
    gdf = hs.screen_gdf().assign(k=[5e-4])
    assert prepare(own.replace(screens=screens_change(own, gdf))).screen_drainage[0].thickness == 0.2
