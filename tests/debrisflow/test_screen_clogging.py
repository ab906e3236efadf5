"""The clogging law of a screen (docs/model.md §6.1): ``f = f0 exp(-V / (A L_c))`` against its closed form, its
limit ``L_c → ∞`` bit-identical to a screen that does not clog, and the law through a whole run."""

import math

import numpy as np
import pytest

from debrisflow import InputError, ScreenDrainage
from debrisflow import verification as v
from debrisflow import verification_screens as vs
from debrisflow.columns import screen_areas


def test_a_clogging_column_follows_the_closed_form_to_first_order_in_the_step():
    # D_ref = 0.01762 m drained by 5000 s, f = 0.8 exp(-D/L_c) = 0.1376; measured |ΔD|/D 0.0082, 0.0041, 0.0020
    errors = [vs.clogging_errors(dt) for dt in (100.0, 50.0, 25.0)]
    assert vs.clogging_reference(5000.0, **vs.CLOG) == pytest.approx(0.0176195, rel=1e-5)
    for (d_coarse, f_coarse), (d_fine, f_fine) in zip(errors[:-1], errors[1:], strict=True):
        assert d_fine == pytest.approx(0.5 * d_coarse, rel=0.03) and f_fine == pytest.approx(0.5 * f_coarse, rel=0.03)
    assert errors[-1][0] < 2.5e-3 and errors[-1][1] < 4e-3
    # the series resistance's own check: t(D) of the reference at the D it returns
    c = vs.CLOG
    d = vs.clogging_reference(1234.0, **c)
    t = c["depth"] * (math.exp(d / c["depth"]) - 1) / (c["conductance"] * c["height"]) + d / c["k"]
    assert t == pytest.approx(1234.0, rel=1e-12)


def test_clogging_depth_checks_its_value():
    assert ScreenDrainage(conductivity=1e-3, thickness=0.1, clogging_depth=math.inf).clogging_depth is None
    assert ScreenDrainage(conductivity=1e-3, thickness=0.1, clogging_depth=0.5).clogs
    for value in (0.0, -1.0, math.nan, "1", True):
        with pytest.raises(InputError, match="clogging_depth"):
            ScreenDrainage(conductivity=1e-3, thickness=0.1, clogging_depth=value)
    with pytest.raises(InputError, match="ideal screen"):
        ScreenDrainage(clogging_depth=0.5)
    # an unset clogging depth leaves the record (and the hashes) as they were
    assert ScreenDrainage(conductivity=1e-3, thickness=0.1).to_dict() == {"open_fraction": 1.0, "conductivity": 1e-3,
                                                                          "thickness": 0.1}


def test_screen_areas_on_the_plan_and_along_a_flume():
    grid = np.zeros((3, 6), dtype=np.int64)
    grid[:, 1:4] = 1
    grid[0, 5] = 2
    np.testing.assert_allclose(screen_areas(grid, 3, 0.5, 2.0, 2), [8.0, 9.0, 1.0])
    np.testing.assert_allclose(screen_areas(grid, 3, 0.5, 2.0, 1), [1.5, 1.5, 0.5])


def _run(drainage):
    return v.seed_chapter4_run(dx=1.0, end_time=4.0, points=21, screen_length=5.0, screen_drainage=drainage)[0]


CLEAN = dict(open_fraction=0.8, conductivity=0.01, thickness=0.01)


def test_a_screen_that_never_clogs_is_bit_identical_and_a_clogging_one_keeps_its_books():
    clean = _run(ScreenDrainage(**CLEAN))
    for huge in (math.inf, 1e300):  # exp(-V / 1e300) is 1 to the bit
        same = _run(ScreenDrainage(**CLEAN, clogging_depth=huge))
        np.testing.assert_array_equal(same.final, clean.final)
        assert same.volume["drained"] == clean.volume["drained"]
    assert "open_fraction_by_screen" not in clean.volume
    depth = 0.05  # m: the 5 m screen (per metre of flume width) clogs by e over 0.25 m³/m
    clogged = _run(ScreenDrainage(**CLEAN, clogging_depth=depth))
    drained = clogged.volume["drained_by_screen"][1]
    f_end = clogged.volume["open_fraction_by_screen"][1]
    # the law applied to the run's own books: A = 5 m along the flume (five 1 m cells)
    assert f_end == pytest.approx(0.8 * math.exp(-drained / (5.0 * depth)), rel=1e-12)
    assert 0.0 < drained < clean.volume["drained_by_screen"][1]
    assert f_end < 0.8 * math.exp(-1.0), (drained, f_end)  # it drained over a clogging volume at least
