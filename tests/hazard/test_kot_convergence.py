"""Issue 9's convergence study on real terrain (slow): the shipped Kot scene as a dry 1P Coulomb flow (μ = 0.4,
AvaFrame's Kot case), run to rest at 4.5, 3.18 and 2.25 m (hazard.studies.kot_convergence, docs/model.md §9.1).

Part of the default test run (marked `slow`). Asserted: every level at rest with its volume books closed, the area
above 1 m converging, issue 9's step target at the finest level (at most 1,500 steps; 1,435 measured) and its two targets between the two finest levels: the
area above 0.1 m within 5 % (-1.2 % measured) and the runout angle within 0.3° (-0.18° measured). The angle's
holds at the defaults but is fragile: the runout takes one of two values, about 1,700-1,720 m or 1,755-1,770 m
(a thin lobe over the channel's north bank reaches the valley floor or not), and a 5 % change of the Courant
number flips it at a fixed spacing (README, "Convergence with the node spacing").
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hazard.studies import kot_convergence as kot
from hazard.studies.convergence import run_convergence

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("kot") / "study"
    res = run_convergence(kot.coulomb_scene(), out, levels=3, progress=False)
    print("\n" + res.table())
    for line in kot.verdict_lines(res.record):
        print(line)
    return res


def test_every_level_runs_to_rest_with_closed_volume_books(study):
    assert study.failed == 0
    for lv in study.record["levels"]:
        assert lv["run_status"] == "all nodes at rest", lv
        summary = json.loads((Path(study.out_dir) / lv["folder"] / "summary.json").read_text())
        released = summary["volumes_m3"]["released"]
        assert abs(summary["volumes_m3"]["balance_error"]) <= 1e-9 * released
        assert summary["model"]["level"] == "1P"
    nodes = [lv["nodes"] for lv in study.record["levels"]]
    assert nodes[0] == pytest.approx(3465, rel=0.01)  # AvaFrame's particle count on this case
    assert nodes[1] == pytest.approx(nodes[0] / 2, rel=0.03) and nodes[2] == pytest.approx(nodes[0] / 4, rel=0.03)


def test_the_area_above_1_m_converges(study):
    change = study.record["quantities"]["area_above_1m_m2"]["changes"][0]["change_percent"]
    assert abs(change) <= 5.0


def test_issue_9_area_target_between_the_two_finest_levels(study):
    target = kot.targets(study.record)["area_above_0.1m_change_percent"]
    assert target["holds"], target  # measured -1.2 %


def test_issue_9_step_target_at_the_finest_level(study):
    finest = study.record["levels"][0]
    assert finest["spacing_m"] == kot.FINEST
    assert finest["steps"] <= 1500, finest  # measured 1,435 (2,334 before the merge of narrow nodes and C = 0.4)


def test_issue_9_runout_angle_target_between_the_two_finest_levels(study):
    target = kot.targets(study.record)["runout_angle_change_deg"]
    assert target["holds"], target  # measured -0.18 deg (fragile: see the module's docstring)
