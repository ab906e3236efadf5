"""The scene file's keys: one dataclass per section, each field a key with its default, unit, meaning and kind
(its metadata: the one table of every key), the sections' names and which are optional, the keys a scene may
name without its section, and the Markdown reference table docs/scenes.md carries (:func:`reference_table`;
``python -m hazard.scene --readme`` rewrites it)."""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field, fields
from pathlib import Path

import debrisflow

from ..common.errors import HazardInputError
from ..common.names import did_you_mean

MODELS = ("auto", "1P", "1P+pwp", "2P", "2P+pwp")


#: The basal laws' names and aliases, from the core's table (``debrisflow.rheology.LAWS``).
LAWS = tuple(name for law in debrisflow.rheology.LAWS for name in law.names)


def _key(default, unit: str, doc: str, kind: str, *, required: bool = False):
    """A scene key: its default, unit, meaning and kind (how it is checked)."""
    return field(default=default, metadata={"unit": unit, "doc": doc, "kind": kind, "required": required})


@dataclass(frozen=True, kw_only=True)
class DtmSection:
    """``[dtm]``: the terrain."""

    path: object = _key(None, "-", "DTM raster (GeoTIFF, ESRI ASCII grid with .prj, any GDAL raster), projected CRS "
                        "in metres; nodata cells are holes. In Python also an `xarray.DataArray` with a CRS",
                        "raster", required=True)


@dataclass(frozen=True, kw_only=True)
class ReleaseSection:
    """``[release]``: where the flow starts, and how thick (bed-normal, m)."""

    path: object = _key(None, "-", "release polygons (GPKG, SHP, GeoJSON); in Python also a `GeoDataFrame`. "
                        "Not needed with `thickness_raster`", "vector")
    layer: str | None = _key(None, "-", "layer name in a multi-layer file (GPKG)", "str")
    thickness: float | None = _key(None, "m", "one bed-normal release thickness for every polygon, > 0", "pos")
    thickness_attribute: str | None = _key(None, "-", "polygon attribute holding each polygon's thickness (m); "
                                           "instead of `thickness`", "str")
    thickness_raster: object = _key(None, "-", "raster of bed-normal release thickness (m, >= 0; nodata = 0) "
                                    "instead of polygons; reprojected onto the DTM grid if needed", "raster")
    pore_pressure_ratio: float = _key(0.0, "-", "initial basal pore-pressure ratio Ru = Δpb/(ρ' g h) (docs/model.md §1, "
                                      "§5), 0..1.5; > 0 needs a `[pore_pressure]` section", "nonneg")
    pore_pressure_ratio_attribute: str | None = _key(None, "-", "polygon attribute with each polygon's Ru "
                                                     "(overrides `pore_pressure_ratio` there)", "str")
    friction_angle_attribute: str | None = _key(None, "-", "polygon attribute with each release area's basal "
                                                "friction angle (degrees; overrides `[material] friction_angle` "
                                                "for the nodes seeded there)", "str")
    turbulence_attribute: str | None = _key(None, "-", "polygon attribute with each release area's Voellmy "
                                            "turbulence ξ (m/s²; overrides `[material] turbulence` there)", "str")


#: Scene defaults of basal-law parameters (the core has none); left out for a law that does not take them.
LAW_PARAMETER_DEFAULTS = {"friction_angle": 20.0}


def _law_parameter_kind(p) -> str:
    """The scene-key kind that checks a core :class:`debrisflow.rheology.Parameter`'s range."""
    ranges = {(0.0, 90.0, True, True): "angle", (0.0, math.inf, True, True): "pos",
              (0.0, math.inf, True, False): "pos", (0.0, math.inf, False, True): "nonneg"}
    kind = ranges.get((p.low, p.high, p.low_open, p.high_open))
    if kind is None:
        raise ImportError(f"basal-law parameter {p.name!r} has a range {p.range_text} no scene-key kind checks")
    return kind


def _law_parameter_keys(annotations: dict) -> dict:
    """The ``[material]`` keys of every basal-law parameter (``debrisflow.rheology.PARAMETERS``): added to
    ``annotations`` and returned as the class attributes that carry their defaults and metadata."""
    out = {}
    for p in debrisflow.rheology.PARAMETERS:
        users = ", ".join(n for law in debrisflow.rheology.LAWS if p in law.parameters for n in law.names)
        limits = p.range_text if math.isinf(p.high) else f"in {p.range_text}"
        doc = f"{p.meaning} {p.symbol} ({users}), {limits}" + (f"; {p.note}" if p.note else "")
        annotations[p.name] = "float | None"
        out[p.name] = _key(LAW_PARAMETER_DEFAULTS.get(p.name), p.unit, doc, _law_parameter_kind(p))
    return out


@dataclass(frozen=True, kw_only=True)
class MaterialSection:
    """``[material]``: the flowing mixture and its basal law (docs/model.md §1, §4)."""

    law: str = _key("voellmy", "-", "basal law: " + ", ".join(LAWS), "law")
    density: float = _key(2000.0, "kg/m³", "mixture density ρ", "pos")
    porosity: float | None = _key(None, "-", "porosity n (fluid volume fraction) of the saturated mixture, 0..1; "
                                  "needed with `[pore_pressure]`", "fraction")
    fluid_density: float = _key(1000.0, "kg/m³", "pore-fluid density ρw", "pos")
    locals().update(_law_parameter_keys(__annotations__))  # the basal laws' parameters, from the core's table
    min_porosity: float = _key(0.0, "-", "two-phase model: n_min, the tightest packing; fluid lost below it leaves "
                               "the upper layer unsaturated (docs/model.md §6), 0 <= n_min < porosity", "fraction0")
    residual_saturation: float = _key(0.0, "-", "two-phase model: saturation Sr of the unsaturated upper layer, "
                                      "0..1", "fraction0")


@dataclass(frozen=True, kw_only=True)
class PorePressureSection:
    """``[pore_pressure]``: the pore-pressure columns (docs/model.md §4, §5); the section's presence turns them on."""

    points: int = _key(11, "-", "finite-difference points along depth, 3..1001", "int")
    hydraulic_conductivity: float | None = _key(None, "m/s", "Darcy hydraulic conductivity k", "pos")
    terminal_velocity: float | None = _key(None, "m/s", "Anderson–Jackson terminal velocity VT (with `exponent`)",
                                           "pos")
    exponent: float | None = _key(None, "-", "Anderson–Jackson exponent m", "nonneg")
    stiffness: float | None = _key(None, "Pa", "Young's modulus E (with `poisson_ratio`)", "pos")
    poisson_ratio: float | None = _key(None, "-", "Poisson's ratio ν, 0..0.5", "nonneg")
    oedometer_modulus: float | None = _key(None, "Pa", "oedometer modulus Kv, instead of E and ν", "pos")
    consolidation_coefficient: float | None = _key(None, "m²/s", "consolidation coefficient cv; overrides the value "
                                                   "from the modulus and the drag law", "pos")


@dataclass(frozen=True, kw_only=True)
class ScreensSection:
    """``[screens]``: drainage screens, permeable patches of the bed (docs/model.md §6). They drain the pore pressure,
    so a scene with screens needs a ``[pore_pressure]`` section."""

    path: object = _key(None, "-", "screen polygons; in Python also a `GeoDataFrame`. Screens drain the pore "
                        "pressure: the scene needs a `[pore_pressure]` section", "vector", required=True)
    layer: str | None = _key(None, "-", "layer name in a multi-layer file", "str")
    permeability_attribute: str | None = _key(None, "-", "polygon attribute with each screen's hydraulic "
                                              "conductivity k_s (m/s, >= 0; screen and filter cake). With a filter "
                                              "thickness the screens drain through it (docs/model.md §6); without "
                                              "one they drain ideally and k_s is only recorded", "str")
    conductivity: float | None = _key(None, "m/s", "one k_s for every screen instead of `permeability_attribute` "
                                      "(0 closes them); needs a filter thickness", "nonneg")
    filter_thickness: float | None = _key(None, "m", "thickness d_s of screen and filter cake that k_s acts over: "
                                          "the screen passes q = f (k_s / d_s) pw,b / (ρw g) (docs/model.md §6)",
                                          "pos")
    filter_thickness_attribute: str | None = _key(None, "-", "polygon attribute with each screen's d_s (m), "
                                                  "instead of `filter_thickness`", "str")
    open_fraction: float | None = _key(None, "-", "open-area fraction f of every screen, 0 < f <= 1 (default 1); "
                                       "below 1 it needs a conductivity and a filter thickness", "fraction1")
    open_fraction_attribute: str | None = _key(None, "-", "polygon attribute with each screen's f, instead of "
                                               "`open_fraction`", "str")
    clogging_depth: float | None = _key(None, "m", "clogging law: each screen's open fraction falls as f exp(-V / "
                                        "(A L_c)) with the water V (m³) it has drained, A its area, L_c this depth "
                                        "(docs/model.md §6.1); default: the screens do not clog. Needs a "
                                        "conductivity and a filter thickness", "pos")
    clogging_depth_attribute: str | None = _key(None, "-", "polygon attribute with each screen's L_c (m), instead "
                                                "of `clogging_depth`", "str")


@dataclass(frozen=True, kw_only=True)
class InflowSection:
    """``[inflow]``: inflow hydrographs, material fed in across lines while the run goes on
    (:mod:`hazard.inputs.inflow`, docs/model.md §4.6). Every line (or point) of the layer takes the section's
    hydrograph."""

    path: object = _key(None, "-", "entry lines drawn across the channel (straight; their length is the section "
                        "width), or points with `width`; in Python also a `GeoDataFrame`", "vector", required=True)
    layer: str | None = _key(None, "-", "layer name in a multi-layer file", "str")
    width: float | None = _key(None, "m", "section width for point features: the entry line is this wide, across "
                               "the bed's fall line at the point", "pos")
    hydrograph: object = _key(None, "-", "CSV file of the discharge series: a header, then time (s) and discharge "
                              "(m³/s) per row; linear in between", "file")
    discharge: tuple | None = _key(None, "s, m³/s", "the discharge series inline, `[[t, Q], ...]`, instead of "
                                   "`hydrograph`", "pairs")
    volume: float | None = _key(None, "m³", "design event volume V (with `peak_discharge`), instead of a series",
                                "pos")
    peak_discharge: float | None = _key(None, "m³/s", "design event peak discharge Qp (with `volume`)", "pos")
    shape: str = _key("triangular", "-", "design event shape: triangular (0 to Qp at `rise_time`, 0 at 2 V / Qp) "
                      "or rectangular (Qp over V / Qp)", "str")
    rise_time: float | None = _key(None, "s", "time to the triangular event's peak; default a quarter of its "
                                   "duration 2 V / Qp", "pos")
    start: float = _key(0.0, "s", "time the design event starts", "nonneg")
    solid_fraction: float | None = _key(None, "-", "solid volume fraction of the inflow (two-phase levels); "
                                        "default 1 - [material] porosity", "fraction")
    initial_ratio: float | None = _key(None, "-", "pore-pressure ratio Ru of the inflow's columns, 0..1.5; default "
                                       "the release's `pore_pressure_ratio`", "nonneg")


@dataclass(frozen=True, kw_only=True)
class DamsSection:
    """``[dams]``: dams and walls, lines whose crest raises the bed the flow runs on (:mod:`hazard.inputs.dams`)."""

    path: object = _key(None, "-", "dam or wall lines (2-D, or 3-D with the crest elevation as Z); in Python also "
                        "a `GeoDataFrame`. The bed under each line is raised to its crest, flanks at `slope`",
                        "vector", required=True)
    layer: str | None = _key(None, "-", "layer name in a multi-layer file", "str")
    height: float | None = _key(None, "m", "crest height above the ground along the line, one for every line, > 0 "
                                "(else `height_attribute`, else the lines' Z as crest elevation)", "pos")
    height_attribute: str | None = _key(None, "-", "line attribute with each dam's crest height above the ground "
                                        "(m); instead of `height`", "str")
    slope: float = _key(60.0, "°", "slope of the dam's flanks, 0..90 (bed = crest - d tan(slope) at plan distance "
                        "d beyond the crest)", "angle")
    slope_attribute: str | None = _key(None, "-", "line attribute with each dam's flank slope (degrees, 0..90; "
                                       "overrides `slope` there)", "str")
    crest_width: float = _key(0.0, "m", "plan width of the flat crest; widened to the DTM cell's diagonal if "
                              "narrower, so the grid holds the crest", "nonneg")
    name_attribute: str | None = _key(None, "-", "attribute with each line's name (default: dam_1, ...)", "str")


@dataclass(frozen=True, kw_only=True)
class ResistanceSection:
    """``[resistance]``: resistance areas, polygons whose obstacles (forest, buildings) add a drag
    ``τ_res = ½ ρ c_res |v| v min(h, h_eff)`` (:mod:`hazard.inputs.resistance`, docs/model.md §4.5)."""

    path: object = _key(None, "-", "resistance polygons (forest, buildings); in Python also a `GeoDataFrame`",
                        "vector", required=True)
    layer: str | None = _key(None, "-", "layer name in a multi-layer file", "str")
    coefficient: float = _key(0.02, "1/m", "drag coefficient per area c_res, >= 0, for every polygon (for stems "
                              "C_d × diameter / spacing²); the default is AvaFrame's com1DFA cResH = 0.01, whose "
                              "form has no ½", "nonneg")
    coefficient_attribute: str | None = _key(None, "-", "polygon attribute with each area's c_res (1/m, >= 0); "
                                             "overrides `coefficient`", "str")
    effective_height: float | None = _key(None, "m", "height h_eff the obstacles reach: the drag acts on min(h, "
                                          "h_eff) of the flow; unset: on the whole flow height", "pos")
    name_attribute: str | None = _key(None, "-", "attribute with each polygon's name (default: resistance_1, ...)",
                                      "str")


@dataclass(frozen=True, kw_only=True)
class ErosionSection:
    """``[erosion]``: the erodible bed, Hungr's law (docs/model.md §7)."""

    path: object = _key(None, "-", "polygons of erodible bed; in Python also a `GeoDataFrame`", "vector")
    layer: str | None = _key(None, "-", "layer name in a multi-layer file", "str")
    raster: object = _key(None, "-", "raster of erodible depth (m) instead of polygons", "raster")
    depth: float | None = _key(None, "m", "erodible depth inside every polygon, > 0", "pos")
    depth_attribute: str | None = _key(None, "-", "polygon attribute with each polygon's erodible depth (m)", "str")
    rate: float = _key(0.0, "1/m", "growth rate Es = ln(Vf/V0)/l", "nonneg")


@dataclass(frozen=True, kw_only=True)
class CheckpointsSection:
    """``[checkpoints]``: lines across the path where discharge and passed volume are recorded (docs/model.md §9)."""

    path: object = _key(None, "-", "polylines across the path; in Python also a `GeoDataFrame`", "vector",
                        required=True)
    layer: str | None = _key(None, "-", "layer name in a multi-layer file", "str")
    name_attribute: str | None = _key(None, "-", "attribute with each line's name (default: checkpoint_1, ...)",
                                      "str")


@dataclass(frozen=True, kw_only=True)
class PathSection:
    """``[path]``: the flow path line, from the release down to the runout zone."""

    path: object = _key(None, "-", "one polyline (the first feature is used); in Python also a `GeoDataFrame`",
                        "vector", required=True)
    layer: str | None = _key(None, "-", "layer name in a multi-layer file", "str")


@dataclass(frozen=True, kw_only=True)
class RunSection:
    """``[run]``: how long and how fine."""

    end_time: float = _key(300.0, "s", "simulated time at which the run ends (earlier if the flow comes to rest)",
                           "pos")
    node_spacing: float | None = _key(None, "m", "spacing of the release's node lattice; default the DTM cell size",
                                      "pos")
    model: str = _key("auto", "-", "model level (docs/model.md §2): " + ", ".join(MODELS) + "; auto picks from the "
                      "inputs", "model")
    cfl: float = _key(debrisflow.Numerics.cfl, "-", "Courant number of the time step, 0..0.5", "pos")
    min_smoothing_ratio: float = _key(debrisflow.Numerics.min_smoothing_ratio, "-", "floor on the smoothing length as a fraction of the release's "
                                      "median, 0..1: higher takes fewer steps in deep piles and smooths them more "
                                      "(docs/model.md §8.4)", "pos")
    arrival_threshold: float = _key(0.05, "m", "flow height that defines the arrival time", "pos")
    observe_interval: float = _key(0.5, "s", "simulated time between observations of the nodes (checkpoint "
                                   "discharge, progress)", "pos")
    stop_at_rest: bool = _key(True, "-", "end the run once every node is at rest", "bool")
    kinetic_energy_fraction: float = _key(0.0, "-", "end the run when the kinetic energy has fallen below this "
                                          "fraction of its peak (0: off)", "fraction0")


@dataclass(frozen=True, kw_only=True)
class OutputSection:
    """``[output]``: what is written where."""

    dir: object = _key("hazard-out", "-", "output folder (`debrisflow run --out` overrides it)", "dir")
    snapshot_times: tuple = _key((), "s", "times of flow-height/speed rasters written to `snapshots.nc`", "times")
    geotiff: bool = _key(True, "-", "also write one GeoTIFF per map", "bool")
    quicklook: bool = _key(True, "-", "also write `quicklook.png`", "bool")


@dataclass(frozen=True, kw_only=True)
class ZonesSection:
    """``[zones]``: intensity classes and hazard levels of the run's maps (:mod:`hazard.scene.intensity`); the section's
    presence turns them on."""

    table: object = _key(None, "-", "class table (TOML: intensity classes, probability classes, hazard levels and "
                         "their matrix; format in docs/zones.md); unset: the built-in Swiss debris-flow table "
                         "(BWW/BRP/BUWAL 1997)", "file")
    return_period: float | None = _key(None, "a", "return period of this scenario in years, > 0: adds the hazard "
                                       "levels through the table's matrix; unset: intensity classes only", "pos")


SECTIONS = {
    "dtm": DtmSection, "release": ReleaseSection, "inflow": InflowSection, "material": MaterialSection,
    "pore_pressure": PorePressureSection,
    "screens": ScreensSection, "dams": DamsSection, "resistance": ResistanceSection, "erosion": ErosionSection,
    "checkpoints": CheckpointsSection,
    "path": PathSection, "run": RunSection, "output": OutputSection, "zones": ZonesSection,
}


OPTIONAL_SECTIONS = ("inflow", "pore_pressure", "screens", "dams", "resistance", "erosion", "checkpoints", "path",
                     "zones")


#: Optional sections added after scene hashes were first recorded: when absent they stay out of :meth:`Scene.hash`,
#: so a scene without them keeps the hash it had (README's demo hash, stored ensemble results).
LATER_SECTIONS = ("dams", "resistance", "zones", "inflow")


#: Keys added to a section after scene hashes were first recorded, with their defaults: at the default they stay
#: out of :meth:`Scene.hash` for the same reason.
LATER_KEYS = {("run", "min_smoothing_ratio"): 0.25}
LATER_KEYS.update({("screens", k): None for k in ("conductivity", "filter_thickness", "filter_thickness_attribute",
                                                  "open_fraction", "open_fraction_attribute", "clogging_depth",
                                                  "clogging_depth_attribute")})
#: Basal-law parameters the scene hash has held from the start; any other (a law added later) stays out of it
#: while unset, so adding a law to the core keeps every scene's hash.
_HASHED_LAW_PARAMETERS = ("friction_angle", "turbulence", "viscosity", "yield_stress")
LATER_KEYS.update({("material", p.name): None for p in debrisflow.rheology.PARAMETERS
                   if p.name not in _HASHED_LAW_PARAMETERS})


TOP_LEVEL_KEYS = {"title": "a title for the run, written into the outputs"}


def _unique_parameter_names() -> dict[str, str]:
    """Key names that occur in one section only (``friction_angle`` -> ``material``), for :meth:`Scene.replace`."""
    owners: dict[str, list[str]] = {}
    for sec, cls in SECTIONS.items():
        for f in fields(cls):
            owners.setdefault(f.name, []).append(sec)
    return {k: v[0] for k, v in owners.items() if len(v) == 1 and k not in SECTIONS}


UNIQUE_KEYS = _unique_parameter_names()


#: Keys that exclude each other: (one value, per-feature attribute); :meth:`Scene.replace` setting one clears the
#: other.
EXCLUSIVE_KEYS = {"release": (("thickness", "thickness_attribute"),), "erosion": (("depth", "depth_attribute"),),
                  "dams": (("height", "height_attribute"),),
                  "resistance": (("coefficient", "coefficient_attribute"),),
                  "screens": (("conductivity", "permeability_attribute"),
                              ("filter_thickness", "filter_thickness_attribute"),
                              ("open_fraction", "open_fraction_attribute"),
                              ("clogging_depth", "clogging_depth_attribute"))}


def key_owner(key: str) -> tuple[str | None, str]:
    if key in UNIQUE_KEYS:
        return UNIQUE_KEYS[key], key
    for section in sorted(SECTIONS, key=len, reverse=True):
        prefix = section + "_"
        if key.startswith(prefix) and key[len(prefix):] in {f.name for f in fields(SECTIONS[section])}:
            return section, key[len(prefix):]
    return None, key


def owner_or_error(key: str, source) -> tuple[str, str]:
    """The section and key a flat keyword names (:func:`key_owner`), or the error naming it."""
    section, name = key_owner(key)
    if section is None:
        flat = list(SECTIONS) + list(UNIQUE_KEYS) + [f"{sec}_{f.name}" for sec, cls in SECTIONS.items()
                                                    for f in fields(cls)]
        raise HazardInputError(source, key, "no such scene key", f"{did_you_mean(key, flat)}use a section name, "
                               "<section>_<key> or a key listed in docs/scenes.md")
    return section, name


def number(value) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        try:
            import numpy as np

            if isinstance(value, np.number):
                return float(value)
        except ImportError:  # pragma: no cover
            pass
        return None
    return float(value)


def canonical(value):
    """A key's value as the scene's hash reads it (and the key table prints its default): tuples as lists, paths
    as strings, every number but an int as a float, so that ``30.0`` and ``np.float64(30)`` hash alike."""
    if isinstance(value, tuple):
        return [canonical(v) for v in value]
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    n = number(value)
    if n is not None and not isinstance(value, int):
        return n
    return value


def reference_table() -> str:
    """The scene-file reference as a Markdown table (section, key, unit, default, meaning)."""
    rows = ["| section | key | unit | default | meaning |", "|---|---|---|---|---|"]
    for key, doc in TOP_LEVEL_KEYS.items():
        rows.append(f"| (top) | `{key}` | - | \"\" | {doc} |")
    for name, cls in SECTIONS.items():
        for f in fields(cls):
            md = f.metadata
            default = "required" if md["required"] else ("—" if f.default is None else
                                                          json.dumps(canonical(f.default), ensure_ascii=False))
            rows.append(f"| `[{name}]` | `{f.name}` | {md['unit']} | {default} | {md['doc']} |")
    return "\n".join(rows)


README_START = "<!-- scene-keys:start (generated: python -m hazard.scene --docs) -->"


README_END = "<!-- scene-keys:end -->"


def update_readme(path: str | os.PathLike) -> bool:
    """Rewrite the scene-key table between the markers of docs/scenes.md from :func:`reference_table`; True if changed."""
    path = Path(path)
    text = path.read_text()
    start = text.index(README_START) + len(README_START)
    end = text.index(README_END)
    new = text[:start] + "\n" + reference_table() + "\n" + text[end:]
    if new != text:
        path.write_text(new)
    return new != text


__all__ = ["EXCLUSIVE_KEYS", "LAW_PARAMETER_DEFAULTS", "LATER_KEYS", "LATER_SECTIONS", "LAWS", "MODELS", "OPTIONAL_SECTIONS", "README_END",
           "README_START", "SECTIONS", "TOP_LEVEL_KEYS", "UNIQUE_KEYS", "CheckpointsSection", "DamsSection",
           "DtmSection", "ErosionSection", "InflowSection", "MaterialSection", "OutputSection", "PathSection",
           "PorePressureSection", "ReleaseSection", "ResistanceSection", "RunSection", "ScreensSection",
           "ZonesSection", "canonical", "key_owner", "number", "owner_or_error", "reference_table", "update_readme"]
