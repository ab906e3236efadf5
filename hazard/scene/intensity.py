"""Intensity classes and hazard levels: from a run's maps to the zones of a hazard map (docs/zones.md "Intensity and
hazard zones", docs/model.md §9).

A **class table** (:class:`ClassTable`, a TOML file or the built-in :data:`DEFAULT_TABLE_TOML`) holds

- intensity classes, lowest first, each a rule on the maps: ``height`` (``max_flow_height``, m), ``speed``
  (``max_flow_speed``, m/s), ``pressure`` (``max_impact_pressure``, kPa), ``height_speed`` (the product of the
  maximum height and the maximum speed, m²/s) and ``deposit`` (``deposit_height``, m). A rule holds where the
  value lies strictly above the threshold (the guidelines write ``h > 1 m``), for ``any`` or for ``all`` of the
  class's variables; a class without thresholds holds wherever the flow reached (``max_flow_height`` at or above
  ``min_height``). A cell gets the highest class whose rule holds; 0 where the flow never reached.
- probability classes by return period (years, upper bounds: ``[30, 100, 300]`` gives T ≤ 30, ≤ 100, ≤ 300 and
  above 300), hazard levels, lowest first, and the matrix: for each intensity class, the hazard level in each
  probability class. A scenario with return period T gives each cell the level of its class in T's column; of
  several scenarios a cell keeps the highest level.

``height_speed`` is an upper bound of the largest ``h v`` a cell saw: the two maxima need not occur at the same
time (the maps keep each maximum on its own, docs/model.md §9).

Outputs (:func:`zone_files`, :func:`add_flag_variables`; written into a run's folder by ``run`` with a
``[zones]`` section or by ``debrisflow zones``, :mod:`hazard.studies.zones`): ``intensity_class.tif`` (and
``hazard_level.tif``), uint8 GeoTIFFs with a colour table that GDAL and QGIS show as paletted classes and the
class names as GDAL category names (in ``<file>.aux.xml``), 255 over the DTM's nodata; the same as CF flag variables
(``flag_values``, ``flag_meanings``) in ``hazard.nc``; ``zones.gpkg`` with one dissolved polygon per class (layers
``intensity`` and ``hazard``, styled in the table's colours in its ``layer_styles``); the area of each class in ``summary.json`` (``zones``).
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path

import numpy as np

from ..common.errors import HazardInputError, raise_all
from ..common.names import did_you_mean
from ..common.qml import class_raster_style, style_zones

#: The table's variables: name -> (map in hazard.nc or None for a product, unit, meaning).
VARIABLES: dict[str, tuple[str | None, str, str]] = {
    "height": ("max_flow_height", "m", "maximum flow height"),
    "speed": ("max_flow_speed", "m/s", "maximum flow speed"),
    "pressure": ("max_impact_pressure", "kPa", "maximum impact pressure"),
    "height_speed": (None, "m²/s", "maximum flow height × maximum flow speed (an upper bound of max h v)"),
    "deposit": ("deposit_height", "m", "deposit height (the flow height at the end of the run)"),
}
#: Raster value over the DTM's nodata in the class rasters.
NODATA = 255
#: The files :func:`write_zones` may write into a run's folder.
ZONE_FILES = ("intensity_class.tif", "intensity_class.tif.aux.xml", "intensity_class.qml", "hazard_level.tif",
              "hazard_level.tif.aux.xml", "hazard_level.qml", "zones.gpkg")
NONE_COLOUR = "#ffffff"

#: The built-in table: the Swiss federal recommendations for debris flows (BWW/BRP/BUWAL 1997; README "Intensity
#: and hazard zones" gives the sources and what could not be checked). The file format of ``--table``.
DEFAULT_TABLE_TOML = """\
name = "Swiss federal debris-flow criteria (BWW/BRP/BUWAL 1997)"
source = "BWW, BRP, BUWAL (1997): Empfehlungen zur Berücksichtigung der Hochwassergefahren bei raumwirksamen \
Tätigkeiten, Biel/Bern"
# min_height = 0.05                  # m: where the flow counts as reached; default: the run's arrival threshold

# intensity classes, lowest first: debris flows have no weak intensity in this scheme
[[intensity]]
name = "medium"
colour = "#3d7dd8"
label = "medium intensity: h <= 1 m or v <= 1 m/s"
# no thresholds: every cell the flow reached

[[intensity]]
name = "high"
colour = "#d7301f"
label = "high intensity: h > 1 m and v > 1 m/s"
combine = "all"                     # "all" or "any" of the thresholds below
height = 1.0                        # m, max_flow_height
speed = 1.0                         # m/s, max_flow_speed

[probability]
return_periods = [30, 100, 300]     # years: upper bounds of the classes high, medium, low; above: very low
names = ["high", "medium", "low", "very low"]

# hazard levels, lowest first
[[level]]
name = "residual"
colour = "#fff7bc"
label = "residual hazard (yellow-white): very low probability"
[[level]]
name = "low"
colour = "#ffe100"
label = "low hazard (yellow)"
[[level]]
name = "medium"
colour = "#2c7bb6"
label = "medium hazard (blue)"
[[level]]
name = "high"
colour = "#d7191c"
label = "high hazard (red)"

# for each intensity class, the level in each probability class (high, medium, low, very low)
[matrix]
medium = ["high", "medium", "medium", "residual"]
high = ["high", "high", "high", "residual"]
"""


@dataclass(frozen=True)
class IntensityClass:
    """One intensity class: where ``combine`` (``"any"``/``"all"``) of its ``thresholds`` (variable -> value in the
    variable's unit, see :data:`VARIABLES`) are exceeded; no thresholds: wherever the flow reached."""

    name: str
    colour: str
    thresholds: tuple[tuple[str, float], ...] = ()
    combine: str = "any"
    label: str = ""


@dataclass(frozen=True)
class HazardLevel:
    """One hazard level of the matrix."""

    name: str
    colour: str
    label: str = ""


@dataclass(frozen=True)
class ClassTable:
    """Intensity classes (lowest first), probability classes by return period, hazard levels and their matrix.

    ``matrix[k][j]`` is the index into ``levels`` of intensity class ``k`` in probability class ``j``
    (``j = 0`` the most frequent). ``min_height`` (m) is where the flow counts as reached (None: the run's
    arrival threshold). Build one with :meth:`from_toml`, :meth:`from_mapping` or :func:`default_table`."""

    name: str
    classes: tuple[IntensityClass, ...]
    return_periods: tuple[float, ...] = ()
    probability_names: tuple[str, ...] = ()
    levels: tuple[HazardLevel, ...] = ()
    matrix: tuple[tuple[int, ...], ...] = ()
    min_height: float | None = None
    source: str = ""
    origin: str = "<built-in>"

    @classmethod
    def from_toml(cls, path: str | os.PathLike) -> ClassTable:
        """Read and check a class-table file (the format of :data:`DEFAULT_TABLE_TOML`)."""
        path = Path(path)
        try:
            data = tomllib.loads(path.read_bytes().decode("utf-8"))
        except OSError as exc:
            raise HazardInputError(path, "file", f"cannot read the class table ({exc.strerror or exc})",
                                   "give the path of an existing .toml class table") from None
        except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise HazardInputError(path, "file", f"not valid TOML ({exc})", "fix the syntax (the format is "
                                   "hazard.scene.intensity.DEFAULT_TABLE_TOML, shown in docs/zones.md)") from None
        return cls.from_mapping(data, origin=str(path))

    @classmethod
    def from_mapping(cls, data: dict, *, origin: str = "<table>") -> ClassTable:
        """A table from the mapping a TOML file gives; every problem is reported at once (file, field, fix)."""
        return _parse(data, origin)

    @property
    def has_matrix(self) -> bool:
        return bool(self.levels)

    def probability_class(self, return_period: float) -> int:
        """Index of the probability class of a scenario with ``return_period`` (years): the first class whose
        upper bound it does not exceed; past the last bound, the last class."""
        for j, bound in enumerate(self.return_periods):
            if return_period <= bound:
                return j
        return len(self.return_periods)


def default_table() -> ClassTable:
    """The built-in table, :data:`DEFAULT_TABLE_TOML`."""
    return ClassTable.from_mapping(tomllib.loads(DEFAULT_TABLE_TOML), origin="<built-in>")


def load_table(path: str | os.PathLike | None) -> ClassTable:
    """The table in ``path``, or the built-in one for None."""
    return default_table() if path is None else ClassTable.from_toml(path)


# ------------------------------------------------------------------------------------------------------ parsing
_TOP_KEYS = {"name", "source", "min_height", "intensity", "probability", "level", "matrix"}
_CLASS_KEYS = {"name", "colour", "label", "combine"} | set(VARIABLES)
_COLOUR = re.compile(r"^#[0-9a-fA-F]{6}$")
_FORMAT = "see the class-table format in docs/zones.md (hazard.scene.intensity.DEFAULT_TABLE_TOML)"


def _parse(data: dict, origin: str) -> ClassTable:
    problems: list[HazardInputError] = []

    def bad(where: str, problem: str, fix: str) -> None:
        problems.append(HazardInputError(origin, where, problem, fix))

    for key in data:
        if key not in _TOP_KEYS:
            bad(key, "unknown key", f"{did_you_mean(key, _TOP_KEYS)}use one of {sorted(_TOP_KEYS)}")
    min_height = data.get("min_height")
    if min_height is not None and not _positive(min_height):
        bad("min_height", f"must be a number > 0 (m), got {min_height!r}", "give the flow height (m) from which a "
            "cell counts as reached, e.g. 0.05, or leave it out to use the run's arrival threshold")
        min_height = None
    classes: list[IntensityClass] = []
    raw_classes = _tables(data, "intensity", "intensity classes", "give one [[intensity]] table per class, "
                          "lowest first, each with name, colour and thresholds (" + _FORMAT + ")", bad)
    for where, raw in raw_classes:
        c = _parse_class(raw, where, bad)
        if c is not None:
            classes.append(c)
    names = [c.name for c in classes]
    if len(set(names)) != len(names):
        bad("[[intensity]] name", f"names repeat: {names}", "give each class its own name")
    if len(classes) > 254:
        bad("[[intensity]]", f"{len(classes)} classes", "give at most 254 (the rasters are uint8)")
    _check_monotone(classes, bad)
    return_periods: tuple[float, ...] = ()
    probability_names: tuple[str, ...] = ()
    levels: list[HazardLevel] = []
    matrix: list[tuple[int, ...]] = []
    has_matrix = any(k in data for k in ("probability", "level", "matrix"))
    if has_matrix:
        prob = data.get("probability")
        if not isinstance(prob, dict):
            bad("[probability]", "missing", "give [probability] return_periods = [30, 100, 300] (years) and names")
            prob = {}
        for key in prob:
            if key not in ("return_periods", "names"):
                bad(f"[probability] {key}", "unknown key", "use return_periods and names")
        rp = prob.get("return_periods")
        if (not isinstance(rp, list) or not rp or not all(_positive(t) for t in rp)
                or any(b <= a for a, b in pairwise(rp))):
            bad("[probability] return_periods", f"must be increasing return periods > 0 (years), got {rp!r}",
                "give the upper bounds of the probability classes, most frequent first, e.g. [30, 100, 300]")
        else:
            return_periods = tuple(float(t) for t in rp)
            pn = prob.get("names", [f"T <= {t:g} a" for t in rp] + [f"T > {rp[-1]:g} a"])
            if not (isinstance(pn, list) and len(pn) == len(rp) + 1 and all(isinstance(n, str) and n for n in pn)):
                bad("[probability] names", f"must be {len(rp) + 1} names (one more than return_periods), got "
                    f"{pn!r}", "name each probability class, the last one for return periods beyond the last bound")
            else:
                probability_names = tuple(pn)
        for where, raw in _tables(data, "level", "hazard levels", "give one [[level]] table per hazard level, "
                                  "lowest first, with name and colour", bad):
            for key in raw:
                if key not in ("name", "colour", "label"):
                    bad(f"{where} {key}", "unknown key", "use name, colour and label")
            name, colour = raw.get("name"), raw.get("colour")
            if not _name_ok(name):
                bad(f"{where} name", f"must be a name of letters, digits, spaces, - or _, got {name!r}",
                    "give the level a name, e.g. \"high\"")
                continue
            if not (isinstance(colour, str) and _COLOUR.match(colour)):
                bad(f"{where} colour", f"must be a colour #rrggbb, got {colour!r}", "write e.g. colour = \"#d7191c\"")
                continue
            levels.append(HazardLevel(name, colour.lower(), str(raw.get("label", ""))))
        level_index = {lv.name: i for i, lv in enumerate(levels)}
        if len(level_index) != len(levels):
            bad("[[level]] name", f"names repeat: {[lv.name for lv in levels]}", "give each level its own name")
        raw_matrix = data.get("matrix")
        if not isinstance(raw_matrix, dict):
            bad("[matrix]", "missing", "give one row per intensity class: <class> = [<level per probability class>]")
            raw_matrix = {}
        # a class already reported (a bad colour, a bad threshold) is still a class the matrix may name
        named = {raw.get("name") for _, raw in raw_classes}
        for key in raw_matrix:
            if key not in names and key not in named:
                bad(f"[matrix] {key}", "is not an intensity class", f"{did_you_mean(key, names)}use the names of "
                    f"the [[intensity]] classes: {names}")
        for c in classes:
            row = raw_matrix.get(c.name)
            where = f"[matrix] {c.name}"
            if row is None:
                if raw_matrix:
                    bad(where, "missing", f"give the hazard level of class {c.name!r} in each probability class")
                continue
            if not isinstance(row, list) or (probability_names and len(row) != len(probability_names)):
                bad(where, f"must list {len(probability_names) or 'one'} level name(s), one per probability class "
                    f"{list(probability_names)}, got {row!r}", "give one level name per probability class")
                continue
            unknown = [r for r in row if r not in level_index]
            if unknown:
                bad(where, f"unknown hazard level(s) {unknown}",
                    f"{did_you_mean(str(unknown[0]), level_index)}use the [[level]] names {list(level_index)}")
                continue
            matrix.append(tuple(level_index[r] for r in row))
        if not problems:
            # a stronger class is never a lower hazard, nor a more frequent scenario: the matrix must not fall
            for k in range(len(matrix)):
                for j in range(len(matrix[k])):
                    if k + 1 < len(matrix) and matrix[k + 1][j] < matrix[k][j]:
                        bad(f"[matrix] {classes[k + 1].name}", f"gives a lower level than the weaker class "
                            f"{classes[k].name!r} in probability class {probability_names[j]!r}",
                            "a stronger intensity must give at least the same hazard level")
                    if j + 1 < len(matrix[k]) and matrix[k][j + 1] > matrix[k][j]:
                        bad(f"[matrix] {classes[k].name}", f"rises from probability class {probability_names[j]!r} "
                            f"to the rarer {probability_names[j + 1]!r}",
                            "a rarer scenario must give at most the same hazard level")
    name = data.get("name", "")
    if not isinstance(name, str):
        bad("name", f"must be a string, got {name!r}", 'write name = "..."')
        name = ""
    raise_all(problems)
    return ClassTable(name=name, classes=tuple(classes), return_periods=return_periods,
                      probability_names=probability_names, levels=tuple(levels), matrix=tuple(matrix),
                      min_height=None if min_height is None else float(min_height),
                      source=str(data.get("source", "")), origin=origin)


def _positive(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v) and v > 0


def _name_ok(name) -> bool:
    return isinstance(name, str) and bool(re.fullmatch(r"[\w][\w -]*", name))


def _tables(data: dict, name: str, what: str, fix: str, bad) -> list[tuple[str, dict]]:
    """The ``[[name]]`` tables of a class-table file as ``(where, table)``, ``where`` naming it in messages
    (``[[level]] 2``); none at all, or an entry that is not a table, is reported through ``bad``."""
    raw = data.get(name)
    if not isinstance(raw, list) or not raw:
        bad(f"[[{name}]]", f"no {what}", fix)
        return []
    out = []
    for k, table in enumerate(raw):
        where = f"[[{name}]] {k + 1}"
        if not isinstance(table, dict):
            bad(where, f"must be a table, got {table!r}", _FORMAT)
            continue
        out.append((where, table))
    return out


def _parse_class(raw: dict, where: str, bad) -> IntensityClass | None:
    ok = True
    for key in raw:
        if key not in _CLASS_KEYS:
            bad(f"{where} {key}", "unknown variable or key", f"{did_you_mean(key, _CLASS_KEYS)}use the variables "
                f"{list(VARIABLES)} (thresholds) and name, colour, label, combine")
            ok = False
    name, colour = raw.get("name"), raw.get("colour")
    if not _name_ok(name):
        bad(f"{where} name", f"must be a name of letters, digits, spaces, - or _, got {name!r}",
            "give the class a name, e.g. \"high\"")
        return None
    where = f"[[intensity]] {name}"
    if not (isinstance(colour, str) and _COLOUR.match(colour)):
        bad(f"{where} colour", f"must be a colour #rrggbb, got {colour!r}", "write e.g. colour = \"#d7301f\"")
        ok = False
    combine = raw.get("combine", "any")
    if combine not in ("any", "all"):
        bad(f"{where} combine", f"must be \"any\" or \"all\", got {combine!r}",
            "write combine = \"all\" (every threshold exceeded) or \"any\" (one is enough)")
        ok = False
    thresholds = []
    for var, (_, unit, meaning) in VARIABLES.items():
        if var not in raw:
            continue
        v = raw[var]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            bad(f"{where} {var}", f"must be a number >= 0 ({unit}), got {v!r}", f"give the threshold on the "
                f"{meaning} in {unit}")
            ok = False
            continue
        thresholds.append((var, float(v)))
    if not ok:
        return None
    return IntensityClass(name=name, colour=colour.lower(), thresholds=tuple(thresholds), combine=combine,
                          label=str(raw.get("label", "")))


def _check_monotone(classes: list[IntensityClass], bad) -> None:
    """A higher class must be harder to reach: its threshold on a variable not below a lower class's on the same
    variable (otherwise the order of the table, not the flow, decides)."""
    for lower, upper in pairwise(classes):
        lo, up = dict(lower.thresholds), dict(upper.thresholds)
        if lower.thresholds and not upper.thresholds:
            bad(f"[[intensity]] {upper.name}", f"has no thresholds, above the class {lower.name!r} which has",
                "give the lowest class no thresholds (every reached cell), and each higher class higher ones")
        for var in sorted(set(lo) & set(up)):
            if up[var] < lo[var]:
                bad(f"[[intensity]] {upper.name} {var}", f"non-monotone thresholds: {up[var]:g} below "
                    f"{lo[var]:g} of the lower class {lower.name!r}", "order the classes lowest first, with "
                    "thresholds that do not fall from one class to the next")


# ---------------------------------------------------------------------------------------------- classification
def variables_of(maps) -> dict[str, np.ndarray]:
    """The table's variables from a maps Dataset (or mapping of name -> array), float64 arrays, NaN kept."""
    def get(name):
        return np.asarray(maps[name].values if hasattr(maps[name], "values") else maps[name], dtype=np.float64)

    out = {}
    for var, (layer, _, _) in VARIABLES.items():
        if layer is not None and layer in maps:
            out[var] = get(layer)
    if "height" in out and "speed" in out:
        out["height_speed"] = out["height"] * out["speed"]
    return out


def classify(maps, table: ClassTable, *, min_height: float | None = None) -> np.ndarray:
    """The intensity class of each cell (uint8): 0 where the flow never reached ``max_flow_height >=
    min_height`` (m; default the table's, else 0.05), ``k`` for ``table.classes[k - 1]``, :data:`NODATA` where
    ``max_flow_height`` is NaN (the DTM's nodata)."""
    v = variables_of(maps)
    h = v["height"]
    reach = table.min_height if min_height is None else min_height
    reach = 0.05 if reach is None else reach
    nodata = np.isnan(h)
    reached = np.nan_to_num(h, nan=-np.inf) >= reach
    codes = np.zeros(h.shape, dtype=np.uint8)
    for k, c in enumerate(table.classes, start=1):
        if c.thresholds:
            missing = [var for var, _ in c.thresholds if var not in v]
            if missing:
                raise HazardInputError(table.origin, f"[[intensity]] {c.name}", f"needs the map(s) "
                                       f"{[VARIABLES[m][0] or m for m in missing]}, which these maps lack",
                                       "use a class table on the variables the run wrote")
            with np.errstate(invalid="ignore"):
                tests = [np.nan_to_num(v[var], nan=-np.inf) > t for var, t in c.thresholds]
            hit = np.logical_and.reduce(tests) if c.combine == "all" else np.logical_or.reduce(tests)
            hit &= reached
        else:
            hit = reached
        codes[hit] = k
    codes[nodata] = NODATA
    return codes


def hazard_levels(intensity: list[np.ndarray] | np.ndarray, return_periods, table: ClassTable) -> np.ndarray:
    """The hazard level of each cell (uint8: 0 none, ``k`` for ``table.levels[k - 1]``, :data:`NODATA`) from one
    or more intensity maps (:func:`classify`) of scenarios with ``return_periods`` (years), through the table's
    matrix; of several scenarios each cell keeps the highest level."""
    if not table.has_matrix:
        raise HazardInputError(table.origin, "[matrix]", "this class table has no hazard matrix",
                               "add [probability], [[level]] and [matrix] (see the built-in table in docs/zones.md)")
    maps = [intensity] if isinstance(intensity, np.ndarray) else list(intensity)
    periods = [return_periods] if np.ndim(return_periods) == 0 else list(return_periods)
    if len(maps) != len(periods):
        raise ValueError(f"{len(maps)} intensity maps but {len(periods)} return periods")
    # lookup[k] = level code of intensity code k in this scenario's column (code 0: no flow, no level)
    out = np.zeros(maps[0].shape, dtype=np.uint8)
    nodata = np.zeros(maps[0].shape, dtype=bool)
    for codes, t in zip(maps, periods, strict=True):
        j = table.probability_class(float(t))
        lookup = np.zeros(256, dtype=np.uint8)
        for k, row in enumerate(table.matrix, start=1):
            lookup[k] = row[j] + 1
        out = np.maximum(out, lookup[codes])
        nodata |= codes == NODATA
    out[nodata] = NODATA
    return out


def class_areas(codes: np.ndarray, names, cell_m2: float) -> dict[str, float]:
    """Area (m²) of each class ``names[k - 1]`` in ``codes``, one cell being ``cell_m2`` m²."""
    counts = np.bincount(codes.ravel(), minlength=256)
    return {name: float(counts[k] * cell_m2) for k, name in enumerate(names, start=1)}


def class_polygons(codes: np.ndarray, names, transform, crs, *, what: str = "class"):
    """One dissolved (multi)polygon per class present in ``codes`` (uint8 on a grid with the affine
    ``transform``): a GeoDataFrame with ``code``, ``name`` (``what``), ``area_m2`` and ``cells``. Polygons follow
    the cell edges, so each area equals the class's cell count times the cell area."""
    import geopandas as gpd
    import rasterio.features
    import shapely

    rows = {"code": [], what: [], "area_m2": [], "cells": []}
    geoms = []
    cell = abs(transform.a * transform.e - transform.b * transform.d)
    for k, name in enumerate(names, start=1):
        mask = codes == k
        n = int(mask.sum())
        if n == 0:
            continue
        parts = [shapely.geometry.shape(g) for g, _ in
                 rasterio.features.shapes(mask.astype(np.uint8), mask=mask, transform=transform)]
        geom = shapely.union_all(parts)
        rows["code"].append(k)
        rows[what].append(name)
        rows["area_m2"].append(n * cell)
        rows["cells"].append(n)
        geoms.append(shapely.geometry.MultiPolygon([geom]) if geom.geom_type == "Polygon" else geom)
    return gpd.GeoDataFrame(rows, geometry=geoms, crs=crs)


def colour_table(colours) -> dict[int, tuple[int, int, int, int]]:
    """A GDAL colour table: 0 white (not reached), ``k`` the ``k``-th colour, :data:`NODATA` black (the raster's
    nodata value, so not drawn). A GeoTIFF palette stores no alpha: to see the map under class 0, untick it in
    QGIS's paletted legend."""
    table = {0: (255, 255, 255, 0), NODATA: (0, 0, 0, 0)}
    for k, c in enumerate(colours, start=1):
        table[k] = (int(c[1:3], 16), int(c[3:5], 16), int(c[5:7], 16), 255)
    return table


def write_class_raster(path, codes: np.ndarray, transform, crs, names, colours, description: str) -> list[str]:
    """``codes`` as a uint8 GeoTIFF with a colour table (QGIS opens it as paletted classes), the band
    ``description`` and the class names as GDAL category names (``<path>.aux.xml``, which GDAL and QGIS read
    with the file); returns the file names written."""
    import rasterio

    path = Path(path)
    with rasterio.open(path, "w", driver="GTiff", width=codes.shape[1], height=codes.shape[0], count=1,
                       dtype="uint8", crs=crs, transform=transform, nodata=NODATA, compress="deflate") as dst:
        dst.write(codes, 1)
        dst.write_colormap(1, colour_table(colours))
        dst.set_band_description(1, description)
    # rasterio writes no category names; GDAL keeps them for a GeoTIFF in its PAM side file, in this form. The
    # band metadata class_k = name goes there too: reading it back through GDAL shows that GDAL took the file.
    categories = ["none", *names] + [""] * (NODATA - len(names) - 1) + ["nodata"]
    from xml.sax.saxutils import escape, quoteattr

    items = "".join(f"      <MDI key={quoteattr(f'class_{k}')}>{escape(n)}</MDI>\n"
                    for k, n in enumerate(["none", *names]))
    xml = ("<PAMDataset>\n  <PAMRasterBand band=\"1\">\n    <Metadata>\n" + items + "    </Metadata>\n"
           "    <CategoryNames>\n" + "".join(f"      <Category>{escape(c)}</Category>\n" for c in categories)
           + "    </CategoryNames>\n  </PAMRasterBand>\n</PAMDataset>\n")
    Path(str(path) + ".aux.xml").write_text(xml)
    qml = path.with_suffix(".qml")
    qml.write_text(class_raster_style(names, colours))
    return [path.name, path.name + ".aux.xml", qml.name]


def flag_variable(codes: np.ndarray, template, names, what: str, table: ClassTable):
    """``codes`` as a CF flag variable on ``template``'s grid (a map DataArray with its CRS): ``flag_values``
    0..n and 255, ``flag_meanings`` their names (spaces as underscores)."""
    import xarray as xr

    meanings = ["none", *[n.replace(" ", "_") for n in names], "nodata"]
    values = np.array([*range(len(names) + 1), NODATA], dtype=np.uint8)
    attrs = {"long_name": f"{what} ({table.name})" if table.name else what, "units": "1",
             "flag_values": values, "flag_meanings": " ".join(meanings), "class_table": table.origin}
    if "grid_mapping" in template.attrs:
        attrs["grid_mapping"] = template.attrs["grid_mapping"]
    return xr.DataArray(codes, dims=template.dims, coords=template.coords, attrs=attrs)


# ----------------------------------------------------------------------------------------------------- results
@dataclass
class Zones:
    """Intensity classes (and hazard levels) of one set of maps.

    intensity : uint8 array of class codes (:func:`classify`); hazard : of level codes, or None.
    summary : the ``zones`` entry of ``summary.json`` (table, areas per class and level, m²).
    """

    table: ClassTable
    intensity: np.ndarray
    hazard: np.ndarray | None = None
    return_periods: tuple[float, ...] = ()
    summary: dict = field(default_factory=dict)


def zones_of(maps, table: ClassTable | None = None, *, return_period: float | None = None,
             min_height: float | None = None) -> Zones:
    """Intensity classes of ``maps`` (a Dataset of hazard maps with its CRS, e.g. ``HazardResult.maps``), and with
    ``return_period`` (years) the hazard levels of that scenario. ``min_height`` (m) overrides the table's;
    without either, the maps' ``arrival_threshold_m`` attribute (the run's arrival threshold) is used."""
    table = default_table() if table is None else table
    if return_period is not None and not _positive(return_period):
        raise HazardInputError("<zones>", "return_period", f"must be a number > 0 (years), got {return_period!r}",
                               "give the scenario's return period in years, e.g. 100")
    if min_height is None and table.min_height is None:
        min_height = float(getattr(maps, "attrs", {}).get("arrival_threshold_m", 0.05))
    codes = classify(maps, table, min_height=min_height)
    hazard = None
    periods: tuple[float, ...] = ()
    if return_period is not None:
        hazard = hazard_levels(codes, return_period, table)
        periods = (float(return_period),)
    z = Zones(table, codes, hazard, periods)
    z.summary = _summary(z, maps, min_height if min_height is not None else table.min_height)
    return z


def combine(zones: list[Zones], return_periods) -> Zones:
    """The hazard levels of several scenarios (each :class:`Zones` of one run on the same grid, with its return
    period in years): each cell keeps the highest level; the intensity kept is the highest class."""
    table = zones[0].table
    hazard = hazard_levels([z.intensity for z in zones], return_periods, table)
    inten = np.max(np.stack([np.where(z.intensity == NODATA, 0, z.intensity) for z in zones]), axis=0)
    inten[hazard == NODATA] = NODATA
    z = Zones(table, inten.astype(np.uint8), hazard, tuple(float(t) for t in return_periods))
    z.summary = dict(zones[0].summary)
    return z


def cell_area(maps) -> float:
    """The area (m²) of one cell of ``maps`` (a Dataset with its CRS and transform)."""
    t = maps.rio.transform()
    return abs(t.a * t.e - t.b * t.d)


def _summary(z: Zones, maps, min_height) -> dict:
    t = z.table
    cell = cell_area(maps)
    out = {"table": t.name, "table_file": t.origin, "source": t.source, "min_height_m": min_height,
           "rule": "a class holds where the values lie strictly above its thresholds; the highest class that "
                   "holds wins",
           "intensity_area_m2": class_areas(z.intensity, [c.name for c in t.classes], cell)}
    if z.hazard is not None:
        out["return_periods_a"] = list(z.return_periods)
        out["probability_classes"] = [t.probability_names[t.probability_class(p)] for p in z.return_periods]
        out["hazard_area_m2"] = class_areas(z.hazard, [lv.name for lv in t.levels], cell)
    return out


def format_areas(summary: dict) -> str:
    """The lines the command line prints: the area of each class and level."""
    lines = [f"  intensity ({summary['table'] or summary['table_file']}):"]
    lines += [f"    {name:<12} {area:>12,.0f} m²" for name, area in summary["intensity_area_m2"].items()]
    if "hazard_area_m2" in summary:
        periods = ", ".join(f"{p:g} a ({c})" for p, c in zip(summary["return_periods_a"],
                                                             summary["probability_classes"], strict=True))
        lines.append(f"  hazard level (return period {periods}):")
        lines += [f"    {name:<12} {area:>12,.0f} m²" for name, area in summary["hazard_area_m2"].items()]
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------------------ writing
def zone_files(z: Zones, maps, folder: Path) -> list[str]:
    """Write the class rasters and ``zones.gpkg`` of ``z`` (on the grid of ``maps``) into ``folder``; returns the
    names written."""
    t = z.table
    transform = maps.rio.transform()
    crs = maps.rio.crs
    names = [c.name for c in t.classes]
    files = write_class_raster(folder / "intensity_class.tif", z.intensity, transform, crs, names,
                               [c.colour for c in t.classes], f"intensity class ({t.name})")
    polys = class_polygons(z.intensity, names, transform, crs, what="intensity")
    polys["colour"] = [t.classes[k - 1].colour for k in polys["code"]]
    polys.to_file(folder / "zones.gpkg", layer="intensity")
    styled = {"intensity": "intensity"}
    if z.hazard is not None:
        levels = [lv.name for lv in t.levels]
        files += write_class_raster(folder / "hazard_level.tif", z.hazard, transform, crs, levels,
                                    [lv.colour for lv in t.levels], f"hazard level ({t.name})")
        hp = class_polygons(z.hazard, levels, transform, crs, what="hazard")
        hp["colour"] = [t.levels[k - 1].colour for k in hp["code"]]
        hp.to_file(folder / "zones.gpkg", layer="hazard")
        styled["hazard"] = "hazard"
    style_zones(folder / "zones.gpkg", t, styled)
    files.append("zones.gpkg")
    return files


def add_flag_variables(maps, z: Zones):
    """``maps`` with ``intensity_class`` (and ``hazard_level``) as CF flag variables."""
    t = z.table
    template = maps["max_flow_height"]
    out = maps.assign(intensity_class=flag_variable(z.intensity, template, [c.name for c in t.classes],
                                                    "intensity class", t))
    if z.hazard is not None:
        out = out.assign(hazard_level=flag_variable(z.hazard, template, [lv.name for lv in t.levels],
                                                    "hazard level", t))
    return out


__all__ = ["VARIABLES", "NODATA", "DEFAULT_TABLE_TOML", "ClassTable", "HazardLevel", "IntensityClass", "Zones",
           "add_flag_variables", "cell_area", "class_areas", "class_polygons", "classify", "colour_table", "combine",
           "default_table", "format_areas", "hazard_levels", "load_table", "variables_of", "write_class_raster",
           "zone_files", "zones_of"]
