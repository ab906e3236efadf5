"""The verification cases run once per test session: each (case, level) is computed at most once and shared by the
tests of the table, its mutation test and the check of docs/verification.md."""

from __future__ import annotations

from functools import cache

from debrisflow import verification as v


@cache
def level(case: str, lv: int):
    """``(rows, measures)`` of ``case`` at level ``lv``, judged against the level below it (for the 'falls' rule)."""
    coarser = level(case, lv - 1)[1] if lv > 0 else None
    return v.run_case(case, lv, coarser)


def every_level(case: str):
    return [level(case, lv) for lv in range(v.CASES[case][2])]


def all_rows():
    """The whole table, every case at every level, in ``debrisflow verify``'s order."""
    return [row for case in v.CASES for rows, _ in every_level(case) for row in rows]
