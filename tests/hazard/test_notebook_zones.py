"""notebooks/hazard_zones.ipynb runs end to end (nbclient) on the small synthetic scene with a screen: intensity
classes and hazard levels with and without the screen, their areas consistent with the runs' footprints."""

from __future__ import annotations

import json

import hazard_scenes as hs
from notebook_runner import execute, tagged


def test_hazard_zones_notebook_runs(tmp_path, monkeypatch):
    scene = hs.write_scene(tmp_path, hs.saturated_scene(screens=True))
    outputs, text = execute("hazard_zones.ipynb", monkeypatch, {
        "ZONES_SCENE": str(scene), "ZONES_RETURN_PERIODS": "30,300", "ZONES_OUT": str(tmp_path / "nb-out")})
    assert not [o for o in outputs if o.get("output_type") == "error"]
    rows = json.loads(tagged(text, "ZONES"))
    assert set(rows) == {"with screens, 30 a", "with screens, 300 a", "without screens, 30 a",
                         "without screens, 300 a"}
    for r in rows.values():
        classified = sum(r["intensity_m2"].values())
        # every reached cell has a class and a level, and the levels share out the same cells
        assert classified > 0 and abs(sum(r["hazard_m2"].values()) - classified) < 1e-6 * classified
        assert classified <= r["affected_m2"] * 1.05 + 1.0
    # the return period changes the levels, not the classes
    assert rows["with screens, 30 a"]["intensity_m2"] == rows["with screens, 300 a"]["intensity_m2"]
    assert rows["with screens, 30 a"]["hazard_m2"] != rows["with screens, 300 a"]["hazard_m2"]
    assert sum("image/png" in o.get("data", {}) for o in outputs) == 2
    assert sorted(p.name for p in (tmp_path / "nb-out").iterdir()) == [
        ".hazard_zones-notebook", "with_screens", "without_screens"]
    assert (tmp_path / "nb-out" / "with_screens" / "intensity_class.tif").exists()
    assert (tmp_path / "nb-out" / "without_screens" / "zones.gpkg").exists()
