"""Each verification case at its cheapest resolution, with its error asserted (``debrisflow verify`` runs them
at three or more resolutions)."""

import math

import pytest

from debrisflow import verification as v


@pytest.mark.parametrize("case", list(v.CASES))
def test_case_at_cheapest_resolution(case):
    rows, measures = v.run_case(case, 0)
    assert rows, "a case reports at least one metric"
    for row, m in zip(rows, measures, strict=True):
        assert math.isfinite(m.error), row.metric
        tol = m.tol if m.coarse_tol is None else m.coarse_tol
        assert m.holds(tol), f"{case}: {row.metric} = {m.error:.4g}, rule {m.rule} {tol}"


def test_ritter_error_falls_with_resolution():
    _, coarse = v.run_case("ritter", 0)
    _, fine = v.run_case("ritter", 2)
    assert fine[0].error < coarse[0].error  # L1 height error
    assert fine[0].error <= 0.01


def test_table_has_the_documented_columns(tmp_path):
    path = tmp_path / "verification.csv"
    rows = v.run_verification(quick=True, cases=["bingham_arrest"], csv_path=str(path), progress=None)
    header = path.read_text().splitlines()[0].split(",")
    assert tuple(header) == v.COLUMNS
    assert len(rows) == 2 and all(r.passed for r in rows)
    assert "bingham_arrest" in v.format_table(rows)


def test_granular_dam_break_front_at_one_percent_of_h0_converges():
    """Issue 9: on the plan the front at h >= 1 % h0 within 3 % of the exact one at the finest spacing, the error
    falling with the spacing (the front nodes split as the front stretches, docs/model.md §8.11)."""
    _, coarse = v.run_case("granular_dam_break", 0)
    _, fine = v.run_case("granular_dam_break", 2)
    assert fine[1].error < coarse[1].error
    assert fine[1].error <= 0.03
