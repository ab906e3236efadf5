"""notebooks/backanalysis.ipynb runs end to end (nbclient) on the synthetic plane: a run at φ = 22° is the observed
event, and the fit in 14–30° must bracket it."""

from __future__ import annotations

import json

import hazard_scenes as hs
from notebook_runner import execute, tagged


def test_backanalysis_notebook_recovers_the_plane_event(tmp_path, monkeypatch):
    scene = hs.write_scene(tmp_path)
    outputs, text = execute("backanalysis.ipynb", monkeypatch, {
        "BACKFIT_SCENE": str(scene), "BACKFIT_TRUTH": "22", "BACKFIT_BOUNDS": "14:30", "BACKFIT_RUNS": "8",
        "BACKFIT_SPACING": "", "BACKFIT_OUT": str(tmp_path / "nb-out")})
    assert not [o for o in outputs if o.get("output_type") == "error"]
    fit = json.loads(tagged(text, "FIT"))
    assert fit["runs"] == 8 and fit["failed"] == 0
    assert fit["range"][0] <= 22.0 <= fit["range"][1] and fit["truth_in_range"]
    assert fit["range"][1] - fit["range"][0] < 8.0  # narrower than half the box
    assert sum("image/png" in o.get("data", {}) for o in outputs) == 2  # the score over the design, the footprints
    assert sorted(p.name for p in (tmp_path / "nb-out").iterdir()) == [".backanalysis-notebook", "event.gpkg", "fit"]
