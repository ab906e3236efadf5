"""The checks a scene passes before any data is read: each key's value against its kind and range
(:func:`check_key`, :func:`check_section`) and the keys against each other (:func:`consistency_problems`: a
basal law's parameters, the pore-pressure model's, which sections go together). A ``scene`` here is a
:class:`~hazard.scene.scene.Scene`."""

from __future__ import annotations

import math
import os
from dataclasses import fields
from pathlib import Path

import debrisflow

from ..common.errors import HazardInputError
from .material import pore_pressure_of, rheology_of
from .sections import LAWS, MODELS, SECTIONS, ReleaseSection, number


def check_section(name: str, sec, source: str) -> list[HazardInputError]:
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
        problem = check_value(kind, value)
        if problem:
            problems.append(HazardInputError(source, where, problem, f"give {f.metadata['doc']}"
                                             + unit_suffix(f.metadata["unit"])))
    return problems


def check_key(section: str, key: str, value, *, source: str, field: str | None = None) -> None:
    """Check one value for ``[section] key`` as a scene file's is checked; the error names ``field`` (default
    ``"[section] key"``), e.g. the command-line option that set it."""
    f = next(f for f in fields(SECTIONS[section]) if f.name == key)
    problem = check_value(f.metadata["kind"], value)
    if problem:
        raise HazardInputError(source, field or f"[{section}] {key}", problem,
                               f"give {f.metadata['doc']}" + unit_suffix(f.metadata["unit"]))


def unit_suffix(unit: str) -> str:
    """`` (m)`` after a key's description; nothing for a dimensionless key ("-")."""
    return "" if unit in ("-", "1", "") else f" ({unit})"


def check_value(kind: str, value) -> str | None:
    """A description of what is wrong with ``value`` for a key of ``kind``, or None."""
    if kind in ("pos", "nonneg", "fraction", "fraction0", "fraction1", "angle"):
        v = number(value)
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
        if kind == "fraction1" and not 0 < v <= 1:
            return f"must lie in (0, 1], got {v}"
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
            v = number(t)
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
                    and all(number(v) is not None and math.isfinite(number(v)) for v in pair)):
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
        if kind == "raster" and is_dataarray(value):
            return None
        if kind == "vector" and is_geodataframe(value):
            return None
        return f"must be a file path or {'an xarray.DataArray' if kind == 'raster' else 'a GeoDataFrame'}, " \
               f"got {type(value).__name__}"
    raise AssertionError(kind)


def is_dataarray(v) -> bool:
    import xarray as xr

    return isinstance(v, xr.DataArray)


def is_geodataframe(v) -> bool:
    import geopandas as gpd

    return isinstance(v, gpd.GeoDataFrame)


def consistency_problems(scene, bad_sections=frozenset()) -> list[HazardInputError]:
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
    ru = number(r.pore_pressure_ratio)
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
                    "(see the scene file reference in docs/scenes.md)")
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
                problem("[pore_pressure]", str(exc), "see the scene file reference in docs/scenes.md")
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
        rin = number(fi.initial_ratio)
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
    if scene.screens is not None:
        out.extend(screen_drainage_problems(scene.screens, src))
    return out


def screen_drainage_problems(sc, src) -> list[HazardInputError]:
    """The ``[screens]`` drainage keys together (docs/model.md §6): one way to give each of conductivity, thickness
    and open fraction (and clogging depth); a thickness goes with a conductivity and the other way round (a conductivity named without a
    thickness is only recorded: the screens drain ideally); an open fraction below 1 or a clogging depth needs
    both."""
    out: list[HazardInputError] = []
    for value_key, attribute_key in (("conductivity", "permeability_attribute"),
                                     ("filter_thickness", "filter_thickness_attribute"),
                                     ("open_fraction", "open_fraction_attribute"),
                                     ("clogging_depth", "clogging_depth_attribute")):
        if getattr(sc, value_key) is not None and getattr(sc, attribute_key) is not None:
            out.append(HazardInputError(src, f"[screens] {value_key}", f"{value_key} and {attribute_key}: both given",
                                        "give one of them"))
    has_k = sc.conductivity is not None or sc.permeability_attribute is not None
    has_d = sc.filter_thickness is not None or sc.filter_thickness_attribute is not None
    if sc.conductivity is not None and not has_d:
        out.append(HazardInputError(src, "[screens] conductivity", "a screen conductivity needs the thickness it acts "
                                    "over", "add filter_thickness = <m> (screen and filter cake, e.g. 0.05) or "
                                    "filter_thickness_attribute, or remove conductivity (ideal screens)"))
    if has_d and not has_k:
        out.append(HazardInputError(src, "[screens] filter_thickness", "a filter thickness without a conductivity",
                                    "add conductivity = <m/s> or permeability_attribute, or remove the thickness"))
    partly_open = sc.open_fraction_attribute is not None or (sc.open_fraction is not None and sc.open_fraction != 1)
    if partly_open and not (has_k and has_d):
        out.append(HazardInputError(src, "[screens] open_fraction", "an open fraction needs the screens' "
                                    "conductivity and thickness (an ideal screen drains its whole base)",
                                    "add conductivity (or permeability_attribute) and filter_thickness, or remove "
                                    "the open fraction"))
    clogs = sc.clogging_depth is not None or sc.clogging_depth_attribute is not None
    if clogs and not (has_k and has_d):
        out.append(HazardInputError(src, "[screens] clogging_depth", "a clogging law needs the screens' conductivity "
                                    "and thickness (an ideal screen has no open fraction to lose)",
                                    "add conductivity (or permeability_attribute) and filter_thickness, or remove "
                                    "the clogging depth"))
    return out


def min_porosity_not_below_porosity(scene) -> bool:
    """True when n_min is given and not below the porosity."""
    m = scene.material
    return m.min_porosity > 0 and (m.porosity is None or m.min_porosity >= m.porosity)


__all__ = ["check_key", "check_section", "check_value", "consistency_problems", "is_dataarray", "is_geodataframe",
           "min_porosity_not_below_porosity", "screen_drainage_problems", "unit_suffix"]
