"""QGIS styles written with a run's outputs, so that its files open in QGIS as the quicklook draws them — with
or without the plugin, and without QGIS at run time (the text of :mod:`hazard.common.qml`):

- ``<map>.qml`` beside each map GeoTIFF (:func:`write_map_styles`): a pseudocolour ramp from 0 to the top of the
  quicklook's scale (the 99th percentile inside the footprint, :func:`hazard.pipeline.mapstyle.clipped_scale`;
  values above take the top colour), its labels and legend in the map's unit, and the cells the flow did not reach
  transparent (height and deposit below the run's arrival threshold, the other maps at 0, arrival time NaN);
- the default styles of ``measures.gpkg``'s layers (:func:`style_measures`): checkpoint lines, screens, dams,
  resistance areas and inflow lines drawn as :mod:`hazard.pipeline.mapstyle` draws them, labelled by name; and of
  the optimiser's placements in ``optimise.gpkg`` (:func:`style_placements`), drawn as screens.

The class rasters' and the zones' styles are written with them (:mod:`hazard.scene.intensity`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..common.qml import fill_symbol, line_symbol, raster_style, vector_style, write_layer_styles
from . import mapstyle as ms

#: How each map is drawn: map -> (matplotlib colour map, unit as the legend writes it, "not reached" rule):
#: ``threshold`` transparent below the arrival threshold, ``zero`` transparent at 0 and below, ``nan`` nodata only.
MAP_STYLES: dict[str, tuple[str, str, str]] = {
    "max_flow_height": (ms.HEIGHT_CMAP, "m", "threshold"),
    "max_flow_speed": (ms.HEIGHT_CMAP, "m/s", "zero"),
    "max_impact_pressure": (ms.HEIGHT_CMAP, "kPa", "zero"),
    "arrival_time": ("plasma_r", "s", "nan"),
    "deposit_height": (ms.HEIGHT_CMAP, "m", "threshold"),
    "erosion_depth": ("YlOrBr", "m", "zero"),
    "max_basal_excess_pore_pressure": (ms.HEIGHT_CMAP, "kPa", "zero"),
}


def map_scale(name: str, values, footprint=None):
    """The :class:`~hazard.pipeline.mapstyle.ColourScale` a map's style spans: from 0 to the 99th percentile of its
    values inside ``footprint`` (a boolean array, where the flow reached; all finite values without it), as the
    quicklook's; the arrival time from 0 to its latest value."""
    v = np.asarray(values, dtype=np.float64)
    if footprint is not None:
        v = np.where(footprint, v, np.nan)
    cmap = MAP_STYLES.get(name, (ms.HEIGHT_CMAP, "", "zero"))[0]
    return ms.clipped_scale(v, percentile=100.0 if name == "arrival_time" else 99.0, cmap=cmap)


def write_map_styles(maps, folder, threshold: float) -> list[str]:
    """Write ``<map>.qml`` beside each ``<map>.tif`` of ``maps`` (a Dataset of the run's maps) in ``folder``, each
    spanning the quicklook's scale (:func:`map_scale`) inside the footprint (``max_flow_height`` at or above
    ``threshold``, m, the run's arrival threshold); returns the names written."""
    folder = Path(folder)
    h = np.asarray(maps["max_flow_height"].values, dtype=np.float64) if "max_flow_height" in maps else None
    footprint = None if h is None else np.nan_to_num(h) >= threshold
    written = []
    for name in maps.data_vars:
        cmap, unit, rule = MAP_STYLES.get(name, (ms.HEIGHT_CMAP, str(maps[name].attrs.get("units", "")), "zero"))
        scale = map_scale(name, maps[name].values, footprint)
        title = str(maps[name].attrs.get("long_name", name))
        (folder / f"{name}.qml").write_text(raster_style(name, scale, unit=unit, rule=rule, threshold=threshold,
                                                         title=title))
        written.append(f"{name}.qml")
    return written


def measure_styles() -> dict[str, str]:
    """The styles of ``measures.gpkg``'s layers, as the quicklook draws them: layer -> ``.qml`` text."""
    return {
        "checkpoints": vector_style(line_symbol(ms.CHECKPOINT["color"], ms.CHECKPOINT["lw"]),
                                    label_colour="darkorange"),
        "screens": vector_style(fill_symbol(ms.SCREEN["fc"], ms.SCREEN["ec"], ms.SCREEN["lw"],
                                            alpha=ms.SCREEN["alpha"]), label_colour=ms.SCREEN["ec"]),
        "dams": vector_style(line_symbol(ms.DAM["color"], ms.DAM["lw"], flat=True), label_colour=ms.DAM["color"]),
        "resistance": vector_style(fill_symbol("none", ms.RESISTANCE["ec"], ms.RESISTANCE["lw"], hatch=True),
                                   label_colour=ms.RESISTANCE["ec"]),
        "inflow": vector_style(line_symbol(ms.INFLOW["color"], ms.INFLOW["lw"], flat=True),
                               label_colour=ms.INFLOW["color"]),
    }


def style_placements(gpkg, layers=("best", "front", "confirmed")) -> list[str]:
    """Style an optimiser's placements (``optimise.gpkg``: screens as polygons, labelled by their placement's
    ``label``) as the quicklook draws screens; returns the layers styled."""
    symbol = fill_symbol(ms.SCREEN["fc"], ms.SCREEN["ec"], ms.SCREEN["lw"], alpha=ms.SCREEN["alpha"])
    style = vector_style(symbol, label_field="label", label_colour=ms.SCREEN["ec"])
    return write_layer_styles(gpkg, {layer: style for layer in layers})


def style_measures(gpkg) -> list[str]:
    """Style every layer of a run's ``measures.gpkg``; returns the layers styled."""
    return write_layer_styles(gpkg, measure_styles())


__all__ = ["MAP_STYLES", "map_scale", "measure_styles", "style_measures", "style_placements", "write_map_styles"]
