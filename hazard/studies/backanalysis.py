"""Back-analysis: the scene keys (friction angle, Voellmy ξ, ``Ru`` ...) that best reproduce an observed event.

The observation (:class:`Observed`, :func:`observed_from_layer`) is a polygon layer of the affected area (or of the
deposit), optionally the observed runout along the scene's path line and deposit depths at points. A run's misfit
(:func:`score`, docs/model.md §9.2) is

    S = (1 - J) + w_r |R - R_obs| / (R_obs - s_top) + w_d RMSE(h) / RMS(h_obs)

``J`` the Jaccard index of the observed cells against the run's footprint (cells whose ``max_flow_height`` — for a
deposit ``deposit_height`` — reaches the threshold), ``R`` the runout along the path line, ``s_top`` the release's
top along it, ``h`` the run's ``deposit_height`` at the points. Lower is better; 0 reproduces the observation.

The search (:func:`fit`) runs a Latin hypercube of the parameters' box on Dask, then refinement rounds, each a
Latin hypercube in a box shrunk around the best run so far. The best run's parameters are the estimate; their
uncertainty is the range of the runs whose score lies within a tolerance of the best (default: the score's own
resolution: what moving the observed outline by half a DTM cell costs), widened by half the last round's sampling
step. Outputs: ``fit.json`` (every run, the best, the uncertainty), ``fit.nc`` (the score over the design, the
observed cells and the best run's footprint), ``fit.txt`` (the table :func:`format_table` prints).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..common.cluster import failure
from ..common.errors import HazardInputError
from ..common.options import add_cluster_options, add_output_options
from .footprints import KINDS, dilate, footprint, footprint_layer, jaccard

HELP = "fit scene keys (friction angle, turbulence, Ru ...) to an observed event's footprint on Dask"
#: What the command writes into its ``--out`` folder.
FIT_FILES = ("fit.json", "fit.nc", "fit.txt")
#: Scene-key kinds a fit can vary (numbers).
_NUMERIC = ("pos", "nonneg", "fraction", "fraction0", "fraction1", "angle")


# ------------------------------------------------------------------------------------------------ the observation

@dataclass
class Observed:
    """An observed event on the DTM's grid (DTM order: rows north to south, as the maps).

    mask : bool cells inside the observed polygon (cell centre inside).
    kind : ``"affected"`` (compared with ``max_flow_height``) or ``"deposit"`` (with ``deposit_height``).
    threshold : m; a run's cell is in its footprint where that map reaches it.
    runout : m along the scene's path line, or None. depths : m at ``rows``, ``cols`` (deposit depths), or None.
    runout_weight, depth_weight : the weights ``w_r``, ``w_d`` of the score (1).
    source : how messages and outputs name the observation.
    """

    mask: np.ndarray
    kind: str = "affected"
    threshold: float = 0.05
    runout: float | None = None
    rows: np.ndarray | None = None
    cols: np.ndarray | None = None
    depths: np.ndarray | None = None
    runout_weight: float = 1.0
    depth_weight: float = 1.0
    source: str = "observed"
    cell_size: float = 1.0
    #: m along the path line from the release's top to the observed runout (:func:`travel_of`); the runout
    #: term's scale
    travel: float | None = None

    def describe(self) -> dict:
        return {"source": self.source, "kind": self.kind, "map": KINDS[self.kind], "threshold_m": self.threshold,
                "cells": int(self.mask.sum()), "area_m2": float(self.mask.sum() * self.cell_size ** 2),
                "runout_m": self.runout, "travel_m": self.travel,
                "depth_points": 0 if self.depths is None else int(self.depths.size),
                "runout_weight": self.runout_weight, "depth_weight": self.depth_weight}


def _check_weight(name: str, v: float) -> float:
    v = float(v)
    if not (math.isfinite(v) and v >= 0):
        raise HazardInputError("command line", name, f"must be a finite number >= 0, got {v}", "give e.g. 1")
    return v


def observed_from_layer(spec, grid, *, kind: str = "affected", threshold: float = 0.05, runout: float | None = None,
                        depths=None, depth_attribute: str = "depth", runout_weight: float = 1.0,
                        depth_weight: float = 1.0) -> Observed:
    """The observation from a polygon layer ``spec`` (``FILE``, ``FILE:LAYER`` or a GeoDataFrame) on ``grid`` (a
    :class:`hazard.inputs.grid.DtmGrid`, e.g. ``prepare(scene).grid``); ``depths`` a point layer (same forms) whose
    ``depth_attribute`` holds deposit depths (m). Raises :class:`HazardInputError` for a layer that cannot be read,
    holds no polygons, lies outside the DTM or covers no cell centre, and for bad thresholds or weights."""
    import rasterio.features
    import rasterio.transform

    from ..inputs.vectors import POLYGONS, attribute_values, check_inside, read_layer
    from .placements import split_layer_spec

    if kind not in KINDS:
        raise HazardInputError("command line", "--observed-kind", f"unknown kind {kind!r}",
                               f"choose one of {', '.join(KINDS)}")
    if not (math.isfinite(threshold) and threshold > 0):
        raise HazardInputError("command line", "--threshold", f"must be > 0 m, got {threshold}",
                               "give the flow height (m) that counts as reached, e.g. 0.05")
    path, layer = (spec, None) if not isinstance(spec, (str, os.PathLike)) else split_layer_spec(spec)
    name = f"{path}:{layer}" if layer else (os.fspath(path) if isinstance(path, (str, os.PathLike))
                                            else "<observed GeoDataFrame>")
    what = "observed area polygons" if kind == "affected" else "observed deposit polygons"
    gdf = read_layer(path, layer=layer, name=name, dtm_crs=grid.crs, kinds=POLYGONS, what=what)
    check_inside(gdf, grid, name=name, what=what, data_required=False)
    mask = rasterio.features.rasterize([(g, 1) for g in gdf.geometry.values], out_shape=grid.dtm.shape,
                                       transform=grid.transform, fill=0, dtype="uint8").astype(bool)
    if not mask.any():
        raise HazardInputError(name, "geometry", f"the {what} cover no DTM cell centre",
                               f"draw the observed area larger than a cell ({grid.cell_size:g} m)")
    out = Observed(mask=mask, kind=kind, threshold=float(threshold), source=name, cell_size=float(grid.cell_size),
                   runout_weight=_check_weight("--runout-weight", runout_weight),
                   depth_weight=_check_weight("--depth-weight", depth_weight))
    if runout is not None:
        if not (math.isfinite(runout) and runout > 0):
            raise HazardInputError("command line", "--runout", f"must be > 0 m, got {runout}",
                                   "give the observed runout in m along the scene's path line")
        out.runout = float(runout)
    if depths is not None:
        dpath, dlayer = (depths, None) if not isinstance(depths, (str, os.PathLike)) else split_layer_spec(depths)
        dname = f"{dpath}:{dlayer}" if dlayer else (os.fspath(dpath) if isinstance(dpath, (str, os.PathLike))
                                                    else "<depth points GeoDataFrame>")
        pts = read_layer(dpath, layer=dlayer, name=dname, dtm_crs=grid.crs, kinds=("Point",),
                         what="observed depth points")
        check_inside(pts, grid, name=dname, what="observed depth point", data_required=False)
        values = attribute_values(pts, depth_attribute, name=dname, what="observed deposit depth", unit="m",
                                  allow_zero=True)
        if not np.any(values > 0):
            raise HazardInputError(dname, f"attribute {depth_attribute!r}", "every depth is 0",
                                   "give at least one point with a deposit depth > 0 m")
        rows, cols = rasterio.transform.rowcol(grid.transform, pts.geometry.x.values, pts.geometry.y.values)
        ny, nx = grid.dtm.shape
        out.rows = np.clip(np.asarray(rows), 0, ny - 1)
        out.cols = np.clip(np.asarray(cols), 0, nx - 1)
        out.depths = values
    return out


def resolution(observed: Observed) -> float:
    """The score's resolution, the default tolerance of :func:`uncertainty`: what the observation is known to on
    the grid. Rasterised by cell centres, an outline is placed to half a cell, so: half the area term of the
    observed cells against themselves grown by one cell across every edge, plus, with an observed runout, the
    runout term of half a cell."""
    tol = 0.5 * (1.0 - jaccard(observed.mask, dilate(observed.mask)))
    if observed.runout is not None:
        tol += observed.runout_weight * 0.5 * observed.cell_size / max(observed.travel or observed.runout,
                                                                       observed.cell_size)
    return float(tol)


def travel_of(prepared, runout: float) -> float:
    """m along the prepared scene's path line from the release's top (its node nearest the line's start) to
    ``runout`` (m along the line), at least one DTM cell."""
    import shapely

    nodes = prepared.release.nodes if prepared.release is not None else prepared.inflow
    top = float(shapely.line_locate_point(prepared.path_line, shapely.points(nodes.x, nodes.y)).min())
    return max(float(runout) - top, float(prepared.grid.cell_size))


def score(maps, summary: Mapping | None, observed: Observed) -> dict:
    """The misfit of one run (``maps`` on the DTM's grid, ``summary`` as ``run_scene`` writes it) against
    ``observed``: ``score`` and its terms (docs/model.md §9.2)."""
    fp = footprint(maps, observed.kind, observed.threshold)
    if fp.shape != observed.mask.shape:
        raise HazardInputError(observed.source, "grid", f"the run's maps are {fp.shape} cells, the observation "
                               f"{observed.mask.shape}", "build the observation on the scene's DTM grid")
    j = jaccard(observed.mask, fp)
    out = {"jaccard": j, "area_term": 1.0 - j, "footprint_m2": float(fp.sum() * observed.cell_size ** 2),
           "runout_m": math.nan, "runout_term": 0.0, "depth_rmse_m": math.nan, "depth_term": 0.0}
    run = (summary or {}).get("runout") or {}
    if run.get("runout_m") is not None:
        out["runout_m"] = float(run["runout_m"])
    if observed.runout is not None:
        if "runout_m" not in run:
            raise HazardInputError(observed.source, "--runout", "the scene has no [path] line to measure the "
                                   "runout along", "add a [path] section to the scene, or leave out --runout")
        travel = observed.travel or max(observed.runout - float(run.get("release_top_m") or 0.0),
                                        observed.cell_size)
        out["runout_term"] = observed.runout_weight * abs(out["runout_m"] - observed.runout) / travel
    if observed.depths is not None:
        h = np.nan_to_num(np.asarray(maps["deposit_height"].values, dtype=float)[observed.rows, observed.cols])
        rmse = float(np.sqrt(np.mean((h - observed.depths) ** 2)))
        out["depth_rmse_m"] = rmse
        out["depth_term"] = observed.depth_weight * rmse / float(np.sqrt(np.mean(observed.depths ** 2)))
    out["score"] = out["area_term"] + out["runout_term"] + out["depth_term"]
    return out


# ------------------------------------------------------------------------------------------------- parameters

def parse_bounds(text: str, source: str = "--param") -> tuple[str, tuple[float, float]]:
    """``"KEY=LO:HI"`` (the command line's form) as ``(key, (lo, hi))``."""
    key, eq, spec = text.partition("=")
    parts = spec.split(":")
    if not eq or len(parts) != 2:
        raise HazardInputError("command line", source, f"{text!r} is not KEY=LO:HI",
                               "e.g. --param friction_angle=20:34 (the bounds in the key's unit)")
    try:
        lo, hi = float(parts[0]), float(parts[1])
    except ValueError:
        raise HazardInputError("command line", f"{source} {key.strip()}", f"non-numeric bound in {spec!r}",
                               "e.g. --param friction_angle=20:34") from None
    return key.strip(), (lo, hi)


def check_bounds(scene, bounds: Mapping[str, Sequence[float]], source: str = "--param") -> dict:
    """``{key: (lo, hi)}`` checked against the scene: a numeric scene key (flat name, as :meth:`Scene.replace`
    takes it), finite bounds with ``lo < hi``, both valid values of the key. Returns ``{key: (lo, hi)}``."""
    from dataclasses import fields

    from ..scene.checks import check_key
    from ..scene.sections import SECTIONS, owner_or_error

    if not bounds:
        raise HazardInputError("command line", source, "no parameter to fit",
                               "give at least one --param KEY=LO:HI, e.g. friction_angle=20:34")
    out = {}
    for key, pair in bounds.items():
        where = f"{source} {key}"
        try:
            section, name = owner_or_error(key, "command line")
        except HazardInputError as e:
            raise HazardInputError("command line", where, "no such scene key", e.fix) from None
        meta = next((f.metadata for f in fields(SECTIONS[section]) if f.name == name), None)
        if meta is None or meta["kind"] not in _NUMERIC:
            raise HazardInputError("command line", where, f"[{section}] {name} is not a number a fit can vary",
                                   "fit a numeric key, e.g. friction_angle, turbulence, pore_pressure_ratio")
        try:
            lo, hi = (float(v) for v in pair)
        except (TypeError, ValueError):
            raise HazardInputError("command line", where, f"bounds {pair!r} are not two numbers",
                                   f"give {key}=LO:HI") from None
        if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
            raise HazardInputError("command line", where, f"bounds {lo:g}:{hi:g} are not finite with LO < HI",
                                   f"give {key}=LO:HI with LO below HI")
        for v in (lo, hi):
            check_key(section, name, v, source="command line", field=where)
        if section not in ("release",) and getattr(scene, section) is None:
            raise HazardInputError("command line", where, f"the scene has no [{section}] section",
                                   f"add [{section}] to the scene, or fit another key")
        out[key] = (lo, hi)
    return out


def latin_hypercube(n: int, lo: np.ndarray, hi: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``n`` points (rows) in the box ``[lo, hi]``: each parameter's range cut into ``n`` equal strata, one point
    at a random place in each, the strata paired at random across parameters."""
    k = lo.size
    u = (np.stack([rng.permutation(n) for _ in range(k)], axis=1) + rng.random((n, k))) / n
    return lo + u * (hi - lo)


def budget(runs: int, rounds: int) -> list[int]:
    """Runs per round: half the budget (rounded up) in the first design, the rest shared by the refinements."""
    if runs < 2:
        raise HazardInputError("command line", "--runs", f"must be >= 2, got {runs}", "give e.g. --runs 16")
    if rounds < 0:
        raise HazardInputError("command line", "--rounds", f"must be >= 0, got {rounds}", "give 0, 1 or 2")
    first = runs if rounds == 0 else math.ceil(runs / 2)
    rest = runs - first
    sizes = [first] + [rest // rounds + (1 if r < rest % rounds else 0) for r in range(rounds)]
    return [s for s in sizes if s > 0]


def refined_box(best: np.ndarray, lo: np.ndarray, hi: np.ndarray, width: np.ndarray, shrink: float):
    """The next round's box: ``shrink`` times the last width, centred on ``best``, moved inside ``[lo, hi]``."""
    w = np.minimum(width * shrink, hi - lo)
    a = np.clip(best - w / 2, lo, hi - w)
    return a, a + w


# ------------------------------------------------------------------------------------------------- one run

def _run_one(base, observed: Observed, task: dict) -> dict:
    """Run one design point on a worker; its record (never raises for a failing run)."""
    threads = task.get("numba_threads")
    if threads:
        import numba

        numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    t0 = time.perf_counter()
    rec = {"run": task["run"], "round": task["round"], "parameters": dict(task["parameters"]), "status": "ok",
           "error": "", "notes": []}
    try:
        scene = base["scene"].replace(**task["parameters"])
        if base["prepared"] is not None:
            from .variants import run_variant

            result = run_variant(base["prepared"], scene)
        else:
            from ..pipeline.run import run_scene

            result = run_scene(scene)
        rec.update(score(result.maps, result.summary, observed))
        rec["notes"] = list(result.summary.get("notes", []))
        fp = footprint(result.maps, observed.kind, observed.threshold)
        rec["footprint"] = np.packbits(fp.ravel())
    except Exception as exc:  # a failing run is a result: the search goes on without it
        rec["status"] = "failed"
        rec["error"] = failure(exc)
    rec["wall_time"] = time.perf_counter() - t0
    return rec


# -------------------------------------------------------------------------------------------------- the search

@dataclass
class FitResult:
    """What :func:`fit` returns.

    runs : ``xarray.Dataset``, dim ``run``: ``param_<key>``, ``score`` and its terms, ``round``, ``status``.
    best : ``{key: value}`` of the best run; best_score : its score.
    uncertainty : ``{key: (lo, hi)}`` (:func:`uncertainty`); tolerance : the score tolerance it used.
    bounds : the box searched; observed : the observation; footprint : the best run's cells (bool).
    """

    runs: object
    best: dict
    best_score: float
    best_run: int
    uncertainty: dict
    tolerance: float
    bounds: dict
    observed: Observed
    footprint: np.ndarray | None = None
    wall_time: float = 0.0
    failed: int = 0
    out_dir: str | None = None
    records: list = field(default_factory=list)

    def table(self) -> str:
        return format_table(self)


def uncertainty(records: Sequence[dict], keys: Sequence[str], bounds: Mapping, tolerance: float,
                step: Mapping[str, float]) -> tuple[dict, int]:
    """Per key the range of the ok runs whose score is within ``tolerance`` of the best, widened on each side by
    ``step[key] / 2`` (half the last round's sampling step) and clipped to the bounds; and the best run's index."""
    ok = [r for r in records if r["status"] == "ok"]
    if not ok:
        return {}, -1
    best = min(ok, key=lambda r: (r["score"], r["run"]))
    near = [r for r in ok if r["score"] <= best["score"] + tolerance]
    out = {}
    for k in keys:
        vals = [r["parameters"][k] for r in near]
        lo, hi = bounds[k]
        out[k] = (max(lo, min(vals) - step[k] / 2), min(hi, max(vals) + step[k] / 2))
    return out, best["run"]


def fit(scene, observed: Observed, bounds: Mapping[str, Sequence[float]], *, runs: int = 16, rounds: int = 2,
        shrink: float = 0.5, tolerance: float | None = None, seed: int = 0, out_dir=None, client=None,
        scheduler: str | None = None, n_workers: int | None = None, processes: bool = True,
        prepared=None, progress: bool = True, overwrite: bool = False) -> FitResult:
    """Fit ``bounds``' keys (``{key: (lo, hi)}``, flat scene keys in their units) of ``scene`` to ``observed``
    with ``runs`` runs: a Latin hypercube of half of them in the box, then ``rounds`` refinements in boxes
    ``shrink`` times narrower each round around the best so far, on Dask (:func:`hazard.common.cluster.connect`:
    ``client``, ``scheduler`` or a LocalCluster of ``n_workers``). ``tolerance`` (score units; default
    :func:`resolution`) sets the uncertainty. ``prepared``: the scene's preparation if done already. With
    ``out_dir`` writes ``fit.json``, ``fit.nc`` and ``fit.txt`` there. A run that fails is recorded with its error;
    the rest are kept."""
    from ..common.cluster import connect, share

    t_start = time.perf_counter()
    # The runs write nothing: snapshot rasters would only cost time.
    scene = scene.replace(snapshot_times=[])
    bounds = check_bounds(scene, bounds)
    sizes = budget(int(runs), int(rounds))
    if not 0 < shrink < 1:
        raise HazardInputError("command line", "--shrink", f"must lie in (0, 1), got {shrink}", "give e.g. 0.5")
    folder = None
    if out_dir is not None:
        from ..pipeline.outdir import check_output_folder

        folder = check_output_folder(out_dir, kind="fit", outputs=FIT_FILES, overwrite=overwrite)
    if prepared is None:
        from ..pipeline.prepare import prepare

        prepared = prepare(scene)
    if observed.runout is not None and observed.travel is None and prepared.path_line is not None:
        observed.travel = travel_of(prepared, observed.runout)
    tol = resolution(observed) if tolerance is None else float(tolerance)
    if not (math.isfinite(tol) and tol >= 0):
        raise HazardInputError("command line", "--tolerance", f"must be >= 0, got {tol}", "give e.g. 0.05")
    keys = list(bounds)
    lo = np.array([bounds[k][0] for k in keys])
    hi = np.array([bounds[k][1] for k in keys])
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    records: list[dict] = []
    box_lo, box_hi = lo.copy(), hi.copy()
    step = {}
    with connect(client, scheduler, n_workers=n_workers or min(os.cpu_count() or 1, max(sizes)),
                 processes=processes) as c:
        slots = sum(c.nthreads().values()) or 1
        own = client is None and not scheduler
        threads = max(1, (os.cpu_count() or 1) // slots) if own else 1
        with warnings.catch_warnings():
            # The prepared terrain goes to the cluster once, as a task's result (recomputed if its worker dies,
            # as the ensemble's base): large by design.
            warnings.filterwarnings("ignore", message="Sending large graph", category=UserWarning)
            base = share(c, {"scene": scene, "prepared": prepared})
            obs = share(c, observed)
        for rnd, n in enumerate(sizes):
            if rnd > 0:
                ok = [r for r in records if r["status"] == "ok"]
                if not ok:
                    break  # nothing to refine around
                best = min(ok, key=lambda r: (r["score"], r["run"]))
                centre = np.array([best["parameters"][k] for k in keys])
                box_lo, box_hi = refined_box(centre, lo, hi, box_hi - box_lo, shrink)
            points = latin_hypercube(n, box_lo, box_hi, rng)
            step = {k: float(box_hi[i] - box_lo[i]) / n for i, k in enumerate(keys)}
            if progress:
                span = ", ".join(f"{k} {box_lo[i]:.4g}..{box_hi[i]:.4g}" for i, k in enumerate(keys))
                print(f"  round {rnd + 1}/{len(sizes)}: {n} runs in {span}", file=sys.stderr, flush=True)
            tasks = [{"run": len(records) + i, "round": rnd, "numba_threads": threads,
                      "parameters": {k: float(p[j]) for j, k in enumerate(keys)}} for i, p in enumerate(points)]
            records.extend(_run_round(c, base, obs, tasks, progress))
    est, best_run = uncertainty(records, keys, bounds, tol, step)
    ok = [r for r in records if r["status"] == "ok"]
    best_rec = next((r for r in records if r["run"] == best_run), None)
    fp = None
    if best_rec is not None:
        fp = np.unpackbits(best_rec["footprint"], count=observed.mask.size).reshape(observed.mask.shape).astype(bool)
    result = FitResult(runs=_dataset(records, keys), best=dict(best_rec["parameters"]) if best_rec else {},
                       best_score=float(best_rec["score"]) if best_rec else math.nan, best_run=best_run,
                       uncertainty=est, tolerance=tol, bounds=bounds, observed=observed, footprint=fp,
                       failed=len(records) - len(ok), records=records)
    result.wall_time = time.perf_counter() - t_start
    if folder is not None:
        write(result, folder, prepared.grid)
    return result


def _run_round(client, base, obs, tasks, progress) -> list[dict]:
    from ..common.cluster import collect

    def failed(t, exc):  # the worker died, or the task could not be unpickled
        return {"run": t["run"], "round": t["round"], "parameters": t["parameters"], "status": "failed",
                "error": failure(exc), "notes": [], "wall_time": 0.0}

    futures = {client.submit(_run_one, base, obs, t, pure=False): t for t in tasks}
    out = collect(client, futures, failed, progress=progress, label="  ")
    return sorted(out, key=lambda r: r["run"])


TERMS = {"score": ("1", "misfit S = area_term + runout_term + depth_term (docs/model.md §9.2)"),
         "jaccard": ("1", "Jaccard index of the observed cells and the run's footprint"),
         "area_term": ("1", "1 - jaccard"),
         "runout_m": ("m", "runout along the path line"),
         "runout_term": ("1", "w_r |R - R_obs| / (R_obs - s_top)"),
         "depth_rmse_m": ("m", "RMSE of deposit_height at the observed points"),
         "depth_term": ("1", "w_d RMSE / RMS(observed depths)"),
         "footprint_m2": ("m2", "area of the run's footprint"),
         "wall_time": ("s", "run time on its worker")}


def _dataset(records: Sequence[dict], keys: Sequence[str]):
    import xarray as xr

    n = len(records)
    data = {}
    for name, (units, long_name) in TERMS.items():
        data[name] = ("run", np.array([r.get(name, math.nan) for r in records], dtype=float),
                      {"units": units, "long_name": long_name})
    coords = {"run": ("run", np.arange(n)),
              "round": ("run", np.array([r["round"] for r in records], dtype=np.int32),
                        {"long_name": "search round: 0 the first design, then the refinements"}),
              "status": ("run", np.array([r["status"] for r in records], dtype=str)),
              "error": ("run", np.array([r["error"] for r in records], dtype=str))}
    for k in keys:
        coords[f"param_{k}"] = ("run", np.array([r["parameters"][k] for r in records], dtype=float),
                                {"long_name": f"scene key {k}"})
    return xr.Dataset(data, coords=coords)


def decimals(lo: float, hi: float) -> int:
    """Decimals that show a value in the box ``[lo, hi]`` to about a thousandth of its width (friction angles
    in 20..36 degrees to a tenth of a degree, a pore-pressure ratio in 0.6..1 to a thousandth)."""
    width = abs(float(hi) - float(lo))
    return max(0, 2 - math.floor(math.log10(width))) if width > 0 and math.isfinite(width) else 3


def format_table(res: FitResult) -> str:
    """The runs by score (best first) and the estimate with its uncertainty."""
    keys = list(res.bounds)
    dec = {k: decimals(*res.bounds[k]) for k in keys}
    extra = [("runout m", "runout_m")] + ([("depth rmse m", "depth_rmse_m")] if res.observed.depths is not None
                                          else [])
    head = (["run", "round"] + keys + ["score", "1-Jaccard"] + [h for h, _ in extra] + ["status"])
    widths = [max(len(h), 9) for h in head]
    widths[0], widths[1] = 4, 5
    lines = ["  ".join(h.rjust(w) for h, w in zip(head, widths, strict=True))]
    lines.append("-" * len(lines[0]))
    order = sorted(res.records, key=lambda r: (r["status"] != "ok", r.get("score", math.inf), r["run"]))
    for r in order:
        ok = r["status"] == "ok"
        cells = [str(r["run"]), str(r["round"] + 1)] + [f"{r['parameters'][k]:.{dec[k]}f}" for k in keys]
        cells += [f"{r['score']:.4f}" if ok else "-", f"{r['area_term']:.4f}" if ok else "-"]
        cells += [(f"{r[v]:.1f}" if v == "runout_m" else f"{r[v]:.3f}") if ok and math.isfinite(r[v]) else "-"
                  for _, v in extra]
        cells.append(("best" if r["run"] == res.best_run else "ok") if ok else "failed")
        lines.append("  ".join(c.rjust(w) for c, w in zip(cells, widths, strict=True)))
    if res.best:
        lines.append("")
        for k in keys:
            a, b = res.uncertainty[k]
            lines.append(f"best {k} = {res.best[k]:.{dec[k]}f}, range {a:.{dec[k]}f} .. {b:.{dec[k]}f} (runs within "
                         f"{res.tolerance:.4f} "
                         f"of the best score {res.best_score:.4f}, widened by half the last round's step)")
    else:
        lines.append("\nno run succeeded: no estimate")
    return "\n".join(lines)


def write(res: FitResult, folder, grid) -> None:
    """``fit.json``, ``fit.nc`` and ``fit.txt`` into the checked output folder ``folder``."""
    import xarray as xr

    from ..inputs.grid import write_netcdf

    with folder.staged() as tmp:
        summary = {"observed": res.observed.describe(),
                   "score": "S = (1 - J) + w_r |R - R_obs| / (R_obs - s_top) + w_d RMSE(h) / RMS(h_obs) "
                            "(docs/model.md §9.2)",
                   "bounds": {k: list(v) for k, v in res.bounds.items()},
                   "best": {"run": res.best_run, "parameters": res.best, "score": res.best_score},
                   "uncertainty": {k: list(v) for k, v in res.uncertainty.items()},
                   "tolerance": res.tolerance,
                   "uncertainty_definition": "range of the runs whose score is within the tolerance of the best, "
                                             "widened by half the last round's sampling step, within the bounds",
                   "runs": [{k: v for k, v in r.items() if k != "footprint"} for r in res.records],
                   "failed": res.failed, "wall_time_s": res.wall_time}
        from ..common.store import jsonable

        # NaN (no runout, no depths) as null: fit.json stays strict JSON
        (tmp / "fit.json").write_text(json.dumps(jsonable(summary), indent=1, allow_nan=False) + "\n")
        ds = res.runs.copy()
        maps = {"observed": res.observed.mask.astype(np.uint8)}
        if res.footprint is not None:
            maps["best_footprint"] = res.footprint.astype(np.uint8)
        grid_ds = xr.Dataset({k: (("y", "x"), v) for k, v in maps.items()},
                             coords={"y": grid.dtm["y"].values, "x": grid.dtm["x"].values})
        grid_ds["observed"].attrs = {"long_name": "cells of the observed polygon (1)"}
        if "best_footprint" in grid_ds:
            grid_ds["best_footprint"].attrs = {"long_name": "the best run's footprint (1)"}
        ds = xr.merge([ds, grid.georeference(grid_ds)])
        ds.attrs = {"Conventions": "CF-1.8", "title": "back-analysis: score over the design",
                    "best": json.dumps(res.best), "tolerance": res.tolerance}
        write_netcdf(ds, tmp / "fit.nc")
        (tmp / "fit.txt").write_text(res.table() + "\n")
        folder.commit(tmp, list(FIT_FILES))
    res.out_dir = str(folder.path)


# ------------------------------------------------------------------------------------------------ command line

def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``debrisflow fit`` on the CLI's subparsers."""
    p = subparsers.add_parser("fit", help=HELP, description="Find the values of scene keys (within bounds) whose "
                              "run best reproduces an observed event: its affected-area (or deposit) polygon, "
                              "optionally its runout and deposit depths at points. A Latin hypercube of runs on "
                              "Dask, then refinements around the best (docs/model.md §9.2).")
    p.add_argument("scene", help="scene file (TOML)")
    p.add_argument("--observed", required=True, metavar="FILE[:LAYER]",
                   help="polygons of the observed affected area (or deposit, --observed-kind deposit)")
    p.add_argument("--observed-kind", choices=tuple(KINDS), default="affected",
                   help="affected: compared with max_flow_height; deposit: with deposit_height")
    p.add_argument("--threshold", type=float, default=None, metavar="M", help="height (m) at which a run's cell "
                   "is in its footprint (default: the scene's [run] arrival_threshold)")
    p.add_argument("--runout", type=float, default=None, metavar="M",
                   help="observed runout, m along the scene's path line")
    p.add_argument("--depths", default=None, metavar="FILE[:LAYER]", help="points with observed deposit depths")
    p.add_argument("--depth-attribute", default="depth", help="the points' depth attribute (m)")
    p.add_argument("--runout-weight", type=float, default=1.0, help="weight w_r of the runout term")
    p.add_argument("--depth-weight", type=float, default=1.0, help="weight w_d of the depth term")
    p.add_argument("--param", action="append", default=[], metavar="KEY=LO:HI",
                   help="a scene key to fit and its bounds, e.g. friction_angle=20:34 or turbulence=200:1000 "
                   "(repeatable)")
    p.add_argument("--runs", type=int, default=16, help="runs in all: half in the first design, the rest in the "
                   "refinements")
    p.add_argument("--rounds", type=int, default=2, help="refinement rounds after the first design")
    p.add_argument("--shrink", type=float, default=0.5, help="each refinement's box over the last one's")
    p.add_argument("--tolerance", type=float, default=None, help="score tolerance of the uncertainty (default: the "
                   "score of moving the observed outline by half a DTM cell)")
    p.add_argument("--seed", type=int, default=0, help="seed of the design")
    p.add_argument("--node-spacing", type=float, default=None, metavar="M",
                   help="node spacing, m (overrides the scene's [run] node_spacing)")
    p.add_argument("--end-time", type=float, default=None, metavar="S",
                   help="simulated time, s (overrides the scene's [run] end_time)")
    add_cluster_options(p)
    add_output_options(p, "fit-out")
    return p


def main(args) -> int:
    """``debrisflow fit``: 0 done, 1 if a run failed (the others are kept and the estimate written), 2 bad
    input."""
    from ..pipeline.prepare import prepare
    from ..scene.checks import check_key
    from ..scene.scene import Scene

    t0 = time.perf_counter()
    try:
        scene = Scene.from_toml(args.scene)
        changes = {}
        for option, key in (("node_spacing", "node_spacing"), ("end_time", "end_time")):
            value = getattr(args, option)
            if value is not None:
                check_key("run", key, value, source="command line", field="--" + option.replace("_", "-"))
                changes[f"run_{key}"] = value
        scene = scene.replace(snapshot_times=[], **changes)
        bounds = check_bounds(scene, dict(parse_bounds(t) for t in args.param))
        budget(args.runs, args.rounds)
        from ..pipeline.outdir import check_output_folder

        check_output_folder(args.out, kind="fit", outputs=FIT_FILES, overwrite=args.overwrite)
        prepared = prepare(scene)
        threshold = args.threshold if args.threshold is not None else scene.run.arrival_threshold
        observed = observed_from_layer(args.observed, prepared.grid, kind=args.observed_kind, threshold=threshold,
                                       runout=args.runout, depths=args.depths,
                                       depth_attribute=args.depth_attribute, runout_weight=args.runout_weight,
                                       depth_weight=args.depth_weight)
        if observed.runout is not None and prepared.path_line is None:
            raise HazardInputError(args.scene, "[path]", "the scene has no path line to measure --runout along",
                                   "add a [path] section, or leave out --runout")
        print(f"fit: {', '.join(f'{k} {a:g}..{b:g}' for k, (a, b) in bounds.items())} to {observed.source} "
              f"({observed.kind}, {observed.mask.sum() * observed.cell_size ** 2:,.0f} m2), {args.runs} runs; "
              f"out {args.out}", flush=True)
        res = fit(scene, observed, bounds, runs=args.runs, rounds=args.rounds, shrink=args.shrink,
                  tolerance=args.tolerance, seed=args.seed, out_dir=args.out, scheduler=args.scheduler,
                  n_workers=args.workers, processes=not args.threads, prepared=prepared,
                  progress=not args.quiet, overwrite=args.overwrite)
    except HazardInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print()
    print(res.table())
    print(f"\n{len(res.records)} runs, {res.failed} failed, {time.perf_counter() - t0:.1f} s; written to "
          f"{res.out_dir}")
    kinds: dict[str, int] = {}
    for r in res.records:
        for note in r.get("notes", []):
            kind = note.split(":", 1)[0].strip()
            kinds[kind] = kinds.get(kind, 0) + 1
    for kind, n in kinds.items():
        print(f"  note: {n} of {len(res.records)} runs: {kind} (see fit.json)")
    for r in res.records:
        if r["status"] != "ok":
            print(f"  failed run {r['run']} ({r['parameters']}): {r['error']}", file=sys.stderr)
    return 1 if res.failed else 0


__all__ = ["Observed", "observed_from_layer", "footprint", "footprint_layer", "jaccard", "dilate", "resolution",
           "score", "travel_of", "parse_bounds", "check_bounds", "latin_hypercube", "budget", "refined_box",
           "uncertainty",
           "fit", "FitResult", "format_table", "write", "add_parser", "main", "KINDS", "FIT_FILES"]
