"""Scenes: everything one hazard run needs, as a TOML file or built in Python.

A scene file groups its keys by concern::

    [dtm]          path
    [release]      path, layer, thickness | thickness_attribute | thickness_raster, pore_pressure_ratio
                   (optional when the scene has an [inflow])
    [inflow]       path, layer, width, hydrograph | discharge | volume + peak_discharge (shape, rise_time),
                   start, solid_fraction, initial_ratio
    [material]     law, density, porosity, fluid_density, friction_angle, turbulence, viscosity, yield_stress
    [pore_pressure] points, hydraulic_conductivity | terminal_velocity + exponent,
                   stiffness + poisson_ratio | oedometer_modulus, consolidation_coefficient
    [screens]      path, layer, permeability_attribute | conductivity, filter_thickness | filter_thickness_attribute,
                   open_fraction | open_fraction_attribute, clogging_depth | clogging_depth_attribute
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

The one table of every key, with its unit, default and meaning, is the set of section dataclasses of
:mod:`hazard.scene.sections` (their fields' metadata); :func:`reference_table` prints it as the Markdown table of docs/scenes.md.
Unknown sections and keys are rejected with their name. Relative paths in a scene file are relative to the file's
folder.

In Python, a ``path`` may also be the data itself: an ``xarray.DataArray`` with a CRS for rasters, a
``geopandas.GeoDataFrame`` for vector layers (so notebooks and tests build scenes without files).

A scene checks what can be checked without reading the data (types, ranges, required keys, that files
exist: :mod:`hazard.scene.checks`); the checks against the DTM are in :mod:`hazard.pipeline.prepare`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path

from ..common.errors import HazardInputError, HazardInputErrors, raise_all
from ..common.names import did_you_mean
from .checks import check_section, consistency_problems, is_dataarray, is_geodataframe
from .sections import (
    EXCLUSIVE_KEYS,
    LATER_KEYS,
    LATER_SECTIONS,
    OPTIONAL_SECTIONS,
    SECTIONS,
    TOP_LEVEL_KEYS,
    CheckpointsSection,
    DamsSection,
    DtmSection,
    ErosionSection,
    InflowSection,
    MaterialSection,
    OutputSection,
    PathSection,
    PorePressureSection,
    ReleaseSection,
    ResistanceSection,
    RunSection,
    ScreensSection,
    ZonesSection,
    canonical,
    owner_or_error,
)


@dataclass(frozen=True, kw_only=True)
class Scene:
    """A hazard scene: a DTM, a release, a material and the optional measures and records.

    Build it from a file with :meth:`from_toml`, or in Python from its sections (``dem`` an
    ``xarray.DataArray`` of elevations with a CRS, ``polygons`` a ``GeoDataFrame`` of release areas)::

        import hazard
        from hazard.scene.sections import DtmSection, MaterialSection, ReleaseSection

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
                                       f"{type(value).__name__}",
                                       f"build it as hazard.scene.sections.{cls.__name__}(...)")
            problems += check_section(name, value, self.source)
        problems += consistency_problems(self, bad_sections={e.field.split("]")[0] + "]" for e in problems})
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
                                   "fix the syntax (see the scene file reference in docs/scenes.md)") from None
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
            section, name = owner_or_error(key, source)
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
            section, name = owner_or_error(key, self.source)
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
                                  else canonical(v))
            content[name] = values
        blob = json.dumps(content, sort_keys=True, separators=(",", ":")).encode()
        return hashlib.sha256(blob).hexdigest()

    def describe(self, name: str) -> str:
        """How a data key is named in messages: the file path, or ``<section GeoDataFrame>``."""
        section, _, key = name.partition(".")
        value = getattr(getattr(self, section), key or "path")
        return _describe(value) if isinstance(value, (str, os.PathLike)) else f"<{section} {type(value).__name__}>"


def _section_update(target: dict, key: str, value) -> None:
    """A section keyword's value into ``target[key]``: a dict updates keys, anything else is the section's path."""
    if isinstance(value, dict):
        target.setdefault(key, {}).update(value)
    else:
        update = target.setdefault(key, {})
        update["path"] = value
        if not isinstance(value, (str, os.PathLike)) and "layer" in {f.name for f in fields(SECTIONS[key])}:
            # a layer name belongs to the file it named, not to a GeoDataFrame given in its place
            update.setdefault("layer", None)


def _section_from_mapping(section: str, values: dict, source: str, base: Path | None, problems: list | None = None):
    """A section object from its keys; an unknown key raises, or with ``problems`` is appended there and left out."""
    cls = SECTIONS[section]
    kinds = {f.name: f.metadata["kind"] for f in fields(cls)}
    clean = {}
    for k, v in values.items():
        if k not in kinds:
            error = HazardInputError(source, f"[{section}] {k}", "unknown key",
                                     f"{did_you_mean(k, kinds)}use one of {sorted(kinds)} (see the scene file "
                                     "reference in docs/scenes.md)")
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


# ---------------------------------------------------------------------------------------------------------------
# Hashing and description
# ---------------------------------------------------------------------------------------------------------------

def _describe(value):
    if isinstance(value, (str, os.PathLike)):
        return os.fspath(value)
    if isinstance(value, tuple):
        return list(value)
    if is_dataarray(value) or is_geodataframe(value):
        return f"<in-memory {type(value).__name__}>"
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
    if is_dataarray(value):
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


__all__ = ["Scene"]
