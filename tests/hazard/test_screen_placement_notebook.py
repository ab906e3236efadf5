"""notebooks/screen_placement.ipynb runs end to end (nbclient) at its small size (DEBRISFLOW_NOTEBOOK_SIZE=small)
on the small synthetic plane with pore pressure: DEBRISFLOW_NOTEBOOK_PARAMETERS points it at the plane (two
stations; the small size's three members), with workers as threads."""

from __future__ import annotations

import json
import os
from pathlib import Path

import hazard_scenes as hs
import nbformat
import pytest
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

NOTEBOOKS = Path(__file__).resolve().parents[2] / "notebooks"

SCENE = hs.saturated_scene()


def test_screen_placement_notebook_runs(tmp_path, monkeypatch):
    scene = hs.write_scene(tmp_path, SCENE)
    out = tmp_path / "nb-out"
    parameters = {"SCENE": str(scene), "STATIONS": [150.0, 190.0], "OFFSETS": [0.0, 0.0], "SCREEN_LENGTH": 20.0,
                  "SCREEN_WIDTH": 100.0, "NODE_SPACING": None, "CHECKPOINT": "lower",
                  "UNCERTAIN": {"friction_angle": ["normal", 18.0, 1.0],
                                "pore_pressure_ratio": ["uniform", 0.6, 1.0]},
                  "HEIGHT_THRESHOLDS": [0.1, 0.5], "OUT": str(out), "WORKERS": 2, "PROCESSES": False}
    monkeypatch.setenv("DEBRISFLOW_NOTEBOOK_SIZE", "small")
    monkeypatch.setenv("DEBRISFLOW_NOTEBOOK_PARAMETERS", json.dumps(parameters))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(NOTEBOOKS.parent), os.environ.get("PYTHONPATH", "")]))
    nb = nbformat.read(NOTEBOOKS / "screen_placement.ipynb", as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), "store it with outputs cleared"
    NotebookClient(nb, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(NOTEBOOKS)}}).execute()
    outputs = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert f"size small: 2 stations, 3 members, node spacing the scene's, output {out}" in outputs
    assert "best single screen" in outputs and "best pair: s150+s190" in outputs
    images = sum(1 for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
                 if "image/png" in o.get("data", {}))
    assert images == 4  # ranking, passed volume against station, baseline against the best pair, probabilities
    assert (out / "placements" / "ranking.txt").exists() and (out / "uncertain" / "probability.nc").exists()
    assert sorted(p.name for p in out.iterdir()) == [".screen_placement-notebook", "placements", "uncertain"]


def _first_cell_error(monkeypatch, **env) -> str:
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    nb = nbformat.read(NOTEBOOKS / "screen_placement.ipynb", as_version=4)
    nb.cells = [c for c in nb.cells if c.cell_type == "code"][:1]  # the parameters
    with pytest.raises(CellExecutionError) as info:
        NotebookClient(nb, timeout=120, kernel_name="python3",
                       resources={"metadata": {"path": str(NOTEBOOKS)}}).execute()
    return str(info.value)


def test_an_unknown_size_or_parameter_is_refused_by_name(monkeypatch):
    text = _first_cell_error(monkeypatch, DEBRISFLOW_NOTEBOOK_SIZE="huge")
    assert "DEBRISFLOW_NOTEBOOK_SIZE='huge': use one of small, full" in text
    text = _first_cell_error(monkeypatch, DEBRISFLOW_NOTEBOOK_SIZE="full",
                             DEBRISFLOW_NOTEBOOK_PARAMETERS='{"MEMBER": 2}')
    assert "DEBRISFLOW_NOTEBOOK_PARAMETERS: unknown name(s) MEMBER" in text
