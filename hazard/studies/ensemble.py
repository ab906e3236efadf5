"""Placement ensembles on Dask: run a base scene under every combination of candidate measures — drainage screens,
dams and walls — (and a baseline without any), optionally each under sampled uncertain parameters, and rank the
placements.

The pieces:

- :func:`scenarios` lists what to run: every combination of up to ``max_measures`` candidates, at most
  ``max_screens`` of them screens (plus the baseline, no measure), times ``members`` samples of the uncertain
  parameters (:mod:`hazard.studies.sampling`). Screens are polygons (the scene's ``[screens]``), dams lines (its
  ``[dams]``: a wall is a dam line set to deflect; :func:`hazard.studies.placements.dam_candidates`); a dam scenario's
  scene has the base's own dams and the candidates in one ``[dams]`` layer, and its raised bed is computed on the base's
  DTM in the task (:mod:`hazard.studies.variants`).
- :func:`run_ensemble` runs them on a Dask cluster (a ``LocalCluster`` by default, or a scheduler address, or a
  ``distributed.Client`` — one code path), writing each scenario to the store as it finishes:
  ``OUT/scenarios/<file>.nc`` (its hazard maps, metrics in the attributes) and ``OUT/index.json`` (one record per
  scenario: status, error, metrics, hashes). An interrupted run resumes: a scenario whose key and scenario hash are
  in the index with status ``ok`` and whose file exists is not run again. A scenario that fails (a solver error,
  a bad polygon) is recorded with its error; the others finish.
- The result (:class:`EnsembleResult`): an ``xarray.Dataset`` with a ``scenario`` dimension holding the metrics,
  the ranking of placements (:func:`rank`, printed as the thesis's Table 5.2 by :func:`format_table`), full
  hazard maps of the baseline and the best few, and for uncertain ensembles the probability-of-exceedance maps
  per placement (:mod:`hazard.studies.probability`).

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
import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import xarray as xr

from ..common.cluster import Progress, collect, connect, each_result, failure, share, unique_token
from ..common.errors import HazardInputError
from ..common.options import add_cluster_options, add_output_options
from ..common.store import read_index, replace_atomically, write_index
from ..inputs.grid import write_netcdf
from . import placements as _placements
from . import probability as _probability
from .candidates import candidates_for, own_screens, path_line_of
from .drainage_members import check_drainage_members
from .ranking import best, best_few, format_table, notes_digest, rank, scenario_dataset
from .sampling import parse_distribution
from .scenarios import (
    BASELINE,
    COSTS,
    METRICS,
    OBJECTIVES,
    Base,
    Scenario,
    check_dam_candidates,
    check_study_scene,
    dams_change,
    is_hazard_scene,
    make_base,
    measure_limits,
    own_dams,
    run_scenario,
    scenario_hash,
    scenario_metrics,
    scenarios,
    screens_change,
)

#: What an ensemble writes into its folder (``scenarios`` is a folder of one NetCDF file per scenario).
STORE_FILES = ("index.json", "scenarios", "ensemble.nc", "ranking.nc", "ranking.txt", "probability.nc")
INDEX_VERSION = 1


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

    candidates : GeoDataFrame of candidate screens (``name`` column, polygons; see :mod:`hazard.studies.placements`).
    dams : GeoDataFrame of candidate dams and walls (lines; ``name``, ``height`` m above the ground or NaN for the
        line's Z as crest, ``slope`` degrees: :func:`hazard.studies.placements.dam_candidates` makes one from a layer).
        Names are unique over both kinds. The base scene's own ``[dams]`` stay in every scenario.
    max_measures, max_screens : combinations of up to ``max_measures`` candidates, at most ``max_screens`` of them
        screens (:func:`measure_limits`: each defaults to the other, both to 1: singles); with ``baseline`` the run
        without any.
    combinations : explicit combinations instead (e.g. ``["none", "s1150", "s1150+s1300", "Dam+s1300"]``).
    members, parameters, seed : ``members`` samples per combination of ``{name: distribution}``
        (:mod:`hazard.studies.sampling`), passed to ``scene.replace`` as overrides.
    objective : the metric ranked by (minimised), one of :data:`OBJECTIVES`.
    checkpoint : the checkpoint line's name (default: the scene's first); pressure_threshold : kPa, for
        ``pressure_area``; thresholds : ``{layer: thresholds}`` for the probability maps.
    out_dir : the store (default ``ensemble-out``): a new or empty folder, or an ensemble store of this program
        (its marker file, :mod:`hazard.pipeline.outdir`); ``overwrite`` also allows other files beside it, never
        replacing them. resume : skip scenarios already done there.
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
    # members no screen scenario could run (an open fraction on ideal screens ...): refused before the store is made
    check_drainage_members(scene, candidates, parameters, members=members, seed=seed, source="--param")
    from ..pipeline.outdir import check_output_folder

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
        if is_hazard_scene(base.scene):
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
    index = read_index(index_path, INDEX_VERSION) if resume else {"version": INDEX_VERSION, "scenarios": {}}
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
    write_index(index_path, index)
    ds = scenario_dataset([records[t["key"]] for t in tasks], parameters or {})
    ranking = rank(ds, objective)
    maps = {}
    for combo in best_few(ranking, keep_maps, baseline):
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
    from ..common.names import source_name
    from ..inputs.grid import DtmGrid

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
    # The prepared base (terrain, checked layers, seeded nodes) goes to the cluster once; tasks carry only their
    # changes (screens and parameters).
    base = share(client, base, key=f"ensemble-base-{unique_token()}")
    futures = {}
    for t in pending:
        # Named after the scenario and its store, so the dashboard shows which scenario runs and two
        # ensembles on one cluster never share a task.
        tag = hashlib.sha256((t["key"] + t["scenario_hash"] + os.path.abspath(store)).encode()).hexdigest()[:16]
        f = client.submit(run_scenario, base, t, runner, store, pure=False, key=f"scenario-{tag}")
        futures[f] = t

    def failed(t, exc):  # the worker died or the task could not be unpickled
        return {"key": t["key"], "combination": t["combination"], "member": t["member"],
                "parameters": t["parameters"], "scenario_hash": t["scenario_hash"], "scene_hash": "",
                "status": "failed", "error": failure(exc), "file": "", "wall_time": 0.0}

    def handle(t, rec):
        records[t["key"]] = rec
        index["scenarios"][t["key"]] = rec
        write_index(index_path, index)
        bar.update(rec)

    bar = Progress(len(pending), progress)
    try:
        each_result(client, futures, failed, handle)
    finally:
        bar.close()


def load_maps(out_dir: str, key: str) -> xr.Dataset:
    """The hazard maps of scenario ``key`` from the store in ``out_dir``, loaded into memory: float32 (the store's
    type, :func:`hazard.inputs.grid.write_netcdf`), with the DTM's CRS (``.rio.crs``)."""
    index = read_index(os.path.join(out_dir, "index.json"), INDEX_VERSION)
    rec = index["scenarios"].get(key)
    if not rec or not rec.get("file"):
        raise KeyError(f"scenario {key!r} has no maps in {out_dir}")
    # "all": a store written before spatial_ref was named a coordinate in the file still reads georeferenced
    return xr.load_dataset(os.path.join(out_dir, "scenarios", rec["file"]), decode_coords="all")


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


def _atomic_netcdf(ds: xr.Dataset, path: str) -> None:
    ds = ds.copy(deep=False)
    ds.attrs = {"Conventions": "CF-1.8", **ds.attrs}
    replace_atomically(path, lambda tmp: write_netcdf(ds, tmp))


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
                   help="hydraulic conductivity k_s of generated screens and their filter cake (m/s; default: that "
                   "of the scene's screens); needs a filter thickness (--screen-thickness or the scene's)")
    p.add_argument("--screen-thickness", type=float, default=None, metavar="M",
                   help="filter thickness d_s of generated screens (m; default: the scene's [screens] "
                   "filter_thickness): they pass q = k_s/d_s pw,b/(ρw g) (docs/model.md §6)")
    p.add_argument("--screen-open-fraction", type=float, default=None, metavar="F",
                   help="open-area fraction of generated screens, 0 < f <= 1 (default: the scene's; 0.5 half "
                   "blocked; --param open_fraction=uniform:0.1:1 samples it); needs a conductivity and a thickness")
    p.add_argument("--screen-clogging-depth", type=float, default=None, metavar="M",
                   help="clogging law's depth L_c of generated screens, m: the open fraction falls as "
                   "f exp(-V/(A L_c)) with the water V drained (docs/model.md §6.1; default: the scene's, else none)")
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
    add_cluster_options(p)
    add_output_options(p, "ensemble-out", what="output folder and store", quiet=False)
    p.add_argument("--no-resume", action="store_true", help="run every scenario again")
    p.add_argument("--quiet", action="store_true", help="no progress")
    return p


def main(args) -> int:
    """``debrisflow ensemble``: 0 all scenarios ok, 1 if any failed, 2 bad input."""
    from ..scene.scene import Scene

    try:
        scene = Scene.from_toml(args.scene)
        cands = candidates_for(scene, args.screens, args.stations, length=args.screen_length,
                               width=args.screen_width, conductivity=args.screen_conductivity,
                               offset=args.offset, required=args.dams is None, thickness=args.screen_thickness,
                               open_fraction=args.screen_open_fraction, clogging_depth=args.screen_clogging_depth)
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


__all__ = ["BASELINE", "COSTS", "INDEX_VERSION", "METRICS", "OBJECTIVES", "STORE_FILES", "Base", "EnsembleResult",
           "Scenario", "add_parser", "best", "candidates_for", "check_dam_candidates", "check_study_scene", "collect", "connect",
           "dams_change", "format_table", "load_maps", "main", "make_base", "measure_limits", "notes_digest",
           "own_dams", "own_screens", "path_line_of", "probability_maps", "rank", "run_ensemble", "run_scenario",
           "scenario_dataset", "scenario_hash", "scenario_metrics", "scenarios", "screens_change", "write"]
