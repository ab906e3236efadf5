"""notebooks/hazard_maps.ipynb runs end to end (nbclient) on a small synthetic scene with a screen."""

from __future__ import annotations

import os
from pathlib import Path

import hazard_scenes as hs
import nbformat
import pytest
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

NOTEBOOKS = Path(__file__).resolve().parents[2] / "notebooks"

SCREENED = hs.saturated_scene(screens=True)


def test_hazard_maps_notebook_runs(tmp_path, monkeypatch):
    scene = hs.write_scene(tmp_path, SCREENED)
    monkeypatch.setenv("HAZARD_NOTEBOOK_SCENE", str(scene))
    monkeypatch.setenv("HAZARD_NOTEBOOK_OUT", str(tmp_path / "nb-out"))
    monkeypatch.setenv("HAZARD_NOTEBOOK_PRESSURE_KPA", "10")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(NOTEBOOKS.parent), os.environ.get("PYTHONPATH", "")]))
    nb = nbformat.read(NOTEBOOKS / "hazard_maps.ipynb", as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(NOTEBOOKS)}}).execute()
    outputs = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "m2 above 10 kPa" in outputs and "with screens" in outputs
    assert (tmp_path / "nb-out" / "with_screens" / "hazard.nc").exists()
    assert (tmp_path / "nb-out" / "without_screens" / "summary.json").exists()
    # executed, the notebook shows its figures: the three maps, the profile and the difference map
    images = [c.source.splitlines()[0] for c in nb.cells if c.cell_type == "code"
              for o in c.get("outputs", []) if "image/png" in o.get("data", {})]
    assert len(images) == 3, images
    assert not [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
                if o.get("output_type") == "error"]
    # it wrote only into its own folder, and marked it
    assert sorted(p.name for p in (tmp_path / "nb-out").iterdir()) == [
        ".hazard_maps-notebook", "with_screens", "without_screens"]


def test_hazard_maps_notebook_refuses_a_folder_it_did_not_write(tmp_path, monkeypatch):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    monkeypatch.setenv("HAZARD_NOTEBOOK_OUT", str(out))
    nb = nbformat.read(NOTEBOOKS / "hazard_maps.ipynb", as_version=4)
    nb.cells = [c for c in nb.cells if c.cell_type == "code"][:1]  # the parameters cell holds the check
    with pytest.raises(CellExecutionError, match="was not written by this notebook"):
        NotebookClient(nb, timeout=120, kernel_name="python3",
                       resources={"metadata": {"path": str(NOTEBOOKS)}}).execute()
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"] and (out / "notes.txt").read_text() == "keep me"
