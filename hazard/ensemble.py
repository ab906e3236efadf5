"""Placement ensembles on Dask: run a base scene under every combination of candidate measures — drainage screens,
dams and walls — (and a baseline without any), optionally each under sampled uncertain parameters, and rank the
placements.

The pieces:

- :func:`scenarios` lists what to run: every combination of up to ``max_measures`` candidates, at most
  ``max_screens`` of them screens (plus the baseline, no measure), times ``members`` samples of the uncertain
  parameters (:mod:`hazard.sampling`). Screens are polygons (the scene's ``[screens]``), dams lines (its ``[dams]``:
  a wall is a dam line set to deflect; :func:`hazard.placements.dam_candidates`); a dam scenario's scene has the
  base's own dams and the candidates in one ``[dams]`` layer, and its raised bed is computed on the base's DTM in
  the task (:mod:`hazard.variants`).
- :func:`run_ensemble` runs them on a Dask cluster (a ``LocalCluster`` by default, or a scheduler address, or a
  ``distributed.Client`` — one code path), writing each scenario to the store as it finishes:
  ``OUT/scenarios/<file>.nc`` (its hazard maps, metrics in the attributes) and ``OUT/index.json`` (one record per
  scenario: status, error, metrics, hashes). An interrupted run resumes: a scenario whose key and scenario hash are
  in the index with status ``ok`` and whose file exists is not run again. A scenario that fails (a solver error,
  a bad polygon) is recorded with its error; the others finish.
- The result (:class:`EnsembleResult`): an ``xarray.Dataset`` with a ``scenario`` dimension holding the metrics,
  the ranking of placements (:func:`rank`, printed as the thesis's Table 5.2 by :func:`format_table`), full
  hazard maps of the baseline and the best few, and for uncertain ensembles the probability-of-exceedance maps
  per placement (:mod:`hazard.probability`).

Metrics per scenario (all lower is better, so every objective is minimised):

========================  =====  ===============================================================
``volume_passed``         m³     volume passed through the checkpoint line (its discharge integral)
``passed_ratio``          1      that volume over the released volume
``checkpoint_peak_speed`` m/s    peak speed at the checkpoint line
``runout``                m      runout along the scene's path line
``pressure_area``         m²     map area where ``max_impact_pressure`` exceeds ``pressure_threshold`` (kPa)
``max_flow_height``       m      the map's maximum
``max_impact_pressure``   kPa    the map's maximum
``released_volume``       m³     volume released
``wall_time``             s      the scenario's run time on its worker
``cpu_time``              s      CPU time of the worker thread that ran it
``screen_area``           m²     cost: total plan area of its screens
``dam_length``            m      cost: total length of its dams and walls
``dam_crest_height``      m      cost: the highest crest of its dams above the ground (NaN without a dam)
========================  =====  ===============================================================

The scene is duck-typed on :class:`hazard.Scene`: ``scene.replace(screens=..., **parameters)`` gives the scenario's
scene (with ``dams=...`` too when it has candidate dams), ``scene.hash()`` its hash; the runner (default
:func:`hazard.run_scene`) returns an object with ``.maps`` (an ``xarray.Dataset`` on the DTM grid) and
``.summary`` (a dict with ``checkpoints``, ``runout_m``, ``volume``).
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import math
import os
import re
import sys
import threading
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from . import placements as _placements
from . import probability as _probability
from .errors import HazardInputError
from .grid import write_netcdf
from .sampling import check_distributions, parse_distribution, sample_member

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
#: What an ensemble writes into its folder (``scenarios`` is a folder of one NetCDF file per scenario).
STORE_FILES = ("index.json", "scenarios", "ensemble.nc", "ranking.nc", "ranking.txt", "probability.nc")
INDEX_VERSION = 1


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


# ----------------------------------------------------------------------------------------------- running one

_WRITE_LOCK = threading.Lock()  # HDF5 is not thread-safe: one NetCDF write at a time per worker process


@dataclass
class Base:
    """What every worker receives once: the base scene (without screens) and, for hazard scenes run by the
    default runner, its preparation (DTM read and checked, layers checked, release seeded)."""

    scene: object
    prepared: object = None


def _is_hazard_scene(scene) -> bool:
    from .scene import Scene

    return isinstance(scene, Scene)


#: The objectives measured at a checkpoint line: a scene without one cannot answer them.
CHECKPOINT_OBJECTIVES = ("volume_passed", "passed_ratio", "checkpoint_peak_speed")


def check_study_scene(scene, objective: str, *, screens: bool = True) -> None:
    """Refuse, before anything runs, a scene that cannot answer ``objective`` (one measured at a checkpoint line,
    and the scene has no ``[checkpoints]``), or one that ``debrisflow run`` would refuse once the placements'
    screens are in it (screens without a ``[pore_pressure]`` section): :class:`HazardInputError`, exit 2 on the
    command line. ``screens``: the placements hold screens. Scenes of other runners are left to them."""
    if not _is_hazard_scene(scene):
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
    if runner is None and _is_hazard_scene(base):
        from .prepare import prepare

        prepared = prepare(base)
    return Base(base, prepared)


def screens_change(scene, gdf):
    """The ``screens=`` change that puts the candidates ``gdf`` (or none) in place.

    For a :class:`hazard.Scene` the new section is the polygons alone (no ``layer``), with the scene's own
    ``permeability_attribute`` if the candidates carry that column (else the screens drain with the scene's
    pore-pressure permeability)."""
    if gdf is None or not _is_hazard_scene(scene):
        return gdf
    own = scene.screens.permeability_attribute if scene.screens is not None else None
    return {"path": gdf, "layer": None, "permeability_attribute": own if own in gdf.columns else None}


#: The columns a scenario's ``[dams]`` layer carries (besides the geometry): what :func:`dams_change` names.
DAM_COLUMNS = ("name", "height", "slope")


def dams_change(scene, gdf, own=None):
    """The ``dams=`` change that puts the candidate dams ``gdf`` (:func:`hazard.placements.dam_candidates`: columns
    ``name``, ``height`` m, ``slope`` degrees) in place beside the base scene's own dams ``own`` (the same columns,
    :func:`own_dams`; None if it has none).

    For a :class:`hazard.Scene` the new ``[dams]`` is one in-memory layer of both, its crest from the ``height``
    column (every line's height above the ground) or, when the candidates have no height, from the lines' Z; the
    base's ``crest_width`` and its other keys stay."""
    if gdf is None or not _is_hazard_scene(scene):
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
    if d is None or not _is_hazard_scene(scene):
        return None
    from .prepare import feature_names, source_name
    from .vectors import LINES, attribute_values, read_layer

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
    heights = {str(n): float(h) for n, h in zip(dams["name"], dams["height"])}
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
    from .dams import prepare_dams
    from .scene import DamsSection
    from .variants import ground_grid
    from .vectors import lines_of

    own_section = base.scene.dams
    change = dams_change(base.scene, dams)
    section = DamsSection(**change, crest_width=own_section.crest_width if own_section is not None else 0.0)
    built, _ = prepare_dams(section, ground_grid(base.prepared), dams.attrs.get("source", "dam candidates"))
    crest = {d.name: d.crest_height[1] for d in built}
    for label, geom in zip(dams["name"], dams.geometry.values):
        parts = lines_of(geom)
        names = [label] if len(parts) == 1 else [f"{label}_{j + 1}" for j in range(len(parts))]
        heights[str(label)] = max(crest[n] for n in names)
    return heights


def _default_runner(scene):
    from . import run_scene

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
        "volume_passed": _num(cp.get("volume_passed_m3")),
        "passed_ratio": _num(cp.get("ratio_to_released")),
        "checkpoint_peak_speed": _num(cp.get("peak_speed_m_s")),
        "runout": _num(runout),
        "pressure_area": math.nan,
        "max_flow_height": math.nan,
        "max_impact_pressure": math.nan,
        "released_volume": _num(volume.get("released")),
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


def _num(v) -> float:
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


def _file_name(key: str) -> str:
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
        scene = base.scene.replace(**changes, **task["parameters"])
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
        record["summary"] = _jsonable(result.summary)
        if store is not None and result.maps is not None:
            record["file"] = _file_name(task["key"])
            _write_maps(result.maps, os.path.join(store, record["file"]), record)
    except Exception as exc:  # a failing scenario is a result, not a crash of the ensemble
        record["status"] = "failed"
        record["error"] = f"{type(exc).__name__}: {exc}"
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
    tmp = path + ".part"
    import dask

    # Each scenario writes its own file: a process-local lock is enough (HDF5 is not thread-safe), and the
    # synchronous scheduler keeps xarray from asking the cluster for a distributed lock from inside a task.
    with _WRITE_LOCK, dask.config.set(scheduler="synchronous"):
        write_netcdf(ds, tmp)
    os.replace(tmp, path)


def _jsonable(obj):
    """A JSON-safe copy of a summary: numpy scalars and arrays to Python, non-finite floats to None."""
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if obj is None or isinstance(obj, (str, int, bool)):
        return obj
    return str(obj)


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


# ---------------------------------------------------------------------------------------------- the cluster

@contextmanager
def connect(client=None, scheduler: str | None = None, *, n_workers: int | None = None,
            threads_per_worker: int = 1, processes: bool = True):
    """A ``distributed.Client``: the one given, one connected to ``scheduler`` (an address), or a new
    ``LocalCluster`` with ``n_workers`` (default: the machine's cores) single-threaded workers, processes by
    default (``processes=False`` runs workers as threads in this process, which the nogil kernels allow).
    Clusters and clients made here are closed on exit; a given client is left open."""
    import distributed

    if client is not None:
        yield client
        return
    if scheduler:
        c = distributed.Client(scheduler, set_as_default=False)
        try:
            yield c
        finally:
            c.close()
        return
    import logging

    import dask

    n = n_workers or max(os.cpu_count() or 1, 1)
    # One scenario at a time per worker thread (no tasks queued on a worker): scenarios are long, and a worker
    # that dies (killed, out of memory) then takes down only the scenario it was running.
    with dask.config.set({"distributed.scheduler.worker-saturation": 1.0}):
        cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=threads_per_worker,
                                           processes=processes, dashboard_address=":0", silence_logs=logging.ERROR)
    c = distributed.Client(cluster, set_as_default=False)
    try:
        yield c
    finally:
        c.close()
        cluster.close()


def collect(client, futures: Mapping, failed: Callable, *, progress: bool = True, label: str = "") -> list:
    """The results of ``futures`` (``{future: task}``) as they complete, in that order: a future that raises (its
    worker died, its task could not be unpickled) gives ``failed(task, exc)`` instead. With ``progress`` one stderr
    line, ``label`` before the count. On an interrupt the futures are cancelled. Records carry ``status``."""
    import distributed

    out = []
    t0 = time.perf_counter()
    try:
        for f in distributed.as_completed(list(futures), loop=client.loop):
            try:
                rec = f.result()
            except Exception as exc:
                rec = failed(futures[f], exc)
            out.append(rec)
            if progress:
                bad = sum(r["status"] != "ok" for r in out)
                print(f"\r  {label}{len(out)}/{len(futures)} runs, {bad} failed, {time.perf_counter() - t0:6.1f} s  ",
                      end="", file=sys.stderr, flush=True)
    except BaseException:
        client.cancel(list(futures))
        raise
    if progress:
        print(file=sys.stderr)
    return out


# --------------------------------------------------------------------------------------------- the ensemble

@dataclass
class EnsembleResult:
    """What :func:`run_ensemble` returns.

    scenarios : ``xarray.Dataset`` with dim ``scenario`` (metrics and costs of :data:`METRICS`; coords ``screens``
        — the placement: its measures joined by ``+`` —, ``n_measures``, ``n_screens``, ``n_dams``, ``dams``,
        ``member``, ``param_<name>``, ``scenario_hash``, ``scene_hash``, ``status``, ``error``, ``notes``).
    ranking : ``xarray.Dataset`` with dim ``placement`` (:func:`rank`).
    maps : ``{combination: Dataset}`` full hazard maps (member 0) of the baseline and the best few.
    probability : ``xarray.Dataset`` of exceedance maps per placement (dim ``screens``), or None if the ensemble
        has one member.
    out_dir : the store; failed : the number of failed scenarios; wall_time : s, the whole run.
    """

    scenarios: xr.Dataset
    ranking: xr.Dataset
    maps: dict
    probability: xr.Dataset | None
    out_dir: str
    failed: int
    wall_time: float
    objective: str = "volume_passed"
    ran: int = 0
    skipped: int = 0

    def table(self) -> str:
        """The ranking as a printed table (the thesis's Table 5.2)."""
        return format_table(self.ranking, self.objective)

    def load_maps(self, key: str) -> xr.Dataset:
        """The hazard maps of scenario ``key`` from the store."""
        return load_maps(self.out_dir, key)


def run_ensemble(scene, candidates=None, *, max_screens: int | None = None, members: int = 1,
                 parameters: Mapping[str, tuple] | None = None, seed: int = 0,
                 objective: str = "volume_passed", checkpoint: str | None = None,
                 pressure_threshold: float = 30.0, thresholds: Mapping[str, Sequence[float]] | None = None,
                 out_dir: str | os.PathLike | None = None, client=None, scheduler: str | None = None,
                 n_workers: int | None = None, processes: bool = True, runner: Callable | None = None,
                 resume: bool = True, keep_maps: int = 3, baseline: bool = True,
                 combinations: Sequence[Sequence[str]] | None = None, numba_threads: int | None = None,
                 progress: bool = True, overwrite: bool = False, option: str | None = None, dams=None,
                 max_measures: int | None = None) -> EnsembleResult:
    """Run a placement ensemble of ``scene`` and rank the placements.

    candidates : GeoDataFrame of candidate screens (``name`` column, polygons; see :mod:`hazard.placements`).
    dams : GeoDataFrame of candidate dams and walls (lines; ``name``, ``height`` m above the ground or NaN for the
        line's Z as crest, ``slope`` degrees: :func:`hazard.placements.dam_candidates` makes one from a layer).
        Names are unique over both kinds. The base scene's own ``[dams]`` stay in every scenario.
    max_measures, max_screens : combinations of up to ``max_measures`` candidates, at most ``max_screens`` of them
        screens (:func:`measure_limits`: each defaults to the other, both to 1: singles); with ``baseline`` the run
        without any.
    combinations : explicit combinations instead (e.g. ``["none", "s1150", "s1150+s1300", "Dam+s1300"]``).
    members, parameters, seed : ``members`` samples per combination of ``{name: distribution}``
        (:mod:`hazard.sampling`), passed to ``scene.replace`` as overrides.
    objective : the metric ranked by (minimised), one of :data:`OBJECTIVES`.
    checkpoint : the checkpoint line's name (default: the scene's first); pressure_threshold : kPa, for
        ``pressure_area``; thresholds : ``{layer: thresholds}`` for the probability maps.
    out_dir : the store (default ``ensemble-out``): a new or empty folder, or an ensemble store of this program
        (its marker file, :mod:`hazard.outdir`); ``overwrite`` also allows other files beside it, never replacing
        them. resume : skip scenarios already done there.
    client / scheduler / n_workers / processes : where it runs (:func:`connect`).
    runner : ``runner(scene) -> result`` (default :func:`hazard.run_scene`); must be picklable for processes.
    keep_maps : full maps are loaded for the baseline and this many best placements.
    numba_threads : threads of the core's parallel kernels per scenario; default: the machine's cores shared
        among the cluster's worker threads (1 each when there are as many workers as cores).
    """
    t_start = time.perf_counter()
    if objective not in OBJECTIVES:
        raise HazardInputError("ensemble", "objective", f"unknown objective {objective!r}",
                               f"choose one of {', '.join(OBJECTIVES)}")
    check_study_scene(scene, objective, screens=candidates is not None)
    from .outdir import check_output_folder

    folder = check_output_folder(out_dir or "ensemble-out", kind="ensemble", outputs=STORE_FILES,
                                 overwrite=overwrite, option="--out" if option is None else option)
    out_dir = os.fspath(folder.path)
    store = os.path.join(out_dir, "scenarios")
    folder.mark(list(STORE_FILES))  # before the first scenario, so an interrupted store is still recognised
    os.makedirs(store, exist_ok=True)
    candidates = _placements.named(candidates) if candidates is not None else None
    if dams is not None:
        source = dams.attrs.get("source", "dam candidates")
        dams = _placements.dam_candidates(dams)
        dams.attrs["source"] = source
    kinds = {n: "screen" for n in (candidates["name"] if candidates is not None else [])}
    for n in (dams["name"] if dams is not None else []):
        if n in kinds:
            raise HazardInputError(dams.attrs.get("source", "dam candidates"), "name", f"dam candidate {n!r} has "
                                   "the name of a candidate screen", "give every candidate its own name")
        kinds[n] = "dam"
    todo = scenarios(list(kinds), max_screens=max_screens, max_measures=max_measures, members=members,
                     parameters=parameters, seed=seed, baseline=baseline, combinations=combinations, kinds=kinds)
    base = make_base(scene, runner)
    base_hash = base.scene.hash()
    own = None
    crests: dict[str, float] = {}
    if dams is not None:
        if _is_hazard_scene(base.scene):
            crs = base.prepared.grid.crs if base.prepared is not None else _dtm_crs(base.scene)
            own = own_dams(base.scene, crs)
            source = dams.attrs.get("source", "dam candidates")
            dams = _placements.named(dams, crs=crs)  # into the DTM's CRS, beside the scene's own dams
            dams.attrs["source"] = source
        crests = check_dam_candidates(base, dams, own)
    tasks = []
    for sc in todo:
        gdf = _subset(candidates, [n for n in sc.measures if kinds[n] == "screen"])
        dgdf = _subset(dams, [n for n in sc.measures if kinds[n] == "dam"])
        tasks.append({"key": sc.key, "combination": sc.combination, "member": sc.member,
                      "parameters": dict(sc.parameters), "screens": gdf,
                      "screens_change": screens_change(scene, gdf), "dams": dgdf,
                      "dams_change": dams_change(base.scene, dgdf, own),
                      "dam_names": [] if dgdf is None else [str(n) for n in dgdf["name"]],
                      "costs": _costs(gdf, dgdf, crests),
                      "scenario_hash": scenario_hash(base_hash, gdf, sc.parameters, dgdf),
                      "checkpoint": checkpoint, "pressure_threshold": float(pressure_threshold)})
    index_path = os.path.join(out_dir, "index.json")
    index = _read_index(index_path) if resume else {"version": INDEX_VERSION, "scenarios": {}}
    index["base_scene_hash"] = base_hash
    records: dict[str, dict] = {}
    pending = []
    for t in tasks:
        old = index["scenarios"].get(t["key"])
        if (resume and old and old.get("status") == "ok" and old.get("scenario_hash") == t["scenario_hash"]
                and old.get("file") and os.path.exists(os.path.join(store, old["file"]))):
            records[t["key"]] = old
        else:
            pending.append(t)
    skipped = len(tasks) - len(pending)
    if progress and skipped:
        print(f"resuming: {skipped} of {len(tasks)} scenarios already done in {out_dir}", file=sys.stderr)
    if pending:
        with connect(client, scheduler, n_workers=n_workers or min(os.cpu_count() or 1, len(pending)),
                     processes=processes) as c:
            if numba_threads is None:
                # On our own LocalCluster the cores are shared out among its worker threads; on a given
                # cluster (whose machines we do not know) each scenario takes one kernel thread.
                slots = sum(c.nthreads().values()) or 1
                own = client is None and not scheduler
                numba_threads = max(1, (os.cpu_count() or 1) // slots) if own else 1
            for t in pending:
                t["numba_threads"] = int(numba_threads)
            _run_pending(c, base, pending, runner, store, index, index_path, records, progress)
    for t in tasks:  # the costs and kinds follow from the candidates, also for scenarios resumed from the store
        records[t["key"]].update({"dams": t["dam_names"], **t["costs"]})
    index["scenarios"].update(records)
    _write_index(index_path, index)
    ds = scenario_dataset([records[t["key"]] for t in tasks], parameters or {})
    ranking = rank(ds, objective)
    maps = {}
    for combo in _best(ranking, keep_maps, baseline):
        key = f"{combo}#m000"
        if key in records and records[key].get("status") == "ok" and records[key].get("file"):
            maps[combo] = load_maps(out_dir, key)
    prob = None
    if members > 1:
        prob = probability_maps(out_dir, ds, thresholds)
    result = EnsembleResult(scenarios=ds, ranking=ranking, maps=maps, probability=prob, out_dir=out_dir,
                            failed=int((ds["status"] != "ok").sum()), wall_time=time.perf_counter() - t_start,
                            objective=objective, ran=len(pending), skipped=skipped)
    write(result)
    return result


def _dtm_crs(scene):
    """The CRS of a hazard scene's DTM (read for it: the base is not prepared when a runner of its own runs it)."""
    from .grid import DtmGrid
    from .prepare import source_name

    return DtmGrid.open(scene.dtm.path, source_name(scene.dtm.path, "dtm")).crs


def _subset(gdf, names: list[str]):
    """The rows of ``gdf`` named ``names``, in that order (the combination's: candidate order); None for none."""
    if not names:
        return None
    return gdf.set_index("name").loc[names].reset_index()


def _costs(screens, dams, crests: Mapping[str, float]) -> dict:
    """A placement's costs (:data:`COSTS`): its screens' plan area (m²), its dams' length (m) and highest crest
    above the ground (m, NaN without a dam)."""
    crest = [crests.get(str(n), math.nan) for n in dams["name"]] if dams is not None else []
    return {"screen_area": float(screens.geometry.area.sum()) if screens is not None else 0.0,
            "dam_length": float(dams.geometry.length.sum()) if dams is not None else 0.0,
            "dam_crest_height": float(np.nanmax(crest)) if np.isfinite(crest).any() else math.nan}


def _run_pending(client, base, pending, runner, store, index, index_path, records, progress):
    """Submit the pending scenarios; record each as it completes (the index is rewritten every time)."""
    import distributed

    # The prepared base (terrain, checked layers, seeded nodes) goes to the cluster once; tasks carry only their
    # changes (screens and parameters). It is a task's result, not scattered data: if the workers holding it die
    # (killed, out of memory), the scheduler computes it again from the task instead of cancelling every
    # scenario that needs it.
    base = client.submit(_identity, base, pure=False, key=f"ensemble-base-{_token()}")
    futures = {}
    for t in pending:
        # Named after the scenario and its store, so the dashboard shows which scenario runs and two
        # ensembles on one cluster never share a task.
        tag = hashlib.sha256((t["key"] + t["scenario_hash"] + os.path.abspath(store)).encode()).hexdigest()[:16]
        f = client.submit(run_scenario, base, t, runner, store, pure=False, key=f"scenario-{tag}")
        futures[f] = t
    bar = _Progress(len(pending), progress)
    try:
        for f in distributed.as_completed(list(futures), loop=client.loop):
            t = futures[f]
            try:
                rec = f.result()
            except Exception as exc:  # the worker died or the task could not be unpickled
                rec = {"key": t["key"], "combination": t["combination"], "member": t["member"],
                       "parameters": t["parameters"], "scenario_hash": t["scenario_hash"], "scene_hash": "",
                       "status": "failed", "error": f"{type(exc).__name__}: {exc}", "file": "", "wall_time": 0.0}
            records[t["key"]] = rec
            index["scenarios"][t["key"]] = rec
            _write_index(index_path, index)
            bar.update(rec)
    except BaseException:
        client.cancel(list(futures))
        raise
    finally:
        bar.close()


def _identity(value):
    return value


def _token() -> str:
    return hashlib.sha256(f"{os.getpid()}-{time.time_ns()}".encode()).hexdigest()[:16]


class _Progress:
    """One stderr line: scenarios done of total, failures, elapsed and estimated remaining time."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled, self.done, self.failed = total, enabled, 0, 0
        self.t0 = time.perf_counter()

    def update(self, rec: dict) -> None:
        self.done += 1
        self.failed += rec.get("status") != "ok"
        if not self.enabled:
            return
        el = time.perf_counter() - self.t0
        eta = el / self.done * (self.total - self.done)
        width = 24
        fill = int(width * self.done / self.total)
        print(f"\r  [{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} scenarios, "
              f"{self.failed} failed, {el:6.1f} s elapsed, ~{eta:5.0f} s left  ", end="", file=sys.stderr,
              flush=True)

    def close(self) -> None:
        if self.enabled and self.done:
            print(file=sys.stderr)


def _read_index(path: str) -> dict:
    if not os.path.exists(path):
        return {"version": INDEX_VERSION, "scenarios": {}}
    try:
        with open(path) as f:
            index = json.load(f)
    except (OSError, json.JSONDecodeError):
        return {"version": INDEX_VERSION, "scenarios": {}}  # a torn index: run everything again
    if index.get("version") != INDEX_VERSION or not isinstance(index.get("scenarios"), dict):
        return {"version": INDEX_VERSION, "scenarios": {}}
    return index


def _write_index(path: str, index: dict) -> None:
    tmp = path + ".part"
    with open(tmp, "w") as f:
        json.dump(index, f, indent=1, default=_json_default)
    os.replace(tmp, path)


def load_maps(out_dir: str, key: str) -> xr.Dataset:
    """The hazard maps of scenario ``key`` from the store in ``out_dir``, loaded into memory: float32 (the store's
    type, :func:`hazard.grid.write_netcdf`), with the DTM's CRS (``.rio.crs``)."""
    index = _read_index(os.path.join(out_dir, "index.json"))
    rec = index["scenarios"].get(key)
    if not rec or not rec.get("file"):
        raise KeyError(f"scenario {key!r} has no maps in {out_dir}")
    # "all": a store written before spatial_ref was named a coordinate in the file still reads georeferenced
    return xr.load_dataset(os.path.join(out_dir, "scenarios", rec["file"]), decode_coords="all")


# ------------------------------------------------------------------------------------------ results as data

def scenario_dataset(records: Sequence[dict], parameters: Mapping[str, tuple] | None = None) -> xr.Dataset:
    """The scenario records as a Dataset with dim ``scenario`` (see :class:`EnsembleResult`)."""
    keys = [r["key"] for r in records]
    n_measures = [0 if r["combination"] == BASELINE else r["combination"].count("+") + 1 for r in records]
    n_dams = [len(r.get("dams") or []) for r in records]
    coords = {
        "scenario": ("scenario", keys, {"long_name": "scenario key: measures combination and member"}),
        "screens": ("scenario", [r["combination"] for r in records],
                    {"long_name": "candidate measures in place (screens and dams), joined by '+' ('none': "
                                  "baseline)"}),
        "n_measures": ("scenario", n_measures, {"long_name": "number of measures", "units": "1"}),
        "n_screens": ("scenario", [m - d for m, d in zip(n_measures, n_dams)],
                      {"long_name": "number of screens", "units": "1"}),
        "n_dams": ("scenario", n_dams, {"long_name": "number of dams and walls", "units": "1"}),
        "dams": ("scenario", ["+".join(r.get("dams") or []) for r in records],
                 {"long_name": "the candidate dams among the measures, joined by '+'"}),
        "member": ("scenario", [int(r["member"]) for r in records], {"long_name": "ensemble member index"}),
        "scenario_hash": ("scenario", [r.get("scenario_hash", "") for r in records],
                          {"long_name": "sha256 of the scenario definition (base scene hash, screens, dams, "
                                        "parameters)"}),
        "scene_hash": ("scenario", [r.get("scene_hash", "") for r in records],
                       {"long_name": "hash of the scenario's scene (scene.hash())"}),
        "status": ("scenario", [r.get("status", "failed") for r in records], {"long_name": "ok or failed"}),
        "error": ("scenario", [r.get("error", "") for r in records], {"long_name": "error of a failed scenario"}),
        "notes": ("scenario", [" | ".join((r.get("summary") or {}).get("notes") or []) for r in records],
                  {"long_name": "what a reader of the scenario's maps must know (its summary's notes, joined "
                                "by ' | ')"}),
    }
    for name in sorted(parameters or {}):
        dist = (parameters or {})[name]
        coords[f"param_{name}"] = ("scenario", [float(r["parameters"].get(name, math.nan)) for r in records],
                                   {"long_name": f"sampled {name}", "distribution": json.dumps(list(dist))})
    data = {m: ("scenario", np.array([_num(r.get(m)) for r in records], dtype=np.float64),
                {"units": u, "long_name": ln}) for m, (u, ln) in METRICS.items()}
    return xr.Dataset(data, coords=coords, attrs={"title": "placement ensemble: metrics per scenario"})


def rank(ds: xr.Dataset, objective: str = "volume_passed") -> xr.Dataset:
    """Rank the placements (combinations of measures) by the mean of ``objective`` over their ok members.

    Returns a Dataset with dim ``placement`` (sorted: baseline first, then by number of measures, best first),
    the mean of every metric, ``members_ok``/``members_failed``, ``margin`` (baseline minus placement, in the
    objective's units: positive is better than the baseline), ``relative_margin`` (margin over the baseline)
    and ``rank`` (1 = best among placements with the same number of measures; 0 for the baseline; ties on the
    objective go to the shorter runout, then the smaller pressure area). Placements with no ok member get NaN
    metrics and rank -1.
    """
    combos = list(dict.fromkeys(ds["screens"].values.tolist()))
    ok = ds["status"].values == "ok"
    screens = ds["screens"].values
    n_dams = ds["n_dams"].values if "n_dams" in ds.coords else np.zeros(screens.size, dtype=int)
    dams = ds["dams"].values if "dams" in ds.coords else np.full(screens.size, "")
    rows = []
    for c in combos:
        sel = (screens == c) & ok
        first = int(np.flatnonzero(screens == c)[0])
        n = 0 if c == BASELINE else c.count("+") + 1
        row = {"placement": c, "n_measures": n, "n_screens": n - int(n_dams[first]), "n_dams": int(n_dams[first]),
               "dams": str(dams[first]),
               "members_ok": int(sel.sum()), "members_failed": int(((screens == c) & ~ok).sum())}
        for m in METRICS:
            # a cost is the placement's, whatever its members did
            v = ds[m].values[screens == c] if m in COSTS else ds[m].values[sel]
            v = v[np.isfinite(v)]
            row[m] = float(v.mean()) if v.size else math.nan
        rows.append(row)
    base = next((r for r in rows if r["placement"] == BASELINE), None)
    b = base[objective] if base else math.nan
    for r in rows:
        r["margin"] = b - r[objective]
        r["relative_margin"] = r["margin"] / b if b and np.isfinite(b) and b != 0 else math.nan
    def order(r):
        # Ties on the objective (e.g. several pairs that let nothing pass) go to the shorter runout, then the
        # smaller area above the pressure threshold.
        v = r[objective]
        tie = tuple(r[m] if np.isfinite(r[m]) else math.inf for m in ("runout", "pressure_area"))
        return (r["n_measures"], 0 if np.isfinite(v) else 1, v if np.isfinite(v) else 0.0) + tie + (r["placement"],)
    rows.sort(key=order)
    for n in {r["n_measures"] for r in rows}:
        k = 1
        for r in rows:
            if r["n_measures"] != n:
                continue
            if r["placement"] == BASELINE:
                r["rank"] = 0
            elif np.isfinite(r[objective]):
                r["rank"] = k
                k += 1
            else:
                r["rank"] = -1
    data = {m: ("placement", [r[m] for r in rows], {"units": u, "long_name": f"mean over members: {ln}"})
            for m, (u, ln) in METRICS.items()}
    units = METRICS[objective][0]
    data["margin"] = ("placement", [r["margin"] for r in rows],
                      {"units": units, "long_name": f"baseline {objective} minus the placement's (positive: better)"})
    data["relative_margin"] = ("placement", [r["relative_margin"] for r in rows],
                               {"units": "1", "long_name": "margin over the baseline's value"})
    data["rank"] = ("placement", [r["rank"] for r in rows],
                    {"long_name": "rank among placements with as many measures (1 best, 0 baseline, -1 failed)"})
    return xr.Dataset(data, coords={
        "placement": ("placement", [r["placement"] for r in rows],
                      {"long_name": "combination of measures (screens and dams)"}),
        "n_measures": ("placement", [r["n_measures"] for r in rows], {"units": "1"}),
        "n_screens": ("placement", [r["n_screens"] for r in rows], {"units": "1"}),
        "n_dams": ("placement", [r["n_dams"] for r in rows], {"units": "1"}),
        "dams": ("placement", [r["dams"] for r in rows], {"long_name": "its dams, joined by '+'"}),
        "members_ok": ("placement", [r["members_ok"] for r in rows]),
        "members_failed": ("placement", [r["members_failed"] for r in rows]),
    }, attrs={"objective": objective, "objective_units": units})


def best(ranking: xr.Dataset, n_screens: int) -> str | None:
    """The best placement with ``n_screens`` measures (screens and dams; None if none ran)."""
    sel = (_n_measures(ranking) == n_screens) & (ranking["rank"].values == 1)
    return str(ranking["placement"].values[sel][0]) if sel.any() else None


def _n_measures(ranking: xr.Dataset) -> np.ndarray:
    """Measures per placement (a ranking written before dams counts screens only)."""
    return (ranking["n_measures"] if "n_measures" in ranking.coords else ranking["n_screens"]).values


def _best(ranking: xr.Dataset, k: int, baseline: bool) -> list[str]:
    """The baseline and the ``k`` best placements overall (by the objective)."""
    obj = ranking.attrs["objective"]
    p = ranking["placement"].values
    v = ranking[obj].values
    cand = [(v[i], str(p[i])) for i in range(p.size) if p[i] != BASELINE and np.isfinite(v[i])]
    out = [BASELINE] if baseline else []
    return out + [c for _, c in sorted(cand)[:k]]


#: How the printed table names a group of placements with as many measures ("screen" becomes "measure" once
#: the ensemble has dams).
GROUP_LABELS = {1: ("single {}", "single {}s"), 2: ("pair", "pairs"), 3: ("triple", "triples")}


def _group_label(n: int, plural: bool, word: str = "screen") -> str:
    return GROUP_LABELS.get(n, ("{n} {}s", "{n} {}s"))[1 if plural else 0].format(word, n=n)


def _kind(n_screens: int, n_dams: int) -> str:
    """A placement's measures by kind: ``screen``, ``dam``, ``2 screens+dam`` ..."""
    parts = [(n_screens, "screen"), (n_dams, "dam")]
    text = "+".join(("" if n == 1 else f"{n} ") + w + ("" if n == 1 else "s") for n, w in parts if n)
    return text or "-"


def format_table(ranking: xr.Dataset, objective: str | None = None) -> str:
    """The ranking as text: the thesis's Table 5.2 (volume passed, ratio and speed at the checkpoint), the runout
    (the first tie-break), the objective's margin over the baseline, the placement's measures by kind and its
    costs (screens' area; with dams their total length and highest crest above the ground), and the best
    placement of each size.

    Ranks count within a group of placements with as many measures; each group has its heading line. A closing
    line states how ties on the objective are broken."""
    objective = objective or ranking.attrs.get("objective", "volume_passed")
    units = METRICS[objective][0]
    n_meas = _n_measures(ranking)
    n_dams = ranking["n_dams"].values if "n_dams" in ranking.coords else np.zeros(n_meas.size, dtype=int)
    with_dams = bool((n_dams > 0).any())
    word = "measure" if with_dams else "screen"
    has_costs = "screen_area" in ranking
    cost_head = ""
    if has_costs:
        cost_head = f"  {'kind':<14} {'screens m2':>10}" + (f" {'dams m':>7} {'crest m':>7}" if with_dams else "")
    head = (f"{'rank':>4}  {'measures' if with_dams else 'screens':<24} {'volume passed m3':>16} {'ratio':>7} "
            f"{'speed m/s':>9} {'runout m':>9} {objective + ' margin':>24}{cost_head}")
    lines = [head, "-" * len(head)]
    group = None
    for i in range(ranking.sizes["placement"]):
        r = {k: ranking[k].values[i] for k in ("volume_passed", "passed_ratio", "checkpoint_peak_speed", "runout",
                                               "margin", "relative_margin", "rank", "members_ok",
                                               "members_failed")}
        name = str(ranking["placement"].values[i])
        if name != BASELINE and int(n_meas[i]) != group:
            group = int(n_meas[i])
            count = int((n_meas == group).sum())
            lines.append(f"{_group_label(group, True, word)} ({count}), ranked among themselves:")
        rk = "base" if name == BASELINE else ("fail" if r["rank"] < 0 else str(int(r["rank"])))
        if name == BASELINE:
            margin = "-"
        elif np.isfinite(r["margin"]):
            rel = f" ({100 * r['relative_margin']:+.1f} %)" if np.isfinite(r["relative_margin"]) else ""
            margin = f"{_signed(r['margin'])} {units}{rel}"
        else:
            margin = "n/a"
        costs = ""
        if has_costs:
            nd = int(n_dams[i])
            costs = f"  {_kind(int(n_meas[i]) - nd, nd):<14} {_f(ranking['screen_area'].values[i], '10.0f')}"
            if with_dams:
                crest = ranking["dam_crest_height"].values[i]
                costs += (f" {_f(ranking['dam_length'].values[i], '7.0f')} "
                          + (_f(crest, "7.1f") if nd else f"{'-':>7}"))
        failed = f"  [{int(r['members_failed'])} failed]" if r["members_failed"] else ""
        lines.append(f"{rk:>4}  {name:<24} {_f(r['volume_passed'], '16.1f')} {_f(r['passed_ratio'], '7.3f')} "
                     f"{_f(r['checkpoint_peak_speed'], '9.2f')} {_f(r['runout'], '9.1f')} {margin:>24}"
                     f"{costs}{failed}")
    lines.append(f"ties on {objective} go to the shorter runout, then the smaller area above the pressure "
                 "threshold")
    if (ranking["members_ok"].values > 1).any():
        lines.append("values are means over each placement's ok members")
    sizes = sorted({int(n) for n in n_meas if n > 0})
    for n in sizes:
        b = best(ranking, n)
        if b is not None:
            i = list(ranking["placement"].values).index(b)
            m, rel = ranking["margin"].values[i], ranking["relative_margin"].values[i]
            tail = f"{_signed(m)} {units}" + (f" ({100 * rel:+.1f} %)" if np.isfinite(rel) else "")
            kind = f" ({_kind(int(n_meas[i]) - int(n_dams[i]), int(n_dams[i]))})" if with_dams else ""
            lines.append(f"best {_group_label(n, False, word)}: {b}{kind}, {objective} {tail} against the baseline")
    return "\n".join(lines)


def _signed(v: float) -> str:
    return f"{v:+,.0f}" if abs(v) >= 1000 else f"{v:+.4g}"


def _f(v, fmt: str) -> str:
    width = int(fmt.split(".")[0])
    return format(float(v), fmt) if np.isfinite(v) else "n/a".rjust(width)


def probability_maps(out_dir: str, ds: xr.Dataset, thresholds: Mapping[str, Sequence[float]] | None = None
                     ) -> xr.Dataset | None:
    """Exceedance maps per placement over its ok members, read from the store (dim ``screens`` first)."""
    per = []
    combos = []
    for c in dict.fromkeys(ds["screens"].values.tolist()):
        keys = ds["scenario"].values[(ds["screens"].values == c) & (ds["status"].values == "ok")]
        if keys.size == 0:
            continue
        members = (load_maps(out_dir, str(k)) for k in keys)  # one member's maps in memory at a time
        per.append(_probability.exceedance_maps(members, thresholds))
        combos.append(c)
    if not per:
        return None
    out = xr.concat(per, dim="screens", coords="minimal", compat="override", join="override")
    out = out.assign_coords(screens=("screens", combos, {"long_name": "screens combination"}))
    out.attrs["title"] = "probability of exceedance over the ensemble members, per placement"
    return out


def write(result: EnsembleResult) -> None:
    """Write ``ensemble.nc`` (metrics per scenario), ``ranking.nc``, ``ranking.txt`` (the table) and, for
    uncertain ensembles, ``probability.nc`` into the store's folder."""
    d = result.out_dir
    _atomic_netcdf(result.scenarios, os.path.join(d, "ensemble.nc"))
    _atomic_netcdf(result.ranking, os.path.join(d, "ranking.nc"))
    with open(os.path.join(d, "ranking.txt"), "w") as f:
        f.write(result.table() + "\n")
    if result.probability is not None:
        _atomic_netcdf(result.probability, os.path.join(d, "probability.nc"))


def _atomic_netcdf(ds: xr.Dataset, path: str) -> None:
    ds = ds.copy(deep=False)
    ds.attrs = {"Conventions": "CF-1.8", **ds.attrs}
    tmp = path + ".part"
    write_netcdf(ds, tmp)
    os.replace(tmp, path)


# ----------------------------------------------------------------------------------------- command line

def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``debrisflow ensemble`` on the CLI's subparsers."""
    p = subparsers.add_parser("ensemble", help="rank placements of screens and dams (and pairs ...) over many runs "
                              "on Dask",
                              description="Run SCENE under every combination of candidate measures (screens, "
                              "dams and walls) up to --max-measures, at most --max-screens of them screens, plus "
                              "a baseline without any, optionally each under --members samples of uncertain "
                              "parameters, and rank the placements.")
    p.add_argument("scene", help="scene file (TOML)")
    p.add_argument("--screens", default=None, metavar="FILE[:LAYER]", help="candidate screens: a polygon layer "
                   "(GPKG, SHP, GeoJSON); default: the scene's own screens, unless --stations is given")
    p.add_argument("--stations", default=None,
                   help="comma-separated stations (m along the scene's path line) for generated candidates")
    p.add_argument("--screen-length", type=float, default=20.0, help="generated screen length along the path (m)")
    p.add_argument("--screen-width", type=float, default=30.0, help="generated screen width across the path (m)")
    p.add_argument("--offset", default="0", help="generated screens' offset across the path (m, positive left of "
                   "its direction; one value or one per station)")
    p.add_argument("--screen-conductivity", type=float, default=None,
                   help="hydraulic conductivity of generated screens (m/s; default: that of the scene's screens)")
    p.add_argument("--dams", default=None, metavar="FILE[:LAYER]",
                   help="candidate dams and walls: a line layer (a 'name' or 'Name' column names them; the crest "
                   "from --dam-height, a 'height' column, or the lines' Z), e.g. hazard/data/kot/features.gpkg:dam")
    p.add_argument("--dam-height", type=float, default=None, metavar="M",
                   help="crest height above the ground of every candidate dam (m; default: each line's 'height' "
                   "column, else its Z as crest elevation)")
    p.add_argument("--dam-slope", type=float, default=None, metavar="DEG",
                   help="flank slope of every candidate dam (degrees; default: each line's 'slope' column, else 60)")
    p.add_argument("--max-screens", type=int, default=None,
                   help="at most this many screens in a placement (default: --max-measures, else 1)")
    p.add_argument("--max-measures", type=int, default=None,
                   help="combinations of up to this many measures of any kind (default: --max-screens, else 1)")
    p.add_argument("--placements", default=None, metavar="A,B+C,...",
                   help="run only these placements (comma-separated; '+' joins measures, 'none' the baseline) "
                   "instead of every combination up to --max-measures")
    p.add_argument("--members", type=int, default=1, help="samples of the uncertain parameters per placement")
    p.add_argument("--param", action="append", default=[], metavar="NAME=KIND:A:B",
                   help="uncertain parameter, e.g. friction_angle=normal:30:2 or pore_pressure_ratio=uniform:0.6:1 "
                   "(repeatable)")
    p.add_argument("--seed", type=int, default=0, help="seed of the parameter samples")
    p.add_argument("--objective", default="volume_passed", choices=OBJECTIVES, help="metric to rank by")
    p.add_argument("--checkpoint", default=None, help="checkpoint line's name (default: the scene's first)")
    p.add_argument("--pressure-threshold", type=float, default=30.0, help="kPa, for the pressure_area objective")
    p.add_argument("--scheduler", default=None, help="address of a running Dask scheduler (default: LocalCluster)")
    p.add_argument("--workers", type=int, default=None, help="LocalCluster workers (default: the cores)")
    p.add_argument("--threads", action="store_true", help="LocalCluster workers as threads, not processes")
    p.add_argument("--out", default="ensemble-out", help="output folder and store (default ensemble-out)")
    p.add_argument("--no-resume", action="store_true", help="run every scenario again")
    p.add_argument("--overwrite", action="store_true", help="also use an --out folder that holds other files "
                   "(they are kept: only files this program wrote are ever replaced)")
    p.add_argument("--quiet", action="store_true", help="no progress")
    return p


def candidates_for(scene, screens: str | None = None, stations: str | None = None, *, length: float = 20.0,
                   width: float = 30.0, conductivity: float | None = None, offset: float | str = 0.0,
                   required: bool = True):
    """The candidate screens of the command line: a layer (``FILE`` or ``FILE:LAYER``), generated stations, both,
    or the scene's own (None if it has none and not ``required``).

    Generated screens get the hydraulic conductivity ``conductivity`` (m/s) in the scene's screen permeability
    attribute; by default the one value the scene's own screens share, if they do (else none: they drain with
    the scene's pore-pressure permeability). ``offset`` moves them across the path (m, positive left of its
    direction; one value, or comma-separated one per station; :func:`hazard.placements.flow_offsets` finds where
    a baseline run's flow crosses)."""
    import pandas as pd

    crs = None
    parts = []
    if screens:
        parts.append(_placements.from_layer(screens, crs=crs))
    if stations:
        try:
            st = [float(s) for s in stations.split(",") if s.strip()]
        except ValueError:
            raise HazardInputError("--stations", "stations", f"{stations!r} is not a comma-separated list of "
                                   "numbers", "e.g. --stations 400,450,500") from None
        line, crs = path_line_of(scene)
        if isinstance(offset, str) and offset.strip() == "":
            offs = 0.0
        elif isinstance(offset, str):
            try:
                offs = [float(v) for v in offset.split(",")]
            except ValueError:
                raise HazardInputError("--offset", "offset", f"{offset!r} is not a comma-separated list of numbers",
                                       "e.g. --offset 50 or --offset 55,50 (m, one per station)") from None
            offs = offs[0] if len(offs) == 1 else offs
        else:
            offs = offset
        gen = _placements.along_path(line, st, length=length, width=width, crs=crs, offset=offs,
                                     source="--stations")
        attr, value = _own_conductivity(scene)
        if conductivity is not None:
            value = float(conductivity)
        if attr is not None and value is not None:
            gen[attr] = value
        parts.append(gen)
    if not parts:
        own = own_screens(scene)
        if own is None or len(own) == 0:
            if not required:
                return None
            raise HazardInputError(getattr(scene, "source", "scene"), "[screens]", "no candidate screens: the "
                                   "scene has none and neither --screens nor --stations was given",
                                   "give --screens or --stations (or --dams)")
        return _placements.named(own)
    if len(parts) == 1:
        return parts[0]
    import geopandas as gpd

    joined = gpd.GeoDataFrame(pd.concat([p.to_crs(parts[0].crs) for p in parts], ignore_index=True),
                              crs=parts[0].crs)
    return _placements.named(joined)


def path_line_of(scene):
    """The scene's path line (shapely LineString or None) and its CRS (the DTM's)."""
    line = getattr(scene, "path_line", None)
    if line is not None or not _is_hazard_scene(scene):
        return line, None
    if scene.path is None:
        return None, None
    from .prepare import prepare

    p = prepare(scene.replace(screens=None))
    return p.path_line, p.grid.crs


def _own_conductivity(scene) -> tuple[str | None, float | None]:
    """The scene's screen permeability attribute and the one value its screens share (or None)."""
    if not _is_hazard_scene(scene) or scene.screens is None or scene.screens.permeability_attribute is None:
        return (None, None)
    attr = scene.screens.permeability_attribute
    own = own_screens(scene)
    values = set(own[attr].tolist()) if attr in own.columns else set()
    return attr, (float(values.pop()) if len(values) == 1 else None)


def own_screens(scene):
    """The scene's own screen polygons as a GeoDataFrame (None if it has none)."""
    sc = getattr(scene, "screens", None)
    if sc is None or not _is_hazard_scene(scene):
        return sc
    import geopandas as gpd

    if isinstance(sc.path, gpd.GeoDataFrame):
        return sc.path
    return _placements.from_layer(sc.path, layer=sc.layer)


def main(args) -> int:
    """``debrisflow ensemble``: 0 all scenarios ok, 1 if any failed, 2 bad input."""
    from . import Scene

    try:
        scene = Scene.from_toml(args.scene)
        cands = candidates_for(scene, args.screens, args.stations, length=args.screen_length,
                               width=args.screen_width, conductivity=args.screen_conductivity,
                               offset=args.offset, required=args.dams is None)
        dams = None
        if args.dams is not None:
            dams = _placements.dam_candidates(args.dams, height=args.dam_height, slope=args.dam_slope)
            dams.attrs["source"] = args.dams
        max_screens, max_measures = measure_limits(args.max_screens, args.max_measures)
        params = dict(parse_distribution(t) for t in args.param)
        which = (f"placements {args.placements}" if args.placements else
                 f"up to {max_measures} at once" + (f", at most {max_screens} screen(s)"
                                                    if dams is not None and max_screens < max_measures else ""))
        kinds = []
        if cands is not None:
            kinds.append(f"{len(cands)} candidate screens ({', '.join(cands['name'])})")
        if dams is not None:
            kinds.append(f"{len(dams)} candidate dam(s) ({', '.join(dams['name'])})")
        print(f"ensemble: {' and '.join(kinds)}, {which}, {args.members} member(s); store {args.out}", flush=True)
        res = run_ensemble(scene, cands, dams=dams, max_screens=max_screens, max_measures=max_measures,
                           members=args.members, parameters=params,
                           seed=args.seed, objective=args.objective, checkpoint=args.checkpoint,
                           pressure_threshold=args.pressure_threshold, out_dir=args.out,
                           combinations=args.placements.split(",") if args.placements else None,
                           scheduler=args.scheduler, n_workers=args.workers, processes=not args.threads,
                           resume=not args.no_resume, overwrite=args.overwrite, progress=not args.quiet)
    except HazardInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print()
    print(res.table())
    n = res.scenarios.sizes["scenario"]
    print(f"\n{n} scenarios ({res.ran} run, {res.skipped} already done), {res.failed} failed, "
          f"{res.wall_time:.1f} s; written to {res.out_dir}")
    for line in notes_digest(res.scenarios):
        print(f"  note: {line}")
    for i in np.flatnonzero(res.scenarios["status"].values != "ok"):
        print(f"  failed {res.scenarios['scenario'].values[i]}: {res.scenarios['error'].values[i]}",
              file=sys.stderr)
    return 1 if res.failed else 0


def notes_digest(ds: xr.Dataset, shown: int = 3) -> list[str]:
    """One line per kind of note over the scenarios (a note's text up to its first ':'), with how many
    scenarios have it and which, so a condition such as "still moving at the end time" is never hidden by the
    ranking."""
    kinds: dict[str, list[str]] = {}
    for key, notes in zip(ds["scenario"].values, ds["notes"].values):
        for note in filter(None, str(notes).split(" | ")):
            kind = note.split(":", 1)[0].strip()
            kinds.setdefault(kind, []).append(str(key))
    lines = []
    for kind, keys in kinds.items():
        more = f" and {len(keys) - shown} more" if len(keys) > shown else ""
        lines.append(f"{len(keys)} of {ds.sizes['scenario']} scenarios: {kind} ({', '.join(keys[:shown])}{more}; "
                     "see index.json)")
    return lines


__all__ = ["Scenario", "scenarios", "measure_limits", "run_ensemble", "run_scenario", "EnsembleResult",
           "scenario_metrics", "scenario_dataset", "rank", "best", "format_table", "probability_maps", "load_maps",
           "connect", "add_parser", "main", "candidates_for", "dams_change", "own_dams", "check_dam_candidates",
           "notes_digest", "METRICS", "OBJECTIVES", "COSTS"]
