"""A run's (or a study's) output folder as one layer group: the measures and zones on top, the class rasters, the
maximum flow height and the other maps (unticked) below, the DTM's hillshade at the bottom. Every layer opens
with the style the run wrote beside it (``<map>.qml``, the GeoPackages' ``layer_styles``), as it would dragged in
by hand."""

import json
import sqlite3
from pathlib import Path

from qgis.core import (
    QgsHillshadeRenderer,
    QgsLayerTreeGroup,
    QgsProject,
    QgsRasterLayer,
    QgsVectorLayer,
)

from .scenefile import LAYERS_FILE

#: Rasters drawn when the group opens (the others are in it, unticked), top first.
SHOWN = ("hazard_level", "intensity_class", "max_flow_height")
#: Order of the rasters in the group, top first; rasters not named here follow in name order.
RASTER_ORDER = ("hazard_level", "intensity_class", "max_flow_height", "max_flow_speed", "max_impact_pressure",
                "arrival_time", "deposit_height", "erosion_depth", "max_basal_excess_pore_pressure")
#: Order of vector layers (GeoPackage layer names), top first; these are drawn (and an optimiser's best placement),
#: zones' polygons and the other placements are in the group, unticked.
VECTOR_ORDER = ("checkpoints", "dams", "screens", "inflow", "resistance")


def vector_layers(gpkg: Path) -> list[str]:
    """The geometry layers of a GeoPackage (read with sqlite3: no layer opened)."""
    con = sqlite3.connect(f"file:{gpkg}?mode=ro", uri=True)
    try:
        return [r[0] for r in con.execute("SELECT table_name FROM gpkg_geometry_columns ORDER BY table_name")]
    finally:
        con.close()


def _rank(name: str, order) -> tuple:
    return (order.index(name) if name in order else len(order), name)


def dtm_of(folder: Path) -> Path | None:
    """The DTM the run was made on (its ``summary.json`` names it), if the file is still there."""
    try:
        summary = json.loads((folder / "summary.json").read_text())
        path = Path(summary["scene_content"]["dtm"]["path"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return path if path.is_file() else None


def _entries(folder: Path) -> list[tuple[object, bool]]:
    """The layers of one output folder, top first, each with whether it is drawn when the group opens."""
    entries = []
    shown_vectors = set(VECTOR_ORDER) | {"best"}
    for gpkg in sorted(folder.glob("*.gpkg")):
        if gpkg.name == LAYERS_FILE:  # the run's inputs, exported from layers already in the project
            continue
        for layer in sorted(vector_layers(gpkg), key=lambda n: _rank(n, VECTOR_ORDER)):
            lyr = QgsVectorLayer(f"{gpkg}|layername={layer}", f"{gpkg.stem}: {layer}", "ogr")
            entries.append((lyr, layer in shown_vectors))
    tifs = sorted(folder.glob("*.tif"), key=lambda p: _rank(p.stem, RASTER_ORDER))
    tifs += sorted((folder / "zones").glob("*.tif")) if (folder / "zones").is_dir() else []
    for tif in tifs:
        entries.append((QgsRasterLayer(str(tif), tif.stem), tif.stem in SHOWN))
    # of the class rasters only the top one is drawn: the hazard level when there is one
    if any(lyr.name() == "hazard_level" for lyr, _ in entries):
        entries = [(lyr, shown and lyr.name() != "intensity_class") for lyr, shown in entries]
    dtm = dtm_of(folder)
    if dtm is not None and entries:
        hill = QgsRasterLayer(str(dtm), "DTM hillshade")
        if hill.isValid():
            hill.setRenderer(QgsHillshadeRenderer(hill.dataProvider(), 1, 315.0, 45.0))
            entries.append((hill, True))
    return entries


def _add(project, group, entries) -> None:
    for lyr, shown in entries:
        project.addMapLayer(lyr, False)
        node = group.addLayer(lyr)
        node.setItemVisibilityChecked(bool(shown))
        node.setExpanded(False)


def load_outputs(folder, project: QgsProject | None = None, name: str | None = None) -> QgsLayerTreeGroup | None:
    """Add the outputs in ``folder`` to ``project`` (default: the current one) as one group, named ``name``
    (default: the folder's name), on top of the layer tree; returns the group, or None when the folder holds
    nothing to draw (an ensemble's store before its zones). Rasters of a ``zones/`` folder (an ensemble's zones per
    placement) join the group; run folders inside it (a convergence study's levels) become subgroups, the first
    drawn."""
    folder = Path(folder)
    project = project or QgsProject.instance()
    entries = _entries(folder)
    runs = sorted(p for p in folder.iterdir() if p.is_dir() and (p / "summary.json").is_file()) \
        if folder.is_dir() else []
    if not entries and not runs:
        return None
    group = project.layerTreeRoot().insertGroup(0, name or folder.name)
    _add(project, group, entries)
    for i, run in enumerate(runs):
        sub = group.addGroup(run.name)
        _add(project, sub, _entries(run))
        sub.setItemVisibilityChecked(i == 0)
        sub.setExpanded(i == 0)
    return group


__all__ = ["load_outputs", "vector_layers"]
