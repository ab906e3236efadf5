"""Scenes: everything one hazard run needs, as a TOML file or built in Python.

A scene file groups its keys by concern::

    [dtm]          path
    [release]      path, layer, thickness | thickness_attribute | thickness_raster, pore_pressure_ratio
                   (optional when the scene has an [inflow])
    [inflow]       path, layer, width, hydrograph | discharge | volume + peak_discharge (shape, rise_time),
                   start, solid_fraction, initial_ratio
    [material]     law, density, porosity, fluid_density, the law's parameters (friction_angle, turbulence, ...:
                   one key per debrisflow.rheology.PARAMETERS)
    [pore_pressure] points, hydraulic_conductivity | terminal_velocity + exponent,
                   stiffness + poisson_ratio | oedometer_modulus, consolidation_coefficient
    [screens]      path, layer, permeability_attribute
    [dams]         path, layer, height | height_attribute | the lines' Z, slope | slope_attribute, crest_width,
                   name_attribute
    [resistance]   path, layer, coefficient | coefficient_attribute, effective_height, name_attribute
    [erosion]      path | raster, layer, depth | depth_attribute, rate
    [checkpoints]  path, layer, name_attribute
    [path]         path, layer
    [run]          end_time, node_spacing, model, cfl, arrival_threshold, observe_interval, stop_at_rest,
                   kinetic_energy_fraction
    [output]       dir, snapshot_times, geotiff, quicklook
    [zones]        table, return_period

The one table of every key, with its unit, default and meaning, is the set of section dataclasses below (their
fields' metadata); :func:`reference_table` prints it as the README's Markdown table. Unknown sections and keys are
rejected with their name. Relative paths in a scene file are relative to the file's folder.

In Python, a ``path`` may also be the data itself: an ``xarray.DataArray`` with a CRS for rasters, a
``geopandas.GeoDataFrame`` for vector layers (so notebooks and tests build scenes without files).

This module checks what can be checked without reading the data (types, ranges, required keys, that files
exist); the checks against the DTM are in :mod:`hazard.prepare`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path

import debrisflow

from .errors import HazardInputError, HazardInputErrors, raise_all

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
                                              "conductivity (m/s); recorded in the summary (the core drains with "
                                              "the material's k for now)", "str")


@dataclass(frozen=True, kw_only=True)
class InflowSection:
    """``[inflow]``: inflow hydrographs, material fed in across lines while the run goes on (:mod:`hazard.inflow`,
    docs/model.md §4.6). Every line (or point) of the layer takes the section's hydrograph."""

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
    """``[dams]``: dams and walls, lines whose crest raises the bed the flow runs on (:mod:`hazard.dams`)."""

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
    ``τ_res = ½ ρ c_res |v| v min(h, h_eff)`` (:mod:`hazard.resistance`, docs/model.md §4.5)."""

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
    """``[zones]``: intensity classes and hazard levels of the run's maps (:mod:`hazard.intensity`); the section's
    presence turns them on."""

    table: object = _key(None, "-", "class table (TOML: intensity classes, probability classes, hazard levels and "
                         "their matrix; format in README.md); unset: the built-in Swiss debris-flow table "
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
                  "resistance": (("coefficient", "coefficient_attribute"),)}


@dataclass(frozen=True, kw_only=True)
class Scene:
    """A hazard scene: a DTM, a release, a material and the optional measures and records.

    Build it from a file with :meth:`from_toml`, or in Python from its sections (``dem`` an
    ``xarray.DataArray`` of elevations with a CRS, ``polygons`` a ``GeoDataFrame`` of release areas)::

        import hazard
        from hazard.scene import DtmSection, MaterialSection, ReleaseSection

        scene = hazard.Scene(dtm=DtmSection(path=dem),
                             release=ReleaseSection(path=polygons, thickness=2.0),
                             material=MaterialSection(friction_angle=25.0, turbulence=500.0))

    or, shorter, with :meth:`build` and flat keyword names::

        same = hazard.Scene.build(dtm=dem, release=polygons, release_thickness=2.0, friction_angle=25.0,
                                  turbulence=500.0)

    ``source`` is the scene file (for messages and for relative paths), ``"<scene>"`` for a scene built in Python.
    """

    dtm: DtmSection
    release: ReleaseSection | None = None  # required unless the scene has an inflow
    inflow: InflowSection | None = None
    material: MaterialSection = field(default_factory=MaterialSection)
    pore_pressure: PorePressureSection | None = None
    screens: ScreensSection | None = None
    dams: DamsSection | None = None
    resistance: ResistanceSection | None = None
    erosion: ErosionSection | None = None
    checkpoints: CheckpointsSection | None = None
    path: PathSection | None = None
    run: RunSection = field(default_factory=RunSection)
    output: OutputSection = field(default_factory=OutputSection)
    zones: ZonesSection | None = None
    title: str = ""
    source: str = "<scene>"

    def __post_init__(self):
        # Every problem at once (each section's keys, then the rules between them), so that a user fixes a scene
        # file in one go rather than one error per run.
        problems = []
        for name, cls in SECTIONS.items():
            value = getattr(self, name)
            if value is None and (name in OPTIONAL_SECTIONS or (name == "release" and self.inflow is not None)):
                continue
            if value is None and name == "release":
                problems.append(HazardInputError(self.source, "[release]", "section missing",
                                                 "add a [release] section with its path, or an [inflow]"))
                continue
            if isinstance(value, dict):
                value = _section_from_mapping(name, value, self.source, base=None)
                object.__setattr__(self, name, value)
            if not isinstance(value, cls):
                raise HazardInputError(self.source, f"[{name}]", f"expected a {cls.__name__}, got "
                                       f"{type(value).__name__}", f"build it as hazard.scene.{cls.__name__}(...)")
            problems += _check_section(name, value, self.source)
        problems += _consistency_problems(self, bad_sections={e.field.split("]")[0] + "]" for e in problems})
        raise_all(problems)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_toml(cls, path: str | os.PathLike) -> Scene:
        """Read and check a scene file; relative paths in it are taken relative to its folder."""
        path = Path(path)
        try:
            text = path.read_bytes().decode("utf-8")
            data = tomllib.loads(text)
        except OSError as exc:
            raise HazardInputError(path, "file", f"cannot read the scene file ({exc.strerror or exc})",
                                   "give the path of an existing .toml scene file") from None
        except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise HazardInputError(path, "file", f"not valid TOML ({exc})",
                                   "fix the syntax (see the scene file reference in README.md)") from None
        return cls.from_mapping(data, source=str(path), base=path.resolve().parent)

    @classmethod
    def from_mapping(cls, data: dict, *, source: str = "<scene>", base: Path | None = None) -> Scene:
        """A scene from the nested mapping a TOML file gives (``{"dtm": {"path": ...}, ...}``). Every problem
        is reported at once: unknown sections and keys together with the checks of the known ones."""
        kwargs = {}
        problems: list[HazardInputError] = []
        for key, value in data.items():
            if key in TOP_LEVEL_KEYS:
                if not isinstance(value, str):
                    problems.append(HazardInputError(source, key, f"must be a string, got {value!r}",
                                                     f'write {key} = "..."'))
                else:
                    kwargs[key] = value
                continue
            if key not in SECTIONS:
                problems.append(HazardInputError(
                    source, key, "unknown section or top-level key",
                    f"{did_you_mean(key, list(SECTIONS) + list(TOP_LEVEL_KEYS))}use one of "
                    f"{sorted(SECTIONS) + sorted(TOP_LEVEL_KEYS)}"))
                continue
            if not isinstance(value, dict):
                problems.append(HazardInputError(source, key, f"must be a table [{key}], got {value!r}",
                                                 f"write it as a [{key}] section"))
                continue
            kwargs[key] = _section_from_mapping(key, value, source, base, problems=problems)
        for required in ("dtm", "release"):
            if required not in kwargs and not (required == "release" and "inflow" in kwargs):
                problems.append(HazardInputError(source, f"[{required}]", "section missing",
                                                 f"add a [{required}] section with its path"))
        if not problems:
            return cls(**kwargs, source=source)
        if "dtm" in kwargs and ("release" in kwargs or "inflow" in kwargs):
            try:
                cls(**kwargs, source=source)
            except HazardInputErrors as exc:
                problems += exc.errors
            except HazardInputError as exc:
                problems.append(exc)
        raise_all(problems)
        raise AssertionError("unreachable")

    @classmethod
    def build(cls, **keys) -> Scene:
        """A scene from flat keywords, as :meth:`replace` takes them: ``Scene.build(dtm=da, release=gdf,
        release_thickness=2.0, friction_angle=25.0)``."""
        sections: dict = {"dtm": {}, "release": {}}
        top = {k: keys.pop(k) for k in ("title", "source") if k in keys}
        source = top.get("source", "<scene>")
        for key, value in keys.items():
            if key in SECTIONS:
                if isinstance(value, SECTIONS[key]) or value is None:
                    sections[key] = value
                else:
                    _section_update(sections, key, value)
                continue
            section, name = _owner_or_error(key, source)
            current = sections.get(section)
            if not isinstance(current, dict):
                current = {} if current is None else {f.name: getattr(current, f.name) for f in fields(current)}
                sections[section] = current
            current[name] = value
        if sections.get("release") == {} and sections.get("inflow") is not None:
            del sections["release"]  # an inflow-only scene
        return cls(**sections, **top)

    # ------------------------------------------------------------------ changes
    def replace(self, **changes) -> Scene:
        """A new scene with some sections or keys changed; this one is left as it is.

        A change is named by a section (``screens=gdf_or_path`` sets that section's ``path``; ``screens=None``
        removes an optional section; a dict updates keys; a section object replaces it), by
        ``<section>_<key>`` (``release_thickness=2.0``, ``run_end_time=100``), or by a key name that only one
        section has (``friction_angle=30``, ``pore_pressure_ratio=0.8``, ``hydraulic_conductivity=1e-4``).
        Changing a key of an absent optional section creates it.
        """
        return self._replaced(**changes)

    def _replaced(self, **changes) -> Scene:
        sections = {name: getattr(self, name) for name in SECTIONS}
        updates: dict[str, dict] = {}
        top = {"title": self.title, "source": self.source}
        for key, value in changes.items():
            if key in top:
                top[key] = value
                continue
            if key in SECTIONS:
                cls = SECTIONS[key]
                if value is None:
                    if key not in OPTIONAL_SECTIONS and not (key == "release" and sections["inflow"] is not None):
                        raise HazardInputError(self.source, f"[{key}]", "this section is required",
                                               f"give a {cls.__name__} or a path")
                    sections[key] = None
                    updates.pop(key, None)
                elif isinstance(value, cls):
                    sections[key] = value
                else:
                    _section_update(updates, key, value)
                continue
            section, name = _owner_or_error(key, self.source)
            updates.setdefault(section, {})[name] = value
        for section, values in updates.items():
            # One value replaces a per-feature attribute (and the other way round): an ensemble's
            # release_thickness=1.5 on a scene that reads thicknesses from its polygons.
            for value_key, attribute_key in EXCLUSIVE_KEYS.get(section, ()):
                if values.get(value_key) is not None and attribute_key not in values:
                    values[attribute_key] = None
                if values.get(attribute_key) is not None and value_key not in values:
                    values[value_key] = None
            current = sections[section] if sections[section] is not None else SECTIONS[section]()
            names = [f.name for f in fields(current)]
            for k in values:
                if k not in names:
                    raise HazardInputError(self.source, f"[{section}] {k}", "unknown key",
                                           f"{did_you_mean(k, names)}use one of {names}")
            sections[section] = dataclasses.replace(current, **values)
        return Scene(**sections, **top)

    # ------------------------------------------------------------------ identity
    def to_dict(self) -> dict:
        """The scene as the nested mapping of its file (data objects as short descriptions)."""
        out: dict = {"title": self.title} if self.title else {}
        for name in SECTIONS:
            sec = getattr(self, name)
            if sec is None:
                continue
            out[name] = {f.name: _describe(getattr(sec, f.name)) for f in fields(sec)
                         if getattr(sec, f.name) is not None}
        return out

    def hash(self) -> str:
        """sha256 (hex) of the scene's canonical content: every key's value, with files and in-memory data
        replaced by the sha256 of their bytes. Paths, the output folder and the scene file's location do not
        enter, so copying a scene with its data elsewhere keeps the hash."""
        content: dict = {"title": self.title}
        for name in SECTIONS:
            sec = getattr(self, name)
            if sec is None:
                if name not in LATER_SECTIONS:
                    content[name] = None
                continue
            values = {}
            for f in fields(sec):
                if name == "output" and f.name == "dir":
                    continue
                v = getattr(sec, f.name)
                if (name, f.name) in LATER_KEYS and v == LATER_KEYS[(name, f.name)]:
                    continue
                values[f.name] = (_content_digest(v) if f.metadata["kind"] in ("raster", "vector", "file")
                                  else _jsonable(v))
            content[name] = values
        blob = json.dumps(content, sort_keys=True, separators=(",", ":")).encode()
        return hashlib.sha256(blob).hexdigest()

    def describe(self, name: str) -> str:
        """How a data key is named in messages: the file path, or ``<section GeoDataFrame>``."""
        section, _, key = name.partition(".")
        value = getattr(getattr(self, section), key or "path")
        return _describe(value) if isinstance(value, (str, os.PathLike)) else f"<{section} {type(value).__name__}>"


# ---------------------------------------------------------------------------------------------------------------
# Checks that need no data
# ---------------------------------------------------------------------------------------------------------------

def _owner(key: str) -> tuple[str | None, str]:
    if key in UNIQUE_KEYS:
        return UNIQUE_KEYS[key], key
    for section in sorted(SECTIONS, key=len, reverse=True):
        prefix = section + "_"
        if key.startswith(prefix) and key[len(prefix):] in {f.name for f in fields(SECTIONS[section])}:
            return section, key[len(prefix):]
    return None, key


def _owner_or_error(key: str, source) -> tuple[str, str]:
    """The section and key a flat keyword names (:func:`_owner`), or the error naming it."""
    section, name = _owner(key)
    if section is None:
        flat = list(SECTIONS) + list(UNIQUE_KEYS) + [f"{sec}_{f.name}" for sec, cls in SECTIONS.items()
                                                    for f in fields(cls)]
        raise HazardInputError(source, key, "no such scene key", f"{did_you_mean(key, flat)}use a section name, "
                               "<section>_<key> or a key listed in README.md")
    return section, name


def _section_update(target: dict, key: str, value) -> None:
    """A section keyword's value into ``target[key]``: a dict updates keys, anything else is the section's path."""
    if isinstance(value, dict):
        target.setdefault(key, {}).update(value)
    else:
        target.setdefault(key, {})["path"] = value


def _section_from_mapping(section: str, values: dict, source: str, base: Path | None, problems: list | None = None):
    """A section object from its keys; an unknown key raises, or with ``problems`` is appended there and left out."""
    cls = SECTIONS[section]
    kinds = {f.name: f.metadata["kind"] for f in fields(cls)}
    clean = {}
    for k, v in values.items():
        if k not in kinds:
            error = HazardInputError(source, f"[{section}] {k}", "unknown key",
                                     f"{did_you_mean(k, kinds)}use one of {sorted(kinds)} (see the scene file "
                                     "reference in README.md)")
            if problems is None:
                raise error
            problems.append(error)
            continue
        if kinds[k] in ("raster", "vector", "dir", "file") and isinstance(v, str) and base is not None:
            v = str((base / v).resolve()) if not Path(v).is_absolute() else v
        if kinds[k] == "file" and isinstance(v, str) and base is not None:
            v = str((base / v).resolve()) if not Path(v).is_absolute() else v
        if kinds[k] in ("times", "pairs") and isinstance(v, list):
            v = tuple(v)
        clean[k] = v
    return cls(**clean)


def _check_section(name: str, sec, source: str) -> list[HazardInputError]:
    """Every key of one section checked on its own: the problems found (all of them, not only the first)."""
    problems = []
    for f in fields(sec):
        where = f"[{name}] {f.name}"
        value = getattr(sec, f.name)
        kind = f.metadata["kind"]
        if value is None:
            if f.metadata["required"]:
                problems.append(HazardInputError(source, where, "missing", f"give {f.name} ({f.metadata['doc']})"))
            continue
        problem = _check_value(kind, value)
        if problem:
            problems.append(HazardInputError(source, where, problem, f"give {f.metadata['doc']}"
                                             + _unit_suffix(f.metadata["unit"])))
    return problems


def check_key(section: str, key: str, value, *, source: str, field: str | None = None) -> None:
    """Check one value for ``[section] key`` as a scene file's is checked; the error names ``field`` (default
    ``"[section] key"``), e.g. the command-line option that set it."""
    f = next(f for f in fields(SECTIONS[section]) if f.name == key)
    problem = _check_value(f.metadata["kind"], value)
    if problem:
        raise HazardInputError(source, field or f"[{section}] {key}", problem,
                               f"give {f.metadata['doc']}" + _unit_suffix(f.metadata["unit"]))


def _unit_suffix(unit: str) -> str:
    """`` (m)`` after a key's description; nothing for a dimensionless key ("-")."""
    return "" if unit in ("-", "1", "") else f" ({unit})"


def did_you_mean(name: str, choices) -> str:
    """``"did you mean 'end_time'? "`` for the choice nearest ``name`` (difflib), or ``""`` when none is near."""
    import difflib

    near = difflib.get_close_matches(name, [str(c) for c in choices], n=1, cutoff=0.6)
    return f"did you mean {near[0]!r}? " if near else ""


def _number(value) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        try:
            import numpy as np

            if isinstance(value, np.number):
                return float(value)
        except ImportError:  # pragma: no cover
            pass
        return None
    return float(value)


def _check_value(kind: str, value) -> str | None:
    """A description of what is wrong with ``value`` for a key of ``kind``, or None."""
    if kind in ("pos", "nonneg", "fraction", "fraction0", "angle"):
        v = _number(value)
        if v is None:
            return f"must be a number, got {value!r}"
        if math.isnan(v):
            return "is NaN"
        if math.isinf(v):
            return "is infinite"
        if kind == "pos" and v <= 0:
            return f"must be > 0, got {v}"
        if kind in ("nonneg", "fraction0") and v < 0:
            return f"must be >= 0, got {v}"
        if kind == "fraction" and not 0 < v < 1:
            return f"must lie in (0, 1), got {v}"
        if kind == "fraction0" and v >= 1:
            return f"must lie in [0, 1), got {v}"
        if kind == "angle" and not 0 < v < 90:
            return f"must lie in (0, 90) degrees, got {v}"
        return None
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            return f"must be an integer, got {value!r}"
        return None
    if kind == "bool":
        return None if isinstance(value, bool) else f"must be true or false, got {value!r}"
    if kind == "str":
        return None if isinstance(value, str) and value else f"must be a non-empty string, got {value!r}"
    if kind == "law":
        return None if value in LAWS else f"unknown law {value!r}; choose one of {list(LAWS)}"
    if kind == "model":
        return None if value in MODELS else f"unknown model {value!r}; choose one of {list(MODELS)}"
    if kind == "times":
        if not isinstance(value, (list, tuple)):
            return f"must be a list of times, got {value!r}"
        for t in value:
            v = _number(t)
            if v is None or not math.isfinite(v) or v < 0:
                return f"every time must be a finite number >= 0, got {t!r}"
        return None
    if kind == "file":
        if not isinstance(value, (str, os.PathLike)):
            return f"must be a file path, got {type(value).__name__}"
        return None if Path(value).is_file() else f"file {value} does not exist"
    if kind == "pairs":
        if not isinstance(value, (list, tuple)) or len(value) < 2:
            return f"must be a list of at least two [time, discharge] pairs, got {value!r}"
        for pair in value:
            if not (isinstance(pair, (list, tuple)) and len(pair) == 2
                    and all(_number(v) is not None and math.isfinite(_number(v)) for v in pair)):
                return f"every entry must be a [time (s), discharge (m³/s)] pair of numbers, got {pair!r}"
        return None
    if kind == "dir":
        return None if isinstance(value, (str, os.PathLike)) else f"must be a folder path, got {value!r}"
    if kind == "file":
        if not isinstance(value, (str, os.PathLike)):
            return f"must be a file path, got {type(value).__name__}"
        p = Path(value)
        if not p.is_file():
            return f"file {p} does not exist" if not p.exists() else f"{p} is not a file"
        return None
    if kind in ("raster", "vector"):
        if isinstance(value, (str, os.PathLike)):
            p = Path(value)
            if not p.exists():
                return f"file {p} does not exist"
            if p.is_dir() and p.suffix.lower() != ".gdb":
                return f"{p} is a folder, not a file"
            return None
        if kind == "raster" and _is_dataarray(value):
            return None
        if kind == "vector" and _is_geodataframe(value):
            return None
        return f"must be a file path or {'an xarray.DataArray' if kind == 'raster' else 'a GeoDataFrame'}, " \
               f"got {type(value).__name__}"
    raise AssertionError(kind)


def _is_dataarray(v) -> bool:
    import xarray as xr

    return isinstance(v, xr.DataArray)


def _is_geodataframe(v) -> bool:
    import geopandas as gpd

    return isinstance(v, gpd.GeoDataFrame)


def _consistency_problems(scene: Scene, bad_sections=frozenset()) -> list[HazardInputError]:
    """Rules between keys: one way to give the thickness, a drag law with pore pressure, a valid basal law, screens
    with pore pressure. The checks that build the core's objects skip a section whose own keys are already wrong
    (``bad_sections``, e.g. ``{"[material]"}``), so one bad value is not reported twice."""
    src = scene.source
    r = scene.release if scene.release is not None else ReleaseSection(thickness=1.0, path="")
    out: list[HazardInputError] = []

    def problem(field, text, fix):
        out.append(HazardInputError(src, field, text, fix))

    if scene.release is None:
        pass  # an inflow-only scene: no block release to check
    elif r.thickness_raster is not None:
        if r.path is not None:
            problem("[release] thickness_raster", "given together with release polygons (path)",
                    "give either polygons with a thickness or a thickness raster")
    else:
        if r.path is None:
            problem("[release] path", "missing", "give the release polygons (path) or a thickness_raster")
        if (r.thickness is None) == (r.thickness_attribute is None):
            both = "both given" if r.thickness is not None else "missing"
            problem("[release] thickness", f"thickness and thickness_attribute: {both}",
                    "give exactly one: thickness = <m> or thickness_attribute = \"<field>\"")
    ru = _number(r.pore_pressure_ratio)
    if ru is not None and ru > 1.5:
        problem("[release] pore_pressure_ratio", f"must lie in [0, 1.5], got {r.pore_pressure_ratio}",
                "give Ru between 0 (drained) and 1 (liquefied)")
    if r.pore_pressure_ratio_attribute is not None and scene.pore_pressure is None:
        problem("[release] pore_pressure_ratio_attribute", "Ru needs the pore-pressure columns",
                "add a [pore_pressure] section, or remove the key")
    m = scene.material
    material_ok = "[material]" not in bad_sections
    if material_ok and min_porosity_not_below_porosity(scene):
        problem("[material] min_porosity", f"{m.min_porosity} is not below the porosity {m.porosity}",
                "give n_min < porosity (e.g. 0.9 × porosity)")
    if ru is not None and ru > 0 and scene.pore_pressure is None:
        problem("[release] pore_pressure_ratio", "Ru > 0 needs the pore-pressure columns",
                "add a [pore_pressure] section (hydraulic_conductivity and a modulus), or set Ru = 0")
    if material_ok:
        try:
            debrisflow.Material(density=m.density, rheology=rheology_of(m), porosity=m.porosity,
                                fluid_density=m.fluid_density)
        except debrisflow.InputError as exc:
            problem("[material]", str(exc), "set the keys the law needs and remove the others "
                    "(see the scene file reference in README.md)")
            material_ok = False
    if scene.pore_pressure is not None and material_ok:
        if m.porosity is None:
            problem("[material] porosity", "missing; the pore-pressure columns need it",
                    "give porosity (fluid volume fraction, e.g. 0.4)")
        elif m.density <= m.fluid_density:
            problem("[material] density", f"{m.density} kg/m³ does not exceed fluid_density {m.fluid_density} "
                    "kg/m³", "give the saturated mixture's density (e.g. 2000)")
        elif not {"[pore_pressure]", "[release]"} & set(bad_sections):
            try:
                pore_pressure_of(scene)
            except debrisflow.InputError as exc:
                problem("[pore_pressure]", str(exc), "see the scene file reference in README.md")
    if "[run]" not in bad_sections:
        try:
            debrisflow.Numerics(cfl=scene.run.cfl)
        except debrisflow.InputError as exc:
            problem("[run] cfl", str(exc), f"give a Courant number in (0, 0.5], e.g. {debrisflow.Numerics.cfl:g}")
        try:
            debrisflow.Numerics(min_smoothing_ratio=scene.run.min_smoothing_ratio)
        except debrisflow.InputError as exc:
            problem("[run] min_smoothing_ratio", str(exc).split("; give")[0],
                    "give a fraction in (0, 1], e.g. 0.25 (the default)")
    e = scene.erosion
    if e is not None:
        if (e.path is None) == (e.raster is None):
            problem("[erosion] path", "give exactly one of path (polygons) and raster",
                    "erodible bed as polygons with depth, or a raster of erodible depth")
        if e.path is not None and (e.depth is None) == (e.depth_attribute is None):
            problem("[erosion] depth", "depth and depth_attribute: give exactly one",
                    "write depth = <m> or depth_attribute = \"<field>\"")
    fi = scene.inflow
    if fi is not None:
        given = [k for k in ("hydrograph", "discharge", "volume") if getattr(fi, k) is not None]
        if len(given) != 1:
            problem("[inflow] hydrograph", "give exactly one of hydrograph (CSV), discharge (inline pairs) and volume "
                    f"+ peak_discharge (a design event); got {given or 'none'}",
                    "e.g. volume = 10000 and peak_discharge = 100, or discharge = [[0, 0], [60, 100], [300, 0]]")
        if (fi.volume is None) != (fi.peak_discharge is None):
            problem("[inflow] peak_discharge", "a design event needs both volume and peak_discharge",
                    "give volume = <m³> and peak_discharge = <m³/s>")
        if fi.volume is None and (fi.rise_time is not None or fi.shape != "triangular" or fi.start != 0.0):
            problem("[inflow] shape", "shape, rise_time and start describe a design event, and none is given",
                    "give volume and peak_discharge, or remove shape / rise_time / start")
        rin = _number(fi.initial_ratio)
        if rin is not None and rin > 0 and scene.pore_pressure is None:
            problem("[inflow] initial_ratio", "Ru > 0 needs the pore-pressure columns",
                    "add a [pore_pressure] section, or set Ru = 0")
        if rin is not None and rin > 1.5:
            problem("[inflow] initial_ratio", f"must lie in [0, 1.5], got {fi.initial_ratio}",
                    "give Ru between 0 (drained) and 1 (liquefied)")
    d = scene.dams
    if d is not None and d.height is not None and d.height_attribute is not None:
        problem("[dams] height", "height and height_attribute: both given",
                "give one of them, or neither to take the crest elevation from the lines' Z")
    rs = scene.resistance
    if rs is not None and rs.coefficient is None and rs.coefficient_attribute is None:
        problem("[resistance] coefficient", "missing (and no coefficient_attribute)",
                "give coefficient = <1/m> (e.g. 0.02) or coefficient_attribute = \"<field>\"")
    z = scene.zones
    if z is not None and "[zones]" not in bad_sections:
        from .intensity import load_table

        try:
            table = load_table(z.table)
        except HazardInputError as exc:
            out.extend(getattr(exc, "errors", [exc]))
        else:
            if z.return_period is not None and not table.has_matrix:
                problem("[zones] return_period", f"the class table {table.origin} has no hazard matrix",
                        "add [probability], [[level]] and [matrix] to the table, or remove return_period")
    if scene.screens is not None and scene.pore_pressure is None:
        problem("[screens]", "screens drain pore pressure, and this scene has no [pore_pressure] section (screens "
                "need one)", "add a [pore_pressure] section (hydraulic_conductivity and a modulus, with [material] "
                "porosity), or remove [screens]")
    return out


def min_porosity_not_below_porosity(scene: Scene) -> bool:
    """True when n_min is given and not below the porosity."""
    m = scene.material
    return m.min_porosity > 0 and (m.porosity is None or m.min_porosity >= m.porosity)


def rheology_of(m: MaterialSection) -> debrisflow.Rheology:
    """The core's :class:`debrisflow.Rheology` for a ``[material]`` section. A parameter at its scene default
    (:data:`LAW_PARAMETER_DEFAULTS`: the friction angle) is left out for a law that does not take it; any other key
    the law does not take is an error (the core says which)."""
    kwargs = {p.name: getattr(m, p.name) for p in debrisflow.rheology.PARAMETERS if getattr(m, p.name) is not None}
    law = debrisflow.rheology.LAW_CODES.get(m.law)
    taken = {p.name for p in debrisflow.rheology.LAWS[law].parameters} if law is not None else set()
    for name, default in LAW_PARAMETER_DEFAULTS.items():
        if name not in taken and kwargs.get(name) == default:
            del kwargs[name]
    return debrisflow.Rheology(law=m.law, **kwargs)


def material_of(scene: Scene) -> debrisflow.Material:
    m = scene.material
    return debrisflow.Material(density=m.density, rheology=rheology_of(m), porosity=m.porosity,
                               fluid_density=m.fluid_density)


def pore_pressure_of(scene: Scene) -> debrisflow.PorePressure | None:
    p = scene.pore_pressure
    if p is None:
        return None
    kwargs = {f.name: getattr(p, f.name) for f in fields(p) if getattr(p, f.name) is not None}
    ru = scene.release.pore_pressure_ratio if scene.release is not None else 0.0
    return debrisflow.PorePressure(initial_ratio=ru, **kwargs)


# ---------------------------------------------------------------------------------------------------------------
# Hashing and description
# ---------------------------------------------------------------------------------------------------------------

def _describe(value):
    if isinstance(value, (str, os.PathLike)):
        return os.fspath(value)
    if isinstance(value, tuple):
        return list(value)
    if _is_dataarray(value) or _is_geodataframe(value):
        return f"<in-memory {type(value).__name__}>"
    return value


def _jsonable(value):
    if isinstance(value, tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    n = _number(value)
    if n is not None and not isinstance(value, int):
        return n
    return value


def _file_digest(path: Path) -> str:
    h = hashlib.sha256()
    # A shapefile is several files: the .shp alone does not hold the attributes or the CRS.
    members = sorted(path.parent.glob(path.stem + ".*")) if path.suffix.lower() == ".shp" else [path]
    for p in members:
        h.update(p.suffix.lower().encode())
        with open(p, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
    return h.hexdigest()


def _content_digest(value) -> str | None:
    if value is None:
        return None
    if isinstance(value, (str, os.PathLike)):
        return _file_digest(Path(value))
    h = hashlib.sha256()
    if _is_dataarray(value):
        import numpy as np

        h.update(np.ascontiguousarray(value.values, dtype=np.float64).tobytes())
        for dim in value.dims:
            h.update(np.ascontiguousarray(value[dim].values, dtype=np.float64).tobytes())
        crs = value.rio.crs
        h.update((crs.to_wkt() if crs is not None else "").encode())
        return h.hexdigest()
    gdf = value
    import shapely

    h.update(b"".join(shapely.to_wkb(gdf.geometry.values, hex=False, output_dimension=3)))
    h.update(gdf.drop(columns=gdf.geometry.name).to_json(default_handler=str).encode())
    h.update((gdf.crs.to_wkt() if gdf.crs is not None else "").encode())
    return h.hexdigest()


def reference_table() -> str:
    """The scene-file reference as a Markdown table (section, key, unit, default, meaning)."""
    rows = ["| section | key | unit | default | meaning |", "|---|---|---|---|---|"]
    for key, doc in TOP_LEVEL_KEYS.items():
        rows.append(f"| (top) | `{key}` | - | \"\" | {doc} |")
    for name, cls in SECTIONS.items():
        for f in fields(cls):
            md = f.metadata
            default = "required" if md["required"] else ("—" if f.default is None else
                                                          json.dumps(_jsonable(f.default), ensure_ascii=False))
            rows.append(f"| `[{name}]` | `{f.name}` | {md['unit']} | {default} | {md['doc']} |")
    return "\n".join(rows)


README_START = "<!-- scene-keys:start (generated: python -m hazard.scene --readme) -->"
README_END = "<!-- scene-keys:end -->"


def update_readme(path: str | os.PathLike) -> bool:
    """Rewrite the scene-key table between the README's markers from :func:`reference_table`; True if changed."""
    path = Path(path)
    text = path.read_text()
    start = text.index(README_START) + len(README_START)
    end = text.index(README_END)
    new = text[:start] + "\n" + reference_table() + "\n" + text[end:]
    if new != text:
        path.write_text(new)
    return new != text


if __name__ == "__main__":
    import sys

    if sys.argv[1:] == ["--readme"]:
        readme = Path(__file__).resolve().parent.parent / "README.md"
        print(f"{readme}: {'updated' if update_readme(readme) else 'already up to date'}")
    else:
        print(reference_table())


__all__ = [
    "SECTIONS",
    "CheckpointsSection",
    "DamsSection",
    "DtmSection",
    "ErosionSection",
    "InflowSection",
    "MaterialSection",
    "OutputSection",
    "PathSection",
    "PorePressureSection",
    "ReleaseSection",
    "ResistanceSection",
    "RunSection",
    "Scene",
    "ScreensSection",
    "ZonesSection",
    "material_of",
    "pore_pressure_of",
    "check_key",
    "did_you_mean",
    "reference_table",
    "rheology_of",
]
