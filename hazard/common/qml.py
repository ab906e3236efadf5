"""QGIS layer styles as plain text: the ``.qml`` of a pseudocolour map, of a class raster, of line, fill and
class layers, and the ``layer_styles`` table of a GeoPackage, the table QGIS reads a layer's default style from.
Nothing here needs QGIS (XML and SQLite); :mod:`hazard.pipeline.qgisstyle` says which output gets which style.

QGIS applies ``<name>.qml`` when it opens ``<name>.tif``, and a GeoPackage layer's default row of ``layer_styles``
when it opens the layer. Colours are anything matplotlib names (``"cyan"``, ``"#3d7dd8"``); line widths are points,
as matplotlib's, written to QGIS in millimetres.
"""

from __future__ import annotations

import sqlite3
from xml.sax.saxutils import escape, quoteattr

import numpy as np

HEADER = "<!DOCTYPE qgis PUBLIC 'http://mrcc.com/qgis.dtd' 'SYSTEM'>\n"
#: The QGIS version the styles are written for (3.22 reads them, as do later versions).
VERSION = "3.22.16-Białowieża"
#: Stops of a colour ramp (QGIS interpolates linearly between them).
RAMP_STOPS = 9
#: Opacity of the flow maps, as the quicklook draws the height over the hillshade.
MAP_OPACITY = 0.85


# the legend's numbers as the labels': three significant figures (QgsBasicNumericFormat, rounding_type 1)
_NUMBER_FORMAT = ("<numericFormat id=\"basic\"><Option type=\"Map\">"
                  "<Option name=\"decimals\" type=\"int\" value=\"3\"/>"
                  "<Option name=\"rounding_type\" type=\"int\" value=\"1\"/>"
                  "<Option name=\"show_plus\" type=\"bool\" value=\"false\"/>"
                  "<Option name=\"show_thousand_separator\" type=\"bool\" value=\"true\"/>"
                  "<Option name=\"show_trailing_zeros\" type=\"bool\" value=\"false\"/>"
                  "</Option></numericFormat>")


def _rgba(colour, alpha: float | None = None) -> tuple[int, int, int, int]:
    from matplotlib.colors import to_rgba

    r, g, b, a = to_rgba(colour, alpha)
    return round(r * 255), round(g * 255), round(b * 255), round(a * 255)


def _hex(rgba) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgba[:3])


def _qcolour(rgba) -> str:
    """A colour as QGIS's symbol properties write it: ``r,g,b,a``."""
    return ",".join(str(int(c)) for c in rgba)


def _num(value: float) -> str:
    return repr(float(value))


def ramp(cmap: str, n: int = RAMP_STOPS) -> list[tuple[float, tuple[int, int, int, int]]]:
    """``n`` stops ``(fraction 0..1, rgba 0..255)`` of a matplotlib colour map."""
    from matplotlib import colormaps

    cm = colormaps[cmap]
    return [(f, tuple(round(255 * c) for c in cm(f))) for f in np.linspace(0.0, 1.0, n)]


def raster_style(name: str, scale, *, unit: str, rule: str = "zero", threshold: float = 0.0,
                 title: str = "") -> str:
    """The ``.qml`` of a map GeoTIFF: a linear ramp of ``scale.cmap`` from ``scale.vmin`` to ``scale.vmax`` (values
    beyond take the end colours, as the quicklook's extend arrows), its labels ending in ``unit``, and transparent
    where the flow did not reach (``rule``: ``"threshold"`` below ``threshold``, ``"zero"`` at 0 and below,
    ``"nan"`` NaN only, which the GeoTIFF's nodata covers)."""
    u = f" {unit}" if unit else ""
    stops = ramp(scale.cmap)
    span = scale.vmax - scale.vmin
    items = "".join(
        f"          <item value={quoteattr(_num(scale.vmin + f * span))} color={quoteattr(_hex(c))} alpha=\"255\" "
        f"label={quoteattr(format_value(scale.vmin + f * span) + u)}/>\n" for f, c in stops)
    gradient = ":".join(f"{_num(f)};{_qcolour(c)}" for f, c in stops[1:-1])
    if rule == "threshold":
        # the quicklook draws a height where it reaches the threshold: transparent strictly below it
        top = float(np.nextafter(np.float32(threshold), np.float32(-np.inf)))
        transparency = f"<pixelListEntry min=\"-1e+30\" max={quoteattr(_num(top))} percentTransparent=\"100\"/>"
    elif rule == "zero":
        transparency = "<pixelListEntry min=\"-1e+30\" max=\"0\" percentTransparent=\"100\"/>"
    else:
        transparency = ""
    lo, hi = _num(scale.vmin), _num(scale.vmax)
    return (HEADER + f"<qgis version={quoteattr(VERSION)} styleCategories=\"AllStyleCategories\">\n"
            f"  <layerMetadata><title>{escape(title or name)}</title><abstract>{escape(name)} ({escape(unit)})"
            "</abstract></layerMetadata>\n"
            "  <pipe>\n"
            f"    <rasterrenderer type=\"singlebandpseudocolor\" band=\"1\" opacity={quoteattr(_num(MAP_OPACITY))} "
            f"alphaBand=\"-1\" nodataColor=\"\" classificationMin={quoteattr(lo)} classificationMax={quoteattr(hi)}>\n"
            f"      <rasterTransparency><singleValuePixelList>{transparency}</singleValuePixelList>"
            "</rasterTransparency>\n"
            "      <minMaxOrigin><limits>None</limits><extent>WholeRaster</extent><statAccuracy>Estimated"
            "</statAccuracy><cumulativeCutLower>0.02</cumulativeCutLower><cumulativeCutUpper>0.98"
            "</cumulativeCutUpper><stdDevFactor>2</stdDevFactor></minMaxOrigin>\n"
            "      <rastershader>\n"
            f"        <colorrampshader colorRampType=\"INTERPOLATED\" classificationMode=\"1\" clip=\"0\" "
            f"minimumValue={quoteattr(lo)} maximumValue={quoteattr(hi)} labelPrecision=\"3\">\n"
            f"          <colorramp type=\"gradient\" name=\"[source]\">"
            f"<prop k=\"color1\" v={quoteattr(_qcolour(stops[0][1]))}/>"
            f"<prop k=\"color2\" v={quoteattr(_qcolour(stops[-1][1]))}/>"
            f"<prop k=\"discrete\" v=\"0\"/><prop k=\"rampType\" v=\"gradient\"/>"
            f"<prop k=\"stops\" v={quoteattr(gradient)}/></colorramp>\n"
            + items +
            f"          <rampLegendSettings minimumLabel=\"\" maximumLabel=\"\" prefix=\"\" suffix={quoteattr(u)} "
            "direction=\"0\" useContinuousLegend=\"1\" orientation=\"2\">" + _NUMBER_FORMAT + "</rampLegendSettings>\n"
            "        </colorrampshader>\n"
            "      </rastershader>\n"
            "    </rasterrenderer>\n"
            "    <brightnesscontrast brightness=\"0\" contrast=\"0\" gamma=\"1\"/>\n"
            "    <huesaturation saturation=\"0\" grayscaleMode=\"0\" colorizeOn=\"0\"/>\n"
            "    <rasterresampler maxOversampling=\"2\"/>\n"
            "  </pipe>\n  <blendMode>0</blendMode>\n</qgis>\n")


def format_value(value: float) -> str:
    """Three significant figures, without an exponent for large values (the quicklook's colour bar's)."""
    return f"{value:,.0f}" if abs(value) >= 100.0 else f"{value:.3g}"


def class_raster_style(names, colours) -> str:
    """The ``.qml`` of a class raster: the classes ``1..n`` in their colours and names, and nothing else drawn —
    class 0 (not reached) and the nodata value stay transparent, so the map under the zones shows. (A GeoTIFF
    palette stores no alpha, so without it QGIS would paint class 0 opaque white.)"""
    entries = "".join(f"        <paletteEntry value=\"{k}\" color={quoteattr(c)} alpha=\"255\" label={quoteattr(n)}/>\n"
                      for k, (n, c) in enumerate(zip(names, colours, strict=True), start=1))
    return (HEADER + f"<qgis version={quoteattr(VERSION)} styleCategories=\"AllStyleCategories\">\n  <pipe>\n"
            "    <rasterrenderer type=\"paletted\" band=\"1\" opacity=\"1\" alphaBand=\"-1\" nodataColor=\"\">\n"
            "      <rasterTransparency/>\n      <colorPalette>\n" + entries + "      </colorPalette>\n"
            "    </rasterrenderer>\n  </pipe>\n</qgis>\n")


# ------------------------------------------------------------------------------------------------ vector layers
def _props(props: dict) -> str:
    return "".join(f"<prop k={quoteattr(k)} v={quoteattr(str(v))}/>" for k, v in props.items())


def _points_to_mm(points: float) -> str:
    return _num(round(points * 25.4 / 72.0, 3))  # matplotlib's line widths are points


def line_symbol(colour, width_pt: float, *, dashed: bool = False, flat: bool = False, name: str = "0") -> str:
    """A QGIS line symbol ``colour`` ``width_pt`` (points, as :mod:`hazard.pipeline.mapstyle` gives them) wide."""
    props = {"line_color": _qcolour(_rgba(colour)), "line_width": _points_to_mm(width_pt), "line_width_unit": "MM",
             "line_style": "dash" if dashed else "solid", "capstyle": "flat" if flat else "square",
             "joinstyle": "bevel"}
    return (f"<symbol type=\"line\" name={quoteattr(name)} alpha=\"1\" clip_to_extent=\"1\" force_rhr=\"0\">"
            f"<layer class=\"SimpleLine\" enabled=\"1\" pass=\"0\" locked=\"0\">{_props(props)}</layer></symbol>")


def fill_symbol(fill, edge, width_pt: float, *, alpha: float = 1.0, hatch: bool = False, name: str = "0") -> str:
    """A QGIS fill symbol: ``fill`` (``"none"``: no fill) at ``alpha``, outlined in ``edge``; ``hatch`` adds the
    dotted pattern the quicklook hatches resistance areas with."""
    no_fill = fill == "none"
    props = {"color": _qcolour(_rgba("white" if no_fill else fill, 0.0 if no_fill else alpha)),
             "style": "no" if no_fill else "solid", "outline_color": _qcolour(_rgba(edge)),
             "outline_width": _points_to_mm(width_pt), "outline_width_unit": "MM", "outline_style": "solid",
             "joinstyle": "bevel"}
    layers = f"<layer class=\"SimpleFill\" enabled=\"1\" pass=\"0\" locked=\"0\">{_props(props)}</layer>"
    if hatch:
        layers = (f"<layer class=\"SimpleFill\" enabled=\"1\" pass=\"0\" locked=\"0\">"
                  f"{_props({'color': _qcolour(_rgba(edge)), 'style': 'dense6', 'outline_style': 'no'})}</layer>"
                  + layers)
    return (f"<symbol type=\"fill\" name={quoteattr(name)} alpha=\"1\" clip_to_extent=\"1\" force_rhr=\"0\">"
            f"{layers}</symbol>")


def _labels(field: str, colour, placement: int) -> str:
    """Labels of ``field`` in ``colour`` with a white buffer, as the quicklook's names; ``placement`` QGIS's
    (``QgsPalLayerSettings``: 2 along a line, 0 around a polygon's centre)."""
    return ("<labeling type=\"simple\"><settings calloutType=\"simple\">"
            f"<text-style fieldName={quoteattr(field)} isExpression=\"0\" fontSize=\"8\" fontSizeUnit=\"Point\" "
            f"textColor={quoteattr(_qcolour(_rgba(colour)))} textOpacity=\"1\">"
            "<text-buffer bufferDraw=\"1\" bufferSize=\"0.8\" bufferSizeUnits=\"MM\" bufferColor=\"255,255,255,255\" "
            "bufferOpacity=\"1\"/></text-style>"
            f"<placement placement=\"{placement}\" dist=\"1\" distUnits=\"MM\"/>"
            "<rendering obstacle=\"1\" scaleVisibility=\"0\"/></settings></labeling>")


def vector_style(symbol: str, *, label_field: str | None = "name", label_colour="black") -> str:
    """A layer style (``.qml`` text) drawing every feature with ``symbol`` and labelling it by ``label_field``."""
    placement = 2 if symbol.startswith("<symbol type=\"line\"") else 0
    labels = _labels(label_field, label_colour, placement) if label_field else ""
    return (HEADER + f"<qgis version={quoteattr(VERSION)} styleCategories=\"AllStyleCategories\" "
            f"labelsEnabled={quoteattr('1' if label_field else '0')}>\n"
            f"  <renderer-v2 type=\"singleSymbol\" symbollevels=\"0\" enableorderby=\"0\" forceraster=\"0\">"
            f"<symbols>{symbol}</symbols></renderer-v2>\n  {labels}\n  <blendMode>0</blendMode>\n</qgis>\n")


def classes_style(names, colours, *, field: str = "code", alpha: float = 0.8) -> str:
    """A layer style drawing polygons by class: ``field`` = k in the ``k``-th colour, labelled by its name in the
    legend (the zones of ``zones.gpkg``)."""
    cats = "".join(f"<category value=\"{k}\" symbol=\"{k - 1}\" label={quoteattr(n)} render=\"true\"/>"
                   for k, n in enumerate(names, start=1))
    symbols = "".join(fill_symbol(c, "#4d4d4d", 0.5, alpha=alpha, name=str(k))
                      for k, c in enumerate(colours))
    return (HEADER + f"<qgis version={quoteattr(VERSION)} styleCategories=\"AllStyleCategories\" labelsEnabled=\"0\">\n"
            f"  <renderer-v2 type=\"categorizedSymbol\" attr={quoteattr(field)} symbollevels=\"0\" "
            f"enableorderby=\"0\" forceraster=\"0\"><categories>{cats}</categories><symbols>{symbols}</symbols>"
            "</renderer-v2>\n  <blendMode>0</blendMode>\n</qgis>\n")


_LAYER_STYLES = """CREATE TABLE IF NOT EXISTS layer_styles (
  id INTEGER PRIMARY KEY AUTOINCREMENT, f_table_catalog TEXT(256), f_table_schema TEXT(256),
  f_table_name TEXT(256), f_geometry_column TEXT(256), styleName TEXT(30), styleQML TEXT, styleSLD TEXT,
  useAsDefault BOOLEAN, description TEXT, owner TEXT(30), ui TEXT(30),
  update_time DATETIME DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ','now')))"""


def write_layer_styles(gpkg, styles: dict[str, str]) -> list[str]:
    """Store ``styles`` (layer -> ``.qml`` text) in the GeoPackage ``gpkg``'s ``layer_styles`` table as each
    layer's default style (replacing an earlier default of the same layer), the table registered in
    ``gpkg_contents`` as QGIS registers it; layers the file lacks are skipped. Returns the layers styled."""
    con = sqlite3.connect(str(gpkg))
    try:
        geometry = dict(con.execute("SELECT table_name, column_name FROM gpkg_geometry_columns").fetchall())
        done = [layer for layer in styles if layer in geometry]
        if not done:
            return []
        con.execute(_LAYER_STYLES)
        con.execute("INSERT OR IGNORE INTO gpkg_contents (table_name, data_type, identifier, description) "
                    "VALUES ('layer_styles', 'attributes', 'layer_styles', '')")
        for layer in done:
            con.execute("DELETE FROM layer_styles WHERE f_table_name = ? AND useAsDefault", (layer,))
            con.execute("INSERT INTO layer_styles (f_table_catalog, f_table_schema, f_table_name, "
                        "f_geometry_column, styleName, styleQML, styleSLD, useAsDefault, description, owner, ui) "
                        "VALUES ('', '', ?, ?, ?, ?, '', 1, ?, '', '')",
                        (layer, geometry[layer], layer, styles[layer], "written by debrisflow"))
        con.commit()
    finally:
        con.close()
    return done


def style_zones(gpkg, table, layers: dict[str, str]) -> list[str]:
    """Style the zones layers of ``gpkg``: ``layers`` maps a layer to ``"intensity"`` or ``"hazard"`` (the table's
    classes or levels, :class:`hazard.scene.intensity.ClassTable`)."""
    styles = {}
    for layer, what in layers.items():
        items = table.classes if what == "intensity" else table.levels
        styles[layer] = classes_style([c.name for c in items], [c.colour for c in items])
    return write_layer_styles(gpkg, styles)


__all__ = ["class_raster_style", "classes_style", "fill_symbol", "line_symbol", "ramp", "raster_style",
           "style_zones", "vector_style", "write_layer_styles"]
