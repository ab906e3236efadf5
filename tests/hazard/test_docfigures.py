"""The figures the user guide quotes from runs are what the code computes now (hazard.docfigures).

The fast figures are checked against the demo run the suite makes anyway (the ``kot_demo`` fixture, shared with
the demo's own test), the zones figure against the ``zones`` command on a copy of that run's folder; the slow
figures against their stored measurements (``docs/figures.json``), and, with ``-m study``, against new runs.
A figure edited by hand, or a change of the code that moves one beyond the tolerance, fails here until the
pages are regenerated (``python -m hazard.docfigures``, ``--slow`` for the slow ones).
"""

from __future__ import annotations

import shutil

import hazard_scenes as hs
import numpy as np
import pytest

from hazard import docfigures as dfig

FAST = ("demo-intro", "demo-table", "demo-estimate", "demo-summary", "zones-demo", "zones-share")


@pytest.fixture(scope="module")
def shown():
    return {name: body for name, (_, body) in dfig.doc_blocks().items()}


def test_every_figure_has_its_block_in_the_user_guide(shown):
    assert set(FAST) | set(dfig.SLOW) <= set(shown), sorted(set(FAST) | set(dfig.SLOW) - set(shown))


def test_fast_figures_are_what_the_demo_computes_now(kot_demo, shown):
    p, out = kot_demo
    assert p.returncode == 0, p.stderr
    fresh = dfig.fast_figures(out)
    problems = {name: dfig.compare(shown[name], fresh[name]) for name in FAST}
    assert not any(problems.values()), f"stale figures (python -m hazard.docfigures): {problems}"


def test_the_result_table_shown_is_the_one_the_command_prints(kot_demo, shown):
    p, _ = kot_demo
    printed = [line for line in p.stdout.splitlines() if not line.lstrip().startswith("wall time")]
    table = [line for line in shown["demo-table"].splitlines() if not line.startswith("```")]
    assert len(table) > 15
    for line in table:
        assert line in printed, f"not printed by debrisflow demo: {line!r}"


def test_the_zones_shown_are_what_the_zones_command_prints(kot_demo, shown, tmp_path):
    _, out = kot_demo
    copy = tmp_path / "debrisflow-out"
    shutil.copytree(out, copy)
    p = hs.run_cli("zones", str(copy), "--return-period", "100")
    assert p.returncode == 0, p.stderr
    printed = p.stdout.replace(str(copy.resolve()), dfig.DEMO_DIR_SHOWN)
    assert shown["zones-demo"] == "```\n" + printed + "```\n"


def test_slow_figures_are_the_rendering_of_their_measurements(shown):
    stored = dfig.load_slow()
    assert set(dfig.SLOW) <= set(stored), f"not measured: {sorted(set(dfig.SLOW) - set(stored))}"
    for name, entry in stored.items():
        assert shown[name] == dfig.slow_block(name, entry), f"{name}: edited by hand? python -m hazard.docfigures"
        p = entry["provenance"]
        # the provenance names the machine and the version a user can install; the commit stays in the data file
        assert p["commit"] and p["machine"] in shown[name] and f"version {p['version']}" in shown[name]
        assert p["commit"].split("+")[0] not in shown[name]


def test_the_figures_the_readme_repeats_are_the_guides(shown):
    repeated = dfig.readme_blocks()
    assert "screen-clogging" in repeated
    for name, body in repeated.items():
        assert body == shown[name], f"{name}: the README's copy differs (python -m hazard.docfigures)"


def test_a_figure_edited_by_hand_fails_the_check(shown):
    table = shown["demo-table"]
    runout = next(line for line in table.splitlines() if "runout along path" in line)
    value = runout.split()[3]  # e.g. 1,327
    edited = table.replace(runout, runout.replace(value, f"{float(value.replace(',', '')) * 1.016:,.0f}", 1))
    assert dfig.compare(table, table) == []
    assert dfig.compare(edited, table) != []  # a runout moved by 1.6 %
    assert "kinetic energy below threshold" in table
    assert dfig.compare(table.replace("kinetic energy below threshold", "reached end time"), table) != []
    assert dfig.compare(table.replace(" m³ crossed", " m³ passed"), table) != []


@pytest.mark.parametrize("shown_text, fresh, ok", [
    ("runout 1,327 m", "runout 1,327.4 m", True),       # the digit shown
    ("runout 1,327 m", "runout 1,332 m", True),         # within 0.5 %
    ("runout 1,327 m", "runout 1,348 m", False),        # 1.6 %
    ("0 m³ passed", "0.4 m³ passed", True),             # half a unit of the last digit shown
    ("0 m³ passed", "3 m³ passed", False),
    ("tr = 1.02e-06 s", "tr = 1.021e-06 s", True),
    ("~21 s on 2 core(s)", "~35 s on 4 core(s)", True),  # the machine's: left out
    ("a 1P+pwp run", "a 2P+pwp run", False),           # a level is a word, not a number
])
def test_the_comparison(shown_text, fresh, ok):
    assert (dfig.compare(shown_text, fresh) == []) is ok


def test_the_chapter4_clogging_figure_holds_on_the_code_now():
    """Its 34 flume runs take a few seconds: run again in the default suite too. The more clogged the screen, the
    further the flow runs, between the ideal screen and none; at VT = 1 m/s strictly so for every length."""
    name = "seed-chapter4-clogging"
    data = dfig.SLOW[name]()
    stored = dfig.load_slow()[name]["data"]
    assert dfig.compare(dfig.render_slow(name, stored), dfig.render_slow(name, data)) == []
    conditions = ("ideal", "clean", "half clogged", "mostly clogged")
    for vt in dfig.CH4_CLOG_VT:
        rows = {r["condition"]: np.array(r["runout_m"]) for r in data["rows"] if r["terminal_velocity"] == vt}
        assert sorted(rows) == sorted(conditions)
        none = rows["ideal"][0]
        assert all(r[0] == none for r in rows.values())  # no screen: one run
        steps = np.diff(np.array([rows[c][1:] for c in conditions] + [np.full(4, none)]), axis=0)
        assert np.all(steps > 0.0 if vt == 1.0 else steps >= 0.0), (vt, steps)


@pytest.mark.study  # each slow figure's runs again (the back-analysis, the convergence study, the bench ...)
@pytest.mark.parametrize("name", list(dfig.SLOW))
def test_slow_figures_hold_on_the_code_now(name, shown):
    fresh = dfig.render_slow(name, dfig.SLOW[name]())
    stored = dfig.render_slow(name, dfig.load_slow()[name]["data"])
    assert dfig.compare(stored, fresh) == [], f"{name} moved: python -m hazard.docfigures --slow {name}"
