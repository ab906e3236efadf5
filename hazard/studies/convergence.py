"""How much a scene's hazard maps still depend on the node spacing: ``debrisflow run SCENE --convergence``.

The scene runs at the node spacings ``s``, ``s √2`` and ``s · 2`` (``levels=2``: the first two), each a separate
run on Dask, the coarsest first. Level 1 is the finest. The output folder holds

- ``spacing-<s>m/`` per level: what ``debrisflow run`` writes (``hazard.nc``, GeoTIFFs, ``summary.json``, ...),
  with its own marker;
- ``convergence.nc``: per pair of consecutive levels the difference maps (finer minus coarser, on the DTM grid) of
  ``max_flow_height`` (m), ``max_flow_speed`` (m/s) and ``deposit_height`` (m), and per layer an error-estimate map
  of the finest level (``<layer>_error``, same unit; its ``method`` and ``order`` attributes say how it was made);
- ``convergence.json``: each level's cost and results, the change between levels, the observed order and the
  error estimate of every quantity (the table the command line prints).

The rule for the observed order and the error estimate is docs/model.md §9.1. A quantity ``f`` at spacings
``Δ1 < Δ2 < Δ3`` (ratio ``r = √2``) gives ``e21 = f2 - f1`` and ``e32 = f3 - f2``; when both have the same sign (a
monotone sequence) and ``p = ln(|e32| / |e21|) / ln r`` lies in ``[0.5, 4]`` (:data:`ORDER_RANGE`), the error of the
finest level is Richardson's ``|e21| / (r^p - 1)``; otherwise, and with two levels, it is the raw difference
``|e21|``. A map uses the same rule on the mean absolute difference over the cells the flow reached at any level,
and its error map is ``|f1 - f2| / (r^p - 1)`` or ``|f1 - f2|``.

An interrupted or failed study resumes: a level whose folder holds the outputs of the same scene at the same
spacing (``summary.json`` → ``scene_hash``) is not run again.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import sys
import time
from dataclasses import dataclass

import numpy as np

from ..common.cluster import each_result, failure
from ..common.errors import HazardInputError
from ..common.store import jsonable

#: Ratio of consecutive node spacings.
RATIO = math.sqrt(2.0)
#: Observed orders accepted as clean enough for Richardson's estimate (docs/model.md §9.1).
ORDER_RANGE = (0.5, 4.0)
#: Flow heights (m) whose map areas are compared.
AREA_THRESHOLDS = (0.1, 1.0)
#: The map layers compared between levels: name -> unit.
LAYERS = {"max_flow_height": "m", "max_flow_speed": "m s-1", "deposit_height": "m"}
#: The result quantities of a level: name -> (unit, label of the printed table, format).
QUANTITIES = {
    "runout_m": ("m", "runout (m)", "{:,.1f}"),
    "runout_angle_deg": ("deg", "runout angle (°)", "{:.2f}"),
    "area_above_0.1m_m2": ("m2", "area > 0.1 m (m²)", "{:,.0f}"),
    "area_above_1m_m2": ("m2", "area > 1 m (m²)", "{:,.0f}"),
    "max_flow_height_m": ("m", "max flow height (m)", "{:.2f}"),
    "max_flow_speed_m_s": ("m s-1", "max speed (m/s)", "{:.2f}"),
    "deposit_volume_m3": ("m3", "deposit volume (m³)", "{:,.0f}"),
}
#: What a level costs: name -> label, format.
COSTS = {"nodes": ("nodes", "{:,d}"), "steps": ("steps", "{:,d}"), "wall_time_s": ("wall time (s)", "{:.1f}"),
         "cpu_time_s": ("CPU time (s)", "{:.1f}")}
#: Files of the study folder besides the level folders.
STUDY_FILES = ("convergence.nc", "convergence.json")
RULE = (f"observed order p = ln(|f3 - f2| / |f2 - f1|) / ln(r), r = sqrt(2), level 1 the finest; Richardson's "
        f"error of level 1, |f2 - f1| / (r^p - 1), when f3 - f2 and f2 - f1 have the same sign and "
        f"{ORDER_RANGE[0]} <= p <= {ORDER_RANGE[1]}; otherwise (and with two levels) the raw difference |f2 - f1|")


# ------------------------------------------------------------------------------------------ the estimate

@dataclass(frozen=True)
class ErrorEstimate:
    """The error of the finest level's value of one quantity.

    error : the estimate (the quantity's unit, >= 0); method : ``"richardson"``, ``"raw difference"`` or ``"no
    change"``; order : the observed order p (None unless the method is Richardson); extrapolated : Richardson's
    estimate of the converged value (None otherwise); reason : why the raw difference was taken.
    """

    error: float | None
    method: str
    order: float | None = None
    extrapolated: float | None = None
    reason: str = ""

    def to_dict(self) -> dict:
        return {"error": self.error, "method": self.method, "order": self.order,
                "extrapolated": self.extrapolated, "reason": self.reason}


def observed_order(values, ratio: float = RATIO) -> tuple[float | None, str]:
    """The observed order p of ``values`` (finest first, spacings growing by ``ratio``) and, when it is not clean,
    why: ``(p, "")`` for a monotone sequence with p in :data:`ORDER_RANGE`, else ``(None, reason)``."""
    f = [float(v) for v in values]
    if len(f) < 3:
        return None, "two levels"
    if not all(math.isfinite(v) for v in f[:3]):
        return None, "a level has no value"
    e21, e32 = f[1] - f[0], f[2] - f[1]
    if e21 == 0.0 or e32 == 0.0:
        return None, "no change between two levels"
    if (e21 > 0) != (e32 > 0):
        return None, "not monotone"
    return _clean_order(abs(e21), abs(e32), ratio)


def _clean_order(d21: float, d32: float, ratio: float) -> tuple[float | None, str]:
    """The order from the sizes of the two changes (d21 the finer pair's, > 0), if it lies in :data:`ORDER_RANGE`."""
    if d21 <= 0.0 or d32 <= 0.0:
        return None, "no change between two levels"
    p = math.log(d32 / d21) / math.log(ratio)
    if not ORDER_RANGE[0] <= p <= ORDER_RANGE[1]:
        return None, f"order {p:.2f} outside {ORDER_RANGE[0]:g}..{ORDER_RANGE[1]:g}"
    return p, ""


def error_estimate(values, ratio: float = RATIO) -> ErrorEstimate:
    """The error of the finest of ``values`` (finest first, spacings growing by ``ratio``): Richardson's where
    the observed order is clean (:func:`observed_order`), else the raw difference of the two finest."""
    f = [float(v) for v in values]
    if len(f) < 2 or not (math.isfinite(f[0]) and math.isfinite(f[1])):
        return ErrorEstimate(None, "raw difference", reason="a level has no value")
    e21 = f[1] - f[0]
    if len(f) >= 3 and e21 == 0.0 and f[2] == f[1]:
        return ErrorEstimate(0.0, "no change")
    p, reason = observed_order(f, ratio)
    if p is None:
        return ErrorEstimate(abs(e21), "raw difference", reason=reason)
    factor = ratio ** p - 1.0
    return ErrorEstimate(abs(e21) / factor, "richardson", order=p, extrapolated=f[0] - e21 / factor)


def map_order(mean_changes, ratio: float = RATIO) -> tuple[float | None, str]:
    """The observed order of a map from the mean absolute changes of the finer and the coarser pair (finer
    first), with the rule of :func:`observed_order` (a mean change has no sign to compare)."""
    if len(mean_changes) < 2:
        return None, "two levels"
    return _clean_order(float(mean_changes[0]), float(mean_changes[1]), ratio)


def spacings(finest: float, levels: int = 3, ratio: float = RATIO) -> tuple[float, ...]:
    """The node spacings of a study, finest first (m)."""
    return tuple(float(finest) * ratio ** k for k in range(levels))


# ------------------------------------------------------------------------------------------ one level

def level_metrics(maps, summary: dict, prepared) -> dict:
    """The result quantities of one level (:data:`QUANTITIES`) from its maps and summary.

    Areas: DTM cells whose ``max_flow_height`` exceeds each of :data:`AREA_THRESHOLDS`, times the cell area (m²).
    Deposit volume: ``deposit_height`` (bed-normal) over the cells, each ``h / cos θ`` times its plan area (m³).
    Runout angle: ``atan(Δz / L)`` from the path line's point at the release's top (``runout.release_top_m``) to
    its point at the runout (``runout.runout_m``), ``L`` the distance along the line between them, ``Δz`` the drop
    of the core's bed between them (degrees; None without a ``[path]``).
    """
    terrain = prepared.grid.terrain
    cell = terrain.dx * terrain.dy
    h = np.nan_to_num(np.asarray(maps["max_flow_height"].values, dtype=np.float64))
    out = {f"area_above_{t:g}m_m2": float(np.count_nonzero(h > t) * cell) for t in AREA_THRESHOLDS}
    deposit = prepared.grid.to_terrain(np.nan_to_num(np.asarray(maps["deposit_height"].values, dtype=np.float64)))
    z = np.asarray(terrain.elevation, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        gy, gx = np.gradient(z, terrain.dy, terrain.dx)
    secant = np.sqrt(1.0 + np.nan_to_num(gx) ** 2 + np.nan_to_num(gy) ** 2)  # 1 / cos θ
    out["deposit_volume_m3"] = float(np.sum(deposit * secant) * cell)
    peaks = summary["peaks"]
    out["max_flow_height_m"] = float(peaks["max_flow_height_m"])
    out["max_flow_speed_m_s"] = float(peaks["max_flow_speed_m_s"])
    run = summary.get("runout")
    out["runout_m"] = float(run["runout_m"]) if run else None
    out["runout_angle_deg"] = None
    if run and prepared.path_line is not None:
        line = prepared.path_line
        top, front = line.interpolate(run["release_top_m"]), line.interpolate(run["runout_m"])
        zs = terrain.sample([top.x, front.x], [top.y, front.y])["elevation"]
        length = run["runout_m"] - run["release_top_m"]
        if length > 0:
            out["runout_angle_deg"] = math.degrees(math.atan2(float(zs[0] - zs[1]), length))
    return out


def _run_level(prepared, numba_threads: int | None = None) -> dict:
    """Run one level on a worker; returns its maps, summary, checkpoints and cost, or its error (never raises
    for a failing run: a failed level is a result of the study)."""
    if numba_threads:
        import numba

        numba.set_num_threads(max(1, min(int(numba_threads), numba.config.NUMBA_NUM_THREADS)))
    from debrisflow.resources import kernels_ready

    from ..pipeline.run import run_prepared

    t0, c0 = time.perf_counter(), time.process_time()
    out = {"status": "ok", "error": "", "compiled": not kernels_ready()}
    try:
        result = run_prepared(prepared)
        result.summary["run"]["wall_time_s"] = time.perf_counter() - t0
        out.update(maps=result.maps, summary=result.summary, checkpoints=result.checkpoints,
                   snapshots=result.snapshots)
    except Exception as exc:
        out.update(status="failed", error=failure(exc))
    out["wall_time_s"] = time.perf_counter() - t0
    out["cpu_time_s"] = time.process_time() - c0
    return out


def level_folder(spacing: float) -> str:
    """The name of a level's sub-folder."""
    return f"spacing-{spacing:.3f}m"


# ------------------------------------------------------------------------------------------ the study

@dataclass
class ConvergenceResult:
    """What :func:`run_convergence` returns: the record written as ``convergence.json`` (``record``), the
    difference and error maps of ``convergence.nc`` (``maps``, an ``xarray.Dataset``), the folder, and how many
    levels ran now, were taken from an earlier run, or failed."""

    record: dict
    maps: object
    out_dir: str
    ran: int
    reused: int
    failed: int

    def table(self) -> str:
        return format_table(self.record)


def run_convergence(scene, out_dir, *, levels: int = 3, client=None, scheduler: str | None = None,
                    n_workers: int | None = None, processes: bool = True, memory_limit: float | None = None,
                    resume: bool = True, overwrite: bool = False, progress=True, option: str = "--out"
                    ) -> ConvergenceResult:
    """Run ``scene`` at ``levels`` (2 or 3) node spacings, ``s``, ``s √2`` (and ``s · 2``), on Dask and compare.

    ``s`` is the scene's ``[run] node_spacing`` (else the DTM's cell size). Every level is checked
    (:func:`hazard.pipeline.prepare.prepare`, with ``memory_limit`` in bytes) before anything runs, so bad input raises
    :class:`~hazard.common.errors.HazardInputError` with nothing run. ``out_dir`` follows :mod:`hazard.pipeline.outdir`
    (kind ``"convergence"``). client / scheduler / n_workers / processes: where the levels run
    (:func:`hazard.common.cluster.connect`; a ``LocalCluster`` by default). ``resume``: keep the levels already in
    ``out_dir`` for the same scene and spacing. ``progress``: True prints a line per finished level on stderr; a
    callable gets those lines instead.
    """
    from ..pipeline.outdir import check_output_folder
    from ..pipeline.prepare import prepare

    t_start = time.perf_counter()
    if levels not in (2, 3):
        raise HazardInputError(scene.source, "--levels", f"must be 2 or 3, got {levels!r}",
                               "give --levels 2 (s, s√2) or --levels 3 (s, s√2, 2s)")
    say = progress if callable(progress) else ((lambda line: print(line, file=sys.stderr, flush=True))
                                               if progress else (lambda line: None))
    folder = check_output_folder(out_dir, kind="convergence", outputs=STUDY_FILES, overwrite=overwrite,
                                 option=option)
    base = prepare(scene, memory_limit=memory_limit)
    prepared = [base]
    for s in spacings(base.node_spacing, levels)[1:]:
        prepared.append(prepare(scene.replace(run_node_spacing=s), memory_limit=memory_limit))
    names = [level_folder(p.node_spacing) for p in prepared]
    for name in names:
        if (folder.path / name).exists() and name not in folder.own_files:
            raise HazardInputError(folder.path, option, f"already holds {name}, not written by debrisflow",
                                   "move it, or choose another output folder")
    folder.mark(names)  # before the first level, so an interrupted study is still recognised
    results: dict[int, dict] = {}
    for k, name in enumerate(names):
        kept = _earlier_level(folder.path / name, prepared[k]) if resume else None
        if kept is not None:
            results[k] = kept
    reused = len(results)
    if reused:
        say(f"  resuming: {reused} of {levels} levels already in {folder.path}")
    pending = [k for k in reversed(range(levels)) if k not in results]  # the coarsest first
    if pending:
        from ..common.cluster import connect

        own = client is None and not scheduler
        workers = n_workers or min(os.cpu_count() or 1, len(pending))
        with connect(client, scheduler, n_workers=workers, processes=processes) as c:
            slots = sum(c.nthreads().values()) or 1
            threads = max(1, (os.cpu_count() or 1) // slots) if own else 1
            _run_pending(c, prepared, pending, names, folder, threads, results, say)
    record = study_record(scene, prepared, results, names)
    maps = difference_maps(prepared, results)
    _write_study(folder, record, maps, names)
    record["wall_time_s"] = time.perf_counter() - t_start
    failed = sum(results[k]["status"] != "ok" for k in results)
    return ConvergenceResult(record=record, maps=maps, out_dir=str(folder.path), ran=len(pending),
                             reused=reused, failed=failed)


def _run_pending(client, prepared, pending, names, folder, threads, results, say) -> None:
    """Submit the pending levels, coarsest first; write each level's folder as it completes."""
    futures = {}
    for k in pending:
        # The prepared level (terrain grids, seeded nodes: tens of MB on a real DTM) travels as data of its own
        # rather than inside the task.
        data = client.scatter(prepared[k], hash=False)
        futures[client.submit(_run_level, data, threads, pure=False,
                              key=f"convergence-{names[k]}-{time.time_ns()}")] = k

    def failed(k, exc):  # the worker died or the task could not be unpickled
        return {"status": "failed", "error": failure(exc), "wall_time_s": None, "cpu_time_s": None}

    def handle(k, out):
        if out["status"] == "ok":
            _write_level(folder.path / names[k], prepared[k], out)
        results[k] = out
        s = prepared[k].node_spacing
        if out["status"] == "ok":
            run = out["summary"]["run"]
            say(f"  level {k + 1} ({s:.2f} m): {out['summary']['nodes']['count']:,} nodes, "
                f"{run['steps']:,} steps, {out['wall_time_s']:.1f} s ({run['status']})")
        else:
            say(f"  level {k + 1} ({s:.2f} m) failed: {out['error']}")

    each_result(client, futures, failed, handle)


def _write_level(path, prepared, out: dict) -> None:
    """A level's outputs, as ``debrisflow run`` writes them, plus its cost in ``summary.json`` → ``convergence``."""
    from ..pipeline.outputs import HazardResult

    summary = dict(out["summary"])
    summary["convergence"] = {"wall_time_s": out["wall_time_s"], "cpu_time_s": out["cpu_time_s"],
                              "compiled": out.get("compiled", False)}
    result = HazardResult(maps=out["maps"], summary=summary, checkpoints=out.get("checkpoints"),
                          snapshots=out.get("snapshots"), prepared=prepared)
    result.write(path, overwrite=False)
    out["summary"] = summary


def _earlier_level(path, prepared) -> dict | None:
    """The outputs of an earlier run of this level in ``path`` (same scene hash and spacing), or None."""
    import xarray as xr

    try:
        summary = json.loads((path / "summary.json").read_text())
        if (summary.get("scene_hash") != prepared.scene_hash
                or summary.get("nodes", {}).get("spacing_m") != prepared.node_spacing):
            return None
        maps = xr.load_dataset(path / "hazard.nc", decode_coords="all")
    except (OSError, ValueError, KeyError):
        return None
    cost = summary.get("convergence", {})
    return {"status": "ok", "error": "", "maps": maps, "summary": summary, "reused": True,
            "wall_time_s": cost.get("wall_time_s"), "cpu_time_s": cost.get("cpu_time_s"),
            "compiled": bool(cost.get("compiled", False))}


def study_record(scene, prepared, results: dict, names) -> dict:
    """The study as ``convergence.json`` holds it (levels finest first)."""
    levels = []
    for k, p in enumerate(prepared):
        out = results.get(k, {"status": "not run", "error": ""})
        row = {"level": k + 1, "spacing_m": p.node_spacing, "folder": names[k], "status": out["status"],
               "error": out.get("error", ""), "reused": bool(out.get("reused", False))}
        if out["status"] == "ok":
            sm = out["summary"]
            row.update(nodes=int(sm["nodes"]["count"]), steps=int(sm["run"]["steps"]),
                       wall_time_s=out.get("wall_time_s"), cpu_time_s=out.get("cpu_time_s"),
                       compiled=bool(out.get("compiled", False)), run_status=sm["run"]["status"],
                       model=sm["model"]["level"], notes=list(sm.get("notes", [])))
            row.update(level_metrics(out["maps"], sm, p))
        levels.append(row)
    quantities = {}
    for name, (unit, label, _) in QUANTITIES.items():
        values = [lv.get(name) for lv in levels]
        clean = [math.nan if v is None else float(v) for v in values]
        changes = []
        for k in range(len(levels) - 1):
            fine, coarse = clean[k], clean[k + 1]
            diff = fine - coarse
            changes.append({"from_spacing_m": levels[k + 1]["spacing_m"], "to_spacing_m": levels[k]["spacing_m"],
                            "change": _finite(diff),
                            "change_percent": _finite(100.0 * diff / coarse) if coarse else None})
        quantities[name] = {"unit": unit, "label": label, "values": values, "changes": changes,
                            **error_estimate(clean).to_dict()}
    return {"scene": str(scene.source), "title": scene.title, "scene_hash": prepared[0].scene_hash,
            "ratio": RATIO, "rule": RULE, "levels": levels, "quantities": quantities}


def _finite(v: float):
    return float(v) if math.isfinite(v) else None


def difference_maps(prepared, results: dict):
    """``convergence.nc``: the difference maps between consecutive levels (finer minus coarser) and the error
    estimate of the finest level's maps, on the DTM grid (the maps of every level lie on the DTM's cells,
    whatever the spacing; a grid that differs raises)."""
    import xarray as xr

    n = len(prepared)
    ok = [k for k in range(n) if results.get(k, {}).get("status") == "ok"]
    grid = prepared[0].grid
    ds = xr.Dataset(attrs={"Conventions": "CF-1.8", "title": f"{prepared[0].scene.title or 'debrisflow'}: "
                           "convergence of the hazard maps with the node spacing", "rule": RULE,
                           "scene_hash": prepared[0].scene_hash,
                           "spacings_m": [float(p.node_spacing) for p in prepared]})
    pairs = [k for k in range(n - 1) if k in ok and k + 1 in ok]
    if not pairs:
        return ds
    maps = {k: results[k]["maps"] for k in ok}
    for k in ok[1:]:
        xr.align(maps[ok[0]], maps[k], join="exact")  # same DTM grid; raises if not
    labels = [f"{prepared[k + 1].node_spacing:.3f}m->{prepared[k].node_spacing:.3f}m" for k in pairs]
    coords = {"pair": ("pair", labels, {"long_name": "coarser spacing -> finer spacing"}),
              "finer_spacing": ("pair", [prepared[k].node_spacing for k in pairs], {"units": "m"}),
              "coarser_spacing": ("pair", [prepared[k + 1].node_spacing for k in pairs], {"units": "m"})}
    y, x = maps[ok[0]]["y"].values, maps[ok[0]]["x"].values
    for layer, unit in LAYERS.items():
        diffs = np.stack([np.asarray(maps[k][layer].values, dtype=np.float64)
                          - np.asarray(maps[k + 1][layer].values, dtype=np.float64) for k in pairs])
        ds[f"{layer}_difference"] = xr.DataArray(
            diffs, dims=("pair", "y", "x"), coords={**coords, "y": y, "x": x},
            attrs={"units": unit, "long_name": f"{layer} of the finer level minus that of the coarser",
                   "grid_mapping": "spatial_ref"})
        means = [_mean_abs(d, [maps[k][layer].values, maps[k + 1][layer].values])
                 for d, k in zip(diffs, pairs, strict=True)]
        fine_pair = pairs[0] == 0
        if not fine_pair:
            continue  # the finest level failed: no error map of it
        p, reason = map_order(means if len(pairs) >= 2 and pairs[1] == 1 else means[:1])
        err = np.abs(diffs[0]) / (RATIO ** p - 1.0) if p is not None else np.abs(diffs[0])
        ds[f"{layer}_error"] = xr.DataArray(
            err, dims=("y", "x"), coords={"y": y, "x": x},
            attrs={"units": unit, "long_name": f"estimated error of the finest level's {layer}",
                   "method": "richardson" if p is not None else "raw difference",
                   "order": p if p is not None else np.nan, "mean_abs_differences": means, "reason": reason,
                   "grid_mapping": "spatial_ref"})
    return grid.georeference(ds)


def _mean_abs(diff: np.ndarray, layers) -> float:
    """Mean of ``|diff|`` over the cells where either level's layer is non-zero (the flow's cells)."""
    reached = np.zeros(diff.shape, dtype=bool)
    for a in layers:
        reached |= np.nan_to_num(np.asarray(a, dtype=np.float64)) != 0.0
    return float(np.mean(np.abs(np.nan_to_num(diff[reached])))) if reached.any() else 0.0


def _write_study(folder, record: dict, maps, names) -> None:
    """``convergence.nc`` and ``convergence.json`` (each written whole, then renamed), the marker, and this
    program's files of an earlier study that this one does not write again removed."""
    from ..common.interrupts import held
    from ..inputs.grid import write_netcdf

    path = folder.path
    tmp_nc, tmp_json = path / "convergence.nc.part", path / "convergence.json.part"
    write_netcdf(maps, tmp_nc)
    tmp_json.write_text(json.dumps(jsonable(record), indent=1) + "\n")
    files = list(STUDY_FILES) + list(names)
    with held():
        os.replace(tmp_nc, path / "convergence.nc")
        os.replace(tmp_json, path / "convergence.json")
        for name in folder.own_files:
            stale = path / name
            if name in files or not name.startswith("spacing-"):
                continue
            if stale.is_dir():
                shutil.rmtree(stale)
        folder.own_files = []
        folder.mark(files)


# ------------------------------------------------------------------------------------------ the table

def format_table(record: dict) -> str:
    """The study as the command line prints it: each level's cost and results (coarsest on the left), then
    the change between levels, the observed order and the error estimate of the finest level."""
    levels = record["levels"][::-1]
    head = [f"{lv['spacing_m']:.2f} m" for lv in levels]
    label_width = 22
    col = max(12, *(len(h) for h in head))

    def row(label, cells):
        return f"  {label:<{label_width}}" + "".join(f"{c:>{col}}" for c in cells)

    lines = [row("node spacing", head)]
    for name, (label, fmt) in COSTS.items():
        cells = [_fmt(lv.get(name), fmt) + ("*" if lv.get("compiled") and name.endswith("time_s") else "")
                 for lv in levels]
        lines.append(row(label, cells))
    for name, q in record["quantities"].items():
        lines.append(row(q["label"], [_fmt(v, QUANTITIES[name][2]) for v in q["values"][::-1]]))
    if any(lv.get("compiled") for lv in levels):
        lines.append("  * includes compiling the solver (the first run after installing)")
    for lv in levels:
        if lv["status"] != "ok":
            lines.append(f"  level {lv['level']} ({lv['spacing_m']:.2f} m) {lv['status']}: {lv['error']}")
    changes = [f"{c['from_spacing_m']:.2f}→{c['to_spacing_m']:.2f} m"
               for c in next(iter(record["quantities"].values()))["changes"][::-1]]
    finest = record["levels"][0]["spacing_m"]
    cw = 20
    lines += ["", f"  {'change with refinement':<{label_width}}" + "".join(f"{c:>{cw}}" for c in changes)
              + f"{'order p':>9}   error of the {finest:.2f} m run"]
    for name, q in record["quantities"].items():
        fmt = QUANTITIES[name][2]
        cells = []
        for c in q["changes"][::-1]:
            if c["change"] is None:
                cells.append("n/a")
            else:
                pct = f" ({c['change_percent']:+.1f} %)" if c["change_percent"] is not None else ""
                cells.append(_signed(c["change"], fmt) + pct)
        order = f"{q['order']:.2f}" if q["order"] is not None else "-"
        if q["error"] is None:
            err = "n/a"
        elif q["method"] == "richardson":
            err = f"{_fmt(q['error'], fmt)} (Richardson)"
        else:
            err = f"{_fmt(q['error'], fmt)} ({q['method']}{', ' + q['reason'] if q['reason'] else ''})"
        lines.append(f"  {q['label']:<{label_width}}" + "".join(f"{c:>{cw}}" for c in cells) + f"{order:>9}   {err}")
    return "\n".join(lines)


def map_lines(maps) -> list[str]:
    """One line per error map of ``convergence.nc``: the mean absolute differences, the order and the method."""
    lines = []
    for layer, unit in LAYERS.items():
        name = f"{layer}_error"
        if name not in maps:
            continue
        a = maps[name].attrs
        means = " / ".join(f"{m:.3g}" for m in np.atleast_1d(a["mean_abs_differences"])[::-1])
        how = (f"Richardson, order {float(a['order']):.2f}" if a["method"] == "richardson"
               else f"{a['method']}{', ' + a['reason'] if a.get('reason') else ''}")
        lines.append(f"  {layer}: mean |change| {means} {unit.replace(' s-1', '/s')} over the flow's cells; "
                     f"error map {name} ({how})")
    return lines


def _fmt(v, fmt: str) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return fmt.format(v)


def _signed(v: float, fmt: str) -> str:
    text = fmt.format(abs(v))
    return ("-" if v < 0 else "+") + text


# ------------------------------------------------------------------------------------------ command line

def main(scene, out_dir, *, levels: int, scheduler: str | None, n_workers: int | None, processes: bool,
         memory_limit: float | None, resume: bool, overwrite: bool, progress: bool) -> int:
    """``debrisflow run SCENE --convergence``: 0 every level ran, 1 if one failed (bad input raises)."""
    t0 = time.perf_counter()
    res = run_convergence(scene, out_dir, levels=levels, scheduler=scheduler, n_workers=n_workers,
                          processes=processes, memory_limit=memory_limit, resume=resume, overwrite=overwrite,
                          progress=progress)
    print(res.table())
    print()
    for line in map_lines(res.maps):
        print(line)
    for lv in res.record["levels"]:
        for note in lv.get("notes", []):
            print(f"  note ({lv['spacing_m']:.2f} m): {note}")
    print(f"{len(res.record['levels'])} levels ({res.ran} run, {res.reused} already done, {res.failed} failed), "
          f"{time.perf_counter() - t0:.1f} s; written to {res.out_dir}")
    return 1 if res.failed else 0


__all__ = ["AREA_THRESHOLDS", "ORDER_RANGE", "RATIO", "ConvergenceResult", "ErrorEstimate", "error_estimate",
           "format_table", "level_metrics", "observed_order", "run_convergence", "spacings"]
