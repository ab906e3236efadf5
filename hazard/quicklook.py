"""``quicklook.png``: hillshade with the maximum flow height, the release, screens, checkpoints and path."""

from __future__ import annotations

import numpy as np


def hillshade(z: np.ndarray, dx: float, dy: float, azimuth: float = 315.0, altitude: float = 45.0) -> np.ndarray:
    """Hillshade (0..1) of elevations ``z`` (rows north to south, as in a north-up DTM), sun at ``azimuth``
    (degrees clockwise from north) and ``altitude`` (degrees)."""
    z = np.where(np.isfinite(z), z, np.nanmean(z))
    dzdy, dzdx = np.gradient(z, dy, dx)
    dzdy = -dzdy  # row index grows southwards
    slope = np.arctan(np.hypot(dzdx, dzdy))
    aspect = np.arctan2(-dzdx, -dzdy)  # direction the slope faces, clockwise from north
    az = np.radians(azimuth)
    alt = np.radians(altitude)
    shade = np.sin(alt) * np.cos(slope) + np.cos(alt) * np.sin(slope) * np.cos(az - aspect)
    return np.clip(shade, 0.0, 1.0)


def quicklook(result, path) -> None:
    """Draw ``result`` (a :class:`hazard.HazardResult`) into ``path`` (PNG): hillshade, maximum flow height above
    the arrival threshold, release (red), erodible bed (brown), screens (cyan), checkpoints (orange), path
    (dashed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import shapely

    p = result.prepared
    dtm = p.grid.dtm
    x = dtm[dtm.rio.x_dim].values
    y = dtm[dtm.rio.y_dim].values
    z = np.asarray(dtm.values, dtype=np.float64)
    dx, dy = p.grid.terrain.dx, p.grid.terrain.dy
    flip = y.size > 1 and y[1] > y[0]
    shade = hillshade(z[::-1] if flip else z, dx, dy)
    shade = shade[::-1] if flip else shade
    extent = (x.min() - dx / 2, x.max() + dx / 2, y.min() - dy / 2, y.max() + dy / 2)
    origin = "lower" if flip else "upper"
    h = result.maps["max_flow_height"].values
    h = np.where(np.nan_to_num(h) >= p.scene.run.arrival_threshold, h, np.nan)
    view = _view(result, extent, x, y, h)
    aspect = (view[3] - view[2]) / max(view[1] - view[0], 1e-9)
    fig, ax = plt.subplots(figsize=(8, min(max(7 * aspect, 3.0), 12.0) + 0.8))
    ax.imshow(shade, cmap="gray", extent=extent, origin=origin, vmin=0, vmax=1)
    # a few spikes in narrow gullies would wash out the colour scale: cap it at the 99th percentile
    top = float(np.nanpercentile(h, 99)) if np.isfinite(h).any() else 1.0
    im = ax.imshow(h, cmap="viridis", extent=extent, origin=origin, alpha=0.85, vmin=0, vmax=max(top, 1e-3))
    fig.colorbar(im, ax=ax, shrink=0.7, label="max flow height (m)")
    for poly in p.release_polygons:
        for ring in _rings(poly):
            ax.plot(*ring.T, color="red", lw=1.2)
    if p.erodible_depth is not None and np.any(p.erodible_depth > 0):
        erodible = p.grid.to_dtm((p.erodible_depth > 0).astype(float))
        ax.contour(x, y, erodible, levels=[0.5], colors="saddlebrown", linewidths=1.0)
    for poly in p.screen_polygons:
        for ring in _rings(poly):
            ax.fill(*ring.T, color="cyan", alpha=0.6, lw=0.8, ec="blue")
    for cp in p.checkpoints:
        ax.plot(*cp.vertices.T, color="orange", lw=2)
        ax.annotate(cp.name, cp.vertices[-1], color="orange", fontsize=8)
    if p.path_line is not None:
        ax.plot(*shapely.get_coordinates(p.path_line).T, color="white", lw=0.8, ls="--")
    s = result.summary
    ax.set_title(f"{p.scene.title or 'debrisflow hazard run'}\n{s['model']['level']}, released "
                 f"{s['volumes_m3']['released']:.0f} m³, t = {s['run']['simulated_time_s']:.0f} s", fontsize=10)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.set_xlim(view[0], view[1])
    ax.set_ylim(view[2], view[3])
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def _view(result, extent, x, y, h, margin: float = 150.0):
    """Plot limits: what the flow reached, the release and the measures, with a margin, inside the DTM."""
    import shapely

    p = result.prepared
    boxes = []
    rows, cols = np.nonzero(np.isfinite(h))
    if rows.size:
        boxes.append((x[cols].min(), y[rows].min(), x[cols].max(), y[rows].max()))
    for g in list(p.release_polygons) + list(p.screen_polygons):
        boxes.append(g.bounds)
    for cp in p.checkpoints:
        boxes.append((*cp.vertices.min(axis=0), *cp.vertices.max(axis=0)))
    if not boxes:
        return extent
    b = np.array(boxes, dtype=float)
    xmin, ymin = b[:, 0].min() - margin, b[:, 1].min() - margin
    xmax, ymax = b[:, 2].max() + margin, b[:, 3].max() + margin
    del shapely
    return (max(xmin, extent[0]), min(xmax, extent[1]), max(ymin, extent[2]), min(ymax, extent[3]))


def _rings(poly):
    polys = poly.geoms if poly.geom_type == "MultiPolygon" else [poly]
    return [np.asarray(p.exterior.coords)[:, :2] for p in polys]


__all__ = ["hillshade", "quicklook"]
