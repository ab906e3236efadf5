"""Small synthetic scenes for the hazard tests, built in memory and written to tmp_path: a plane falling at
SLOPE_DEG in +x that runs out onto a flat, north-up GeoTIFF in EPSG:32632, and its vector layers."""

from __future__ import annotations

import geopandas as gpd
import numpy as np
import rioxarray  # noqa: F401
import shapely
import xarray as xr

CRS = "EPSG:32632"
X0, Y0 = 600_000.0, 5_200_000.0  # south-west corner of the DTM (m)
CELL = 5.0
LENGTH, WIDTH = 400.0, 150.0
SLOPE_DEG = 25.0
BREAK = 200.0  # x (from X0) where the slope meets the flat
RELEASE = (20.0, 60.0, 60.0, 90.0)  # xmin, xmax, ymin, ymax from (X0, Y0)
THICKNESS = 2.0


def plane_dtm(slope_deg: float = SLOPE_DEG) -> xr.DataArray:
    """Elevation (m) of the plane and flat, dims y (descending, north-up) and x, with CRS."""
    x = X0 + CELL * (np.arange(int(LENGTH / CELL)) + 0.5)
    y = Y0 + WIDTH - CELL * (np.arange(int(WIDTH / CELL)) + 0.5)
    along = np.minimum(x - X0, BREAK)
    z = 1500.0 - np.tan(np.radians(slope_deg)) * along
    da = xr.DataArray(np.tile(z, (y.size, 1)), dims=("y", "x"), coords={"y": y, "x": x}, name="elevation")
    return da.rio.write_crs(CRS).rio.write_transform()


def write_dtm(path, da=None):
    da = plane_dtm() if da is None else da
    da.rio.to_raster(path)
    return path


def box(xmin, xmax, ymin, ymax):
    return shapely.box(X0 + xmin, Y0 + ymin, X0 + xmax, Y0 + ymax)


def release_gdf(thickness=THICKNESS, crs=CRS) -> gpd.GeoDataFrame:
    return gpd.GeoDataFrame({"thickness": [thickness]}, geometry=[box(*RELEASE)], crs=crs)


def line(x0, y0, x1, y1):
    return shapely.LineString([(X0 + x0, Y0 + y0), (X0 + x1, Y0 + y1)])


def checkpoint_gdf() -> gpd.GeoDataFrame:
    return gpd.GeoDataFrame({"name": ["upper", "lower"]},
                            geometry=[line(120.0, 10.0, 120.0, 140.0), line(230.0, 10.0, 230.0, 140.0)], crs=CRS)


def path_gdf() -> gpd.GeoDataFrame:
    return gpd.GeoDataFrame(geometry=[line(30.0, 75.0, 395.0, 75.0)], crs=CRS)


def screen_gdf() -> gpd.GeoDataFrame:
    return gpd.GeoDataFrame({"name": ["s1"], "k": [1e-3]}, geometry=[box(160.0, 175.0, 40.0, 110.0)], crs=CRS)


def write_layers(folder):
    """Write release, checkpoints, path and screens into ``folder/layers.gpkg``; returns its path."""
    path = folder / "layers.gpkg"
    release_gdf().to_file(path, layer="release")
    checkpoint_gdf().to_file(path, layer="checkpoints")
    path_gdf().to_file(path, layer="path")
    screen_gdf().to_file(path, layer="screens")
    return path


SCENE_TOML = """\
title = "synthetic plane"

[dtm]
path = "dtm.tif"

[release]
path = "layers.gpkg"
layer = "release"
thickness_attribute = "thickness"

[material]
law = "voellmy"
density = 2000.0
friction_angle = 18.0
turbulence = 500.0

[checkpoints]
path = "layers.gpkg"
layer = "checkpoints"
name_attribute = "name"

[path]
path = "layers.gpkg"
layer = "path"

[run]
end_time = 25.0
node_spacing = 3.0
observe_interval = 0.25

[output]
dir = "out"
"""


PORE_PRESSURE = """
[pore_pressure]
hydraulic_conductivity = 1.0e-6
oedometer_modulus = 5.0e7
"""

SCREENS = """[screens]
path = "layers.gpkg"
layer = "screens"
permeability_attribute = "k"
"""


def saturated_scene(*, screens: bool = False, sections: str = "", text: str = SCENE_TOML) -> str:
    """``text`` with pore pressure (Ru = 0.8 at release, porosity 0.4, a [pore_pressure] section), optionally the
    screens layer and further ``sections`` (TOML) before [checkpoints]."""
    text = (text.replace('thickness_attribute = "thickness"', 'thickness_attribute = "thickness"\n'
                         'pore_pressure_ratio = 0.8')
            .replace("turbulence = 500.0", "turbulence = 500.0\nporosity = 0.4"))
    extra = (SCREENS + "\n" if screens else "") + sections
    if extra:
        text = text.replace("[checkpoints]", extra + "\n[checkpoints]")
    return text + PORE_PRESSURE


def run_cli(*args, cwd=None, timeout=600):
    """``debrisflow ARGS`` as a user types it (``python -m hazard.cli``), its output captured."""
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "hazard.cli", *args], capture_output=True, text=True, cwd=cwd,
                          check=False, timeout=timeout)


def write_scene(folder, text: str = SCENE_TOML):
    """DTM, layers and scene.toml in ``folder``; returns the scene file's path."""
    write_dtm(folder / "dtm.tif")
    write_layers(folder)
    path = folder / "scene.toml"
    path.write_text(text)
    return path


# ------------------------------------------------------------------------------------- shared by the measure tests
def prepare_error(scene) -> str:
    """The message of the HazardInputError that preparing ``scene`` raises (it must name a field and a fix)."""
    import pytest

    import debrisflow
    from hazard import HazardInputError
    from hazard.pipeline.prepare import prepare

    with pytest.raises(HazardInputError) as e:
        prepare(scene)
    assert isinstance(e.value, debrisflow.InputError) and e.value.field and e.value.fix
    return str(e.value)


def run_cli_with_section(folder, section: str):
    """``python -m hazard.cli run`` on the plane scene written to ``folder`` with ``section`` (TOML) appended;
    returns the finished process (its output folder is ``folder/out``)."""
    import subprocess
    import sys

    scene = write_scene(folder)
    scene.write_text(scene.read_text() + "\n" + section)
    return subprocess.run([sys.executable, "-m", "hazard.cli", "run", str(scene), "--out", str(folder / "out")],
                          capture_output=True, text=True, check=False)


def run_kot(folder, **changes):
    """The Kot scene, short and coarse (20 s at 8 m, no snapshots), with ``changes``; run and written to
    ``folder/out``. Returns ``(result, output folder)``."""
    from pathlib import Path

    from hazard import Scene, run_scene

    kot = Path(__file__).resolve().parent.parent / "hazard" / "data" / "kot"
    scene = Scene.from_toml(kot / "scene.toml").replace(end_time=20.0, node_spacing=8.0, snapshot_times=[],
                                                        **changes)
    result = run_scene(scene)
    return result, result.write(folder / "out")
