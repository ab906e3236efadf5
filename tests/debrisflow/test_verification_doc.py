"""docs/verification.md is the output of a verification run (``python -m debrisflow.verification --markdown
docs/verification.md``): its table matches this session's run of every case at every resolution within each row's
noise, and a figure edited by hand is caught."""

from pathlib import Path

import pytest
from verification_runs import all_rows

from debrisflow import verification as v

DOC = Path(__file__).resolve().parents[2] / "docs" / "verification.md"


@pytest.mark.slow
def test_the_document_is_the_table_of_a_fresh_run():
    diffs = v.compare_markdown(v.read_markdown(str(DOC)), all_rows())
    assert not diffs, ("docs/verification.md is stale (python -m debrisflow.verification --markdown "
                       "docs/verification.md):\n" + "\n".join(diffs[:20]))


def _rows():
    return [v.Row("ritter", "1P", "dx=0.2 m", 200, 99, 1.0, "L1 height error / (h0 3 c0 t)", 0.006175,
                  "<= 0.017: 0.006 (dx/0.025)^0.5, falls", True),
            v.Row("locked_phases", "2P", "dx=0.5 m", 80, 100, 1.0, "2P vs 1P: |runout difference| / runout", 4.5e-16,
                  "<= 1e-13: floor 1e-13; round-off", True)]


def test_a_hand_edited_figure_or_verdict_fails_and_round_off_may_differ(tmp_path):
    doc = tmp_path / "verification.md"
    rows = _rows()
    v.write_markdown(rows, str(doc))
    assert v.compare_markdown(v.read_markdown(str(doc)), rows) == []
    text = doc.read_text()
    assert "\\|runout difference\\|" in text  # a metric's bars do not break the table
    for old, new in (("0.006175", "0.006174"), ("0.006175", "0.005175"), ("| 99 |", "| 98 |"),
                     ("yes |\n| locked", "NO |\n| locked")):
        assert old in text
        doc.write_text(text.replace(old, new, 1))
        assert v.compare_markdown(v.read_markdown(str(doc)), rows), f"{old} -> {new} went unnoticed"
    # a round-off row's figure may differ below its floor from machine to machine
    doc.write_text(text.replace("4.5e-16", "7e-16"))
    assert v.compare_markdown(v.read_markdown(str(doc)), rows) == []
    doc.write_text(text.replace("4.5e-16", "2e-13"))
    assert v.compare_markdown(v.read_markdown(str(doc)), rows)


def test_the_writer_keeps_the_text_around_the_markers(tmp_path):
    doc = tmp_path / "v.md"
    doc.write_text("intro\n" + v.MARK_BEGIN + "\nold\n" + v.MARK_END + "\nafter\n")
    v.write_markdown(_rows(), str(doc))
    text = doc.read_text()
    assert text.startswith("intro\n") and text.endswith(v.MARK_END + "\nafter\n") and "old" not in text
    assert len(v.read_markdown(str(doc))) == 2
