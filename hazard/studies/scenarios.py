"""One scenario of a placement ensemble: what it is (:class:`Scenario`: a combination of candidate measures
under one member's parameters, and :func:`scenarios`, the list of them), the scene changes that put its screens
and dams in place, its hash (what the store resumes by), and :func:`run_scenario`, which runs it on a worker and
returns its record with the metrics of :data:`METRICS` (:mod:`hazard.studies.ensemble` runs many)."""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import re
import threading
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from ..common.cluster import failure
from ..common.errors import HazardInputError
from ..common.store import jsonable, replace_atomically
from ..inputs.grid import write_netcdf
from ..scene.sections import key_owner
from . import placements as _placements
from .sampling import check_distributions, sample_member

BASELINE = "none"

#: The metrics of a scenario: name → (units, long_name). One table; the Dataset and the store follow it.
METRICS = {
    "volume_passed": ("m3", "volume passed through the checkpoint line"),
    "passed_ratio": ("1", "volume passed through the checkpoint over the released volume"),
    "checkpoint_peak_speed": ("m s-1", "peak speed at the checkpoint line"),
    "runout": ("m", "runout along the path line"),
    "pressure_area": ("m2", "area where max_impact_pressure exceeds the pressure threshold"),
    "max_flow_height": ("m", "maximum of the max_flow_height map"),
    "max_impact_pressure": ("kPa", "maximum of the max_impact_pressure map"),
    "released_volume": ("m3", "volume released"),
    "wall_time": ("s", "run time of the scenario on its worker"),
    "cpu_time": ("s", "CPU time of the worker thread that ran the scenario (with one kernel thread: all of it)"),
    "screen_area": ("m2", "total plan area of the placement's screens (a cost)"),
    "dam_length": ("m", "total length of the placement's dams and walls (a cost)"),
    "dam_crest_height": ("m", "highest crest of the placement's dams above the ground (a cost; NaN: no dam)"),
}
#: The metrics that are the measures' costs (from the candidates' geometry, not from the run).
COSTS = ("screen_area", "dam_length", "dam_crest_height")
OBJECTIVES = ("volume_passed", "passed_ratio", "checkpoint_peak_speed", "runout", "pressure_area")


@dataclass(frozen=True)
class Scenario:
    """One run of an ensemble: a combination of candidate measures (screens, dams) under one member's parameters.

    ``measures`` are candidate names (empty for the baseline); ``member`` the member index; ``parameters`` the
    sampled values (their own units) that override the base scene's.
    """

    measures: tuple[str, ...]
    member: int = 0
    parameters: Mapping[str, float] = field(default_factory=dict)

    @property
    def screens(self) -> tuple[str, ...]:
        """The candidate names in place (the name from when every candidate was a screen)."""
        return self.measures

    @property
    def combination(self) -> str:
        """The measures as one string, ``"none"`` for the baseline, else names joined by ``+``."""
        return "+".join(self.measures) if self.measures else BASELINE

    @property
    def key(self) -> str:
        """Unique key in an ensemble: ``"<combination>#m<member>"``."""
        return f"{self.combination}#m{self.member:03d}"


def measure_limits(max_screens: int | None, max_measures: int | None) -> tuple[int, int]:
    """``(most screens, most measures)`` in a placement: each limit defaults to the other, both to 1, so
    ``max_screens`` alone works as it did before there were dams."""
    if max_screens is None and max_measures is None:
        max_screens = max_measures = 1
    elif max_measures is None:
        max_measures = max_screens
    elif max_screens is None:
        max_screens = max_measures
    for key, v in (("max_screens", max_screens), ("max_measures", max_measures)):
        if not isinstance(v, (int, np.integer)) or v < 0:
            raise HazardInputError("ensemble", key, f"must be an integer >= 0, got {v!r}", "give 0, 1, 2 ...")
    return int(max_screens), int(max_measures)


def scenarios(candidate_names: Sequence[str], *, max_screens: int | None = None, members: int = 1,
              parameters: Mapping[str, tuple] | None = None, seed: int = 0,
              baseline: bool = True, combinations: Sequence[Sequence[str]] | None = None,
              max_measures: int | None = None, kinds: Mapping[str, str] | None = None) -> list[Scenario]:
    """The scenarios of an ensemble, baseline first, then combinations by size in candidate order, each × members.

    Generated combinations hold up to ``max_measures`` candidates, of which at most ``max_screens`` are screens
    (:func:`measure_limits`; ``kinds`` maps a name to ``"screen"`` or ``"dam"``, default every name a screen).
    ``combinations`` (lists of candidate names, ``[]`` or ``"none"`` for the baseline) replaces the generated
    combinations when given. Without uncertain ``parameters`` there is one member per combination (``members``
    must then be 1).
    """
    parameters = check_distributions(parameters or {})
    if members < 1:
        raise HazardInputError("ensemble", "members", f"must be >= 1, got {members}", "give a positive count")
    if members > 1 and not parameters:
        raise HazardInputError("ensemble", "members", f"{members} members but no uncertain parameters",
                               "give parameters with distributions, or members = 1")
    max_screens, max_measures = measure_limits(max_screens, max_measures)
    kinds = kinds or {}
    names = list(candidate_names)
    combos: list[tuple[str, ...]] = [()] if baseline else []
    if combinations is not None:
        order = {n: i for i, n in enumerate(names)}
        for c in combinations:
            c = () if c in (BASELINE, None) else ((c,) if isinstance(c, str) else tuple(c))
            c = tuple(n for part in c for n in part.split("+"))
            unknown = [n for n in c if n not in order]
            if unknown:
                raise HazardInputError("ensemble", "combinations", f"unknown candidate(s) {unknown}",
                                       f"use names of the candidates: {names}")
            c = tuple(sorted(set(c), key=order.get))
            if c not in combos:
                combos.append(c)
    else:
        for k in range(1, min(max_measures, len(names)) + 1):
            combos.extend(c for c in itertools.combinations(names, k)
                          if sum(kinds.get(n, "screen") == "screen" for n in c) <= max_screens)
    samples = [sample_member(parameters, m, seed) if parameters else {} for m in range(members)]
    return [Scenario(c, m, samples[m]) for c in combos for m in range(members)]


_WRITE_LOCK = threading.Lock()  # HDF5 is not thread-safe: one NetCDF write at a time per worker process


@dataclass
class Base:
    """What every worker receives once: the base scene (without screens) and, for hazard scenes run by the
    default runner, its preparation (DTM read and checked, layers checked, release seeded)."""

    scene: object
    prepared: object = None


def is_hazard_scene(scene) -> bool:
    from ..scene.scene import Scene

    return isinstance(scene, Scene)


#: The objectives measured at a checkpoint line: a scene without one cannot answer them.
CHECKPOINT_OBJECTIVES = ("volume_passed", "passed_ratio", "checkpoint_peak_speed")


def check_study_scene(scene, objective: str, *, screens: bool = True) -> None:
    """Refuse, before anything runs, a scene that cannot answer ``objective`` (one measured at a checkpoint line,
    and the scene has no ``[checkpoints]``), or one that ``debrisflow run`` would refuse once the placements'
    screens are in it (screens without a ``[pore_pressure]`` section): :class:`HazardInputError`, exit 2 on the
    command line. ``screens``: the placements hold screens. Scenes of other runners are left to them."""
    if not is_hazard_scene(scene):
        return
    if objective in CHECKPOINT_OBJECTIVES and scene.checkpoints is None:
        raise HazardInputError(scene.source, "[checkpoints]", f"the objective {objective} is measured at a "
                               "checkpoint line, and the scene has none, so every placement would score nothing",
                               "add a [checkpoints] section (a line across the track below the placements), or "
                               "choose --objective runout or pressure_area")
    if screens and scene.screens is None:
        import geopandas as gpd
        import shapely

        probe = gpd.GeoDataFrame({"name": ["probe"]}, geometry=[shapely.box(0.0, 0.0, 1.0, 1.0)])
        try:
            scene.replace(screens=probe)  # the scene's own checks, as `run` makes them on every placement
        except HazardInputError as exc:
            errors = getattr(exc, "errors", [exc])
            first = next((e for e in errors if e.field.startswith("[screens]")), errors[0])
            raise HazardInputError(scene.source, first.field, f"with the placements' screens in it, "
                                   f"`debrisflow run` refuses the scene: {first.problem}", first.fix) from None


def make_base(scene, runner=None) -> Base:
    """The base of an ensemble: ``scene`` without its screens, prepared once when the default runner will run it.
    Bad input in the base scene raises :class:`HazardInputError` here, before anything is submitted."""
    base = scene.replace(screens=None)
    prepared = None
    if runner is None and is_hazard_scene(base):
        from ..pipeline.prepare import prepare

        prepared = prepare(base)
    return Base(base, prepared)


#: The columns generated screens carry their conductivity, filter thickness, open fraction and clogging depth in
#: when the scene names no attribute of its own (``[screens] permeability_attribute``, ``filter_thickness_attribute``,
#: ``open_fraction_attribute``, ``clogging_depth_attribute``; :func:`hazard.studies.candidates.generated_drainage`).
CONDUCTIVITY_COLUMN, THICKNESS_COLUMN = "hydraulic_conductivity", "filter_thickness"
OPEN_FRACTION_COLUMN, CLOGGING_COLUMN = "open_fraction", "clogging_depth"

#: The ``[screens]`` drainage keys as (one value, per-polygon attribute, the generated screens' column).
DRAINAGE_KEYS = (("conductivity", "permeability_attribute", CONDUCTIVITY_COLUMN),
                 ("filter_thickness", "filter_thickness_attribute", THICKNESS_COLUMN),
                 ("open_fraction", "open_fraction_attribute", OPEN_FRACTION_COLUMN),
                 ("clogging_depth", "clogging_depth_attribute", CLOGGING_COLUMN))


def screens_change(scene, gdf):
    """The ``screens=`` change that puts the candidates ``gdf`` (or none) in place.

    For a :class:`hazard.Scene` the new section is the polygons alone (no ``layer``) with the scene's own drainage
    keys (docs/model.md §6): for each of conductivity, filter thickness, open fraction and clogging depth, the
    scene's attribute if the candidates carry that column (else the column of :data:`DRAINAGE_KEYS` if they carry
    that one), in place of the scene's one value; else the scene's one value, which then applies to the candidates
    too (an ensemble's base scene has no ``[screens]`` of its own: without this a scene-wide ``filter_thickness``
    was lost and the candidates drained ideally). How generated screens drain:
    :func:`hazard.studies.candidates.generated_drainage`."""
    if gdf is None or not is_hazard_scene(scene):
        return gdf
    sc = scene.screens
    change = {"path": gdf, "layer": None}
    for value_key, attr_key, column in DRAINAGE_KEYS:
        attr = (getattr(sc, attr_key) if sc is not None else None) or column
        if attr in gdf.columns:
            change[attr_key], change[value_key] = attr, None
        else:
            change[attr_key], change[value_key] = None, getattr(sc, value_key) if sc is not None else None
    return change


#: The columns a scenario's ``[dams]`` layer carries (besides the geometry): what :func:`dams_change` names.
DAM_COLUMNS = ("name", "height", "slope")


def dams_change(scene, gdf, own=None):
    """The ``dams=`` change that puts the candidate dams ``gdf`` (:func:`hazard.studies.placements.dam_candidates`:
    columns ``name``, ``height`` m, ``slope`` degrees) in place beside the base scene's own dams ``own`` (the same
    columns, :func:`own_dams`; None if it has none).

    For a :class:`hazard.Scene` the new ``[dams]`` is one in-memory layer of both, its crest from the ``height``
    column (every line's height above the ground) or, when the candidates have no height, from the lines' Z; the
    base's ``crest_width`` and its other keys stay."""
    if gdf is None or not is_hazard_scene(scene):
        return gdf
    import geopandas as gpd
    import pandas as pd

    keep = [c for c in DAM_COLUMNS] + [gdf.geometry.name]
    layer = gdf[keep]
    if own is not None and len(own):
        layer = gpd.GeoDataFrame(pd.concat([own[keep].to_crs(layer.crs), layer], ignore_index=True),
                                 geometry=gdf.geometry.name, crs=layer.crs)
    by_height = bool(np.isfinite(layer["height"].to_numpy(dtype=float)).all())
    if not by_height:
        layer = layer.drop(columns="height")
    return {"path": layer.reset_index(drop=True), "layer": None, "height": None,
            "height_attribute": "height" if by_height else None, "slope_attribute": "slope",
            "name_attribute": "name"}


def own_dams(scene, crs=None):
    """The base scene's own ``[dams]`` lines as :func:`dams_change` combines them (columns ``name``, ``height``
    — NaN when the crest is the lines' Z — and ``slope``), in ``crs`` (the DTM's); None without ``[dams]``."""
    d = getattr(scene, "dams", None)
    if d is None or not is_hazard_scene(scene):
        return None
    from ..common.names import source_name
    from ..inputs.vectors import LINES, attribute_values, feature_names, read_layer

    name = source_name(d.path, "dams")
    gdf = read_layer(d.path, layer=d.layer, name=name, dtm_crs=crs, kinds=LINES, what="dam lines", keep_z=True)
    n = len(gdf)
    out = gdf[[gdf.geometry.name]].copy()
    out["name"] = feature_names(gdf, d.name_attribute, "dam", required=d.name_attribute is not None, source=name)
    if d.height_attribute is not None:
        out["height"] = attribute_values(gdf, d.height_attribute, name=name, what="dam crest height above ground",
                                         unit="m")
    else:
        out["height"] = np.full(n, np.nan if d.height is None else float(d.height))
    if d.slope_attribute is not None:
        out["slope"] = attribute_values(gdf, d.slope_attribute, name=name, what="dam flank slope", unit="degrees",
                                        upper=90.0, upper_open=True)
    else:
        out["slope"] = np.full(n, float(d.slope))
    return out


def check_dam_candidates(base: Base, dams, own=None) -> dict[str, float]:
    """Check the candidate dams against the base's DTM before anything runs (a line outside it, over nodata, a Z
    below the ground ... raise :class:`HazardInputError`, naming the candidates' layer) and return each candidate's
    highest crest above the ground (m). Needs a prepared hazard base; otherwise the crests are the ``height``
    column (NaN where the line's Z is the crest)."""
    heights = {str(n): float(h) for n, h in zip(dams["name"], dams["height"], strict=True)}
    if own is not None and len(own):
        own_by_height = bool(np.isfinite(own["height"].to_numpy(dtype=float)).all())
        if own_by_height != bool(np.isfinite(dams["height"].to_numpy(dtype=float)).all()):
            how = "a height above the ground" if own_by_height else "its lines' Z"
            raise HazardInputError(dams.attrs.get("source", "dam candidates"), "height",
                                   f"the scene's own [dams] take the crest from {how}, the candidates the other way",
                                   "give the candidates their crest the way the scene's dams have it "
                                   "(--dam-height M for a height above the ground)")
        clash = sorted(set(own["name"]) & set(dams["name"]))
        if clash:
            raise HazardInputError(dams.attrs.get("source", "dam candidates"), "name",
                                   f"candidate dam(s) {clash} have the name of a dam of the scene's own [dams]",
                                   "rename the candidates")
    if base.prepared is None:
        return heights
    from ..inputs.dams import prepare_dams
    from ..inputs.vectors import lines_of
    from ..scene.sections import DamsSection
    from .variants import ground_grid

    own_section = base.scene.dams
    change = dams_change(base.scene, dams)
    section = DamsSection(**change, crest_width=own_section.crest_width if own_section is not None else 0.0)
    built, _ = prepare_dams(section, ground_grid(base.prepared), dams.attrs.get("source", "dam candidates"))
    crest = {d.name: d.crest_height[1] for d in built}
    for label, geom in zip(dams["name"], dams.geometry.values, strict=True):
        parts = lines_of(geom)
        names = [label] if len(parts) == 1 else [f"{label}_{j + 1}" for j in range(len(parts))]
        heights[str(label)] = max(crest[n] for n in names)
    return heights


def _default_runner(scene):
    from ..pipeline.run import run_scene

    return run_scene(scene)


def scenario_hash(base_hash: str, screens_gdf, parameters: Mapping[str, float], dams_gdf=None) -> str:
    """sha256 of the scenario's definition: the base scene's hash, its screens and its dams (name, WKB with the
    lines' Z, attributes: a dam's height and slope) and its parameter overrides. Cheap on the client (no scene is
    built), and it changes whenever the scene would; a scenario without dams hashes as it did before there were
    dam candidates, so earlier stores resume."""
    h = hashlib.sha256(base_hash.encode())
    _hash_rows(h, screens_gdf)
    h.update(json.dumps({k: float(v).hex() for k, v in sorted(parameters.items())}).encode())
    if dams_gdf is not None and len(dams_gdf):
        h.update(b"dams")
        _hash_rows(h, dams_gdf)
    return h.hexdigest()


def _hash_rows(h, gdf) -> None:
    if gdf is None:
        return
    for _, row in gdf.iterrows():
        geom = row[gdf.geometry.name]
        attrs = {k: (None if _isnan(v) else v) for k, v in row.items() if k != gdf.geometry.name}
        h.update(json.dumps(attrs, sort_keys=True, default=str).encode())
        h.update(b"" if geom is None else geom.wkb)


def _isnan(v) -> bool:
    try:
        return bool(v != v)
    except Exception:
        return False


def scenario_metrics(result, *, checkpoint: str | None = None, pressure_threshold: float = 30.0) -> dict:
    """The metrics (:data:`METRICS`) of one run: from ``result.summary`` and ``result.maps``.

    ``checkpoint`` names the checkpoint line (default: the first in the summary); metrics that the run does not
    have (no checkpoint, no path line) are NaN.
    """
    summary = result.summary or {}
    cps = summary.get("checkpoints") or {}
    if isinstance(cps, list):  # [{"name": ..., ...}, ...] as run_scene writes it
        cps = {str(c.get("name", f"checkpoint_{k + 1}")): c for k, c in enumerate(cps)}
    cp = cps.get(checkpoint) if checkpoint is not None else (next(iter(cps.values())) if cps else None)
    if checkpoint is not None and cp is None:
        raise HazardInputError("scene", "checkpoint", f"no checkpoint named {checkpoint!r} (has {sorted(cps)})",
                               "name one of the scene's checkpoint lines")
    cp = cp or {}
    maps = result.maps
    # run_scene's summary: "volumes_m3" and "runout": {"runout_m"}; the flat forms are accepted too.
    volume = summary.get("volumes_m3") or summary.get("volume") or {}
    runout = summary.get("runout")
    runout = runout.get("runout_m") if isinstance(runout, dict) else summary.get("runout_m")
    out = {
        "volume_passed": number_or_nan(cp.get("volume_passed_m3")),
        "passed_ratio": number_or_nan(cp.get("ratio_to_released")),
        "checkpoint_peak_speed": number_or_nan(cp.get("peak_speed_m_s")),
        "runout": number_or_nan(runout),
        "pressure_area": math.nan,
        "max_flow_height": math.nan,
        "max_impact_pressure": math.nan,
        "released_volume": number_or_nan(volume.get("released")),
    }
    if maps is not None and "max_impact_pressure" in maps:
        p = maps["max_impact_pressure"].values
        out["pressure_area"] = float(np.count_nonzero(np.nan_to_num(p, nan=-np.inf) > pressure_threshold)
                                     * _cell_area(maps))
        out["max_impact_pressure"] = float(np.nanmax(p)) if np.isfinite(p).any() else math.nan
    if maps is not None and "max_flow_height" in maps:
        h = maps["max_flow_height"].values
        out["max_flow_height"] = float(np.nanmax(h)) if np.isfinite(h).any() else math.nan
    return out


def number_or_nan(v) -> float:
    try:
        return float(v) if v is not None else math.nan
    except (TypeError, ValueError):
        return math.nan


def _cell_area(maps: xr.Dataset) -> float:
    """Cell area (m²) from the grid's coordinate spacing (the coordinates are the one source of the cell size)."""
    x, y = maps["x"].values, maps["y"].values
    dx = abs(float(x[1] - x[0])) if x.size > 1 else 1.0
    dy = abs(float(y[1] - y[0])) if y.size > 1 else 1.0
    return dx * dy


def file_name(key: str) -> str:
    """A safe, unique file name for a scenario key (readable part plus a short hash of the key)."""
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", key)[:80]
    return f"{safe}-{hashlib.sha256(key.encode()).hexdigest()[:8]}.nc"


def run_scenario(base, task: dict, runner: Callable | None = None, store: str | None = None) -> dict:
    """Run one scenario on a worker and return its record (never raises for a failing scenario).

    ``task`` holds ``key``, ``combination``, ``member``, ``parameters``, ``screens`` and ``dams`` (GeoDataFrames or
    None) and their scene changes, ``scenario_hash``, ``checkpoint`` and ``pressure_threshold``. With ``store`` (a
    folder) the maps are written to ``store/<file>.nc`` (atomically: a temporary name, then renamed) before the
    record is returned.
    """
    if not isinstance(base, Base):
        base = Base(base)
    threads = task.get("numba_threads")
    if threads:
        import numba

        # Per calling thread: scenarios side by side share the cores instead of each spreading over all.
        numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    t0 = time.perf_counter()
    c0 = time.thread_time()
    p0 = time.process_time()
    record = {"key": task["key"], "combination": task["combination"], "member": task["member"],
              "parameters": dict(task["parameters"]), "scenario_hash": task["scenario_hash"],
              "scene_hash": "", "status": "ok", "error": "", "file": "", "dams": list(task.get("dam_names", [])),
              **dict(task.get("costs", {}))}
    try:
        screens = task["screens"]
        if screens is not None:
            _placements.check_polygons(screens, source=f"candidate screens of {task['combination']}")
        changes = {"screens": task.get("screens_change", screens)}
        if task.get("dams") is not None:
            changes["dams"] = task.get("dams_change", task["dams"])
        parameters = dict(task["parameters"])
        if screens is None:
            # a member's screen drainage (open fraction, clogging depth ...) has no screens to act on here: the
            # baseline and dam-only placements run as they are (their record keeps the member's values)
            parameters = {k: v for k, v in parameters.items() if key_owner(k)[0] != "screens"}
        scene = base.scene.replace(**changes, **parameters)
        record["scene_hash"] = scene.hash()
        if runner is not None:
            result = runner(scene)
        elif base.prepared is not None:
            from .variants import run_variant

            result = run_variant(base.prepared, scene)
        else:
            result = _default_runner(scene)
        record.update(scenario_metrics(result, checkpoint=task.get("checkpoint"),
                                       pressure_threshold=task.get("pressure_threshold", 30.0)))
        record["summary"] = jsonable(result.summary)
        if store is not None and result.maps is not None:
            record["file"] = file_name(task["key"])
            _write_maps(result.maps, os.path.join(store, record["file"]), record)
    except Exception as exc:  # a failing scenario is a result, not a crash of the ensemble
        record["status"] = "failed"
        record["error"] = failure(exc)
        record["traceback"] = traceback.format_exc(limit=6)
    record["wall_time"] = time.perf_counter() - t0
    record["cpu_time"] = time.thread_time() - c0
    # every thread of the worker process (the kernels', Dask's): a run's whole cost when the process runs one
    # scenario at a time, as a LocalCluster of single-threaded process workers does
    record["process_cpu_time"] = time.process_time() - p0
    return record


def _write_maps(maps: xr.Dataset, path: str, record: dict) -> None:
    ds = maps.copy()
    ds.attrs = dict(maps.attrs)
    ds.attrs.update({"scenario": record["key"], "screens": record["combination"], "member": record["member"],
                     "scenario_hash": record["scenario_hash"], "scene_hash": record["scene_hash"],
                     "scenario_parameters": json.dumps(record["parameters"])})
    ds.attrs = {k: (json.dumps(v) if isinstance(v, (dict, list, tuple, bool)) or v is None else v)
                for k, v in ds.attrs.items()}
    import dask

    # Each scenario writes its own file: a process-local lock is enough (HDF5 is not thread-safe), and the
    # synchronous scheduler keeps xarray from asking the cluster for a distributed lock from inside a task.
    with _WRITE_LOCK, dask.config.set(scheduler="synchronous"):
        replace_atomically(path, lambda tmp: write_netcdf(ds, tmp))


__all__ = ["BASELINE", "CONDUCTIVITY_COLUMN", "COSTS", "DAM_COLUMNS", "THICKNESS_COLUMN", "METRICS", "OBJECTIVES", "Base", "Scenario", "check_dam_candidates",
           "dams_change", "file_name", "is_hazard_scene", "make_base", "measure_limits", "own_dams", "run_scenario",
           "scenario_hash", "scenario_metrics", "scenarios", "screens_change"]
