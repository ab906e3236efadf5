"""The floor on the smoothing length (``Numerics.min_smoothing_ratio``, docs/model.md §8.4): where a flow
compresses, ℓ follows the shrinking node spacing down to ``f ℓ0`` (``ℓ0`` the release's median ℓ) and no further."""

import numpy as np
import pytest

import debrisflow as df
from debrisflow.simulation import prepare_rows
from debrisflow.sph import ELL


def _converging_disc():
    """A 0.5 m thick disc, 12 m in radius on a flat bed, every node heading for the centre at 1 m/s per metre of
    radius: after 1 s the pile has thickened about sixfold and ℓ has fallen to about 0.4 ℓ0 (measured at the
    default floor of 0.25)."""
    terrain = df.Terrain.inclined_plane(slope_deg=0.0, length=60.0, width=60.0, spacing=1.0)
    disc = df.NodeSet.from_thickness(terrain, lambda x, y: np.where(np.hypot(x - 30.0, y - 30.0) <= 12.0, 0.5, 0.0),
                                     spacing=1.5)
    return terrain, df.NodeSet(x=disc.x, y=disc.y, volume=disc.volume, height=disc.height,
                               vx=-(disc.x - 30.0), vy=-(disc.y - 30.0))


def _end_ell(numerics):
    """The smoothing lengths after 1 s, and the release's median ℓ0 (m)."""
    terrain, nodes = _converging_disc()
    _, ell_min, _ = prepare_rows(terrain, nodes, numerics)
    material = df.Material(density=2000.0, rheology=df.Rheology(law="coulomb", friction_angle=30.0))
    res = df.simulate(terrain, nodes, material, end_time=1.0, numerics=numerics,
                      stopping=df.Stopping(at_rest=False))
    return res.final[:, ELL], ell_min / numerics.min_smoothing_ratio


def test_compressing_flow_keeps_ell_at_or_above_the_floor():
    # merging off: it would take the compressed nodes in pairs before the floor holds them
    # (tests/debrisflow/test_refine.py)
    ell, ell0 = _end_ell(df.Numerics(min_smoothing_ratio=0.5, merge_ratio=0.0))
    assert ell.min() >= 0.5 * ell0 * (1.0 - 1e-12)
    assert np.sum(ell <= 0.5 * ell0 * (1.0 + 1e-12)) > ell.size // 2  # the floor is what holds them
    # at the default floor the same flow compresses ℓ below 0.5 ℓ0, so the floor above did the work
    ell_default, ell0_default = _end_ell(df.Numerics(merge_ratio=0.0))
    assert ell0_default == pytest.approx(ell0, rel=1e-12)
    assert 0.25 * ell0 <= ell_default.min() < 0.45 * ell0


def test_default_floor_is_a_quarter_of_the_release_median():
    terrain, nodes = _converging_disc()
    rows, ell_min, _ = prepare_rows(terrain, nodes, df.Numerics())
    assert df.Numerics().min_smoothing_ratio == 0.25
    assert ell_min == np.median(rows[:, ELL]) / 4.0


@pytest.mark.parametrize("bad", [0.0, -0.1, 1.5, float("nan")])
def test_bad_floor_names_the_field(bad):
    with pytest.raises(df.InputError, match="min_smoothing_ratio"):
        df.Numerics(min_smoothing_ratio=bad)


def test_floor_above_one_says_the_range_and_the_fix():
    with pytest.raises(df.InputError) as e:
        df.Numerics(min_smoothing_ratio=1.5)
    assert str(e.value) == ("min_smoothing_ratio must lie in (0, 1] (a fraction of the release's median smoothing "
                            "length), got 1.5; give e.g. 0.25 (the default)")


def test_scene_key_reaches_the_solver_and_enters_the_hash_only_when_set(tmp_path, monkeypatch):
    import hazard_scenes as hs
    from hazard import Scene
    from hazard.pipeline.prepare import prepare
    from hazard.pipeline.run import run_prepared

    scene = Scene.from_toml(hs.write_scene(tmp_path))
    assert scene.run.min_smoothing_ratio == 0.25
    # at its default the key stays out of the hash, so stored results and README's demo hash keep theirs
    assert scene.replace(run_min_smoothing_ratio=0.25).hash() == scene.hash()
    assert scene.replace(run_min_smoothing_ratio=0.7).hash() != scene.hash()
    seen = {}

    class Stop(Exception):
        pass

    def fake_simulate(*args, numerics, **kwargs):
        seen["floor"] = numerics.min_smoothing_ratio
        raise Stop

    monkeypatch.setattr(df, "simulate", fake_simulate)
    with pytest.raises(Stop):
        run_prepared(prepare(scene.replace(run_min_smoothing_ratio=0.7)), progress=False)
    assert seen["floor"] == 0.7


def test_scene_key_out_of_range_names_file_field_and_fix(tmp_path):
    import hazard_scenes as hs
    from hazard import HazardInputError, Scene

    path = hs.write_scene(tmp_path)
    path.write_text(path.read_text().replace("[run]\n", "[run]\nmin_smoothing_ratio = 1.5\n", 1))
    with pytest.raises(HazardInputError) as e:
        Scene.from_toml(path)
    assert str(e.value) == (f"{path}: [run] min_smoothing_ratio: min_smoothing_ratio must lie in (0, 1] (a fraction "
                            "of the release's median smoothing length), got 1.5; give a fraction in (0, 1], e.g. "
                            "0.25 (the default)")
