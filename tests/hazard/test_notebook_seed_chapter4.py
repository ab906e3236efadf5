"""Execute ``notebooks/seed_chapter4.ipynb`` (the seed's chapter 4, figs. 4.4–4.12) at a coarse resolution and check
the findings it prints on its ``FINDINGS {json}`` line."""

from __future__ import annotations

import json
from itertools import pairwise
import os
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")
pytest.importorskip("matplotlib")

NOTEBOOKS = Path(__file__).resolve().parents[2] / "notebooks"
NOTEBOOK = NOTEBOOKS / "seed_chapter4.ipynb"
DX = 1.0


def _findings(nb) -> dict:
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        for out in cell.get("outputs", []):
            if out.get("output_type") == "stream" and out.get("name") == "stdout":
                for line in out.get("text", "").splitlines():
                    if line.startswith("FINDINGS "):
                        return json.loads(line[len("FINDINGS "):])
    raise AssertionError("the notebook printed no 'FINDINGS {json}' line")


@pytest.fixture(scope="module")
def executed():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    for cell in nb.cells:  # the notebook is stored without outputs
        if cell.cell_type == "code":
            assert not cell.get("outputs"), "store the notebook with its outputs cleared"
    old = os.environ.get("SEED_CH4_DX")
    os.environ["SEED_CH4_DX"] = str(DX)  # the kernel inherits the environment
    try:
        client = nbclient.NotebookClient(nb, kernel_name="python3", timeout=600,
                                         resources={"metadata": {"path": str(NOTEBOOKS)}})
        client.execute()
    finally:
        if old is None:
            os.environ.pop("SEED_CH4_DX", None)
        else:
            os.environ["SEED_CH4_DX"] = old
    return nb


def test_notebook_runs_and_reports_findings(executed):
    f = _findings(executed)
    assert f["dx"] == DX
    # pore pressure lengthens the runout (fig. 4.4), clearly so for low permeability
    assert f["runout_pwp_vt1e-5"] > f["runout_nopwp_vt1e-5"]
    assert f["runout_pwp_vt1"] >= f["runout_nopwp_vt1"] - DX
    # low permeability runs further (fig. 4.6)
    assert f["runout_pwp_vt1e-5"] > f["runout_pwp_vt1"]
    # runout does not grow with screen length, within a node spacing (figs. 4.9, 4.10)
    for vt in ("1", "1e-5"):
        runouts = [f[f"runout_by_screen_vt{vt}"][k] for k in ("0", "5", "10", "20", "40")]
        assert all(b <= a + DX for a, b in pairwise(runouts)), (vt, runouts)
        assert runouts[-1] < runouts[0], (vt, runouts)
    # the screen works better for low permeability
    assert f["drop_20m_screen_vt1e-5"] > f["drop_20m_screen_vt1"]
    # over a screen the total basal pore pressure is 0 and the basal excess negative (figs. 4.8, 4.12)
    assert f["over_screen_max_abs_total_over_rho_w_g_h"] <= 1e-9
    assert f["over_screen_max_basal_excess_pa"] < 0.0
    # porosity held at or above n_min (fig. 4.11)
    assert f["porosity_min"] >= 0.4 - 1e-12
    assert f["n_min"] == pytest.approx(0.4)


def test_notebook_draws_the_figures(executed):
    images = sum("image/png" in out.get("data", {}) for cell in executed.cells if cell.cell_type == "code"
                 for out in cell.get("outputs", []))
    assert images >= 9  # figs. 4.4, 4.5, 4.6, 4.8, 4.9, 4.10, 4.11, 4.12 and the column-resolution check
    errors = [out for cell in executed.cells if cell.cell_type == "code" for out in cell.get("outputs", [])
              if out.get("output_type") == "error"]
    assert not errors
