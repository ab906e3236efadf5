"""Screen placement optimiser: continuous stations and lengths along the path under a budget, multi-fidelity.

A placement is 1 to ``k_max`` rectangular screens (:func:`hazard.studies.placements.along_path`), each with its station
(m along the scene's path line) and length (m along the path) within bounds, a fixed width across it, centred on
the no-screen run's flow (:func:`hazard.studies.placements.flow_offsets`). Its cost is the total screen length times the
cost per metre; a placement costs at most the budget. The objective is an ensemble metric (default
``volume_passed``, m³ through the checkpoint line), minimised.

The search (docs/model.md §9.3):

1. coarse stage: a space-filling design (a Latin hypercube per screen count, :func:`design`) of ``n_coarse``
   placements, run at the coarse node spacing (``coarse_factor`` times the scene's) on Dask, with the no-screen
   run at that spacing first (it places the screens on the flow);
2. selection: the coarse stage's best by objective and its Pareto front (objective against cost,
   :func:`pareto`), at most ``confirm`` placements;
3. fine stage: those placements again at the scene's own node spacing. Each confirmed point reports its coarse and
   fine objective (the coarse stage's error, the price of its speed), and the confirmed runs' Pareto front is the
   answer. With ``members > 1`` every placement runs the same sampled members (common random numbers) at both
   stages; its objective is the members' mean and its spread their range.

Outputs: ``optimise.json`` (every run, the selection, the fronts, CPU times), ``optimise.csv`` (one row per run), ``optimise.gpkg`` (layers ``best``, ``front`` and ``confirmed``: their
screens as polygons, each with its placement's readable label)
and ``optimise.txt`` (the table :func:`format_table` prints).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..common.errors import HazardInputError
from ..common.options import add_cluster_options, add_output_options
from ..pipeline.qgisstyle import style_placements

HELP = "search screen stations and lengths under a budget: coarse screening, fine confirmation, Pareto front"
OPTIMISE_FILES = ("optimise.json", "optimise.csv", "optimise.txt", "optimise.gpkg")
STAGES = ("coarse", "fine")


# -------------------------------------------------------------------------------------------------- the design

@dataclass(frozen=True)
class Bounds:
    """The search space: ``stations`` (m along the path line) and ``lengths`` (m) of each screen as ``(lo, hi)``,
    up to ``k_max`` screens, ``budget`` (cost units) and ``cost_per_m`` (cost units per metre of screen)."""

    stations: tuple[float, float]
    lengths: tuple[float, float]
    k_max: int = 2
    budget: float = math.inf
    cost_per_m: float = 1.0

    def cost(self, lengths: Sequence[float]) -> float:
        return float(sum(lengths)) * self.cost_per_m


def check_bounds(b: Bounds, path_length: float | None = None, source: str = "command line") -> Bounds:
    """``b`` checked: ordered finite positive ranges, stations on the path line, ``k_max >= 1``, a budget that
    affords ``k_max`` screens of the shortest length. Raises :class:`HazardInputError` naming the option."""
    for opt, (lo, hi) in (("--stations", b.stations), ("--lengths", b.lengths)):
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
            raise HazardInputError(source, opt, f"{lo:g}:{hi:g} is not a range LO:HI with 0 <= LO < HI",
                                   f"give e.g. {opt} {'900:1400' if opt == '--stations' else '10:40'} (m)")
    if b.lengths[0] <= 0:
        raise HazardInputError(source, "--lengths", "the shortest screen must be longer than 0 m",
                               "give e.g. --lengths 10:40")
    if path_length is not None and b.stations[1] > path_length:
        raise HazardInputError(source, "--stations", f"{b.stations[1]:g} m is beyond the path line's end "
                               f"({path_length:.1f} m)", "give stations between 0 and the path length")
    if not (isinstance(b.k_max, (int, np.integer)) and b.k_max >= 1):
        raise HazardInputError(source, "--max-screens", f"must be an integer >= 1, got {b.k_max!r}",
                               "give e.g. --max-screens 2")
    if not (math.isfinite(b.cost_per_m) and b.cost_per_m > 0):
        raise HazardInputError(source, "--cost-per-m", f"must be > 0, got {b.cost_per_m:g}", "give e.g. 1")
    need = b.k_max * b.lengths[0] * b.cost_per_m
    if not (b.budget > 0) or need > b.budget * (1 + 1e-12):
        raise HazardInputError(source, "--budget", f"{b.budget:g} does not pay for {b.k_max} screen(s) of the "
                               f"shortest length {b.lengths[0]:g} m ({need:g})",
                               f"give --budget >= {need:g}, fewer --max-screens or a shorter --lengths minimum")
    return b


def design(n: int, b: Bounds, rng: np.random.Generator) -> list[dict]:
    """``n`` placements (``{"stations": [...], "lengths": [...]}``, m, stations ascending) spread over 1 to
    ``b.k_max`` screens (as evenly as ``n`` allows, the larger counts first to take the remainder): per count a
    Latin hypercube of the stations and lengths (:func:`hazard.studies.backanalysis.latin_hypercube`). A placement over
    the budget has its lengths scaled down to meet it, none below the shortest length (which
    :func:`check_bounds` makes affordable). Values are rounded to 0.1 m (lengths down)."""
    from .backanalysis import latin_hypercube

    if n < 1:
        raise HazardInputError("command line", "--coarse-runs", f"must be >= 1, got {n}", "give e.g. 24")
    counts = [n // b.k_max + (1 if k >= b.k_max - n % b.k_max else 0) for k in range(b.k_max)]
    out = []
    for k, m in zip(range(1, b.k_max + 1), counts, strict=True):
        if m == 0:
            continue
        lo = np.array([b.stations[0]] * k + [b.lengths[0]] * k)
        hi = np.array([b.stations[1]] * k + [b.lengths[1]] * k)
        for row in latin_hypercube(m, lo, hi, rng):
            st, ln = row[:k], row[k:]
            total = b.cost(ln)
            if total > b.budget:
                # shrink the part above the minimum so the total meets the budget exactly
                spare = ln - b.lengths[0]
                room = b.budget / b.cost_per_m - k * b.lengths[0]
                ln = b.lengths[0] + spare * (room / spare.sum() if spare.sum() > 0 else 0.0)
            ln = np.maximum(np.floor(ln * 10.0) / 10.0, b.lengths[0])
            st = np.clip(np.round(st, 1), *b.stations)
            order = np.argsort(st, kind="stable")
            out.append({"stations": [float(s) for s in st[order]], "lengths": [float(v) for v in ln[order]]})
    return out


def name_of(p: Mapping) -> str:
    """A placement's name: its screens ``s<station>x<length>`` joined by ``+`` (m)."""
    return "+".join(f"s{s:g}x{v:g}" for s, v in zip(p["stations"], p["lengths"], strict=True))


def pareto(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the non-dominated points of ``(objective, cost)`` pairs (both minimised), by cost then
    objective: a point is dominated when another is no worse in both and better in one. Points with a
    non-finite objective are never on the front; equal points are all kept."""
    idx = [i for i, (o, c) in enumerate(points) if math.isfinite(o) and math.isfinite(c)]
    front = []
    for i in idx:
        oi, ci = points[i]
        if not any(points[j][0] <= oi and points[j][1] <= ci and (points[j][0] < oi or points[j][1] < ci)
                   for j in idx if j != i):
            front.append(i)
    return sorted(front, key=lambda i: (points[i][1], points[i][0], i))


def select(objectives: Sequence[float], costs: Sequence[float], n: int, *, best: int | None = None,
           tiebreak: Sequence[float] | None = None) -> list[int]:
    """At most ``n`` indices to confirm: the ``best`` (default half of ``n``, rounded up) best objectives, ties
    going to the smaller ``tiebreak`` (e.g. the runout: the placement that stops the flow soonest keeps a margin
    the coarse objective, 0 for all of them, does not show), then the cost; then the Pareto front's other points,
    spread evenly over it by cost; then the next best objectives."""
    pts = list(zip(objectives, costs, strict=True))
    ok = [i for i, (o, c) in enumerate(pts) if math.isfinite(o)]
    if not ok or n < 1:
        return []
    tb = [0.0] * len(pts) if tiebreak is None else [v if math.isfinite(v) else math.inf for v in tiebreak]
    by_obj = sorted(ok, key=lambda i: (pts[i][0], tb[i], pts[i][1], i))
    chosen = by_obj[:min(n, math.ceil(n / 2) if best is None else max(1, best))]
    front = [i for i in pareto(pts) if i not in chosen]
    room = n - len(chosen)
    if front and room > 0:
        take = front if len(front) <= room else [front[int(round(t))] for t in np.linspace(0, len(front) - 1, room)]
        chosen += [i for i in dict.fromkeys(take)]
    chosen += [i for i in by_obj if i not in chosen][:max(0, n - len(chosen))]
    return chosen[:n]


# ------------------------------------------------------------------------------------------------- the runs

def screens_of(p: Mapping, line, crs, width: float, offsets: Sequence[float], drainage: Mapping):
    """The placement's screens as one GeoDataFrame (``along_path`` rectangles), named as :func:`name_of`'s
    parts, with the columns of ``drainage`` (name: value; :func:`hazard.studies.candidates.generated_drainage`)."""
    import geopandas as gpd
    import pandas as pd

    from .placements import along_path

    parts = []
    for s, v, off in zip(p["stations"], p["lengths"], offsets, strict=True):
        g = along_path(line, [s], length=v, width=width, crs=crs, offset=off, source="optimiser placement")
        g["name"] = f"s{s:g}x{v:g}"
        parts.append(g)
    gdf = gpd.GeoDataFrame(pd.concat(parts, ignore_index=True), crs=crs)
    if len(set(gdf["name"])) != len(gdf):
        gdf["name"] = [f"{n}_{i}" for i, n in enumerate(gdf["name"])]
    for column, value in drainage.items():
        gdf[column] = value
    return gdf


def _baseline(base, task: dict):
    """The no-screen run on a worker: its record (:func:`hazard.studies.scenarios.run_scenario`) and its
    ``max_flow_height`` (where the screens go)."""
    from .scenarios import run_scenario

    holder = {}

    def keep(scene):
        from .variants import run_variant

        holder["r"] = run_variant(base.prepared, scene) if base.prepared is not None else None
        if holder["r"] is None:
            from ..pipeline.run import run_scene

            holder["r"] = run_scene(scene)
        return holder["r"]

    rec = run_scenario(base, task, runner=keep)
    height = holder["r"].maps["max_flow_height"].load() if "r" in holder and rec["status"] == "ok" else None
    return rec, height


def _submit_all(client, base, tasks, progress, label) -> list[dict]:
    """Run ``tasks`` (:func:`hazard.studies.scenarios.run_scenario`) on ``client``; records in task order."""
    from ..common.cluster import collect, failure
    from .scenarios import run_scenario

    def failed(t, exc):  # the worker died, or the task could not be unpickled
        return {"key": t["key"], "combination": t["combination"], "member": t["member"], "status": "failed",
                "error": failure(exc), "wall_time": 0.0, "cpu_time": 0.0,
                "process_cpu_time": 0.0}

    futures = {client.submit(run_scenario, base, t, pure=False): t for t in tasks}
    done = {r["key"]: r for r in collect(client, futures, failed, progress=progress, label=f"{label}: ")}
    return [done[t["key"]] for t in tasks]


@dataclass
class OptimiseResult:
    """What :func:`optimise` returns.

    placements : every placement of the design (``stations``, ``lengths`` m, ``name``, ``cost``, ``offsets`` m),
        with per stage (``coarse``, ``fine`` where confirmed) ``objective`` (members' mean), ``spread`` (max - min
        over members), ``min``, ``max``, ``failed`` members.
    runs : every run's record (stage, placement index, member, metrics, cpu_time s, status, error).
    confirmed : indices of the confirmed placements; front : the confirmed runs' Pareto front (indices);
        best : the confirmed placement with the best fine objective (cheapest among equals), or -1.
    baseline : the coarse no-screen run's record. cpu_time : s per stage (``baseline``, ``coarse``, ``fine``).
    """

    placements: list
    runs: list
    confirmed: list
    front: list
    coarse_front: list
    best: int
    baseline: dict
    objective: str
    bounds: Bounds
    spacing: dict
    members: int
    cpu_time: dict
    wall_time: float = 0.0
    failed: int = 0
    out_dir: str | None = None
    best_screens: object = None
    parameters: dict = field(default_factory=dict)
    placement_screens: list = field(default_factory=list)  # each placement's screens (GeoDataFrame), by index

    def table(self) -> str:
        return format_table(self)


def _summarise(runs: Sequence[dict], objective: str) -> dict:
    vals = [float(r.get(objective, math.nan)) for r in runs if r["status"] == "ok"]
    vals = [v for v in vals if math.isfinite(v)]
    failed = sum(r["status"] != "ok" for r in runs)
    if not vals or failed:
        return {"objective": math.nan, "spread": math.nan, "min": math.nan, "max": math.nan, "failed": failed}
    return {"objective": float(np.mean(vals)), "spread": float(max(vals) - min(vals)), "min": float(min(vals)),
            "max": float(max(vals)), "failed": 0}


def optimise(scene, *, bounds: Bounds, width: float = 30.0, n_coarse: int = 24, confirm: int = 4,
             coarse_factor: float = 2.0, best: int | None = None, objective: str = "volume_passed",
             checkpoint: str | None = None,
             members: int = 1, parameters: Mapping[str, tuple] | None = None, seed: int = 0,
             conductivity: float | None = None, thickness: float | None = None,
             open_fraction: float | None = None, clogging_depth: float | None = None, out_dir=None, client=None,
             scheduler: str | None = None,
             n_workers: int | None = None, processes: bool = True, progress: bool = True,
             overwrite: bool = False) -> OptimiseResult:
    """Search placements of up to ``bounds.k_max`` screens (``width`` m across the path) of ``scene`` within
    ``bounds`` (:class:`Bounds`), minimising ``objective`` (one of :data:`hazard.studies.scenarios.OBJECTIVES`):
    ``n_coarse`` placements at ``coarse_factor`` times the scene's node spacing, the best and the Pareto front of
    them (at most ``confirm``; ``best`` of them the best objectives, default half, :func:`select`) again at the
    scene's spacing (docs/model.md §9.3). ``members`` samples of
    ``parameters`` (:mod:`hazard.studies.sampling`) per placement; ``conductivity`` (m/s), filter ``thickness``
    (m), ``open_fraction`` and ``clogging_depth`` (m) of the screens (default: the scene's own screens'; docs/model.md
    §6, §6.1; a clogging range as uncertain ``parameters``, e.g. ``{"open_fraction": ("uniform", 0.1, 1.0)}``). On Dask (:func:`hazard.common.cluster.connect`). With ``out_dir`` writes
    ``optimise.json``, ``optimise.csv`` and ``optimise.txt``. A failed run is recorded with its error; its
    placement has no objective at that stage, the others go on."""
    from ..common.cluster import connect, share
    from . import scenarios as ens
    from .candidates import generated_drainage
    from .drainage_members import check_drainage_members
    from .placements import flow_offsets
    from .sampling import sample_member

    t_start = time.perf_counter()
    if objective not in ens.OBJECTIVES:
        raise HazardInputError("command line", "--objective", f"unknown objective {objective!r}",
                               f"choose one of {', '.join(ens.OBJECTIVES)}")
    if not (math.isfinite(coarse_factor) and coarse_factor >= 1):
        raise HazardInputError("command line", "--coarse-factor", f"must be >= 1, got {coarse_factor:g}",
                               "give e.g. 2 (the coarse stage at twice the scene's node spacing)")
    if confirm < 1:
        raise HazardInputError("command line", "--confirm", f"must be >= 1, got {confirm}", "give e.g. 4")
    if not (math.isfinite(width) and width > 0):
        raise HazardInputError("command line", "--screen-width", f"must be > 0 m, got {width:g}", "give e.g. 90")
    if members < 1 or (members > 1 and not parameters):
        raise HazardInputError("command line", "--members", f"{members} member(s) with "
                               f"{len(parameters or {})} uncertain parameter(s)",
                               "give --members >= 1, and --param KEY=DIST for more than one")
    ens.check_study_scene(scene, objective)  # before the baseline: a scene no placement could answer, or run
    cond = generated_drainage(scene, conductivity, thickness, open_fraction, clogging_depth)
    if ens.is_hazard_scene(scene):
        # members no screen scenario could run (an open fraction on ideal screens ...), on a screen as generated
        import geopandas as gpd
        import shapely

        probe = gpd.GeoDataFrame({"name": ["probe"], **{k: [v] for k, v in cond.items()}},
                                 geometry=[shapely.box(0.0, 0.0, 1.0, 1.0)])
        probe.attrs["source"] = "generated screens"
        check_drainage_members(scene, probe, parameters, members=members, seed=seed, source="--param")
    folder = None
    if out_dir is not None:
        from ..pipeline.outdir import check_output_folder

        folder = check_output_folder(out_dir, kind="optimise", outputs=OPTIMISE_FILES, overwrite=overwrite)
    fine_scene = scene.replace(screens=None, snapshot_times=[])
    spacing = {"fine": float(fine_scene.run.node_spacing)}
    spacing["coarse"] = spacing["fine"] * float(coarse_factor)
    coarse_scene = fine_scene.replace(run_node_spacing=spacing["coarse"])
    bases = {"fine": ens.make_base(fine_scene), "coarse": ens.make_base(coarse_scene)}
    line = bases["fine"].prepared.path_line
    if line is None:
        raise HazardInputError(getattr(scene, "source", "scene"), "[path]", "the scene has no path line to place "
                               "screens along", "add a [path] section (a polyline down the track)")
    crs = bases["fine"].prepared.grid.crs
    bounds = check_bounds(bounds, float(line.length))
    if parameters:
        from .sampling import check_distributions

        parameters = check_distributions(parameters, "--param")
    samples = [sample_member(parameters, m, seed) if parameters else {} for m in range(members)]
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    points = design(int(n_coarse), bounds, rng)

    def task(stage, i, p, m, gdf):
        key = f"{stage}:{i}:{name_of(p) if p else 'none'}#m{m:03d}"
        return {"key": key, "combination": name_of(p) if p else "none", "member": m, "parameters": samples[m],
                "screens": gdf, "screens_change": ens.screens_change(scene, gdf), "dams": None,
                "scenario_hash": "", "checkpoint": checkpoint, "numba_threads": 1,
                "costs": {"screen_area": float(gdf.geometry.area.sum()) if gdf is not None else 0.0}}

    runs: list[dict] = []
    cpu = {"baseline": 0.0, "coarse": 0.0, "fine": 0.0}
    with connect(client, scheduler, n_workers=n_workers or min(os.cpu_count() or 1, 2),
                     processes=processes) as c:
        slots = sum(c.nthreads().values()) or 1
        threads = max(1, (os.cpu_count() or 1) // slots) if client is None and not scheduler else 1
        with warnings.catch_warnings():
            # the prepared terrain goes to the cluster once per stage, as a task's result (as the ensemble's base)
            warnings.filterwarnings("ignore", message="Sending large graph", category=UserWarning)
            futs = {s: share(c, bases[s]) for s in STAGES}
        if progress:
            print(f"  baseline: no screens at {spacing['coarse']:g} m", file=sys.stderr, flush=True)
        t = task("coarse", -1, None, 0, None)
        t["parameters"] = {}
        # one kernel thread, as every run: thread_time then counts all of its CPU time
        t["numba_threads"] = threads
        baseline, height = c.submit(_baseline, futs["coarse"], t, pure=False).result()
        baseline["stage"], baseline["placement"] = "baseline", -1
        cpu["baseline"] = float(baseline.get("process_cpu_time", 0.0))
        runs.append(baseline)
        if height is None:
            raise HazardInputError(getattr(scene, "source", "scene"), "baseline run", "the run without screens "
                                   f"failed ({baseline['error']})", "fix the scene so that `debrisflow run` runs it")
        placements = []
        for i, p in enumerate(points):
            offs = [flow_offsets(line, [s], height, length=v)[0]
                    for s, v in zip(p["stations"], p["lengths"], strict=True)]
            placements.append({"index": i, "name": name_of(p), **p, "offsets": [round(o, 1) for o in offs],
                               "cost": bounds.cost(p["lengths"]), "screens": len(p["stations"])})
        gdfs = [screens_of(p, line, crs, width, p["offsets"], cond) for p in placements]

        def stage(name, idx):
            tasks = [task(name, i, placements[i], m, gdfs[i]) for i in idx for m in range(members)]
            for t in tasks:
                t["numba_threads"] = threads
            if progress:
                print(f"  {name}: {len(idx)} placements x {members} member(s) at {spacing[name]:g} m",
                      file=sys.stderr, flush=True)
            recs = _submit_all(c, futs[name], tasks, progress, name)
            for t, r in zip(tasks, recs, strict=True):
                r["stage"], r["placement"] = name, int(t["key"].split(":")[1])
                cpu[name] += float(r.get("process_cpu_time", 0.0))
            runs.extend(recs)
            for i in idx:
                placements[i][name] = _summarise([r for r in recs if r["placement"] == i], objective)

        stage("coarse", list(range(len(placements))))
        co = [p["coarse"]["objective"] for p in placements]
        costs = [p["cost"] for p in placements]
        coarse_front = pareto(list(zip(co, costs, strict=True)))
        # ties on the objective go to the shorter runout, as the ensemble's ranking breaks them
        runout = [_summarise([r for r in runs if r.get("stage") == "coarse" and r["placement"] == i],
                             "runout")["objective"] for i in range(len(placements))]
        chosen = select(co, costs, int(confirm), best=best, tiebreak=runout)
        if chosen:
            stage("fine", chosen)
    fo = [placements[i]["fine"]["objective"] for i in chosen]
    front = [chosen[j] for j in pareto(list(zip(fo, [costs[i] for i in chosen], strict=True)))]
    ok = [i for i in chosen if math.isfinite(placements[i]["fine"]["objective"])]
    best = min(ok, key=lambda i: (placements[i]["fine"]["objective"], costs[i], i)) if ok else -1
    res = OptimiseResult(placements=placements, runs=runs, confirmed=chosen, front=front, coarse_front=coarse_front,
                         best=best, baseline=baseline, objective=objective, bounds=bounds, spacing=spacing,
                         members=members, cpu_time=cpu, failed=sum(r["status"] != "ok" for r in runs),
                         best_screens=gdfs[best] if best >= 0 else None, parameters=dict(parameters or {}),
                         placement_screens=gdfs)
    res.wall_time = time.perf_counter() - t_start
    if folder is not None:
        write(res, folder)
    return res


# ------------------------------------------------------------------------------------------------- reporting

def label_of(p: Mapping) -> str:
    """A placement as a planner reads it: ``2 screens: 30 m at 1,196 m, 10 m at 1,284 m`` (length, and station
    along the path line)."""
    parts = [f"{v:,.0f} m at {s:,.0f} m" for s, v in zip(p["stations"], p["lengths"], strict=True)]
    return f"{len(parts)} screen{'s' if len(parts) != 1 else ''}: " + ", ".join(parts)


def placement_layer(res: OptimiseResult, indices) -> object:
    """The screens of the placements ``indices`` as one GeoDataFrame (the DTM's CRS), a row per screen: the
    placement's ``placement`` name and readable ``label``, the screen's ``station_m``, ``length_m`` and
    ``offset_m``, the placement's ``cost`` and its ``coarse_<objective>`` and ``fine_<objective>``."""
    import geopandas as gpd
    import pandas as pd

    frames = []
    for i in indices:
        gdf = res.placement_screens[i] if i < len(res.placement_screens) else None
        if gdf is None:
            continue
        p = res.placements[i]
        f = gpd.GeoDataFrame(geometry=gdf.geometry.values, crs=gdf.crs)
        f["placement"], f["label"] = p["name"], label_of(p)
        f["station_m"], f["length_m"], f["offset_m"] = p["stations"], p["lengths"], p["offsets"]
        f["cost"] = p["cost"]
        for stage in STAGES:
            f[f"{stage}_{res.objective}"] = p.get(stage, {}).get("objective", float("nan"))
        frames.append(f)
    if not frames:
        return None
    return gpd.GeoDataFrame(pd.concat(frames, ignore_index=True), crs=frames[0].crs)


def _f(v, fmt="{:.1f}") -> str:
    return fmt.format(v) if isinstance(v, (int, float)) and math.isfinite(v) else "-"


def format_table(res: OptimiseResult) -> str:
    """The confirmed placements (best fine objective first) with coarse and fine objective, their difference,
    cost and member spread; then the coarse stage's best few, the front and the CPU times."""
    obj = res.objective
    unit = ens_unit(obj)
    head = ["placement", "screens", "length m", "cost", f"coarse {unit}", f"fine {unit}", "fine-coarse",
            "spread", "front"]
    rows = []
    order = sorted(res.confirmed, key=lambda i: (not math.isfinite(res.placements[i]["fine"]["objective"]),
                                                 res.placements[i]["fine"]["objective"], res.placements[i]["cost"]))
    for i in order:
        p = res.placements[i]
        c, f = p["coarse"]["objective"], p["fine"]["objective"]
        rows.append([p["name"], str(p["screens"]), _f(sum(p["lengths"])), _f(p["cost"]), _f(c), _f(f),
                     _f(f - c, "{:+.1f}") if math.isfinite(c) and math.isfinite(f) else "-",
                     _f(p["fine"]["spread"]) if res.members > 1 else "-",
                     ("best" if i == res.best else "yes") if i in res.front else ""])
    widths = [max(len(h), *(len(r[k]) for r in rows)) if rows else len(h) for k, h in enumerate(head)]
    lines = [f"confirmed at {res.spacing['fine']:g} m (screened at {res.spacing['coarse']:g} m), objective {obj} "
             f"({'mean of ' + str(res.members) + ' members' if res.members > 1 else 'one member'}), cost = total "
             f"screen length x {res.bounds.cost_per_m:g} per m, budget {res.bounds.budget:g}:",
             "  ".join(h.rjust(w) if k else h.ljust(w) for k, (h, w) in enumerate(zip(head, widths, strict=True)))]
    lines.append("-" * len(lines[-1]))
    for r in rows:
        cells = (c.rjust(w) if k else c.ljust(w) for k, (c, w) in enumerate(zip(r, widths, strict=True)))
        lines.append("  ".join(cells).rstrip())
    base = res.baseline.get(obj, math.nan)
    lines.append("")
    lines.append(f"no screens at {res.spacing['coarse']:g} m: {_f(base)} {unit}")
    if res.best >= 0:
        p = res.placements[res.best]
        lines.append(f"best: {p['name']} (stations {', '.join(f'{s:g}' for s in p['stations'])} m, lengths "
                     f"{', '.join(f'{v:g}' for v in p['lengths'])} m, offsets "
                     f"{', '.join(f'{o:g}' for o in p['offsets'])} m), {obj} {_f(p['fine']['objective'])} {unit} "
                     f"at {res.spacing['fine']:g} m, cost {_f(p['cost'])}")
    else:
        lines.append("no confirmed placement ran: no best")
    n_c = sum(r["stage"] == "coarse" for r in res.runs)
    n_f = sum(r["stage"] == "fine" for r in res.runs)
    total = sum(res.cpu_time.values())
    lines.append(f"CPU time: baseline {res.cpu_time['baseline']:.1f} s, coarse {res.cpu_time['coarse']:.1f} s "
                 f"({n_c} runs), fine {res.cpu_time['fine']:.1f} s ({n_f} runs), total {total:.1f} s; wall "
                 f"{res.wall_time:.1f} s")
    return "\n".join(lines)


def ens_unit(objective: str) -> str:
    from .scenarios import METRICS

    return METRICS.get(objective, (objective,))[0]


CSV_COLUMNS = ("stage", "placement", "name", "screens", "stations_m", "lengths_m", "offsets_m", "cost", "member",
               "status", "volume_passed", "passed_ratio", "checkpoint_peak_speed", "runout", "pressure_area",
               "wall_time", "cpu_time", "process_cpu_time", "scene_hash", "error")


def write(res: OptimiseResult, folder) -> None:
    """``optimise.json``, ``optimise.csv`` and ``optimise.txt`` into the checked output folder ``folder``."""

    from ..common.store import jsonable

    with folder.staged() as tmp:
        runs = [{k: v for k, v in r.items() if k not in ("traceback",)} for r in res.runs]
        summary = {"objective": res.objective, "strategy": "docs/model.md §9.3",
                   "bounds": {"stations_m": list(res.bounds.stations), "lengths_m": list(res.bounds.lengths),
                              "max_screens": res.bounds.k_max, "budget": res.bounds.budget,
                              "cost_per_m": res.bounds.cost_per_m},
                   "node_spacing_m": res.spacing, "members": res.members, "parameters": res.parameters,
                   "placements": res.placements, "coarse_front": res.coarse_front, "confirmed": res.confirmed,
                   "front": res.front, "best": res.best,
                   "best_placement": res.placements[res.best] if res.best >= 0 else None,
                   "cpu_time_s": res.cpu_time, "wall_time_s": res.wall_time, "failed": res.failed, "runs": runs}
        (tmp / "optimise.json").write_text(json.dumps(jsonable(summary), indent=1, allow_nan=False) + "\n")
        with open(tmp / "optimise.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(CSV_COLUMNS)
            for r in res.runs:
                p = res.placements[r["placement"]] if r["placement"] >= 0 else None
                row = {"name": p["name"] if p else "none", "screens": p["screens"] if p else 0,
                       "stations_m": " ".join(f"{s:g}" for s in p["stations"]) if p else "",
                       "lengths_m": " ".join(f"{s:g}" for s in p["lengths"]) if p else "",
                       "offsets_m": " ".join(f"{s:g}" for s in p["offsets"]) if p else "",
                       "cost": p["cost"] if p else 0.0, **r}
                w.writerow(["" if row.get(k) is None else row.get(k, "") for k in CSV_COLUMNS])
        (tmp / "optimise.txt").write_text(res.table() + "\n")
        written = [f for f in OPTIMISE_FILES if f != "optimise.gpkg"]
        # the placements as polygons for QGIS: the best, the confirmed runs' Pareto front, every confirmed one
        for layer, idx in (("best", [res.best] if res.best >= 0 else []), ("front", res.front),
                           ("confirmed", res.confirmed)):
            gdf = placement_layer(res, idx)
            if gdf is not None:
                gdf.to_file(tmp / "optimise.gpkg", layer=layer)
        if (tmp / "optimise.gpkg").exists():
            style_placements(tmp / "optimise.gpkg")
            written.append("optimise.gpkg")
        folder.commit(tmp, written)
    res.out_dir = str(folder.path)


# ------------------------------------------------------------------------------------------------ command line

def _range(text: str, option: str) -> tuple[float, float]:
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        return float(parts[0]), float(parts[1])
    except ValueError:
        raise HazardInputError("command line", option, f"{text!r} is not LO:HI",
                               f"e.g. {option} {'900:1400' if option == '--stations' else '10:40'} (m)") from None


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``debrisflow optimise`` on the CLI's subparsers."""
    p = subparsers.add_parser("optimise", help=HELP, description="Search placements of 1 to --max-screens "
                              "screens (station along the path line and length, within bounds) under a budget: a "
                              "Latin hypercube of placements at a coarse node spacing, the best and the Pareto "
                              "front (objective against cost) confirmed at the scene's spacing, on Dask "
                              "(docs/model.md §9.3).")
    p.add_argument("scene", help="scene file (TOML) with a [path] line and a checkpoint line")
    p.add_argument("--stations", required=True, metavar="LO:HI", help="range of screen stations, m along the path")
    p.add_argument("--lengths", default="10:40", metavar="LO:HI", help="range of screen lengths, m along the path "
                   "(default 10:40)")
    p.add_argument("--max-screens", type=int, default=2, help="at most this many screens (default 2)")
    p.add_argument("--budget", type=float, required=True, help="most a placement may cost (total screen length "
                   "x --cost-per-m)")
    p.add_argument("--cost-per-m", type=float, default=1.0, help="cost per metre of screen length (default 1: the "
                   "budget in metres)")
    p.add_argument("--screen-width", type=float, default=30.0, metavar="M", help="screen width across the path, m")
    p.add_argument("--screen-conductivity", type=float, default=None, metavar="M_S", help="screens' hydraulic "
                   "conductivity k_s, m/s (default: the one value the scene's own screens share); needs a filter "
                   "thickness (--screen-thickness or the scene's)")
    p.add_argument("--screen-thickness", type=float, default=None, metavar="M", help="screens' filter thickness "
                   "d_s, m (default: the scene's [screens] filter_thickness; docs/model.md §6)")
    p.add_argument("--screen-open-fraction", type=float, default=None, metavar="F", help="screens' open-area "
                   "fraction, 0 < f <= 1 (default: the scene's; 0.5 half blocked; --param open_fraction=uniform:0.1:1 "
                   "samples it); needs a conductivity and a filter thickness")
    p.add_argument("--screen-clogging-depth", type=float, default=None, metavar="M", help="clogging law's depth "
                   "L_c, m: the open fraction falls as f exp(-V/(A L_c)) with the water V drained (docs/model.md "
                   "§6.1; default: the scene's, else no clogging)")
    p.add_argument("--coarse-runs", type=int, default=24, help="placements in the coarse design (default 24)")
    p.add_argument("--confirm", type=int, default=4, help="most placements confirmed at the fine spacing")
    p.add_argument("--best", type=int, default=None, help="of those, how many are the coarse stage's best "
                   "objectives (ties to the shorter runout; default half), the rest its Pareto front")
    p.add_argument("--coarse-factor", type=float, default=2.0, help="coarse node spacing over the scene's")
    p.add_argument("--objective", default="volume_passed", help="metric to minimise (an ensemble objective)")
    p.add_argument("--checkpoint", default=None, help="checkpoint line's name (default: the scene's first)")
    p.add_argument("--members", type=int, default=1, help="samples of the --param distributions per placement")
    p.add_argument("--param", action="append", default=[], metavar="KEY=DIST",
                   help="an uncertain parameter, as for debrisflow ensemble (repeatable)")
    p.add_argument("--seed", type=int, default=0, help="seed of the design and the samples")
    add_cluster_options(p, workers="2 or the cores")
    add_output_options(p, "optimise-out")
    return p


def main(args) -> int:
    """``debrisflow optimise``: 0 done, 1 if a run failed (the others are kept), 2 bad input."""
    from ..scene.scene import Scene
    from .sampling import parse_distribution

    try:
        scene = Scene.from_toml(args.scene)
        b = Bounds(stations=_range(args.stations, "--stations"), lengths=_range(args.lengths, "--lengths"),
                   k_max=args.max_screens, budget=args.budget, cost_per_m=args.cost_per_m)
        check_bounds(b)
        params = dict(parse_distribution(t) for t in args.param)
        print(f"optimise: 1..{b.k_max} screens at {b.stations[0]:g}..{b.stations[1]:g} m, {b.lengths[0]:g}.."
              f"{b.lengths[1]:g} m long, budget {b.budget:g}; {args.coarse_runs} coarse runs, at most "
              f"{args.confirm} confirmed; out {args.out}", flush=True)
        res = optimise(scene, bounds=b, width=args.screen_width, n_coarse=args.coarse_runs, confirm=args.confirm,
                       coarse_factor=args.coarse_factor, best=args.best, objective=args.objective,
                       checkpoint=args.checkpoint,
                       members=args.members, parameters=params, seed=args.seed,
                       conductivity=args.screen_conductivity, thickness=args.screen_thickness,
                       open_fraction=args.screen_open_fraction, clogging_depth=args.screen_clogging_depth,
                       out_dir=args.out,
                       scheduler=args.scheduler,
                       n_workers=args.workers, processes=not args.threads, progress=not args.quiet,
                       overwrite=args.overwrite)
    except HazardInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print()
    print(res.table())
    print(f"\nwritten to {res.out_dir}")
    for r in res.runs:
        if r["status"] != "ok":
            print(f"  failed {r['stage']} {r.get('combination', '')} member {r.get('member', 0)}: {r['error']}",
                  file=sys.stderr)
    return 1 if res.failed else 0


__all__ = ["Bounds", "check_bounds", "design", "name_of", "pareto", "select", "screens_of", "optimise",
           "OptimiseResult", "format_table", "write", "add_parser", "main", "OPTIMISE_FILES"]
