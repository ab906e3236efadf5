"""Map styling shared by ``quicklook.png`` and the notebooks: the hillshade base, the colour scales (with the
colour bar's extend arrows and a note when a scale is clipped), how release, erodible bed, resistance areas,
screens, dams, checkpoint lines and the path are drawn, their legend entries, and the map furniture (scale bar, north
arrow, CRS label).

Coordinates are those of the DTM's projected CRS, in metres (the GIS layer refuses anything else). Every
function takes a matplotlib ``Axes`` and draws into it; none chooses a backend, so figures show in a notebook.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..common.qml import format_value

# how each layer is drawn: one place, so the quicklook, the notebooks and the legend agree
RELEASE = {"color": "red", "lw": 1.2}
ERODIBLE = {"color": "saddlebrown", "lw": 1.0}
SCREEN = {"fc": "cyan", "ec": "blue", "alpha": 0.6, "lw": 0.8}
CHECKPOINT = {"color": "orange", "lw": 2.0}
DAM = {"color": "black", "lw": 3.0, "solid_capstyle": "butt"}
INFLOW = {"color": "royalblue", "lw": 3.0, "solid_capstyle": "butt"}
RESISTANCE = {"fc": "none", "ec": "darkgreen", "hatch": "..", "lw": 1.0}
PATH = {"color": "white", "lw": 0.8, "ls": "--"}

HEIGHT_CMAP = "viridis"  # flow height, speed, pressure: sequential, readable in grey
DIFFERENCE_CMAP = "RdBu_r"  # a change, centred on zero
PROBABILITY_CMAP = "magma_r"  # 0..1



def _halo() -> list:
    """A white outline for text drawn over the hillshade and the flow."""
    from matplotlib import patheffects

    return [patheffects.withStroke(linewidth=2.5, foreground="white")]


# ---------------------------------------------------------------------------------------------------- base map
def hillshade(z: np.ndarray, dx: float, dy: float, azimuth: float = 315.0, altitude: float = 45.0) -> np.ndarray:
    """Hillshade (0..1) of elevations ``z`` (m; rows north to south, as in a north-up DTM) on cells ``dx`` by
    ``dy`` (m), sun at ``azimuth`` (degrees clockwise from north) and ``altitude`` (degrees above the horizon)."""
    z = np.asarray(z, dtype=np.float64)
    z = np.where(np.isfinite(z), z, np.nanmean(z))
    dzdy, dzdx = np.gradient(z, dy, dx)
    dzdy = -dzdy  # row index grows southwards
    slope = np.arctan(np.hypot(dzdx, dzdy))
    aspect = np.arctan2(-dzdx, -dzdy)  # direction the slope faces, clockwise from north
    az = np.radians(azimuth)
    alt = np.radians(altitude)
    shade = np.sin(alt) * np.cos(slope) + np.cos(alt) * np.sin(slope) * np.cos(az - aspect)
    return np.clip(shade, 0.0, 1.0)


def raster_extent(x: np.ndarray, y: np.ndarray) -> tuple[tuple[float, float, float, float], str]:
    """``(extent, origin)`` for ``imshow`` of a raster with cell-centre coordinates ``x``, ``y`` (m), either row
    order: the extent reaches the outer cell edges."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    dx = abs(float(x[1] - x[0])) if x.size > 1 else 1.0
    dy = abs(float(y[1] - y[0])) if y.size > 1 else 1.0
    extent = (x.min() - dx / 2, x.max() + dx / 2, y.min() - dy / 2, y.max() + dy / 2)
    return extent, ("lower" if y.size > 1 and y[1] > y[0] else "upper")


def draw_hillshade(ax, dtm) -> tuple[tuple[float, float, float, float], str]:
    """Draw the hillshade of ``dtm`` (an ``xarray.DataArray`` of elevation, m, dims ``y``/``x`` in either row
    order) in grey; returns ``(extent, origin)`` to draw other rasters of the same grid with."""
    x = np.asarray(dtm[dtm.dims[-1]].values)
    y = np.asarray(dtm[dtm.dims[-2]].values)
    extent, origin = raster_extent(x, y)
    dx = (extent[1] - extent[0]) / max(x.size, 1)
    dy = (extent[3] - extent[2]) / max(y.size, 1)
    z = np.asarray(dtm.values, dtype=np.float64)
    north_up = origin == "upper"
    shade = hillshade(z if north_up else z[::-1], dx, dy)
    ax.imshow(shade if north_up else shade[::-1], cmap="gray", extent=extent, origin=origin, vmin=0, vmax=1,
              interpolation="nearest")
    return extent, origin


# ----------------------------------------------------------------------------------------------- colour scales
@dataclass(frozen=True)
class ColourScale:
    """The limits a colour map spans and what it leaves out.

    ``vmin``/``vmax`` are the colour map's ends (data units); ``data_min``/``data_max`` the values' true range;
    ``extend`` is matplotlib's colour-bar ``extend`` (``"neither"``, ``"min"``, ``"max"``, ``"both"``): an arrow
    on each end where values lie beyond it; ``percentile`` the percentile the top was clipped at (or None).
    """

    vmin: float
    vmax: float
    data_min: float
    data_max: float
    extend: str = "neither"
    cmap: str = HEIGHT_CMAP
    percentile: float | None = None

    @property
    def clipped(self) -> bool:
        return self.extend != "neither"

    def imshow(self) -> dict:
        """Keywords for ``imshow``: ``cmap``, ``vmin``, ``vmax``."""
        return {"cmap": self.cmap, "vmin": self.vmin, "vmax": self.vmax}


def _finite(values) -> np.ndarray:
    v = np.asarray(values, dtype=np.float64).ravel()
    return v[np.isfinite(v)]


def _extend(lo_out: bool, hi_out: bool) -> str:
    return {(False, False): "neither", (True, False): "min", (False, True): "max", (True, True): "both"}[
        (lo_out, hi_out)]


def clipped_scale(values, percentile: float = 99.0, vmin: float = 0.0, cmap: str = HEIGHT_CMAP) -> ColourScale:
    """A scale from ``vmin`` to the ``percentile`` of the finite ``values``: a few spikes in narrow gullies would
    otherwise wash out the colours of the whole flow. Values above the top (or below ``vmin``) are marked by the
    colour bar's extend arrows and :func:`colorbar` writes the true maximum into the label."""
    v = _finite(values)
    if v.size == 0:
        return ColourScale(vmin, vmin + 1.0, math.nan, math.nan, "neither", cmap, None)
    top = float(np.percentile(v, percentile))
    top = max(top, vmin + 1e-3)
    lo, hi = float(v.min()), float(v.max())
    return ColourScale(vmin, top, lo, hi, _extend(lo < vmin, hi > top), cmap, percentile if hi > top else None)


def symmetric_scale(values, percentile: float = 99.0, cmap: str = DIFFERENCE_CMAP) -> ColourScale:
    """A scale centred on zero (for differences), out to the ``percentile`` of the absolute finite ``values``;
    values beyond either end are marked by the colour bar's extend arrows, as in :func:`clipped_scale`."""
    v = _finite(values)
    if v.size == 0:
        return ColourScale(-1.0, 1.0, math.nan, math.nan, "neither", cmap, None)
    magnitude = np.abs(v)
    limit = float(np.percentile(magnitude, percentile)) or float(magnitude.max()) or 1.0
    lo, hi = float(v.min()), float(v.max())
    extend = _extend(lo < -limit, hi > limit)
    return ColourScale(-limit, limit, lo, hi, extend, cmap, percentile if extend != "neither" else None)


def probability_scale(cmap: str = PROBABILITY_CMAP) -> ColourScale:
    """Probabilities, 0..1."""
    return ColourScale(0.0, 1.0, 0.0, 1.0, "neither", cmap, None)


def colorbar(fig, mappable, ax, label: str, scale: ColourScale, unit: str = "", **kwargs):
    """A colour bar for ``mappable`` with ``scale``'s extend arrows. When the scale is clipped the label gets a
    second line saying where the scale ends and the values' true extreme(s), with ``unit`` after the numbers:
    ``"max flow height (m)\nscale to 8.14 m (99th pct.), max 13.2 m"``; for a scale centred on zero
    ``"...\nscale ±1.2 m (99th pct.), range -5.9 to 6.1 m"``."""
    text = label
    u = f" {unit}" if unit else ""
    if scale.clipped:
        at = f" ({scale.percentile:g}th pct.)" if scale.percentile is not None else ""
        if scale.vmin == -scale.vmax:
            note = (f"scale ±{format_value(scale.vmax)}{u}{at}, range {format_value(scale.data_min)} to "
                    f"{format_value(scale.data_max)}{u}")
        else:
            parts = []
            if scale.extend in ("max", "both"):
                parts.append(f"scale to {format_value(scale.vmax)}{u}{at}, max {format_value(scale.data_max)}{u}")
            if scale.extend in ("min", "both"):
                parts.append(f"min {format_value(scale.data_min)}{u}")
            note = "; ".join(parts)
        text = f"{label}\n{note}"
    kwargs.setdefault("shrink", 0.8)
    kwargs.setdefault("aspect", 30)
    return fig.colorbar(mappable, ax=ax, label=text, extend=scale.extend, **kwargs)


# ------------------------------------------------------------------------------------------------------ layers
def _rings(geom) -> list[np.ndarray]:
    """Exterior rings (n, 2) of a Polygon or MultiPolygon."""
    polys = geom.geoms if geom.geom_type == "MultiPolygon" else [geom]
    return [np.asarray(p.exterior.coords)[:, :2] for p in polys]


def draw_release(ax, polygons) -> None:
    """Outline the release polygons (shapely) in red."""
    for poly in polygons:
        for ring in _rings(poly):
            ax.plot(*ring.T, **RELEASE)


def draw_erodible(ax, x, y, mask) -> None:
    """Outline the erodible bed: ``mask`` (bool or 0/1, on the grid of cell centres ``x``, ``y``)."""
    mask = np.asarray(mask, dtype=float)
    if np.any(mask > 0.5) and np.any(mask < 0.5):
        ax.contour(x, y, mask, levels=[0.5], colors=ERODIBLE["color"], linewidths=ERODIBLE["lw"])


def _fill_named(ax, polygons, names, style: dict, gid: str, corner: str, fontsize: float) -> None:
    """Fill ``polygons`` (shapely) in ``style`` and write each one's name at its bounding box's upper ``corner``
    (``"left"`` or ``"right"``)."""
    names = list(names) if names is not None else [None] * len(polygons)
    for poly, name in zip(polygons, names, strict=True):
        for ring in _rings(poly):
            ax.fill(*ring.T, **style, gid=gid)
        if name:
            minx, miny, maxx, maxy = poly.bounds
            ax.annotate(str(name), (maxx if corner == "right" else minx, maxy), xytext=(3, 3),
                        textcoords="offset points", fontsize=fontsize, color=style["ec"], path_effects=_halo(),
                        gid=f"{gid}_name")


def draw_screens(ax, polygons, names=None, fontsize: float = 8) -> None:
    """Fill the screen polygons (shapely) and write each one's name beside it."""
    _fill_named(ax, polygons, names, SCREEN, "screen", "right", fontsize)


def draw_resistance(ax, polygons, names=None, fontsize: float = 8) -> None:
    """Hatch the resistance areas (shapely polygons) in dark green, each with its name; drawn under the flow's
    outline layers, the hatching leaves the flow height beneath readable."""
    _fill_named(ax, polygons, names, RESISTANCE, "resistance", "left", fontsize)


def draw_checkpoints(ax, lines, names=None, fontsize: float = 8) -> None:
    """Draw checkpoint lines (each an (n, 2) array of vertices or a shapely LineString) with their names."""
    names = list(names) if names is not None else [None] * len(lines)
    for line, name in zip(lines, names, strict=True):
        v = np.asarray(line.coords if hasattr(line, "coords") else line, dtype=np.float64)[:, :2]
        ax.plot(*v.T, **CHECKPOINT)
        if name:
            ax.annotate(str(name), v[-1], xytext=(3, 3), textcoords="offset points", fontsize=fontsize,
                        color="darkorange", path_effects=_halo(), gid="checkpoint_name")


def draw_dams(ax, lines, names=None, fontsize: float = 8) -> None:
    """Draw dam and wall lines (each an (n, 2+) array of vertices or a shapely LineString) as thick black lines
    with their names."""
    names = list(names) if names is not None else [None] * len(lines)
    for line, name in zip(lines, names, strict=True):
        v = np.asarray(line.coords if hasattr(line, "coords") else line, dtype=np.float64)[:, :2]
        ax.plot(*v.T, **DAM, gid="dam")
        if name:
            ax.annotate(str(name), v[-1], xytext=(3, 3), textcoords="offset points", fontsize=fontsize,
                        color=DAM["color"], path_effects=_halo(), gid="dam_name")


def draw_inflow(ax, lines, names=None, fontsize: float = 8) -> None:
    """Draw inflow entry lines (shapely LineStrings) as thick blue lines with their names."""
    names = list(names) if names is not None else [None] * len(lines)
    for line, name in zip(lines, names, strict=True):
        v = np.asarray(line.coords, dtype=np.float64)[:, :2]
        ax.plot(*v.T, **INFLOW, gid="inflow")
        if name:
            ax.annotate(str(name), v[-1], xytext=(3, 3), textcoords="offset points", fontsize=fontsize,
                        color=INFLOW["color"], path_effects=_halo(), gid="inflow_name")


def draw_path(ax, line) -> None:
    """Draw the path line (shapely LineString) dashed."""
    v = np.asarray(line.coords, dtype=np.float64)[:, :2]
    ax.plot(*v.T, **PATH)


def legend_handles(*, release: bool = False, erodible: bool = False, screens: bool = False, dams: bool = False,
                   checkpoints: bool = False, path: bool = False, resistance: bool = False,
                   inflow: bool = False) -> list:
    """Legend entries for the layers drawn (only those set true, in this order)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = []
    if release:
        handles.append(Line2D([], [], label="release", **RELEASE))
    if inflow:
        handles.append(Line2D([], [], label="inflow line", **INFLOW))
    if erodible:
        handles.append(Line2D([], [], label="erodible bed", **ERODIBLE))
    if resistance:
        handles.append(Patch(label="resistance area", **RESISTANCE))
    if screens:
        handles.append(Patch(label="screen", **SCREEN))
    if dams:
        handles.append(Line2D([], [], label="dam / wall", **DAM))
    if checkpoints:
        handles.append(Line2D([], [], label="checkpoint line", **CHECKPOINT))
    if path:
        # white on white would not show in the legend's box: grey there
        handles.append(Line2D([], [], label="path", **dict(PATH, color="0.35")))
    return handles


def draw_classes(ax, dtm, codes, colours, alpha: float = 0.8):
    """Draw class codes (uint8 on ``dtm``'s grid, 1..n for ``colours``; 0 and 255 left clear) in the classes'
    colours (``#rrggbb``), as the class rasters' colour table shows them."""
    from matplotlib.colors import BoundaryNorm, ListedColormap

    x = np.asarray(dtm[dtm.dims[-1]].values)
    y = np.asarray(dtm[dtm.dims[-2]].values)
    extent, origin = raster_extent(x, y)
    c = np.asarray(codes)
    shown = np.where((c >= 1) & (c <= len(colours)), c, 0).astype(float)
    shown[shown == 0] = np.nan
    cmap = ListedColormap(list(colours))
    norm = BoundaryNorm(np.arange(0.5, len(colours) + 1.5), cmap.N)
    return ax.imshow(shown, extent=extent, origin=origin, cmap=cmap, norm=norm, alpha=alpha,
                     interpolation="nearest", gid="classes")


def class_handles(labels, colours) -> list:
    """Legend entries for classes: a filled patch per label in its colour."""
    from matplotlib.patches import Patch

    return [Patch(fc=c, ec="0.3", lw=0.5, label=label) for label, c in zip(labels, colours, strict=True)]


# --------------------------------------------------------------------------------------------------- furniture
def nice_length(span: float, fraction: float = 0.2) -> float:
    """The longest 1, 2 or 5 × 10ⁿ metres not above ``fraction`` of ``span`` (m): a scale bar's length."""
    target = max(span * fraction, 1e-9)
    base = 10.0 ** math.floor(math.log10(target))
    return max(m * base for m in (1.0, 2.0, 5.0) if m * base <= target)


def format_length(metres: float) -> str:
    """``"200 m"``, ``"1 km"``, ``"2.5 km"``."""
    if metres >= 1000.0:
        return f"{metres / 1000.0:g} km"
    return f"{metres:g} m"


def scale_bar(ax, length: float | None = None, fontsize: float = 8):
    """A scale bar in the lower left, in map units (m): ``length`` or a round fifth of the view's width. Call it
    after the axis limits are set. Returns the label's ``Text``."""
    from matplotlib.patches import Rectangle

    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    width, height = abs(x1 - x0), abs(y1 - y0)
    length = nice_length(width) if length is None else float(length)
    left = min(x0, x1) + 0.05 * width
    bottom = min(y0, y1) + 0.05 * height
    thick = 0.012 * height
    half = length / 2
    ax.add_patch(Rectangle((left, bottom), half, thick, fc="black", ec="black", lw=0.6, zorder=5, gid="scale_bar"))
    ax.add_patch(Rectangle((left + half, bottom), half, thick, fc="white", ec="black", lw=0.6, zorder=5,
                           gid="scale_bar"))
    label = ax.annotate(format_length(length), (left + half, bottom + thick), xytext=(0, 2),
                        textcoords="offset points", ha="center", va="bottom", fontsize=fontsize, zorder=5,
                        path_effects=_halo())
    label.set_gid("scale_bar")
    return label


def north_arrow(ax, fontsize: float = 10):
    """A north arrow in the upper right. It points to grid north (up the map), which in a projected CRS is true
    north within the meridian convergence (a degree or two in a national grid). Returns the "N" ``Text``."""
    # sized in points, not in axes fractions: the same arrow on a tall map as on a wide one
    ax.annotate("", xy=(0.95, 0.96), xytext=(0, -28), xycoords="axes fraction", textcoords="offset points",
                arrowprops={"arrowstyle": "-|>", "color": "black", "lw": 1.5, "mutation_scale": 14}, zorder=5)
    label = ax.annotate("N", (0.95, 0.96), xytext=(0, -30), xycoords="axes fraction", textcoords="offset points",
                        ha="center", va="top", fontsize=fontsize, fontweight="bold", path_effects=_halo(), zorder=5)
    label.set_gid("north_arrow")
    return label


def crs_name(crs) -> str:
    """``"EPSG:31287"`` for a CRS with an EPSG code (pyproj, rasterio or a string), else its name."""
    if crs is None:
        return "CRS unknown"
    from pyproj import CRS

    crs = CRS.from_user_input(crs)  # pyproj reads rasterio's CRS (and WKT, "EPSG:..." strings) too
    epsg = crs.to_epsg()
    return f"EPSG:{epsg}" if epsg else crs.name


def crs_label(ax, crs, fontsize: float = 7):
    """The CRS's name (``"EPSG:31287"``) in the lower right corner. Returns the ``Text``."""
    return ax.text(0.99, 0.01, crs_name(crs), transform=ax.transAxes, ha="right", va="bottom", fontsize=fontsize,
                   zorder=5, bbox={"fc": "white", "ec": "none", "alpha": 0.75, "pad": 1.5}, gid="crs_label")


def finish_map(ax, crs, handles=None, legend: str = "below", scalebar: bool = True, fontsize: float = 8) -> None:
    """Make ``ax`` a map: equal aspect, plain metre tick labels, a scale bar, a north arrow, the CRS label and,
    with ``handles`` (see :func:`legend_handles`), a legend ``"below"`` the map or ``"inside"`` it (upper
    left). Call it after the axis limits are set."""
    ax.set_aspect("equal", adjustable="box")
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.locator_params(axis="x", nbins=5)  # full metre coordinates are long: fewer ticks keep them apart
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if scalebar:
        scale_bar(ax, fontsize=fontsize)
    north_arrow(ax)
    crs_label(ax, crs)
    if handles:
        if legend == "below":
            from matplotlib.transforms import ScaledTranslation

            # half an inch under the axes: clear of the tick labels and the x label at any figure size
            below = ax.transAxes + ScaledTranslation(0.0, -0.5, ax.figure.dpi_scale_trans)
            ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), bbox_transform=below,
                      ncol=min(len(handles), 5), fontsize=fontsize, frameon=False)
        else:
            ax.legend(handles=handles, loc="upper left", fontsize=fontsize, framealpha=0.85)


__all__ = ["ColourScale", "hillshade", "raster_extent", "draw_hillshade", "clipped_scale", "symmetric_scale",
           "probability_scale", "format_value", "colorbar", "draw_release", "draw_erodible", "draw_screens",
           "draw_dams", "draw_resistance", "draw_classes", "class_handles", "draw_checkpoints", "draw_path", "legend_handles", "nice_length",
           "format_length",
           "scale_bar", "north_arrow", "crs_name", "crs_label", "finish_map", "RELEASE", "ERODIBLE", "SCREEN", "DAM",
           "CHECKPOINT", "PATH", "HEIGHT_CMAP", "DIFFERENCE_CMAP", "PROBABILITY_CMAP"]
