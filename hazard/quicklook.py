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
    """Draw ``result`` (a :class:`hazard.HazardResult`) into ``path`` (PNG)."""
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
    fig, ax = plt.subplots(figsize=(8, 8 * (extent[3] - extent[2]) / max(extent[1] - extent[0], 1e-9) * 0.9 + 0.6))
    ax.imshow(shade, cmap="gray", extent=extent, origin=origin, vmin=0, vmax=1)
    im = ax.imshow(h, cmap="viridis", extent=extent, origin=origin, alpha=0.85)
    fig.colorbar(im, ax=ax, shrink=0.7, label="max flow height (m)")
    for poly in p.release_polygons:
        for ring in _rings(poly):
            ax.plot(*ring.T, color="red", lw=1.2)
    for k, poly in enumerate(p.screen_polygons):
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
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _rings(poly):
    polys = poly.geoms if poly.geom_type == "MultiPolygon" else [poly]
    return [np.asarray(p.exterior.coords)[:, :2] for p in polys]


__all__ = ["quicklook", "hillshade"]
