"""``quicklook.png``: the maximum flow height over a hillshade, as a map — the release, erodible bed, resistance
areas (named), screens (named), dams (named), checkpoint lines (named) and path with a legend, a colour bar that says
where its scale is clipped and the true maximum, a scale bar, a north arrow and the CRS; with a ``[zones]`` section,
panels of the intensity classes and hazard levels in the class table's colours. The styling is
:mod:`hazard.pipeline.mapstyle`'s, which the notebooks share."""

from __future__ import annotations

import numpy as np

from .mapstyle import hillshade  # noqa: F401  (kept here: earlier code imported it from this module)


def quicklook_figure(result, classes: bool | None = None, zones=None):
    """The quicklook of ``result`` (a :class:`hazard.HazardResult` with its ``prepared`` scene) as a matplotlib
    ``Figure``, not saved; the flow height (m) is drawn where it reached the arrival threshold. With ``classes``
    (default: when the scene has a ``[zones]`` section) a panel of the intensity classes follows, and one of the
    hazard levels when they were asked for (:meth:`hazard.HazardResult.zones`); ``zones`` (a
    :class:`hazard.scene.intensity.Zones`) draws those instead."""
    from matplotlib.figure import Figure

    from . import mapstyle as ms

    p = result.prepared
    dtm = p.grid.dtm
    x = np.asarray(dtm[dtm.rio.x_dim].values)
    y = np.asarray(dtm[dtm.rio.y_dim].values)
    extent, origin = ms.raster_extent(x, y)
    h = np.asarray(result.maps["max_flow_height"].values, dtype=np.float64)
    h = np.where(np.nan_to_num(h) >= p.scene.run.arrival_threshold, h, np.nan)
    view = _view(result, extent, x, y, h)
    aspect = (view[3] - view[2]) / max(view[1] - view[0], 1e-9)
    # Figure, not pyplot: no backend is chosen here, so a notebook's inline display is left alone
    if zones is None:
        zones = result.zones() if classes is None or classes else None
    if classes and zones is None:
        from ..scene.intensity import default_table

        zones = result.zones(default_table())  # the built-in table when the scene asks for none
    panels = [] if zones is None else [("intensity", zones.intensity)] + (
        [("hazard", zones.hazard)] if zones.hazard is not None else [])
    fig = Figure(figsize=(8 * (1 + len(panels)), min(max(7 * aspect, 3.5), 12.0) + 1.4))
    ax = fig.add_subplot(1, 1 + len(panels), 1)
    ms.draw_hillshade(ax, dtm)
    scale = ms.clipped_scale(h, percentile=99.0)
    im = ax.imshow(h, extent=extent, origin=origin, alpha=0.85, interpolation="nearest", **scale.imshow())
    ms.colorbar(fig, im, ax, "max flow height (m)", scale, unit="m")
    ms.draw_release(ax, p.release_polygons)
    erodible = p.erodible_depth is not None and bool(np.any(p.erodible_depth > 0))
    if erodible:
        ms.draw_erodible(ax, x, y, p.grid.to_dtm((p.erodible_depth > 0).astype(float)))
    ms.draw_resistance(ax, [a.polygon for a in p.resistance_areas], [a.name for a in p.resistance_areas])
    ms.draw_screens(ax, p.screen_polygons, p.screen_names)
    ms.draw_dams(ax, [d.line for d in p.dams], [d.name for d in p.dams])
    ms.draw_inflow(ax, [f.line for f in p.inflow_lines], [f.name for f in p.inflow_lines])
    ms.draw_checkpoints(ax, [cp.vertices for cp in p.checkpoints], [cp.name for cp in p.checkpoints])
    if p.path_line is not None:
        ms.draw_path(ax, p.path_line)
    s = result.summary
    ax.set_title(f"{p.scene.title or 'debrisflow hazard run'}\n{s['model']['level']}, released "
                 f"{s['volumes_m3']['released']:.0f} m³, t = {s['run']['simulated_time_s']:.0f} s", fontsize=10)
    ax.set_xlim(view[0], view[1])
    ax.set_ylim(view[2], view[3])
    handles = ms.legend_handles(release=bool(p.release_polygons), erodible=erodible,
                                screens=bool(p.screen_polygons), dams=bool(p.dams), checkpoints=bool(p.checkpoints),
                                path=p.path_line is not None, resistance=bool(p.resistance_areas),
                                inflow=bool(p.inflow_lines))
    ms.finish_map(ax, p.grid.crs, handles)
    for i, (what, codes) in enumerate(panels, start=2):
        _classes_panel(fig.add_subplot(1, 1 + len(panels), i), result, zones, what, codes, view)
    return fig


def _classes_panel(ax, result, zones, what: str, codes, view) -> None:
    """A map of intensity classes or hazard levels in the table's colours, with the release and measures."""
    from . import mapstyle as ms

    p = result.prepared
    t = zones.table
    items = t.classes if what == "intensity" else t.levels
    ms.draw_hillshade(ax, p.grid.dtm)
    ms.draw_classes(ax, p.grid.dtm, codes, [c.colour for c in items])
    ms.draw_release(ax, p.release_polygons)
    ms.draw_screens(ax, p.screen_polygons, p.screen_names)
    ms.draw_dams(ax, [d.line for d in p.dams], [d.name for d in p.dams])
    ms.draw_checkpoints(ax, [cp.vertices for cp in p.checkpoints], [cp.name for cp in p.checkpoints])
    title = "intensity class" if what == "intensity" else \
        f"hazard level, return period {', '.join(f'{x:g}' for x in zones.return_periods)} a"
    ax.set_title(f"{title}\n{t.name}", fontsize=10)
    ax.set_xlim(view[0], view[1])
    ax.set_ylim(view[2], view[3])
    areas = zones.summary.get("intensity_area_m2" if what == "intensity" else "hazard_area_m2", {})
    labels = [f"{c.name} ({areas.get(c.name, 0.0):,.0f} m²)" for c in items]
    ms.finish_map(ax, p.grid.crs, ms.class_handles(labels, [c.colour for c in items]))


def quicklook(result, path, zones=None) -> None:
    """Draw ``result`` (a :class:`hazard.HazardResult`) into ``path`` (PNG); see :func:`quicklook_figure`."""
    fig = quicklook_figure(result, zones=zones)
    fig.savefig(path, dpi=110, bbox_inches="tight")


def _view(result, extent, x, y, h, margin: float = 150.0):
    """Plot limits (m): what the flow reached, the release and the measures, with a margin, inside the DTM."""
    p = result.prepared
    boxes = []
    rows, cols = np.nonzero(np.isfinite(h))
    if rows.size:
        boxes.append((x[cols].min(), y[rows].min(), x[cols].max(), y[rows].max()))
    for g in list(p.release_polygons) + list(p.screen_polygons) + [d.line for d in p.dams] + \
            [a.polygon for a in p.resistance_areas] + [f.line for f in p.inflow_lines]:
        boxes.append(g.bounds)
    for cp in p.checkpoints:
        boxes.append((*cp.vertices.min(axis=0), *cp.vertices.max(axis=0)))
    if not boxes:
        return extent
    b = np.array(boxes, dtype=float)
    xmin, ymin = b[:, 0].min() - margin, b[:, 1].min() - margin
    xmax, ymax = b[:, 2].max() + margin, b[:, 3].max() + margin
    return (max(xmin, extent[0]), min(xmax, extent[1]), max(ymin, extent[2]), min(ymax, extent[3]))


__all__ = ["hillshade", "quicklook", "quicklook_figure"]
