"""notebooks/screen_placement.ipynb runs end to end (nbclient) on the small synthetic plane with pore pressure:
its parameters cell is replaced by a reduced one (two stations, three members)."""

from __future__ import annotations

import os
from pathlib import Path

import hazard_scenes as hs
import nbformat
from nbclient import NotebookClient

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"

SCENE = hs.SCENE_TOML.replace("[checkpoints]", """\
[pore_pressure]
hydraulic_conductivity = 1.0e-6
oedometer_modulus = 5.0e7

[checkpoints]""").replace('law = "voellmy"', 'law = "voellmy"\nporosity = 0.4').replace(
    "[release]\n", "[release]\npore_pressure_ratio = 0.8\n")

PARAMETERS = """\
SCENE = {scene!r}
STATIONS = [150.0, 190.0]
OFFSETS = [0.0, 0.0]
SCREEN_LENGTH, SCREEN_WIDTH = 20.0, 100.0
CHECKPOINT = "lower"
MEMBERS = 3
UNCERTAIN = {{"friction_angle": ("normal", 18.0, 1.0), "pore_pressure_ratio": ("uniform", 0.6, 1.0)}}
HEIGHT_THRESHOLDS = [0.1, 0.5]
OUT = {out!r}
WORKERS = 2
PROCESSES = False
"""


def test_screen_placement_notebook_runs(tmp_path, monkeypatch):
    scene = hs.write_scene(tmp_path, SCENE)
    out = tmp_path / "nb-out"
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(NOTEBOOKS.parent), os.environ.get("PYTHONPATH", "")]))
    nb = nbformat.read(NOTEBOOKS / "screen_placement.ipynb", as_version=4)
    first = next(c for c in nb.cells if c.cell_type == "code")
    assert first.source.startswith("# Parameters")
    first.source = PARAMETERS.format(scene=str(scene), out=str(out))
    NotebookClient(nb, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(NOTEBOOKS)}}).execute()
    outputs = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "best single screen" in outputs and "best pair: s150+s190" in outputs
    images = sum(1 for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
                 if "image/png" in o.get("data", {}))
    assert images >= 4
    assert (out / "placements" / "ranking.txt").exists() and (out / "uncertain" / "probability.nc").exists()
