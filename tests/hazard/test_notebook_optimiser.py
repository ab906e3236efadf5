"""notebooks/placement_optimiser.ipynb runs end to end (nbclient) on the small synthetic scene: a tiny design of
one-screen placements, confirmed at the scene's spacing, plotted and summarised."""

from __future__ import annotations

import json

import hazard_scenes as hs
from notebook_runner import execute, tagged


def test_placement_optimiser_notebook_runs(tmp_path, monkeypatch):
    scene = hs.write_scene(tmp_path, hs.saturated_scene(screens=True))
    env = {"OPT_SCENE": str(scene), "OPT_STATIONS": "120:170", "OPT_LENGTHS": "10:30", "OPT_MAX_SCREENS": "1",
           "OPT_BUDGET": "30", "OPT_WIDTH": "100", "OPT_COARSE_RUNS": "3", "OPT_CONFIRM": "2",
           "OPT_CHECKPOINT": "lower", "OPT_OUT": str(tmp_path / "nb-out")}
    outputs, text = execute("placement_optimiser.ipynb", monkeypatch, env, timeout=600)
    assert not [o for o in outputs if o.get("output_type") == "error"]
    summary = json.loads(tagged(text, "OPTIMISE"))
    assert summary["failed"] == 0 and summary["confirmed"] == 2 and summary["coarse_runs"] == 3
    assert summary["best"] and summary["cost"] <= 30.0 and summary["fine_objective"] >= 0.0
    assert sum("image/png" in o.get("data", {}) for o in outputs) == 1
    assert sorted(p.name for p in (tmp_path / "nb-out").iterdir()) == [".placement_optimiser-notebook", "run"]
    assert (tmp_path / "nb-out" / "run" / "optimise.json").exists()
