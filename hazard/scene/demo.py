"""``debrisflow demo``: a debris flow on real terrain, the Kot path in Tyrol (``hazard/data/kot/``).

The scene (``hazard/data/kot/scene.toml``): the release polygon of the Kot test case as the source, saturated debris
with a given pore-pressure ratio; its entrainment polygon as erodible bed; two candidate drainage screens across
the ``path`` line in the lower track and a checkpoint line above the valley floor (``hazard/data/kot/screens.gpkg``,
made from the path by :func:`make_measures`; ``python -m hazard.scene.demo --write-data`` rewrites it).

Data credits are in ``hazard/data/kot/README.md``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ..common.errors import HazardInputError

#: Where the measures sit: (distance along the path line from its top, offset to the left of the line), m. In
#: the lower track the channel runs 50-60 m left of the AvaFrame path line (measured on the flow's maximum height
#: in a run without screens), so the measures are centred on the channel, not on the line.
SCREENS_AT = ((1150.0, 55.0), (1300.0, 50.0))
SCREEN_LENGTH = 20.0  # along the path
SCREEN_WIDTH = 90.0  # across it: the channel's width there
CHECKPOINT_AT = (1420.0, 65.0)
CHECKPOINT_WIDTH = 220.0


def data_dir() -> Path:
    """The Kot demo's folder, shipped inside the package (``hazard/data/kot``, package data: it is there
    whichever way the package was installed)."""
    here = Path(__file__).resolve().parents[1] / "data" / "kot"
    if not (here / "scene.toml").exists():
        raise HazardInputError(here / "scene.toml", "file", "the demo scene is not there",
                               "reinstall the package (`pip install debrisflow` or `pip install .` from a "
                               "checkout): its data files are missing")
    return here


def scene_path() -> Path:
    return data_dir() / "scene.toml"


def copy_scene(target) -> Path:
    """Copy the shipped Kot files (DTM, layers, scene files, their credits) into ``target``, a new or empty
    folder (anything else is refused: no file of yours is replaced); returns the folder, absolute. The scene
    files name their layers relative to themselves, so the copy runs as it is."""
    import shutil

    target = Path(target).expanduser().resolve()
    if target.exists() and (not target.is_dir() or any(target.iterdir())):
        raise HazardInputError(target, "--copy-scene", "exists and is not an empty folder",
                               "give a new or empty folder for the copy (nothing was written)")
    source = data_dir()
    target.mkdir(parents=True, exist_ok=True)
    for f in sorted(source.iterdir()):
        if f.is_file():
            shutil.copy2(f, target / f.name)
    return target


def _across(line, s: float, half_width: float, half_length: float = 0.0, offset: float = 0.0):
    """Corner points of a rectangle centred ``offset`` m left of the line at distance ``s``: ``half_length``
    along the line's tangent there, ``half_width`` across it (a segment when ``half_length`` is 0)."""
    a = np.asarray(line.interpolate(max(s - 10.0, 0.0)).coords[0][:2])
    b = np.asarray(line.interpolate(min(s + 10.0, line.length)).coords[0][:2])
    t = (b - a) / np.linalg.norm(b - a)
    n = np.array([-t[1], t[0]])
    c = np.asarray(line.interpolate(s).coords[0][:2]) + offset * n
    if half_length == 0.0:
        return [tuple(c - half_width * n), tuple(c + half_width * n)]
    return [tuple(c + u * half_length * t + v * half_width * n) for u, v in ((-1, -1), (1, -1), (1, 1), (-1, 1))]


def make_measures(folder: Path | None = None) -> Path:
    """Write ``screens.gpkg`` (layers ``screens`` and ``checkpoints``) from the ``path`` line of
    ``features.gpkg``."""
    import geopandas as gpd
    import shapely

    folder = folder or Path(__file__).resolve().parents[1] / "data" / "kot"
    path = gpd.read_file(folder / "features.gpkg", layer="path")
    line = path.geometry.values[0]
    screens = gpd.GeoDataFrame(
        {"name": [f"screen_{int(s)}m" for s, _ in SCREENS_AT], "hydraulic_conductivity": [1e-3] * len(SCREENS_AT)},
        geometry=[shapely.Polygon(_across(line, s, SCREEN_WIDTH / 2, SCREEN_LENGTH / 2, off))
                  for s, off in SCREENS_AT],
        crs=path.crs)
    checkpoints = gpd.GeoDataFrame({"name": ["above_valley_floor"]},
                                   geometry=[shapely.LineString(_across(line, CHECKPOINT_AT[0], CHECKPOINT_WIDTH / 2,
                                                                       offset=CHECKPOINT_AT[1]))],
                                   crs=path.crs)
    out = folder / "screens.gpkg"
    if out.exists():
        out.unlink()
    screens.to_file(out, layer="screens")
    checkpoints.to_file(out, layer="checkpoints")
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m hazard.scene.demo", description=__doc__)
    p.add_argument("--write-data", action="store_true", help="rewrite hazard/data/kot/screens.gpkg from the path line")
    a = p.parse_args(argv)
    if a.write_data:
        print(f"wrote {make_measures()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
