"""The verification table (``debrisflow verify``) in the test suite: every case at its cheapest resolution (quick),
and every case at every resolution (``slow``, in the default run), each row against the tolerance its error model
gives at that resolution; a mutation test that a wrong result fails every kind of row at its coarsest and finest
resolution; and the rules themselves (a coarse row can fail, a 'falls' row that rises fails)."""

import dataclasses
import math

import pytest
from verification_runs import every_level, level

from debrisflow import references as ref
from debrisflow import verification as v

CASES = list(v.CASES)


@pytest.mark.parametrize("case", CASES)
def test_case_at_cheapest_resolution(case):
    rows, measures = level(case, 0)
    assert rows, "a case reports at least one metric"
    for row, m in zip(rows, measures, strict=True):
        assert math.isfinite(m.error), row.metric
        assert row.passed, f"{case} {row.resolution}: {row.metric} = {m.error:.4g}, {row.tolerance}"


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_case_at_every_resolution(case):
    """Every row of the case passes at its own resolution, and no tolerance is more than 5x the error measured
    there (or, at round-off, than 5x its stated floor)."""
    for rows, measures in every_level(case):
        for row, m in zip(rows, measures, strict=True):
            assert row.passed, f"{case} {row.resolution}: {row.metric} = {m.error:.4g}, {row.tolerance}"
            if m.model.exact or m.tol <= m.model.floor:
                continue  # exact, or at its floor (round-off): the floor is the tolerance
            assert m.tol <= 5.0 * max(m.error, m.model.floor), (
                f"{case} {row.resolution}: {row.metric}: tolerance {m.tol:.3g} is more than 5x the error "
                f"{m.error:.3g}; tighten TOLERANCES[{case!r}][{m.key!r}]")


def _wrong(m: v.Measure) -> list[float]:
    """Wrong results for a row of ``m``'s kind: the issue's gross one (1e6, and NaN) and a small one: a relative
    row a few per cent off (or, where its own error is larger, half as much again); a bound row 5x over what was
    measured (or its floor); an exact or round-off row a real error above its floor."""
    kind = m.model.kind
    if kind == "relative":
        small = max(m.error + 0.05, 1.5 * m.error)
    elif kind == "bound":
        small = 5.01 * max(m.error, m.model.floor)
    else:
        small = max(10.0 * m.model.floor, 1e-9) + m.error
    return [1e6, math.nan, small]


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_every_row_fails_on_an_injected_error_at_its_coarsest_and_finest_resolution(case):
    runs = every_level(case)
    for lv in (0, len(runs) - 1):
        _, measures = runs[lv]
        for m in measures:
            for bad in _wrong(m):
                mutated = dataclasses.replace(m, error=bad)
                assert v.judge(case, lv, [mutated]) == [False], (case, lv, m.metric, m.error, bad, m.tol)


# ---------------------------------------------------------------- injected through the case (quick)
@pytest.mark.parametrize("lv", [0, 2])
def test_a_resistance_speed_three_per_cent_off_fails(monkeypatch, lv):
    exact = ref.resistance_decay_speed
    monkeypatch.setattr(v.ref, "resistance_decay_speed", lambda *a, **k: 1.03 * exact(*a, **k))
    rows, _ = v.run_case("resistance_decay", lv)
    assert rows and not any(r.passed for r in rows)


@pytest.mark.parametrize("lv", [0, 2])
def test_a_terzaghi_column_one_per_cent_off_fails(monkeypatch, lv):
    exact = ref.terzaghi_basal_ratio
    monkeypatch.setattr(v.ref, "terzaghi_basal_ratio", lambda *a, **k: exact(*a, **k) + 0.01)
    rows, _ = v.run_case("consolidation", lv)
    failed = {r.metric.split(":")[0] for r in rows if not r.passed}
    assert failed == {"static column, dt = explicit limit", "dt = 100x explicit", "dt = 1000x explicit"}


def test_a_bingham_layer_two_per_cent_off_its_steady_speed_fails(monkeypatch):
    exact = ref.bingham_steady_speed
    monkeypatch.setattr(v.ref, "bingham_steady_speed", lambda *a, **k: 1.02 * exact(*a, **k))
    rows, _ = v.run_case("bingham_arrest", 0)
    assert [r.passed for r in rows] == [True, False]


def test_a_ritter_profile_three_per_cent_off_fails_at_the_coarsest_resolution(monkeypatch):
    exact = ref.ritter_height
    monkeypatch.setattr(v.ref, "ritter_height", lambda *a, **k: 1.03 * exact(*a, **k))
    rows, _ = v.run_case("ritter", 0)
    assert not rows[0].passed  # the L1 height error


def test_an_overtopped_upper_bracket_fails_the_onset_plainly(monkeypatch):
    monkeypatch.setattr(v, "ONSET_BRACKET", 2.0)  # a 2 m wall is overtopped: the bisection has no upper bracket
    rows, measures = v.run_case("dam_overtopping", 0)
    by_key = {m.key: r for r, m in zip(rows, measures, strict=True)}
    assert not by_key["bracket"].passed and not by_key["onset"].passed and not by_key["pond"].passed
    assert math.isinf(by_key["onset"].error)


# ------------------------------------------------------------------------------------- the rules
def _measure(error, key="l1"):
    return v.Measure("m", error, key)


def test_a_coarse_row_fails_above_its_own_tolerance():
    """Issue: the coarsest row of every metric passed whatever its error."""
    tol0 = v.TOLERANCES["granular_dam_break"]["l1"].tolerance(1.0, 0.5)
    assert v.judge("granular_dam_break", 0, [_measure(1.01 * tol0)]) == [False]
    assert v.judge("granular_dam_break", 0, [_measure(0.99 * tol0)]) == [True]
    assert v.judge("granular_dam_break", 0, [_measure(1e6)]) == [False]


def test_a_falling_row_that_rises_fails_and_a_round_off_row_may_wobble():
    coarse = [_measure(0.010)]
    v.judge("granular_dam_break", 0, coarse)
    assert v.judge("granular_dam_break", 1, [_measure(0.0101)], coarse) == [False]
    assert v.judge("granular_dam_break", 1, [_measure(0.0099)], coarse) == [True]
    # at round-off a row's error may rise with the node count (locked phases: 4e-16 -> 1e-15)
    coarse = [_measure(4e-16, "dry_runout")]
    v.judge("locked_phases", 0, coarse)
    assert v.judge("locked_phases", 1, [_measure(1e-15, "dry_runout")], coarse) == [True]


def test_the_tolerance_scales_with_the_resolution_as_its_error_model_says():
    m = v.TOLERANCES["consolidation"]["explicit"]
    r = [v.resolution_scale("consolidation", lv) for lv in range(3)]
    assert r == pytest.approx([1 / 10, 1 / 19, 1 / 39])
    assert m.tolerance(r[0], r[2]) == pytest.approx(m.finest * (39 / 10) ** 2)
    assert "falls" in m.text("points", 40) and "^2" in m.text("points", 40)


def test_every_case_has_an_error_model_for_every_metric_and_a_ladder():
    """The known failures (run only when named) too; they are not in the default run."""
    assert not set(v.CASES) & set(v.KNOWN_FAILURES)
    assert set(v.CASES) | set(v.KNOWN_FAILURES) == set(v.TOLERANCES) == set(v.LADDERS)
    for case, (_, _, nlevels) in {**v.CASES, **v.KNOWN_FAILURES}.items():
        assert len(v.LADDERS[case][1]) == nlevels, case
        for key, model in v.TOLERANCES[case].items():
            assert model.kind in ("relative", "bound", "exact"), (case, key)
            assert model.exact or model.finest > 0 or model.floor > 0, (case, key)


def test_richardson_recovers_a_first_and_a_second_order_limit():
    assert v.richardson(3.0, 2.0, 2.0, 1.0) == pytest.approx(1.0)  # e = h: 1 + 2, 1 + 1
    assert v.richardson(5.0, 2.0, 2.0, 2.0) == pytest.approx(1.0)  # e = h^2: 1 + 4, 1 + 1


def test_ritter_error_falls_with_resolution():
    _, coarse = level("ritter", 0)
    _, fine = level("ritter", 2)
    assert fine[0].error < coarse[0].error  # L1 height error
    assert fine[0].error <= fine[0].tol


def test_table_has_the_documented_columns(tmp_path):
    path = tmp_path / "verification.csv"
    rows = v.run_verification(quick=True, cases=["bingham_arrest"], csv_path=str(path), progress=None)
    header = path.read_text().splitlines()[0].split(",")
    assert tuple(header) == v.COLUMNS
    assert len(rows) == 2 and all(r.passed for r in rows)
    assert "bingham_arrest" in v.format_table(rows)
    assert "0.6638 m/s" in rows[1].metric  # the closed-form steady speed of the 0.30 m layer


@pytest.mark.slow
def test_granular_dam_break_front_at_one_percent_of_h0_converges():
    """On the plan the front at h >= 1 % h0 within 0.8 % of the exact one at the finest spacing, the error falling
    with the spacing (the front nodes split as the front stretches, docs/model.md §8.11)."""
    _, coarse = level("granular_dam_break", 0)
    _, fine = level("granular_dam_break", 2)
    assert fine[1].error < coarse[1].error
    assert fine[1].error <= 0.008
