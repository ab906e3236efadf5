"""notebooks/release_vs_hydrograph.ipynb runs end to end (nbclient) on the synthetic plane: its block release
against an inflow-only scene, a design event of 3,000 m³ across a line below the release area."""

from __future__ import annotations

import json
from pathlib import Path

import geopandas as gpd
import hazard_scenes as hs
from notebook_runner import execute, tagged


def _scenes(folder: Path) -> tuple[Path, Path]:
    block = hs.write_scene(folder)
    gpd.GeoDataFrame({"name": ["gully"]}, geometry=[hs.line(70.0, 55.0, 70.0, 95.0)], crs=hs.CRS).to_file(
        folder / "inflow.gpkg", layer="inflow")
    text = hs.SCENE_TOML.replace('[release]\npath = "layers.gpkg"\nlayer = "release"\nthickness_attribute = '
                                 '"thickness"\n', '[inflow]\npath = "inflow.gpkg"\nvolume = 3000.0\n'
                                 'peak_discharge = 100.0\n')
    hydrograph = folder / "scene_hydrograph.toml"
    hydrograph.write_text(text.replace("end_time = 25.0", "end_time = 60.0"))
    return block, hydrograph


def test_release_vs_hydrograph_notebook_runs(tmp_path, monkeypatch):
    block, hydrograph = _scenes(tmp_path)
    outputs, text = execute("release_vs_hydrograph.ipynb", monkeypatch, {
        "RVH_BLOCK_SCENE": str(block), "RVH_HYDROGRAPH_SCENE": str(hydrograph), "RVH_OUT": str(tmp_path / "nb-out")})
    assert not [o for o in outputs if o.get("output_type") == "error"]
    table = json.loads(tagged(text, "COMPARISON"))
    assert set(table) == {"block release", "hydrograph"}
    assert abs(table["hydrograph"]["released_m3"] / 3000.0 - 1.0) < 1e-12
    assert table["block release"]["released_m3"] > 0 and table["hydrograph"]["runout_m"] > 100.0
    # the hydrograph against what entered, the two maps, the profile
    assert sum("image/png" in o.get("data", {}) for o in outputs) == 3
    assert sorted(p.name for p in (tmp_path / "nb-out").iterdir()) == [
        ".release_vs_hydrograph-notebook", "block", "hydrograph"]
