"""Screen clogging in the scenes and the studies (docs/model.md §6.1, §9.3): the ``[screens]`` clogging keys reach the
core and a run books what they did; a scene-wide drainage key and ``--screen-conductivity`` reach an ensemble's
generated screens and change the result they name; a clogging range as members, and the ranking's spread over them."""

from __future__ import annotations

import math

import hazard_scenes as hs
import numpy as np
import pytest

from hazard import HazardInputError, Scene, run_scene
from hazard.pipeline.prepare import prepare
from hazard.studies import ensemble
from hazard.studies.candidates import candidates_for
from hazard.studies.scenarios import CLOGGING_COLUMN, OPEN_FRACTION_COLUMN, make_base, run_scenario, screens_change

#: Bi ≈ 2-4 over the plane's screen at f = 1 (column k = 1e-6 m/s; tests/hazard/test_hazard_screen_drainage.py)
FINITE = dict(screens_conductivity=1e-8, screens_filter_thickness=0.01)
SHORT = dict(run_end_time=12.0)


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Scene:
    folder = tmp_path_factory.mktemp("plane")
    return Scene.from_toml(hs.write_scene(folder, hs.saturated_scene(screens=True)))


def test_the_clogging_keys_reach_the_core_and_bad_ones_are_refused(scene):
    (d,) = prepare(scene.replace(**FINITE, screens_clogging_depth=0.5)).screen_drainage
    assert (d.clogging_depth, d.open_fraction, d.conductance) == (0.5, 1.0, pytest.approx(1e-6))
    gdf = hs.screen_gdf().assign(lc=[0.25])
    (d,) = prepare(scene.replace(screens=gdf, **FINITE, screens_clogging_depth_attribute="lc")).screen_drainage
    assert d.clogging_depth == 0.25
    for keys, words in ((dict(screens_clogging_depth=0.5), ["[screens] clogging_depth", "conductivity"]),
                        (dict(FINITE, screens_clogging_depth=0.0), ["[screens] clogging_depth", "> 0"]),
                        (dict(FINITE, screens_clogging_depth_attribute="nope"), ["'nope'", "missing from the layer"])):
        with pytest.raises(HazardInputError) as e:
            prepare(scene.replace(**keys))
        for w in words:
            assert w in str(e.value), str(e.value)


def _screen(result) -> dict:
    return result.summary["screens"][0]


def test_a_clogging_screen_drains_less_and_reports_the_open_fraction_the_law_left(scene):
    clean = run_scene(scene.replace(**FINITE, **SHORT))
    s = _screen(clean)
    x, y = clean.maps["x"].values, clean.maps["y"].values
    cell = abs(float(x[1] - x[0]) * float(y[1] - y[0]))
    area = s["cells"] * cell  # the core's A: the screen's cells on the grid
    depth = s["drained_volume_m3"] / area  # L_c: the clean screen's whole drained depth clogs it by e
    clogged = run_scene(scene.replace(**FINITE, **SHORT, screens_clogging_depth=depth))
    c = _screen(clogged)
    assert 0.0 < c["drained_volume_m3"] < s["drained_volume_m3"]
    assert c["open_fraction_final"] == pytest.approx(math.exp(-c["drained_volume_m3"] / (area * depth)), rel=1e-9)
    assert math.exp(-1.0) < c["open_fraction_final"] < 1.0
    assert c["clogging_depth_m"] == depth and "open_fraction_final" not in s
    # a clogging depth no run can reach: the clean run to the bit
    never = run_scene(scene.replace(**FINITE, **SHORT, screens_clogging_depth=1e300))
    np.testing.assert_array_equal(never.maps["max_flow_height"].values, clean.maps["max_flow_height"].values)
    assert _screen(never)["drained_volume_m3"] == s["drained_volume_m3"]


def _scenario(scene, cands, parameters=None) -> dict:
    """One placement as the ensemble runs it: on the base without screens, the candidates' screens change."""
    base = make_base(scene)
    task = {"key": "s#m000", "combination": "s", "member": 0, "parameters": parameters or {}, "screens": cands,
            "screens_change": screens_change(scene, cands), "scenario_hash": "", "checkpoint": "lower"}
    rec = run_scenario(base, task)
    assert rec["status"] == "ok", rec.get("traceback")
    return rec


def test_screen_conductivity_reaches_generated_screens_and_changes_what_they_drain(scene):
    """``--screen-conductivity`` with the scene's own filter thickness: the base scene of an ensemble has no
    ``[screens]``, and the scene-wide thickness used to be left behind (the candidates drained ideally, the
    conductivity changed only the hash). Each scenario equals the direct run of its scene."""
    own = scene.replace(screens_filter_thickness=0.01, **SHORT)
    drained = {}
    for k in (1e-8, 1e-7):
        cands = candidates_for(own, stations="150", length=20.0, width=100.0, conductivity=k)
        rec = _scenario(own, cands)
        (sc,) = rec["summary"]["screens"]
        assert sc["hydraulic_conductivity_m_s"] == k and sc["filter_thickness_m"] == 0.01
        direct = run_scene(own.replace(screens=cands, screens_permeability_attribute="k"))
        assert sc["drained_volume_m3"] == _screen(direct)["drained_volume_m3"]
        drained[k] = sc["drained_volume_m3"]
    ideal = _scenario(own.replace(screens_filter_thickness=None, screens_permeability_attribute=None),
                      candidates_for(own, stations="150", length=20.0, width=100.0))
    assert 0.0 < drained[1e-8] < drained[1e-7] < ideal["summary"]["screens"][0]["drained_volume_m3"], drained


def test_generated_screens_carry_open_fraction_and_clogging_depth(scene):
    own = scene.replace(screens_filter_thickness=0.01)
    cands = candidates_for(own, stations="150", conductivity=1e-8, open_fraction=0.5, clogging_depth=0.2)
    assert cands[OPEN_FRACTION_COLUMN].tolist() == [0.5] and cands[CLOGGING_COLUMN].tolist() == [0.2]
    (d,) = prepare(make_base(own).scene.replace(screens=screens_change(own, cands))).screen_drainage
    assert (d.open_fraction, d.clogging_depth, d.conductance) == (0.5, 0.2, pytest.approx(0.5e-6))
    for kwargs, option in ((dict(open_fraction=0.0), "--screen-open-fraction"),
                           (dict(open_fraction=1.5), "--screen-open-fraction"),
                           (dict(clogging_depth=-1.0), "--screen-clogging-depth")):
        with pytest.raises(HazardInputError, match=option):
            candidates_for(own, stations="150", conductivity=1e-8, **kwargs)


def test_rank_reports_the_spread_over_members_and_the_worst_paired_margin():
    # a placement that only helps in member 0 (clean) against one that helps a little in every member
    values = {"none": (1000.0, 1000.0, 1000.0), "clean_only": (100.0, 900.0, 1100.0), "steady": (700.0, 720.0, 740.0)}
    recs = [{"key": f"{c}#m{m:03d}", "combination": c, "member": m, "parameters": {}, "status": "ok",
             "volume_passed": v} for c, vs in values.items() for m, v in enumerate(vs)]
    r = ensemble.rank(ensemble.scenario_dataset(recs), "volume_passed")
    sel = r.sel(placement="clean_only")
    assert sel["volume_passed"].item() == pytest.approx(700.0)  # the mean ranks it first
    assert ensemble.best(r, 1) == "clean_only"
    assert (sel["objective_min"].item(), sel["objective_max"].item()) == (100.0, 1100.0)
    assert sel["objective_std"].item() == pytest.approx(np.std([100.0, 900.0, 1100.0]))
    assert sel["margin_worst"].item() == -100.0  # member 2: worse than no screen
    assert r.sel(placement="steady")["margin_worst"].item() == 260.0
    table = ensemble.format_table(r)
    assert "members min - max" in table and "100 - 1,100" in table and "worst margin" in table
    row = next(line for line in table.splitlines() if "clean_only" in line)
    assert "-100" in row.split() and "-100" not in next(line for line in table.splitlines() if "steady" in line)


@pytest.fixture(scope="module")
def client():
    import distributed

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0") as c, \
            distributed.Client(c, set_as_default=False) as cl:
        yield cl


def test_an_ensemble_over_a_clogging_range_ranks_with_the_members_spread(scene, client, tmp_path):
    """Members sample the open fraction of the scene's screen (a clogging range, common to every placement); the
    baseline has no screens and ignores it. Measured (25 s, f from 0.001-0.2 uniform, seed 0): f = 0.189, 0.136,
    0.168 give a peak speed at the checkpoint of 1.1527, 1.1581, 1.1548 m/s against 1.1722 without the screen."""
    own = scene.replace(**FINITE)
    res = ensemble.run_ensemble(own, candidates_for(own), out_dir=tmp_path, client=client, progress=False,
                                members=3, parameters={"open_fraction": ("uniform", 0.001, 0.2)},
                                objective="checkpoint_peak_speed", checkpoint="lower")
    assert res.failed == 0
    ds = res.scenarios
    screen = ds["screens"].values != "none"
    member = ds["member"].values
    f = ds["param_open_fraction"].values[screen][np.argsort(member[screen])]
    speed = ds["checkpoint_peak_speed"].values
    base = speed[~screen][np.argsort(member[~screen])]
    with_screen = speed[screen][np.argsort(member[screen])]
    assert np.all(base == base[0])  # the baseline ignores the open fraction
    assert np.unique(with_screen).size == 3 and np.all(with_screen < base)
    order = np.argsort(f)
    assert np.all(np.diff(with_screen[order]) < 0.0), (f, with_screen)  # the more open, the slower it passes
    sel = res.ranking.sel(placement="s1")
    assert (sel["objective_min"].item(), sel["objective_max"].item()) == (with_screen.min(), with_screen.max())
    assert sel["objective_std"].item() == pytest.approx(np.std(with_screen), rel=1e-12)
    assert sel["margin_worst"].item() == pytest.approx(np.min(base - with_screen), rel=1e-12)
    assert 0.01 < sel["margin_worst"].item() < sel["margin"].item()
